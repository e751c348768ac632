// Distributed runs (umbra/scenarios/distributed.hpp, docs/cluster.md): the truth is the plain single-process run.
// A tiled run — one process with --tile-size, or mpirun -n 1, 2, 3, 4 (oversubscribed) — must write the same bytes;
// a run killed (-9) at several points and resumed must too; a changed scenario is refused on --resume; bad input on
// a rank stops the job with one error. The MPI cases are skipped with a warning when umbra was built without MPI or
// no launcher was found.
#include <catch2/catch.hpp>
#include <gdal_priv.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include <nlohmann/json.hpp>

#include "support/errors.hpp"
#include "tools/cli_support.hpp"
#include "umbra/base/mpi.hpp"
#include "umbra/scenarios/adapters.hpp"
#include "umbra/scenarios/scenario.hpp"
#include "umbra/scenarios/scene_build.hpp"
#include "umbra/scenarios/work_units.hpp"

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using umbra::test::slurp;

namespace {

const fs::path& work_dir() {
    // Created on first use: CTest runs each case alone, in any order.
    static const fs::path dir = [] {
        const fs::path d = fs::path(UMBRA_BINARY_DIR) / "mpi-test";
        fs::create_directories(d);
        return d;
    }();
    return dir;
}

/// The small Taunton scenario with second-order reflections and diffraction (so that the tracer's candidate indices
/// over the receivers are exercised), with absolute data paths. `height_m` changes the receivers (a changed
/// scenario for --resume). `light`: first-order reflections only, for the tests of the unit machinery (kill,
/// resume, errors, memory), whose truth does not depend on the mechanisms traced and which run the scenario often.
fs::path scenario_file(const std::string& name, double height_m = 1.5, bool light = false) {
    const std::string data = std::string(UMBRA_TEST_DATA_DIR) + "/taunton_small/";
    fs::create_directories(work_dir());
    const fs::path p = work_dir() / (name + ".toml");
    std::ofstream(p) << "version = 1\nname = \"mpi_small\"\n[terrain]\ndem = \"" << data << "dtm.tif\"\n"
                     << "[buildings]\nfootprints = \"" << data << "buildings.geojson\"\nid_attribute = \"ogc_fid\"\n"
                     << "default_height_m = 8.0\n[source]\nkind = \"satellite\"\nazimuth_deg = 135.0\n"
                     << "elevation_deg = 35.0\nfrequency_hz = 1575.42e6\neirp_dbm = 57.0\n"
                     << "[receivers]\ngrid_spacing_m = 4.0\nheight_m = " << height_m << "\n"
                     << "[[receivers.point]]\nname = \"street\"\nx = 321960.0\ny = 129820.0\nheight_m = 1.5\n"
                     << (light ? "[trace]\nmax_reflection_order = 1\n" : "[trace]\nmax_reflection_order = 2\ndiffraction = true\n")
                     << ""
                     << "[output]\nreport = false\nkmz = false\n";
    return p;
}

struct Run {
    int status = -1;
    std::string out, err;
};

/// Runs a shell command line, stdout and stderr kept in files named after `tag`.
Run shell(const std::string& command, const std::string& tag) {
    const fs::path o = work_dir() / (tag + ".stdout"), e = work_dir() / (tag + ".stderr");
    const int raw = std::system((command + " >" + o.string() + " 2>" + e.string()).c_str());
    Run r;
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    r.out = slurp(o);
    r.err = slurp(e);
    return r;
}

std::string tool() { return UMBRA_TOOL_PATH; }

/// The launcher's command line for n ranks, or "" when MPI is not available. OpenMPI refuses root and more ranks
/// than cores unless told; MPICH's Hydra needs neither flag.
std::string mpirun(int n) {
    static const std::string launcher = [] {
        if (!umbra::mpi::built() || std::string(UMBRA_MPIEXEC).empty() || !fs::exists(UMBRA_MPIEXEC)) return std::string();
        const Run v = shell(std::string(UMBRA_MPIEXEC) + " --version", "mpiexec-version");
        std::string l = UMBRA_MPIEXEC;
        if ((v.out + v.err).find("Open MPI") != std::string::npos || (v.out + v.err).find("OpenRTE") != std::string::npos)
            l = "OMPI_MCA_btl_vader_single_copy_mechanism=none OMPI_MCA_rmaps_base_oversubscribe=1 " + l +
                " --oversubscribe --allow-run-as-root --mca btl self,vader";
        return l;
    }();
    if (launcher.empty()) return "";
    return launcher + " -n " + std::to_string(n) + " ";
}

bool mpi_available(const char* test) {
    if (!mpirun(1).empty()) return true;
    WARN(std::string(test) + ": skipped, " +
         (umbra::mpi::built() ? "no MPI launcher (mpirun/mpiexec) found" : "umbra was built without MPI (UMBRA_MPI=OFF)"));
    return false;
}

/// The outputs whose bytes must not depend on the decomposition (coverage.tif: in the single-process layout; the
/// tiled layout's VRT reads its values bit for bit). scene.glb: written by the last rank of several.
const std::vector<std::string> compared = {"receivers.csv", "paths.csv", "paths.geojson", "coverage.tif",
                                           "coverage.png", "coverage_category.png", "coverage_reflection_co.png",
                                           "coverage_diffraction_co.png", "scene.glb"};

void require_vrt_matches(const fs::path& tif_path, const fs::path& vrt_path);

/// The plain single-process run of `scenario` (once per scenario file): its folder.
const fs::path& reference_dir(const fs::path& scenario) {
    static std::map<std::string, fs::path> done;
    auto it = done.find(scenario.string());
    if (it != done.end()) return it->second;
    const fs::path out = work_dir() / ("ref-" + scenario.stem().string());
    fs::remove_all(out);
    const Run r = shell(tool() + " run " + scenario.string() + " -q --out " + out.string(), "ref-" + scenario.stem().string());
    INFO(r.err);
    REQUIRE(r.status == 0);
    REQUIRE(fs::exists(out / "manifest.json"));
    return done.emplace(scenario.string(), out).first->second;
}

/// The reference: the plain single-process run of `scenario`, once per scenario file.
const fs::path& reference(const fs::path& scenario) {
    static std::map<std::string, fs::path> done;
    auto it = done.find(scenario.string());
    if (it != done.end()) return it->second;
    const fs::path out = work_dir() / ("ref-" + scenario.stem().string());
    fs::remove_all(out);
    const Run r = shell(tool() + " run " + scenario.string() + " -q --out " + out.string(), "ref-" + scenario.stem().string());
    INFO(r.err);
    REQUIRE(r.status == 0);
    for (const auto& f : compared)  // a light scenario traces no diffraction: no diffraction map
        if (f.find("diffraction") == std::string::npos) REQUIRE(fs::exists(out / f));
    return done.emplace(scenario.string(), out).first->second;
}

void require_same_bytes(const fs::path& ref, const fs::path& got) {
    for (const auto& f : compared) {
        INFO("file " << f << " of " << got.string());
        if (!fs::exists(ref / f)) {  // the diffraction map of a light scenario
            CHECK(!fs::exists(got / f));
            continue;
        }
        if (f == "coverage.tif" && !fs::exists(got / f) && fs::exists(got / "coverage_tiles.vrt")) {
            // The tiled layout: no coverage.tif, and the VRT of the ranks' tiles reads the same values.
            require_vrt_matches(ref / f, got / "coverage_tiles.vrt");
            CHECK(fs::exists(got / "tiles"));
            continue;
        }
        REQUIRE(fs::exists(got / f));
        CHECK(slurp(ref / f) == slurp(got / f));
    }
    CHECK(fs::exists(got / "manifest.json"));
}

std::size_t count_of(const std::string& text, const std::string& what) {
    std::size_t n = 0;
    for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
    return n;
}

/// Every band of the VRT equals the GeoTIFF's, bit for bit, with the same name, georeferencing, NoData and category
/// names (GDAL reads both).
void require_vrt_matches(const fs::path& tif_path, const fs::path& vrt_path) {
    INFO("VRT " << vrt_path.string() << " against " << tif_path.string());
    GDALAllRegister();
    auto* tif = static_cast<GDALDataset*>(GDALOpen(tif_path.c_str(), GA_ReadOnly));
    auto* vrt = static_cast<GDALDataset*>(GDALOpen(vrt_path.c_str(), GA_ReadOnly));
    REQUIRE(tif);
    REQUIRE(vrt);
    REQUIRE(vrt->GetRasterCount() == tif->GetRasterCount());
    REQUIRE(vrt->GetRasterXSize() == tif->GetRasterXSize());
    REQUIRE(vrt->GetRasterYSize() == tif->GetRasterYSize());
    double ga[6], gb[6];
    tif->GetGeoTransform(ga);
    vrt->GetGeoTransform(gb);
    for (int k = 0; k < 6; ++k) CHECK(ga[k] == gb[k]);
    const int w = tif->GetRasterXSize(), h = tif->GetRasterYSize();
    std::vector<float> a(std::size_t(w) * std::size_t(h)), b(a.size());
    for (int band = 1; band <= tif->GetRasterCount(); ++band) {
        INFO("band " << band);
        REQUIRE(tif->GetRasterBand(band)->RasterIO(GF_Read, 0, 0, w, h, a.data(), w, h, GDT_Float32, 0, 0) == CE_None);
        REQUIRE(vrt->GetRasterBand(band)->RasterIO(GF_Read, 0, 0, w, h, b.data(), w, h, GDT_Float32, 0, 0) == CE_None);
        CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
        CHECK(std::string(tif->GetRasterBand(band)->GetDescription()) == vrt->GetRasterBand(band)->GetDescription());
        int has_a = 0, has_b = 0;
        const double nd_a = tif->GetRasterBand(band)->GetNoDataValue(&has_a), nd_b = vrt->GetRasterBand(band)->GetNoDataValue(&has_b);
        CHECK(has_a == has_b);
        if (has_a) CHECK(nd_a == nd_b);
        char** ca = tif->GetRasterBand(band)->GetCategoryNames();
        char** cb = vrt->GetRasterBand(band)->GetCategoryNames();
        CHECK(CSLCount(ca) == CSLCount(cb));
        for (int k = 0; k < CSLCount(ca) && k < CSLCount(cb); ++k) CHECK(std::string(ca[k]) == cb[k]);
    }
    GDALClose(tif);
    GDALClose(vrt);
}

}  // namespace

