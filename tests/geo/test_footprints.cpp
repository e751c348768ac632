// Building footprints from the GIS files people download: OSM (.osm, .osm.bz2, .osm.pbf), GML cadastre, CityGML
// 2.0/3.0 LoD0/LoD1; the other_tags (hstore) parser and OSM lengths; layer / geometry field / filter choice.
#include <catch2/catch.hpp>

#include "support/epsg_wkt.hpp"
#include <ogrsf_frmts.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "umbra/base/error.hpp"
#include "umbra/geo/footprints.hpp"
#include "umbra/geo/gdal.hpp"
#include "umbra/geo/osm_tags.hpp"

using namespace umbra;
using umbra::test::wkt_of_epsg;
using Catch::Contains;
namespace fs = std::filesystem;

namespace {

const std::string k_shared = UMBRA_SHARED_DATA_DIR;
const std::string k_data = std::string(UMBRA_TEST_DATA_DIR) + "/geo/";

/// A scratch folder under the build tree holding copies of `files` (to check that nothing is written beside them).
fs::path scratch_copy(const std::string& name, const std::vector<std::string>& files) {
    const fs::path dir = fs::path(UMBRA_BINARY_DIR) / "test_footprints" / name;
    fs::remove_all(dir);
    fs::create_directories(dir);
    for (const auto& f : files) fs::copy_file(f, dir / fs::path(f).filename());
    return dir;
}

std::set<std::string> listing(const fs::path& dir) {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
    return names;
}

}  // namespace

