// Footprint benchmark: one circular footprint of n vertices joined to a flat terrain (validation, union, placement,
// terrain cut, extrusion), n doubling; CPU seconds (median of repeats) and the ratio t / (n log2 n) normalised to the
// smallest n, measured in the same run: a flat ratio is n log n, a doubling one is quadratic.
//   build/bench/umbra_bench_footprint            n = 10k, 20k, 40k, 80k, 160k (3 repeats up to 40k, then 1)
//   build/bench/umbra_bench_footprint --quick    n = 10k, 20k, 40k (1 repeat)
//   build/bench/umbra_bench_footprint --n N      one circle of N vertices
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "umbra/base/constants.hpp"
#include "umbra/base/geometry2d.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/terrain.hpp"
#include "support/circle_footprint.hpp"
#include "timing.hpp"

using namespace umbra;
using namespace umbra::modeling;
using umbra::bench::cpu_s;
using umbra::bench::median;

namespace {

// A circle of radius 3 km around the grid's centre, `n` vertices, counter-clockwise, 12 m high.
geo::Footprint circle(const geo::ElevationGrid& g, std::size_t n) {
    geo::Footprint f;
    f.id = "circle";
    f.height_m = 12;
    f.rings = {test::circle_ring(g.origin_x + 4000.3, g.origin_y - 4000.7, 3000.0, n)};
    return f;
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<std::size_t> sizes = {10000, 20000, 40000, 80000, 160000};
    bool quick = false;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--quick")) {
            quick = true;
            sizes = {10000, 20000, 40000};
        } else if (!std::strcmp(argv[i], "--n") && i + 1 < argc) {
            sizes = {std::size_t(std::atol(argv[++i]))};
        } else {
            std::fprintf(stderr, "usage: umbra_bench_footprint [--quick | --n N]\n");
            return 2;
        }
    }
    const geo::ElevationGrid grid = test::flat_circle_grid();
    const Vec3 origin{grid.origin_x + 4000, grid.origin_y - 4000, 0};
    const TerrainMesh terrain = facet_grid(grid, origin);
    std::printf("%10s %12s %14s %12s %10s %12s\n", "vertices", "join_cpu_s", "ratio_nlogn", "ratio_n2", "buildings",
                "area_m2");
    double base_t = 0, base_nlogn = 0, base_n2 = 0;
    for (std::size_t n : sizes) {
        const geo::Footprint f = circle(grid, n);
        const int repeats = quick || n > 40000 ? 1 : 3;
        std::vector<double> t;
        std::size_t placed = 0;
        double area = 0;
        for (int k = 0; k < repeats; ++k) {
            const double t0 = cpu_s();
            const JoinResult j = join_buildings(terrain, grid, {f}, JoinOptions{}, true);
            t.push_back(cpu_s() - t0);
            placed = j.buildings.size();
            area = 0;
            if (placed)
                for (const auto& r : j.buildings[0].rings) area += signed_area(r);
        }
        const double tm = median(t), nlogn = double(n) * std::log2(double(n)), n2 = double(n) * double(n);
        if (base_t == 0) base_t = tm, base_nlogn = nlogn, base_n2 = n2;
        std::printf("%10zu %12.3f %14.2f %12.3f %10zu %12.1f\n", n, tm, (tm / base_t) / (nlogn / base_nlogn),
                    (tm / base_t) / (n2 / base_n2), placed, area);
        std::fflush(stdout);
    }
    std::printf("ratio_nlogn: time / (n log2 n), 1 at the first n (flat: n log n); ratio_n2: time / n^2 (flat: "
                "quadratic). Exact circle area pi r^2 = %.1f m2 (the polygon's is slightly less).\n",
                umbra::pi * 3000.0 * 3000.0);
    return 0;
}