TEST_CASE("umbra --version has the MPI line", "[tools][mpi]") {
    const Run v = shell(tool() + " --version", "version");
    REQUIRE(v.status == 0);
    if (umbra::mpi::built()) CHECK_THAT(v.out, Contains("MPI: ") && Contains("(MPI "));
    else CHECK_THAT(v.out, Contains("MPI: not built"));
}

TEST_CASE("work units cover every receiver once and unit files round-trip bit for bit", "[scenarios][mpi]") {
    using namespace umbra::scenarios;
    const Scenario sc = parse_scenario(scenario_file("units").string());
    const auto built = build_scene(sc);
    const ReceiverSet rs = place_receivers(sc, built->grid, built->origin, built->joined.buildings);
    REQUIRE(rs.coverage.cols > 16);
    for (int tile : {1, 7, 16, 1000}) {
        const auto units = make_work_units(rs, tile);
        std::vector<int> seen(rs.positions.size(), 0);
        for (std::size_t k = 0; k < units.size(); ++k) {
            CHECK(units[k].id == k);
            CHECK(std::is_sorted(units[k].receivers.begin(), units[k].receivers.end()));
            for (std::size_t i : units[k].receivers) {
                ++seen[i];
                if (units[k].tile_row >= 0) {  // the receiver's cell lies in the tile
                    const auto row = int(rs.cell[i] / rs.coverage.cols), col = int(rs.cell[i] % rs.coverage.cols);
                    CHECK(row >= units[k].row0);
                    CHECK(row < units[k].row0 + units[k].rows);
                    CHECK(col >= units[k].col0);
                    CHECK(col < units[k].col0 + units[k].cols);
                } else {
                    CHECK(rs.cell[i] < 0);
                }
            }
        }
        CHECK(std::count(seen.begin(), seen.end(), 1) == std::ptrdiff_t(seen.size()));
        if (tile == 1000) CHECK(tile_unit_count(units) == 1);
    }

    // Traced per unit (with the anchors) = traced whole, bit for bit: the encoded records are compared.
    const auto source = source_for(sc, *built);
    const auto options = trace_options(sc.trace);
    const auto whole = umbra::raytrace::trace(*built->ray_scene, source, rs.positions, options);
    const auto units = make_work_units(rs, 16);
    REQUIRE(units.size() > 4);
    const auto anchors = anchor_receivers(rs.positions);
    REQUIRE(!anchors.empty());
    std::size_t with_diffraction = 0, with_double = 0;
    for (const auto& r : whole)
        for (const auto& p : r.paths) {
            with_diffraction += p.type == umbra::raytrace::PathType::diffraction;
            with_double += p.interactions.size() >= 2;
        }
    CHECK(with_diffraction > 0);  // the scenario exercises the diffraction indices
    CHECK(with_double > 0);       // and the second-order chains
    const std::uint64_t hash = run_hash("scenario", 16, rs);
    for (const auto& u : units) {
        INFO(u.label());
        auto part = umbra::raytrace::trace(*built->ray_scene, source, unit_trace_positions(u, rs.positions, anchors), options);
        part.resize(u.receivers.size());
        std::vector<umbra::raytrace::ReceiverResult> expected;
        for (std::size_t i : u.receivers) expected.push_back(whole[i]);
        const std::string bytes = encode_unit_results(hash, u, part);
        CHECK(bytes == encode_unit_results(hash, u, expected));
        // Decoding gives the records back exactly (encoded again: the same bytes).
        std::vector<umbra::raytrace::ReceiverResult> back(rs.positions.size());
        decode_unit_results(bytes, "unit", hash, u, back);
        std::vector<umbra::raytrace::ReceiverResult> again;
        for (std::size_t i : u.receivers) again.push_back(back[i]);
        CHECK(encode_unit_results(hash, u, again) == bytes);
        // Another run's file is refused.
        CHECK_THROWS_WITH(decode_unit_results(bytes, "unit", hash + 1, u, back), Contains("another run"));
    }
}

