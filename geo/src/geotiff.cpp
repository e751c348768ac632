// RasterGrid and its GeoTIFF writer through GDAL's GTiff driver (raster.hpp).
#include <cpl_string.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"
#include "umbra/geo/gdal.hpp"
#include "umbra/geo/raster.hpp"

namespace umbra::geo {

RasterBand& RasterGrid::add_band(const std::string& name, const std::string& unit) {
    bands.push_back({name, unit, std::vector<float>(cell_count(), std::numeric_limits<float>::quiet_NaN())});
    return bands.back();
}

const RasterBand* RasterGrid::find_band(const std::string& name) const {
    for (const RasterBand& b : bands)
        if (b.name == name) return &b;
    return nullptr;
}

const RasterBand& RasterGrid::band(const std::string& name) const {
    const RasterBand* b = find_band(name);
    UMBRA_CHECK(b != nullptr, "raster grid has no band '" + name + "'");
    return *b;
}

std::vector<std::string> write_geotiff(const std::string& path, const RasterGrid& grid, const std::string& crs_wkt,
                                       const GeoTiffLayout& layout) {
    UMBRA_CHECK(grid.cols > 0 && grid.rows > 0, "raster grid is empty");
    UMBRA_CHECK(grid.spacing_m > 0 && std::isfinite(grid.spacing_m), "raster grid spacing must be positive");
    UMBRA_CHECK(!grid.bands.empty(), "raster grid has no band to write");
    for (const RasterBand& b : grid.bands)
        UMBRA_CHECK(b.values.size() == grid.cell_count(), "band '" + b.name + "' must hold cols*rows values");
    ensure_gdal_registered();
    const GdalErrorScope errors;

    OGRSpatialReference srs;
    if (!crs_wkt.empty()) {
        if (srs.importFromWkt(crs_wkt.c_str()) != OGRERR_NONE)
            throw InputError(path, "the CRS is not valid WKT: '" + crs_wkt.substr(0, 80) + "'");
        srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    }
    GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
    if (!driver) throw InputError(path, "GDAL has no GTiff driver");

    CPLStringList options;
    options.SetNameValue("COMPRESS", "LZW");
    if (layout.float_predictor) options.SetNameValue("PREDICTOR", "3");
    if (layout.bigtiff_if_safer) options.SetNameValue("BIGTIFF", "IF_SAFER");
    if (layout.band_interleaved) options.SetNameValue("INTERLEAVE", "BAND");
    if (layout.tiled ||
        (layout.tiled_from_cells > 0 && grid.cols >= layout.tiled_from_cells && grid.rows >= layout.tiled_from_cells)) {
        options.SetNameValue("TILED", "YES");
        options.SetNameValue("BLOCKXSIZE", "256");
        options.SetNameValue("BLOCKYSIZE", "256");
    }
    // Without it a file of three or more bands may be read as an RGB picture (TIFF 6.0 §PhotometricInterpretation).
    options.SetNameValue("PHOTOMETRIC", "MINISBLACK");
    bool categorical = false;
    for (const RasterBand& b : grid.bands) categorical |= !b.categories.empty();

    std::string written;  // the temporary's name, to remove a side-car GDAL may leave beside it
    write_file_atomically(path, [&](const std::string& temp) {
        written = temp;
        GDALDataset* ds =
            driver->Create(temp.c_str(), grid.cols, grid.rows, int(grid.bands.size()), GDT_Float32, options.List());
        if (!ds) throw InputError(path, "cannot create the GeoTIFF: " + errors.last_message());
        // Geotransform of the cell corners (GDAL's pixel-is-area convention).
        double gt[6] = {grid.origin_x, grid.spacing_m, 0.0, grid.origin_y, 0.0, -grid.spacing_m};
        ds->SetGeoTransform(gt);
        if (!crs_wkt.empty()) ds->SetSpatialRef(&srs);
        ds->SetMetadataItem("AREA_OR_POINT", "Area");
        for (const auto& [key, value] : grid.metadata) ds->SetMetadataItem(key.c_str(), value.c_str());
        std::vector<float> buffer;
        bool ok = true;
        for (std::size_t b = 0; b < grid.bands.size() && ok; ++b) {
            const RasterBand& source = grid.bands[b];
            GDALRasterBand* band = ds->GetRasterBand(int(b) + 1);
            band->SetDescription(source.name.c_str());
            if (!source.unit.empty()) band->SetUnitType(source.unit.c_str());
            band->SetColorInterpretation(b == 0 ? GCI_GrayIndex : GCI_Undefined);
            if (!source.categories.empty()) {
                CPLStringList names;
                for (const std::string& n : source.categories) names.AddString(n.c_str());
                band->SetCategoryNames(names.List());
            }
            band->SetNoDataValue(geotiff_no_data);
            buffer = source.values;
            for (float& v : buffer)
                if (!std::isfinite(v)) v = geotiff_no_data;
            ok = band->RasterIO(GF_Write, 0, 0, grid.cols, grid.rows, buffer.data(), grid.cols, grid.rows,
                                GDT_Float32, 0, 0, nullptr) == CE_None;
        }
        GDALClose(ds);
        if (!ok || errors.failed()) throw InputError(path, "cannot write the GeoTIFF: " + errors.last_message());
    });
    std::vector<std::string> files{path};
    const std::string aux = written + ".aux.xml";
    if (categorical) {
        // The PAM side-car GDAL wrote beside the temporary holds the category names: it follows the file.
        const std::string target = path + ".aux.xml";
        if (std::rename(aux.c_str(), target.c_str()) != 0)
            throw InputError(target, "cannot move GDAL's side-car with the category names into place");
        files.push_back(target);
    } else {
        std::remove(aux.c_str());
    }
    return files;
}

}  // namespace umbra::geo
