// Coordinate frames: geodetic (WGS84), ECEF, local ENU, and directions given as azimuth/elevation. Projected CRSs
// and their transforms to and from WGS84 are in crs.hpp.
#pragma once

#include "umbra/base/vec.hpp"

namespace umbra::geo {

struct GeodeticPoint {
    double lat_deg = 0, lon_deg = 0, height_m = 0;  ///< WGS84, ellipsoidal height
};

/// ECEF (WGS84, metres) of a geodetic point (GeographicLib::Geocentric).
Vec3 ecef_from_geodetic(const GeodeticPoint& p);

/// Unit vector in a local east-north-up frame pointing *towards* a direction given by azimuth (degrees clockwise from
/// north, any value) and elevation (degrees above the horizon, [-90, 90]).
Vec3 enu_direction_from_az_el(double azimuth_deg, double elevation_deg);

/// A local ENU frame anchored at a geodetic origin: the tangent plane of the WGS84 ellipsoid there (x east, y north,
/// z up along the ellipsoid normal), metres. ECEF ↔ ENU is the rotation by the origin's geodetic latitude φ and
/// longitude λ about its ECEF position (rows east = (−sin λ, cos λ, 0), north, up = the ellipsoid normal).
class EnuFrame {
public:
    explicit EnuFrame(const GeodeticPoint& origin);
    const GeodeticPoint& origin() const { return m_origin; }
    Vec3 enu_from_ecef(const Vec3& ecef) const;
    Vec3 ecef_from_enu(const Vec3& enu) const;

private:
    GeodeticPoint m_origin;
    Vec3 m_origin_ecef;
    double m_rot[9];  ///< rows: east, north, up unit vectors in ECEF
};

}  // namespace umbra::geo
