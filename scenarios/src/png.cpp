// coverage.png: a picture for people — the path-gain map in viridis, a labelled colour bar, a title and a scale bar,
// drawn into an RGB canvas with umbra's own bitmap font and encoded with GDAL's PNG driver (no extra dependency).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <tuple>
#include <vector>

#include "internal/canvas.hpp"
#include "internal/colormap.hpp"
#include "internal/font.hpp"
#include "internal/map_png.hpp"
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

/// A receiver mask of the coverage grid: the band `path_category` is finite wherever there is a receiver
/// (mark_no_path); without it, every finite value of `values` is a receiver.
std::vector<std::uint8_t> receiver_mask(const geo::RasterGrid& g, const std::vector<float>& values) {
    const geo::RasterBand* cat = g.find_band("path_category");
    std::vector<std::uint8_t> has(values.size());
    for (std::size_t i = 0; i < values.size(); ++i)
        has[i] = cat ? std::isfinite(cat->values[i]) : std::isfinite(values[i]) || values[i] <= kNoPathDb;
    return has;
}

/// `values` with "no path of this kind" as −inf: NaN where there is a receiver, or a value ≤ −300 dB.
std::vector<float> with_none(const geo::RasterGrid& g, const std::vector<float>& values) {
    const std::vector<std::uint8_t> has = receiver_mask(g, values);
    std::vector<float> v = values;
    for (std::size_t i = 0; i < v.size(); ++i)
        if ((!std::isfinite(v[i]) && has[i]) || v[i] <= kNoPathDb) v[i] = -INFINITY;
    return v;
}

/// The part of a map picture beside the map: a colour bar or a legend. Draws at (x, y), `h` px high at least
/// `min_h`, `width` px wide.
struct SidePanel {
    int width = 0, min_h = 0;
    std::function<void(Canvas&, int x, int y, int h)> draw;
};

struct Swatch {
    Rgb colour;
    std::string label;
};

