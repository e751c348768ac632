// Exact fast comparisons of horizontal distances: the decision std::hypot(dx, dy) > d gives, without its cost where
// the squared distance decides it (the tracer asks it once per reflection candidate).
#pragma once
#include <cmath>

#include "umbra/base/vec.hpp"

namespace umbra::raytrace::internal {

/// std::hypot(a.x − b.x, a.y − b.y) > d, bit for bit the same decision. q = dx² + dy² is within a few ulp of the
/// true square (and hypot within 1 ulp of the true distance), so where q is more than 1e-12 (relative) away from d²
/// the answer is read from q; near the boundary, or for non-finite, overflowing or underflowing values, hypot
/// decides.
inline bool horizontally_beyond(const Vec3& a, const Vec3& b, double d) {
    const double dx = a.x - b.x, dy = a.y - b.y;
    const double q = dx * dx + dy * dy, d2 = d * d;
    if (d >= 0 && q < d2 * (1 - 1e-12) && q > 1e-280) return false;
    if (q > d2 * (1 + 1e-12) && d2 > 1e-280 && q < 1e280) return true;
    return std::hypot(dx, dy) > d;
}

}  // namespace umbra::raytrace::internal
