// Private CGAL-backed helpers of the modeling module. Plain umbra types only: CGAL stays in cdt.cpp and
// polygon_union.cpp.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "umbra/base/vec.hpp"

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

/// One roof cell of a block: a part of the block's outline at one height.
struct RoofCellRings {
    PolygonRings rings;  ///< outer CCW, holes CW; a ring may visit a vertex twice (cells meeting in a point)
    double height_m = 0;
};

/// Splits `block` (a united outline) into roof cells by its members (CGAL, exact kernel): for each distinct member
/// height h, from the tallest down, the cell is block ∩ (members of height h) minus every taller member; the lowest
/// height also takes whatever part of the block no member covers (filled slivers). Overlaps thus belong to the taller
/// member. Every cell vertex is an input vertex or an exact intersection of two input edges, rounded to double, so
/// cells that share a vertex share it bit for bit. False (with `error`) when CGAL rejects the input.
bool roof_cells(const PolygonRings& block, const std::vector<PolygonRings>& members, const std::vector<double>& heights,
                std::vector<RoofCellRings>& cells, std::string& error);

/// Area (m²) of the intersection of two polygons with holes (CGAL, exact kernel); false (with `error`) when CGAL
/// rejects the input.
bool polygon_intersection_area(const PolygonRings& a, const PolygonRings& b, double& area_m2, std::string& error);

}  // namespace umbra::modeling::internal