TEST_CASE("a tiled run writes the same bytes as one process: lone and mpirun -n 1 to 4", "[tools][mpi]") {
    const fs::path scenario = scenario_file("same");
    const fs::path ref = reference(scenario);
    {
        const fs::path out = work_dir() / "lone-tiles";
        fs::remove_all(out);
        const Run r = shell(tool() + " run " + scenario.string() + " -q --tile-size 16 --out " + out.string(), "lone-tiles");
        INFO(r.err);
        REQUIRE(r.status == 0);
        require_same_bytes(ref, out);
        // The tiled layout: the tiles and their VRT, no coverage.tif; each tile (its own GeoTIFF, as GDAL reads it)
        // is its window of the reference's coverage.tif.
        CHECK(!fs::exists(out / "coverage.tif"));
        CHECK(fs::exists(out / "tiles" / "coverage_r000_c000.tif"));
        {
            GDALAllRegister();
            auto* whole = static_cast<GDALDataset*>(GDALOpen((ref / "coverage.tif").c_str(), GA_ReadOnly));
            auto* tile = static_cast<GDALDataset*>(GDALOpen((out / "tiles" / "coverage_r001_c002.tif").c_str(), GA_ReadOnly));
            REQUIRE(whole);
            REQUIRE(tile);
            REQUIRE(tile->GetRasterXSize() == 16);
            REQUIRE(tile->GetRasterYSize() == 16);
            double gw[6], gt[6];
            whole->GetGeoTransform(gw);
            tile->GetGeoTransform(gt);
            CHECK(gt[0] == gw[0] + 2 * 16 * gw[1]);
            CHECK(gt[3] == gw[3] + 1 * 16 * gw[5]);
            std::vector<float> a(256), b(256);
            for (int band = 1; band <= whole->GetRasterCount(); ++band) {
                REQUIRE(whole->GetRasterBand(band)->RasterIO(GF_Read, 32, 16, 16, 16, a.data(), 16, 16, GDT_Float32, 0, 0) == CE_None);
                REQUIRE(tile->GetRasterBand(band)->RasterIO(GF_Read, 0, 0, 16, 16, b.data(), 16, 16, GDT_Float32, 0, 0) == CE_None);
                CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
            }
            GDALClose(whole);
            GDALClose(tile);
        }
        const auto summary = slurp(out / "summary.json");
        CHECK_THAT(summary, Contains("\"distributed\"") && Contains("\"load_imbalance\"") && Contains("\"per_rank\"") &&
                                Contains("\"layout\": \"tiles\""));
        CHECK_THAT(slurp(out / "manifest.json"), Contains("coverage_tiles.vrt") && Contains("tiles/coverage_r000_c000.tif"));
    }
    {
        // --layout single: the single-process layout with the same tiles as work units.
        const fs::path out = work_dir() / "lone-single";
        fs::remove_all(out);
        const Run r = shell(tool() + " run " + scenario.string() + " -q --tile-size 16 --layout single --out " + out.string(),
                            "lone-single");
        INFO(r.err);
        REQUIRE(r.status == 0);
        REQUIRE(fs::exists(out / "coverage.tif"));
        require_same_bytes(ref, out);
        CHECK(!fs::exists(out / "coverage_tiles.vrt"));
        CHECK(!fs::exists(out / "tiles"));
    }
    if (!mpi_available("mpirun -n 1..4")) return;
    for (int n : {1, 2, 3, 4}) {
        const fs::path out = work_dir() / ("np" + std::to_string(n));
        fs::remove_all(out);
        // Tiles of 25 cells (4 tiles and the named point over the 50 × 50 grid): fewer units than the lone run's
        // 16, to keep the test short; the truth (one process's bytes) does not depend on the tile size.
        const Run r = shell(mpirun(n) + tool() + " run " + scenario.string() + " --tile-size 25 --out " + out.string(),
                            "np" + std::to_string(n));
        INFO("ranks " << n << "\n" << r.err);
        REQUIRE(r.status == 0);
        require_same_bytes(ref, out);
        CHECK(!fs::exists(out / "coverage.tif"));
        CHECK(count_of(r.out, "scene certificate: OK") == 1);  // rank 0 alone reports
        const auto summary = slurp(out / "summary.json");
        CHECK_THAT(summary, Contains("\"ranks\": " + std::to_string(n)));
    }
    // One tile (the default tile size here): the single-process layout, no tiles/ or VRT.
    const fs::path out = work_dir() / "np2-one-tile";
    fs::remove_all(out);
    const Run r = shell(mpirun(2) + tool() + " run " + scenario.string() + " -q --out " + out.string(), "np2-one-tile");
    INFO(r.err);
    REQUIRE(r.status == 0);
    require_same_bytes(ref, out);
    CHECK(!fs::exists(out / "coverage_tiles.vrt"));
    CHECK(!fs::exists(out / "tiles"));
}

