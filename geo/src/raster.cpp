// Elevation grids through GDAL.
#include "umbra/geo/raster.hpp"

#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <cmath>
#include <memory>
#include <sstream>

#include "umbra/geo/error.hpp"
#include "internal/gdal_init.hpp"

namespace umbra::geo {

std::size_t ElevationGrid::void_count() const {
    std::size_t n = 0;
    for (auto v : valid) n += v == 0;
    return n;
}

ElevationGrid read_elevation_grid(const std::string& path) {
    internal::ensure_gdal_registered();
    std::unique_ptr<GDALDataset> ds(GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
    if (!ds) throw InputError(path, "cannot open as an elevation raster (" + internal::last_gdal_error() + ")");
    if (ds->GetRasterCount() < 1) throw InputError(path, "raster has no band");
    ElevationGrid grid;
    grid.source = path;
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
    if (const OGRSpatialReference* srs = ds->GetSpatialRef()) {
        if (srs->IsGeographic()) {
            throw InputError(path, std::string("CRS '") + srs->GetName() +
                                       "' is geographic (degrees); a projected, metric CRS is needed "
                                       "(reproject it first, e.g. gdalwarp -t_srs EPSG:326xx)");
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
    grid.height_m.resize(n);
    grid.valid.assign(n, 1);
    if (band->RasterIO(GF_Read, 0, 0, grid.cols, grid.rows, grid.height_m.data(), grid.cols, grid.rows, GDT_Float64, 0,
                       0) != CE_None) {
        throw InputError(path, "cannot read band 1 (" + internal::last_gdal_error() + ")");
    }
    std::size_t valid = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const double h = grid.height_m[i];
        const bool is_nodata = !std::isfinite(h) || (has_nodata && (h == nodata || (std::isnan(nodata) && std::isnan(h))));
        if (is_nodata) {
            grid.valid[i] = 0;
            grid.height_m[i] = 0;
        } else {
            ++valid;
        }
    }
    if (valid == 0) throw InputError(path, "every node is NoData; the grid has no terrain");
    return grid;
}

}  // namespace umbra::geo