TEST_CASE("other_tags hstore text is parsed with its escapes", "[footprints][osm]") {
    std::vector<geo::OsmTag> tags;
    std::string error;
    REQUIRE(geo::parse_hstore(R"("building:levels"=>"3","height"=>"12 m","name"=>"Caf\"e \\ bar, \"x\"=>")", tags, error));
    REQUIRE(tags.size() == 3);
    CHECK(tags[0].key == "building:levels");
    CHECK(tags[0].value == "3");
    CHECK(tags[1].value == "12 m");
    CHECK(tags[2].key == "name");
    CHECK(tags[2].value == "Caf\"e \\ bar, \"x\"=>");
    REQUIRE(geo::parse_hstore("  \"a\" => NULL ,\"b\"=>\"\"  ", tags, error));
    REQUIRE(tags.size() == 2);
    CHECK(tags[0].is_null);
    CHECK(!tags[1].is_null);
    CHECK(tags[1].value.empty());
    REQUIRE(geo::parse_hstore("", tags, error));
    CHECK(tags.empty());
    // Malformed text: what is expected, and where.
    CHECK(!geo::parse_hstore(R"("a"=>"1" "b"=>"2")", tags, error));
    CHECK_THAT(error, Contains("',' or the end at character 9"));
    CHECK(tags.size() == 1);
    CHECK(!geo::parse_hstore(R"("a"="1")", tags, error));
    CHECK_THAT(error, Contains("'=>'"));
    CHECK(!geo::parse_hstore(R"("a"=>"1)", tags, error));
    CHECK_THAT(error, Contains("not closed"));
    CHECK(!geo::parse_hstore(R"(a=>"1")", tags, error));
    CHECK(!geo::parse_hstore(R"("a"=>"1",)", tags, error));
}

TEST_CASE("OSM lengths: metres, feet, feet and inches, decimal commas", "[footprints][osm]") {
    const std::vector<std::pair<std::string, double>> good = {
        {"12", 12}, {" 12.5 ", 12.5}, {"12 m", 12}, {"12m", 12}, {"12,5", 12.5}, {"12,5 m", 12.5},
        {"40'", 40 * 0.3048}, {"40 ft", 40 * 0.3048}, {"40 feet", 40 * 0.3048}, {"40'6\"", 40 * 0.3048 + 6 * 0.0254},
        {"7 metres", 7}, {"-3", -3}, {".5", 0.5}, {"1e3", 1000}, {"1e+30", 1e30}};
    for (const auto& [text, expected] : good) {
        double v = -1;
        INFO(text);
        REQUIRE(geo::parse_length_m(text, v, true));
        CHECK(v == Approx(expected).epsilon(1e-12));
    }
    for (const std::string text : {"", "m", "12 m3", "1,2,3", "1.5,2", "abc", "12 km", "nan", "40'13\"", "1e"}) {
        double v = 0;
        INFO(text);
        CHECK(!geo::parse_length_m(text, v, true));
    }
    double v = 0;
    CHECK(geo::parse_length_m("3", v, false));
    CHECK(!geo::parse_length_m("3 m", v, false));
    CHECK(geo::osm_value_denies("no"));
    CHECK(geo::osm_value_denies(" False "));
    CHECK(geo::osm_value_denies("0"));
    CHECK(!geo::osm_value_denies("yes"));
    CHECK(!geo::osm_value_denies("house"));
}

TEST_CASE("Liechtenstein as downloaded: every building and nothing else, .pbf and .osm.bz2 alike", "[footprints][osm]") {
    const std::string dir = k_shared + "/osm-liechtenstein-2013/";
    geo::FootprintReadOptions options;
    options.target_crs_wkt = wkt_of_epsg(32632);
    geo::FootprintReadReport pbf_report, bz2_report;
    const auto pbf = geo::read_footprints(dir + "liechtenstein-2013-08-03.osm.pbf", options, &pbf_report);
    const auto bz2 = geo::read_footprints(dir + "liechtenstein-2013-08-03.osm.bz2", options, &bz2_report);
    CHECK(pbf_report.driver == "OSM");
    CHECK(pbf_report.layers_read == std::vector<std::string>{"multipolygons"});
    CHECK(pbf_report.layers_skipped.size() == 4);

    // Independent truth: GDAL's OSM driver with its stock configuration (what umbra read before): every area of the
    // file, building or not, with the building tag as a field.
    geo::ensure_gdal_registered();
    std::unique_ptr<GDALDataset> ds(GDALDataset::Open((dir + "liechtenstein-2013-08-03.osm.pbf").c_str(), GDAL_OF_VECTOR));
    REQUIRE(ds);
    OGRLayer* areas = ds->GetLayerByName("multipolygons");
    std::set<std::string> building_ids, other_ids;
    while (true) {
        std::unique_ptr<OGRFeature> f{areas->GetNextFeature()};
        if (!f) break;
        const bool relation = f->IsFieldSetAndNotNull(f->GetFieldIndex("osm_id"));
        const std::string id = relation ? std::string("relation/") + f->GetFieldAsString("osm_id")
                                         : std::string("way/") + f->GetFieldAsString("osm_way_id");
        const int b = f->GetFieldIndex("building");
        const bool building = f->IsFieldSetAndNotNull(b) && std::string(f->GetFieldAsString(b)) != "no";
        (building ? building_ids : other_ids).insert(id);
    }
    INFO("buildings " << building_ids.size() << ", other areas " << other_ids.size());
    CHECK(building_ids.size() == 3723);  // 3,722 building ways + 1 building multipolygon (SOURCE.txt)
    CHECK(other_ids.size() > 300);       // landuse, amenity, ... areas that were extruded as buildings before

    for (const auto* fps : {&pbf, &bz2}) {
        std::set<std::string> ids;
        std::size_t usable = 0;
        for (const auto& fp : *fps) {
            std::string base = fp.id.substr(0, fp.id.find('.'));
            ids.insert(base);
            CHECK(other_ids.count(base) == 0);
            CHECK(building_ids.count(base) == 1);
            usable += fp.problem.empty() && !fp.rings.empty();
        }
        CHECK(double(usable) >= 0.99 * 3722);
        CHECK(ids.size() == building_ids.size());
    }
    CHECK(pbf.size() == bz2.size());
    CHECK(pbf_report.not_buildings == bz2_report.not_buildings);
    CHECK(pbf_report.not_buildings > 0);
}

TEST_CASE("OSM samples: tagged heights, levels, other layers skipped", "[footprints][osm]") {
    const std::string dir = k_shared + "/osm-samples/";
    geo::FootprintReadOptions options;
    options.target_crs_wkt = wkt_of_epsg(32632);
    geo::FootprintReadReport report;
    const auto fps = geo::read_footprints(dir + "planet_10.068_48.135_10.071_48.137.osm", options, &report);
    // SOURCE.txt: 33 buildings, 10 with building:levels; one of those (way 275490779, building:levels 2) has a single
    // node in this extract, so it is no area.
    CHECK(fps.size() == 32);
    std::size_t levels = 0;
    for (const auto& fp : fps) {
        CHECK(fp.problem.empty());
        if (fp.height_source.rfind("building:levels x 3 m", 0) == 0) ++levels;
        CHECK(fp.id.rfind("way/", 0) == 0);
    }
    CHECK(levels == 9);
    const auto oakland = geo::read_footprints(dir + "West-Oakland.osm.bz2", options, &report);
    std::size_t oakland_levels = 0;
    for (const auto& fp : oakland) oakland_levels += fp.height_source.rfind("building:levels", 0) == 0;
    CHECK(oakland.size() >= 23);
    CHECK(oakland_levels == 2);
}

TEST_CASE("OSM building rules: parts replace outlines, floating parts, building=no, tag units", "[footprints][osm]") {
    const fs::path dir = scratch_copy("osm_rules", {});
    // A tiny OSM file: an outline (way 100, height 20 m) with two ground parts (101: 8 m; 102: no height of its own)
    // and a floating part (103, min_height 6); a building=no area (200); a landuse area (300); a house in feet (400);
    // a building multipolygon relation with a courtyard (500).
    std::ofstream f(dir / "rules.osm");
    f << R"(<?xml version="1.0" encoding="UTF-8"?>
<osm version="0.6" generator="umbra test">
)";
    auto node = [&](int id, double lon, double lat) {
        f << "<node id=\"" << id << "\" lat=\"" << lat << "\" lon=\"" << lon << "\" version=\"1\"/>\n";
    };
    auto square = [&](int first, double lon0, double lat0, double d) {
        node(first, lon0, lat0), node(first + 1, lon0 + d, lat0), node(first + 2, lon0 + d, lat0 + d),
            node(first + 3, lon0, lat0 + d);
    };
    auto way = [&](int id, int first, const std::vector<std::pair<std::string, std::string>>& tags) {
        f << "<way id=\"" << id << "\" version=\"1\">";
        for (int k : {0, 1, 2, 3, 0}) f << "<nd ref=\"" << first + k << "\"/>";
        for (const auto& [k, v] : tags) f << "<tag k=\"" << k << "\" v=\"" << v << "\"/>";
        f << "</way>\n";
    };
    square(1, 9.0000, 47.0000, 0.0004);
    square(11, 9.0000, 47.0000, 0.0002);
    square(21, 9.0002, 47.0002, 0.0002);
    square(31, 9.0002, 47.0000, 0.0002);
    square(41, 9.0010, 47.0000, 0.0002);
    square(51, 9.0020, 47.0000, 0.0002);
    square(61, 9.0030, 47.0000, 0.0002);
    square(71, 9.0040, 47.0000, 0.0004);
    square(81, 9.0041, 47.0001, 0.0002);
    way(100, 1, {{"building", "yes"}, {"height", "20"}});
    way(101, 11, {{"building:part", "yes"}, {"height", "8 m"}});
    way(102, 21, {{"building:part", "yes"}});
    way(103, 31, {{"building:part", "yes"}, {"min_height", "6"}, {"height", "12"}});
    way(200, 41, {{"building", "no"}, {"amenity", "parking"}});
    way(300, 51, {{"landuse", "grass"}});
    way(400, 61, {{"building", "house"}, {"height", "40'"}, {"roof:levels", "1"}});
    way(501, 71, {});
    way(502, 81, {});
    f << R"(<relation id="500" version="1"><member type="way" ref="501" role="outer"/><member type="way" ref="502" role="inner"/>
<tag k="type" v="multipolygon"/><tag k="building" v="yes"/><tag k="building:levels" v="2"/><tag k="roof:levels" v="1"/></relation>
</osm>
)";
    f.close();
    geo::FootprintReadOptions options;
    options.target_crs_wkt = wkt_of_epsg(32632);
    geo::FootprintReadReport report;
    const auto fps = geo::read_footprints((dir / "rules.osm").string(), options, &report);
    std::map<std::string, geo::Footprint> by_id;
    for (const auto& fp : fps) by_id[fp.id] = fp;
    CHECK(by_id.size() == 4);
    REQUIRE(by_id.count("way/101"));
    CHECK(by_id["way/101"].height_m == 8);
    REQUIRE(by_id.count("way/102"));
    CHECK(by_id["way/102"].height_m == 20);  // a part without height takes its outline's
    CHECK_THAT(by_id["way/102"].height_source, Contains("outline way/100"));
    REQUIRE(by_id.count("way/400"));
    CHECK(by_id["way/400"].height_m == Approx(12.192));  // 40 ft (height wins over roof:levels)
    REQUIRE(by_id.count("relation/500"));
    CHECK(by_id["relation/500"].height_m == 9);  // 2 levels + 1 roof level, 3 m each
    CHECK(by_id["relation/500"].rings.size() == 2);  // the courtyard is kept
    CHECK(by_id.count("way/100") == 0);
    CHECK(by_id.count("way/103") == 0);
    CHECK(by_id.count("way/200") == 0);
    CHECK(by_id.count("way/300") == 0);
    std::map<std::string, std::string> skipped;
    for (const auto& s : report.skipped) skipped[s.id] = s.reason;
    CHECK_THAT(skipped["way/100"], Contains("replaced by its 2 building:part"));
    CHECK_THAT(skipped["way/103"], Contains("floats above the ground (min_height = 6)"));
    CHECK(report.not_buildings == 1);  // way 200 (building=no): way 300 is not an area in umbra's configuration
    CHECK(listing(dir) == std::set<std::string>{"rules.osm"});
}

