// geo: GDAL readers and the GeoTIFF writer, CRS transforms and frames, against files whose content is documented
// (SOURCE.txt) and hand-made inputs.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "umbra/base/error.hpp"
#include "umbra/geo/crs.hpp"
#include "umbra/geo/footprints.hpp"
#include "umbra/geo/raster.hpp"

using namespace umbra;
using Catch::Matchers::Contains;

namespace {
std::string write_temp(const std::string& name, const std::string& text) {
    const std::string path = std::string(UMBRA_BINARY_DIR) + "/" + name;
    std::ofstream(path) << text;
    return path;
}
}  // namespace

TEST_CASE("volcano ESRI ASCII grid is read with its documented size and range", "[geo][raster]") {
    const auto grid = geo::read_elevation_grid(std::string(UMBRA_SHARED_DATA_DIR) + "/volcano/volcano.asc");
    CHECK(grid.cols == 87);
    CHECK(grid.rows == 61);
    CHECK(grid.cell_dx == 10.0);
    CHECK(grid.cell_dy == 10.0);
    CHECK(grid.void_count() == 0);
    double lo = 1e9, hi = -1e9;
    for (double h : grid.height_m) lo = std::min(lo, h), hi = std::max(hi, h);
    CHECK(lo == 94.0);  // SOURCE.txt: integer heights 94..195 m
    CHECK(hi == 195.0);
    CHECK(grid.crs_wkt.empty());
}

