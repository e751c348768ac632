// Output writers, read back with the libraries that consumers use: GDAL for coverage.tif / coverage.png, tinygltf for
// scene.glb; and the atomic-write contract (no temp files left behind, errors name the path).
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

// The test links umbra::scenarios only; GDAL's headers live in /usr/include/gdal on Debian.
#if __has_include(<gdal_priv.h>)
#include <gdal_priv.h>
#include <ogr_spatialref.h>
#else
#include <gdal/gdal_priv.h>
#include <gdal/ogr_spatialref.h>
#endif
#include <tiny_gltf.h>

#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"
#include "umbra/scenarios/outputs.hpp"

namespace fs = std::filesystem;
using namespace umbra::scenarios;
using umbra::SurfaceKind;
using umbra::TriangleMesh;

namespace {

/// A fresh, empty folder under the build tree for one test's outputs.
fs::path scratch(const std::string& name) {
    const fs::path dir = fs::path(UMBRA_BINARY_DIR) / "test_outputs" / name;
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

/// Names in `dir` (to check that no temporary files are left).
std::vector<std::string> listing(const fs::path& dir) {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

std::string epsg_wkt(int code) {
    OGRSpatialReference srs;
    REQUIRE(srs.importFromEPSG(code) == OGRERR_NONE);
    char* wkt = nullptr;
    srs.exportToWkt(&wkt);
    std::string s = wkt;
    CPLFree(wkt);
    return s;
}

/// A 5 × 3 grid with a NaN cell, in British National Grid coordinates: coverage.tif's first four bands.
umbra::geo::RasterGrid small_grid() {
    umbra::geo::RasterGrid g;
    g.cols = 5, g.rows = 3;
    g.origin_x = 321000, g.origin_y = 130800, g.spacing_m = 2;
    std::vector<float>& gain = g.add_band("path_gain_db", "dB").values;
    for (int i = 0; i < g.cols * g.rows; ++i) gain[i] = -150.0f + i;
    std::vector<float>& los = g.add_band("los", "").values;
    for (int i = 0; i < g.cols * g.rows; ++i) los[i] = static_cast<float>(i % 2);
    std::vector<float>& n_paths = g.add_band("n_paths", "").values;
    for (int i = 0; i < g.cols * g.rows; ++i) n_paths[i] = static_cast<float>(i % 3);
    std::vector<float>& power = g.add_band("power_dbm", "dBm").values;
    for (int i = 0; i < g.cols * g.rows; ++i) power[i] = -120.0f + 0.5f * i;
    const std::size_t hole = 1 * 5 + 2;  // row 1, col 2
    for (auto& b : g.bands) b.values[hole] = NAN;
    return g;
}

/// A terrain square (2 triangles, 4 vertices) and a box-ish building: 2 wall triangles, 1 roof triangle sharing
/// vertices with the walls.
TriangleMesh small_mesh() {
    TriangleMesh m;
    m.vertices = {{0, 0, 0}, {10, 0, 0}, {10, 10, 0}, {0, 10, 0},   // terrain
                  {2, 2, 0}, {4, 2, 0}, {4, 2, 5}, {2, 2, 5}, {3, 4, 5}};
    m.triangles = {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}, {4, 6, 7}, {7, 6, 8}};
    m.kind = {SurfaceKind::terrain, SurfaceKind::terrain, SurfaceKind::wall, SurfaceKind::wall, SurfaceKind::roof};
    m.building = {-1, -1, 0, 0, 0};
    m.origin = {321000, 130800, 0};
    return m;
}

struct GdalInit {
    GdalInit() { GDALAllRegister(); }
};

/// The RGB of one pixel of an opened PNG.
std::array<unsigned char, 3> rgb_at(GDALDataset* ds, int x, int y) {
    std::array<unsigned char, 3> p{};
    for (int b = 0; b < 3; ++b)
        CHECK(ds->GetRasterBand(b + 1)->RasterIO(GF_Read, x, y, 1, 1, &p[b], 1, 1, GDT_Byte, 0, 0) == CE_None);
    return p;
}

/// The x of the map's first column on row `y`: the pixel right of the map's grey frame (coordinate labels and
/// ticks lie left of it).
int map_left(GDALDataset* ds, int y) {
    for (int x = 0; x < ds->GetRasterXSize(); ++x)
        if (rgb_at(ds, x, y) == std::array<unsigned char, 3>{90, 90, 90}) return x + 1;
    FAIL("no map frame on row " << y);
    return -1;
}

}  // namespace

TEST_CASE("write_text_atomically writes the contents and leaves no temp files", "[scenarios][outputs]") {
    const fs::path dir = scratch("atomic");
    const std::string path = (dir / "report.json").string();
    umbra::write_text_atomically(path, "first");
    umbra::write_text_atomically(path, std::string("second\0with nul", 15));  // replaces, binary-safe
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    CHECK(ss.str() == std::string("second\0with nul", 15));
    CHECK(listing(dir) == std::vector<std::string>{"report.json"});
    CHECK((fs::status(path).permissions() & fs::perms::others_read) != fs::perms::none);
}

TEST_CASE("write_text_atomically names the path when the folder is missing", "[scenarios][outputs][errors]") {
    const fs::path dir = scratch("atomic_missing");
    const std::string path = (dir / "no_such_folder" / "x.txt").string();
    try {
        umbra::write_text_atomically(path, "x");
        FAIL("no InputError");
    } catch (const umbra::InputError& e) {
        CHECK(e.location() == path);
        CHECK(std::string(e.what()).find("cannot create a temporary file") != std::string::npos);
    }
    CHECK(listing(dir).empty());
    // The rename fails when the target is a folder: the temporary file is removed again.
    fs::create_directory(dir / "taken");
    CHECK_THROWS_WITH(umbra::write_text_atomically((dir / "taken").string(), "x"),
                      Catch::Contains("cannot rename the temporary file onto it"));
    CHECK(listing(dir) == std::vector<std::string>{"taken"});
}

TEST_CASE("coverage.tif reads back with size, georeferencing, bands, NoData and CRS", "[scenarios][outputs][geotiff]") {
    GdalInit init;
    const fs::path dir = scratch("geotiff");
    const std::string path = (dir / "coverage.tif").string();
    const umbra::geo::RasterGrid g = small_grid();
    write_coverage_geotiff(path, g, epsg_wkt(27700));
    CHECK(listing(dir) == std::vector<std::string>{"coverage.tif"});

    GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly));
    REQUIRE(ds);
    CHECK(std::string(ds->GetDriver()->GetDescription()) == "GTiff");
    CHECK(ds->GetRasterXSize() == 5);
    CHECK(ds->GetRasterYSize() == 3);
    double gt[6];
    REQUIRE(ds->GetGeoTransform(gt) == CE_None);
    CHECK(gt[0] == 321000);
    CHECK(gt[1] == 2);
    CHECK(gt[2] == 0);
    CHECK(gt[3] == 130800);
    CHECK(gt[4] == 0);
    CHECK(gt[5] == -2);
    const OGRSpatialReference* srs = ds->GetSpatialRef();
    REQUIRE(srs);
    OGRSpatialReference bng;
    bng.importFromEPSG(27700);
    CHECK(srs->IsSame(&bng));
    const char* compression = ds->GetMetadataItem("COMPRESSION", "IMAGE_STRUCTURE");
    REQUIRE(compression);
    CHECK(std::string(compression) == "LZW");

    REQUIRE(ds->GetRasterCount() == 4);
    const char* names[4] = {"path_gain_db", "los", "n_paths", "power_dbm"};
    const std::vector<float>* expected[4] = {&g.bands[0].values, &g.bands[1].values, &g.bands[2].values,
                                             &g.bands[3].values};
    for (int b = 0; b < 4; ++b) {
        GDALRasterBand* band = ds->GetRasterBand(b + 1);
        INFO("band " << b + 1);
        CHECK(band->GetRasterDataType() == GDT_Float32);
        CHECK(std::string(band->GetDescription()) == names[b]);
        int has_nodata = 0;
        CHECK(band->GetNoDataValue(&has_nodata) == -9999);
        CHECK(has_nodata);
        std::vector<float> v(15);
        REQUIRE(band->RasterIO(GF_Read, 0, 0, 5, 3, v.data(), 5, 3, GDT_Float32, 0, 0) == CE_None);
        for (int i = 0; i < 15; ++i) {
            const float e = (*expected[b])[i];
            if (std::isnan(e)) CHECK(v[i] == -9999.0f);
            else CHECK(v[i] == e);
        }
    }
    CHECK(std::string(ds->GetRasterBand(1)->GetUnitType()) == "dB");
    GDALClose(ds);
}