/// The common frame of every map picture: a title, the map (north up, pixel (x, y) coloured by `pixel`) with
/// coordinate ticks of the scene CRS on its left and lower edges, the side panel, a scale bar, a grid-north arrow
/// and a note with the cell size and the swatches of the values that are no number (no receiver, no path).
void compose_map(const std::string& path, const geo::RasterGrid& g, const std::string& title, int map_w, int map_h,
                 double metres_per_px, const std::function<Rgb(int, int)>& pixel, const SidePanel& side,
                 const std::vector<Swatch>& swatches) {
    constexpr int margin = 16, tick_len = 5, label_gap = 4, panel_gap = 20;
    const int glyph_h = internal::kCapHeight * kTextScale;
    // Coordinate ticks: round eastings and northings of the scene CRS at about four per side.
    const double width_m = map_w * metres_per_px, height_m = map_h * metres_per_px;
    const double step = nice_step(std::max(width_m, height_m), 4);
    std::vector<std::pair<int, std::string>> x_ticks, y_ticks;
    for (double v = std::ceil(g.origin_x / step - 1e-9) * step; v <= g.origin_x + width_m + step * 1e-9; v += step)
        x_ticks.push_back({static_cast<int>(std::lround((v - g.origin_x) / metres_per_px)), format_tick(v, step)});
    const double bottom = g.origin_y - height_m;
    for (double v = std::ceil(bottom / step - 1e-9) * step; v <= g.origin_y + step * 1e-9; v += step)
        y_ticks.push_back({static_cast<int>(std::lround((g.origin_y - v) / metres_per_px)), format_tick(v, step)});
    int y_label_w = 0;
    for (const auto& t : y_ticks) y_label_w = std::max(y_label_w, text_width(t.second));
    const int left_w = y_label_w + tick_len + label_gap;
    const int content_w = std::max(left_w + map_w + panel_gap + side.width, 560);
    const std::vector<std::string> title_lines = wrap_text(title, content_w);
    const int title_h = static_cast<int>(title_lines.size()) * kLineHeight;
    const int map_x = margin + left_w, map_y = margin + title_h + kLineHeight + 8;  // a line for the bar's unit
    const int body_h = std::max(map_h, side.min_h);
    const int x_label_y = map_y + map_h + tick_len + label_gap;
    const int footer_y = std::max(map_y + body_h, x_label_y + kLineHeight) + 12;
    const int width = margin * 2 + content_w;
    const int height = footer_y + 4 * kLineHeight + margin;
    Canvas canvas(width, height);

    for (std::size_t i = 0; i < title_lines.size(); ++i)
        draw_text(canvas, margin, margin + static_cast<int>(i) * kLineHeight, title_lines[i], kInk);
    for (int y = 0; y < map_h; ++y)
        for (int x = 0; x < map_w; ++x) canvas.set(map_x + x, map_y + y, pixel(x, y));
    canvas.frame(map_x, map_y, map_w, map_h, kFrame);
    for (const auto& [px, label] : x_ticks) {
        canvas.fill(map_x + px, map_y + map_h + 1, 1, tick_len, kInk);
        const int w = text_width(label);
        draw_text(canvas, std::clamp(map_x + px - w / 2, 0, width - w), x_label_y, label, kInk);
    }
    for (const auto& [py, label] : y_ticks) {
        canvas.fill(map_x - 1 - tick_len, map_y + py, tick_len, 1, kInk);
        if (py > map_h - glyph_h) continue;  // the label would meet the eastings' row
        const int ty = std::clamp(map_y + py - glyph_h / 2, map_y - glyph_h / 2, map_y + map_h - glyph_h / 2);
        draw_text(canvas, map_x - 1 - tick_len - label_gap - text_width(label), ty, label, kInk);
    }
    side.draw(canvas, map_x + map_w + panel_gap, map_y, body_h);

    // Scale bar: a round distance of about a quarter of the map width.
    const double bar_m = nice_step(width_m / 4, 1);
    const int bar_px = std::max(1, static_cast<int>(std::lround(bar_m / metres_per_px)));
    const int sy = footer_y + glyph_h / 2;
    canvas.fill(map_x, sy, bar_px, 3, kInk);
    canvas.fill(map_x, sy - 5, 2, 13, kInk);
    canvas.fill(map_x + bar_px - 2, sy - 5, 2, 13, kInk);
    int x = map_x + bar_px + 10;
    x += draw_text(canvas, x, footer_y, format_distance(bar_m), kInk) + 30;
    // North arrow: the map is north-up in the scene CRS, so the arrow points to grid north (true north differs by the
    // meridian convergence, summary.json frame.meridian_convergence_deg).
    const int arrow_h = 2 * kLineHeight - 4, ax = x + 7, ay = footer_y;
    canvas.fill(ax - 1, ay + 8, 3, arrow_h - 8, kInk);
    for (int i = 0; i < 10; ++i) canvas.fill(ax - i / 2, ay + i, 1 + 2 * (i / 2), 1, kInk);
    draw_text(canvas, ax + 12, ay, "N", kInk);
    draw_text(canvas, ax + 12, ay + kLineHeight, "grid north", kNote);

    // Note: grid size, the axes and the swatches.
    char note[200];
    std::snprintf(note, sizeof note, "%g m cells, %d × %d; ticks: scene CRS [m]", g.spacing_m,
                  g.cols, g.rows);
    int ny = footer_y + 2 * kLineHeight;
    draw_text(canvas, map_x, ny, note, kNote);
    ny += kLineHeight;
    x = map_x;
    for (const Swatch& s : swatches) {
        canvas.fill(x, ny, glyph_h, glyph_h, s.colour);
        canvas.frame(x, ny, glyph_h, glyph_h, kFrame);
        x += glyph_h + 6 + draw_text(canvas, x + glyph_h + 6, ny, s.label, kNote) + 16;
    }
    encode_png(path, canvas);
}

void check_grid(const geo::RasterGrid& grid, const std::vector<float>& values) {
    const std::size_t n = static_cast<std::size_t>(std::max(grid.cols, 0)) * static_cast<std::size_t>(std::max(grid.rows, 0));
    UMBRA_CHECK(grid.cols > 0 && grid.rows > 0 && values.size() == n,
                "coverage grid must be non-empty with cols*rows values in the band");
}

}  // namespace

std::pair<double, double> coverage_png_range(const geo::RasterGrid& grid, const OutputConfig& output) {
    if (!output.png_auto_range) return {output.png_min_db, output.png_max_db};
    return auto_range(grid.band("path_gain_db").values, true);
}

std::vector<ColourStop> colour_scale_stops(double min_value, double max_value) {
    std::vector<ColourStop> stops;
    for (int i = 0; i <= 10; ++i) stops.push_back({min_value + (max_value - min_value) * i / 10.0, viridis(i / 10.0)});
    return stops;
}

void write_coverage_png(const std::string& path, const geo::RasterGrid& grid, const std::string& title, double min_db,
                        double max_db) {
    write_band_png(path, grid, grid.band("path_gain_db").values, title.empty() ? "path gain" : title, "dB", min_db,
                   max_db, "no path");
}

