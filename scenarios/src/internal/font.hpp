// A small bitmap font (5×7 glyphs + 2 descender rows, drawn for umbra) for labelling pictures without a font library.
#pragma once
#include <cstdint>
#include <string>

namespace umbra::scenarios::internal {

/// One glyph: kGlyphHeight rows of `width` pixels; '#' is ink. Capitals and digits use rows 0–6, descenders rows 7–8;
/// most glyphs are 5 wide.
struct Glyph {
    int width;
    const char* const* rows;  ///< kGlyphHeight strings of `width` characters
};

constexpr int kGlyphHeight = 9;
constexpr int kCapHeight = 7;  ///< rows 0..6: capitals, digits, x-height letters above the baseline

/// The glyph of a Unicode code point: ASCII 32–126 plus ° — – − × · µ; anything else draws as '?'.
const Glyph& glyph_for(char32_t code_point);

/// Decodes UTF-8 (invalid bytes become U+FFFD, which draws as '?').
std::u32string decode_utf8(const std::string& text);

}  // namespace umbra::scenarios::internal