TEST_CASE("coverage.tif without a CRS has none", "[scenarios][outputs][geotiff]") {
    GdalInit init;
    const fs::path dir = scratch("geotiff_nocrs");
    const std::string path = (dir / "coverage.tif").string();
    write_coverage_geotiff(path, small_grid(), "");
    GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly));
    REQUIRE(ds);
    CHECK(ds->GetSpatialRef() == nullptr);
    GDALClose(ds);
    CHECK_THROWS_AS(write_coverage_geotiff(path, small_grid(), "NOT WKT"), umbra::InputError);
    CHECK(listing(dir) == std::vector<std::string>{"coverage.tif"});
}

TEST_CASE("coverage.png is an RGB picture with the map scaled to about 800 px", "[scenarios][outputs][png]") {
    GdalInit init;
    const fs::path dir = scratch("png");
    const std::string path = (dir / "coverage.png").string();
    // 200 × 100 cells → ×4 → a 800 × 400 px map.
    umbra::geo::RasterGrid g;
    std::vector<float> gain;
    g.cols = 200, g.rows = 100, g.spacing_m = 2;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            const bool hole = (c - 60) * (c - 60) + (r - 50) * (r - 50) < 15 * 15;  // a "building" with no receiver
            gain.push_back(hole ? NAN : static_cast<float>(-190 + 70.0 * c / g.cols - 10.0 * r / g.rows));
        }
    g.bands = {{"path_gain_db", "dB", gain}};
    write_coverage_png(path, g, "Test — path gain, GPS L1 1575.42 MHz, sat az 135° el 35°", -200, -120);
    CHECK(listing(dir) == std::vector<std::string>{"coverage.png"});

    GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly));
    REQUIRE(ds);
    CHECK(std::string(ds->GetDriver()->GetDescription()) == "PNG");
    CHECK(ds->GetRasterCount() == 3);
    // Map 800 px + northing labels, margins, colour bar and labels; map height 400 + title, unit line, easting labels
    // and the footer (scale bar and north arrow, note, swatches).
    CHECK(ds->GetRasterXSize() > 800);
    CHECK(ds->GetRasterXSize() < 1000);
    CHECK(ds->GetRasterYSize() > 400);
    CHECK(ds->GetRasterYSize() < 650);
    // The NoData hole is grey (R = G = B), the map elsewhere is coloured.
    const int map_y = 16 + 22 + 22 + 8;  // margin, one title line, the colour bar's unit line
    const int map_x = map_left(ds, map_y + 5);
    CHECK(map_x > 16);  // the northing labels are left of the map
    auto pixel = [&](int x, int y) { return rgb_at(ds, x, y); };
    const auto hole = pixel(map_x + 60 * 4 + 2, map_y + 50 * 4 + 2);
    CHECK(hole[0] == hole[1]);
    CHECK(hole[1] == hole[2]);
    const auto lit = pixel(map_x + 190 * 4, map_y + 10 * 4);
    CHECK(!(lit[0] == lit[1] && lit[1] == lit[2]));
    GDALClose(ds);
    // A copy for people to look at.
    fs::copy_file(path, fs::path(UMBRA_BINARY_DIR) / "test_outputs" / "example_coverage.png",
                  fs::copy_options::overwrite_existing);
}

