// umbra scene on building sources as downloaded: an OSM XML extract read as is (only its buildings), the per-footprint
// report buildings.geojson, the summary's rejection reasons; bad source choices give the clear errors.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "tools/cli_support.hpp"

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using umbra::test::fresh_output_dir;
using umbra::test::run_tool;
using umbra::test::slurp;

namespace {

const char* k_utm32n_wkt =
    R"(PROJCS["WGS 84 / UTM zone 32N",GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563]],)"
    R"(PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433]],PROJECTION["Transverse_Mercator"],)"
    R"(PARAMETER["latitude_of_origin",0],PARAMETER["central_meridian",9],PARAMETER["scale_factor",0.9996],)"
    R"(PARAMETER["false_easting",500000],PARAMETER["false_northing",0],UNIT["metre",1],AUTHORITY["EPSG","32632"]])";

/// A scenario folder: a 2 m DEM (ESRI ASCII grid + .prj, UTM 32N, ground at 420 m rising 1 m per 100 m eastwards)
/// under the Swabian OSM sample, and a scenario reading `footprints` with the extra [buildings] lines `extra`.
fs::path osm_scenario(const std::string& name, const std::string& footprints, const std::string& extra) {
    const fs::path dir = fresh_output_dir(name + "-in");
    fs::create_directories(dir);
    const int cols = 170, rows = 190;
    std::ofstream dem(dir / "dem.asc");
    dem << "ncols " << cols << "\nnrows " << rows << "\nxllcorner 579400\nyllcorner 5331780\ncellsize 2\n";
    for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < cols; ++c) dem << (c ? " " : "") << 420 + 0.02 * c;
        dem << "\n";
    }
    std::ofstream(dir / "dem.prj") << k_utm32n_wkt;
    std::ofstream toml(dir / "scene.toml");
    toml << "version = 1\nname = \"osm\"\n[terrain]\ndem = \"dem.asc\"\n[buildings]\nfootprints = \"" << footprints
         << "\"\n" << extra << "[source]\nkind = \"satellite\"\nazimuth_deg = 135.0\nelevation_deg = 35.0\n"
         << "frequency_hz = 1575.42e6\neirp_dbm = 57.0\n";
    return dir / "scene.toml";
}

const std::string k_swabia = std::string(UMBRA_SHARED_DATA_DIR) + "/osm-samples/planet_10.068_48.135_10.071_48.137.osm";

}  // namespace

TEST_CASE("umbra scene reads an OSM extract as downloaded and reports every footprint", "[tools][cli][scene][osm]") {
    const fs::path scenario = osm_scenario("scene-osm", k_swabia, "");
    const fs::path out = fresh_output_dir("scene-osm-out");
    const auto r = run_tool("scene " + scenario.string() + " --out " + out.string() + " -q", "scene-osm");
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto summary = nlohmann::json::parse(slurp(out / "summary.json"));
    const auto& b = summary["buildings"];
    // summary.json's one schema: footprints read, blocks, every rejection with its reason.
    CHECK(b["read"] == 32);
    CHECK(b["blocks"] == b["used"]);
    CHECK(b["layers_skipped"].size() == 4);
    CHECK(b["rejected"].size() == b["rejected_count"].get<std::size_t>());
    for (const auto& reason : b["rejected"]) CHECK(!reason["reason"].get<std::string>().empty());
    REQUIRE(fs::exists(out / "buildings.geojson"));
    const auto gj = nlohmann::json::parse(slurp(out / "buildings.geojson"));
    CHECK(gj["crs"]["properties"]["name"] == "urn:ogc:def:crs:EPSG::32632");
    REQUIRE(gj["features"].size() == 32);
    std::map<std::string, int> by_status;
    std::size_t levels = 0;
    for (const auto& f : gj["features"]) {
        const auto& p = f["properties"];
        ++by_status[p["status"].get<std::string>()];
        CHECK(p["id"].get<std::string>().rfind("way/", 0) == 0);
        if (p["height_source"] == "building:levels x 3 m") {
            ++levels;
            CHECK(p["height_m"] == 6);  // building:levels = 2 on every tagged one of this extract
        }
        if (p["status"] != "rejected") CHECK(!p["block"].is_null());
    }
    CHECK(levels == 9);
    CHECK(by_status["rejected"] >= b["rejected_count"].get<int>());  // a rejected block rejects each member
    CHECK(by_status["used"] + by_status["merged"] > 25);
    const auto manifest = slurp(out / "manifest.json");
    CHECK_THAT(manifest, Contains("buildings.geojson"));
}

TEST_CASE("umbra scene: a wrong building layer, geometry field or filter is a clear error", "[tools][cli][scene][osm]") {
    const std::string bludov = std::string(UMBRA_TEST_DATA_DIR) + "/geo/cadastre-bludov/20170930_OB_530964_UKSH.xml.gz";
    struct Bad {
        std::string extra, expected;
    };
    for (const Bad& bad : {Bad{"", "layers with polygons; choose the buildings' one with buildings.layer"},
                           Bad{"layer = \"Budovy\"\n", "has no layer 'Budovy' (buildings.layer)"},
                           Bad{"layer = \"StavebniObjekty\"\n", "choose one with buildings.geometry_field"},
                           Bad{"layer = \"StavebniObjekty\"\ngeometry_field = \"DefinicniBod\"\nwhere = \"x ==== 1\"\n",
                               "is not a valid OGR SQL filter"}}) {
        INFO(bad.extra);
        const fs::path scenario = osm_scenario("scene-bad", bludov, bad.extra);
        const auto r = run_tool("scene " + scenario.string() + " --out " + fresh_output_dir("scene-bad-out").string() + " -q",
                                "scene-bad");
        CHECK(r.status != 0);
        CHECK_THAT(r.err, Contains("error: ") && Contains(bad.expected) && Contains("20170930_OB_530964_UKSH.xml.gz"));
    }
}