TEST_CASE("kill -9 of a rank or of the job then --resume gives the same bytes", "[tools][mpi][resume]") {
    const fs::path scenario = scenario_file("resume", 1.5, true);
    const fs::path ref = reference(scenario);
    struct Kill {
        int ranks;
        const char* at;  // UMBRA_TEST_KILL_AT (RANK:UNITS:before|after), or "" for no rank killing itself
        bool one_held;   // the killed rank held a unit (after its file, before reporting it)
    };
    std::vector<Kill> kills = {{1, "0:3:after", true}, {1, "0:0:before", false}};
    const bool mpi = mpi_available("kill and resume under mpirun");
    if (mpi) kills.insert(kills.end(), {{3, "1:0:before", false}, {3, "2:2:after", true}, {2, "0:4:after", true}});
    int k = 0;
    for (const Kill& kill : kills) {
        const fs::path out = work_dir() / ("kill" + std::to_string(k));
        fs::remove_all(out);
        const std::string launch = k < 2 ? "" : mpirun(kill.ranks);  // the first two: one process, no launcher
        const std::string args = tool() + " run " + scenario.string() + " -q --tile-size 12 --out " + out.string();
        const Run killed = shell(std::string("UMBRA_TEST_KILL_AT=") + kill.at + " " + launch + args, "kill" + std::to_string(k));
        INFO("kill " << kill.at << " of " << kill.ranks << " ranks\n" << killed.err);
        CHECK(killed.status != 0);
        CHECK(!fs::exists(out / "manifest.json"));  // the run did not finish
        const Run resumed = shell(launch + args + " --resume", "resume" + std::to_string(k));
        INFO(resumed.err);
        REQUIRE(resumed.status == 0);
        if (kill.one_held) CHECK_THAT(resumed.err, Contains("unfinished"));
        require_same_bytes(ref, out);
        ++k;
    }
    if (!mpi) return;
    // The whole job killed -9 at moments spread over the run (its own process group, so every rank dies): at
    // fractions of the time a whole run of the same job takes on this machine now, measured first (fixed delays
    // landed after the end on a quiet machine and before the start on a loaded one).
    const std::string whole_args =
        tool() + " run " + scenario.string() + " -q --tile-size 12 --out " + (work_dir() / "killjob-whole").string();
    fs::remove_all(work_dir() / "killjob-whole");
    const auto t0 = std::chrono::steady_clock::now();
    REQUIRE(shell(mpirun(3) + whole_args, "killjob-whole").status == 0);
    const double whole_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    int unfinished = 0;  // kills that landed before the run's end
    for (double fraction : {0.2, 0.45, 0.7}) {
        const int delay_ms = int(fraction * whole_ms);
        const fs::path out = work_dir() / ("killjob" + std::to_string(int(100 * fraction)));
        fs::remove_all(out);
        const std::string args = tool() + " run " + scenario.string() + " -q --tile-size 12 --out " + out.string();
        const pid_t pid = fork();
        REQUIRE(pid >= 0);
        if (pid == 0) {
            setpgid(0, 0);
            const std::string cmd = mpirun(3) + args + " >/dev/null 2>&1";
            execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
            _exit(127);
        }
        setpgid(pid, pid);
        std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
        kill(-pid, SIGKILL);
        int st = 0;
        waitpid(pid, &st, 0);
        std::this_thread::sleep_for(std::chrono::milliseconds(300));  // ranks of the group are gone by now
        unfinished += !fs::exists(out / "manifest.json");
        const Run resumed = shell(mpirun(3) + args + " --resume", "resume-job" + std::to_string(delay_ms));
        INFO("job killed after " << delay_ms << " ms\n" << resumed.err);
        REQUIRE(resumed.status == 0);
        require_same_bytes(ref, out);
    }
    CHECK(unfinished > 0);
}

