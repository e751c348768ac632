// GDAL set-up shared by the geo readers.
#pragma once
#include <string>

namespace umbra::geo::internal {
/// Registers GDAL/OGR drivers once (thread-safe) and silences GDAL's default stderr error printing.
void ensure_gdal_registered();
/// Text of GDAL's last error, or "unknown GDAL error".
std::string last_gdal_error();
}  // namespace umbra::geo::internal
