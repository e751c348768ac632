// Private helpers of the slice reconstruction (plain umbra types; CGAL stays in slices/delaunay.cpp).
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "umbra/base/vec.hpp"
#include "umbra/base/mesh.hpp"
#include "umbra/modeling/slices.hpp"

namespace umbra::modeling::slices_internal {

inline double cross2(const Vec2& o, const Vec2& a, const Vec2& b) {
    return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

/// Even-odd point-in-ring test (the point is assumed off the ring).
bool inside_ring(const std::vector<Vec2>& ring, const Vec2& p);
/// Even-odd over all rings.
bool inside_rings(const Rings& rings, const Vec2& p);
/// Distance from p to the segment ab.
double segment_distance(const Vec2& p, const Vec2& a, const Vec2& b);

/// Finite cells of the 3-D Delaunay triangulation of `points` (CGAL, exact predicates, symbolic perturbation for
/// cospherical points), as index quadruples, each positively oriented (the fourth point on the positive side of the
/// plane of the first three taken counter-clockwise).
std::vector<std::array<std::uint32_t, 4>> delaunay_tetrahedra(const std::vector<Vec3>& points);

/// Sign of the orientation of (a, b, c), exactly (CGAL's filtered predicate): +1 counter-clockwise, −1, 0.
int orientation_2d(const Vec2& a, const Vec2& b, const Vec2& c);

/// Self-intersection test (CGAL Polygon_mesh_processing, exact predicates): 0 none, 1 some (`pairs` receives up to
/// a few offending triangle pairs), −1 not checked (the triangles do not form a manifold CGAL can load).
int mesh_self_intersects(const TriangleMesh& mesh, std::vector<std::array<std::size_t, 2>>& pairs);

}  // namespace umbra::modeling::slices_internal