TEST_CASE("a changed scenario is refused on resume and bad input stops every rank with one error", "[tools][mpi][errors]") {
    const fs::path scenario = scenario_file("changed", 1.5, true);
    const fs::path out = work_dir() / "changed";
    fs::remove_all(out);
    const bool mpi = mpi_available("errors under mpirun");
    const std::string launch = mpi ? mpirun(2) : "";
    const std::string args = " -q --tile-size 16 --out " + out.string();
    const Run first = shell("UMBRA_TEST_KILL_AT=0:2:after " + launch + tool() + " run " + scenario.string() + args, "changed-first");
    CHECK(first.status != 0);
    scenario_file("changed", 2.0, true);  // receivers 2 m above the ground instead of 1.5 m
    const Run refused = shell(launch + tool() + " run " + scenario.string() + args + " --resume", "changed-resume");
    CHECK(refused.status == 2);
    CHECK_THAT(refused.err, Contains("--resume refused") && Contains("units/manifest.json"));
    CHECK(count_of(refused.err, "error: ") == 1);
    if (!mpi) return;

    // A scenario whose DEM is missing: every rank fails in its setup; one error, exit status 2.
    const fs::path bad = work_dir() / "bad.toml";
    std::ofstream(bad) << "version = 1\n[terrain]\ndem = \"/nonexistent/dem.tif\"\n[source]\nkind = \"satellite\"\n"
                       << "azimuth_deg = 0\nelevation_deg = 30\n";
    const Run r = shell(mpirun(3) + tool() + " run " + bad.string() + " -q --out " + (work_dir() / "bad").string(), "bad-input");
    INFO(r.err);
    CHECK(r.status == 2);
    CHECK(count_of(r.err, "error: ") == 1);
    CHECK_THAT(r.err, Contains("dem.tif"));

    // Rank 0 alone fails before its scene is built (another run holds the folder's lock), the other ranks after:
    // still one error, and every rank stops.
    {
        const fs::path locked = work_dir() / "locked";
        fs::remove_all(locked);
        fs::create_directories(locked);
        const int fd = ::open((locked / ".umbra-lock").c_str(), O_RDWR | O_CREAT, 0644);
        REQUIRE(fd >= 0);
        REQUIRE(flock(fd, LOCK_EX | LOCK_NB) == 0);
        const Run l = shell(mpirun(3) + tool() + " run " + scenario.string() + " -q --tile-size 16 --out " + locked.string(),
                            "locked");
        ::close(fd);
        INFO(l.err);
        CHECK(l.status == 2);
        CHECK(count_of(l.err, "error: ") == 1);
        CHECK_THAT(l.err, Contains(locked.string()));
    }

    // A work unit failing on whichever rank takes it: the job stops, one error naming the unit, nothing committed.
    const fs::path out2 = work_dir() / "unit-fails";
    fs::remove_all(out2);
    const Run f = shell("UMBRA_TEST_FAIL_UNIT=5 " + mpirun(3) + tool() + " run " + scenario.string() +
                            " -q --tile-size 16 --out " + out2.string(), "unit-fails");
    INFO(f.err);
    CHECK(f.status == 2);
    CHECK(count_of(f.err, "error: ") == 1);
    CHECK_THAT(f.err, Contains("work unit 5"));
    CHECK(!fs::exists(out2 / "manifest.json"));
}

