// geo: DEMs in degrees, DEMs without CRS, tiles and GDAL virtual paths. Resampled heights are checked against an
// independent inverse projection (geo::geodetic_from_projected, GeographicLib/PROJ through crs.cpp) of every node.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <string>

#include "umbra/base/error.hpp"
#include "umbra/geo/crs.hpp"
#include "umbra/geo/raster.hpp"

using namespace umbra;
using Catch::Matchers::Contains;

namespace {

const char* k_wgs84_prj =
    "GEOGCS[\"WGS 84\",DATUM[\"WGS_1984\",SPHEROID[\"WGS 84\",6378137,298.257223563]],PRIMEM[\"Greenwich\",0],"
    "UNIT[\"degree\",0.0174532925199433]]";

std::string folder() {
    const std::string d = std::string(UMBRA_BINARY_DIR) + "/geographic_dem";
    std::filesystem::create_directories(d);
    return d;
}

// An ESRI ASCII grid of cols x rows pixels of `cell` (degrees or metres) with its lower-left corner at (x0, y0);
// height(lon, lat) at each pixel centre, NaN → NoData. With `prj`, a .prj beside it.
std::string write_grid(const std::string& name, int cols, int rows, double x0, double y0, double cell,
                       const std::function<double(double, double)>& height, const char* prj) {
    const std::string path = folder() + "/" + name + ".asc";
    std::ofstream out(path);
    out.precision(17);
    out << "ncols " << cols << "\nnrows " << rows << "\nxllcorner " << x0 << "\nyllcorner " << y0 << "\ncellsize "
        << cell << "\nNODATA_value -9999\n";
    for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < cols; ++c) {
            const double x = x0 + (c + 0.5) * cell, y = y0 + (rows - r - 0.5) * cell;
            const double h = height(x, y);
            out << (std::isnan(h) ? -9999.0 : h) << (c + 1 < cols ? " " : "\n");
        }
    }
    out.close();
    const std::string prj_path = folder() + "/" + name + ".prj";
    std::filesystem::remove(prj_path);
    if (prj) std::ofstream(prj_path) << prj;
    return path;
}

// A height linear in longitude and latitude: bilinear interpolation in the source lattice reproduces it exactly.
double plane(double lon, double lat) { return 100.0 + 2000.0 * (lon - 6.0) + 3000.0 * (lat - 49.5); }
// A height for grids in metres.
double slope_m(double x, double y) { return 10.0 + 0.01 * x + 0.02 * y; }

// The source pixel (col, row) a WGS84 point falls in, as fractional lattice coordinates of pixel centres.
struct Lattice {
    double x0, y1, cell;
    double u(double lon) const { return (lon - x0) / cell - 0.5; }
    double w(double lat) const { return (y1 - lat) / cell - 0.5; }
};

}  // namespace

TEST_CASE("geographic DEM: every node is placed by an exact inverse projection (plane in lon/lat)",
          "[geo][raster][geographic]") {
    const double cell = 0.001;  // ~72 m x 111 m at 49.5 N
    const std::string path = write_grid("plane", 40, 30, 6.0, 49.5, cell, plane, k_wgs84_prj);
    const geo::ElevationGrid g = geo::read_elevation_grid(path);
    CHECK_THAT(g.reprojection, Contains("EPSG:32632"));
    CHECK_THAT(g.reprojection, Contains("bilinear"));
    CHECK(g.source_pixels.size() == 40u * 30u);
    // Default cell: the pixel's smaller side in metres at the centre (east-west here: 0.001 deg x cos(49.515 deg)).
    const double expected_cell = 0.001 * M_PI / 180 * 6378137.0 * std::cos(49.515 * M_PI / 180);
    CHECK(g.cell_dx == Approx(expected_cell).margin(0.001));
    CHECK(g.cell_dx == g.cell_dy);
    std::size_t valid = 0;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            if (!g.is_valid(c, r)) continue;
            ++valid;
            const auto p = geo::geodetic_from_projected(g.crs_wkt, g.node_x(c), g.node_y(r), 0);
            REQUIRE(g.height_m[g.index(c, r)] == Approx(plane(p.lon_deg, p.lat_deg)).margin(1e-6));
        }
    CHECK(valid > std::size_t(0.8 * 40 * 30 * (111.0 / 72.3)));  // about the source's area at the finer cell
    // The kept pixels project exactly too.
    for (std::size_t i = 0; i < g.source_pixels.size(); i += 97) {
        const auto p = geo::geodetic_from_projected(g.crs_wkt, g.source_pixels.x[i], g.source_pixels.y[i], 0);
        CHECK(g.source_pixels.height_m[i] == Approx(plane(p.lon_deg, p.lat_deg)).margin(1e-6));
    }
}

