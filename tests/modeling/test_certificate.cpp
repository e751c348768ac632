// Scene certificate (crossings, Hausdorff, vertical errors, terrain under buildings), the ray-leak property test, and
// the scene exporters.
#include <catch2/catch.hpp>

#include <filesystem>
#include <limits>
#include <queue>
#include <fstream>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "modeling/fixtures.hpp"
#include "umbra/base/geometry3d.hpp"
#include "umbra/geo/crs.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/certificate.hpp"
#include "umbra/modeling/decimate.hpp"
#include "umbra/modeling/scene_export.hpp"
#include "umbra/modeling/terrain.hpp"

using namespace umbra;
using namespace umbra::modeling;

namespace {

struct Scene {
    geo::ElevationGrid grid;
    JoinResult joined;
};

// Sloped rough ground with a terrace (two heights sharing a wall), a courtyard block and a lone house.
Scene city() {
    std::mt19937 rng(5);
    std::normal_distribution<double> noise(0, 0.05);
    Scene s;
    s.grid = test::make_grid(30, 26, 2.0, 2.0, [&](double x, double y) { return 30 + 0.2 * x - 0.1 * y + noise(rng); });
    const Vec3 o = test::origin_of(s.grid);
    const TerrainMesh t = facet_grid(s.grid, o);
    std::vector<geo::Footprint> fps{
        test::footprint("t1", {test::rect(6.3, -20.1, 14.2, -10.3)}, 7, o),
        test::footprint("t2", {test::rect(14.2, -20.1, 21.7, -10.3)}, 11, o),
        test::footprint("c", {test::rect(30.5, -40.3, 48.2, -24.6), test::rect(36.1, -35.2, 42.3, -29.4, false)}, 9, o),
        test::footprint("h", {{{8.1, -42.2}, {17.3, -40.9}, {15.8, -31.4}, {7.2, -33.6}}}, 5, o)};
    s.joined = join_buildings(t, s.grid, fps, JoinOptions{}, true);
    return s;
}

// Segment–triangle crossing count on the open segment (0 < t < 1).
int crossings(const TriangleMesh& m, const Vec3& p, const Vec3& q) {
    int n = 0;
    for (double t : umbra::test::segment_crossings(m, p, q)) n += t > 0 && t < 1;
    return n;
}

// Brute force for the Hausdorff tests: the distance from a point to a mesh by a scan of every triangle (closest
// point on a triangle as the library computes it), and the one-sided distance sup over `from` of
// d(p, to) by best-first branch and bound (the largest upper bound is split first), with the convexity bound over
// every triangle of `to` (no grid, no guess, no pruning).
double brute_distance(const Vec3& p, const TriangleMesh& m, std::size_t s) {
    const auto& t = m.triangles[s];
    return norm(p - closest_point_on_triangle(p, m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]));
}

double brute_distance(const Vec3& p, const TriangleMesh& m) {
    double d = std::numeric_limits<double>::infinity();
    for (std::size_t s = 0; s < m.triangles.size(); ++s) d = std::min(d, brute_distance(p, m, s));
    return d;
}

double brute_one_sided(const TriangleMesh& from, const TriangleMesh& to, double tol) {
    struct Tri {
        Vec3 p[3];
        double d[3];
        double bound;
    };
    auto bound = [&](const Vec3* p) {
        double u = std::numeric_limits<double>::infinity();
        for (std::size_t s = 0; s < to.triangles.size(); ++s)
            u = std::min(u, std::max({brute_distance(p[0], to, s), brute_distance(p[1], to, s),
                                      brute_distance(p[2], to, s)}));
        return u;
    };
    auto cmp = [](const Tri& a, const Tri& b) { return a.bound < b.bound; };
    std::priority_queue<Tri, std::vector<Tri>, decltype(cmp)> queue(cmp);
    double lower = 0;
    for (const auto& t : from.triangles) {
        Tri n;
        for (int k = 0; k < 3; ++k) n.p[k] = from.vertices[t[k]], n.d[k] = brute_distance(n.p[k], to);
        lower = std::max({lower, n.d[0], n.d[1], n.d[2]});
        n.bound = bound(n.p);
        queue.push(n);
    }
    while (!queue.empty() && queue.top().bound > lower + tol) {
        const Tri n = queue.top();
        queue.pop();
        const Vec3 m[3] = {(n.p[0] + n.p[1]) * 0.5, (n.p[1] + n.p[2]) * 0.5, (n.p[2] + n.p[0]) * 0.5};
        double md[3];
        for (int k = 0; k < 3; ++k) md[k] = brute_distance(m[k], to), lower = std::max(lower, md[k]);
        const Vec3 kids[4][3] = {{n.p[0], m[0], m[2]}, {m[0], n.p[1], m[1]}, {m[2], m[1], n.p[2]}, {m[0], m[1], m[2]}};
        for (const auto& k : kids) {
            Tri c;
            for (int i = 0; i < 3; ++i) c.p[i] = k[i], c.d[i] = brute_distance(k[i], to);
            c.bound = bound(c.p);
            queue.push(c);
        }
    }
    return lower;
}

