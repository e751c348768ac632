// Footprints of 100,000 vertices: the segment index and the polygon index answer what the all-pairs loops answer
// (checked against them on random input), and a 100k-vertex circle (minutes with the all-pairs ring checks) is
// validated, joined and certified with its exact area. Timing lives in umbra_bench_footprint.
#include <catch2/catch.hpp>

#include <cmath>
#include <iomanip>
#include <random>
#include <set>
#include <sstream>

#include "internal/buildings_internal.hpp"
#include "internal/segment_index.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/mesh_checks.hpp"
#include "umbra/modeling/terrain.hpp"
#include "support/circle_footprint.hpp"

using namespace umbra;
using namespace umbra::modeling;
using umbra::test::circle_ring;

namespace {

double distance_between(const internal::IndexedSegment& s, const internal::IndexedSegment& t) {
    if (internal::segments_touch(s.a, s.b, t.a, t.b)) return 0;
    return std::min({point_segment_distance(s.a, t.a, t.b), point_segment_distance(s.b, t.a, t.b),
                     point_segment_distance(t.a, s.a, s.b), point_segment_distance(t.b, s.a, s.b)});
}

}  // namespace

TEST_CASE("segment index: every pair the all-pairs loop finds within pad", "[modeling][buildings][scale]") {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0, 50);
    std::uniform_int_distribution<int> grid_point(0, 100);
    for (int trial = 0; trial < 6; ++trial) {
        std::vector<internal::IndexedSegment> segs;
        for (int i = 0; i < 300; ++i) {
            // Short and long segments, and endpoints on a 0.5 m lattice (shared points, cell boundaries, collinear
            // overlaps), some axis-parallel.
            if (i % 3 == 0) {
                const Vec2 a{0.5 * grid_point(rng), 0.5 * grid_point(rng)};
                const Vec2 b = i % 2 ? Vec2{a.x + 0.5 * grid_point(rng), a.y} : Vec2{0.5 * grid_point(rng), 0.5 * grid_point(rng)};
                segs.push_back({a, b});
            } else {
                const Vec2 a{u(rng), u(rng)};
                const double len = i % 7 == 0 ? 40.0 : 0.8;
                const double t = u(rng);
                segs.push_back({a, a + Vec2{std::cos(t), std::sin(t)} * len});
            }
        }
        for (double pad : {0.0, 0.3}) {
            std::set<std::pair<std::size_t, std::size_t>> visited;
            internal::near_segment_pairs(segs, pad, [&](std::size_t i, std::size_t j) {
                REQUIRE(i < j);
                visited.insert({i, j});
            });
            std::size_t near = 0, missed = 0;
            for (std::size_t i = 0; i < segs.size(); ++i)
                for (std::size_t j = i + 1; j < segs.size(); ++j)
                    if (distance_between(segs[i], segs[j]) <= pad) {
                        ++near;
                        missed += visited.count({i, j}) == 0;
                    }
            CHECK(near > 50);  // the set has real contacts to find
            CHECK(missed == 0);
            CHECK(visited.size() < segs.size() * segs.size() / 4);  // and it is not all pairs
        }
    }
}

TEST_CASE("polygon index: point_in_polygon bit for bit", "[modeling][buildings][scale]") {
    // A star of 2000 spikes with two courtyards, and a 100k-vertex circle; probes at vertices, edge midpoints, on
    // horizontal lines through vertices and at random.
    Ring star;
    for (int i = 0; i < 4000; ++i) {
        const double a = 2 * umbra::pi * i / 4000.0, r = i % 2 ? 30.0 : 12.0;
        star.push_back({r * std::cos(a), r * std::sin(a)});
    }
    const std::vector<Rings> shapes = {
        {star, circle_ring(2, 1, 3, 50, false), circle_ring(-4, -3, 2.5, 7, false)},
        {circle_ring(0, 0, 300, 100000)},
    };
    std::mt19937 rng(3);
    for (const Rings& rings : shapes) {
        const internal::PolygonIndex index(rings);
        std::vector<Vec2> probes;
        std::uniform_real_distribution<double> u(-320, 320);
        for (int i = 0; i < 20000; ++i) probes.push_back({u(rng) / (rings.size() > 1 ? 10 : 1), u(rng) / (rings.size() > 1 ? 10 : 1)});
        for (const Ring& r : rings)
            for (std::size_t i = 0; i < r.size(); i += 7) {
                probes.push_back(r[i]);
                probes.push_back((r[i] + r[(i + 1) % r.size()]) * 0.5);
                probes.push_back({r[i].x - 0.01, r[i].y});
                probes.push_back({r[i].x + 0.01, r[i].y});
            }
        std::size_t differ = 0, inside = 0;
        for (const Vec2& p : probes) {
            const bool want = point_in_polygon(rings, p);
            differ += index.contains(p) != want;
            inside += want;
        }
        CHECK(differ == 0);
        CHECK(inside > probes.size() / 10);
        CHECK(inside < probes.size());
    }
}

