// The plot canvas: text and PNG encoding (see canvas.hpp).
#include "internal/canvas.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include <cpl_string.h>
#include <gdal_priv.h>

#include "internal/font.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"
#include "umbra/geo/gdal.hpp"

namespace umbra::scenarios::internal {

int text_width(const std::string& text, int scale) {
    int w = 0;
    for (char32_t cp : decode_utf8(text)) w += (glyph_for(cp).width + 1) * scale;
    return w > 0 ? w - scale : 0;
}

int draw_text(Canvas& c, int x, int y, const std::string& text, const Rgb& colour, int scale) {
    const int x0 = x;
    for (char32_t cp : decode_utf8(text)) {
        const Glyph& g = glyph_for(cp);
        for (int r = 0; r < kGlyphHeight; ++r)
            for (int col = 0; col < g.width; ++col)
                if (g.rows[r][col] == '#') c.fill(x + col * scale, y + r * scale, scale, scale, colour);
        x += (g.width + 1) * scale;
    }
    return x - x0;
}

std::vector<std::string> wrap_text(const std::string& text, int max_width, int scale) {
    std::vector<std::string> lines;
    std::string line, word;
    auto flush_word = [&] {
        if (word.empty()) return;
        const std::string candidate = line.empty() ? word : line + " " + word;
        if (text_width(candidate, scale) <= max_width || line.empty()) line = candidate;
        else lines.push_back(line), line = word;
        word.clear();
    };
    for (char ch : text) {
        if (ch == ' ') flush_word();
        else word += ch;
    }
    flush_word();
    if (!line.empty()) lines.push_back(line);
    return lines;
}

void encode_png(const std::string& path, const Canvas& canvas) {
    geo::ensure_gdal_registered();
    const geo::GdalErrorScope errors;
    GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
    GDALDriver* png = GetGDALDriverManager()->GetDriverByName("PNG");
    if (!mem || !png) throw InputError(path, "GDAL has no MEM or PNG driver");
    struct Close {
        void operator()(GDALDataset* d) const { GDALClose(d); }
    };
    const std::unique_ptr<GDALDataset, Close> ds(mem->Create("", canvas.width, canvas.height, 3, GDT_Byte, nullptr));
    if (!ds) throw InputError(path, "cannot create the in-memory image: " + errors.last_message());
    int bands[3] = {1, 2, 3};
    const CPLErr io = ds->RasterIO(GF_Write, 0, 0, canvas.width, canvas.height,
                                   const_cast<std::uint8_t*>(canvas.rgb.data()), canvas.width, canvas.height,
                                   GDT_Byte, 3, bands, 3, static_cast<GSpacing>(canvas.width) * 3, 1, nullptr);
    const GDALColorInterp interp[3] = {GCI_RedBand, GCI_GreenBand, GCI_BlueBand};
    for (int b = 0; b < 3; ++b) ds->GetRasterBand(b + 1)->SetColorInterpretation(interp[b]);
    if (io != CE_None) throw InputError(path, "cannot fill the in-memory image: " + errors.last_message());

    std::string written;  // the temporary's name, to remove a side-car GDAL may leave beside it
    write_file_atomically(path, [&](const std::string& temp) {
        written = temp;
        CPLStringList options;
        options.SetNameValue("ZLEVEL", "6");
        GDALDataset* out = png->CreateCopy(temp.c_str(), ds.get(), FALSE, options.List(), nullptr, nullptr);
        if (!out) throw InputError(path, "cannot encode the PNG: " + errors.last_message());
        GDALClose(out);
        if (errors.failed()) throw InputError(path, "cannot encode the PNG: " + errors.last_message());
    });
    std::remove((written + ".aux.xml").c_str());
}

}  // namespace umbra::scenarios::internal
