// Buildings joined to the terrain: extrusion with courtyards, touching footprints, degeneracies, bad footprints, and
// the real Taunton scene.
#include <catch2/catch.hpp>

#include <chrono>
#include <algorithm>
#include <random>
#include <set>

#include "modeling/fixtures.hpp"
#include "umbra/base/error.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/mesh_checks.hpp"
#include "umbra/modeling/terrain.hpp"

using namespace umbra;
using namespace umbra::modeling;
using test::footprint;
using test::rect;

namespace {

using Scene = test::GridScene;

// 21×21 nodes, 1 m cells: local x in [0, 20], y in [-20, 0].
Scene make_scene(const std::function<double(double, double)>& f, const std::vector<std::pair<int, int>>& voids = {}) {
    return test::grid_scene(21, 21, 1.0, 1.0, f, voids);
}

// Footprint "A" (outer ring `a`, height_a_m) and "B" (`b`, height_b_m) joined with the default options.
JoinResult join_pair(const Scene& s, const std::vector<Vec2>& a, double height_a_m, const std::vector<Vec2>& b,
                     double height_b_m) {
    return test::join(s, {footprint("A", {a}, height_a_m, s.origin), footprint("B", {b}, height_b_m, s.origin)});
}

// A 9.4 m × 9.4 m block with a 3.5 m × 3.5 m courtyard, deliberately off the grid lines.
std::vector<std::vector<Vec2>> courtyard_block() {
    return {rect(5.3, -14.6, 14.7, -5.2), rect(8.1, -11.7, 11.6, -8.2, false)};
}

void check_scene(const JoinResult& j, const Scene& s, std::size_t loops) {
    const MeshReport r = check_mesh(j.mesh);
    INFO((r.problems.empty() ? std::string() : r.problems.front()));
    CHECK(r.ok());
    CHECK(r.t_junctions == 0);
    CHECK(r.boundary_loops == loops);
    CHECK(r.unreferenced_vertices == 0);
    CHECK(j.diagnostics.empty());
    REQUIRE(j.mesh.kind.size() == j.mesh.triangle_count());
    REQUIRE(j.mesh.building.size() == j.mesh.triangle_count());
    // No terrain under a building.
    for (std::size_t t = 0; t < j.mesh.triangle_count(); ++t) {
        if (j.mesh.kind[t] != SurfaceKind::terrain) continue;
        for (const auto& b : j.buildings) CHECK_FALSE(test::in_polygon(test::centroid_xy(j.mesh, t), b.rings));
    }
}

// The joined scene is one disk: a 2-manifold with a single boundary loop, no T-junction, every vertex used, Euler
// characteristic 1, and the join reported no internal anomaly.
void check_one_disk(const JoinResult& j, const MeshReport& r) {
    CHECK(j.diagnostics.empty());
    CHECK(r.ok());
    CHECK(r.t_junctions == 0);
    CHECK(r.boundary_loops == 1);
    CHECK(r.unreferenced_vertices == 0);
    CHECK(r.euler_characteristic == 1);
}

std::size_t roof_vertex_count(const JoinResult& j, std::int32_t b) {
    std::set<std::uint32_t> v;
    for (std::size_t t = 0; t < j.mesh.triangle_count(); ++t)
        if (j.mesh.kind[t] == SurfaceKind::roof && j.mesh.building[t] == b)
            for (auto i : j.mesh.triangles[t]) v.insert(i);
    return v.size();
}

std::size_t count_kind(const JoinResult& j, SurfaceKind k) {
    std::size_t n = 0;
    for (auto x : j.mesh.kind) n += x == k;
    return n;
}

}  // namespace

// Stepped roofs: measures of the mesh against the footprints. Relative tolerance of areas: footprints pass through
// scene-CRS coordinates (~3.2e5 m, spacing of doubles 5.8e-11 m) on their way to local ones, so a 5 m edge is known to
// ~1e-11 relative; 1e-9 leaves room for the sums, not for a wrong vertex (1 mm on 5 m is 2e-4).
constexpr double tol = 1e-9;
namespace {

// Area of the wall triangles lying in the vertical plane x = x0 (all three vertices on it), and whether any of them
// reaches below z_min.
double wall_area_in_plane_x(const JoinResult& j, double x0, double z_min, bool& below) {
    double a = 0;
    below = false;
    for (std::size_t t = 0; t < j.mesh.triangle_count(); ++t) {
        if (j.mesh.kind[t] != SurfaceKind::wall) continue;
        bool on = true;
        for (auto v : j.mesh.triangles[t]) on = on && std::abs(j.mesh.vertices[v].x - x0) < 1e-9;
        if (!on) continue;
        a += j.mesh.area(t);
        for (auto v : j.mesh.triangles[t]) below = below || j.mesh.vertices[v].z < z_min - 1e-9;
    }
    return a;
}

// Projected area of the roof triangles at height z.
double roof_area_at(const JoinResult& j, double z) {
    double a = 0;
    for (std::size_t t = 0; t < j.mesh.triangle_count(); ++t) {
        if (j.mesh.kind[t] != SurfaceKind::roof) continue;
        const auto& tri = j.mesh.triangles[t];
        if (std::abs(j.mesh.vertices[tri[0]].z - z) > 1e-9) continue;
        const Vec3 e1 = j.mesh.vertices[tri[1]] - j.mesh.vertices[tri[0]], e2 = j.mesh.vertices[tri[2]] - j.mesh.vertices[tri[0]];
        a += 0.5 * (e1.x * e2.y - e1.y * e2.x);
    }
    return a;
}

// Ray-leak check (as Embree's verify does for closed meshes): the scene is one height field with vertical walls, so
// every segment from under the terrain to above every roof, inside the terrain's extent, crosses it an odd number of
// times, and a vertical one exactly once — at the roof height of the cell above it (unless `expected_top` says NaN).
void check_no_leaks(const JoinResult& j, const std::function<double(double, double)>& expected_top, int seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> X(1.5, 18.5), Y(-18.5, -1.5), D(-1.2, 1.2);
    int odd = 0, n = 400;
    for (int k = 0; k < n; ++k) {
        const double x = X(rng), y = Y(rng);
        const auto vt = umbra::test::segment_crossings(j.mesh, Vec3{x, y, -100}, Vec3{x, y, 200});
        REQUIRE(vt.size() == 1);
        const double top = expected_top(x, y);  // NaN: too close to a nudged edge to say
        if (!std::isnan(top)) CHECK(-100 + 300 * vt[0] == Approx(top).margin(1e-6));
        const auto st = umbra::test::segment_crossings(j.mesh, Vec3{x, y, -100}, Vec3{x + D(rng), y + D(rng), 200});
        odd += st.size() % 2 == 1;
    }
    CHECK(odd == n);
}

}  // namespace