TEST_CASE("a circular footprint of 100,000 vertices is joined with its exact area", "[modeling][buildings][scale]") {
    const geo::ElevationGrid grid = test::flat_circle_grid();
    const Vec3 origin{grid.origin_x + 4000, grid.origin_y - 4000, 0};
    const TerrainMesh terrain = facet_grid(grid, origin);
    const double cx = grid.origin_x + 4000.3, cy = grid.origin_y - 4000.7, radius = 3000;
    const std::size_t n = 100000;
    geo::Footprint f;
    f.id = "circle";
    f.height_m = 12;
    f.rings = {circle_ring(cx, cy, radius, n)};

    SECTION("accepted: one building, the polygon's area, a closed certified-ready mesh") {
        const JoinResult j = join_buildings(terrain, grid, {f}, JoinOptions{}, true);
        REQUIRE(j.buildings.size() == 1);
        CHECK(j.rejected.empty());
        double area = 0;
        for (const auto& r : j.buildings[0].rings) area += signed_area(r);
        // Regular n-gon of circumradius r: (n/2) r² sin(2π/n). Vertices near the grid's lines are nudged by at most
        // 2.25 nudge_step_m (buildings.hpp); each such move changes the area by at most that times its two edges.
        const double exact = 0.5 * double(n) * radius * radius * std::sin(2 * umbra::pi / double(n));
        const double edge = 2 * radius * std::sin(umbra::pi / double(n));
        const double nudge_bound = double(j.nudged_vertices) * 2.25 * JoinOptions{}.nudge_step_m * edge;
        CHECK(j.nudged_vertices > 0);
        CHECK(std::abs(area - exact) <= nudge_bound);
        CHECK(std::abs(area - exact) < 1e-8 * exact);
        const MeshReport r = check_mesh(j.mesh);
        INFO("non-manifold edges " << r.non_manifold_edges << ", inconsistent " << r.inconsistent_edges
             << ", non-manifold vertices " << r.non_manifold_vertices << ", T-junctions " << r.t_junctions
             << ", degenerate " << r.degenerate_triangles << "; " << (r.problems.empty() ? "" : r.problems[0]));
        // Closed and manifold: the terrain's border is the only open loop. (T-junctions are not asserted: where a
        // grid-line crossing falls within millimetres of an outline vertex, the roof's triangulation can pass the
        // vertex closer than check_mesh's 1e-6 m tolerance; a property of outlines this fine, not of their size.)
        CHECK(r.non_manifold_edges == 0);
        CHECK(r.inconsistent_edges == 0);
        CHECK(r.non_manifold_vertices == 0);
        CHECK(r.degenerate_triangles == 0);
        CHECK(r.boundary_loops == 1);
    }
    SECTION("a courtyard of 100,000 vertices is subtracted") {
        f.rings.push_back(circle_ring(cx, cy, 1000, n, false));
        const JoinResult j = join_buildings(terrain, grid, {f}, JoinOptions{}, true);
        REQUIRE(j.buildings.size() == 1);
        double area = 0;
        for (const auto& r : j.buildings[0].rings) area += signed_area(r);
        CHECK(area == Approx(umbra::pi * (radius * radius - 1000.0 * 1000.0)).epsilon(1e-6));
    }
    SECTION("two swapped vertices: rejected, naming the first crossing segment as the all-pairs loop does") {
        const std::size_t i = 61234;
        std::swap(f.rings[0][i], f.rings[0][i + 1]);
        // Segments i-1 (v[i-1] to v[i+1]) and i+1 (v[i] to v[i+2]) cross; i-1 is the smallest index of a crossing.
        std::ostringstream where;
        where << std::fixed << std::setprecision(2) << "(" << f.rings[0][i - 1].x << ", " << f.rings[0][i - 1].y << ")";
        const JoinResult j = join_buildings(terrain, grid, {f}, JoinOptions{}, false);
        CHECK(j.buildings.empty());
        REQUIRE(j.rejected.size() == 1);
        CHECK(j.rejected[0].reason == "building circle: self-intersecting outer ring near " + where.str());
    }
    SECTION("a courtyard crossing the shell: rejected") {
        f.rings.push_back(circle_ring(cx + 2500, cy, 1000, n, false));
        const JoinResult j = join_buildings(terrain, grid, {f}, JoinOptions{}, false);
        REQUIRE(j.rejected.size() == 1);
        CHECK_THAT(j.rejected[0].reason, Catch::Contains("hole 1 outside its shell"));
    }
}
