// Azimuth, elevation and range of a satellite seen from a site, through the site's local ENU frame.
#pragma once
#include <cmath>

#include "umbra/base/constants.hpp"
#include "umbra/base/vec.hpp"
#include "umbra/geo/frames.hpp"

namespace umbra::geo {

struct LookAngles {
    double az_deg = 0;   ///< clockwise from geodetic north, [0, 360); 0 when the target is straight overhead/below
    double el_deg = 0;   ///< above the ellipsoid-normal horizon, [-90, 90]
    double range_m = 0;  ///< straight-line distance site → target
};

/// Look angles from the origin of `site` (an EnuFrame) to a target at `target_ecef` (WGS84 ECEF, metres; e.g. a
/// satellite from Sgp4::propagate_ecef or kepler_satellite_ecef). No refraction, no light-time correction.
/// A target at the site itself gives range 0, el 90, az 0.
inline LookAngles look_angles(const EnuFrame& site, const Vec3& target_ecef) {
    const Vec3 enu = site.enu_from_ecef(target_ecef);
    LookAngles out;
    out.range_m = norm(enu);
    const double horizontal = std::hypot(enu.x, enu.y);
    if (out.range_m == 0.0) {
        out.el_deg = 90.0;
        return out;
    }
    out.el_deg = std::atan2(enu.z, horizontal) * deg_per_rad;
    // Below ~1e-9 of the range the azimuth is numerically meaningless: report 0 for the zenith/nadir.
    if (horizontal > 1e-9 * out.range_m) {
        out.az_deg = std::atan2(enu.x, enu.y) * deg_per_rad;
        if (out.az_deg < 0.0) out.az_deg += 360.0;
        if (out.az_deg >= 360.0) out.az_deg -= 360.0;
    }
    return out;
}

/// Same, building the ENU frame of a geodetic site (WGS84, ellipsoidal height).
inline LookAngles look_angles(const GeodeticPoint& site, const Vec3& target_ecef) {
    return look_angles(EnuFrame(site), target_ecef);
}

}  // namespace umbra::geo
