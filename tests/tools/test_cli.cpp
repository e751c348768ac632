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
    CHECK(summary["schema"] == "umbra-summary");
    CHECK(summary["command"] == "run");
    CHECK(summary["certificate"]["ok"] == true);
    CHECK(summary["certificate"]["t_junctions"] == 0);
    CHECK(summary["certificate"]["non_manifold_edges"] == 0);
    CHECK(summary["certificate"]["border_loops"] == 1);  // the DEM's outer border only: no voids here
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
    const double los = summary["results"]["coverage"]["los_fraction"];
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
    CHECK(rows == summary["results"]["receivers"]["count"].get<std::size_t>());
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

// ---- the output folder contract (README.md, Outputs; umbra/base/output_dir.hpp) ----
#include <unistd.h>

#include "umbra/base/output_dir.hpp"

#include <algorithm>
#include <vector>

TEST_CASE("umbra run into a folder another live run holds is refused, naming its pid", "[tools][cli][output]") {
    const fs::path out = fresh_output_dir("locked-out");
    const std::string holder = std::to_string(::getpid());
    const umbra::OutputFolder held(out.string(), "held.toml");  // this test process holds the folder's lock
    const Run r = run_tool("run " + small_taunton_scenario() + " --out " + out.string() + " --quiet", "locked");
    CHECK(r.status == 2);
    CHECK_THAT(r.err, Contains("another umbra run (pid " + holder + ")"));
    CHECK_THAT(r.err, Contains(out.string()));
    CHECK_FALSE(fs::exists(out / "summary.json"));   // refused before any work
    CHECK(slurp(out / ".umbra-lock") == holder + "\n");  // the holder's lock is left alone
}

TEST_CASE("umbra run: manifest.json names the run, leftovers of the previous run and stale temporaries go",
          "[tools][cli][output]") {
    const fs::path out = fresh_output_dir("manifest-out");
    const std::string cmd = "run " + small_taunton_scenario() + " --out " + out.string() + " --quiet";
    Run r = run_tool(cmd, "manifest-1");
    INFO(r.err);
    REQUIRE(r.status == 0);
    auto manifest = nlohmann::json::parse(slurp(out / "manifest.json"));
    CHECK(manifest["scenario"] == small_taunton_scenario());
    CHECK(manifest.contains("umbra_version"));
    CHECK(manifest.contains("started_utc"));
    CHECK(manifest.contains("finished_utc"));
    std::size_t named = 0;
    for (const auto& f : manifest["files"]) {
        const fs::path p = out / f["path"].get<std::string>();
        CHECK(fs::file_size(p) == f["size"].get<std::uintmax_t>());
        ++named;
    }
    for (const auto& e : fs::directory_iterator(out)) {
        const std::string name = e.path().filename().string();
        if (name == "manifest.json") continue;
        bool listed = false;
        for (const auto& f : manifest["files"]) listed = listed || f["path"] == name;
        INFO(name);
        CHECK(listed);  // every file the run wrote is named
    }
    CHECK(named >= 5);
    CHECK_FALSE(fs::exists(out / ".umbra-lock"));

    // As if the previous run had written old.csv; the user keeps notes.txt here; a killed run left a temporary.
    manifest["files"].push_back({{"path", "old.csv"}, {"size", 3}});
    std::ofstream(out / "manifest.json") << manifest.dump(2);
    std::ofstream(out / "old.csv") << "old";
    std::ofstream(out / "notes.txt") << "mine";
    std::ofstream(out / "receivers.csv.tmp-AbC123") << "partial";
    r = run_tool(cmd, "manifest-2");
    REQUIRE(r.status == 0);
    CHECK_FALSE(fs::exists(out / "old.csv"));
    CHECK(slurp(out / "notes.txt") == "mine");
    CHECK_FALSE(fs::exists(out / "receivers.csv.tmp-AbC123"));
    CHECK(slurp(out / "manifest.json").find("old.csv") == std::string::npos);
}

TEST_CASE("umbra run into a folder that cannot be created is an error naming it", "[tools][cli][output]") {
    const fs::path dir = fresh_output_dir("unwritable-out");
    fs::create_directories(dir);
    std::ofstream(dir / "a-file") << "x";
    const std::string out = (dir / "a-file" / "out").string();
    const Run r = run_tool("run " + small_taunton_scenario() + " --out " + out, "unwritable");
    CHECK(r.status == 2);
    CHECK_THAT(r.err, Contains(out));
    CHECK_THAT(r.err, Contains("cannot create the output folder"));
    CHECK(r.err.find("reading terrain") == std::string::npos);  // no stage ran: the DEM was not read
}