TEST_CASE("courtyard block on flat ground", "[modeling][buildings]") {
    const Scene s = make_scene([](double, double) { return 50.0; });
    const auto fp = footprint("7", courtyard_block(), 10.0, s.origin);
    const JoinResult j = test::join(s, {fp});
    REQUIRE(j.buildings.size() == 1);
    CHECK(j.rejected.empty());
    check_scene(j, s, 1);  // only the terrain's outer border is open
    CHECK(check_mesh(j.mesh).boundary_edges == 80);  // the 4 × 20 border edges, untouched
    const auto& b = j.buildings[0];
    CHECK(b.roof_z == Approx(60.0));
    CHECK(b.base_z == Approx(50.0));
    // Roof: a CDT of its ring vertices without added points has n + 2h - 2 triangles.
    CHECK(count_kind(j, SurfaceKind::roof) == roof_vertex_count(j, 0) + 2 * 1 - 2);
    // Areas: the terrain loses exactly the footprint; walls are perimeter × 10 m.
    const double fp_area = 9.4 * 9.4 - 3.5 * 3.5, perimeter = 4 * 9.4 + 4 * 3.5;
    CHECK(test::kind_area(j.mesh, SurfaceKind::terrain, true) == Approx(400.0 - fp_area).epsilon(1e-9));
    CHECK(test::kind_area(j.mesh, SurfaceKind::roof, true) == Approx(fp_area).epsilon(1e-9));
    CHECK(test::kind_area(j.mesh, SurfaceKind::wall, false) == Approx(perimeter * 10.0).epsilon(1e-9));
    // Walls face outwards: away from the block's centre on the outer ring, into the courtyard on the hole.
    for (std::size_t t = 0; t < j.mesh.triangle_count(); ++t) {
        if (j.mesh.kind[t] == SurfaceKind::roof) CHECK(j.mesh.normal(t).z == Approx(1.0));
        if (j.mesh.kind[t] != SurfaceKind::wall) continue;
        const Vec2 c = test::centroid_xy(j.mesh, t);
        const Vec3 n = j.mesh.normal(t);
        const Vec2 from_centre{c.x - 10.0, c.y + 9.9};
        const bool outer = std::abs(from_centre.x) > 3 || std::abs(from_centre.y) > 3;
        const double d = n.x * from_centre.x + n.y * from_centre.y;
        CHECK((outer ? d > 0 : d < 0));
        CHECK(std::abs(n.z) < 1e-12);
    }
}

TEST_CASE("courtyard block on sloped ground keeps the exact terrain surface", "[modeling][buildings]") {
    auto plane = [](double x, double y) { return 5.0 + 0.3 * x + 0.1 * y; };
    const Scene s = make_scene(plane);
    const auto rings = courtyard_block();
    const JoinResult j = test::join(s, {footprint("sloped", rings, 8.0, s.origin)});
    REQUIRE(j.buildings.size() == 1);
    check_scene(j, s, 1);
    const auto& b = j.buildings[0];
    double zmax = -1e9;
    for (const auto& p : rings[0]) zmax = std::max(zmax, plane(p.x, p.y));
    for (const auto& v : j.mesh.vertices)
        if (v.z < b.roof_z - 1e-9) CHECK(v.z == Approx(plane(v.x, v.y)).margin(1e-9));  // every ground vertex on the plane
    CHECK(b.roof_z >= zmax + JoinOptions{}.min_wall_height_m - 1e-9);
    CHECK(count_kind(j, SurfaceKind::roof) == roof_vertex_count(j, 0));
    const double fp_area = 9.4 * 9.4 - 3.5 * 3.5;
    CHECK(test::kind_area(j.mesh, SurfaceKind::terrain, true) == Approx(400.0 - fp_area).epsilon(1e-9));
    // On a plane the walls are exact trapezoids: length × (roof − mean of the two ground heights).
    double wall = 0;
    for (const auto& r : rings)
        for (std::size_t i = 0; i < r.size(); ++i) {
            const Vec2 p = r[i], q = r[(i + 1) % r.size()];
            wall += std::hypot(q.x - p.x, q.y - p.y) * (b.roof_z - 0.5 * (plane(p.x, p.y) + plane(q.x, q.y)));
        }
    CHECK(test::kind_area(j.mesh, SurfaceKind::wall, false) == Approx(wall).epsilon(1e-9));
}

TEST_CASE("touching and overlapping footprints are united", "[modeling][buildings]") {
    const Scene s = make_scene([](double x, double y) { return 20 + 0.2 * x; });
    // A terrace of three houses sharing walls, plus one pair that overlaps.
    const std::vector<geo::Footprint> fps{
        footprint("a", {rect(2.3, -6.7, 5.2, -2.6)}, 6.0, s.origin),
        footprint("b", {rect(5.2, -6.7, 8.45, -2.6)}, 9.0, s.origin),
        footprint("c", {rect(8.45, -6.1, 11.3, -3.05)}, 7.0, s.origin),
        footprint("d", {rect(3.3, -16.7, 9.6, -11.4)}, 6.0, s.origin),
        footprint("e", {rect(8.1, -14.2, 15.6, -9.3)}, 6.0, s.origin),
        footprint("f", {rect(14.2, -3.3, 17.6, -1.2)}, 5.0, s.origin),
    };
    const JoinResult j = join_buildings(s.terrain, s.grid, fps, JoinOptions{}, false);
    CHECK(j.rejected.empty());
    CHECK(j.merged_groups == 2);
    REQUIRE(j.buildings.size() == 3);
    std::set<std::string> ids;
    for (const auto& b : j.buildings) ids.insert(b.id);
    CHECK(ids == std::set<std::string>{"a+b+c", "d+e", "f"});
    for (const auto& b : j.buildings)
        if (b.id == "a+b+c") CHECK(b.height_m == 9.0);
    check_scene(j, s, 1);
}

