// The decimation's passes re-check only around what changed (internal/scene_change.hpp), and the segment walk of the
// surface bound skips triangles it provably need not evaluate: both must give exactly what the full computation
// gives.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "internal/locate.hpp"
#include "internal/scene_change.hpp"
#include "internal/surface_error.hpp"
#include "modeling/fixtures.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/decimate.hpp"
#include "umbra/modeling/terrain.hpp"

using namespace umbra;
using namespace umbra::modeling;
using umbra::test::footprint;
using umbra::test::make_grid;
using umbra::test::origin_of;
using umbra::test::rect;

namespace {

bool same_mesh(const TriangleMesh& a, const TriangleMesh& b) {
    if (a.triangles != b.triangles || a.kind != b.kind || a.building != b.building || a.vertices.size() != b.vertices.size())
        return false;
    for (std::size_t i = 0; i < a.vertices.size(); ++i)
        if (!(a.vertices[i].x == b.vertices[i].x && a.vertices[i].y == b.vertices[i].y && a.vertices[i].z == b.vertices[i].z))
            return false;
    return true;
}

// Rough terrain with voids and buildings (some touching): clusters fail the bound or cross their neighbours and are
// redone over several passes.
JoinResult rough_scene(geo::ElevationGrid& grid, unsigned seed, int n = 40, int buildings = 3) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0, 0.15);
    // The grid has n columns and n - 4 rows: a void's row is drawn from the rows (drawing it from the columns wrote
    // past the validity mask, found by ASan).
    std::uniform_int_distribution<int> col(0, n - 1), row(0, n - 5);
    std::vector<std::pair<int, int>> voids{{10, 10}, {11, 10}, {25, 20}, {0, 0}, {n - 1, n - 5}};
    for (int k = 0; k < n / 8; ++k) {
        const int c = col(rng);
        voids.emplace_back(c, row(rng));
    }
    grid = make_grid(
        n, n - 4, 2.0, 1.5,
        [&](double x, double y) { return 20 + 3 * std::sin(0.08 * x) * std::cos(0.1 * y) + noise(rng); },
        voids);
    const Vec3 o = origin_of(grid);
    const TerrainMesh t = facet_grid(grid, o);
    std::vector<geo::Footprint> fps{footprint("a", {rect(30.3, -20.2, 41.1, -12.7)}, 8, o),
                                    footprint("b", {rect(41.1, -20.2, 47.7, -12.7)}, 12, o),
                                    footprint("c", {rect(50.4, -40.3, 61.2, -31.9)}, 6, o)};
    std::uniform_real_distribution<double> ux(4, 2.0 * n - 20), uy(-1.5 * (n - 4) + 16, -4), us(3, 12);
    for (int k = 3; k < buildings; ++k) {
        const double x = ux(rng), y = uy(rng);
        if (x < 64 && y > -44) continue;  // clear of a, b, c
        fps.push_back(footprint("r" + std::to_string(k), {rect(x, y - us(rng), x + us(rng), y)}, 5 + k % 7, o));
    }
    return join_buildings(t, grid, fps, JoinOptions{}, false);
}

// The exact clipping of segment_vertical_error (internal/surface_error.hpp), tried on every raw terrain triangle in
// index order: the largest error over all of them.
double brute_segment_error(const TriangleMesh& m, const Vec3& A, const Vec3& B) {
    double worst = -1;
    const double dx = B.x - A.x, dy = B.y - A.y;
    for (std::size_t t = 0; t < m.triangles.size(); ++t) {
        if (m.kind[t] != SurfaceKind::terrain) continue;
        const Vec3* p[3] = {&m.vertices[m.triangles[t][0]], &m.vertices[m.triangles[t][1]], &m.vertices[m.triangles[t][2]]};
        const double det = (p[1]->x - p[0]->x) * (p[2]->y - p[0]->y) - (p[2]->x - p[0]->x) * (p[1]->y - p[0]->y);
        if (!(std::abs(det) > 0)) continue;
        const double s = det > 0 ? 1.0 : -1.0;
        double lo = 0, hi = 1;
        bool out = false;
        for (int k = 0; k < 3 && !out; ++k) {
            const Vec3 &u = *p[k], &v = *p[(k + 1) % 3];
            const double ex = v.x - u.x, ey = v.y - u.y;
            const double g0 = s * (ex * (A.y - u.y) - ey * (A.x - u.x)) + 1e-9 * std::hypot(ex, ey);
            const double g1 = s * (ex * dy - ey * dx);
            if (g1 == 0) {
                out = g0 < 0;
                continue;
            }
            const double tk = -g0 / g1;
            if (g1 > 0) lo = std::max(lo, tk);
            else hi = std::min(hi, tk);
        }
        if (out || lo > hi) continue;
        const Vec3 &a = *p[0], &b = *p[1], &c = *p[2];
        const double gx = ((c.y - a.y) * (b.z - a.z) - (b.y - a.y) * (c.z - a.z)) / det;
        const double gy = ((b.x - a.x) * (c.z - a.z) - (c.x - a.x) * (b.z - a.z)) / det;
        for (double tt : {lo, hi}) {
            const double x = A.x + tt * dx, y = A.y + tt * dy;
            worst = std::max(worst, std::abs(a.z + gx * (x - a.x) + gy * (y - a.y) - (A.z + tt * (B.z - A.z))));
        }
    }
    return worst;
}

}  // namespace