TEST_CASE("geographic DEM: NoData is never filled, with either resampling", "[geo][raster][geographic]") {
    const double cell = 0.001;
    const Lattice lat{6.0, 49.5 + 30 * cell, cell};
    // One void pixel in the middle and a void column near the east edge.
    auto h = [&](double lon, double la) {
        const int c = int(std::floor(lat.u(lon) + 0.5)), r = int(std::floor(lat.w(la) + 0.5));
        if ((c == 20 && r == 15) || c == 35) return std::nan("");
        return plane(lon, la);
    };
    const std::string path = write_grid("voids", 40, 30, 6.0, 49.5, cell, h, k_wgs84_prj);
    auto src_valid = [&](int c, int r) { return c >= 0 && r >= 0 && c < 40 && r < 30 && !(c == 20 && r == 15) && c != 35; };
    for (const auto mode : {geo::Resampling::bilinear, geo::Resampling::nearest}) {
        geo::ElevationReadOptions o;
        o.resampling = mode;
        const geo::ElevationGrid g = geo::read_elevation_grid(path, o);
        CHECK(g.source_pixels.size() == 40u * 30u - 1 - 30);
        std::size_t checked = 0, void_nodes_near_hole = 0;
        std::set<double> pixel_heights(g.source_pixels.height_m.begin(), g.source_pixels.height_m.end());
        for (int r = 0; r < g.rows; ++r)
            for (int c = 0; c < g.cols; ++c) {
                const auto p = geo::geodetic_from_projected(g.crs_wkt, g.node_x(c), g.node_y(r), 0);
                const double u = lat.u(p.lon_deg), w = lat.w(p.lat_deg);
                const int i = int(std::floor(u)), j = int(std::floor(w));
                const bool kernel_ok = src_valid(i, j) && src_valid(i + 1, j) && src_valid(i, j + 1) && src_valid(i + 1, j + 1);
                const bool nearest_ok = src_valid(int(std::lround(u)), int(std::lround(w)));
                const bool near_hole = std::abs(u - 20) < 1 && std::abs(w - 15) < 1;
                if (mode == geo::Resampling::bilinear) {
                    // Nodes right on a kernel's edge are decided either way by rounding; skip them.
                    if (std::abs(u - std::round(u)) < 1e-6 || std::abs(w - std::round(w)) < 1e-6) continue;
                    REQUIRE(g.is_valid(c, r) == kernel_ok);
                } else {
                    if (std::abs(u - std::round(u) - 0.5) < 1e-6 || std::abs(w - std::round(w) - 0.5) < 1e-6) continue;
                    REQUIRE(g.is_valid(c, r) == nearest_ok);
                    if (g.is_valid(c, r)) REQUIRE(pixel_heights.count(g.height_m[g.index(c, r)]) == 1);
                }
                ++checked;
                void_nodes_near_hole += near_hole && !g.is_valid(c, r);
            }
        CHECK(checked > 1000);
        CHECK(void_nodes_near_hole > 0);  // the single-pixel hole stays a hole
        CHECK_THAT(g.reprojection, Contains(mode == geo::Resampling::nearest ? "nearest" : "bilinear"));
    }
}

TEST_CASE("Luxembourg 30\" DEM: resampled nodes never stand next to NoData, pixels kept", "[geo][raster][geographic]") {
    const std::string path = std::string(UMBRA_SHARED_DATA_DIR) + "/luxembourg/elev.tif";
    const geo::ElevationGrid g = geo::read_elevation_grid(path);
    CHECK(g.source_pixels.size() == 95u * 90u - 3942u);  // SOURCE.txt: 3942 NoData cells
    geo::ElevationReadOptions fine;
    fine.resample_cell_m = 100;
    const geo::ElevationGrid f = geo::read_elevation_grid(path, fine);
    CHECK(f.cell_dx == 100);
    CHECK(f.source_pixels.size() == g.source_pixels.size());
    CHECK(f.void_count() > 0);
    double lo = 1e9, hi = -1e9;
    for (std::size_t i = 0; i < f.height_m.size(); ++i)
        if (f.valid[i]) lo = std::min(lo, f.height_m[i]), hi = std::max(hi, f.height_m[i]);
    CHECK(lo >= 141);  // SOURCE.txt: values 141..547 m; bilinear never leaves the pixels' range
    CHECK(hi <= 547);
}