TEST_CASE("mechanism band PNGs: coverage.png's layout, NoData grey, no-path white, a readable range", "[scenarios][outputs][png]") {
    GdalInit init;
    const fs::path dir = scratch("png_band");
    // 200 × 100 cells (×4 → 800 × 400 px): a NaN hole (no receiver), a block of −300 (no path of this kind), the
    // rest a gradient from −190 to −130 dB.
    umbra::geo::RasterGrid g;
    std::vector<float> gain;
    g.cols = 200, g.rows = 100, g.spacing_m = 2;
    std::vector<float> band;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            const bool hole = (c - 60) * (c - 60) + (r - 50) * (r - 50) < 15 * 15;
            gain.push_back(-150);
            band.push_back(hole ? NAN : c < 20 ? -300.0f : static_cast<float>(-190 + 60.0 * c / g.cols));
        }
    g.bands = {{"path_gain_db", "dB", gain}};
    // The automatic range leaves the −300 cells out: the 2nd–98th percentile of the gradient.
    const auto [lo, hi] = band_png_range({&band});
    CHECK(lo > -190);
    CHECK(lo < -180);
    CHECK(hi > -135);
    CHECK(hi < -130);
    const std::string path = (dir / "coverage_reflection_co.png").string();
    write_band_png(path, g, band, "Test — reflected paths, co-polar (RHCP) path gain [dB]", "dB", lo, hi, "no reflected path");
    write_coverage_png((dir / "coverage.png").string(), g, "Test — path gain [dB]", -200, -120);
    CHECK(listing(dir) == std::vector<std::string>{"coverage.png", "coverage_reflection_co.png"});
    GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly));
    GDALDataset* cov = static_cast<GDALDataset*>(GDALOpen((dir / "coverage.png").string().c_str(), GA_ReadOnly));
    REQUIRE(ds);
    REQUIRE(cov);
    CHECK(std::string(ds->GetDriver()->GetDescription()) == "PNG");
    CHECK(ds->GetRasterCount() == 3);
    CHECK(ds->GetRasterXSize() == cov->GetRasterXSize());   // same layout as coverage.png
    CHECK(ds->GetRasterYSize() == cov->GetRasterYSize());
    const int map_y = 16 + 22 + 22 + 8;
    const int map_x = map_left(ds, map_y + 5);
    auto pixel = [&](int x, int y) { return rgb_at(ds, x, y); };
    const auto hole = pixel(map_x + 60 * 4 + 2, map_y + 50 * 4 + 2);
    CHECK(hole == std::array<unsigned char, 3>{190, 190, 190});
    const auto none = pixel(map_x + 10 * 4, map_y + 10 * 4);
    CHECK(none == std::array<unsigned char, 3>{248, 248, 248});
    // Not one colour: along a map row the gradient gives many distinct colours, dark (low) on the left, bright on the
    // right (viridis: purple → yellow).
    std::vector<std::array<unsigned char, 3>> row;
    for (int c = 21; c < 200; c += 2) row.push_back(pixel(map_x + c * 4 + 1, map_y + 5 * 4));
    std::sort(row.begin(), row.end());
    CHECK(std::unique(row.begin(), row.end()) - row.begin() > 40);
    const auto left = pixel(map_x + 25 * 4, map_y + 5 * 4), right = pixel(map_x + 195 * 4, map_y + 5 * 4);
    CHECK(int(left[0]) + left[1] + left[2] < int(right[0]) + right[1] + right[2]);
    GDALClose(ds);
    GDALClose(cov);
    fs::copy_file(path, fs::path(UMBRA_BINARY_DIR) / "test_outputs" / "example_band.png", fs::copy_options::overwrite_existing);
}