TEST_CASE("decimation passes re-checked around the change give the full re-check's result bit for bit",
          "[modeling][decimate][incremental]") {
    std::size_t multi_pass = 0;
    for (unsigned seed : {11u, 12u, 13u}) {
        geo::ElevationGrid grid;
        const JoinResult j = rough_scene(grid, seed, seed == 11 ? 40 : 90, seed == 11 ? 3 : 40);
        for (double bound : {0.05, 0.3, 1.0})
            for (double grade : {0.5, 1.0}) {
                DecimateOptions opt;
                opt.max_vertical_error_m = bound;
                opt.merge_grade = grade;
                const DecimateResult inc = decimate(j.mesh, opt, &grid);
                opt.incremental_checks = false;
                const DecimateResult full = decimate(j.mesh, opt, &grid);
                INFO("seed " << seed << " bound " << bound << " grade " << grade << ": passes " << inc.passes);
                CHECK(same_mesh(inc.mesh, full.mesh));
                CHECK(inc.passes == full.passes);
                CHECK(inc.max_vertical_error_m == full.max_vertical_error_m);
                CHECK(inc.surface_max_vertical_error_m == full.surface_max_vertical_error_m);
                CHECK(inc.surface_uncovered == full.surface_uncovered);
                CHECK(inc.kept_polygons == full.kept_polygons);
                CHECK(inc.raw_boundary_polygons == full.raw_boundary_polygons);
                multi_pass += inc.passes >= 2;
            }
    }
    // These small scenes settle in one pass; the reuse over several passes is checked bit for bit on the OSM town
    // (bench/buildings.cpp compares against incremental_checks = false on every run: 4 passes).
    WARN(multi_pass << " of 18 decimations took more than one pass");
}

TEST_CASE("segment vertical error: the bucket walk (pre-clipping, each triangle once) equals every triangle tried",
          "[modeling][decimate][incremental]") {
    geo::ElevationGrid grid;
    const JoinResult j = rough_scene(grid, 5);  // cut triangles around the footprints: slivers and odd angles
    const TriangleMesh& m = j.mesh;
    const internal::TerrainLocator loc(m);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> ux(-2, 82), uy(-55, 2), uz(15, 25);
    std::uniform_int_distribution<std::size_t> pick(0, m.vertices.size() - 1);
    std::size_t met = 0;
    for (int k = 0; k < 600; ++k) {
        Vec3 A{ux(rng), uy(rng), uz(rng)}, B{ux(rng), uy(rng), uz(rng)};
        if (k % 3 == 1) A = m.vertices[pick(rng)], B = m.vertices[pick(rng)];  // through vertices, along edges
        if (k % 3 == 2) B = Vec3{A.x + 2.0 * (k % 5), A.y, A.z + 1};         // along grid rows
        const double brute = brute_segment_error(m, A, B);
        const internal::SegmentError e = internal::segment_vertical_error(loc, A, B);
        INFO("segment " << k << ": (" << A.x << ", " << A.y << ") - (" << B.x << ", " << B.y << ")");
        REQUIRE(e.err == brute);  // the same largest error, to the bit
        met += brute >= 0;
    }
    CHECK(met > 500);
}

TEST_CASE("scene change grid: cells near a changed triangle are marked, cells away are not",
          "[modeling][decimate][incremental]") {
    internal::SceneChange ch;
    ch.reset_grid(0, 0, 100, 100, 10);
    ch.mark_triangle(Vec3{20, 20, 0}, Vec3{35, 22, 0}, Vec3{25, 38, 0}, 1e-3);
    for (double x = 20; x <= 35; x += 0.5)
        for (double y = 20; y <= 38; y += 0.5) CHECK(ch.near_change(x, y));
    CHECK(ch.near_change(19.9995, 20));  // within the margin of the box
    CHECK_FALSE(ch.near_change(5, 5));
    CHECK_FALSE(ch.near_change(55, 30));
    CHECK_FALSE(ch.near_change(28, 60));
    CHECK_FALSE(ch.near_change(-50, -50));  // clamped to the border cell (0, 0), unmarked
}

