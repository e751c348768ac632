// The colour map of every umbra map picture (coverage PNGs, GNSS layer maps).
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "internal/canvas.hpp"

namespace umbra::scenarios::internal {

/// Matplotlib's viridis (van der Walt & Smith, 2015) at t ∈ [0, 1] (clamped): the map's 11 samples at 0, 0.1, …, 1,
/// interpolated linearly in sRGB and rounded to the nearest 8-bit value.
inline Rgb viridis(double t) {
    static const Rgb stops[11] = {{68, 1, 84},    {72, 36, 117},  {65, 68, 135},  {53, 95, 141},
                                  {42, 120, 142}, {33, 145, 140}, {34, 168, 132}, {68, 191, 112},
                                  {122, 209, 81}, {189, 223, 38}, {253, 231, 37}};
    t = std::clamp(t, 0.0, 1.0) * 10.0;
    const int i = std::min(9, static_cast<int>(t));
    const double f = t - i;
    Rgb c;
    for (std::size_t k = 0; k < 3; ++k)
        c[k] = static_cast<std::uint8_t>(std::lround(stops[i][k] + f * (stops[i + 1][k] - stops[i][k])));
    return c;
}

}  // namespace umbra::scenarios::internal
