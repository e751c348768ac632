// The plot canvas: text and PNG encoding (see canvas.hpp).
#include "internal/canvas.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <tuple>
#include <vector>

#include <cpl_string.h>
#include <gdal_priv.h>

#include "internal/files.hpp"
#include "internal/font.hpp"
#include "internal/gdal_util.hpp"
#include "umbra/base/error.hpp"
#include "umbra/scenarios/outputs.hpp"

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

void encode_png(const std::string& path, const Canvas& canvas) {
    ensure_gdal_registered();
    GdalErrorScope errors;
    GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
    GDALDriver* png = GetGDALDriverManager()->GetDriverByName("PNG");
    if (!mem || !png) throw InputError(path, "GDAL has no MEM or PNG driver");
    GDALDataset* ds = mem->Create("", canvas.width, canvas.height, 3, GDT_Byte, nullptr);
    if (!ds) throw InputError(path, "cannot create the in-memory image: " + errors.last_message());
    int bands[3] = {1, 2, 3};
    const CPLErr io = ds->RasterIO(GF_Write, 0, 0, canvas.width, canvas.height,
                                   const_cast<std::uint8_t*>(canvas.rgb.data()), canvas.width, canvas.height,
                                   GDT_Byte, 3, bands, 3, static_cast<GSpacing>(canvas.width) * 3, 1, nullptr);
    const GDALColorInterp interp[3] = {GCI_RedBand, GCI_GreenBand, GCI_BlueBand};
    for (int b = 0; b < 3; ++b) ds->GetRasterBand(b + 1)->SetColorInterpretation(interp[b]);
    if (io != CE_None) {
        GDALClose(ds);
        throw InputError(path, "cannot fill the in-memory image: " + errors.last_message());
    }

    const std::string temp = make_temp_beside(path);
    TempGuard guard(temp);
    char** options = CSLSetNameValue(nullptr, "ZLEVEL", "6");
    GDALDataset* out = png->CreateCopy(temp.c_str(), ds, FALSE, options, nullptr, nullptr);
    CSLDestroy(options);
    GDALClose(ds);
    if (!out) throw InputError(path, "cannot encode the PNG: " + errors.last_message());
    GDALClose(out);
    if (errors.failed()) throw InputError(path, "cannot encode the PNG: " + errors.last_message());
    commit_temp(temp, path);
    guard.release();
    std::remove((temp + ".aux.xml").c_str());
}

}  // namespace umbra::scenarios::internal