TEST_CASE("footprints meeting in one corner stay two buildings, pulled apart", "[modeling][buildings]") {
    const Scene s = make_scene([](double x, double y) { return 3 + 0.1 * x - 0.05 * y; });
    const std::vector<geo::Footprint> fps{
        footprint("p", {rect(2.3, -8.7, 6.4, -4.6)}, 6.0, s.origin),
        footprint("q", {rect(6.4, -4.6, 10.2, -1.3)}, 7.0, s.origin),  // touches p only at (6.4, -4.6)
    };
    const JoinResult j = join_buildings(s.terrain, s.grid, fps, JoinOptions{}, false);
    CHECK(j.rejected.empty());
    CHECK(j.merged_groups == 0);
    REQUIRE(j.buildings.size() == 2);
    check_scene(j, s, 1);
    CHECK(check_mesh(j.mesh).non_manifold_vertices == 0);
}

TEST_CASE("two L-shaped houses enclosing a yard that closes in one corner point", "[modeling][buildings]") {
    // A (north and west wings) and B (south and east wings) share the edge y = -7.4 for x in [12.2, 15.6] and meet in
    // the single point (7.1, -12.6), where the yard touches the outside: the union's hole is pinched there (split
    // into loops and pulled by their own corners, the yard would cross the shell).
    const Scene s = make_scene([](double x, double y) { return 30 - 0.2 * x + 0.1 * y; });
    const std::vector<geo::Footprint> fps{
        footprint("A", {{{4.3, -12.6}, {7.1, -12.6}, {7.1, -7.4}, {15.6, -7.4}, {15.6, -4.2}, {4.3, -4.2}}}, 6.0, s.origin),
        footprint("B", {{{7.1, -15.7}, {15.6, -15.7}, {15.6, -7.4}, {12.2, -7.4}, {12.2, -12.6}, {7.1, -12.6}}}, 9.0,
                  s.origin),
    };
    const JoinResult j = join_buildings(s.terrain, s.grid, fps, JoinOptions{}, false);
    for (const auto& x : j.rejected) WARN(x.reason);
    CHECK(j.rejected.empty());
    CHECK(j.merged_groups == 1);
    REQUIRE(j.buildings.size() == 1);
    CHECK(j.buildings[0].id == "A+B");
    // The pinch is opened into a ~3 cm slit (each visit moved 2 cm into its own corner): the yard becomes a notch.
    CHECK(j.buildings[0].rings.size() == 1);
    check_scene(j, s, 1);
    CHECK(check_mesh(j.mesh).non_manifold_vertices == 0);
}

TEST_CASE("footprints digitised a few millimetres apart are joined", "[modeling][buildings]") {
    const Scene s = make_scene([](double x, double y) { return 3 + 0.05 * x * y; });
    const std::vector<geo::Footprint> fps{
        footprint("g1", {rect(2.3, -8.7, 6.4, -4.6)}, 6.0, s.origin),
        footprint("g2", {rect(6.405, -8.3, 10.2, -4.1)}, 7.0, s.origin),   // 5 mm gap
        footprint("g3", {rect(2.3, -12.7, 6.4, -8.712)}, 5.0, s.origin),  // 12 mm gap
    };
    const JoinResult j = join_buildings(s.terrain, s.grid, fps, JoinOptions{}, false);
    CHECK(j.rejected.empty());
    CHECK(j.merged_groups == 1);
    REQUIRE(j.buildings.size() == 1);
    CHECK(j.buildings[0].id == "g1+g2+g3");
    CHECK(j.buildings[0].rings.size() == 1);  // no hairline courtyard
    check_scene(j, s, 1);
}

TEST_CASE("four houses around a yard unite into one block with a courtyard", "[modeling][buildings]") {
    const Scene s = make_scene([](double, double) { return 12.0; });
    const std::vector<geo::Footprint> fps{
        footprint("n", {rect(4.3, -7.4, 15.6, -4.2)}, 6.0, s.origin),
        footprint("s", {rect(4.3, -15.7, 15.6, -12.6)}, 6.0, s.origin),
        footprint("w", {rect(4.3, -12.6, 7.1, -7.4)}, 6.0, s.origin),
        footprint("e", {rect(12.2, -13.1, 15.6, -6.9)}, 8.0, s.origin),  // overlaps n and s
    };
    const JoinResult j = test::join(s, fps);
    CHECK(j.rejected.empty());
    CHECK(j.merged_groups == 1);
    REQUIRE(j.buildings.size() == 1);
    const auto& b = j.buildings[0];
    CHECK(b.id == "n+s+w+e");
    CHECK(b.height_m == 8.0);
    REQUIRE(b.rings.size() == 2);  // the yard is a courtyard
    // Stepped roof: n, s, w at 6 m (one cell around three sides of the yard), e at 8 m over its whole footprint.
    REQUIRE(b.cells.size() == 2);
    CHECK(j.flat_roofed.empty());
    REQUIRE(j.overlaps.size() == 2);  // e overlaps n and s by 3.4 m × 0.5 m each
    for (const auto& o : j.overlaps) CHECK_THAT(o, Catch::Contains("(1.70 m2)") && Catch::Contains("e's roof (8 m)"));
    check_scene(j, s, 1);
    CHECK(check_mesh(j.mesh).euler_characteristic == 1);
    CHECK(roof_area_at(j, 20.0) == Approx(3.4 * 6.2).margin(0.02));
    const double block = 11.3 * 11.5, yard = (12.2 - 7.1) * (12.6 - 7.4);
    // Exact against the placed (possibly nudged: (4.3, -15.7) lies on a cell diagonal) outline, close to the nominal.
    const double placed = test::ring_area(b.rings[0]) + test::ring_area(b.rings[1]);
    CHECK(j.nudged_vertices >= 1);
    CHECK(test::kind_area(j.mesh, SurfaceKind::terrain, true) == Approx(400.0 - placed).epsilon(1e-9));
    CHECK(placed == Approx(block - yard).margin(0.02));
}

