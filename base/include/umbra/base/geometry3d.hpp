// Point–segment and point–triangle distances in 3-D, on Vec3 (any consistent length unit; results in that unit).
#pragma once
#include <algorithm>
#include <cmath>

#include "umbra/base/vec.hpp"

namespace umbra {

/// Squared Euclidean distance from p to the closed segment a–b (to a when a = b).
inline double point_segment_distance2(const Vec3& p, const Vec3& a, const Vec3& b) {
    const Vec3 ab = b - a;
    const double l2 = dot(ab, ab);
    const double s = l2 > 0 ? std::clamp(dot(p - a, ab) / l2, 0.0, 1.0) : 0.0;
    const Vec3 d = p - (a + ab * s);
    return dot(d, d);
}

/// Euclidean distance from p to the closed segment a–b (to a when a = b).
inline double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
    return std::sqrt(point_segment_distance2(p, a, b));
}

/// The point of the closed triangle abc nearest to p, by its Voronoi regions (Ericson, Real-Time Collision Detection,
/// 2005, §5.1.5). For a triangle of zero area the barycentric solve divides by zero and the result may be non-finite:
/// point_triangle_distance2 handles that case.
inline Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = dot(ab, ap), d2 = dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return a;
    const Vec3 bp = p - b;
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
    const Vec3 cp = p - c;
    const double d5 = dot(ab, cp), d6 = dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    const double denom = 1 / (va + vb + vc);
    return a + ab * (vb * denom) + ac * (vc * denom);
}

/// Squared distance from p to the closed triangle abc; a triangle of zero area counts as the union of its edges.
inline double point_triangle_distance2(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 d = p - closest_point_on_triangle(p, a, b, c);
    const double d2 = dot(d, d);
    if (std::isfinite(d2)) return d2;
    return std::min({point_segment_distance2(p, a, b), point_segment_distance2(p, b, c), point_segment_distance2(p, c, a)});
}

}  // namespace umbra