TriangleMesh single_triangle(Vec3 a, Vec3 b, Vec3 c) {
    TriangleMesh m;
    m.vertices = {a, b, c};
    m.triangles = {{0, 1, 2}};
    m.kind = {SurfaceKind::terrain};
    m.building = {-1};
    return m;
}

}  // namespace

TEST_CASE("Hausdorff: grid search and bounds equal a brute-force branch and bound to 1e-9",
          "[modeling][certificate][hausdorff]") {
    // Two rough height fields over the same 6 m square on different grids (1.0 m and 1.5 m nodes).
    std::mt19937 rng(11);
    std::normal_distribution<double> noise(0, 0.2);
    const auto ga = test::make_grid(7, 7, 1.0, 1.0, [&](double x, double) { return 0.3 * std::sin(x) + noise(rng); });
    const auto gb = test::make_grid(5, 5, 1.5, 1.5, [&](double x, double) { return 0.1 + 0.02 * x + noise(rng); });
    const TerrainMesh a = facet_grid(ga, test::origin_of(ga)), b = facet_grid(gb, test::origin_of(ga));
    const HausdorffStats h = hausdorff_distance(a.mesh, b.mesh, 1e-10);
    const double ab = brute_one_sided(a.mesh, b.mesh, 1e-10), ba = brute_one_sided(b.mesh, a.mesh, 1e-10);
    CHECK(h.within_tolerance);
    CHECK(std::abs(h.a_to_b_m - ab) < 1e-9);
    CHECK(std::abs(h.b_to_a_m - ba) < 1e-9);
    CHECK(h.symmetric_m == std::max(h.a_to_b_m, h.b_to_a_m));
    CHECK(h.a_to_b_upper_m - h.a_to_b_m <= 1e-10 * (1 + 1e-6));
    CHECK(h.b_to_a_upper_m - h.b_to_a_m <= 1e-10 * (1 + 1e-6));
    // From b the farthest point is not a vertex (a vertex sampling would miss it); from a it is a noise spike.
    double at_b = 0;
    for (const auto& v : b.mesh.vertices) at_b = std::max(at_b, brute_distance(v, a.mesh));
    CHECK(at_b < h.b_to_a_m - 1e-3);
}

TEST_CASE("Hausdorff: a maximum inside a triangle, under a pyramid's apex", "[modeling][certificate][hausdorff]") {
    // A flat triangle under a square pyramid (apex (0.5, 0.5, c), faces of slope k, base 4 m wide): the farthest point
    // of the triangle from the pyramid is under the apex, at distance c / sqrt(1 + k²) from each face's plane, and no
    // subdivision point of the triangle falls there exactly (its barycentric coordinates are not dyadic).
    const double c = 1.0, k = 0.5, half = 2.0, base_z = c - k * half;
    TriangleMesh pyramid;
    pyramid.vertices = {{0.5 - half, 0.5 - half, base_z}, {0.5 + half, 0.5 - half, base_z},
                        {0.5 + half, 0.5 + half, base_z}, {0.5 - half, 0.5 + half, base_z}, {0.5, 0.5, c}};
    pyramid.triangles = {{0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}};
    pyramid.kind.assign(4, SurfaceKind::roof);
    pyramid.building.assign(4, 0);
    const TriangleMesh flat = single_triangle({0.1, 0.1, 0}, {0.93, 0.2, 0}, {0.37, 0.9, 0});
    const HausdorffStats h = hausdorff_distance(flat, pyramid, 1e-11);
    const double exact = c / std::sqrt(1 + k * k);
    CHECK(h.within_tolerance);
    CHECK(h.a_to_b_m == Approx(exact).margin(1e-9));
    CHECK(h.a_to_b_upper_m >= exact - 1e-12);
    // The triangle's corners alone (what a vertex sampling sees) fall well short.
    for (const auto& v : flat.vertices) CHECK(brute_distance(v, pyramid) < exact - 0.05);
}

