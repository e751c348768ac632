// geo: every reader refuses inputs that are not regular files (FIFO, device, directory) or are too large before
// reading them, rejects DEM values and frames the float scene cannot hold, too-tall footprints, and says why a
// source is unusable (RINEX with every record bad) or used beyond its validity (TLE far from its epoch).
#include <catch2/catch.hpp>

#include <sys/stat.h>
#include <sys/types.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>
#include <vector>

#include "umbra/base/error.hpp"
#include "umbra/base/memory_budget.hpp"
#include "umbra/geo/contours.hpp"
#include "umbra/geo/ephemeris.hpp"
#include "umbra/geo/footprints.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/geo/rinex.hpp"
#include "umbra/geo/sgp4.hpp"
#include "umbra/geo/sp3.hpp"
#include "umbra/geo/time.hpp"
#include "support/errors.hpp"

using namespace umbra;
using Catch::Matchers::Contains;
using umbra::test::error_of;

namespace {

namespace fs = std::filesystem;

const std::string k_gnss_dir = std::string(UMBRA_SHARED_DATA_DIR) + "/gnss-2012";
const std::string k_broken = std::string(UMBRA_TEST_DATA_DIR) + "/broken/";

/// A fresh folder under the build tree for this test's files.
std::string temp_dir(const std::string& name) {
    const fs::path dir = fs::path(UMBRA_BINARY_DIR) / "test_geo_inputs" / name;
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir.string();
}

std::string write_file(const std::string& path, const std::string& text) {
    std::ofstream(path, std::ios::binary) << text;
    return path;
}

/// Every geo reader, by name, each called on `path`.
std::vector<std::pair<std::string, std::function<void(const std::string&)>>> readers() {
    return {
        {"DEM", [](const std::string& p) { geo::read_elevation_grid(p); }},
        {"footprints", [](const std::string& p) { geo::read_footprints(p, geo::FootprintReadOptions{}); }},
        {"contours", [](const std::string& p) { geo::read_contour_lines(p); }},
        {"TLE", [](const std::string& p) { geo::read_tle_file(p); }},
        {"TLE source", [](const std::string& p) { geo::load_tle(p); }},
        {"RINEX", [](const std::string& p) { geo::read_rinex_nav(p); }},
        {"RINEX source", [](const std::string& p) { geo::load_rinex_nav(p); }},
        {"SP3", [](const std::string& p) { geo::read_sp3(p); }},
        {"SP3 source", [](const std::string& p) { geo::load_sp3(p); }},
    };
}

/// A 3 x 3 ESRI ASCII grid with the given header values and cell text (row-major, 9 values).
std::string esri_grid(const std::string& dir, const std::string& name, const std::string& cells,
                      const std::string& cellsize = "2.0", const std::string& ncols = "3",
                      const std::string& nrows = "3") {
    return write_file(dir + "/" + name, "ncols " + ncols + "\nnrows " + nrows +
                                            "\nxllcorner 1000.0\nyllcorner 2000.0\ncellsize " + cellsize +
                                            "\nNODATA_value -9999\n" + cells);
}

/// `line` (68 characters) with its TLE checksum appended.
std::string with_checksum(const std::string& line) {
    int sum = 0;
    for (char c : line) sum += c == '-' ? 1 : (c >= '0' && c <= '9' ? c - '0' : 0);
    return line + char('0' + sum % 10);
}

}  // namespace