TEST_CASE("umbra scene: manifest.json names every file it wrote, the Mitsuba meshes included", "[tools][cli][output]") {
    const fs::path out = fresh_output_dir("scene-manifest-out");
    const Run r = run_tool("scene " + small_taunton_scenario() + " --out " + out.string() + " --quiet", "scene-manifest");
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto manifest = nlohmann::json::parse(slurp(out / "manifest.json"));
    std::vector<std::string> listed;
    for (const auto& f : manifest["files"]) {
        listed.push_back(f["path"].get<std::string>());
        CHECK(fs::file_size(out / listed.back()) == f["size"].get<std::uintmax_t>());
    }
    for (const auto& e : fs::recursive_directory_iterator(out)) {
        if (!e.is_regular_file()) continue;
        const std::string rel = e.path().lexically_relative(out).string();
        if (rel == "manifest.json") continue;
        INFO(rel);
        CHECK(std::find(listed.begin(), listed.end(), rel) != listed.end());
    }
}

TEST_CASE("command-line errors print error: and exit 2, --help and --version exit 0", "[tools][cli][errors]") {
    SECTION("a missing required argument") {
        const Run r = run_tool("run --quiet", "cli-missing-arg");
        CHECK(r.status == 2);
        CHECK_THAT(r.err, Contains("error: scenario is required"));
    }
    SECTION("a value out of its range") {
        const Run r = run_tool("scene " + small_taunton_scenario() + " --out " +
                                   fresh_output_dir("cli-range").string() + " --merge-grade 5 --quiet",
                               "cli-range-log");
        CHECK(r.status == 2);
        CHECK_THAT(r.err, Contains("error: "));
        CHECK_THAT(r.err, Contains("--merge-grade"));
    }
    SECTION("a value that is not a number") {
        const Run r = run_tool("scene " + small_taunton_scenario() + " --out " +
                                   fresh_output_dir("cli-nan").string() + " --merge-grade abc --quiet",
                               "cli-nan-log");
        CHECK(r.status == 2);
        CHECK_THAT(r.err, Contains("error: "));
        CHECK_THAT(r.err, Contains("abc"));
    }
    SECTION("an unknown subcommand or option") {
        const Run r = run_tool("frobnicate", "cli-unknown");
        CHECK(r.status == 2);
        CHECK_THAT(r.err, Contains("error: unknown subcommand 'frobnicate' (known: run reconstruct sky scene)"));
        const Run none = run_tool("", "cli-no-subcommand");
        CHECK(none.status == 2);
        CHECK_THAT(none.err, Contains("error: A subcommand is required"));
        const Run o = run_tool("run " + small_taunton_scenario() + " --bogus", "cli-unknown-option");
        CHECK(o.status == 2);
        CHECK_THAT(o.err, Contains("error: "));
        CHECK_THAT(o.err, Contains("--bogus"));
    }
    SECTION("--help and --version") {
        const Run h = run_tool("--help", "cli-help");
        CHECK(h.status == 0);
        CHECK_THAT(h.out, Contains("run"));
        CHECK_THAT(h.out, Contains("Exit status: 0 success, 1 internal error, 2 bad input"));
        CHECK_THAT(h.out, Contains("3 check failed"));
        const Run hs = run_tool("run --help", "cli-run-help");
        CHECK(hs.status == 0);
        CHECK_THAT(hs.out, Contains("--out"));
        const Run v = run_tool("--version", "cli-version");
        CHECK(v.status == 0);
        CHECK_THAT(v.out, Contains("umbra "));
    }
}

TEST_CASE("a scenario path that is a directory is refused as such", "[tools][cli][errors]") {
    const fs::path dir = fresh_output_dir("cli-dir-scenario");
    fs::create_directories(dir);
    const Run r = run_tool("run " + dir.string() + " --quiet", "cli-dir-log");
    CHECK(r.status == 2);
    CHECK_THAT(r.err, Contains("error: " + dir.string() + ": the scenario path is a directory"));
}