namespace {

/// A constellation study on the small Taunton scene: 2 h of GPS at 15 min, line of sight only, or traced (first-
/// order reflections, with the position solution) at 30 min.
fs::path study_file(const std::string& name, bool traced) {
    const std::string data = std::string(UMBRA_TEST_DATA_DIR) + "/taunton_small/";
    const fs::path p = work_dir() / (name + ".toml");
    std::ofstream(p) << "version = 1\nname = \"mpi_gnss\"\n[terrain]\ndem = \"" << data << "dtm.tif\"\n"
                     << "[buildings]\nfootprints = \"" << data << "buildings.geojson\"\nid_attribute = \"ogc_fid\"\n"
                     << "default_height_m = 8.0\n[constellation]\nephemeris = \"" << UMBRA_SHARED_DATA_DIR
                     << "/gnss-2012/brdc3050.12n\"\nstart = \"2012-10-31T00:00:00Z\"\nend = \"2012-10-31T02:00:00Z\"\n"
                     << "step_s = " << (traced ? 1800 : 900) << "\n"
                     << "[receivers]\ngrid_spacing_m = 8.0\nheight_m = 1.5\n"
                     << "[[receivers.point]]\nname = \"street\"\nx = 321960.0\ny = 129820.0\n"
                     << (traced ? "[gnss]\nposition_error = true\n" : "")
                     << "[trace]\nreflections = " << (traced ? "true" : "false") << "\n[output]\nreport = false\n";
    return p;
}

/// Every file of the single-process study `ref` (but its manifest and summary, which hold timings) has the same
/// bytes in `got`, and `got` has no study output the reference lacks.
void require_same_study_bytes(const fs::path& ref, const fs::path& got) {
    std::size_t compared_files = 0;
    for (const auto& e : fs::directory_iterator(ref)) {
        const std::string f = e.path().filename().string();
        if (f == "manifest.json" || f == "summary.json") continue;
        INFO("file " << f << " of " << got.string());
        REQUIRE(fs::exists(got / f));
        CHECK(slurp(e.path()) == slurp(got / f));
        ++compared_files;
    }
    CHECK(compared_files >= 8);  // gnss.tif, gnss_receivers.csv, the maps, the series CSVs and plots
    // Several tiles: the study maps also as tiles, whose VRT reads gnss.tif's values.
    if (fs::exists(got / "tiles")) require_vrt_matches(ref / "gnss.tif", got / "gnss_tiles.vrt");
    else
        CHECK(!fs::exists(got / "gnss_tiles.vrt"));
    CHECK(fs::exists(got / "manifest.json"));
    CHECK_THAT(slurp(got / "manifest.json"), Contains("unit-000000.bin"));  // the units are the run's outputs too
    CHECK_THAT(slurp(got / "summary.json"), Contains("\"kind\": \"study\""));
}

}  // namespace