TEST_CASE("vertices on grid lines and nodes are nudged; random footprints on rough terrain", "[modeling][buildings]") {
    std::mt19937 rng(42);
    std::uniform_real_distribution<double> h(0, 3);
    const Scene s = make_scene([&](double, double) { return h(rng); }, {{18, 3}});
    std::vector<geo::Footprint> fps;
    // Exactly on nodes, grid lines and diagonals.
    fps.push_back(footprint("on-nodes", {rect(2, -6, 5, -3)}, 6.0, s.origin));
    fps.push_back(footprint("on-lines", {{{7, -2.5}, {11, -2.5}, {11, -5.5}, {9.5, -7.5}, {7, -5}}}, 6.0, s.origin));
    fps.push_back(footprint("diagonal", {{{13.0, -9.0}, {16.0, -12.0}, {13.0, -12.0}}}, 4.0, s.origin));
    // Random convex-ish polygons (rotated rectangles and pentagons) in the lower half.
    std::uniform_real_distribution<double> cy(-18, -13), ang(0, 6.283), rad(0.6, 1.6);
    for (int i = 0; i < 6; ++i) {
        const double x = 3 + i * 2.6, y = cy(rng), a0 = ang(rng), r = rad(rng);
        std::vector<Vec2> ring;
        const int n = 4 + i % 3;
        for (int k = 0; k < n; ++k) ring.push_back({x + r * std::cos(a0 + 6.283185 * k / n), y + r * std::sin(a0 + 6.283185 * k / n)});
        fps.push_back(footprint("r" + std::to_string(i), {ring}, 5.0, s.origin));
    }
    const JoinResult j = join_buildings(s.terrain, s.grid, fps, JoinOptions{}, false);
    for (const auto& r : j.rejected) WARN(r.reason);
    CHECK(j.nudged_vertices > 0);
    std::size_t accounted = j.rejected.size();  // every footprint is placed (alone or in a block) or rejected
    for (const auto& b : j.buildings) accounted += 1 + std::size_t(std::count(b.id.begin(), b.id.end(), '+'));
    CHECK(accounted == fps.size());
    CHECK(j.rejected.empty());
    check_scene(j, s, 2);  // outer border + the void at (18, 3)
    // The ground vertices are on the faceted surface.
    for (const auto& v : j.mesh.vertices) {
        bool is_roof = false;
        for (const auto& b : j.buildings) {
            is_roof = is_roof || std::abs(v.z - b.roof_z) < 1e-12;
            for (const auto& c : b.cells) is_roof = is_roof || std::abs(v.z - c.roof_z) < 1e-12;
        }
        if (is_roof) continue;
        const auto z = terrain_height_at(s.grid, s.origin, v.x, v.y);
        REQUIRE(z.has_value());
        CHECK(v.z == Approx(*z).margin(1e-9));
    }
}

TEST_CASE("bad footprints are rejected with their id, or throw", "[modeling][buildings]") {
    const Scene s = make_scene([](double, double) { return 10.0; }, {{15, 15}});
    std::vector<geo::Footprint> bad{
        footprint("bowtie", {{{2.2, -2.3}, {4.7, -4.6}, {4.7, -2.3}, {2.2, -4.6}}}, 5, s.origin),
        footprint("hole-out", {rect(6.2, -4.3, 9.7, -2.4), rect(6.5, -8.5, 7.5, -7.5, false)}, 5, s.origin),
        footprint("two-points", {{{2.2, -8.3}, {4.7, -8.6}}}, 5, s.origin),
        footprint("flat", {{{2.2, -10.3}, {3.2, -10.3}, {4.2, -10.3}}}, 5, s.origin),
        footprint("outside", {rect(18.5, -4.3, 21.7, -2.4)}, 5, s.origin),
        footprint("void", {rect(14.3, -15.6, 15.8, -14.2)}, 5, s.origin),
        footprint("spike", {{{10.2, -10.3}, {12.2, -10.3}, {12.2, -12.3}, {12.2, -10.3}, {10.2, -12.3}}}, 5, s.origin),
    };
    bad.push_back(footprint("unclosed", {rect(2.2, -14.3, 3.7, -12.4)}, 5, s.origin));
    bad.back().problem = "ring is not closed";
    JoinOptions no_clip;  // "outside" crosses the border: rejected only without clipping
    no_clip.clip_to_terrain = false;
    const JoinResult j = join_buildings(s.terrain, s.grid, bad, no_clip, false);
    CHECK(j.buildings.empty());
    REQUIRE(j.rejected.size() == bad.size());
    auto reason_of = [&](const std::string& id) {
        for (const auto& r : j.rejected)
            if (r.id == id) return r.reason;
        return std::string("<not rejected>");
    };
    using Catch::Matchers::Contains;
    CHECK_THAT(reason_of("bowtie"), Contains("building bowtie") && Contains("self-intersecting") && Contains("("));
    CHECK_THAT(reason_of("hole-out"), Contains("hole-out") && Contains("outside its shell"));
    CHECK_THAT(reason_of("two-points"), Contains("two-points") && Contains("fewer than 3"));
    CHECK_THAT(reason_of("flat"), Contains("flat") && Contains("zero area"));
    CHECK_THAT(reason_of("outside"), Contains("outside") && Contains("outside the terrain"));
    CHECK_THAT(reason_of("void"), Contains("building void") && Contains("crosses a terrain void"));
    CHECK_THAT(reason_of("spike"), Contains("spike") && Contains("self-intersecting"));
    CHECK_THAT(reason_of("unclosed"), Contains("unclosed") && Contains("ring is not closed"));
    // The terrain is left as it was.
    CHECK(j.mesh.triangle_count() == s.terrain.mesh.triangle_count());
    CHECK(check_mesh(j.mesh).ok());
    // Fail mode: the first bad footprint throws, naming it.
    for (const auto& f : bad) {
        INFO(f.id);
        try {
            join_buildings(s.terrain, s.grid, {f}, no_clip, true);
            FAIL("no exception");
        } catch (const InputError& e) {
            CHECK_THAT(std::string(e.what()), Contains("building " + f.id));
        }
    }
}