std::pair<double, double> band_png_range(const std::vector<const std::vector<float>*>& bands) {
    std::vector<float> all;
    for (const auto* b : bands) all.insert(all.end(), b->begin(), b->end());
    return auto_range(all, true);
}

void write_band_png(const std::string& path, const geo::RasterGrid& grid, const std::vector<float>& values,
                    const std::string& title, const std::string& unit, double min_db, double max_db,
                    const std::string& no_path_label) {
    internal::write_scalar_map(path, grid, values, title, unit, min_db, max_db, no_path_label, false);
}

void internal::write_scalar_map(const std::string& path, const geo::RasterGrid& grid, const std::vector<float>& values,
                                const std::string& title, const std::string& unit, double min_db, double max_db,
                                const std::string& no_path_label, bool reverse) {
    check_grid(grid, values);
    if (!(std::isfinite(min_db) && std::isfinite(max_db)) || min_db > max_db)
        throw InputError(path, "colour range [" + format_tick(min_db, 0.01) + ", " + format_tick(max_db, 0.01) +
                                   "] " + unit + " is not an interval min <= max");
    const bool none_value = !no_path_label.empty();
    const std::vector<float> v = none_value ? with_none(grid, values) : values;
    if (min_db == max_db) std::tie(min_db, max_db) = auto_range(v, none_value);
    const MapImage map = resample(grid, v, none_value);
    const auto colour = [&](double t) { return viridis(reverse ? 1.0 - t : t); };

    constexpr int bar_w = 22, tick_len = 5, label_gap = 4, min_bar_h = 220;
    const double step = nice_step(max_db - min_db, 6);
    std::vector<double> ticks;
    for (double t = std::ceil(min_db / step - 1e-9) * step; t <= max_db + step * 1e-9; t += step) ticks.push_back(t);
    int label_w = text_width(unit);
    for (double t : ticks) label_w = std::max(label_w, text_width(format_tick(t, step)));
    // The bar leaves room at both ends for the triangles that mark values beyond its range (as matplotlib's
    // "extend"), so that a clipped shadow is not mistaken for the bottom of the scale.
    constexpr int tri_h = 14, tri_gap = 3;
    bool below = false, above = false;
    for (float x : v)
        if (std::isfinite(x)) below |= x < min_db, above |= x > max_db;
    SidePanel side;
    side.width = bar_w + tick_len + label_gap + label_w;
    side.min_h = min_bar_h + 2 * (tri_h + tri_gap);
    side.draw = [&](Canvas& canvas, int bar_x, int top, int h) {
        const int bar_h = h - 2 * (tri_h + tri_gap), bar_y = top + tri_h + tri_gap;
        for (int y = 0; y < bar_h; ++y)
            canvas.fill(bar_x, bar_y + y, bar_w, 1, colour(1.0 - static_cast<double>(y) / (bar_h - 1)));
        canvas.frame(bar_x, bar_y, bar_w, bar_h, kFrame);
        const auto triangle = [&](int base_y, int dir, const Rgb& c) {  // dir −1: apex up, +1: apex down
            for (int i = 0; i < tri_h; ++i) {
                const int half = static_cast<int>(std::lround((bar_w / 2.0) * (tri_h - i) / tri_h));
                const int y = base_y + dir * i, x0 = bar_x + bar_w / 2 - half, w = 2 * half;
                canvas.fill(x0, y, w, 1, c);
                canvas.set(x0 - 1, y, kFrame), canvas.set(x0 + w, y, kFrame);
            }
            canvas.fill(bar_x + bar_w / 2 - 1, base_y + dir * tri_h, 2, 1, kFrame);
        };
        if (above) triangle(bar_y - tri_gap, -1, colour(1));
        if (below) triangle(bar_y + bar_h + tri_gap - 1, +1, colour(0));
        const int glyph_h = internal::kCapHeight * kTextScale;  // centre labels on the digits, not the descenders
        draw_text(canvas, bar_x, top - kLineHeight - 4, unit, kInk);
        for (double t : ticks) {
            const int y = bar_y + static_cast<int>(std::lround((max_db - t) / (max_db - min_db) * (bar_h - 1)));
            canvas.fill(bar_x + bar_w, y, tick_len, 1, kInk);
            const int ty = std::clamp(y - glyph_h / 2, bar_y - glyph_h / 2, bar_y + bar_h - glyph_h / 2);
            draw_text(canvas, bar_x + bar_w + tick_len + label_gap, ty, format_tick(t, step), kInk);
        }
    };
    std::vector<Swatch> swatches{{kNoDataGrey, "no receiver"}};
    if (none_value) swatches.push_back({kNoPathWhite, no_path_label});
    compose_map(path, grid, title, map.width, map.height, map.metres_per_px,
                [&](int x, int y) {
                    const float d = map.db[static_cast<std::size_t>(y) * map.width + x];
                    return std::isfinite(d) ? colour((d - min_db) / (max_db - min_db))
                           : d < 0          ? kNoPathWhite  // −inf: no path of this kind (resample)
                                            : kNoDataGrey;
                },
                side, swatches);
}