TEST_CASE("certificate of a joined scene", "[modeling][certificate]") {
    const Scene s = city();
    REQUIRE(s.joined.buildings.size() == 3);  // the terrace is united (t1+t2), the courtyard block, the house
    const SceneCertificate c = certify_scene(s.joined.mesh, s.joined.buildings, &s.grid, &s.joined.mesh, 0.5);
    CHECK(c.ok());
    CHECK(c.bounded);
    CHECK_FALSE(c.closed);
    CHECK(c.mesh.boundary_loops == 1);
    CHECK(c.self_intersections == 0);
    CHECK(c.faces_under_buildings == 0);
    REQUIRE(c.vertical);
    CHECK(c.vertical->nodes > 500);
    CHECK(c.vertical->uncovered == 0);
    CHECK(c.vertical->max_m < 1e-9);
    REQUIRE(c.hausdorff);
    CHECK(c.hausdorff->symmetric_m < 1e-6);
    CHECK(c.hausdorff->symmetric_upper_m < 1e-6);  // a proven bound, not a sample: the scene is its own source
    CHECK(c.hausdorff->within_tolerance);
    const std::string j = c.to_json();
    for (const char* key : {"\"border_loops\": 1", "\"self_intersections\": 0", "\"t_junctions\": 0",
                            "\"euler_characteristic\"", "\"faces_under_buildings\": 0", "\"hausdorff_m\"",
                            "\"vertical_error_m\"", "\"orientation_consistent\": true", "\"min_angle_deg\"",
                            "not sampled", "\"symmetric_upper\"", "\"within_tolerance\": true"})
        CHECK_THAT(j, Catch::Contains(key));
}

TEST_CASE("crossing triangles and terrain under a building are found", "[modeling][certificate]") {
    TriangleMesh m;
    m.vertices = {{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {0.5, 0.5, -1}, {0.5, 0.5, 1}, {1.5, 1.5, 0}};
    m.triangles = {{0, 1, 2}, {3, 4, 5}};
    m.kind = {SurfaceKind::terrain, SurfaceKind::terrain};
    m.building = {-1, -1};
    std::vector<std::string> ex;
    CHECK(count_self_intersections(m, &ex) == 1);
    CHECK_THAT(ex.at(0), Catch::Contains("cross"));
    PlacedBuilding b;
    b.id = "under \"the\" \\ roof\t1";
    b.rings = {{{0.1, 0.1}, {1.5, 0.1}, {0.1, 1.5}}};
    const SceneCertificate c = certify_scene(m, {b});
    CHECK(c.faces_under_buildings == 1);
    CHECK_FALSE(c.ok());
    // The problems name the building as given, and the JSON stays valid whatever the id holds.
    nlohmann::json j;
    REQUIRE_NOTHROW(j = nlohmann::json::parse(c.to_json()));
    CHECK(j.at("faces_under_buildings") == 1);
    CHECK(j.at("problems").back() == "terrain triangle 0 under building " + b.id);
}

TEST_CASE("a scene that lost its source's topology (a hole) is not certified", "[modeling][certificate]") {
    // The class the West-Oakland decimation family found (noise 1 m, seed 1, bound 0.5 m, grade 1: 2 border loops,
    // χ = 0, every other check passing): a terrain disk with one interior triangle missing has two border loops
    // and χ = 0 against the source's 1 and 1 (V − E + F: the same V and E, one face fewer). Against itself the
    // source certifies and says its topology was kept.
    const auto g = test::make_grid(6, 6, 1.0, 1.0, [](double x, double y) { return 0.1 * x + 0.05 * y; });
    const TerrainMesh source = facet_grid(g, test::origin_of(g));
    const SceneCertificate same = certify_scene(source.mesh, {}, &g, &source.mesh);
    CHECK(same.ok());
    REQUIRE(same.source_boundary_loops);
    CHECK(*same.source_boundary_loops == 1);
    CHECK(*same.source_euler_characteristic == 1);
    CHECK_THAT(same.to_json(), Catch::Contains("\"kept\": true"));
    TriangleMesh holed = source.mesh;
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const auto& v : holed.vertices) x0 = std::min(x0, v.x), x1 = std::max(x1, v.x), y0 = std::min(y0, v.y), y1 = std::max(y1, v.y);
    auto inside = [&](std::uint32_t k) {
        const auto& v = holed.vertices[k];
        return v.x > x0 + 0.5 && v.x < x1 - 0.5 && v.y > y0 + 0.5 && v.y < y1 - 0.5;
    };
    std::size_t interior = 0;   // the first triangle none of whose corners is on the border
    while (interior < holed.triangles.size() &&
           !(inside(holed.triangles[interior][0]) && inside(holed.triangles[interior][1]) &&
             inside(holed.triangles[interior][2])))
        ++interior;
    REQUIRE(interior < holed.triangles.size());
    holed.triangles.erase(holed.triangles.begin() + std::ptrdiff_t(interior));
    holed.kind.erase(holed.kind.begin() + std::ptrdiff_t(interior));
    holed.building.erase(holed.building.begin() + std::ptrdiff_t(interior));
    const SceneCertificate c = certify_scene(holed, {}, nullptr, &source.mesh);
    CHECK(c.mesh.boundary_loops == 2);
    CHECK(c.mesh.euler_characteristic == 0);
    CHECK_FALSE(c.ok());
    REQUIRE_FALSE(c.problems.empty());
    CHECK(c.problems.front() == "2 border loops and Euler characteristic 0, the source has 1 and 1 (a hole opened or "
                                "borders joined)");
    CHECK_THAT(c.to_json(), Catch::Contains("\"kept\": false"));
}

