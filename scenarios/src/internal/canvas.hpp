// A small RGB canvas for umbra's plots: pixels, boxes, lines, discs, text in the embedded 5×7 font, and PNG encoding
// (GDAL's PNG driver, written atomically). Shared by the coverage map (png.cpp) and the GNSS plots (gnss_plots.cpp).
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "umbra/base/constants.hpp"

namespace umbra::scenarios::internal {

using Rgb = std::array<std::uint8_t, 3>;
constexpr int kTextScale = 2;  // 5×7 glyphs drawn at 10×14 px

struct Canvas {
    int width, height;
    std::vector<std::uint8_t> rgb;
    Canvas(int w, int h) : width(w), height(h), rgb(std::size_t(w) * std::size_t(h) * 3, 255) {}
    void set(int x, int y, const Rgb& c) {
        if (x < 0 || y < 0 || x >= width || y >= height) return;
        std::uint8_t* p = &rgb[(std::size_t(y) * std::size_t(width) + std::size_t(x)) * 3];
        p[0] = c[0], p[1] = c[1], p[2] = c[2];
    }
    void fill(int x0, int y0, int w, int h, const Rgb& c) {
        for (int y = y0; y < y0 + h; ++y)
            for (int x = x0; x < x0 + w; ++x) set(x, y, c);
    }
    void frame(int x0, int y0, int w, int h, const Rgb& c) {  // 1-px outline just outside the box
        fill(x0 - 1, y0 - 1, w + 2, 1, c);
        fill(x0 - 1, y0 + h, w + 2, 1, c);
        fill(x0 - 1, y0, 1, h, c);
        fill(x0 + w, y0, 1, h, c);
    }
    void disc(double cx, double cy, double r, const Rgb& c) {
        for (int y = int(std::floor(cy - r)); y <= int(std::ceil(cy + r)); ++y)
            for (int x = int(std::floor(cx - r)); x <= int(std::ceil(cx + r)); ++x)
                if ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r) set(x, y, c);
    }
    void line(double x0, double y0, double x1, double y1, const Rgb& c, double width = 1.0) {
        const double len = std::hypot(x1 - x0, y1 - y0);
        const int steps = std::max(1, int(std::ceil(len * 2)));
        for (int i = 0; i <= steps; ++i) {
            const double t = double(i) / steps;
            const double x = x0 + t * (x1 - x0), y = y0 + t * (y1 - y0);
            if (width <= 1.0) set(int(std::lround(x)), int(std::lround(y)), c);
            else disc(x, y, width / 2, c);
        }
    }
    void circle(double cx, double cy, double r, const Rgb& c) {
        const int steps = std::max(16, int(r * 8));
        for (int i = 0; i < steps; ++i) {
            const double a = two_pi * i / steps;
            set(int(std::lround(cx + r * std::cos(a))), int(std::lround(cy + r * std::sin(a))), c);
        }
    }
};

/// Width in px of `text` drawn at `scale`.
int text_width(const std::string& text, int scale = kTextScale);
/// Draws `text` with its top-left corner at (x, y); returns the width drawn.
int draw_text(Canvas& c, int x, int y, const std::string& text, const Rgb& colour, int scale = kTextScale);
/// Splits `text` into lines no wider than `max_width` px at `scale`, at spaces; a single word wider than that stays
/// whole on its own line.
std::vector<std::string> wrap_text(const std::string& text, int max_width, int scale = kTextScale);
/// Encodes the canvas as an RGB PNG at `path`, atomically. Throws InputError naming the path on failure.
void encode_png(const std::string& path, const Canvas& canvas);

}  // namespace umbra::scenarios::internal
