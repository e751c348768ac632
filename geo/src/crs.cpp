// CRS names, convergence and CRS ↔ WGS84 transforms through PROJ (via OGR); geodesics by GeographicLib.
#include "umbra/geo/crs.hpp"

#include <GeographicLib/Geodesic.hpp>
#include <ogr_spatialref.h>

#include <memory>
#include <sstream>

#include "umbra/base/error.hpp"
#include "internal/ogr_transform.hpp"
#include "umbra/geo/gdal.hpp"

namespace umbra::geo {

namespace {

using internal::TransformPtr;

enum class Direction { to_wgs84, from_wgs84 };

/// The transformation between the CRS `crs_wkt` and WGS84, both in GIS axis order (x = east/lon, y = north/lat).
TransformPtr wgs84_transform(const std::string& crs_wkt, Direction direction) {
    ensure_gdal_registered();
    const GdalErrorScope errors;
    OGRSpatialReference crs, wgs84;
    if (crs.importFromWkt(crs_wkt.c_str()) != OGRERR_NONE) throw InputError("", "CRS WKT cannot be parsed");
    wgs84.SetWellKnownGeogCS("WGS84");
    crs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    wgs84.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    TransformPtr t(direction == Direction::to_wgs84 ? OGRCreateCoordinateTransformation(&crs, &wgs84)
                                                    : OGRCreateCoordinateTransformation(&wgs84, &crs));
    if (!t) {
        throw InputError("", std::string(direction == Direction::to_wgs84 ? "no transformation to WGS84 ("
                                                                          : "no transformation from WGS84 (") +
                                 errors.last_message() + ")");
    }
    return t;
}

}  // namespace

std::string crs_name(const std::string& wkt) {
    if (wkt.empty()) return "";
    ensure_gdal_registered();
    const GdalErrorScope errors;
    OGRSpatialReference srs;
    if (srs.importFromWkt(wkt.c_str()) != OGRERR_NONE) return "unparsable CRS";
    std::string name = srs.GetName() ? srs.GetName() : "unnamed CRS";
    const char* auth = srs.GetAuthorityName(nullptr);
    const char* code = srs.GetAuthorityCode(nullptr);
    if (auth && code) name += std::string(" (") + auth + ":" + code + ")";
    return name;
}

GeodeticPoint geodetic_from_projected(const std::string& crs_wkt, double x, double y, double height_m) {
    const TransformPtr t = wgs84_transform(crs_wkt, Direction::to_wgs84);
    double lon = x, lat = y, h = height_m;
    if (!t->Transform(1, &lon, &lat, &h)) {
        std::ostringstream os;
        os.precision(12);
        os << "cannot transform (" << x << ", " << y << ") to WGS84";
        throw InputError("", os.str());
    }
    return {lat, lon, height_m};
}

Vec2 projected_from_geodetic(const std::string& crs_wkt, const GeodeticPoint& p) {
    const TransformPtr t = wgs84_transform(crs_wkt, Direction::from_wgs84);
    const GdalErrorScope errors;
    double x = p.lon_deg, y = p.lat_deg;
    if (!t->Transform(1, &x, &y)) {
        std::ostringstream os;
        os.precision(10);
        os << "cannot transform (lat " << p.lat_deg << ", lon " << p.lon_deg << ") from WGS84 to the CRS ("
           << errors.last_message() << ")";
        throw InputError("", os.str());
    }
    return {x, y};
}

double grid_convergence_deg(const std::string& crs_wkt, double x, double y) {
    if (crs_wkt.empty()) return 0.0;
    // Convergence from the CRS itself: step 100 m along grid north and take the true azimuth of that step on the
    // ellipsoid (geodesic inverse problem), γ = azimuth_true(grid north).
    const TransformPtr t = wgs84_transform(crs_wkt, Direction::to_wgs84);
    double lon0 = x, lat0 = y, lon1 = x, lat1 = y + 100.0;
    if (!t->Transform(1, &lon0, &lat0) || !t->Transform(1, &lon1, &lat1)) return 0.0;
    double azimuth_start_deg = 0, azimuth_end_deg = 0;
    GeographicLib::Geodesic::WGS84().Inverse(lat0, lon0, lat1, lon1, azimuth_start_deg, azimuth_end_deg);
    return azimuth_start_deg;
}

}  // namespace umbra::geo
