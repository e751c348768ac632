// libFuzzer harness: building footprint rings (as read from a vector file, already in the scene CRS) through the
// ring validator, the grouping and CGAL block union, the terrain cut and the extrusion (join_buildings), on a small
// fuzzed terrain. A footprint that cannot be used must be rejected with a reason (or InputError when failing on bad
// buildings); the joined scene must pass the mesh check the scene pipeline applies (a 2-manifold without
// T-junctions or degenerate triangles), as join_buildings promises for the footprints it keeps.
//
// Input layout (FuzzedDataProvider): terrain parameters, then footprints: ring count, vertex count, vertices as
// 16-bit lattice coordinates over the terrain (plus a margin outside it) or, when a mode bit says so, raw doubles
// (NaN, infinities, 1e300 ...), then the height.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <fuzzer/FuzzedDataProvider.h>

#include "fuzz_common.hpp"
#include "umbra/geo/footprints.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/mesh_checks.hpp"
#include "umbra/modeling/terrain.hpp"

namespace {

constexpr int k_nodes = 17;            // terrain nodes per axis
constexpr double k_cell_m = 5.0;       // terrain cell
constexpr double k_x0 = 500000.0;      // UTM-like scene coordinates: top-left corner of the grid
constexpr double k_y0 = 5500000.0;
constexpr double k_extent_m = (k_nodes - 1) * k_cell_m;

double coordinate(FuzzedDataProvider& in, bool raw, double low) {
    if (raw) return in.ConsumeFloatingPoint<double>();
    // A lattice of 16-bit steps over the grid and 10 m beyond each side.
    const double t = in.ConsumeIntegral<std::uint16_t>() / 65535.0;
    return low - 10.0 + t * (k_extent_m + 20.0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    FuzzedDataProvider in(data, size);

    umbra::geo::ElevationGrid grid;
    grid.cols = grid.rows = k_nodes;
    grid.origin_x = k_x0 - 0.5 * k_cell_m;
    grid.origin_y = k_y0 + 0.5 * k_cell_m;
    grid.cell_dx = grid.cell_dy = k_cell_m;
    grid.source = "fuzz-terrain.asc";
    const double base_m = in.ConsumeFloatingPointInRange<double>(-100.0, 3000.0);
    const double slope_x = in.ConsumeFloatingPointInRange<double>(-1.0, 1.0);
    const double slope_y = in.ConsumeFloatingPointInRange<double>(-1.0, 1.0);
    const std::uint8_t void_node = in.ConsumeIntegral<std::uint8_t>();  // one NoData node (or none: >= 17*17)
    grid.height_m.resize(std::size_t(k_nodes) * k_nodes);
    grid.valid.assign(grid.height_m.size(), 1);
    for (int r = 0; r < k_nodes; ++r)
        for (int c = 0; c < k_nodes; ++c)
            grid.height_m[grid.index(c, r)] = base_m + slope_x * c * k_cell_m + slope_y * r * k_cell_m;
    if (void_node < grid.valid.size()) grid.valid[void_node] = 0;

    const std::uint8_t options_bits = in.ConsumeIntegral<std::uint8_t>();
    umbra::modeling::JoinOptions options;
    options.clip_to_terrain = (options_bits & 1) == 0;
    const bool fail_on_bad_building = (options_bits & 2) != 0;

    std::vector<umbra::geo::Footprint> footprints;
    const int count = in.ConsumeIntegralInRange<int>(1, 8);
    for (int f = 0; f < count && in.remaining_bytes() > 0; ++f) {
        umbra::geo::Footprint fp;
        fp.id = std::to_string(f + 1);
        fp.source = "fuzz-footprints.geojson";
        fp.height_source = "attribute height";
        const std::uint8_t mode = in.ConsumeIntegral<std::uint8_t>();
        const int rings = 1 + (mode & 3);
        for (int k = 0; k < rings; ++k) {
            umbra::geo::Ring ring;
            const int n = in.ConsumeIntegralInRange<int>(0, 64);
            for (int i = 0; i < n; ++i) {
                const bool raw = (mode & 0x80) && in.ConsumeIntegral<std::uint8_t>() == 0xff;
                const double x = coordinate(in, raw, k_x0);
                const double y = coordinate(in, raw, k_y0 - k_extent_m);
                ring.push_back({x, y});
            }
            fp.rings.push_back(std::move(ring));
        }
        fp.height_m = (mode & 0x40) ? in.ConsumeFloatingPoint<double>()
                                    : in.ConsumeFloatingPointInRange<double>(0.5, 60.0);
        if ((mode & 0x30) == 0x30) fp.problem = "attribute height = \"tall\" is not a number";
        footprints.push_back(std::move(fp));
    }

    umbra::fuzz::input_errors_only([&] {
        const umbra::Vec3 origin{k_x0 + 0.5 * k_extent_m, k_y0 - 0.5 * k_extent_m, 0.0};
        const umbra::modeling::TerrainMesh terrain = umbra::modeling::facet_grid(grid, origin);
        const umbra::modeling::JoinResult joined =
            umbra::modeling::join_buildings(terrain, grid, footprints, options, fail_on_bad_building);
        const umbra::modeling::MeshReport report = umbra::modeling::check_mesh(joined.mesh);
        if (!report.ok())
            umbra::fuzz::finding("joined scene fails the mesh check: " +
                                 (report.problems.empty() ? std::string("?") : report.problems.front()) +
                                 (joined.diagnostics.empty() ? "" : " (diagnostics: " + joined.diagnostics.front() + ")"));
    });
    return 0;
}