TEST_CASE("a DEM without CRS in degrees is refused, and terrain.crs fixes it", "[geo][raster][geographic]") {
    const std::string path = write_grid("nocrs", 20, 20, 6.0, 49.5, 0.001, plane, nullptr);
    CHECK_THROWS_WITH(geo::read_elevation_grid(path),
                      Contains("look like longitude/latitude in degrees") && Contains("terrain.crs"));
    geo::ElevationReadOptions o;
    o.assign_crs = "EPSG:4326";
    const geo::ElevationGrid g = geo::read_elevation_grid(path, o);
    CHECK_THAT(g.reprojection, Contains("EPSG:32632"));
    o.assign_crs = "local";  // the user says: these are metres
    const geo::ElevationGrid m = geo::read_elevation_grid(path, o);
    CHECK(m.crs_wkt.empty());
    CHECK(m.cell_dx == 0.001);
    o.assign_crs = "EPSG:999999";
    CHECK_THROWS_WITH(geo::read_elevation_grid(path, o), Contains("terrain.crs = \"EPSG:999999\""));
    // A DEM that has a CRS: terrain.crs may only repeat it.
    const std::string with = write_grid("withcrs", 20, 20, 6.0, 49.5, 0.001, plane, k_wgs84_prj);
    o.assign_crs = "EPSG:27700";
    CHECK_THROWS_WITH(geo::read_elevation_grid(with, o), Contains("terrain.crs gives"));
    o.assign_crs = "EPSG:4326";
    CHECK_NOTHROW(geo::read_elevation_grid(with, o));
    // A metric DEM without CRS is metres as before; resampling keys are refused there.
    const std::string metric = write_grid("metric", 20, 20, 1000.0, 2000.0, 5.0, slope_m, nullptr);
    CHECK(geo::read_elevation_grid(metric).cell_dx == 5.0);
    geo::ElevationReadOptions r;
    r.resampling = geo::Resampling::nearest;
    CHECK_THROWS_WITH(geo::read_elevation_grid(metric, r), Contains("terrain.resample applies only to a geographic"));
}

TEST_CASE("tiles: geographic tiles are merged in degrees, then resampled once", "[geo][raster][geographic]") {
    const double cell = 0.001;
    const std::string whole = write_grid("whole", 40, 30, 6.0, 49.5, cell, plane, k_wgs84_prj);
    const std::string west = write_grid("west", 20, 30, 6.0, 49.5, cell, plane, k_wgs84_prj);
    const std::string east = write_grid("east", 20, 30, 6.0 + 20 * cell, 49.5, cell, plane, k_wgs84_prj);
    const geo::ElevationGrid a = geo::read_elevation_grid(whole);
    const geo::ElevationGrid b = geo::read_elevation_tiles({west, east});
    REQUIRE(a.cols == b.cols);
    REQUIRE(a.rows == b.rows);
    CHECK(a.origin_x == b.origin_x);
    CHECK(a.valid == b.valid);
    CHECK(a.height_m == b.height_m);
    CHECK(b.source_pixels.size() == a.source_pixels.size());
    // A tile in another CRS, or off the lattice, is refused naming it.
    const std::string shifted = write_grid("shifted", 20, 30, 6.0 + 20.5 * cell, 49.5, cell, plane, k_wgs84_prj);
    CHECK_THROWS_WITH(geo::read_elevation_tiles({west, shifted}), Contains("shifted.asc") && Contains("fraction of a cell"));
    // The same tiles as a GDAL VRT (gdalbuildvrt, as users mosaic downloads): one raster, the same grid.
    const std::string vrt = folder() + "/tiles.vrt";
    std::filesystem::remove(vrt);
    REQUIRE(std::system(("gdalbuildvrt -q " + vrt + " " + west + " " + east).c_str()) == 0);
    const geo::ElevationGrid v = geo::read_elevation_grid(vrt);
    CHECK(v.valid == a.valid);
    CHECK(v.height_m == a.height_m);
}

TEST_CASE("GDAL virtual paths: a gzipped ESRI ASCII grid is read through /vsigzip/", "[geo][raster]") {
    const std::string path = write_grid("zipped", 10, 10, 1000.0, 2000.0, 5.0, slope_m, nullptr);
    const std::string gz = path + ".gz";
    std::filesystem::remove(gz);
    REQUIRE(std::system(("gzip -k -f " + path).c_str()) == 0);
    const geo::ElevationGrid z = geo::read_elevation_grid("/vsigzip/" + gz);
    const geo::ElevationGrid p = geo::read_elevation_grid(path);
    CHECK(z.height_m == p.height_m);
    CHECK_THROWS_WITH(geo::read_elevation_grid("/vsigzip/" + gz + ".missing"), Contains("cannot open"));
    const std::string zip = folder() + "/zipped.zip";
    std::filesystem::remove(zip);
    REQUIRE(std::system(("python3 -c \"import zipfile; zipfile.ZipFile('" + zip + "', 'w').write('" + path +
                         "', 'inner/dem.asc')\"").c_str()) == 0);
    CHECK(geo::read_elevation_grid("/vsizip/" + zip + "/inner/dem.asc").height_m == p.height_m);
}
