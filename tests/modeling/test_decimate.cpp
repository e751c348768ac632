// Decimation (thesis Algorithms 6–8): watertight, no T-junction, vertical error within the bound at every DEM node.
#include <catch2/catch.hpp>

#include <chrono>
#include <random>

#include "modeling/fixtures.hpp"
#include "umbra/geo/error.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/decimate.hpp"
#include "umbra/modeling/mesh_checks.hpp"
#include "umbra/modeling/terrain.hpp"

using namespace umbra;
using namespace umbra::modeling;
using umbra::test::footprint;
using umbra::test::make_grid;
using umbra::test::origin_of;
using umbra::test::rect;

namespace {

// Independent measure: for every valid node, the surface over it (brute force over terrain triangles).
double brute_max_vertical_error(const TriangleMesh& m, const geo::ElevationGrid& g, const TriangleMesh& source) {
    double worst = 0;
    auto height = [](const TriangleMesh& mesh, double x, double y, double& z) {
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
            if (mesh.kind[t] != SurfaceKind::terrain) continue;
            const auto& tri = mesh.triangles[t];
            const Vec3 a = mesh.vertices[tri[0]], b = mesh.vertices[tri[1]], c = mesh.vertices[tri[2]];
            const double det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
            const double l1 = ((x - a.x) * (c.y - a.y) - (c.x - a.x) * (y - a.y)) / det;
            const double l2 = ((b.x - a.x) * (y - a.y) - (x - a.x) * (b.y - a.y)) / det;
            if (l1 >= -1e-9 && l2 >= -1e-9 && l1 + l2 <= 1 + 1e-9) {
                z = a.z + l1 * (b.z - a.z) + l2 * (c.z - a.z);
                return true;
            }
        }
        return false;
    };
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            if (!g.is_valid(c, r)) continue;
            const double x = g.node_x(c) - m.origin.x, y = g.node_y(r) - m.origin.y;
            double z0, z1;
            if (!height(source, x, y, z0)) continue;  // under a building
            if (!height(m, x, y, z1)) return 1e300;   // a hole in the decimated terrain
            worst = std::max(worst, std::abs(z1 - g.height_m[g.index(c, r)]));
        }
    return worst;
}

void require_clean(const TriangleMesh& m, std::size_t loops) {
    const MeshReport r = check_mesh(m);
    INFO((r.problems.empty() ? std::string() : r.problems.front()));
    CHECK(r.ok());
    CHECK(r.t_junctions == 0);
    CHECK(r.non_manifold_edges == 0);
    CHECK(r.inconsistent_edges == 0);
    CHECK(r.boundary_loops == loops);
    CHECK(r.unreferenced_vertices == 0);
}

}  // namespace

TEST_CASE("a planar ramp with a courtyard block decimates to a handful of polygons", "[modeling][decimate]") {
    const auto grid = make_grid(21, 21, 1.0, 1.0, [](double x, double y) { return 5 + 0.1 * x + 0.05 * y; });
    const Vec3 o = origin_of(grid);
    const TerrainMesh t = facet_grid(grid, o);
    const auto fp = footprint("b", {rect(5.3, -14.7, 14.6, -5.2), rect(8.3, -11.6, 11.7, -8.4, false)}, 9.0, o);
    const JoinResult j = join_buildings(t, grid, {fp}, JoinOptions{}, true);
    REQUIRE(j.buildings.size() == 1);
    DecimateOptions opt;
    opt.max_vertical_error_m = 0.1;
    const DecimateResult d = decimate(j.mesh, opt, &grid);
    CHECK(d.triangles_before == j.mesh.triangle_count());
    CHECK(d.triangles_after == d.mesh.triangle_count());
    // Terrain (1 polygon with a hole), courtyard terrain, roof with a hole, 4 + 4 walls.
    CHECK(d.polygons == 11);
    CHECK(d.contours == 13);
    CHECK(d.kept_polygons == 0);
    CHECK(d.triangles_after < d.triangles_before / 10);
    CHECK(d.max_vertical_error_m < 1e-9);
    require_clean(d.mesh, 1);
    CHECK(brute_max_vertical_error(d.mesh, grid, j.mesh) < 1e-9);
    for (std::size_t i = 0; i < d.mesh.triangle_count(); ++i)
        if (d.mesh.kind[i] != SurfaceKind::wall) CHECK(d.mesh.normal(i).z > 0);
}

