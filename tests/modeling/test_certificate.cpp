// Scene certificate (crossings, Hausdorff, vertical errors, terrain under buildings), the ray-leak property test, and
// the scene exporters.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "modeling/fixtures.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/certificate.hpp"
#include "umbra/modeling/decimate.hpp"
#include "umbra/modeling/scene_export.hpp"
#include "umbra/modeling/terrain.hpp"

using namespace umbra;
using namespace umbra::modeling;
using umbra::test::footprint;
using umbra::test::make_grid;
using umbra::test::origin_of;
using umbra::test::rect;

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
    s.grid = make_grid(30, 26, 2.0, 2.0, [&](double x, double y) { return 30 + 0.2 * x - 0.1 * y + noise(rng); });
    const Vec3 o = origin_of(s.grid);
    const TerrainMesh t = facet_grid(s.grid, o);
    std::vector<geo::Footprint> fps{
        footprint("t1", {rect(6.3, -20.1, 14.2, -10.3)}, 7, o), footprint("t2", {rect(14.2, -20.1, 21.7, -10.3)}, 11, o),
        footprint("c", {rect(30.5, -40.3, 48.2, -24.6), rect(36.1, -35.2, 42.3, -29.4, false)}, 9, o),
        footprint("h", {{{8.1, -42.2}, {17.3, -40.9}, {15.8, -31.4}, {7.2, -33.6}}}, 5, o)};
    s.joined = join_buildings(t, s.grid, fps, JoinOptions{}, true);
    return s;
}

// Segment–triangle crossing count (Möller–Trumbore on the open segment).
int crossings(const TriangleMesh& m, const Vec3& p, const Vec3& q) {
    int n = 0;
    const Vec3 d = q - p;
    for (const auto& t : m.triangles) {
        const Vec3 a = m.vertices[t[0]], e1 = m.vertices[t[1]] - a, e2 = m.vertices[t[2]] - a;
        const Vec3 h = cross(d, e2);
        const double det = dot(e1, h);
        if (std::abs(det) < 1e-15) continue;
        const Vec3 s = p - a;
        const double u = dot(s, h) / det;
        if (u < 0 || u > 1) continue;
        const Vec3 qv = cross(s, e1);
        const double v = dot(d, qv) / det;
        if (v < 0 || u + v > 1) continue;
        const double tt = dot(e2, qv) / det;
        if (tt > 0 && tt < 1) ++n;
    }
    return n;
}

}  // namespace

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
    const std::string j = c.to_json();
    for (const char* key : {"\"border_loops\": 1", "\"self_intersections\": 0", "\"t_junctions\": 0",
                            "\"euler_characteristic\"", "\"faces_under_buildings\": 0", "\"hausdorff_m\"",
                            "\"vertical_error_m\"", "\"orientation_consistent\": true", "\"min_angle_deg\""})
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
    b.id = "under";
    b.rings = {{{0.1, 0.1}, {1.5, 0.1}, {0.1, 1.5}}};
    const SceneCertificate c = certify_scene(m, {b});
    CHECK(c.faces_under_buildings == 1);
    CHECK_FALSE(c.ok());
}

TEST_CASE("Hausdorff distance of a plane shifted by 0.3 m", "[modeling][certificate]") {
    const auto g = make_grid(11, 11, 1.0, 1.0, [](double x, double) { return 0.1 * x; });
    const TerrainMesh a = facet_grid(g, origin_of(g));
    TerrainMesh b = a;
    for (auto& v : b.mesh.vertices) v.z += 0.3;
    const HausdorffStats h = hausdorff_distance(a.mesh, b.mesh, 0.5);
    // The perpendicular distance between parallel planes z = 0.1x and z = 0.1x + 0.3, but at the borders the
    // nearest point of the other sheet can be its edge: between 0.3·cos(atan 0.1) and 0.3.
    CHECK(h.a_to_b_m == Approx(0.3).margin(0.002));
    CHECK(h.b_to_a_m == Approx(0.3).margin(0.002));
    CHECK(h.a_to_b_rms_m > 0.29);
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
    CHECK(write_mitsuba_scene((dir / "mi").string(), s.joined.mesh, mats) == 3);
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
        CHECK(fs::exists(dir / "mi" / "meshes" / (std::string(m) + ".ply")));
    }
    CHECK_THAT(slurp(dir / "frame.json"), Catch::Contains("\"crs_name\": \"EPSG:27700\""));
    fs::remove_all(dir);
}