TEST_CASE("Bludov cadastre GML as downloaded: layer and geometry field chosen, floor counts", "[footprints][gml]") {
    const fs::path dir = scratch_copy("bludov", {k_data + "cadastre-bludov/20170930_OB_530964_UKSH.xml.gz"});
    const std::string path = (dir / "20170930_OB_530964_UKSH.xml.gz").string();
    geo::FootprintReadOptions options;
    options.target_crs_wkt = wkt_of_epsg(5514);
    options.levels_attribute = "PocetPodlazi";
    // Several polygon layers (parcels, municipality, buildings): the error lists them.
    CHECK_THROWS_WITH(geo::read_footprints(path, options),
                      Contains("layers with polygons; choose the buildings' one with buildings.layer") &&
                          Contains("'StavebniObjekty' (Point, Multi Polygon, Multi Polygon)") && Contains("'Parcely'"));
    options.layer = "Stavebni";
    CHECK_THROWS_WITH(geo::read_footprints(path, options), Contains("has no layer 'Stavebni' (buildings.layer)") &&
                                                                Contains("'StavebniObjekty'"));
    options.layer = "StavebniObjekty";
    CHECK_THROWS_WITH(geo::read_footprints(path, options),
                      Contains("2 polygon geometry fields; choose one with buildings.geometry_field") &&
                          Contains("'OriginalniHranice' (Multi Polygon)"));
    options.geometry_field = "Hranice";
    CHECK_THROWS_WITH(geo::read_footprints(path, options), Contains("no geometry field 'Hranice'") &&
                                                                Contains("'DefinicniBod' (Point)"));
    options.geometry_field = "OriginalniHranice";
    geo::FootprintReadReport report;
    const auto fps = geo::read_footprints(path, options, &report);
    std::size_t usable = 0, floors = 0, two_floors = 0;
    for (const auto& fp : fps) {
        if (!fp.problem.empty()) continue;
        ++usable;
        if (fp.height_source == "PocetPodlazi x 3 m") ++floors, two_floors += fp.height_m == 6;
    }
    CHECK(usable == 34);   // SOURCE.txt: 34 footprints (the other features have no OriginalniHranice)
    CHECK(floors == 25);   // 25 with PocetPodlazi: 23 x 1, 2 x 2
    CHECK(two_floors == 2);
    options.where = "PocetPodlazi = 2";
    CHECK(geo::read_footprints(path, options).size() == 2);
    options.where = "PocetPodlazi = 7";
    CHECK_THROWS_WITH(geo::read_footprints(path, options),
                      Contains("no building footprint read") && Contains("matching buildings.where"));
    options.where = "PocetPodlazi ==== 2";
    CHECK_THROWS_WITH(geo::read_footprints(path, options), Contains("is not a valid OGR SQL filter"));
    CHECK(listing(dir) == std::set<std::string>{"20170930_OB_530964_UKSH.xml.gz"});  // no .gfs beside the input
}

