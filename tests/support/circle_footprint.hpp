// The large-footprint case shared by tests/modeling/test_footprint_scale.cpp and bench/footprint.cpp: a flat grid
// and a circular outline of n vertices on it.
#pragma once
#include <cmath>
#include <cstddef>
#include <vector>

#include "umbra/base/constants.hpp"
#include "umbra/base/geometry2d.hpp"
#include "umbra/geo/raster.hpp"

namespace umbra::test {

/// 81 x 81 nodes of 100 m (8 km square) at x0 = 500000, y0 = 5000000, flat at 20 m. A circle of radius 3 km on it:
/// with 100k vertices a chord over two edges passes 5.9e-6 m from the vertex it skips, above check_mesh's 1e-6 m
/// T-junction tolerance (at 300 m it would be 5.9e-7 m: the roof would read as T-junctions however it is made).
inline geo::ElevationGrid flat_circle_grid() {
    geo::ElevationGrid g;
    g.cols = g.rows = 81;
    g.cell_dx = g.cell_dy = 100.0;
    g.origin_x = 500000, g.origin_y = 5000000;
    g.height_m.assign(std::size_t(g.cols) * std::size_t(g.rows), 20.0);
    g.valid.assign(g.height_m.size(), 1);
    g.source = "flat";
    return g;
}

/// `n` vertices on the circle of centre (cx, cy) and radius r, counter-clockwise (or clockwise: a courtyard).
inline Ring circle_ring(double cx, double cy, double r, std::size_t n, bool ccw = true) {
    Ring ring;
    for (std::size_t i = 0; i < n; ++i) {
        const double a = 2 * umbra::pi * double(i) / double(n) * (ccw ? 1 : -1);
        ring.push_back({cx + r * std::cos(a), cy + r * std::sin(a)});
    }
    return ring;
}

}  // namespace umbra::test