TEST_CASE("coverage.png scales large grids down and small grids up", "[scenarios][outputs][png]") {
    GdalInit init;
    const fs::path dir = scratch("png_sizes");
    for (const auto& [cols, rows] : {std::pair<int, int>{2000, 1000}, std::pair<int, int>{3, 2}}) {
        umbra::geo::RasterGrid g;
        g.cols = cols, g.rows = rows, g.spacing_m = 1;
        std::vector<float>& gain = g.add_band("path_gain_db", "dB").values;
        std::fill(gain.begin(), gain.end(), -150.0f);
        gain[0] = NAN;
        const std::string path = (dir / ("c" + std::to_string(cols) + ".png")).string();
        write_coverage_png(path, g, "auto range", 0, 0);  // equal → automatic range
        GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly));
        REQUIRE(ds);
        INFO(cols << " x " << rows << " -> " << ds->GetRasterXSize() << " x " << ds->GetRasterYSize());
        CHECK(ds->GetRasterXSize() >= 700);
        CHECK(ds->GetRasterXSize() <= 1000);
        GDALClose(ds);
    }
    CHECK(listing(dir).size() == 2);
}

TEST_CASE("coverage.png of a 900 × 900 grid keeps one pixel per cell", "[scenarios][outputs][png]") {
    GdalInit init;
    const fs::path dir = scratch("png_900");
    umbra::geo::RasterGrid g;
    std::vector<float> gain;
    g.cols = g.rows = 900, g.spacing_m = 2, g.origin_x = 321000, g.origin_y = 130800;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            const bool building = (c / 60) % 3 == 1 && (r / 45) % 4 == 2;
            const double v = -135 - 20 * std::exp(-((c - 300.0) * (c - 300.0) + (r - 500.0) * (r - 500.0)) / 2e4) +
                             4 * std::sin(c / 25.0) * std::cos(r / 31.0) - 0.02 * r;
            gain.push_back(building ? NAN : static_cast<float>(v));
        }
    g.bands = {{"path_gain_db", "dB", gain}};
    const std::string path = (dir / "coverage.png").string();
    write_coverage_png(path, g, "Taunton — path gain, GPS L1 1575.42 MHz, sat az 135° el 35° (synthetic values)", 0, 0);
    GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly));
    REQUIRE(ds);
    CHECK(ds->GetRasterXSize() > 900);
    CHECK(ds->GetRasterXSize() < 1200);  // the map, its northing labels, the colour bar
    CHECK(ds->GetRasterYSize() > 900);
    GDALClose(ds);
}

