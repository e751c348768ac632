// Private CGAL-backed helpers of the modeling module. Plain umbra types only: CGAL stays in cdt.cpp and
// polygon_union.cpp.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "umbra/geo/vec.hpp"

namespace umbra::modeling::internal {

struct CdtTriangle {
    std::array<std::uint32_t, 3> v;  ///< indexes into the input points, counter-clockwise
    int nesting = 0;                 ///< constrained edges crossed to reach it from the infinite face (0 = outside)
};

struct CdtResult {
    std::vector<CdtTriangle> triangles;  ///< finite triangles only
    std::size_t added_vertices = 0;      ///< vertices CGAL created (intersecting constraints): a diagnostic, never expected
    std::size_t merged_points = 0;       ///< input points that coincided with an earlier one
};

/// Constrained Delaunay triangulation (CGAL, exact predicates) of `points` with `constraints` (pairs of indexes).
/// No Steiner points are added on purpose; triangles touching a vertex CGAL had to create are left out and counted.
CdtResult constrained_delaunay(const std::vector<Vec2>& points,
                               const std::vector<std::array<std::uint32_t, 2>>& constraints);

/// A polygon with holes: rings[0] outer (CCW), rings[1..] holes (CW), no closing repetition.
using PolygonRings = std::vector<std::vector<Vec2>>;

/// Union of simple polygons with holes (CGAL Boolean set operations, exact kernel). The result is rounded to double.
/// Returns false and sets `error` when CGAL rejects the input.
bool polygon_union(const std::vector<PolygonRings>& polygons, std::vector<PolygonRings>& result, std::string& error);

}  // namespace umbra::modeling::internal
