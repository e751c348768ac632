// Decimation of real OSM towns joined to noisy synthetic DEMs: the refinement must not crash, and every decimated
// scene must pass the certificate (watertight, manifold, surface bound).
#include <catch2/catch.hpp>

#include "support/epsg_wkt.hpp"

#include <cmath>
#include <random>
#include <string>

#include "fixtures.hpp"
#include "umbra/modeling/certificate.hpp"
#include "umbra/modeling/decimate.hpp"
#include "umbra/modeling/mesh_checks.hpp"

using namespace umbra;
using namespace umbra::modeling;
using umbra::test::wkt_of_epsg;

namespace {

struct Town {
    std::vector<geo::Footprint> footprints;
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;  // CRS bounding box of the outer rings
};

Town read_town(const std::string& file, int epsg) {
    geo::FootprintReadOptions fo;
    fo.target_crs_wkt = wkt_of_epsg(epsg);
    Town t;
    t.footprints = geo::read_footprints(std::string(UMBRA_SHARED_DATA_DIR) + "/osm-samples/" + file, fo);
    for (const auto& fp : t.footprints)
        for (const auto& p : fp.rings.at(0))
            t.x0 = std::min(t.x0, p.x), t.y0 = std::min(t.y0, p.y), t.x1 = std::max(t.x1, p.x), t.y1 = std::max(t.y1, p.y);
    return t;
}

// A DEM of `cell_m` cells over the town plus a 20 m margin: a gentle slope with a roll, plus white noise of
// `noise_m` (standard deviation) rounded to `quantum_m` (0: not rounded), from `seed`.
test::GridScene town_dem(const Town& t, double cell_m, double noise_m, double quantum_m, unsigned seed) {
    const double margin = 20;
    const int cols = int((t.x1 - t.x0 + 2 * margin) / cell_m) + 1, rows = int((t.y1 - t.y0 + 2 * margin) / cell_m) + 1;
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0, noise_m);
    std::vector<double> z(std::size_t(cols) * rows);
    for (auto& h : z) h = noise(rng);
    test::GridScene s;
    s.grid = test::make_grid(cols, rows, cell_m, cell_m, [&](double x, double y) {
        const int c = int(std::lround(x / cell_m)), r = int(std::lround(-y / cell_m));
        double h = 400 + 0.03 * x - 0.02 * y + 1.5 * std::sin(0.05 * x) * std::cos(0.04 * y) + z[std::size_t(r) * cols + c];
        if (quantum_m > 0) h = std::round(h / quantum_m) * quantum_m;
        return h;
    });
    s.grid.origin_x = std::floor(t.x0) - margin, s.grid.origin_y = std::ceil(t.y1) + margin;
    s.origin = test::origin_of(s.grid);
    s.terrain = facet_grid(s.grid, s.origin);
    return s;
}

// Decimates and checks the certificate: every invariant of the source mesh kept, the surface bound held.
void decimate_certified(const JoinResult& j, const geo::ElevationGrid& grid, double bound, double grade) {
    DecimateOptions opt;
    opt.max_vertical_error_m = bound;
    opt.merge_grade = grade;
    const DecimateResult d = decimate(j.mesh, opt, &grid);
    INFO("bound " << bound << " grade " << grade << ": " << d.triangles_before << " -> " << d.triangles_after
                  << ", kept " << d.kept_polygons << ", raw " << d.raw_boundary_polygons << ", passes " << d.passes);
    CHECK(d.triangles_after <= d.triangles_before);
    CHECK(d.max_vertical_error_m <= bound * (1 + 1e-9));
    CHECK(d.surface_max_vertical_error_m <= bound * (1 + 1e-9));
    const SceneCertificate c = certify_scene(d.mesh, j.buildings, &grid, &j.mesh, 1e-2);
    const MeshReport before = check_mesh(j.mesh);
    INFO((c.problems.empty() ? std::string() : c.problems.front()));
    CHECK(c.ok(bound));
    CHECK(c.mesh.non_manifold_vertices == 0);
    CHECK(c.mesh.non_manifold_edges == 0);
    CHECK(c.mesh.t_junctions == 0);
    CHECK(c.mesh.boundary_loops == before.boundary_loops);
    CHECK(c.mesh.euler_characteristic == before.euler_characteristic);
    CHECK(c.self_intersections == 0);
    REQUIRE(c.vertical);
    CHECK(c.vertical->uncovered == 0);
    CHECK(c.vertical->max_m <= bound * (1 + 1e-9));
    REQUIRE(c.vertical->surface_checked);
    CHECK(c.vertical->surface_max_m <= bound * (1 + 1e-9));
}

}  // namespace

// The crash reported in session 6 (a segfault in Refiner::scan): a terrain polygon's refinement made a source edge a
// constraint whose ends were both vertices already, one of them a ring vertex on the convex hull of the polygon's
// CDT, and then scanned that vertex's whole star, infinite faces included (an infinite face has no source vertex).
// This DEM (noise 0.2 m rounded to 0.1 m, seed 2) gives such a polygon in the first decimation at 0.1 m, grade 0.5.
TEST_CASE("OSM town on a noisy 1 m DEM: the first decimation (0.1 m, grade 0.5) refines without a crash and certifies",
          "[modeling][decimate][osm]") {
    const Town t = read_town("planet_10.068_48.135_10.071_48.137.osm", 32632);
    REQUIRE(t.footprints.size() > 20);
    const test::GridScene s = town_dem(t, 1.0, 0.2, 0.1, 2);
    const JoinResult j = test::join(s, t.footprints, {}, false);
    REQUIRE(j.buildings.size() > 10);
    decimate_certified(j, s.grid, 0.1, 0.5);
}

// The family around it: both OSM samples, several seeds, noise levels, quantizations, bounds and merge grades. Every
// decimation must finish and pass the certificate. (About 2 s per decimation, 144 per sample: hidden, run by hand
// after a change to the refinement, one sample per test case.)
static void certify_family(const char* file, int epsg) {
    const Town t = read_town(file, epsg);
    REQUIRE(t.footprints.size() > 20);
    for (double noise : {0.05, 0.2, 0.5, 1.0})
        for (double quantum : {0.0, 0.1, 1.0})
            for (unsigned seed = 1; seed <= 3; ++seed) {
                const test::GridScene s = town_dem(t, 1.0, noise, quantum, seed);
                const JoinResult j = test::join(s, t.footprints, {}, false);
                for (double bound : {0.1, 0.5})
                    for (double grade : {0.5, 1.0}) {
                        INFO(file << ": noise " << noise << ", quantum " << quantum << ", seed " << seed);
                        decimate_certified(j, s.grid, bound, grade);
                    }
            }
}

TEST_CASE("OSM town (Swabia sample) on noisy 1 m DEMs: every decimation of the family certifies",
          "[modeling][decimate][osm][.slow]") {
    certify_family("planet_10.068_48.135_10.071_48.137.osm", 32632);
}

TEST_CASE("OSM town (West Oakland sample) on noisy 1 m DEMs: every decimation of the family certifies",
          "[modeling][decimate][osm][.slow]") {
    certify_family("West-Oakland.osm.bz2", 32610);
}