TEST_CASE("Taunton DTM is read with its CRS and georeferencing", "[geo][raster]") {
    const auto grid = geo::read_elevation_grid(std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data/dtm.tif");
    CHECK(grid.cols == 900);
    CHECK(grid.rows == 900);
    // The file's geotransform is not exactly round (gdalinfo: origin 321000, 130799.99967).
    CHECK(grid.origin_x == Approx(321000.0).margin(1e-3));
    CHECK(grid.origin_y == Approx(130800.0).margin(1e-3));
    CHECK(grid.cell_dx == Approx(2.0).epsilon(1e-6));
    CHECK_THAT(geo::crs_name(grid.crs_wkt), Contains("British National Grid"));
    // First node is the centre of the top-left pixel.
    CHECK(grid.node_x(0) == Approx(grid.origin_x + 0.5 * grid.cell_dx));
    CHECK(grid.node_y(0) == Approx(grid.origin_y - 0.5 * grid.cell_dy));
}

TEST_CASE("NoData and NaN nodes become voids", "[geo][raster]") {
    const auto path = write_temp("umbra_test_voids.asc",
                                 "ncols 3\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 1\nNODATA_value -9999\n"
                                 "1 2 3\n4 -9999 6\n7 8 9\n");
    const auto grid = geo::read_elevation_grid(path);
    CHECK(grid.void_count() == 1);
    CHECK_FALSE(grid.is_valid(1, 1));
    CHECK(grid.height_m[grid.index(2, 2)] == 9.0);
}

TEST_CASE("bad rasters give errors naming the file", "[geo][raster][errors]") {
    CHECK_THROWS_WITH(geo::read_elevation_grid("/nonexistent/dem.tif"), Contains("/nonexistent/dem.tif"));
    const auto all_void = write_temp("umbra_test_allvoid.asc",
                                     "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\nNODATA_value -9999\n"
                                     "-9999 -9999\n-9999 -9999\n");
    CHECK_THROWS_WITH(geo::read_elevation_grid(all_void), Contains("every node is NoData"));
}

TEST_CASE("footprints: heights from attributes, levels, default; problems reported per feature", "[geo][footprints]") {
    const auto path = write_temp("umbra_test_fp.geojson", R"({"type":"FeatureCollection",
"crs":{"type":"name","properties":{"name":"urn:ogc:def:crs:EPSG::27700"}},"features":[
{"type":"Feature","properties":{"name":"a","height":12.5},"geometry":{"type":"Polygon","coordinates":[[[0,0],[10,0],[10,10],[0,10],[0,0]]]}},
{"type":"Feature","properties":{"name":"b","building:levels":4},"geometry":{"type":"Polygon","coordinates":[[[20,0],[30,0],[30,10],[20,0]]]}},
{"type":"Feature","properties":{"name":"c"},"geometry":{"type":"Polygon","coordinates":[[[40,0],[50,0],[50,10],[40,10],[40,0]],[[42,2],[44,2],[44,4],[42,2]]]}},
{"type":"Feature","properties":{"name":"d","height":-3},"geometry":{"type":"Polygon","coordinates":[[[60,0],[70,0],[70,10],[60,0]]]}},
{"type":"Feature","properties":{"name":"e"},"geometry":{"type":"Polygon","coordinates":[[[80,0],[90,0],[90,10],[80,10]]]}},
{"type":"Feature","properties":{"name":"f"},"geometry":{"type":"LineString","coordinates":[[0,0],[1,1]]}}
]})");
    const auto grid = geo::read_elevation_grid(std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data/dtm.tif");
    geo::FootprintReadOptions options;
    options.target_crs_wkt = grid.crs_wkt;
    options.id_attribute = "name";
    options.default_height_m = 7;
    const auto fps = geo::read_footprints(path, options);
    REQUIRE(fps.size() == 6);
    CHECK(fps[0].height_m == 12.5);
    CHECK(fps[0].rings[0].size() == 4);  // closing vertex dropped
    CHECK(fps[1].height_m == 12.0);      // 4 levels × 3 m
    CHECK(fps[2].height_m == 7.0);
    CHECK(fps[2].height_source == "default");
    CHECK(fps[2].rings.size() == 2);
    CHECK_THAT(fps[3].problem, Contains("height > 0"));
    CHECK(fps[4].problem.empty() == false);  // unclosed ring, or rejected by GDAL's reader
    CHECK_THAT(fps[5].problem, Contains("polygon is expected"));
}

TEST_CASE("footprints: every height attribute, its precedence and its bad values", "[geo][footprints][heights]") {
    const auto grid = geo::read_elevation_grid(std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data/dtm.tif");
    geo::FootprintReadOptions options;
    options.target_crs_wkt = grid.crs_wkt;
    options.id_attribute = "name";
    options.default_height_m = 7;
    options.storey_height_m = 3;
    const std::string dir = std::string(UMBRA_TEST_DATA_DIR) + "/modeling/heights/";
    const auto fps = geo::read_footprints(dir + "heights.geojson", options);
    REQUIRE(fps.size() == 17);
    auto get = [&](const std::string& id) {
        for (const auto& f : fps)
            if (f.id == id) return f;
        FAIL("no footprint " << id);
        return geo::Footprint{};
    };
    struct Expect {
        const char* id;
        double height_m;
        const char* source;
    };
    for (const Expect& e : {Expect{"height", 12.5, "attribute height"}, Expect{"height_unit_m", 15.0, "attribute height"},
                            Expect{"height_unit_ft", 30 * 0.3048, "attribute height"},
                            Expect{"building_height", 11.0, "attribute building:height"},
                            Expect{"height_wins", 10.0, "attribute height"},
                            Expect{"levels", 12.0, "building:levels x 3 m"},
                            Expect{"levels_roof", 3 * 3.0 + 2.5, "building:levels x 3 m + roof:height"},
                            Expect{"height_with_roof", 10.0, "attribute height"},  // roof:height is inside height
                            Expect{"roof_only", 7.0, "default"}, Expect{"nothing", 7.0, "default"},
                            Expect{"lower_ignored", 9.0, "attribute height"}}) {
        INFO(e.id);
        const auto f = get(e.id);
        CHECK(f.problem.empty());
        CHECK(f.height_m == Approx(e.height_m).epsilon(1e-15));
        CHECK(f.height_source == e.source);
    }
    CHECK_THAT(get("bad_negative").problem, Contains("'height' = -3") && Contains("height > 0"));
    CHECK_THAT(get("bad_nan").problem, Contains("'height' = 'nan' is not a number"));
    CHECK_THAT(get("bad_text").problem, Contains("'building:levels' = 'two' is not a number"));
    CHECK_THAT(get("bad_roof").problem, Contains("'roof:height' = -1") && Contains(">= 0"));
    CHECK_THAT(get("bad_zero_levels").problem, Contains("'building:levels' = 0") && Contains("give no height"));
    CHECK_THAT(get("bad_building_height").problem, Contains("'building:height' = '12 storeys' is not a number"));
    // Shapefile-style 10-character names, case-insensitive matching.
    const auto dbf = geo::read_footprints(dir + "heights_dbf_names.geojson", options);
    REQUIRE(dbf.size() == 3);
    CHECK(dbf[0].height_m == 5 * 3.0 + 1);
    CHECK(dbf[0].height_source == "building_l x 3 m + roof_heigh");
    CHECK(dbf[1].height_m == 13.0);
    CHECK(dbf[1].height_source == "attribute building:h");
    CHECK(dbf[2].height_m == 14.0);
    // Renamed attributes are used as given; "" switches one off.
    options.building_height_attribute = "";
    const auto off = geo::read_footprints(dir + "heights.geojson", options);
    for (const auto& f : off)
        if (f.id == "building_height") CHECK(f.height_source == "default");
}

TEST_CASE("footprints without CRS against a DEM with one is an error", "[geo][footprints][errors]") {
    const auto grid = geo::read_elevation_grid(std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data/dtm.tif");
    const auto path = write_temp("umbra_test_nocrs.csv", "WKT,id\n\"POLYGON((0 0,1 0,1 1,0 0))\",1\n");
    geo::FootprintReadOptions options;
    options.target_crs_wkt = grid.crs_wkt;
    CHECK_THROWS_WITH(geo::read_footprints(path, options), Contains("has no CRS"));
}

TEST_CASE("Taunton footprints: 401 polygons, no height attribute", "[geo][footprints]") {
    const auto grid = geo::read_elevation_grid(std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data/dtm.tif");
    geo::FootprintReadOptions options;
    options.target_crs_wkt = grid.crs_wkt;
    const auto fps = geo::read_footprints(std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data/buildings.shp", options);
    CHECK(fps.size() == 401);
    std::size_t vertices = 0;
    for (const auto& fp : fps) {
        CHECK(fp.problem.empty());
        CHECK(fp.height_source == "default");
        for (const auto& r : fp.rings) vertices += r.size() + 1;
    }
    CHECK(vertices == 2876);  // SOURCE.txt: 2876 vertices (closing vertices included)
}

TEST_CASE("frames: ECEF/ENU round trip and convergence of the British National Grid", "[geo][frames]") {
    const geo::GeodeticPoint origin{51.063, -3.116, 50.0};
    const geo::EnuFrame frame(origin);
    const Vec3 p{123.0, -456.0, 78.0};
    const Vec3 back = frame.enu_from_ecef(frame.ecef_from_enu(p));
    CHECK(std::abs(back.x - p.x) < 1e-6);
    CHECK(std::abs(back.y - p.y) < 1e-6);
    CHECK(std::abs(back.z - p.z) < 1e-6);
    const Vec3 up = geo::enu_direction_from_az_el(0, 90);
    CHECK(std::abs(up.z - 1.0) < 1e-12);
    const Vec3 east = geo::enu_direction_from_az_el(90, 0);
    CHECK(std::abs(east.x - 1.0) < 1e-12);
    // Transverse Mercator convergence γ ≈ Δλ·sin φ (first order): central meridian −2°, site −3.116°, 51.063° N:
    // γ ≈ −1.116°·sin(51.063°) = −0.868°. Grid north lies west of true north here, so true azimuth of grid north < 0.
    const auto grid = geo::read_elevation_grid(std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data/dtm.tif");
    const double gamma = geo::grid_convergence_deg(grid.crs_wkt, 321900, 129900);
    CHECK(std::abs(gamma - (-0.868)) < 0.02);
}

TEST_CASE("crs: projected ↔ geodetic round trip in the British National Grid", "[geo][crs]") {
    const auto grid = geo::read_elevation_grid(std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data/dtm.tif");
    const geo::GeodeticPoint p = geo::geodetic_from_projected(grid.crs_wkt, 321900, 129900, 42.0);
    // Taunton, Somerset: about 51.06° N, 3.11° W; the height is passed through.
    CHECK(p.lat_deg == Approx(51.06).margin(0.02));
    CHECK(p.lon_deg == Approx(-3.11).margin(0.02));
    CHECK(p.height_m == 42.0);
    // The inverse ignores the height: round trip from height 0 (the OSGB36 datum shift depends on it, by mm).
    const geo::GeodeticPoint p0 = geo::geodetic_from_projected(grid.crs_wkt, 321900, 129900, 0);
    const Vec2 back = geo::projected_from_geodetic(grid.crs_wkt, p0);
    CHECK(std::abs(back.x - 321900) < 1e-3);
    CHECK(std::abs(back.y - 129900) < 1e-3);
    CHECK_THROWS_AS(geo::projected_from_geodetic("NOT WKT", p), InputError);
    CHECK_THROWS_AS(geo::geodetic_from_projected("NOT WKT", 0, 0, 0), InputError);
}

TEST_CASE("write_geotiff: bands in order, non-finite values as NoData, CRS; nothing left on failure", "[geo][geotiff]") {
    const std::string dir = std::string(UMBRA_BINARY_DIR) + "/test_geotiff";
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    const auto dtm = geo::read_elevation_grid(std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data/dtm.tif");
    geo::RasterGrid g;
    g.cols = 4, g.rows = 2, g.origin_x = 321000, g.origin_y = 130800, g.spacing_m = 5;
    geo::RasterBand& a = g.add_band("a", "m");
    for (std::size_t i = 0; i < a.values.size(); ++i) a.values[i] = float(i);
    a.values[1] = INFINITY;
    g.add_band("b", "").values[6] = 7.5f;  // the rest NaN
    CHECK(g.find_band("b") == &g.bands[1]);
    CHECK(g.find_band("c") == nullptr);
    CHECK_THROWS_AS(g.band("c"), InternalError);
    CHECK(g.cell_x(0) == 321002.5);
    CHECK(g.cell_y(1) == 130792.5);
    const std::string path = dir + "/grid.tif";
    geo::write_geotiff(path, g, dtm.crs_wkt);

    // Read back as an elevation grid (band 1): NoData where the value was not finite, and the georeferencing.
    const auto back = geo::read_elevation_grid(path);
    CHECK(back.cols == 4);
    CHECK(back.rows == 2);
    CHECK(back.origin_x == 321000);
    CHECK(back.cell_dx == 5);
    CHECK_THAT(geo::crs_name(back.crs_wkt), Contains("British National Grid"));
    CHECK(back.is_valid(0, 0));
    CHECK(!back.is_valid(1, 0));
    CHECK(back.height_m[back.index(3, 1)] == 7.0);
    CHECK(std::vector<std::string>{"grid.tif"} == [&] {
        std::vector<std::string> names;
        for (const auto& e : std::filesystem::directory_iterator(dir)) names.push_back(e.path().filename().string());
        return names;
    }());

    // A bad CRS leaves the previous file alone and no temporary behind.
    CHECK_THROWS_AS(geo::write_geotiff(path, g, "NOT WKT"), InputError);
    std::size_t files = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir)) files += e.path().filename() == "grid.tif" ? 1 : 100;
    CHECK(files == 1);
    // A band of the wrong size is a caller's bug.
    g.bands[1].values.pop_back();
    CHECK_THROWS_AS(geo::write_geotiff(path, g, ""), InternalError);
}