TEST_CASE("CityGML 2.0 and 3.0 LoD0 footprints and LoD1 solids", "[footprints][citygml]") {
    const fs::path dir = scratch_copy("citygml", {k_data + "citygml/citygml2_lod0_lod1.gml",
                                                  k_data + "citygml/citygml3_lod0_lod1.gml",
                                                  k_data + "citygml/citygml3_shell.gml"});
    geo::FootprintReadOptions options;
    options.target_crs_wkt = wkt_of_epsg(25832);
    options.id_attribute = "gml_id";
    auto area = [](const geo::Ring& r) {
        double a = 0;
        for (std::size_t i = 0; i < r.size(); ++i) a += r[i].x * r[(i + 1) % r.size()].y - r[(i + 1) % r.size()].x * r[i].y;
        return std::fabs(0.5 * a);
    };
    std::map<std::string, geo::Footprint> by_id;
    for (const auto& fp : geo::read_footprints((dir / "citygml2_lod0_lod1.gml").string(), options)) by_id[fp.id] = fp;
    REQUIRE(by_id.size() == 3);
    CHECK(by_id["B1"].height_m == 12.5);
    CHECK(by_id["B1"].height_source == "attribute measuredHeight");
    CHECK(area(by_id["B1"].rings[0]) == Approx(300));
    CHECK(by_id["B2"].problem.empty());
    CHECK(by_id["B2"].height_m == 18);
    CHECK(by_id["B2"].height_source == "z extent of the LoD1 solid");
    REQUIRE(by_id["B2"].rings.size() == 1);
    CHECK(area(by_id["B2"].rings[0]) == Approx(200));  // the ground surface, not a wall
    CHECK(by_id["B3"].height_m == 15);
    CHECK(area(by_id["B3"].rings[0]) == Approx(600));
    by_id.clear();
    for (const auto& fp : geo::read_footprints((dir / "citygml3_lod0_lod1.gml").string(), options)) by_id[fp.id] = fp;
    REQUIRE(by_id.size() == 2);
    CHECK(by_id["C1"].height_m == 9);
    CHECK_THAT(by_id["C1"].height_source, Contains("CityGML height"));
    CHECK(by_id["C2"].height_m == 7);
    // GDAL cannot parse a gml:Shell: an error naming the file, the layer and where, never a silent stop after C1.
    const std::string shell = (dir / "citygml3_shell.gml").string();
    CHECK_THROWS_WITH(geo::read_footprints(shell, options),
                      Contains("citygml3_shell.gml") && Contains("layer 'Building'") && Contains("GDAL read error") &&
                          Contains("after feature C1") && Contains("buildings.on_read_error"));
    options.allow_read_errors = true;
    geo::FootprintReadReport report;
    const auto fps = geo::read_footprints(shell, options, &report);
    CHECK(report.read_errors >= 1);
    REQUIRE(!report.warnings.empty());
    CHECK_THAT(report.warnings[0], Contains("GDAL read error"));
    std::set<std::string> ids;
    for (const auto& fp : fps) ids.insert(fp.id);
    CHECK(ids == std::set<std::string>{"C1", "C2"});  // reading went on past C3
    CHECK(listing(dir) == std::set<std::string>{"citygml2_lod0_lod1.gml", "citygml3_lod0_lod1.gml", "citygml3_shell.gml"});
}

