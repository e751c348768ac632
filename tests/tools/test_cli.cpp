// The umbra tool end to end: a small real scenario in, the five outputs out; bad input gives "error: …" and a
// non-zero exit status.
#include <catch2/catch.hpp>

#include "tools/cli_support.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace fs = std::filesystem;
using Catch::Matchers::Contains;

namespace {

using Run = umbra::test::ToolRun;
using umbra::test::fresh_output_dir;
using umbra::test::run_tool;
using umbra::test::small_taunton_scenario;
using umbra::test::slurp;

std::string write_scenario(const std::string& name, const std::string& text) {
    const fs::path p = fs::path(UMBRA_TEST_DATA_DIR) / "taunton_small";
    const fs::path dir = fs::path(UMBRA_BINARY_DIR) / "cli-test";
    fs::create_directories(dir);
    // Same folder semantics: relative data paths resolve against the scenario's folder, so point at the data.
    std::string t = text;
    const std::string data = p.string();
    for (auto pos = t.find("@DATA@"); pos != std::string::npos; pos = t.find("@DATA@")) t.replace(pos, 6, data);
    const fs::path file = dir / name;
    std::ofstream(file) << t;
    return file.string();
}

}  // namespace

TEST_CASE("umbra run on a small Taunton scenario writes the five outputs", "[tools][cli]") {
    const fs::path out = fresh_output_dir("small-out");
    const Run r = run_tool("run " + small_taunton_scenario() + " --out " + out.string() + " --quiet", "small");
    INFO(r.err);
    REQUIRE(r.status == 0);
    CHECK(r.err.empty());  // --quiet: no progress
    CHECK_THAT(r.out, Contains("outputs in"));
    for (const char* f : {"coverage.tif", "coverage.png", "receivers.csv", "scene.glb", "summary.json"})
        CHECK(fs::exists(out / f));
    for (const auto& e : fs::directory_iterator(out)) CHECK(e.path().string().find(".tmp") == std::string::npos);

    const auto summary = nlohmann::json::parse(slurp(out / "summary.json"));
    CHECK(summary["scene"]["checks"]["ok"] == true);
    CHECK(summary["scene"]["checks"]["t_junctions"] == 0);
    CHECK(summary["scene"]["checks"]["non_manifold_edges"] == 0);
    CHECK(summary["scene"]["checks"]["boundary_loops"] == 1);  // the DEM's outer border only: no voids here
    CHECK(summary["buildings"]["read"] == 22);
    // Some of the 22 footprints cross the clipped DEM's border: they are reported by id, not silently dropped.
    const auto used = summary["buildings"]["used"].get<int>();
    const auto rejected = summary["buildings"]["rejected_count"].get<int>();
    CHECK(used > 0);
    CHECK(rejected > 0);
    for (const auto& rej : summary["buildings"]["rejected"]) {
        CHECK_FALSE(rej["id"].get<std::string>().empty());
        CHECK_FALSE(rej["reason"].get<std::string>().empty());
    }
    CHECK(summary["scene"]["wall_triangles"].get<int>() > 0);
    CHECK(summary["scene"]["roof_triangles"].get<int>() > 0);
    const double los = summary["receivers"]["los_fraction"];
    CHECK(los > 0.5);   // 35° elevation over low houses: most receivers see the satellite
    CHECK(los < 1.0);   // but not behind buildings

    // receivers.csv: header, one row per receiver, the named point last.
    std::ifstream csv(out / "receivers.csv");
    std::string header, line, last;
    std::getline(csv, header);
    // The foundation columns come first, in this order; later columns are documented in README.md.
    CHECK(header.rfind("rx,name,x,y,z,los,n_paths,path_gain_db,power_dbm", 0) == 0);
    std::size_t rows = 0;
    while (std::getline(csv, line)) ++rows, last = line;
    CHECK(rows == summary["receivers"]["count"].get<std::size_t>());
    CHECK_THAT(last, Contains(",street,"));
}

TEST_CASE("umbra run reports bad input with error: and a non-zero status", "[tools][cli][errors]") {
    SECTION("missing scenario file") {
        const Run r = run_tool("run /nonexistent/scenario.toml --quiet", "missing");
        CHECK(r.status != 0);
        CHECK_THAT(r.err, Contains("error: "));
        CHECK_THAT(r.err, Contains("/nonexistent/scenario.toml"));
    }
    SECTION("unknown key with a suggestion") {
        const auto s = write_scenario("typo.toml", "version = 1\n[terrain]\ndem = \"@DATA@/dtm.tif\"\n"
                                                   "[recievers]\nheight_m = 1.5\n");
        const Run r = run_tool("run " + s + " --quiet", "typo");
        CHECK(r.status == 2);
        CHECK_THAT(r.err, Contains("typo.toml:4"));
        CHECK_THAT(r.err, Contains("recievers"));
        CHECK_THAT(r.err, Contains("receivers"));
    }
    SECTION("a bad building stops the run when on_bad_building = fail") {
        const auto s = write_scenario("fail.toml", "version = 1\n[terrain]\ndem = \"@DATA@/dtm.tif\"\n"
                                                   "[buildings]\nfootprints = \"@DATA@/buildings.geojson\"\n"
                                                   "id_attribute = \"ogc_fid\"\non_bad_building = \"fail\"\n");
        const Run r = run_tool("run " + s + " --quiet --out " +
                                   (fs::path(UMBRA_BINARY_DIR) / "cli-test" / "fail-out").string(),
                               "fail");
        CHECK(r.status == 2);
        CHECK_THAT(r.err, Contains("error: "));
        CHECK_THAT(r.err, Contains("building"));
    }
}
