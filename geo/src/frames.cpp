// Coordinate frames: geodetic → ECEF through GeographicLib, ECEF ↔ local ENU by the rotation of the origin.
#include "umbra/geo/frames.hpp"

#include <GeographicLib/Geocentric.hpp>

#include <cmath>

#include "umbra/base/constants.hpp"

namespace umbra::geo {

Vec3 ecef_from_geodetic(const GeodeticPoint& p) {
    double x, y, z;
    GeographicLib::Geocentric::WGS84().Forward(p.lat_deg, p.lon_deg, p.height_m, x, y, z);
    return {x, y, z};
}

Vec3 enu_direction_from_az_el(double azimuth_deg, double elevation_deg) {
    const double az = azimuth_deg * pi / 180.0, el = elevation_deg * pi / 180.0;
    return {std::cos(el) * std::sin(az), std::cos(el) * std::cos(az), std::sin(el)};
}

EnuFrame::EnuFrame(const GeodeticPoint& origin) : m_origin(origin), m_origin_ecef(ecef_from_geodetic(origin)) {
    const double phi = origin.lat_deg * pi / 180.0, lam = origin.lon_deg * pi / 180.0;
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