TEST_CASE("readers refuse a FIFO, a device and a directory before reading them", "[geo][inputs][bad-input]") {
    const std::string dir = temp_dir("nonregular");
    const std::string fifo = dir + "/pipe";
    REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);  // nobody writes to it: opening it for reading would block forever
    const std::string folder = dir + "/folder";
    fs::create_directories(folder);
    for (const auto& [name, reader] : readers()) {
        INFO(name);
        const auto& read = reader;  // C++17 lambdas cannot capture a structured binding (clang refuses it)
        CHECK_THAT(error_of([&] { read(fifo); }), Contains(fifo) && Contains("is a FIFO (named pipe)") &&
                                                      Contains("a regular file is expected"));
        // /dev/zero: endless zeros (std::bad_alloc for the text readers before the check).
        CHECK_THAT(error_of([&] { read("/dev/zero"); }),
                   Contains("/dev/zero: is a character device; a regular file is expected"));
        // A directory: refused by the text readers; the GDAL/OGR readers take folder data sets, so an empty
        // folder reaches their own "cannot open" error (not a hang, not a crash).
        const bool gdal = name == "DEM" || name == "footprints" || name == "contours";
        const std::string e = error_of([&] { read(folder); });
        if (gdal) CHECK_THAT(e, Contains(folder) && !Contains("is a directory"));
        else CHECK_THAT(e, Contains(folder + ": is a directory"));
    }
}

