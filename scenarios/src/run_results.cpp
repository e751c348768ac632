#include "umbra/scenarios/run_results.hpp"

#include <algorithm>
#include <cmath>

#include "umbra/base/constants.hpp"

namespace umbra::scenarios {

double free_space_gain_db(const raytrace::Source& src, const Vec3& rx) {
    const double d = src.kind == raytrace::Source::Kind::plane_wave ? src.range_m : norm(rx - src.position);
    return d > 0 ? raytrace::free_space_path_gain_db(d, src.frequency_hz) : 0.0;
}

AzimuthElevation direction_az_el(const Vec3& k) {
    AzimuthElevation a;
    a.az_deg = std::atan2(k.x, k.y) * 180 / pi;
    if (a.az_deg < 0) a.az_deg += 360;
    a.el_deg = std::asin(std::clamp(k.z, -1.0, 1.0)) * 180 / pi;
    return a;
}

}  // namespace umbra::scenarios