TEST_CASE("a constellation study cut into tiles writes the same bytes as one process", "[tools][mpi][gnss]") {
    for (const bool traced : {false, true}) {
        const std::string name = traced ? "gnss-traced" : "gnss-los";
        const fs::path scenario = study_file(name, traced);
        const fs::path ref = reference_dir(scenario);
        // One process with tiles (9 tiles of 12 cells + the named point), then ranks; a traced study with the
        // position solution exercises the anchors and the series rows.
        std::vector<std::pair<int, int>> runs = {{0, 12}};  // (ranks, tile cells); 0: no launcher
        if (mpi_available("constellation study under mpirun")) runs.push_back({traced ? 2 : 3, traced ? 12 : 7});
        for (const auto& [ranks, tile] : runs) {
            const fs::path out = work_dir() / (name + "-np" + std::to_string(ranks));
            fs::remove_all(out);
            const Run r = shell((ranks ? mpirun(ranks) : std::string()) + tool() + " run " + scenario.string() +
                                    " -q --tile-size " + std::to_string(tile) + " --out " + out.string(),
                                name + "-np" + std::to_string(ranks));
            INFO(name << ", " << ranks << " ranks, tiles of " << tile << "\n" << r.err);
            REQUIRE(r.status == 0);
            require_same_study_bytes(ref, out);
            CHECK(fs::exists(out / "gnss_tiles.vrt"));  // several tiles: the study maps' tiles too
        }
    }
    // A rank killed after its first unit, then --resume: the same bytes.
    if (!mpi_available("constellation study kill and resume")) return;
    const fs::path scenario = study_file("gnss-resume", false);
    const fs::path ref = reference_dir(scenario);
    const fs::path out = work_dir() / "gnss-resume";
    fs::remove_all(out);
    const std::string args = tool() + " run " + scenario.string() + " -q --tile-size 7 --out " + out.string();
    const Run killed = shell("UMBRA_TEST_KILL_AT=1:1:after " + mpirun(2) + args, "gnss-kill");
    CHECK(killed.status != 0);
    CHECK(!fs::exists(out / "manifest.json"));
    const Run resumed = shell(mpirun(2) + args + " --resume", "gnss-resume");
    INFO(resumed.err);
    REQUIRE(resumed.status == 0);
    CHECK_THAT(resumed.err, Contains("unfinished"));
    require_same_study_bytes(ref, out);
}

TEST_CASE("a line-of-sight study traced against halo scenes writes the same bytes; other runs refuse them",
          "[tools][mpi][gnss][halo]") {
    const fs::path scenario = study_file("gnss-halo", false);
    const fs::path ref = reference_dir(scenario);
    std::vector<int> ranks = {0};  // 0: no launcher
    if (mpi_available("halo scenes under mpirun")) ranks.push_back(2);
    for (const int n : ranks) {
        const fs::path out = work_dir() / ("gnss-halo-np" + std::to_string(n));
        fs::remove_all(out);
        const Run r = shell((n ? mpirun(n) : std::string()) + tool() + " run " + scenario.string() +
                                " -q --halo-scenes --tile-size 7 --out " + out.string(),
                            "gnss-halo-np" + std::to_string(n));
        INFO(n << " ranks\n" << r.err);
        REQUIRE(r.status == 0);
        require_same_study_bytes(ref, out);
        // The halo scenes were cut: their triangles, summed over the units, are fewer than the units times the
        // whole scene's (else the test would not exercise the cut), and each halo is at least the 1 m margin.
        const auto summary = nlohmann::json::parse(slurp(out / "summary.json"));
        const auto& d = summary.at("distributed");
        CHECK(d.at("halo_scenes").get<bool>());
        double cut = 0, halo_max = 0;
        for (const auto& rank : d.at("per_rank"))
            cut += rank.at("halo_triangles").get<double>(), halo_max = std::max(halo_max, rank.at("halo_m_max").get<double>());
        const double whole = summary.at("scene").at("triangles").get<double>() * d.at("work_units").get<double>();
        INFO("halo scenes hold " << cut << " triangles of " << whole << " (units x scene), halo up to " << halo_max << " m");
        CHECK(cut > 0);
        CHECK(cut < whole);
        CHECK(halo_max >= 1.0);
    }
    // A traced study and a coverage run cannot take them: refused before any unit, with the reason.
    const fs::path traced = study_file("gnss-halo-traced", true);
    const Run a = shell(tool() + " run " + traced.string() + " -q --halo-scenes --tile-size 7 --out " +
                            (work_dir() / "gnss-halo-traced").string(), "gnss-halo-traced");
    CHECK(a.status == 2);
    CHECK_THAT(a.err, Contains("--halo-scenes") && Contains("only a line-of-sight constellation study"));
    CHECK(!fs::exists(work_dir() / "gnss-halo-traced" / "manifest.json"));
}

