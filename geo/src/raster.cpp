// Elevation grids read through GDAL (raster.hpp); the GeoTIFF writer is in geotiff.cpp.
#include "umbra/geo/raster.hpp"

#include <gdal_priv.h>
#include <gdal_utils.h>
#include <ogr_spatialref.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include "umbra/base/error.hpp"
#include "umbra/base/memory_budget.hpp"
#include "umbra/geo/gdal.hpp"
#include "internal/input_file.hpp"

namespace umbra::geo {

std::size_t ElevationGrid::void_count() const {
    std::size_t n = 0;
    for (auto v : valid) n += v == 0;
    return n;
}

namespace {

// UTM zone of a WGS84 longitude/latitude: EPSG 326zz north, 327zz south (Norway/Svalbard exceptions ignored: any
// zone is a valid conformal frame, the standard one just keeps the scale error below 0.04 %).
int utm_epsg(double lon_deg, double lat_deg) {
    int zone = int(std::floor((lon_deg + 180.0) / 6.0)) + 1;
    zone = std::max(1, std::min(60, zone));
    return (lat_deg >= 0 ? 32600 : 32700) + zone;
}

// A geographic (lat/lon) raster warped to the UTM zone of its centre (bilinear, NoData kept as NoData, cell size
// chosen by GDAL to keep about the source resolution). Returns the in-memory dataset; `note` says what was done.
std::unique_ptr<GDALDataset> warp_to_utm(GDALDataset& src, const std::string& path, std::string& note) {
    double gt[6];
    src.GetGeoTransform(gt);
    const double cx = gt[0] + 0.5 * src.GetRasterXSize() * gt[1] + 0.5 * src.GetRasterYSize() * gt[2];
    const double cy = gt[3] + 0.5 * src.GetRasterXSize() * gt[4] + 0.5 * src.GetRasterYSize() * gt[5];
    // Centre in lon/lat whatever the geographic CRS's axis order.
    OGRSpatialReference srs(*src.GetSpatialRef()), wgs84;
    srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    wgs84.SetWellKnownGeogCS("WGS84");
    wgs84.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    double lon = cx, lat = cy;
    std::unique_ptr<OGRCoordinateTransformation> ct(OGRCreateCoordinateTransformation(&srs, &wgs84));
    if (ct) ct->Transform(1, &lon, &lat);
    if (!(lon >= -180 && lon <= 360 && lat >= -90 && lat <= 90))
        throw InputError(path, "geographic raster centre is not a valid longitude/latitude");
    if (lon > 180) lon -= 360;
    const std::string epsg = "EPSG:" + std::to_string(utm_epsg(lon, lat));
    // The warped copy is held in memory (GDAL's MEM driver, doubles): about the source's node count.
    check_memory(double(src.GetRasterXSize()) * double(src.GetRasterYSize()) * sizeof(double), path,
                 "reprojecting the geographic raster to UTM in memory");
    const GdalErrorScope errors;
    const char* argv[] = {"-t_srs", epsg.c_str(), "-r", "bilinear", "-dstnodata", "-3.4028234663852886e+38",
                          "-of", "MEM", nullptr};
    GDALWarpAppOptions* opts = GDALWarpAppOptionsNew(const_cast<char**>(argv), nullptr);
    GDALDatasetH in = GDALDataset::ToHandle(&src);
    int usage_error = 0;
    GDALDatasetH out = GDALWarp("", nullptr, 1, &in, opts, &usage_error);
    GDALWarpAppOptionsFree(opts);
    if (!out) throw InputError(path, "cannot reproject the geographic raster to " + epsg + " (" + errors.last_message() + ")");
    note = std::string("reprojected from '") + (srs.GetName() ? srs.GetName() : "?") + "' to " + epsg +
           " (UTM zone of the centre, bilinear)";
    return std::unique_ptr<GDALDataset>(GDALDataset::FromHandle(out));
}

// The grid's frame must fit what the scene can hold: the mesh is built in a local frame around the scene origin and
// traced in float (Embree), where 1e6 m still has a 6 cm resolution.
void check_grid_frame(const std::string& path, const ElevationGrid& g) {
    std::ostringstream os;
    os.precision(10);
    if (!std::isfinite(g.origin_x) || !std::isfinite(g.origin_y) || !(std::abs(g.origin_x) <= k_max_abs_origin_m) ||
        !(std::abs(g.origin_y) <= k_max_abs_origin_m)) {
        os << "grid origin (" << g.origin_x << ", " << g.origin_y << ") is not within +-" << k_max_abs_origin_m
           << " m of the CRS origin";
        throw InputError(path, os.str());
    }
    for (double cell : {g.cell_dx, g.cell_dy}) {
        if (!(cell >= k_min_cell_m && cell <= k_max_cell_m)) {
            os << "cell size " << g.cell_dx << " x " << g.cell_dy << " m is not in [" << k_min_cell_m << ", "
               << k_max_cell_m << "] m";
            throw InputError(path, os.str());
        }
    }
    const double ex = (g.cols - 1) * g.cell_dx, ey = (g.rows - 1) * g.cell_dy;
    if (!(ex <= k_max_extent_m && ey <= k_max_extent_m)) {
        os << "grid extent " << ex << " x " << ey << " m (" << g.cols << " x " << g.rows << " nodes of " << g.cell_dx
           << " x " << g.cell_dy << " m) exceeds " << k_max_extent_m
           << " m per axis, beyond what the scene's float frame holds to centimetres";
        throw InputError(path, os.str());
    }
}

}  // namespace

ElevationGrid read_elevation_grid(const std::string& path) {
    internal::check_regular_file(path, "elevation raster", internal::k_max_raster_bytes, true);
    ensure_gdal_registered();
    const GdalErrorScope errors;
    std::unique_ptr<GDALDataset> ds(GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
    if (!ds) throw InputError(path, "cannot open as an elevation raster (" + errors.last_message() + ")");
    if (ds->GetRasterCount() < 1) throw InputError(path, "raster has no band");
    ElevationGrid grid;
    grid.source = path;
    if (const OGRSpatialReference* srs = ds->GetSpatialRef())
        if (srs->IsGeographic()) ds = warp_to_utm(*ds, path, grid.reprojection);
    grid.cols = ds->GetRasterXSize();
    grid.rows = ds->GetRasterYSize();
    if (grid.cols < 2 || grid.rows < 2) {
        std::ostringstream os;
        os << "raster is " << grid.cols << "x" << grid.rows << " nodes; at least 2x2 are needed";
        throw InputError(path, os.str());
    }
    double gt[6];
    if (ds->GetGeoTransform(gt) != CE_None) {
        // No georeferencing: GDAL's default (0,1,0,0,0,1) would flip the grid; use unit cells, north up.
        gt[0] = 0; gt[1] = 1; gt[2] = 0; gt[3] = grid.rows; gt[4] = 0; gt[5] = -1;
    }
    if (gt[2] != 0.0 || gt[4] != 0.0 || gt[1] <= 0.0 || gt[5] >= 0.0) {
        std::ostringstream os;
        os << "geotransform (" << gt[0] << ", " << gt[1] << ", " << gt[2] << ", " << gt[3] << ", " << gt[4] << ", "
           << gt[5] << ") is not north-up; expected zero rotation terms, positive pixel width and negative height "
           << "(reproject it first, e.g. gdalwarp)";
        throw InputError(path, os.str());
    }
    grid.origin_x = gt[0];
    grid.origin_y = gt[3];
    grid.cell_dx = gt[1];
    grid.cell_dy = -gt[5];
    check_grid_frame(path, grid);
    if (const OGRSpatialReference* srs = ds->GetSpatialRef()) {
        if (srs->IsGeographic()) {
            throw InputError(path, std::string("CRS '") + srs->GetName() +
                                       "' is still geographic after reprojection to UTM");
        }
        char* wkt = nullptr;
        const char* options[] = {"FORMAT=WKT2_2018", nullptr};
        srs->exportToWkt(&wkt, options);
        grid.crs_wkt = wkt ? wkt : "";
        CPLFree(wkt);
    }
    GDALRasterBand* band = ds->GetRasterBand(1);
    int has_nodata = 0;
    const double nodata = band->GetNoDataValue(&has_nodata);
    const std::size_t n = std::size_t(grid.cols) * std::size_t(grid.rows);
    std::ostringstream what;
    what << "raster of " << grid.cols << " x " << grid.rows
         << " nodes (crop or resample it first, e.g. gdal_translate -srcwin / gdalwarp -tr)";
    check_memory(double(grid.cols) * double(grid.rows) * k_grid_bytes_per_node, path, what.str());
    grid.height_m.resize(n);
    grid.valid.assign(n, 1);
    if (band->RasterIO(GF_Read, 0, 0, grid.cols, grid.rows, grid.height_m.data(), grid.cols, grid.rows, GDT_Float64, 0,
                       0) != CE_None) {
        throw InputError(path, "cannot read band 1 (" + errors.last_message() + ")");
    }
    std::size_t valid = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const double h = grid.height_m[i];
        const bool is_nodata = !std::isfinite(h) || (has_nodata && (h == nodata || (std::isnan(nodata) && std::isnan(h))));
        if (is_nodata) {
            grid.valid[i] = 0;
            grid.height_m[i] = 0;
        } else if (!(std::abs(h) <= k_max_abs_height_m)) {
            std::ostringstream os;
            os << "cell (col " << i % std::size_t(grid.cols) << ", row " << i / std::size_t(grid.cols)
               << ") has height " << h << " m; heights in [-" << k_max_abs_height_m << ", " << k_max_abs_height_m
               << "] m are expected (or the band's NoData value)";
            throw InputError(path, os.str());
        } else {
            ++valid;
        }
    }
    if (valid == 0) throw InputError(path, "every node is NoData; the grid has no terrain");
    return grid;
}

}  // namespace umbra::geo