TEST_CASE("a footprint crossing the terrain border is clipped 0.3 cell inside it", "[modeling][buildings]") {
    const Scene s = make_scene([](double x, double y) { return 10.0 + 0.3 * x - 0.2 * y; }, {});
    const auto f = footprint("edge", {rect(16.3, -6.4, 23.7, -2.3), rect(17.2, -5.1, 17.9, -3.6, false)}, 6, s.origin);
    const JoinResult j = test::join(s, {f});
    REQUIRE(j.buildings.size() == 1);
    REQUIRE(j.clipped.size() == 1);
    CHECK_THAT(j.clipped[0], Catch::Contains("building edge: clipped to the terrain border"));
    double xmax = -1e300;
    for (const auto& p : j.buildings[0].rings[0]) xmax = std::max(xmax, p.x);
    CHECK(xmax == Approx(19.7));  // the node rectangle ends at x = 20 (21 nodes of 1 m), clipped 0.3 m inside
    CHECK(j.buildings[0].rings.size() == 2);  // the courtyard inside the window is kept
    const MeshReport r = check_mesh(j.mesh);
    CHECK(r.ok());
    CHECK(r.boundary_loops == 1);
    CHECK(r.euler_characteristic == 1);
}

TEST_CASE("Taunton: 401 real footprints joined to the 2 m DTM", "[modeling][buildings][taunton]") {
    const std::string dir = std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data/";
    const geo::ElevationGrid grid = geo::read_elevation_grid(dir + "dtm.tif");
    REQUIRE(grid.cols == 900);
    REQUIRE(grid.rows == 900);
    geo::FootprintReadOptions fo;
    fo.default_height_m = 8.0;
    fo.target_crs_wkt = grid.crs_wkt;
    const std::vector<geo::Footprint> fps = geo::read_footprints(dir + "buildings.shp", fo);
    REQUIRE(fps.size() == 401);
    const Vec3 origin{grid.origin_x + 0.5 * grid.cols * grid.cell_dx, grid.origin_y - 0.5 * grid.rows * grid.cell_dy, 0};
    const TerrainMesh terrain = facet_grid(grid, origin);
    CHECK(terrain.mesh.triangle_count() == 2u * 899u * 899u);

    const auto t0 = std::chrono::steady_clock::now();
    const JoinResult j = join_buildings(terrain, grid, fps, JoinOptions{}, false);
    const auto t1 = std::chrono::steady_clock::now();
    const MeshReport r = check_mesh(j.mesh);
    const auto t2 = std::chrono::steady_clock::now();
    const double join_s = std::chrono::duration<double>(t1 - t0).count();
    const double check_s = std::chrono::duration<double>(t2 - t1).count();

    std::size_t merged_footprints = 0, outside = 0, overlap = 0;
    for (const auto& b : j.buildings) merged_footprints += std::size_t(std::count(b.id.begin(), b.id.end(), '+')) + (b.id.find('+') != std::string::npos);
    for (const auto& x : j.rejected) {
        outside += x.reason.find("outside the terrain") != std::string::npos;
        overlap += x.reason.find("overlaps/touches") != std::string::npos;
    }
    WARN("Taunton join: " << j.mesh.triangle_count() << " triangles, " << j.mesh.vertices.size() << " vertices; "
         << j.buildings.size() << " buildings (" << j.merged_groups << " merged blocks of " << merged_footprints
         << " footprints), " << j.rejected.size() << " rejected (" << outside << " outside the terrain, " << overlap
         << " overlapping), " << j.nudged_vertices << " nudged vertices, " << j.cut_triangles << " cut triangles; join "
         << join_s << " s, check " << check_s << " s; min angle " << r.min_angle_deg << " deg, Euler "
         << r.euler_characteristic);
    for (const auto& x : j.rejected) WARN(x.reason);
    for (const auto& d : j.diagnostics) WARN(d);
    for (const auto& p : r.problems) WARN(p);
    WARN("Taunton: " << j.overlaps.size() << " overlapping pairs; every footprint is 8 m (no height attribute), so no "
                     "block is stepped");
    for (const auto& b : j.buildings) CHECK(b.cells.empty());
    CHECK(j.flat_roofed.empty());
    check_one_disk(j, r);  // buildings are protrusions, not handles
    // The large majority of the 401 footprints is in the scene (alone or inside a merged block).
    CHECK(j.buildings.size() - j.merged_groups + merged_footprints + 0 >= 350);
}

TEST_CASE("Taunton with 6, 9 and 12 m houses: the stepped blocks keep the scene one certified disk",
          "[modeling][buildings][taunton][stepped]") {
    // The real footprints carry no height; giving neighbours different ones (6, 9, 12 m by feature order) makes every
    // merged block of the town a stepped one: real terraces, semi-detached pairs, overlapping outbuildings.
    const std::string dir = std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data/";
    const geo::ElevationGrid grid = geo::read_elevation_grid(dir + "dtm.tif");
    geo::FootprintReadOptions fo;
    fo.target_crs_wkt = grid.crs_wkt;
    std::vector<geo::Footprint> fps = geo::read_footprints(dir + "buildings.shp", fo);
    for (std::size_t i = 0; i < fps.size(); ++i) fps[i].height_m = 6.0 + 3.0 * double(i % 3);
    const Vec3 origin{grid.origin_x + 0.5 * grid.cols * grid.cell_dx, grid.origin_y - 0.5 * grid.rows * grid.cell_dy, 0};
    const TerrainMesh terrain = facet_grid(grid, origin);
    const auto t0 = std::chrono::steady_clock::now();
    const JoinResult j = join_buildings(terrain, grid, fps, JoinOptions{}, false);
    const double join_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const MeshReport r = check_mesh(j.mesh);
    std::size_t stepped = 0, cells = 0;
    for (const auto& b : j.buildings) stepped += !b.cells.empty(), cells += b.cells.size();
    WARN("Taunton stepped: " << j.merged_groups << " merged blocks, " << stepped << " stepped (" << cells << " cells), "
         << j.flat_roofed.size() << " roofed flat, " << j.overlaps.size() << " overlapping pairs; join " << join_s
         << " s; " << j.mesh.triangle_count() << " triangles, Euler " << r.euler_characteristic);
    for (const auto& f : j.flat_roofed) WARN(f);
    for (const auto& p : r.problems) WARN(p);
    CHECK(stepped > 30);
    CHECK(j.flat_roofed.empty());
    check_one_disk(j, r);
    // Every roof triangle is at its cell's height, and the cells' roofs tile each block.
    for (const auto& b : j.buildings) {
        if (b.cells.empty()) continue;
        double cell_area = 0, block_area = 0;
        for (const auto& c : b.cells)
            for (const auto& ring : c.rings) cell_area += test::ring_area(ring);
        for (const auto& ring : b.rings) block_area += test::ring_area(ring);
        CHECK(cell_area == Approx(block_area).epsilon(1e-9));
    }
}

