// Plane geometry on Vec2 shared by the footprint, slice and terrain code: vector operations, orientation, areas,
// point-in-ring tests, distances and Douglas–Peucker simplification. Rings are vertex lists without the closing
// repetition; counter-clockwise rings have positive signed area.
#pragma once
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "umbra/base/vec.hpp"

namespace umbra {

using Ring = std::vector<Vec2>;
using Rings = std::vector<Ring>;

inline Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
inline Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
inline Vec2 operator*(Vec2 a, double s) { return {a.x * s, a.y * s}; }
inline double dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
/// z component of the 3-D cross product (a, 0) × (b, 0).
inline double cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }
inline double norm(Vec2 a) { return std::sqrt(dot(a, a)); }

/// Twice the signed area of triangle (a, b, c): > 0 when c lies left of a→b (counter-clockwise), 0 when collinear.
/// Plain floating point: callers that need the exact sign use an exact predicate (CGAL, modeling).
inline double orient(Vec2 a, Vec2 b, Vec2 c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }

/// Signed area of a ring (shoelace), positive for counter-clockwise.
double signed_area(const Ring& ring);

/// Even-odd (crossing number) test: true when p lies inside `ring`. The result for a point exactly on the ring is
/// either; callers that care test the boundary separately.
bool point_in_ring(const Ring& ring, Vec2 p);

/// Even-odd over all rings together (a point inside an odd number of them).
bool point_in_rings(const Rings& rings, Vec2 p);

/// A polygon with holes: inside rings[0] and outside every rings[1..]. False for no rings.
bool point_in_polygon(const Rings& rings, Vec2 p);

/// Euclidean distance from p to the closed segment a–b (to a when a = b).
double point_segment_distance(Vec2 p, Vec2 a, Vec2 b);

/// Douglas–Peucker (1973) on the span [first, last] (inclusive) of a chain, with an explicit stack: marks in `keep`
/// the interior vertices it keeps (the two ends are the caller's). `split(a, b)` returns the index in (a, b) to split
/// the span at, or 0 when the segment a–b may replace the vertices between (the classic rule: the vertex farthest
/// from the segment, when farther than the tolerance). The kept set does not depend on the order spans are visited.
template <class Split>
void douglas_peucker(std::size_t first, std::size_t last, std::vector<std::uint8_t>& keep, Split&& split) {
    std::vector<std::pair<std::size_t, std::size_t>> stack{{first, last}};
    while (!stack.empty()) {
        const auto [a, b] = stack.back();
        stack.pop_back();
        if (b <= a + 1) continue;
        const std::size_t at = split(a, b);
        if (at != 0) {
            keep[at] = 1;
            stack.push_back({a, at});
            stack.push_back({at, b});
        }
    }
}

/// Douglas–Peucker on a closed ring at `tolerance` (plan distance, ring units). Anchors: the vertex of least x (then
/// least y) and the vertex farthest from it, both on the convex hull; each anchor is dropped afterwards when the chord
/// between its kept neighbours covers it and everything between. Returns `ring` unchanged when it has at most 3
/// vertices, when tolerance ≤ 0, or when fewer than 3 vertices would remain.
Ring simplify_ring(const Ring& ring, double tolerance);

}  // namespace umbra