TEST_CASE("scene.glb loads back with one primitive per surface kind", "[scenarios][outputs][glb]") {
    const fs::path dir = scratch("glb");
    const std::string path = (dir / "scene.glb").string();
    write_scene_glb(path, small_mesh());
    CHECK(listing(dir) == std::vector<std::string>{"scene.glb"});

    tinygltf::Model model;
    tinygltf::TinyGLTF loader;
    std::string err, warn;
    REQUIRE(loader.LoadBinaryFromFile(&model, &err, &warn, path));
    INFO(err << warn);
    REQUIRE(model.meshes.size() == 1);
    const auto& prims = model.meshes[0].primitives;
    REQUIRE(prims.size() == 3);
    const std::size_t vertices[3] = {4, 4, 3};  // the roof re-uses 2 wall corners but gets its own copies
    const std::size_t indices[3] = {6, 6, 3};
    const char* names[3] = {"terrain", "walls", "roofs"};
    for (int p = 0; p < 3; ++p) {
        INFO("primitive " << p);
        const auto& prim = prims[p];
        CHECK(prim.mode == TINYGLTF_MODE_TRIANGLES);
        const auto& pos = model.accessors[prim.attributes.at("POSITION")];
        CHECK(pos.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT);
        CHECK(pos.type == TINYGLTF_TYPE_VEC3);
        CHECK(pos.count == vertices[p]);
        const auto& idx = model.accessors[prim.indices];
        CHECK(idx.count == indices[p]);
        CHECK(idx.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
        REQUIRE(prim.material >= 0);
        CHECK(model.materials[prim.material].name == names[p]);
    }
    CHECK(prims[0].attributes.count("NORMAL") == 1);
    // y-up: the building's roof (local z = 5) is at glTF y = 5; local north (+y) is glTF −z.
    const auto& roof_pos = model.accessors[prims[2].attributes.at("POSITION")];
    CHECK(roof_pos.maxValues[1] == Approx(5));
    CHECK(roof_pos.minValues[1] == Approx(5));
    CHECK(roof_pos.minValues[2] == Approx(-4));
    CHECK(roof_pos.maxValues[2] == Approx(-2));
    // Terrain normals point up (+y in glTF).
    const auto& nacc = model.accessors[prims[0].attributes.at("NORMAL")];
    const auto& view = model.bufferViews[nacc.bufferView];
    const float* n = reinterpret_cast<const float*>(&model.buffers[view.buffer].data[view.byteOffset + nacc.byteOffset]);
    CHECK(n[0] == Approx(0).margin(1e-6));
    CHECK(n[1] == Approx(1));
    CHECK(n[2] == Approx(0).margin(1e-6));
    // Colours differ per kind.
    CHECK(model.materials[prims[0].material].pbrMetallicRoughness.baseColorFactor !=
          model.materials[prims[2].material].pbrMetallicRoughness.baseColorFactor);
}

TEST_CASE("scene.glb of a mesh without roofs has two primitives; an empty mesh still loads", "[scenarios][outputs][glb]") {
    const fs::path dir = scratch("glb_partial");
    TriangleMesh m = small_mesh();
    m.triangles.pop_back(), m.kind.pop_back(), m.building.pop_back();
    write_scene_glb((dir / "a.glb").string(), m);
    write_scene_glb((dir / "empty.glb").string(), TriangleMesh{});
    tinygltf::Model model;
    tinygltf::TinyGLTF loader;
    std::string err, warn;
    REQUIRE(loader.LoadBinaryFromFile(&model, &err, &warn, (dir / "a.glb").string()));
    REQUIRE(model.meshes.size() == 1);
    CHECK(model.meshes[0].primitives.size() == 2);
    tinygltf::Model empty;
    REQUIRE(loader.LoadBinaryFromFile(&empty, &err, &warn, (dir / "empty.glb").string()));
    CHECK(empty.meshes.empty());
    CHECK(listing(dir) == std::vector<std::string>{"a.glb", "empty.glb"});
}