TEST_CASE("Hausdorff distance of a plane shifted by 0.3 m", "[modeling][certificate]") {
    const auto g = test::make_grid(11, 11, 1.0, 1.0, [](double x, double) { return 0.1 * x; });
    const TerrainMesh a = facet_grid(g, test::origin_of(g));
    TerrainMesh b = a;
    for (auto& v : b.mesh.vertices) v.z += 0.3;
    const HausdorffStats h = hausdorff_distance(a.mesh, b.mesh, 1e-4);
    // The perpendicular distance between parallel planes z = 0.1x and z = 0.1x + 0.3, but at the borders the
    // nearest point of the other sheet can be its edge: between 0.3·cos(atan 0.1) and 0.3.
    CHECK(h.a_to_b_m == Approx(0.3).margin(0.002));
    CHECK(h.b_to_a_m == Approx(0.3).margin(0.002));
    CHECK(h.within_tolerance);
    CHECK(h.a_to_b_upper_m >= h.a_to_b_m);
    CHECK(h.a_to_b_upper_m <= h.a_to_b_m + 1e-4);
    CHECK(h.a_to_b_rms_m > 0.29);
    CHECK(h.a_to_b_rms_m <= h.a_to_b_upper_m);
    const VerticalErrorStats v = vertical_error_at_nodes(b.mesh, g);
    CHECK(v.max_m == Approx(0.3));
    CHECK(v.rms_m == Approx(0.3));
}

TEST_CASE("ray leak: segments from below the ground to above a roof always cross the surface an odd number of times",
          "[modeling][certificate][watertight]") {
    const Scene s = city();
    DecimateOptions opt;
    opt.max_vertical_error_m = 0.3;
    const DecimateResult d = decimate(s.joined.mesh, opt, &s.grid);
    // The decimated scene passes the certificate, the surface bound included.
    const SceneCertificate cert = certify_scene(d.mesh, s.joined.buildings, &s.grid, &s.joined.mesh, 1e-2);
    CHECK(cert.ok(0.3));
    REQUIRE(cert.vertical);
    CHECK(cert.vertical->surface_checked);
    CHECK(cert.vertical->surface_max_m <= 0.3 * (1 + 1e-9));
    CHECK(cert.mesh.euler_characteristic == check_mesh(s.joined.mesh).euler_characteristic);
    std::mt19937 rng(17);
    std::uniform_real_distribution<double> jitter(-0.3, 0.3), u01(0, 1);
    for (const TriangleMesh* m : {&s.joined.mesh, &d.mesh}) {
        int leaks = 0, rays = 0;
        for (const auto& b : s.joined.buildings) {
            // Aim at points just above the roof near every outline vertex (the wall-roof and wall-terrain junctions).
            for (const auto& ring : b.rings)
                for (std::size_t i = 0; i < ring.size(); ++i)
                    for (int k = 0; k < 20; ++k) {
                        const Vec2 a = ring[i], c = ring[(i + 1) % ring.size()];
                        const double t = u01(rng);
                        const Vec3 target{a.x + t * (c.x - a.x) + 0.05 * jitter(rng), a.y + t * (c.y - a.y) + 0.05 * jitter(rng),
                                          b.roof_z + 0.02};
                        const Vec3 from{target.x + 20 * jitter(rng), target.y + 20 * jitter(rng), b.base_z - 5};
                        if (!test::in_polygon({target.x, target.y}, b.rings)) continue;  // jittered outside: skip
                        ++rays;
                        if (crossings(*m, from, target) % 2 == 0) ++leaks;
                    }
        }
        CHECK(rays > 100);
        CHECK(leaks == 0);
    }
}