TEST_CASE("rough terrain with voids and buildings: the bound holds at every node", "[modeling][decimate]") {
    std::mt19937 rng(11);
    std::normal_distribution<double> noise(0, 0.15);
    const auto grid = make_grid(
        40, 36, 2.0, 1.5,
        [&](double x, double y) { return 20 + 3 * std::sin(0.08 * x) * std::cos(0.1 * y) + noise(rng); },
        {{10, 10}, {11, 10}, {25, 20}, {0, 0}, {39, 35}});
    const Vec3 o = origin_of(grid);
    const TerrainMesh t = facet_grid(grid, o);
    std::vector<geo::Footprint> fps{footprint("a", {rect(30.3, -20.2, 41.1, -12.7)}, 8, o),
                                    footprint("b", {rect(41.1, -20.2, 47.7, -12.7)}, 12, o),
                                    footprint("c", {rect(50.4, -40.3, 61.2, -31.9)}, 6, o)};
    const JoinResult j = join_buildings(t, grid, fps, JoinOptions{}, true);
    const MeshReport before = check_mesh(j.mesh);
    for (double bound : {0.05, 0.3, 1.0}) {
        for (double grade : {0.0, 0.5, 1.0}) {
            DecimateOptions opt;
            opt.max_vertical_error_m = bound;
            opt.merge_grade = grade;
            const DecimateResult d = decimate(j.mesh, opt, &grid);
            INFO("bound " << bound << " grade " << grade << ": kept " << d.kept_polygons << " raw " << d.raw_boundary_polygons << " passes " << d.passes << " " << d.triangles_before << " -> " << d.polygons
                          << " polygons / " << d.contours << " contours -> " << d.triangles_after);
            CHECK(d.max_vertical_error_m <= bound * (1 + 1e-9));
            CHECK(brute_max_vertical_error(d.mesh, grid, j.mesh) <= bound * (1 + 1e-9) + 1e-9);
            require_clean(d.mesh, before.boundary_loops);
            CHECK(d.triangles_after <= d.triangles_before);
            if (grade > 0 && bound >= 1.0) CHECK(d.triangles_after < d.triangles_before / 2);
        }
    }
}

TEST_CASE("decimation options are validated", "[modeling][decimate]") {
    const auto grid = make_grid(3, 3, 1.0, 1.0, [](double, double) { return 0.0; });
    const TerrainMesh t = facet_grid(grid, origin_of(grid));
    DecimateOptions bad;
    bad.merge_grade = 1.5;
    CHECK_THROWS_WITH(decimate(t.mesh, bad), Catch::Contains("merge_grade = 1.5"));
    bad.merge_grade = 0.5;
    bad.max_vertical_error_m = 0;
    CHECK_THROWS_WITH(decimate(t.mesh, bad), Catch::Contains("max_vertical_error_m = 0"));
}

TEST_CASE("greedy-insertion TIN meets its bound", "[modeling][decimate]") {
    std::mt19937 rng(3);
    std::normal_distribution<double> noise(0, 0.2);
    const auto grid = make_grid(50, 40, 1.0, 1.0, [&](double x, double y) { return 0.02 * x * x + 0.1 * y + noise(rng); });
    const Vec3 o = origin_of(grid);
    const TriangleMesh tin = greedy_insertion_tin(grid, o, 0.25);
    const MeshReport r = check_mesh(tin);
    CHECK(r.ok());
    CHECK(r.boundary_loops == 1);
    CHECK(tin.triangle_count() < 2 * 49 * 39);
    const TerrainMesh t = facet_grid(grid, o);
    CHECK(brute_max_vertical_error(tin, grid, t.mesh) <= 0.25 + 1e-9);
}
