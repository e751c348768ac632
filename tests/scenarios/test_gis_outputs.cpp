// coverage.tif as GIS programs read it (NoData for "no path", metadata, units, category names, no RGB), the QGIS
// style coverage.qml against coverage.png's colour scale, coverage.kmz, coverage_category.png and paths.geojson —
// all read back through GDAL/OGR, as QGIS and Google Earth's importers do.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#if __has_include(<gdal_priv.h>)
#include <cpl_minixml.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>
#else
#include <gdal/cpl_minixml.h>
#include <gdal/gdal_priv.h>
#include <gdal/ogr_spatialref.h>
#include <gdal/ogrsf_frmts.h>
#endif

#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"
#include "umbra/scenarios/outputs.hpp"

namespace fs = std::filesystem;
using namespace umbra::scenarios;

namespace {

fs::path scratch(const std::string& name) {
    const fs::path dir = fs::path(UMBRA_BINARY_DIR) / "test_gis_outputs" / name;
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

std::string bng_wkt() {
    OGRSpatialReference srs;
    REQUIRE(srs.importFromEPSG(27700) == OGRERR_NONE);
    char* wkt = nullptr;
    srs.exportToWkt(&wkt);
    std::string s = wkt;
    CPLFree(wkt);
    return s;
}

/// A 6 × 4 coverage grid as the tracer leaves it (−300 for no path), before mark_no_path. Cell i:
/// i % 4 == 0: LOS; 1: reflected only; 2: diffracted (no LOS); 3: no path; cell 5 has no receiver (NaN everywhere).
umbra::geo::RasterGrid traced_grid() {
    umbra::geo::RasterGrid g;
    g.cols = 6, g.rows = 4, g.spacing_m = 2, g.origin_x = 321000, g.origin_y = 130800;
    const char* bands[][2] = {{"path_gain_db", "dB"}, {"los", ""}, {"n_paths", ""}, {"power_dbm", "dBm"},
                              {"rms_delay_spread_ns", "ns"}, {"strongest_path_type", ""}, {"reflection_co_db", "dB"},
                              {"n_diffracted", ""}};
    for (const auto& b : bands) g.add_band(b[0], b[1]);
    for (std::size_t i = 0; i < g.cell_count(); ++i) {
        const int kind = int(i % 4);
        const bool path = kind != 3;
        const float gain = path ? -120.0f - float(i) : -300.0f;
        const float v[] = {gain, kind == 0 ? 1.0f : 0.0f, path ? 1.0f + float(kind) : 0.0f, path ? gain + 57 : -243.0f,
                           path ? 5.0f : 0.0f, path ? float(kind == 2 ? 4 : kind) : NAN,
                           kind == 1 ? gain - 3 : -300.0f, kind == 2 ? 1.0f : 0.0f};
        for (std::size_t b = 0; b < g.bands.size(); ++b) g.bands[b].values[i] = i == 5 ? NAN : v[b];
    }
    return g;
}

umbra::geo::RasterGrid marked_grid() {
    umbra::geo::RasterGrid g = traced_grid();
    mark_no_path(g);
    return g;
}

std::string slurp(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

}  // namespace

TEST_CASE("mark_no_path: no path is no value, path_category tells it from no receiver", "[scenarios][outputs][nodata]") {
    umbra::geo::RasterGrid g = traced_grid();
    mark_no_path(g);
    const auto& gain = g.band("path_gain_db").values;
    const auto& cat = g.band("path_category").values;
    const auto& refl = g.band("reflection_co_db").values;
    const auto& rms = g.band("rms_delay_spread_ns").values;
    for (std::size_t i = 0; i < g.cell_count(); ++i) {
        INFO("cell " << i);
        for (const auto& b : g.bands)
            for (float v : b.values) CHECK(!(v <= -300.0f));  // no −300 left anywhere
        if (i == 5) {
            CHECK(std::isnan(cat[i]));
            continue;
        }
        const int kind = int(i % 4);
        CHECK(cat[i] == float(kind));  // the fixture's kinds are the PathCategory codes
        CHECK(std::isnan(gain[i]) == (kind == 3));
        CHECK(std::isnan(rms[i]) == (kind == 3));
        CHECK(std::isnan(refl[i]) == (kind != 1));
        CHECK(g.band("n_paths").values[i] == (kind == 3 ? 0.0f : 1.0f + float(kind)));  // counts stay counts
    }
    CHECK(g.band("path_category").categories ==
          std::vector<std::string>{"LOS", "reflected only", "diffracted", "no path"});
    CHECK(g.band("strongest_path_type").categories.size() == 8);
}

TEST_CASE("coverage.tif: NoData, descriptions, units, metadata, category names, grey not RGB", "[scenarios][outputs][geotiff]") {
    GDALAllRegister();
    const fs::path dir = scratch("tif");
    umbra::geo::RasterGrid g = marked_grid();
    Scenario sc;
    sc.name = "unit";
    sc.source.frequency_hz = 1575.42e6;
    sc.source.eirp_dbm = 57;
    sc.receivers.height_m = 1.5;
    g.metadata = coverage_metadata(sc);
    const auto files = write_coverage_geotiff((dir / "coverage.tif").string(), g, bng_wkt());
    CHECK(files == std::vector<std::string>{(dir / "coverage.tif").string(), (dir / "coverage.tif.aux.xml").string()});
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    CHECK(names == std::vector<std::string>{"coverage.tif", "coverage.tif.aux.xml"});  // no temporaries

    GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen((dir / "coverage.tif").string().c_str(), GA_ReadOnly));
    REQUIRE(ds);
    REQUIRE(ds->GetRasterCount() == int(g.bands.size()));
    CHECK(std::string(ds->GetMetadataItem("FREQUENCY_HZ")) == "1575420000");
    CHECK(std::string(ds->GetMetadataItem("EIRP_DBM")) == "57");
    CHECK(std::string(ds->GetMetadataItem("RECEIVER_HEIGHT_M")) == "1.5");
    CHECK(std::string(ds->GetMetadataItem("UMBRA_SCENARIO")) == "unit");
    CHECK(ds->GetMetadataItem("UMBRA_VERSION") != nullptr);
    CHECK(std::string(ds->GetMetadataItem("POLARIZATION")) == "vertical");
    // Grey, not an RGB composite: TIFF photometric min-is-black, band 1 grey, band 2 and 3 not green and blue.
    CHECK(ds->GetRasterBand(1)->GetColorInterpretation() == GCI_GrayIndex);
    CHECK(ds->GetRasterBand(2)->GetColorInterpretation() != GCI_GreenBand);
    CHECK(ds->GetRasterBand(3)->GetColorInterpretation() != GCI_BlueBand);
    for (int b = 1; b <= ds->GetRasterCount(); ++b) {
        GDALRasterBand* band = ds->GetRasterBand(b);
        const auto& src = g.bands[std::size_t(b - 1)];
        INFO("band " << src.name);
        CHECK(std::string(band->GetDescription()) == src.name);
        CHECK(std::string(band->GetUnitType()) == src.unit);
        int has = 0;
        CHECK(band->GetNoDataValue(&has) == -9999);
        CHECK(has);
        char** cats = band->GetCategoryNames();
        std::vector<std::string> read;
        for (int k = 0; cats && cats[k]; ++k) read.push_back(cats[k]);
        CHECK(read == src.categories);
    }
    // Statistics see only the receivers with a path: the minimum is a real gain, not −300, and the mean of band 1 is
    // the mean of those gains.
    GDALRasterBand* gain = ds->GetRasterBand(1);
    double mn = 0, mx = 0, mean = 0, sd = 0;
    REQUIRE(gain->ComputeStatistics(FALSE, &mn, &mx, &mean, &sd, nullptr, nullptr) == CE_None);
    double sum = 0;
    int n = 0;
    for (float v : g.band("path_gain_db").values)
        if (std::isfinite(v)) sum += v, ++n;
    CHECK(mn > -150);
    CHECK(mean == Approx(sum / n).epsilon(1e-6));
    GDALClose(ds);
}

TEST_CASE("coverage.qml holds exactly coverage.png's colour scale", "[scenarios][outputs][qml]") {
    GDALAllRegister();
    const fs::path dir = scratch("qml");
    umbra::geo::RasterGrid g = marked_grid();
    OutputConfig fixed;
    fixed.png_min_db = -160, fixed.png_max_db = -120, fixed.png_auto_range = false;
    for (const OutputConfig& output : {OutputConfig{}, fixed}) {
        const auto [lo, hi] = coverage_png_range(g, output);
        INFO("range " << lo << " " << hi);
        // The automatic range comes from the receivers with a path only: nothing near −300.
        CHECK(lo > -170);
        write_coverage_qml((dir / "coverage.qml").string(), lo, hi);
        CPLXMLNode* root = CPLParseXMLString(slurp(dir / "coverage.qml").c_str());
        REQUIRE(root);
        const CPLXMLNode* renderer = CPLGetXMLNode(root, "=qgis.pipe.rasterrenderer");
        REQUIRE(renderer);
        CHECK(std::string(CPLGetXMLValue(renderer, "type", "")) == "singlebandpseudocolor");
        CHECK(std::string(CPLGetXMLValue(renderer, "band", "")) == "1");
        CHECK(std::string(CPLGetXMLValue(renderer, "nodataColor", "x")).empty());  // NoData transparent
        const CPLXMLNode* shader = CPLGetXMLNode(renderer, "rastershader.colorrampshader");
        REQUIRE(shader);
        CHECK(std::string(CPLGetXMLValue(shader, "colorRampType", "")) == "INTERPOLATED");
        CHECK(std::stod(CPLGetXMLValue(shader, "minimumValue", "0")) == Approx(lo).margin(1e-6));
        CHECK(std::stod(CPLGetXMLValue(shader, "maximumValue", "0")) == Approx(hi).margin(1e-6));
        std::vector<std::pair<double, std::string>> items;
        for (const CPLXMLNode* c = shader->psChild; c; c = c->psNext)
            if (c->eType == CXT_Element && std::string(c->pszValue) == "item")
                items.push_back({std::stod(CPLGetXMLValue(c, "value", "nan")), CPLGetXMLValue(c, "color", "")});
        const auto stops = colour_scale_stops(lo, hi);
        REQUIRE(items.size() == stops.size());
        for (std::size_t k = 0; k < stops.size(); ++k) {
            char hex[8];
            std::snprintf(hex, sizeof hex, "#%02x%02x%02x", stops[k].rgb[0], stops[k].rgb[1], stops[k].rgb[2]);
            CHECK(items[k].first == Approx(stops[k].value).margin(1e-6));
            CHECK(items[k].second == hex);
        }
        CPLDestroyXMLNode(root);
    }
    // coverage.png paints a cell whose value is a stop in that stop's colour: the picture and the style agree.
    umbra::geo::RasterGrid flat = g.cells_only();
    flat.add_band("path_gain_db", "dB");
    std::fill(flat.bands[0].values.begin(), flat.bands[0].values.end(), -148.0f);  // stop 3 of [-160, -120]
    write_coverage_png((dir / "coverage.png").string(), flat, "stops", -160, -120);
    GDALDataset* png = static_cast<GDALDataset*>(GDALOpen((dir / "coverage.png").string().c_str(), GA_ReadOnly));
    REQUIRE(png);
    // The map is the largest block of one colour: find the stop's colour at the middle of the picture's left half.
    const auto stop3 = colour_scale_stops(-160, -120)[3].rgb;
    bool found = false;
    const int y = png->GetRasterYSize() / 2;
    for (int x = 0; x < png->GetRasterXSize() / 2 && !found; ++x) {
        std::array<unsigned char, 3> p{};
        for (int b = 0; b < 3; ++b)
            REQUIRE(png->GetRasterBand(b + 1)->RasterIO(GF_Read, x, y, 1, 1, &p[b], 1, 1, GDT_Byte, 0, 0) == CE_None);
        found = p == stop3;
    }
    CHECK(found);
    GDALClose(png);
}

TEST_CASE("coverage.kmz is a KML super-overlay in WGS84; coverage_category.png is drawn", "[scenarios][outputs][kmz]") {
    GDALAllRegister();
    const fs::path dir = scratch("kmz");
    umbra::geo::RasterGrid g = marked_grid();
    write_coverage_kmz((dir / "coverage.kmz").string(), g, bng_wkt(), -150, -110, "unit path gain");
    const std::string kmz = slurp(dir / "coverage.kmz");
    REQUIRE(kmz.size() > 4);
    CHECK(kmz.substr(0, 2) == "PK");  // a zip
    const std::string doc = "/vsizip/" + (dir / "coverage.kmz").string() + "/doc.kml";
    VSIStatBufL st;
    REQUIRE(VSIStatL(doc.c_str(), &st) == 0);
    VSILFILE* f = VSIFOpenL(doc.c_str(), "rb");
    REQUIRE(f);
    std::string kml(std::size_t(st.st_size), '\0');
    VSIFReadL(kml.data(), 1, kml.size(), f);
    VSIFCloseL(f);
    CHECK(kml.find("<kml") != std::string::npos);
    // Taunton is at about 51.0° N, 3.1° W: the overlay's box is there.
    const auto tag = [&](const std::string& name) {
        const auto a = kml.find("<" + name + ">");
        REQUIRE(a != std::string::npos);
        return std::stod(kml.substr(a + name.size() + 2));
    };
    CHECK(tag("north") == Approx(51.06).margin(0.1));
    CHECK(tag("west") == Approx(-3.11).margin(0.1));
    CHECK_THROWS_AS(write_coverage_kmz((dir / "x.kmz").string(), g, "", -150, -110, "x"), umbra::InputError);

    write_category_png((dir / "coverage_category.png").string(), g, g.band("path_category").values,
                       path_category_names(), path_category_colours(), "categories");
    GDALDataset* png = static_cast<GDALDataset*>(GDALOpen((dir / "coverage_category.png").string().c_str(), GA_ReadOnly));
    REQUIRE(png);
    // Every category colour is on the picture.
    std::vector<unsigned char> rgb(std::size_t(png->GetRasterXSize()) * png->GetRasterYSize() * 3);
    REQUIRE(png->RasterIO(GF_Read, 0, 0, png->GetRasterXSize(), png->GetRasterYSize(), rgb.data(),
                          png->GetRasterXSize(), png->GetRasterYSize(), GDT_Byte, 3, nullptr, 3,
                          std::size_t(png->GetRasterXSize()) * 3, 1) == CE_None);
    for (const auto& c : path_category_colours()) {
        std::size_t n = 0;
        for (std::size_t i = 0; i < rgb.size(); i += 3) n += rgb[i] == c[0] && rgb[i + 1] == c[1] && rgb[i + 2] == c[2];
        CHECK(n > 100);  // a cell is enlarged to many pixels
    }
    GDALClose(png);
}

TEST_CASE("paths.geojson: 3-D LineStrings in the scene CRS that OGR reads with their properties", "[scenarios][outputs][geojson]") {
    GDALAllRegister();
    const fs::path dir = scratch("geojson");
    std::vector<PathFeature> paths(2);
    paths[0] = {0, 0, "LOS", {{321000, 130800, 100}, {321010, 130790, 61.5}}, 33.4, 0, -98.5};
    paths[1] = {0, 1, "R", {{321000, 130800, 100}, {321020, 130780, 60}, {321010, 130790, 61.5}}, 40.1, 6.7, -104.25};
    umbra::write_text_atomically((dir / "paths.geojson").string(), format_paths_geojson(paths, bng_wkt()));
    GDALDataset* ds = static_cast<GDALDataset*>(
        GDALOpenEx((dir / "paths.geojson").string().c_str(), GDAL_OF_VECTOR, nullptr, nullptr, nullptr));
    REQUIRE(ds);
    OGRLayer* layer = ds->GetLayer(0);
    REQUIRE(layer);
    REQUIRE(layer->GetSpatialRef());
    OGRSpatialReference bng;
    bng.importFromEPSG(27700);
    CHECK(layer->GetSpatialRef()->IsSame(&bng));
    CHECK(layer->GetFeatureCount() == 2);
    layer->ResetReading();
    for (const PathFeature& p : paths) {
        OGRFeature* f = layer->GetNextFeature();
        REQUIRE(f);
        CHECK(std::string(f->GetFieldAsString("type")) == p.type);
        CHECK(f->GetFieldAsDouble("delay_ns") == Approx(p.delay_ns));
        CHECK(f->GetFieldAsDouble("power_db") == Approx(p.power_db));
        CHECK(f->GetFieldAsInteger("rx") == int(p.rx));
        const OGRGeometry* geom = f->GetGeometryRef();
        REQUIRE(geom);
        CHECK(wkbFlatten(geom->getGeometryType()) == wkbLineString);
        CHECK(geom->Is3D());
        const auto* line = geom->toLineString();
        REQUIRE(line->getNumPoints() == int(p.points.size()));
        for (int k = 0; k < line->getNumPoints(); ++k) {
            CHECK(line->getX(k) == Approx(p.points[std::size_t(k)].x));
            CHECK(line->getZ(k) == Approx(p.points[std::size_t(k)].z));
        }
        OGRFeature::DestroyFeature(f);
    }
    GDALClose(ds);
}

TEST_CASE("write_geotiff tiled: 256 × 256 blocks whatever the size (gnss.tif's layout), units kept", "[scenarios][outputs][geotiff]") {
    GDALAllRegister();
    const fs::path dir = scratch("tiled");
    umbra::geo::RasterGrid g;
    g.cols = 300, g.rows = 40, g.spacing_m = 5, g.origin_x = 321000, g.origin_y = 130800;
    g.add_band("availability_pct", "%").values.assign(g.cell_count(), 50.0f);
    g.add_band("mean_cn0_dbhz", "dB-Hz").values.assign(g.cell_count(), 45.0f);
    umbra::geo::GeoTiffLayout layout;
    layout.tiled = true;
    umbra::geo::write_geotiff((dir / "gnss.tif").string(), g, bng_wkt(), layout);
    GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen((dir / "gnss.tif").string().c_str(), GA_ReadOnly));
    REQUIRE(ds);
    int bx = 0, by = 0;
    ds->GetRasterBand(1)->GetBlockSize(&bx, &by);
    CHECK(bx == 256);
    CHECK(by == 256);
    CHECK(std::string(ds->GetRasterBand(1)->GetUnitType()) == "%");
    CHECK(std::string(ds->GetRasterBand(2)->GetUnitType()) == "dB-Hz");
    GDALClose(ds);
    // Untiled (the default) is striped: blocks span the whole width.
    umbra::geo::write_geotiff((dir / "striped.tif").string(), g, bng_wkt());
    ds = static_cast<GDALDataset*>(GDALOpen((dir / "striped.tif").string().c_str(), GA_ReadOnly));
    REQUIRE(ds);
    ds->GetRasterBand(1)->GetBlockSize(&bx, &by);
    CHECK(bx == 300);
    GDALClose(ds);
}

TEST_CASE("output.geojson and output.kmz: defaults, switched off, a wrong type is an error", "[scenarios][parser]") {
    const std::string head = "version = 1\n[terrain]\ndem = \"data/dem.asc\"\n";
    const std::string path = std::string(UMBRA_TEST_DATA_DIR) + "/scenarios/inline.toml";  // data/dem.asc is there
    const Scenario defaults = parse_scenario_text(head, path);
    CHECK_FALSE(defaults.output.geojson.has_value());  // as output.paths
    CHECK(defaults.output.kmz);
    const Scenario off = parse_scenario_text(head + "[output]\ngeojson = false\nkmz = false\n", path);
    CHECK(off.output.geojson == std::optional<bool>(false));
    CHECK_FALSE(off.output.kmz);
    CHECK_THROWS_AS(parse_scenario_text(head + "[output]\nkmz = \"yes\"\n", path), umbra::InputError);
}
