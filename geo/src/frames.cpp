// Coordinate frames: CRS ↔ WGS84 through PROJ (via OGR), ECEF/ENU through GeographicLib.
#include "umbra/geo/frames.hpp"

#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/Geodesic.hpp>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <cmath>
#include <memory>
#include <mutex>
#include <sstream>

#include "internal/gdal_init.hpp"
#include "umbra/base/error.hpp"
#include "umbra/geo/raster.hpp"

namespace umbra::geo {

namespace internal {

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

std::string last_gdal_error() {
    const char* msg = CPLGetLastErrorMsg();
    return (msg && *msg) ? std::string(msg) : std::string("unknown GDAL error");
}

}  // namespace internal

namespace {

struct TransformDeleter {
    void operator()(OGRCoordinateTransformation* t) const { OGRCoordinateTransformation::DestroyCT(t); }
};

std::unique_ptr<OGRCoordinateTransformation, TransformDeleter> to_wgs84(const std::string& crs_wkt) {
    internal::ensure_gdal_registered();
    OGRSpatialReference source, wgs84;
    if (source.importFromWkt(crs_wkt.c_str()) != OGRERR_NONE) throw InputError("", "CRS WKT cannot be parsed");
    wgs84.SetWellKnownGeogCS("WGS84");
    source.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    wgs84.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);  // x = lon, y = lat
    std::unique_ptr<OGRCoordinateTransformation, TransformDeleter> t(
        OGRCreateCoordinateTransformation(&source, &wgs84));
    if (!t) throw InputError("", "no transformation to WGS84 (" + internal::last_gdal_error() + ")");
    return t;
}

}  // namespace

std::string crs_name(const std::string& wkt) {
    if (wkt.empty()) return "";
    internal::ensure_gdal_registered();
    OGRSpatialReference srs;
    if (srs.importFromWkt(wkt.c_str()) != OGRERR_NONE) return "unparsable CRS";
    std::string name = srs.GetName() ? srs.GetName() : "unnamed CRS";
    const char* auth = srs.GetAuthorityName(nullptr);
    const char* code = srs.GetAuthorityCode(nullptr);
    if (auth && code) name += std::string(" (") + auth + ":" + code + ")";
    return name;
}

GeodeticPoint geodetic_from_crs(const std::string& crs_wkt, double x, double y, double height_m) {
    auto t = to_wgs84(crs_wkt);
    double lon = x, lat = y, h = height_m;
    if (!t->Transform(1, &lon, &lat, &h)) {
        std::ostringstream os;
        os.precision(12);
        os << "cannot transform (" << x << ", " << y << ") to WGS84";
        throw InputError("", os.str());
    }
    // Heights are passed through as given (no geoid model is applied here).
    return {lat, lon, height_m};
}

double grid_convergence_deg(const std::string& crs_wkt, double x, double y) {
    if (crs_wkt.empty()) return 0.0;
    // Convergence from the CRS itself: move 100 m along grid north and measure the true azimuth of that step on
    // the ellipsoid (local tangent plane), γ = azimuth_true(grid north).
    auto t = to_wgs84(crs_wkt);
    double lon0 = x, lat0 = y, lon1 = x, lat1 = y + 100.0;
    if (!t->Transform(1, &lon0, &lat0) || !t->Transform(1, &lon1, &lat1)) return 0.0;
    double azimuth_start_deg = 0, azimuth_end_deg = 0;
    GeographicLib::Geodesic::WGS84().Inverse(lat0, lon0, lat1, lon1, azimuth_start_deg, azimuth_end_deg);
    return azimuth_start_deg;
}

Vec3 ecef_from_geodetic(const GeodeticPoint& p) {
    double x, y, z;
    GeographicLib::Geocentric::WGS84().Forward(p.lat_deg, p.lon_deg, p.height_m, x, y, z);
    return {x, y, z};
}

Vec3 enu_direction_from_az_el(double azimuth_deg, double elevation_deg) {
    const double az = azimuth_deg * M_PI / 180.0, el = elevation_deg * M_PI / 180.0;
    return {std::cos(el) * std::sin(az), std::cos(el) * std::cos(az), std::sin(el)};
}

EnuFrame::EnuFrame(const GeodeticPoint& origin) : m_origin(origin), m_origin_ecef(ecef_from_geodetic(origin)) {
    const double phi = origin.lat_deg * M_PI / 180.0, lam = origin.lon_deg * M_PI / 180.0;
    const double sp = std::sin(phi), cp = std::cos(phi), sl = std::sin(lam), cl = std::cos(lam);
    // Rows are the east, north and up unit vectors expressed in ECEF.
    const double r[9] = {-sl, cl, 0, -sp * cl, -sp * sl, cp, cp * cl, cp * sl, sp};
    for (int i = 0; i < 9; ++i) m_rot[i] = r[i];
}

Vec3 EnuFrame::enu_from_ecef(const Vec3& ecef) const {
    const Vec3 d = ecef - m_origin_ecef;
    return {m_rot[0] * d.x + m_rot[1] * d.y + m_rot[2] * d.z, m_rot[3] * d.x + m_rot[4] * d.y + m_rot[5] * d.z,
            m_rot[6] * d.x + m_rot[7] * d.y + m_rot[8] * d.z};
}

Vec3 EnuFrame::ecef_from_enu(const Vec3& enu) const {
    return m_origin_ecef + Vec3{m_rot[0] * enu.x + m_rot[3] * enu.y + m_rot[6] * enu.z,
                                m_rot[1] * enu.x + m_rot[4] * enu.y + m_rot[7] * enu.z,
                                m_rot[2] * enu.x + m_rot[5] * enu.y + m_rot[8] * enu.z};
}

}  // namespace umbra::geo