TEST_CASE("a void enclosed by a footprint disappears under the building", "[modeling][buildings]") {
    const Scene s = make_scene([](double x, double) { return 4 + 0.1 * x; }, {{10, 10}});
    REQUIRE(check_mesh(s.terrain.mesh).boundary_loops == 2);
    const JoinResult j =
        join_buildings(s.terrain, s.grid, {footprint("over-void", {rect(7.6, -12.7, 12.3, -7.4)}, 6.0, s.origin)},
                       JoinOptions{}, true);
    REQUIRE(j.buildings.size() == 1);
    check_scene(j, s, 1);  // the void's rim was under the building
}

TEST_CASE("random footprints on random grids never break the mesh", "[modeling][buildings][fuzz]") {
    // Random star polygons (some with a square courtyard, a third of the vertices snapped onto grid lines), random
    // cell sizes, voids: whatever is accepted must give a valid scene; whatever is not must be rejected with a reason.
    std::size_t accepted = 0, rejected = 0, stepped = 0, flat_roofed = 0;
    for (int seed = 0; seed < 150; ++seed) {
        INFO("seed " << seed);
        std::mt19937 rng(seed);
        std::uniform_real_distribution<double> h(0, 5), U(0, 1);
        const double dx = 0.5 + 2 * U(rng), dy = 0.5 + 2 * U(rng);
        std::vector<std::pair<int, int>> voids;
        for (int k = 0; k < 5; ++k) voids.push_back({int(U(rng) * 40), int(U(rng) * 40)});
        const auto grid = test::make_grid(40, 40, dx, dy, [&](double, double) { return h(rng); }, voids);
        const Vec3 o = test::origin_of(grid);
        const TerrainMesh terrain = facet_grid(grid, o);
        const MeshReport before = check_mesh(terrain.mesh);
        std::vector<geo::Footprint> fps;
        for (int i = 0; i < 30; ++i) {
            const double cx = U(rng) * 39 * dx, cy = -U(rng) * 39 * dy, a0 = U(rng) * 6.28, r = 0.3 + 3 * U(rng);
            const int m = 3 + int(U(rng) * 8);
            std::vector<Vec2> ring;
            for (int k = 0; k < m; ++k) {
                const double rr = r * (0.5 + 0.5 * U(rng));
                double x = cx + rr * std::cos(a0 + 6.283185 * k / m), y = cy + rr * std::sin(a0 + 6.283185 * k / m);
                if (U(rng) < 0.3) x = std::round(x / dx) * dx;
                if (U(rng) < 0.3) y = std::round(y / dy) * dy;
                ring.push_back({x, y});
            }
            std::vector<std::vector<Vec2>> rings{ring};
            if (U(rng) < 0.2) rings.push_back(rect(cx - 0.2 * r, cy - 0.2 * r, cx + 0.2 * r, cy + 0.2 * r, false));
            fps.push_back(footprint(std::to_string(i), rings, 3 + 10 * U(rng), o));
        }
        const JoinResult j = join_buildings(terrain, grid, fps, JoinOptions{}, false);
        const MeshReport r = check_mesh(j.mesh);
        CHECK(j.diagnostics.empty());
        CHECK(r.non_manifold_edges == 0);
        CHECK(r.inconsistent_edges == 0);
        CHECK(r.t_junctions == 0);
        CHECK(r.degenerate_triangles == 0);
        CHECK(r.unreferenced_vertices == 0);
        // Algorithm 5 itself may pinch at voids; the join must not add such vertices.
        CHECK(r.non_manifold_vertices <= before.non_manifold_vertices);
        for (const auto& x : j.rejected) CHECK(x.reason.rfind("building " + x.id + ": ", 0) == 0);
        accepted += j.buildings.size();
        rejected += j.rejected.size();
        for (const auto& b : j.buildings) stepped += !b.cells.empty();
        flat_roofed += j.flat_roofed.size();
        for (const auto& f : j.flat_roofed) CHECK_THAT(f, Catch::Contains("one flat roof at"));
    }
    WARN("fuzz: " << accepted << " blocks placed (" << stepped << " with stepped roofs, " << flat_roofed
                  << " of different heights roofed flat), " << rejected << " footprints rejected");
    CHECK(accepted > 1500);
    CHECK(stepped > 100);  // the random heights make most joined blocks stepped: the checks above cover them
}

TEST_CASE("OSM samples: buildings from OSM XML (GDAL's OSM driver) on a flat UTM terrain pass the certificate",
          "[modeling][buildings][osm]") {
    struct Sample {
        const char *dem, *vrt;
        std::size_t footprints;
    };
    for (const Sample& s : {Sample{"flat_utm32n.asc", "planet.vrt", 32}, Sample{"flat_utm10n.asc", "oakland.vrt", 23}}) {
        const std::string dir = std::string(UMBRA_TEST_DATA_DIR) + "/modeling/osm/";
        const geo::ElevationGrid grid = geo::read_elevation_grid(dir + s.dem);
        geo::FootprintReadOptions fo;
        fo.id_attribute = "id";
        fo.target_crs_wkt = grid.crs_wkt;  // WGS84 -> UTM
        const auto fps = geo::read_footprints(dir + s.vrt, fo);
        CHECK(fps.size() == s.footprints);
        std::size_t with_height = 0;
        for (const auto& f : fps) with_height += f.height_source != "default";
        CHECK(with_height > 0);  // building:levels x 3 m (+ roof:height) or height tags
        const Vec3 origin{std::round(grid.origin_x + 0.5 * grid.cols * grid.cell_dx),
                          std::round(grid.origin_y - 0.5 * grid.rows * grid.cell_dy), 0};
        const TerrainMesh t = facet_grid(grid, origin);
        const JoinResult j = join_buildings(t, grid, fps, JoinOptions{}, false);
        CHECK(j.buildings.size() + j.rejected.size() + j.merged_groups >= fps.size() / 2);
        CHECK(j.buildings.size() >= fps.size() / 2);
        const MeshReport r = check_mesh(j.mesh);
        CHECK(r.ok());
        CHECK(r.boundary_loops == 1);
        std::size_t stepped = 0;
        for (const auto& b : j.buildings) stepped += !b.cells.empty();
        WARN(s.vrt << ": " << j.buildings.size() << " buildings, " << stepped << " with stepped roofs, "
                   << j.flat_roofed.size() << " of different heights roofed flat, " << j.overlaps.size() << " overlaps");
        for (const auto& f : j.flat_roofed) WARN(f);
        for (const auto& o : j.overlaps) WARN(o);
        CHECK(j.flat_roofed.empty());
    }
}