const std::vector<std::array<std::uint8_t, 3>>& path_category_colours() {
    // LOS yellow, reflected only blue, diffracted orange, no path dark grey: apart for colour-blind readers too
    // (Okabe & Ito 2008 palette).
    static const std::vector<std::array<std::uint8_t, 3>> colours{
        {240, 228, 66}, {0, 114, 178}, {230, 159, 0}, {60, 60, 60}};
    return colours;
}

void write_category_png(const std::string& path, const geo::RasterGrid& grid, const std::vector<float>& codes,
                        const std::vector<std::string>& names, const std::vector<std::array<std::uint8_t, 3>>& colours,
                        const std::string& title) {
    check_grid(grid, codes);
    UMBRA_CHECK(!names.empty() && names.size() == colours.size(), "a category map needs one colour per name");
    // The same integer scaling as the value maps; a reduced block takes its most frequent category.
    const MapImage m = resample(grid, std::vector<float>(codes.size(), 0.0f), false);
    const int k_up = std::max(1, m.width / grid.cols), k_down = std::max(1, (grid.cols + m.width - 1) / m.width);
    std::vector<int> img(static_cast<std::size_t>(m.width) * m.height, -1);
    std::vector<std::size_t> count(names.size());
    for (int y = 0; y < m.height; ++y)
        for (int x = 0; x < m.width; ++x) {
            std::fill(count.begin(), count.end(), 0);
            const int r0 = m.width >= grid.cols ? y / k_up : y * k_down, c0 = m.width >= grid.cols ? x / k_up : x * k_down;
            const int span = m.width >= grid.cols ? 1 : k_down;
            for (int r = r0; r < std::min(grid.rows, r0 + span); ++r)
                for (int c = c0; c < std::min(grid.cols, c0 + span); ++c) {
                    const float v = codes[static_cast<std::size_t>(r) * grid.cols + c];
                    if (std::isfinite(v) && v >= 0 && v < float(names.size())) ++count[static_cast<std::size_t>(v)];
                }
            const auto best = std::max_element(count.begin(), count.end());
            if (*best > 0) img[static_cast<std::size_t>(y) * m.width + x] = static_cast<int>(best - count.begin());
        }
    std::vector<std::size_t> totals(names.size());
    for (float v : codes)
        if (std::isfinite(v) && v >= 0 && v < float(names.size())) ++totals[static_cast<std::size_t>(v)];
    std::size_t all = 0;
    for (std::size_t t : totals) all += t;
    std::vector<std::string> labels;
    int label_w = 0;
    for (std::size_t i = 0; i < names.size(); ++i) {
        char pct[32];
        std::snprintf(pct, sizeof pct, " (%.1f %%)", all ? 100.0 * double(totals[i]) / double(all) : 0.0);
        labels.push_back(names[i] + pct);
        label_w = std::max(label_w, text_width(labels.back()));
    }
    const int box = internal::kCapHeight * kTextScale + 4;
    SidePanel side;
    side.width = box + 8 + label_w;
    side.min_h = static_cast<int>(names.size()) * (kLineHeight + 6);
    side.draw = [&](Canvas& canvas, int x, int top, int) {
        for (std::size_t i = 0; i < names.size(); ++i) {
            const int y = top + static_cast<int>(i) * (kLineHeight + 6);
            canvas.fill(x, y, box, box, colours[i]);
            canvas.frame(x, y, box, box, kFrame);
            draw_text(canvas, x + box + 8, y + 2, labels[i], kInk);
        }
    };
    compose_map(path, grid, title, m.width, m.height, m.metres_per_px,
                [&](int x, int y) {
                    const int c = img[static_cast<std::size_t>(y) * m.width + x];
                    return c >= 0 ? Rgb(colours[static_cast<std::size_t>(c)]) : kNoDataGrey;
                },
                side, {{kNoDataGrey, "no receiver"}});
}

}  // namespace umbra::scenarios
