// umbra scene end to end: the scene of a small real scenario, without tracing, in every export format, with its
// certificate and frame.
#include <catch2/catch.hpp>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "tools/cli_support.hpp"

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using umbra::test::fresh_output_dir;
using umbra::test::run_tool;
using umbra::test::small_taunton_scenario;
using umbra::test::slurp;

namespace {
/// The count of "element NAME N" in a PLY header.
long ply_count(const std::string& ply, const std::string& element) {
    const auto pos = ply.find("element " + element + " ");
    if (pos == std::string::npos) return -1;
    return std::stol(ply.substr(pos + element.size() + 9));
}
}  // namespace

TEST_CASE("umbra scene writes glb, PLY, OBJ, Mitsuba XML, frame and certificate", "[tools][cli][scene]") {
    const fs::path out = fresh_output_dir("scene-out");
    const auto r = run_tool("scene " + small_taunton_scenario() + " --out " + out.string() + " -q", "scene");
    INFO(r.err);
    REQUIRE(r.status == 0);
    for (const char* f : {"scene.glb", "scene.ply", "scene.obj", "scene.mtl", "frame.json", "summary.json",
                          "mitsuba/scene.xml"})
        CHECK(fs::exists(out / f));

    const auto summary = nlohmann::json::parse(slurp(out / "summary.json"));
    const auto& cert = summary["certificate"];
    CHECK(cert["ok"] == true);
    CHECK(cert["border_loops"] == 1);
    CHECK(cert["t_junctions"] == 0);
    CHECK(cert["non_manifold_edges"] == 0);
    CHECK(cert["self_intersections"] == 0);
    CHECK(cert["faces_under_buildings"] == 0);
    CHECK(cert["orientation_consistent"] == true);
    // A disc-like shell (terrain with protrusions, one border): V − E + F = 1.
    CHECK(cert["euler_characteristic"] == 1);
    CHECK(cert["vertices"].get<long>() - cert["edges"].get<long>() + cert["triangles"].get<long>() == 1);

    // The PLY holds the certified mesh itself.
    const std::string ply = slurp(out / "scene.ply");
    CHECK(ply_count(ply, "face") == cert["triangles"].get<long>());
    CHECK(ply_count(ply, "vertex") == cert["vertices"].get<long>());

    // Every PLY the Mitsuba scene names exists, and together they hold every triangle.
    const std::string xml = slurp(out / "mitsuba/scene.xml");
    long faces = 0;
    for (std::size_t pos = xml.find("meshes/"); pos != std::string::npos; pos = xml.find("meshes/", pos + 1)) {
        const std::string file = xml.substr(pos, xml.find('"', pos) - pos);
        INFO(file);
        REQUIRE(fs::exists(out / "mitsuba" / file));
        faces += ply_count(slurp(out / "mitsuba" / file), "face");
    }
    CHECK(faces == cert["triangles"].get<long>());

    const auto frame = nlohmann::json::parse(slurp(out / "frame.json"));
    CHECK_THAT(frame["crs_name"].get<std::string>(), Contains("British National Grid"));
    CHECK(frame["origin_in_crs"].size() == 3);
}

TEST_CASE("umbra scene reports a missing scenario with error:", "[tools][cli][scene][errors]") {
    const auto r = run_tool("scene /nonexistent/s.toml --out " + (fs::path(UMBRA_BINARY_DIR) / "cli-test" / "scene-missing-out").string() + " -q", "scene-missing");
    CHECK(r.status == 2);
    CHECK_THAT(r.err, Contains("error: "));
}