TEST_CASE("the tile size is cut to fit the memory per rank, and a budget nothing fits is refused with the sizes",
          "[scenarios][mpi][memory]") {
    using umbra::scenarios::fit_tile_cells;
    using umbra::scenarios::RankMemory;
    RankMemory m;
    m.fixed_bytes = 1000, m.per_unit_receiver_bytes = 2, m.root_bytes = 500;
    // fixed + t² · 2 ≤ budget: t = 50 at budget 6000 (1000 + 5000), 49 at 5999.
    CHECK(fit_tile_cells(256, false, 1000 + 2.0 * 50 * 50, m, "x") == 50);
    CHECK(fit_tile_cells(256, false, 1000 + 2.0 * 50 * 50 - 1, m, "x") == 49);
    CHECK(fit_tile_cells(40, true, 1e9, m, "x") == 40);  // fits: kept
    CHECK_THAT(umbra::test::error_of([&] { fit_tile_cells(256, true, 6000, m, "--max-memory-per-rank"); }),
               Contains("--tile-size 256 does not fit") && Contains("at most --tile-size 50"));
    // Rank 0's share (fixed + root + one cell = 1502) is the floor; there, 15 cells fit (1000 + 2 · 15² ≤ 1502).
    CHECK(fit_tile_cells(256, false, 1502, m, "x") == 15);
    CHECK_THAT(umbra::test::error_of([&] { fit_tile_cells(256, false, 1501, m, "--max-memory-per-rank"); }),
               Contains("no tile size fits") && Contains("--max-memory-per-rank"));

    // End to end: the estimates the run reports, a budget for tiles of 10 cells, then the same bytes.
    const fs::path scenario = scenario_file("memory", 1.5, true);
    const fs::path ref = reference(scenario);
    const fs::path big = work_dir() / "memory-big";
    fs::remove_all(big);
    const Run a = shell(tool() + " run " + scenario.string() + " -q --max-memory-per-rank 16G --out " + big.string(), "memory-big");
    INFO(a.err);
    REQUIRE(a.status == 0);
    const auto sa = nlohmann::json::parse(slurp(big / "summary.json")).at("distributed");
    CHECK(sa.at("tile_cells").get<int>() == 256);
    const auto est = sa.at("memory_estimate_mib");
    const double fixed = est.at("fixed").get<double>() * 1048576.0, per = est.at("per_unit_receiver_bytes").get<double>();
    const double root = est.at("root").get<double>() * 1048576.0;
    CHECK(fixed > 0);
    CHECK(per > 0);
    // The smallest budget rank 0 accepts; the tile side is then the largest t with fixed + t² · per ≤ budget.
    const long budget = long(std::ceil(fixed + root + per)) + 1;
    const int expected = std::min(256, int(std::floor(std::sqrt((double(budget) - fixed) / per))));
    REQUIRE(expected < 40);  // the small scene's grid (about 110 × 90 cells) is then cut into several tiles
    const fs::path small = work_dir() / "memory-small";
    fs::remove_all(small);
    const Run b = shell(tool() + " run " + scenario.string() + " -q --max-memory-per-rank " + std::to_string(budget) +
                            " --out " + small.string(), "memory-small");
    INFO(b.err);
    REQUIRE(b.status == 0);
    CHECK(nlohmann::json::parse(slurp(small / "summary.json")).at("distributed").at("tile_cells").get<int>() == expected);
    require_same_bytes(ref, small);
    // One byte less than rank 0's share: refused, with the sizes.
    const Run c = shell(tool() + " run " + scenario.string() + " -q --max-memory-per-rank " +
                            std::to_string(long(std::floor(fixed + root + per)) - 1) + " --out " +
                            (work_dir() / "memory-none").string(), "memory-none");
    CHECK(c.status == 2);
    CHECK_THAT(c.err, Contains("no tile size fits the memory per rank") && Contains("a rank (--max-memory-per-rank)"));
    CHECK(!fs::exists(work_dir() / "memory-none" / "manifest.json"));
}
