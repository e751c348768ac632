// GDAL set-up shared by the raster writers (coverage.tif, coverage.png).
#pragma once
#include <string>

namespace umbra::scenarios::internal {

/// GDALAllRegister(), once per process.
void ensure_gdal_registered();

/// Silences GDAL's stderr handler for its lifetime and keeps the last error, so messages go into InputError instead.
class GdalErrorScope {
public:
    GdalErrorScope();
    ~GdalErrorScope();
    GdalErrorScope(const GdalErrorScope&) = delete;
    GdalErrorScope& operator=(const GdalErrorScope&) = delete;
    std::string last_message() const;
    bool failed() const;  ///< a CE_Failure or CE_Fatal since construction
};

}  // namespace umbra::scenarios::internal
