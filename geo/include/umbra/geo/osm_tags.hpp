// OpenStreetMap tag values as GDAL's OSM driver and OSM-derived files give them: the hstore-like `other_tags` field
// and the measures of the Simple 3D Buildings keys (height = "12", "12 m", "12,5", "40'", "40 ft", "12'6\"").
#pragma once
#include <string>
#include <utility>
#include <vector>

namespace umbra::geo {

/// One key and its value; `is_null` for an hstore NULL (unquoted `NULL`), then `value` is empty.
struct OsmTag {
    std::string key;
    std::string value;
    bool is_null = false;
};

/// Parses GDAL's `other_tags` text, the PostgreSQL hstore text format: `"key"=>"value"` pairs separated by commas,
/// blanks allowed around the tokens, `\"` and `\\` escapes inside the quotes (any other `\c` stands for `c`, as
/// hstore reads it), a value may be the unquoted word NULL; an empty text is no tag. Returns false with `error`
/// saying what was expected at which character (0-based) for malformed text; `tags` then holds the pairs before it.
bool parse_hstore(const std::string& text, std::vector<OsmTag>& tags, std::string& error);

/// Parses a length: a number with '.' or a single ',' as the decimal separator (",": OSM's "12,5"; an exponent
/// "1e+30" is read too, as other formats print numeric fields so), then optionally
/// a unit: "m" (also "meter(s)", "metre(s)"), "ft"/"feet"/"'" (× 0.3048), or feet and inches "40'6\"" (× 0.0254 per
/// inch); blanks around. A leading '+' or '-' is kept (a negative height is reported by the caller). False for
/// anything else ("12 m3", "ab", "", NaN, "1,2,3", "1.5,2"). With `allow_unit` false only the number is accepted.
bool parse_length_m(const std::string& text, double& value_m, bool allow_unit);

/// True for an OSM building (or building:part) value that says "not one": "no", "false", "0" (case-insensitive,
/// blanks ignored); also for an empty value.
bool osm_value_denies(const std::string& value);

}  // namespace umbra::geo
