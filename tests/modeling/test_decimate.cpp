// Decimation (thesis Algorithms 6–8): watertight, no T-junction, vertical error within the bound at every DEM node.
#include <catch2/catch.hpp>

#include <chrono>
#include <random>
#include <set>

#include "modeling/fixtures.hpp"
#include "umbra/base/error.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/certificate.hpp"
#include "umbra/modeling/decimate.hpp"
#include "umbra/modeling/mesh_checks.hpp"
#include "umbra/modeling/terrain.hpp"
#include "umbra/geo/raster.hpp"
#include "internal/locate.hpp"

using namespace umbra;
using namespace umbra::modeling;
using umbra::test::footprint;
using umbra::test::make_grid;
using umbra::test::origin_of;
using umbra::test::rect;

namespace {

// Brute-force point location, written apart from the library's: the terrain triangle of `m` over (x, y) (every
// triangle tried) and the height there.
bool brute_height(const TriangleMesh& m, double x, double y, double& z) {
    for (std::size_t t = 0; t < m.triangles.size(); ++t) {
        if (m.kind[t] != SurfaceKind::terrain) continue;
        const Vec3 a = m.vertices[m.triangles[t][0]], b = m.vertices[m.triangles[t][1]], c = m.vertices[m.triangles[t][2]];
        const double det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
        if (!(std::abs(det) > 0)) continue;
        const double l1 = ((x - a.x) * (c.y - a.y) - (c.x - a.x) * (y - a.y)) / det;
        const double l2 = ((b.x - a.x) * (y - a.y) - (x - a.x) * (b.y - a.y)) / det;
        if (l1 >= -1e-9 && l2 >= -1e-9 && l1 + l2 <= 1 + 1e-9) {
            z = a.z + l1 * (b.z - a.z) + l2 * (c.z - a.z);
            return true;
        }
    }
    return false;
}

// Independent measure: for every valid node, the surface over it (brute force over terrain triangles).
double brute_max_vertical_error(const TriangleMesh& m, const geo::ElevationGrid& g, const TriangleMesh& source) {
    double worst = 0;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            if (!g.is_valid(c, r)) continue;
            const double x = g.node_x(c) - m.origin.x, y = g.node_y(r) - m.origin.y;
            double z0, z1;
            if (!brute_height(source, x, y, z0)) continue;  // under a building
            if (!brute_height(m, x, y, z1)) return 1e300;   // a hole in the decimated terrain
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

// Independent measure of the surface bound: the largest vertical distance from a point of the raw faceted terrain to
// the decimated terrain, over (1) every raw terrain vertex, (2) every crossing of a raw terrain edge with a decimated
// terrain edge (both heights interpolated along their own edges: no point location), (3) a dense barycentric
// sampling of every raw terrain triangle (15 points each). (1) and (2) with the decimated vertices (raw vertices) are
// the vertices of the overlay, where the maximum of a difference of two piecewise-linear functions is attained; (3)
// checks that claim. A raw point with no decimated terrain over it counts as infinite.
double brute_surface_error(const TriangleMesh& dec, const TriangleMesh& raw) {
    double worst = 0;
    auto at = [&](double x, double y, double z_raw) {
        double z;
        worst = std::max(worst, brute_height(dec, x, y, z) ? std::abs(z - z_raw) : 1e300);
    };
    using Edge = std::array<Vec3, 2>;
    auto edges_of = [](const TriangleMesh& m) {
        std::vector<Edge> e;
        for (std::size_t t = 0; t < m.triangles.size(); ++t)
            if (m.kind[t] == SurfaceKind::terrain)
                for (int k = 0; k < 3; ++k) e.push_back({m.vertices[m.triangles[t][k]], m.vertices[m.triangles[t][(k + 1) % 3]]});
        return e;
    };
    for (std::size_t t = 0; t < raw.triangles.size(); ++t) {
        if (raw.kind[t] != SurfaceKind::terrain) continue;
        const Vec3 a = raw.vertices[raw.triangles[t][0]], b = raw.vertices[raw.triangles[t][1]],
                   c = raw.vertices[raw.triangles[t][2]];
        const int n = 4;
        for (int i = 0; i <= n; ++i)
            for (int j = 0; i + j <= n; ++j) {
                const Vec3 p = a + (b - a) * (double(i) / n) + (c - a) * (double(j) / n);
                at(p.x, p.y, p.z);
            }
    }
    const std::vector<Edge> re = edges_of(raw), de = edges_of(dec);
    for (const auto& r : re)
        for (const auto& d : de) {
            const double ux = r[1].x - r[0].x, uy = r[1].y - r[0].y, vx = d[1].x - d[0].x, vy = d[1].y - d[0].y;
            const double den = ux * vy - uy * vx;
            if (std::abs(den) < 1e-12) continue;
            const double wx = d[0].x - r[0].x, wy = d[0].y - r[0].y;
            const double s = (wx * vy - wy * vx) / den, t = (wx * uy - wy * ux) / den;
            if (s < -1e-12 || s > 1 + 1e-12 || t < -1e-12 || t > 1 + 1e-12) continue;
            const double zr = r[0].z + s * (r[1].z - r[0].z), zd = d[0].z + t * (d[1].z - d[0].z);
            worst = std::max(worst, std::abs(zr - zd));
        }
    return worst;
}

// The certificate of a decimated scene against its source: every invariant the source has, kept.
void require_certified(const TriangleMesh& dec, const TriangleMesh& raw, const std::vector<PlacedBuilding>& buildings,
                       const geo::ElevationGrid& grid, double bound) {
    const SceneCertificate c = certify_scene(dec, buildings, &grid, &raw, 1e-2);
    const MeshReport before = check_mesh(raw);
    INFO((c.problems.empty() ? std::string() : c.problems.front()));
    CHECK(before.ok());
    CHECK(c.ok(bound));
    CHECK(c.mesh.non_manifold_vertices == 0);
    CHECK(c.mesh.non_manifold_edges == 0);
    CHECK(c.mesh.t_junctions == 0);
    CHECK(c.mesh.inconsistent_edges == 0);
    CHECK(c.mesh.degenerate_triangles == 0);
    CHECK(c.mesh.boundary_loops == before.boundary_loops);
    CHECK(c.mesh.euler_characteristic == before.euler_characteristic);
    CHECK(c.closed == (before.boundary_edges == 0));
    CHECK(c.self_intersections == 0);
    CHECK(c.faces_under_buildings == 0);
    REQUIRE(c.vertical);
    CHECK(c.vertical->uncovered == 0);
    CHECK(c.vertical->max_m <= bound * (1 + 1e-9));
    REQUIRE(c.vertical->surface_checked);
    CHECK(c.vertical->surface_max_m <= bound * (1 + 1e-9));
    CHECK(c.vertical->surface_max_m >= c.vertical->max_m - 1e-12);
    REQUIRE(c.hausdorff);
    CHECK(c.hausdorff->symmetric_m <= bound * (1 + 1e-9) + 1e-2);
}

// Decimates at several bounds: the certificate passes and the surface bound holds (library and brute force).
void decimate_and_certify(const TriangleMesh& raw, const std::vector<PlacedBuilding>& buildings,
                          const geo::ElevationGrid& grid, std::initializer_list<double> bounds) {
    for (double bound : bounds) {
        DecimateOptions opt;
        opt.max_vertical_error_m = bound;
        const DecimateResult d = decimate(raw, opt, &grid);
        INFO("bound " << bound << ": " << d.triangles_before << " -> " << d.triangles_after << ", kept "
                      << d.kept_polygons << ", raw " << d.raw_boundary_polygons << ", passes " << d.passes);
        require_certified(d.mesh, raw, buildings, grid, bound);
        CHECK(d.max_vertical_error_m <= bound * (1 + 1e-9));
        CHECK(d.surface_max_vertical_error_m <= bound * (1 + 1e-9));
        const double brute = brute_surface_error(d.mesh, raw);
        CHECK(brute <= bound * (1 + 1e-9) + 1e-9);
        CHECK(d.surface_max_vertical_error_m == Approx(brute).margin(1e-9));
        CHECK(d.triangles_after <= d.triangles_before);
    }
}

double rolling(double x, double y) { return 10 + 3 * std::sin(0.21 * x) * std::cos(0.17 * y) + 0.05 * x; }

}  // namespace

TEST_CASE("pinch vertices stay split: voids touching at one vertex, diagonally and at the border",
          "[modeling][decimate][pinch]") {
    // A NoData node removes the diamond of its four cut cells; two NoData nodes two columns (or rows) apart meet at
    // one vertex, and a NoData node one row from the border meets the border at one vertex.
    const std::vector<std::vector<std::pair<int, int>>> cases{
        {{8, 8}, {10, 8}},                                   // void–void, east–west
        {{8, 8}, {8, 10}},                                   // void–void, north–south
        {{8, 1}, {1, 8}, {22, 8}, {8, 16}},                  // void–border, on all four sides
        {{6, 6}, {8, 6}, {10, 6}, {10, 8}, {10, 10}, {8, 10}, {6, 10}, {6, 8}},  // a ring of voids: an island
        {{12, 8}, {14, 8}, {13, 7}, {13, 9}, {5, 1}},        // mixed
    };
    for (const auto& voids : cases) {
        const umbra::test::GridScene s = umbra::test::grid_scene(24, 18, 1.0, 1.0, rolling, voids);
        INFO("voids " << voids.size() << ", pinch copies " << s.terrain.pinch_vertices);
        REQUIRE(s.terrain.pinch_vertices > 0);
        decimate_and_certify(s.terrain.mesh, {}, s.grid, {0.05, 0.3, 1.0, 5.0});
    }
}

TEST_CASE("pinch vertices stay split next to buildings", "[modeling][decimate][pinch]") {
    const umbra::test::GridScene s =
        umbra::test::grid_scene(30, 24, 1.0, 1.0, rolling, {{10, 6}, {12, 6}, {20, 12}, {20, 14}, {4, 1}});
    REQUIRE(s.terrain.pinch_vertices > 0);
    const std::vector<geo::Footprint> fps{footprint("a", {rect(12.3, -12.2, 17.6, -7.4)}, 8, s.origin),
                                          footprint("b", {rect(21.2, -20.3, 26.4, -15.1)}, 5, s.origin)};
    const JoinResult j = umbra::test::join(s, fps);
    REQUIRE(j.buildings.size() == 2);
    decimate_and_certify(j.mesh, j.buildings, s.grid, {0.1, 0.5, 2.0});
}

TEST_CASE("random voids (property over seeds): every certificate property and the surface bound hold",
          "[modeling][decimate][pinch]") {
    std::size_t pinches = 0;
    for (unsigned seed = 1; seed <= 8; ++seed) {
        std::mt19937 rng(seed);
        std::uniform_int_distribution<int> col(0, 25), row(0, 21);
        std::normal_distribution<double> noise(0, 0.2);
        std::vector<std::pair<int, int>> voids;
        for (int k = 0; k < 30; ++k) voids.emplace_back(col(rng), row(rng));
        std::vector<double> z(26 * 22);
        for (auto& h : z) h = noise(rng);
        const umbra::test::GridScene s = umbra::test::grid_scene(26, 22, 1.0, 1.0, [&](double x, double y) {
            const int c = int(std::lround(x)), r = int(std::lround(-y));
            return rolling(x, y) + (seed % 2 ? std::round(z[std::size_t(r * 26 + c)] * 4) / 4 : 0.0);
        }, voids);
        pinches += s.terrain.pinch_vertices;
        INFO("seed " << seed << ", pinch copies " << s.terrain.pinch_vertices);
        decimate_and_certify(s.terrain.mesh, {}, s.grid, {0.1, 0.5, 2.0});
    }
    CHECK(pinches > 8);  // the property is exercised on pinches, not only on plain voids
}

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
    CHECK(brute_surface_error(d.mesh, j.mesh) < 1e-9);
    require_certified(d.mesh, j.mesh, j.buildings, grid, 0.1);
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
            CHECK(brute_surface_error(d.mesh, j.mesh) <= bound * (1 + 1e-9) + 1e-9);
            require_certified(d.mesh, j.mesh, j.buildings, grid, bound);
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
    bad.max_vertical_error_m = 0.5;
    bad.threads = -1;
    CHECK_THROWS_WITH(decimate(t.mesh, bad), Catch::Contains("threads = -1 must be >= 0"));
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

TEST_CASE("terrain quantized to 1 m: the error budget is used, the surface bound holds where greedy TIN's node "
          "bound does not", "[modeling][decimate]") {
    // A sloped, rolling surface rounded to whole metres (as the Taunton DTM): no plane holds its nodes within
    // 3/4 of 0.5 m over more than a few cells, so a purely planar clustering gains little here.
    auto height = [](double x, double y) {
        return std::round(0.37 * x - 0.21 * y + 4 * std::sin(0.11 * x) * std::cos(0.07 * y));
    };
    const auto grid = make_grid(80, 64, 1.0, 1.0, height, {{30, 30}, {31, 30}});
    const Vec3 o = origin_of(grid);
    const TerrainMesh t = facet_grid(grid, o);
    DecimateOptions opt;
    opt.max_vertical_error_m = 0.5;
    const DecimateResult d = decimate(t.mesh, opt, &grid);
    INFO(d.triangles_before << " -> " << d.polygons << " polygons / " << d.contours << " contours -> "
                            << d.triangles_after << ", " << d.steiner_points << " Steiner, kept " << d.kept_polygons);
    const double brute = brute_max_vertical_error(d.mesh, grid, t.mesh);
    CHECK(brute <= 0.5 + 1e-9);
    CHECK(d.max_vertical_error_m <= 0.5 * (1 + 1e-9));
    CHECK(brute > 0.25);  // the budget is used: not only exactly planar regions merged
    CHECK(d.steiner_points > 0);
    CHECK(brute_surface_error(d.mesh, t.mesh) <= 0.5 + 1e-9);
    require_certified(d.mesh, t.mesh, {}, grid, 0.5);
    require_clean(d.mesh, check_mesh(t.mesh).boundary_loops);
    // Vertices are a subset of the input's (grid nodes), exactly.
    std::set<std::array<double, 3>> source;
    for (const auto& v : t.mesh.vertices) source.insert({v.x, v.y, v.z});
    std::size_t foreign = 0;
    for (const auto& v : d.mesh.vertices) foreign += source.count({v.x, v.y, v.z}) ? 0 : 1;
    CHECK(foreign == 0);
    // Same bound, same grid, without voids (greedy TIN needs them filled). Greedy insertion meets the bound at the
    // nodes only: between them its surface is farther from the faceted grid than the bound, which the decimation's
    // surface bound is not (it pays for it in triangles: see bench/scene.cpp --decimation).
    const auto full = make_grid(80, 64, 1.0, 1.0, height);
    const TerrainMesh tf = facet_grid(full, o);
    const DecimateResult df = decimate(tf.mesh, opt, &full);
    const TriangleMesh tin = greedy_insertion_tin(full, o, 0.5);
    INFO("decimated " << df.triangles_after << " vs greedy TIN " << tin.triangle_count());
    CHECK(brute_max_vertical_error(df.mesh, full, tf.mesh) <= 0.5 + 1e-9);
    CHECK(brute_max_vertical_error(tin, full, tf.mesh) <= 0.5 + 1e-9);
    CHECK(brute_surface_error(tin, tf.mesh) > 0.5);
    CHECK(brute_surface_error(df.mesh, tf.mesh) <= 0.5 + 1e-9);
    require_clean(df.mesh, 1);
    CHECK(df.triangles_after < tf.mesh.triangle_count());
    // Deterministic: a second run, and runs on 1 and 3 worker threads, give the same mesh.
    for (int threads : {0, 1, 3}) {
        DecimateOptions o = opt;
        o.threads = threads;
        const DecimateResult again = decimate(tf.mesh, o, &full);
        INFO("threads " << threads);
        CHECK(again.mesh.triangles == df.mesh.triangles);
        REQUIRE(again.mesh.vertices.size() == df.mesh.vertices.size());
        bool same_vertices = true;
        for (std::size_t i = 0; i < df.mesh.vertices.size(); ++i)
            same_vertices = same_vertices && again.mesh.vertices[i].x == df.mesh.vertices[i].x &&
                            again.mesh.vertices[i].y == df.mesh.vertices[i].y &&
                            again.mesh.vertices[i].z == df.mesh.vertices[i].z;
        CHECK(same_vertices);
    }
}

TEST_CASE("quantized terrain with buildings: walls and roofs stay exact, terrain within the bound, watertight",
          "[modeling][decimate]") {
    const auto grid = make_grid(60, 50, 1.0, 1.0, [](double x, double y) {
        return std::round(10 + 0.3 * x + 2 * std::sin(0.2 * x - 0.1 * y));
    });
    const Vec3 o = origin_of(grid);
    const TerrainMesh t = facet_grid(grid, o);
    const std::vector<Vec2> court = rect(38.5, -37.5, 42.5, -34.5, false);
    std::vector<geo::Footprint> fps{footprint("a", {rect(10.3, -20.2, 21.1, -12.7)}, 8, o),
                                    footprint("b", {rect(23.6, -20.2, 27.7, -12.7)}, 12, o),
                                    footprint("c", {rect(35.4, -40.3, 46.2, -31.9), court}, 6, o)};
    const JoinResult j = join_buildings(t, grid, fps, JoinOptions{}, true);
    REQUIRE(j.buildings.size() == 3);
    DecimateOptions opt;
    opt.max_vertical_error_m = 0.5;
    const DecimateResult d = decimate(j.mesh, opt, &grid);
    INFO(d.triangles_before << " -> " << d.polygons << " polygons -> " << d.triangles_after << ", kept "
                            << d.kept_polygons << ", raw " << d.raw_boundary_polygons);
    CHECK(brute_max_vertical_error(d.mesh, grid, j.mesh) <= 0.5 + 1e-9);
    CHECK(brute_surface_error(d.mesh, j.mesh) <= 0.5 + 1e-9);
    require_certified(d.mesh, j.mesh, j.buildings, grid, 0.5);
    require_clean(d.mesh, check_mesh(j.mesh).boundary_loops);
    CHECK(d.triangles_after < d.triangles_before / 2);
    // Roofs are flat at their building's height: every roof vertex has the height of a source roof vertex of the
    // same building (walls and roofs merge only within one plane, so nothing is moved).
    std::set<std::pair<std::int32_t, double>> roof_heights;
    for (std::size_t i = 0; i < j.mesh.triangle_count(); ++i)
        if (j.mesh.kind[i] == SurfaceKind::roof)
            for (auto v : j.mesh.triangles[i]) roof_heights.insert({j.mesh.building[i], j.mesh.vertices[v].z});
    for (std::size_t i = 0; i < d.mesh.triangle_count(); ++i)
        if (d.mesh.kind[i] == SurfaceKind::roof)
            for (auto v : d.mesh.triangles[i]) CHECK(roof_heights.count({d.mesh.building[i], d.mesh.vertices[v].z}));
}

namespace {

geo::ElevationGrid crop(const geo::ElevationGrid& g, int c0, int r0, int cols, int rows) {
    geo::ElevationGrid c = g;
    cols = std::min(cols, g.cols - c0), rows = std::min(rows, g.rows - r0);
    c.cols = cols, c.rows = rows;
    c.origin_x = g.origin_x + c0 * g.cell_dx, c.origin_y = g.origin_y - r0 * g.cell_dy;
    c.height_m.assign(std::size_t(cols) * rows, 0.0);
    c.valid.assign(std::size_t(cols) * rows, 0);
    for (int r = 0; r < rows; ++r)
        for (int k = 0; k < cols; ++k) {
            c.height_m[c.index(k, r)] = g.height_m[g.index(c0 + k, r0 + r)];
            c.valid[c.index(k, r)] = g.valid[g.index(c0 + k, r0 + r)];
        }
    return c;
}

}  // namespace

TEST_CASE("real DEMs decimated at 0.5 m: the surface bound holds and the certificate passes",
          "[modeling][decimate][real]") {
    struct Case {
        std::string path;
        int c0, r0, size;
        bool brute;  // also the brute-force surface check (small crops: it is quadratic)
    };
    const std::string taunton = std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data/dtm.tif";
    const std::string luxembourg = std::string(UMBRA_SHARED_DATA_DIR) + "/luxembourg/elev.tif";
    for (const Case& k : {Case{taunton, 300, 420, 48, true}, Case{taunton, 100, 100, 220, false},
                          Case{luxembourg, 20, 20, 40, true}, Case{luxembourg, 0, 0, 1000, false}}) {
        const geo::ElevationGrid full = geo::read_elevation_grid(k.path);
        const geo::ElevationGrid g = crop(full, k.c0, k.r0, k.size, k.size);
        const Vec3 o{std::round(g.node_x(g.cols / 2)), std::round(g.node_y(g.rows / 2)), 0};
        const TerrainMesh t = facet_grid(g, o);
        DecimateOptions opt;
        opt.max_vertical_error_m = 0.5;
        const DecimateResult d = decimate(t.mesh, opt, &g);
        INFO(k.path << " crop " << k.c0 << "," << k.r0 << " " << g.cols << "x" << g.rows << ": pinches "
                    << t.pinch_vertices << ", " << d.triangles_before << " -> " << d.triangles_after << ", node max "
                    << d.max_vertical_error_m << ", surface max " << d.surface_max_vertical_error_m);
        // Taunton (2 m cells, 1 m steps) decimates; Luxembourg's 30" cells (~600 m, relief of tens of metres per
        // cell) leave nothing within 0.5 m to merge.
        if (k.path == taunton) CHECK(d.triangles_after < d.triangles_before);
        CHECK(d.triangles_after <= d.triangles_before);
        CHECK(d.max_vertical_error_m <= 0.5 * (1 + 1e-9));
        CHECK(d.surface_max_vertical_error_m <= 0.5 * (1 + 1e-9));
        require_certified(d.mesh, t.mesh, {}, g, 0.5);
        if (k.brute) CHECK(brute_surface_error(d.mesh, t.mesh) <= 0.5 * (1 + 1e-9) + 1e-9);
    }
}

TEST_CASE("a footprint's base keeps its plan shape: a vertex 0.5 mm off a wall's line is kept, no terrain escalated",
          "[modeling][decimate]") {
    // A wall is one cluster while its faces are within 1 mm and 0.01° of one plane, so its base chain may hold a
    // vertex that is off the corner-to-corner segment in plan. Dropping it (the 3-D rule alone) left the source
    // terrain between the segment and that vertex uncovered, and the whole terrain polygon was escalated.
    const umbra::test::GridScene s = umbra::test::grid_scene(40, 30, 1.0, 1.0, rolling);
    for (double kink : {0.5e-3, -0.5e-3}) {
        std::vector<Vec2> ring = rect(12.3, -22.2, 27.6, -9.4);
        ring.insert(ring.begin() + 1, Vec2{19.95, -22.2 + kink});  // the south wall, bent inwards (+) or outwards (−)
        const JoinResult j = umbra::test::join(s, {footprint("a", {ring}, 8, s.origin)});
        REQUIRE(j.buildings.size() == 1);
        for (double bound : {0.1, 0.5}) {
            DecimateOptions opt;
            opt.max_vertical_error_m = bound;
            const DecimateResult d = decimate(j.mesh, opt, &s.grid);
            INFO("kink " << kink << " bound " << bound << ": kept " << d.kept_polygons << ", raw "
                         << d.raw_boundary_polygons << ", passes " << d.passes);
            CHECK(d.kept_polygons == 0);
            CHECK(d.passes == 1);  // no check after the first pass found anything to escalate
            CHECK(d.surface_uncovered == 0);
            require_certified(d.mesh, j.mesh, j.buildings, s.grid, bound);
        }
    }
}

// The decimation re-tests crossings only for pairs with a triangle new since its last check: the pairs found with
// such a filter must be exactly the full search's pairs that have a flagged triangle (random triangles in a box, many
// crossing; a random third flagged).
TEST_CASE("crossing pairs restricted to flagged triangles are the full search's pairs with a flagged triangle",
          "[modeling][decimate][certificate]") {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(0, 10), d(-1.5, 1.5);
    TriangleMesh m;
    for (int t = 0; t < 400; ++t) {
        const Vec3 c{u(rng), u(rng), u(rng)};
        const auto base = std::uint32_t(m.vertices.size());
        for (int k = 0; k < 3; ++k) m.vertices.push_back(c + Vec3{d(rng), d(rng), d(rng)});
        m.triangles.push_back({base, base + 1, base + 2});
        m.kind.push_back(SurfaceKind::terrain);
        m.building.push_back(-1);
    }
    auto full = internal::crossing_triangle_pairs(m);
    REQUIRE(full.size() > 50);
    std::vector<std::uint8_t> flag(m.triangles.size(), 0);
    for (auto& f : flag) f = rng() % 3 == 0;
    auto part = internal::crossing_triangle_pairs(m, &flag);
    std::set<std::pair<std::uint32_t, std::uint32_t>> want, got(part.begin(), part.end());
    for (const auto& pr : full)
        if (flag[pr.first] || flag[pr.second]) want.insert(pr);
    CHECK(got.size() == part.size());  // each pair once
    CHECK(got == want);
    CHECK(want.size() < full.size());
}