TEST_CASE("scene exporters: PLY, OBJ with materials, Mitsuba scene, frame", "[modeling][export]") {
    namespace fs = std::filesystem;
    const Scene s = city();
    const fs::path dir = fs::temp_directory_path() / "umbra_test_export";
    fs::remove_all(dir);
    fs::create_directories(dir);
    SceneMaterials mats;
    write_scene_ply((dir / "s.ply").string(), s.joined.mesh);
    write_scene_obj((dir / "s.obj").string(), s.joined.mesh, mats);
    CHECK(write_mitsuba_scene((dir / "mi").string(), s.joined.mesh, mats).shapes == 3);
    write_scene_frame((dir / "frame.json").string(), s.joined.mesh.origin, "EPSG:27700", "WKT", 0.5);
    auto slurp = [](const fs::path& p) {
        std::ifstream f(p, std::ios::binary);
        std::stringstream ss;
        ss << f.rdbuf();
        return ss.str();
    };
    const std::string ply = slurp(dir / "s.ply");
    CHECK_THAT(ply, Catch::StartsWith("ply\nformat binary_little_endian 1.0"));
    CHECK_THAT(ply, Catch::Contains("element face " + std::to_string(s.joined.mesh.triangle_count())));
    CHECK_THAT(ply, Catch::Contains("property uchar material"));
    const std::string obj = slurp(dir / "s.obj");
    CHECK_THAT(obj, Catch::Contains("mtllib s.mtl"));
    CHECK_THAT(obj, Catch::Contains("usemtl brick"));
    CHECK_THAT(slurp(dir / "s.mtl"), Catch::Contains("newmtl medium_dry_ground"));
    const std::string xml = slurp(dir / "mi" / "scene.xml");
    for (const char* m : {"concrete", "brick", "medium_dry_ground"}) {
        CHECK_THAT(xml, Catch::Contains(std::string("id=\"mat-itu_") + m + "\""));
        CHECK(fs::exists(dir / "mi" / "meshes" / ("mesh-" + std::string(m) + ".ply")));
    }
    CHECK_THAT(slurp(dir / "frame.json"), Catch::Contains("\"crs_name\": \"EPSG:27700\""));
    for (const auto& e : fs::recursive_directory_iterator(dir))  // every temporary file renamed or removed
        CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
    fs::remove_all(dir);
}

TEST_CASE("scene frame: a CRS name and WKT with quotes, backslashes and control characters stay valid JSON",
          "[modeling][export]") {
    namespace fs = std::filesystem;
    const fs::path dir = fs::temp_directory_path() / "umbra_test_frame";
    fs::remove_all(dir);
    fs::create_directories(dir);
    const std::string name = "My \"local\" grid \\ C:\\data\\dtm.tif";
    const std::string wkt = "LOCAL_CS[\"a \\ b\",\n\tUNIT[\"metre\",1]]\x01 \u00b0";
    const Vec3 origin{322000.5, 129800, -0.25};
    write_scene_frame((dir / "frame.json").string(), origin, name, wkt, -0.867092102470111);
    std::ifstream f(dir / "frame.json", std::ios::binary);
    std::stringstream text;
    text << f.rdbuf();
    nlohmann::json j;
    REQUIRE_NOTHROW(j = nlohmann::json::parse(text.str()));
    CHECK(j.at("crs_name") == name);
    CHECK(j.at("crs_wkt") == wkt);
    CHECK(j.at("origin_in_crs") == nlohmann::json::array({322000.5, 129800, -0.25}));
    CHECK(j.at("meridian_convergence_deg").get<double>() == -0.867092102470111);
    CHECK(j.at("units") == "m");
    // The layout: one member per line, the origin on one line.
    CHECK_THAT(text.str(), Catch::Contains("\n  \"origin_in_crs\": [322000.5, 129800, -0.25],\n"));
    fs::remove_all(dir);
}