TEST_CASE("a folder of Shapefiles is a footprint data set", "[geo][inputs]") {
    // As GIS portals deliver them: a folder holding the .shp with its side-cars.
    const std::string dir = temp_dir("shapefile-folder") + "/buildings";
    fs::create_directories(dir);
    for (const char* ext : {".shp", ".shx", ".dbf", ".prj"})
        fs::copy_file(std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data/buildings" + ext, dir + "/buildings" + ext);
    geo::FootprintReadOptions options;
    options.target_crs_wkt = geo::read_elevation_grid(std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data/dtm.tif").crs_wkt;
    const auto from_folder = geo::read_footprints(dir, options);
    const auto from_file = geo::read_footprints(dir + "/buildings.shp", options);
    CHECK(from_folder.size() == 401);
    CHECK(from_folder.size() == from_file.size());
}

TEST_CASE("text ephemerides beyond the size limit are refused with their size", "[geo][inputs][bad-input]") {
    const std::string dir = temp_dir("oversize");
    const std::string big = dir + "/big.tle";
    write_file(big, "");
    fs::resize_file(big, (std::uintmax_t(600) << 20));  // sparse: no disk space used
    for (const auto& read : {std::function<void()>([&] { geo::load_tle(big); }),
                             std::function<void()>([&] { geo::read_rinex_nav(big); }),
                             std::function<void()>([&] { geo::load_sp3(big); })}) {
        CHECK_THAT(error_of(read), Contains(big) && Contains("is 600 MiB (629145600 bytes); at most 512 MiB"));
    }
    // A missing file still gets the reader's own message.
    CHECK_THAT(error_of([&] { geo::load_tle(dir + "/missing.tle"); }), Contains("cannot open TLE file"));
}

TEST_CASE("DEM heights beyond the documented range are rejected with file, cell and value", "[geo][inputs][raster]") {
    const std::string dir = temp_dir("dem_heights");
    const std::string ok = esri_grid(dir, "ok.asc", "1 2 3\n4 5 6\n7 8 9\n");
    CHECK(geo::read_elevation_grid(ok).height_m[5] == 6.0);
    const std::string huge = esri_grid(dir, "huge.asc", "1 2 3\n4 5 1e30\n7 8 9\n");
    CHECK_THAT(error_of([&] { geo::read_elevation_grid(huge); }),
               Contains(huge + ": cell (col 2, row 1) has height 1e+30 m; heights in [-100000, 100000] m"));
    const std::string deep = esri_grid(dir, "deep.asc", "1 2 3\n4 5 6\n-1e300 8 9\n");
    // GDAL reads ESRI ASCII as Float32, so -1e300 arrives clamped to -FLT_MAX: finite, and refused as such.
    CHECK_THAT(error_of([&] { geo::read_elevation_grid(deep); }),
               Contains("cell (col 0, row 2) has height -3.40282e+38 m; heights in [-100000, 100000] m"));
    // NoData stays NoData, not an out-of-range height.
    const std::string voids = esri_grid(dir, "voids.asc", "1 2 3\n4 -9999 6\n7 8 9\n");
    CHECK(geo::read_elevation_grid(voids).void_count() == 1);
}

TEST_CASE("DEM frames beyond the float scene and grids beyond the memory limit are refused", "[geo][inputs][raster]") {
    const std::string dir = temp_dir("dem_frame");
    const std::string cells = "1 2 3\n4 5 6\n7 8 9\n";
    const std::string wide = esri_grid(dir, "wide.asc", cells, "1e5", "21", "3");
    CHECK_THAT(error_of([&] { geo::read_elevation_grid(wide); }),
               Contains(wide + ": grid extent 2000000 x 200000 m") && Contains("exceeds 1000000 m per axis"));
    const std::string tiny = esri_grid(dir, "tiny.asc", cells, "1e-9");
    CHECK_THAT(error_of([&] { geo::read_elevation_grid(tiny); }),
               Contains(tiny + ": cell size 1e-09 x 1e-09 m is not in [0.001, 100000] m"));
    // A huge header over a few values: refused by its memory estimate, before any allocation.
    const std::string header = esri_grid(dir, "header.asc", cells, "0.001", "1000000", "1000000");
    CHECK_THAT(error_of([&] { geo::read_elevation_grid(header); }),
               Contains(header + ": raster of 1000000 x 1000000 nodes") &&
                   Contains("would need 8382 GiB, the limit is") && Contains("(--max-memory"));
    // The limit is the memory budget: a 3 x 3 grid (81 bytes) is refused under a 64-byte budget, read under the default.
    set_memory_limit(64);
    const std::string small = esri_grid(dir, "small.asc", cells, "1");
    const std::string e_small = error_of([&] { geo::read_elevation_grid(small); });
    set_memory_limit(0);
    CHECK_THAT(e_small, Contains(small + ": raster of 3 x 3 nodes") && Contains("would need 81 bytes, the limit is 64 bytes"));
    CHECK(error_of([&] { geo::read_elevation_grid(small); }).empty());
}

TEST_CASE("footprints above the tallest accepted height are reported, not extruded", "[geo][inputs][footprints]") {
    const geo::ElevationGrid grid = geo::read_elevation_grid(k_broken + "dem_ok.asc");
    geo::FootprintReadOptions fo;
    fo.id_attribute = "id";
    fo.target_crs_wkt = grid.crs_wkt;
    const std::string path = k_broken + "geo_too_tall.geojson";
    const auto fps = geo::read_footprints(path, fo);
    REQUIRE(fps.size() == 3);
    for (const auto& fp : fps) {
        INFO(fp.id);
        CHECK(fp.source == path);
        if (fp.id == "ok") CHECK(fp.problem.empty());
        if (fp.id == "tall")
            CHECK(fp.problem == "height 1e+30 m (from attribute height) is above 1000 m; a building height in (0, "
                                "1000] m is expected (the tallest building is 828 m)");
        if (fp.id == "tall_levels")
            CHECK_THAT(fp.problem, Contains("height 3000 m (from building:levels x 3 m) is above 1000 m"));
    }
}

TEST_CASE("a TLE source warns when propagated far from its epoch", "[geo][inputs][ephemeris]") {
    const std::string l1 = "1 22014U 92039A   12306.37087390 -.00000046  00000-0  10000-3 0  551";
    const std::string l2 = "2 22014  56.2365 293.2228 0206081  69.0979 293.0930  2.00565595142373";
    const auto recent = geo::tle_ephemeris_from_text("G26\n" + with_checksum(l1) + "\n" + l2 + "\n", "recent.tle");
    const geo::UtcTime day = geo::parse_iso8601("2012-11-01T00:00:00Z");
    CHECK(recent->span_warnings(day, day.plus_seconds(86400)).empty());
    const auto late = recent->span_warnings(day, geo::parse_iso8601("2013-06-01T00:00:00Z"));
    REQUIRE(late.size() == 1);
    CHECK_THAT(late[0], Contains("recent.tle: 1 of 1 TLE set(s) are propagated more than 30 days from their epoch") &&
                            Contains("farthest: G26, epoch 2012-11-01T08:54:04Z"));
    // The same elements with a 1957 epoch, used in 2012: 55 years.
    std::string old1 = l1;
    old1.replace(18, 5, "57277");
    const std::string dir = temp_dir("tle_epoch");
    const std::string path = write_file(dir + "/sputnik-era.tle", "OLD\n" + with_checksum(old1) + "\n" + l2 + "\n");
    const auto old = geo::load_tle(path);
    const auto w = old->span_warnings(day, day.plus_seconds(3600));
    REQUIRE(w.size() == 1);
    CHECK_THAT(w[0], Contains(path) && Contains("epoch 1957-10-04T") && Contains("days from 2012-11-01T00:00:00Z") &&
                         Contains("SGP4's accuracy degrades"));
    // Other sources have no such span: no warning.
    CHECK(geo::load_rinex_nav(k_gnss_dir + "/brdc3050.12n")->span_warnings(day, day.plus_seconds(3600)).empty());
}

TEST_CASE("a RINEX file whose every record is bad says what was read and why it went", "[geo][inputs][rinex]") {
    std::ifstream in(k_gnss_dir + "/brdc3050.12n");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    // Keep the header and the first record, with a broken sqrt(A) (line 11).
    const auto end_of_header = text.find("END OF HEADER");
    REQUIRE(end_of_header != std::string::npos);
    std::size_t p = text.find('\n', end_of_header) + 1;
    for (int k = 0; k < 8; ++k) p = text.find('\n', p) + 1;
    std::string one = text.substr(0, p);
    const auto a = one.find("0.515370994186D+04");
    REQUIRE(a != std::string::npos);
    one.replace(a, 18, "0.5153709941X6D+04");
    CHECK_THAT(error_of([&] { geo::rinex_ephemeris_from_text(one, "all-bad.12n"); }),
               Contains("all-bad.12n: no usable (healthy) broadcast ephemeris record: 1 GPS record(s) read, 1 "
                        "rejected as malformed, 0 unhealthy; first rejected record: all-bad.12n:11") &&
                   Contains("sqrt(A)"));
    // Every record unhealthy: counted, and the first satellite named.
    const auto unhealthy = text.find("\n24 12 10 31");  // PRN 24: SV health 63 in every record of the day
    REQUIRE(unhealthy != std::string::npos);
    std::size_t q = unhealthy + 1;
    for (int k = 0; k < 8; ++k) q = text.find('\n', q) + 1;
    const std::string only = text.substr(0, text.find('\n', end_of_header) + 1) + text.substr(unhealthy + 1, q - unhealthy - 1);
    CHECK_THAT(error_of([&] { geo::rinex_ephemeris_from_text(only, "sick.12n"); }),
               Contains("1 GPS record(s) read, 0 rejected as malformed, 1 unhealthy; first unhealthy: G24 has SV "
                        "health 63"));
}

TEST_CASE("contour elevations: the whole attribute text is the number", "[geo][inputs][contours]") {
    const std::string dir = temp_dir("contour_elevation_text");
    auto file = [&](const std::string& name, const std::string& elev) {
        return write_file(dir + "/" + name + ".geojson",
                          R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{"elev":)" + elev +
                              R"(},"geometry":{"type":"LineString","coordinates":[[0,0],[10,0],[10,10]]}}]})");
    };
    CHECK(geo::read_contour_lines(file("number", "12.5")).lines.at(0).elevation_m == 12.5);
    CHECK(geo::read_contour_lines(file("padded", R"(" 12.5 ")")).lines.at(0).elevation_m == 12.5);
    for (const std::string bad : {"12abc", "12 ft", "", "nan"}) {
        INFO(bad);
        CHECK_THAT(error_of([&] { geo::read_contour_lines(file("bad", "\"" + bad + "\"")); }),
                   Contains("bad.geojson: feature") && Contains("attribute 'elev' = '" + bad + "' is not a finite number"));
    }
}