TEST_CASE("two terraced houses of 6 m and 9 m: two roofs and one 3 m step wall", "[modeling][buildings][stepped]") {
    const Scene s = make_scene([](double, double) { return 20.0; });
    // Shared wall x = 9.7, y in [-12.6, -5.2] (7.4 m); every corner off the grid lines and diagonals.
    const JoinResult j = join_pair(s, rect(4.3, -12.6, 9.7, -5.2), 6.0, rect(9.7, -12.6, 15.3, -5.2), 9.0);
    REQUIRE(j.buildings.size() == 1);
    CHECK(j.rejected.empty());
    CHECK(j.flat_roofed.empty());
    CHECK(j.overlaps.empty());  // touching is not overlapping
    CHECK(j.nudged_vertices == 0);
    const auto& b = j.buildings[0];
    CHECK(b.id == "A+B");
    CHECK(b.roof_z == 29.0);
    REQUIRE(b.cells.size() == 2);
    for (const auto& c : b.cells) CHECK(c.roof_z == (c.id == "A" ? 26.0 : 29.0));
    CHECK(roof_z_at(b, 6.0, -8.0) == 26.0);
    CHECK(roof_z_at(b, 12.0, -8.0) == 29.0);
    check_scene(j, s, 1);
    const MeshReport r = check_mesh(j.mesh);
    CHECK(r.euler_characteristic == 1);  // still one disk
    CHECK(r.non_manifold_vertices == 0);
    // Step wall: exactly the shared wall's length × (9 − 6) m, only above the lower roof, facing the lower house.
    bool below = false;
    CHECK(wall_area_in_plane_x(j, 9.7, 26.0, below) == Approx(7.4 * 3.0).epsilon(tol));
    CHECK_FALSE(below);
    for (std::size_t t = 0; t < j.mesh.triangle_count(); ++t)
        if (j.mesh.kind[t] == SurfaceKind::wall && std::abs(test::centroid_xy(j.mesh, t).x - 9.7) < 1e-9)
            CHECK(j.mesh.normal(t).x == Approx(-1.0));
    // Roofs: each house's own area at its own height; walls: outer perimeters × heights + the step.
    CHECK(roof_area_at(j, 26.0) == Approx(5.4 * 7.4).epsilon(tol));
    CHECK(roof_area_at(j, 29.0) == Approx(5.6 * 7.4).epsilon(tol));
    CHECK(test::kind_area(j.mesh, SurfaceKind::wall, false) ==
          Approx((2 * 5.4 + 7.4) * 6.0 + (2 * 5.6 + 7.4) * 9.0 + 7.4 * 3.0).epsilon(tol));
    check_no_leaks(j, [](double x, double y) { return x > 4.3 && x < 15.3 && y > -12.6 && y < -5.2 ? (x < 9.7 ? 26.0 : 29.0) : 20.0; }, 1);
}

TEST_CASE("terraced houses whose shared wall lies on a grid line: the cells follow the nudged outline",
          "[modeling][buildings][stepped]") {
    const Scene s = make_scene([](double x, double y) { return 20.0 + 0.05 * x - 0.02 * y; });
    // The shared wall x = 10 is a grid line: its two ends (on the outline) are moved 4–9 mm off it, and the step wall
    // between the two roofs must move with them.
    const JoinResult j = join_pair(s, rect(4.3, -12.6, 10.0, -5.2), 6.0, rect(10.0, -12.6, 15.3, -5.2), 9.0);
    REQUIRE(j.buildings.size() == 1);
    CHECK(j.flat_roofed.empty());
    CHECK(j.nudged_vertices >= 2);
    const auto& b = j.buildings[0];
    REQUIRE(b.cells.size() == 2);
    check_scene(j, s, 1);
    const MeshReport r = check_mesh(j.mesh);
    CHECK(r.euler_characteristic == 1);
    CHECK(r.non_manifold_vertices == 0);
    // The roofs tile the placed outline exactly, each cell at its own height, 3 m apart.
    const double placed = test::ring_area(b.rings[0]);
    CHECK(test::kind_area(j.mesh, SurfaceKind::roof, true) == Approx(placed).epsilon(tol));
    CHECK(placed == Approx(11.0 * 7.4).margin(2 * 7.4 * 0.009));
    const double za = b.cells[0].id == "A" ? b.cells[0].roof_z : b.cells[1].roof_z;
    const double zb = b.cells[0].id == "A" ? b.cells[1].roof_z : b.cells[0].roof_z;
    CHECK(zb - za == Approx(3.0).epsilon(tol));
    CHECK(roof_area_at(j, za) == Approx(5.7 * 7.4).margin(7.4 * 0.009));
    CHECK(roof_area_at(j, zb) == Approx(5.3 * 7.4).margin(7.4 * 0.009));
    CHECK(roof_area_at(j, za) + roof_area_at(j, zb) == Approx(placed).epsilon(tol));
    // No wall below the lower roof near the shared wall (it would be an internal face).
    for (std::size_t t = 0; t < j.mesh.triangle_count(); ++t) {
        if (j.mesh.kind[t] != SurfaceKind::wall) continue;
        const Vec2 c = test::centroid_xy(j.mesh, t);
        if (std::abs(c.x - 10.0) < 0.01 && c.y > -12.5 && c.y < -5.3)
            for (auto v : j.mesh.triangles[t]) CHECK(j.mesh.vertices[v].z >= za - 1e-9);
    }
    check_no_leaks(j, [&](double x, double y) {
        if (std::abs(x - 10.0) < 0.01 || std::abs(y + 12.6) < 0.01 || std::abs(y + 5.2) < 0.01) return std::nan("");
        if (x > 4.3 && x < 15.3 && y > -12.6 && y < -5.2) return x < 10.0 ? za : zb;
        return 20.0 + 0.05 * x - 0.02 * y;
    }, 4);
}

