// GDAL set-up for every module that talks to GDAL/OGR: one driver registration and one error policy. GDAL never
// prints; a failing call's message reaches the caller inside an InputError, taken from a GdalErrorScope.
#pragma once
#include <string>

namespace umbra::geo {

/// Registers GDAL's raster and OGR's vector drivers once per process (thread-safe) and silences GDAL's default
/// stderr error handler for good. Call before any GDAL use.
void ensure_gdal_registered();

/// Captures GDAL's errors on this thread for its lifetime: pushes a quiet handler and clears the last error, so that
/// last_message() and failed() describe only the GDAL calls made inside the scope.
class GdalErrorScope {
public:
    GdalErrorScope();
    ~GdalErrorScope();
    GdalErrorScope(const GdalErrorScope&) = delete;
    GdalErrorScope& operator=(const GdalErrorScope&) = delete;

    /// GDAL's last error message, or "unknown GDAL error" when it gave none.
    std::string last_message() const;
    /// True when a CE_Failure or CE_Fatal was raised inside the scope.
    bool failed() const;
};

}  // namespace umbra::geo
