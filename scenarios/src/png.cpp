// coverage.png: a picture for people — the path-gain map in viridis, a labelled colour bar, a title and a scale bar,
// drawn into an RGB canvas with umbra's own bitmap font and encoded with GDAL's PNG driver (no extra dependency).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <tuple>
#include <vector>

#include "internal/canvas.hpp"
#include "internal/colormap.hpp"
#include "internal/font.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"
#include "umbra/scenarios/outputs.hpp"

namespace umbra::scenarios {
namespace {

using namespace internal;  // the canvas, its text, the colour map

constexpr Rgb kWhite{255, 255, 255}, kInk{30, 30, 30}, kFrame{90, 90, 90}, kNoDataGrey{190, 190, 190},
    kNote{80, 80, 80};
constexpr int kLineHeight = (internal::kGlyphHeight + 2) * kTextScale;
constexpr int kMapLongSide = 800;                   // target size of the map's longer side, px

// ---- colour and range ---------------------------------------------------------------------------------------------

constexpr float kNoPathDb = float(no_path_db);  // the tracer's "no path" value
constexpr Rgb kNoPathWhite{248, 248, 248};
constexpr double kMinAutoSpanDb = 20;  // an automatic colour scale spans at least this much

/// 2nd–98th percentile of the finite values, widened downwards to kMinAutoSpanDb (a map that is almost all line of
/// sight would otherwise get a 3 dB scale and every shadow would look alike); [-200, -120] when there are none.
std::pair<double, double> auto_range(const std::vector<float>& values, bool none_value = false) {
    std::vector<float> v;
    for (float x : values)
        if (std::isfinite(x) && !(none_value && x <= kNoPathDb)) v.push_back(x);
    if (v.empty()) return {-200, -120};
    std::sort(v.begin(), v.end());
    const auto at = [&](double q) { return static_cast<double>(v[static_cast<std::size_t>(std::floor(q * (v.size() - 1)))]); };
    double lo = at(0.02), hi = at(0.98);
    lo = std::min(lo, hi - kMinAutoSpanDb);
    return {lo, hi};
}

/// A 1-2-5 step giving about `target` ticks over `span`.
double nice_step(double span, int target) {
    const double raw = span / target;
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    const double n = raw / mag;
    return (n < 1.5 ? 1 : n < 3 ? 2 : n < 7 ? 5 : 10) * mag;
}

std::string format_tick(double v, double step) {
    const int decimals = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
    if (std::fabs(v) < step * 1e-6) v = 0;  // no "-0"
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    return buf;
}

std::string format_distance(double m) {
    char buf[32];
    if (m >= 1000) std::snprintf(buf, sizeof buf, "%g km", m / 1000);
    else std::snprintf(buf, sizeof buf, "%g m", m);
    return buf;
}

// ---- the map ------------------------------------------------------------------------------------------------------

/// The map resampled to about kMapLongSide px by an integer factor: pixel replication when enlarging (crisp cells),
/// the mean of the finite cells of each block when reducing.
struct MapImage {
    int width, height;
    double metres_per_px;
    std::vector<float> db;  ///< NaN = no receiver
};

/// `values`: the band drawn (cols·rows). With `none_value`, cells at or below −300 (no path of the band's kind) are
/// kept apart: a block of them reduces to "none" (−inf) only when it has no other finite value.
MapImage resample(const geo::RasterGrid& g, const std::vector<float>& values, bool none_value) {
    const int long_side = std::max(g.cols, g.rows);
    MapImage m{};
    // The integer factor whose result is nearest to kMapLongSide on a log scale (900 cells stay 900 px, not 450).
    const auto nearest_factor = [](double ratio) {
        const int lo = std::max(1, static_cast<int>(std::floor(ratio)));
        return std::fabs(std::log(ratio / lo)) <= std::fabs(std::log((lo + 1) / ratio)) ? lo : lo + 1;
    };
    if (long_side <= kMapLongSide) {
        const int k = nearest_factor(static_cast<double>(kMapLongSide) / long_side);
        m.width = g.cols * k, m.height = g.rows * k;
        m.metres_per_px = g.spacing_m / k;
        m.db.resize(static_cast<std::size_t>(m.width) * m.height);
        for (int y = 0; y < m.height; ++y)
            for (int x = 0; x < m.width; ++x) {
                const float v = values[static_cast<std::size_t>(y / k) * g.cols + x / k];
                m.db[static_cast<std::size_t>(y) * m.width + x] = none_value && v <= kNoPathDb ? -INFINITY : v;
            }
    } else {
        const int k = nearest_factor(static_cast<double>(long_side) / kMapLongSide);
        m.width = (g.cols + k - 1) / k, m.height = (g.rows + k - 1) / k;
        m.metres_per_px = g.spacing_m * k;
        m.db.assign(static_cast<std::size_t>(m.width) * m.height, NAN);
        for (int y = 0; y < m.height; ++y)
            for (int x = 0; x < m.width; ++x) {
                double sum = 0;
                int n = 0, none = 0;
                for (int r = y * k; r < std::min(g.rows, (y + 1) * k); ++r)
                    for (int c = x * k; c < std::min(g.cols, (x + 1) * k); ++c) {
                        const float v = values[static_cast<std::size_t>(r) * g.cols + c];
                        if (none_value && v <= kNoPathDb) ++none;
                        else if (std::isfinite(v)) sum += v, ++n;
                    }
                if (n) m.db[static_cast<std::size_t>(y) * m.width + x] = static_cast<float>(sum / n);
                else if (none) m.db[static_cast<std::size_t>(y) * m.width + x] = -INFINITY;
            }
    }
    return m;
}

}  // namespace

void write_coverage_png(const std::string& path, const geo::RasterGrid& grid, const std::string& title, double min_db,
                        double max_db) {
    write_band_png(path, grid, grid.band("path_gain_db").values, title.empty() ? "path gain" : title, "dB", min_db, max_db, "");
}

std::pair<double, double> band_png_range(const std::vector<const std::vector<float>*>& bands) {
    std::vector<float> all;
    for (const auto* b : bands) all.insert(all.end(), b->begin(), b->end());
    return auto_range(all, true);
}

void write_band_png(const std::string& path, const geo::RasterGrid& grid, const std::vector<float>& values,
                    const std::string& title, const std::string& unit, double min_db, double max_db,
                    const std::string& no_path_label) {
    const std::size_t n = static_cast<std::size_t>(std::max(grid.cols, 0)) * static_cast<std::size_t>(std::max(grid.rows, 0));
    UMBRA_CHECK(grid.cols > 0 && grid.rows > 0 && values.size() == n,
                "coverage grid must be non-empty with cols*rows values in the band");
    if (!(std::isfinite(min_db) && std::isfinite(max_db)) || min_db > max_db)
        throw InputError(path, "colour range [" + format_tick(min_db, 0.01) + ", " + format_tick(max_db, 0.01) +
                                   "] " + unit + " is not an interval min <= max");
    const bool none_value = !no_path_label.empty();
    if (min_db == max_db) std::tie(min_db, max_db) = auto_range(values, none_value);

    const MapImage map = resample(grid, values, none_value);

    // Layout, in px: title lines, then [map | colour bar + tick labels], then a scale bar and a note.
    constexpr int margin = 16, bar_gap = 20, bar_w = 22, tick_len = 5, label_gap = 4, min_bar_h = 220;
    const double step = nice_step(max_db - min_db, 6);
    std::vector<double> ticks;
    for (double v = std::ceil(min_db / step - 1e-9) * step; v <= max_db + step * 1e-9; v += step) ticks.push_back(v);
    int label_w = text_width(unit);
    for (double v : ticks) label_w = std::max(label_w, text_width(format_tick(v, step)));
    const int right_w = bar_gap + bar_w + tick_len + label_gap + label_w;
    const int content_w = std::max(map.width + right_w, 560);
    const std::vector<std::string> title_lines = wrap_text(title, content_w);
    const int title_h = static_cast<int>(title_lines.size()) * kLineHeight;
    const int map_x = margin, map_y = margin + title_h + kLineHeight + 8;  // a line for the bar's unit, clear of the ticks
    // The bar leaves room at both ends for the triangles that mark values beyond its range (as matplotlib's
    // "extend"), so that a clipped shadow is not mistaken for the bottom of the scale.
    constexpr int tri_h = 14, tri_gap = 3;
    const int bar_h = std::max(map.height - 2 * (tri_h + tri_gap), min_bar_h);
    const int body_h = std::max(map.height, bar_h + 2 * (tri_h + tri_gap));
    const int footer_y = map_y + body_h + 12;
    const int width = margin * 2 + content_w;
    const int height = footer_y + 2 * kLineHeight + margin;
    Canvas canvas(width, height);

    // Title.
    for (std::size_t i = 0; i < title_lines.size(); ++i)
        draw_text(canvas, margin, margin + static_cast<int>(i) * kLineHeight, title_lines[i], kInk);

    // Map, north up.
    for (int y = 0; y < map.height; ++y)
        for (int x = 0; x < map.width; ++x) {
            const float v = map.db[static_cast<std::size_t>(y) * map.width + x];
            canvas.set(map_x + x, map_y + y,
                       std::isfinite(v) ? viridis((v - min_db) / (max_db - min_db))
                       : v < 0          ? kNoPathWhite   // −inf: no path of this kind (resample)
                                        : kNoDataGrey);
        }
    canvas.frame(map_x, map_y, map.width, map.height, kFrame);

    // Colour bar: top = max_db. Values beyond the range are drawn in the end colours, and a triangle at that end of
    // the bar says that there are such values.
    const int bar_x = map_x + map.width + bar_gap, bar_y = map_y + tri_h + tri_gap;
    for (int y = 0; y < bar_h; ++y)
        canvas.fill(bar_x, bar_y + y, bar_w, 1, viridis(1.0 - static_cast<double>(y) / (bar_h - 1)));
    canvas.frame(bar_x, bar_y, bar_w, bar_h, kFrame);
    bool below = false, above = false;
    for (float v : values)
        if (!(none_value && v <= kNoPathDb)) below |= v < min_db, above |= v > max_db;
    const auto triangle = [&](int base_y, int dir, const Rgb& colour) {  // dir −1: apex up, +1: apex down
        for (int i = 0; i < tri_h; ++i) {
            const int half = static_cast<int>(std::lround((bar_w / 2.0) * (tri_h - i) / tri_h));
            const int y = base_y + dir * i, x0 = bar_x + bar_w / 2 - half, w = 2 * half;
            canvas.fill(x0, y, w, 1, colour);
            canvas.set(x0 - 1, y, kFrame), canvas.set(x0 + w, y, kFrame);
        }
        canvas.fill(bar_x + bar_w / 2 - 1, base_y + dir * tri_h, 2, 1, kFrame);
    };
    if (above) triangle(bar_y - tri_gap, -1, viridis(1));
    if (below) triangle(bar_y + bar_h + tri_gap - 1, +1, viridis(0));
    const int glyph_h = internal::kCapHeight * kTextScale;  // centre labels on the digits, not the descenders
    draw_text(canvas, bar_x, map_y - kLineHeight - 4, unit, kInk);
    for (double v : ticks) {
        const int y = bar_y + static_cast<int>(std::lround((max_db - v) / (max_db - min_db) * (bar_h - 1)));
        canvas.fill(bar_x + bar_w, y, tick_len, 1, kInk);
        const int ty = std::clamp(y - glyph_h / 2, bar_y - glyph_h / 2, bar_y + bar_h - glyph_h / 2);
        draw_text(canvas, bar_x + bar_w + tick_len + label_gap, ty, format_tick(v, step), kInk);
    }

    // Scale bar: a round distance of about a quarter of the map width.
    const double target_m = map.width * map.metres_per_px / 4;
    const double bar_m = nice_step(target_m, 1);
    const int bar_px = std::max(1, static_cast<int>(std::lround(bar_m / map.metres_per_px)));
    const int sy = footer_y + glyph_h / 2;
    canvas.fill(map_x, sy, bar_px, 3, kInk);
    canvas.fill(map_x, sy - 5, 2, 13, kInk);
    canvas.fill(map_x + bar_px - 2, sy - 5, 2, 13, kInk);
    draw_text(canvas, map_x + bar_px + 10, footer_y, format_distance(bar_m), kInk);

    // Note: grid size and the NoData swatch.
    char note[160];
    std::snprintf(note, sizeof note, "%g m cells, %d × %d", grid.spacing_m, grid.cols, grid.rows);
    const int ny = footer_y + kLineHeight;
    int x = map_x + draw_text(canvas, map_x, ny, note, kNote) + 16;
    canvas.fill(x, ny, glyph_h, glyph_h, kNoDataGrey);
    canvas.frame(x, ny, glyph_h, glyph_h, kFrame);
    x += glyph_h + 6 + draw_text(canvas, x + glyph_h + 6, ny, "no receiver", kNote) + 16;
    if (none_value) {
        canvas.fill(x, ny, glyph_h, glyph_h, kNoPathWhite);
        canvas.frame(x, ny, glyph_h, glyph_h, kFrame);
        draw_text(canvas, x + glyph_h + 6, ny, no_path_label, kNote);
    }

    encode_png(path, canvas);
}

}  // namespace umbra::scenarios
