// GDAL registration and error capture (gdal.hpp).
#include "umbra/geo/gdal.hpp"

#include <cpl_error.h>
#include <gdal_priv.h>

#include <mutex>

namespace umbra::geo {

namespace {
void quiet_handler(CPLErr, CPLErrorNum, const char*) {}
}  // namespace

void ensure_gdal_registered() {
    static std::once_flag once;
    std::call_once(once, [] {
        GDALAllRegister();
        CPLSetErrorHandler(quiet_handler);  // errors are reported through exceptions, not printed by GDAL
    });
}

GdalErrorScope::GdalErrorScope() {
    CPLPushErrorHandler(CPLQuietErrorHandler);
    CPLErrorReset();
}

GdalErrorScope::~GdalErrorScope() { CPLPopErrorHandler(); }

std::string GdalErrorScope::last_message() const {
    const char* msg = CPLGetLastErrorMsg();
    return (msg && *msg) ? std::string(msg) : std::string("unknown GDAL error");
}

bool GdalErrorScope::failed() const { return CPLGetLastErrorType() >= CE_Failure; }

}  // namespace umbra::geo