TEST_CASE("broken OSM downloads give clear errors", "[footprints][osm]") {
    const std::string oakland = k_shared + "/osm-samples/West-Oakland.osm.bz2";
    const fs::path dir = scratch_copy("osm_broken", {});
    geo::FootprintReadOptions options;
    options.target_crs_wkt = wkt_of_epsg(32610);
    {
        // A download cut short: the bzip2 stream ends before its end mark.
        std::ifstream in(oakland, std::ios::binary);
        std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        std::ofstream((dir / "cut.osm.bz2").string(), std::ios::binary) << bytes.substr(0, bytes.size() / 2);
    }
    CHECK_THROWS_WITH(geo::read_footprints((dir / "cut.osm.bz2").string(), options),
                      Contains("cut.osm.bz2") && Contains("truncated download?"));
    std::ofstream((dir / "not_bzip2.osm.bz2").string()) << "<osm></osm>";
    CHECK_THROWS_WITH(geo::read_footprints((dir / "not_bzip2.osm.bz2").string(), options),
                      Contains("is not valid bzip2 data"));
    // OSM XML that breaks off inside a way: GDAL's parse error is the error, never "0 buildings" silently.
    std::ofstream((dir / "cut.osm").string())
        << "<?xml version='1.0' encoding='UTF-8'?>\n<osm version=\"0.6\">\n"
           "<node id=\"1\" lat=\"37.807\" lon=\"-122.300\"/><node id=\"2\" lat=\"37.807\" lon=\"-122.299\"/>"
           "<node id=\"3\" lat=\"37.808\" lon=\"-122.299\"/>\n<way id=\"9\"><nd ref=\"1\"/><nd ref=\"2\"/><nd ref";
    CHECK_THROWS_WITH(geo::read_footprints((dir / "cut.osm").string(), options),
                      Contains("cut.osm") && Contains("GDAL read error") && Contains("parsing of data around byte"));
    // An extract without any building: an error that says what was there.
    std::ofstream((dir / "roads.osm").string())
        << "<?xml version='1.0' encoding='UTF-8'?>\n<osm version=\"0.6\">\n"
           "<node id=\"1\" lat=\"37.807\" lon=\"-122.300\"/><node id=\"2\" lat=\"37.807\" lon=\"-122.299\"/>\n"
           "<way id=\"9\"><nd ref=\"1\"/><nd ref=\"2\"/><tag k=\"highway\" v=\"residential\"/></way>\n</osm>\n";
    CHECK_THROWS_WITH(geo::read_footprints((dir / "roads.osm").string(), options),
                      Contains("no building footprint read (driver OSM, layer(s) 'multipolygons': 0 feature(s)"));
    options.layer = "lines";
    CHECK_THROWS_WITH(geo::read_footprints(oakland, options), Contains("leave buildings.layer out"));
}