TEST_CASE("an L of three houses of 6, 9 and 12 m on a slope: three roofs, two step walls", "[modeling][buildings][stepped]") {
    auto plane = [](double x, double y) { return 40.0 + 0.15 * x - 0.1 * y; };
    const Scene s = make_scene(plane);
    // A and B share x = 8.7 (4.15 m), B and C share y = -8.6 (4.65 m); all three meet in the outline corner
    // (8.7, -8.6), where the outside is the fourth quadrant.
    const std::vector<geo::Footprint> fps{footprint("A", {rect(3.3, -8.6, 8.7, -4.45)}, 6.0, s.origin),
                                          footprint("B", {rect(8.7, -8.6, 13.35, -4.45)}, 9.0, s.origin),
                                          footprint("C", {rect(8.7, -14.6, 13.35, -8.6)}, 12.0, s.origin)};
    const JoinResult j = test::join(s, fps);
    REQUIRE(j.buildings.size() == 1);
    CHECK(j.flat_roofed.empty());
    const auto& b = j.buildings[0];
    CHECK(b.id == "A+B+C");
    REQUIRE(b.cells.size() == 3);
    double za = 0, zb = 0, zc = 0;
    for (const auto& c : b.cells) (c.id == "A" ? za : c.id == "B" ? zb : zc) = c.roof_z;
    // One reference ground for the block (the mean along its outline): the steps are exactly 3 m.
    CHECK(zb - za == Approx(3.0).epsilon(tol));
    CHECK(zc - zb == Approx(3.0).epsilon(tol));
    check_scene(j, s, 1);
    const MeshReport r = check_mesh(j.mesh);
    CHECK(r.euler_characteristic == 1);
    CHECK(r.non_manifold_vertices == 0);
    // x = 8.7 also carries C's outer wall (y < -8.6): only the part above y = -8.6 is the A|B step.
    double step_ab = 0;
    for (std::size_t t = 0; t < j.mesh.triangle_count(); ++t) {
        if (j.mesh.kind[t] != SurfaceKind::wall) continue;
        bool on = true;
        for (auto v : j.mesh.triangles[t]) on = on && std::abs(j.mesh.vertices[v].x - 8.7) < 1e-9 && j.mesh.vertices[v].y > -8.6 - 1e-9;
        if (!on) continue;
        step_ab += j.mesh.area(t);
        for (auto v : j.mesh.triangles[t]) CHECK(j.mesh.vertices[v].z >= za - 1e-9);
    }
    CHECK(step_ab == Approx(4.15 * 3.0).epsilon(tol));
    double step_bc = 0;
    for (std::size_t t = 0; t < j.mesh.triangle_count(); ++t) {
        if (j.mesh.kind[t] != SurfaceKind::wall) continue;
        bool on = true;
        for (auto v : j.mesh.triangles[t]) on = on && std::abs(j.mesh.vertices[v].y + 8.6) < 1e-9 && j.mesh.vertices[v].x > 8.7 - 1e-9;
        if (!on) continue;
        step_bc += j.mesh.area(t);
        for (auto v : j.mesh.triangles[t]) CHECK(j.mesh.vertices[v].z >= zb - 1e-9);
    }
    CHECK(step_bc == Approx(4.65 * 3.0).epsilon(tol));
    CHECK(roof_area_at(j, za) == Approx(5.4 * 4.15).epsilon(tol));
    CHECK(roof_area_at(j, zb) == Approx(4.65 * 4.15).epsilon(tol));
    CHECK(roof_area_at(j, zc) == Approx(4.65 * 6.0).epsilon(tol));
    check_no_leaks(j, [&](double x, double y) {
        if (x > 3.3 && x < 8.7 && y > -8.6 && y < -4.45) return za;
        if (x > 8.7 && x < 13.35 && y > -8.6 && y < -4.45) return zb;
        if (x > 8.7 && x < 13.35 && y > -14.6 && y < -8.6) return zc;
        return plane(x, y);
    }, 2);
}

TEST_CASE("overlapping footprints: the overlap takes the taller roof and is reported", "[modeling][buildings][stepped]") {
    const Scene s = make_scene([](double, double) { return 5.0; });
    // B (9 m) overlaps A (6 m) by 1.1 m × 4.3 m: B's west corners lie inside A, A's east edge crosses B.
    const JoinResult j = join_pair(s, rect(3.3, -10.6, 9.8, -4.4), 6.0, rect(8.7, -9.4, 14.2, -5.1), 9.0);
    REQUIRE(j.buildings.size() == 1);
    REQUIRE(j.overlaps.size() == 1);
    CHECK_THAT(j.overlaps[0], Catch::Contains("buildings A and B overlap (4.73 m2)") && Catch::Contains("B's roof (9 m)"));
    CHECK(j.flat_roofed.empty());
    REQUIRE(j.buildings[0].cells.size() == 2);
    check_scene(j, s, 1);
    CHECK(check_mesh(j.mesh).euler_characteristic == 1);
    // B keeps its whole footprint at 14 m; A keeps the rest at 11 m; A's edge x = 9.8 inside B has no wall at all.
    CHECK(roof_area_at(j, 14.0) == Approx(5.5 * 4.3).epsilon(tol));
    CHECK(roof_area_at(j, 11.0) == Approx(6.5 * 6.2 - 1.1 * 4.3).epsilon(tol));
    bool below = false;
    CHECK(wall_area_in_plane_x(j, 9.8, 0, below) == Approx((1.2 + 0.7) * 6.0).epsilon(tol));  // outside B only
    for (std::size_t t = 0; t < j.mesh.triangle_count(); ++t)
        if (j.mesh.kind[t] == SurfaceKind::wall && std::abs(test::centroid_xy(j.mesh, t).x - 9.8) < 1e-9)
            CHECK_FALSE((test::centroid_xy(j.mesh, t).y > -9.4 && test::centroid_xy(j.mesh, t).y < -5.1));
    // B's west edge x = 8.7 is a 3 m step over A's roof, 4.3 m long.
    CHECK(wall_area_in_plane_x(j, 8.7, 11.0, below) == Approx(4.3 * 3.0).epsilon(tol));
    CHECK_FALSE(below);
    check_no_leaks(j, [](double x, double y) {
        if (x > 8.7 && x < 14.2 && y > -9.4 && y < -5.1) return 14.0;
        if (x > 3.3 && x < 9.8 && y > -10.6 && y < -4.4) return 11.0;
        return 5.0;
    }, 3);
}
