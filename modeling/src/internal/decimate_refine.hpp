// Terrain polygons of the decimation refined by greedy insertion of their own grid nodes (decimate_refine.cpp).
// Private to the modeling module; CGAL stays in the .cpp.
#pragma once
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "umbra/geo/raster.hpp"
#include "umbra/base/mesh.hpp"

namespace umbra::modeling::internal {

class TerrainLocator;

/// The DEM nodes at which the source terrain has a vertex: the nodes the bound is about, and the only Steiner points
/// the refinement may insert (so the decimated vertices stay a subset of the input's).
struct TerrainNodes {
    const geo::ElevationGrid* grid = nullptr;
    Vec3 origin;                         ///< the mesh's origin (local = CRS − origin)
    std::vector<std::uint32_t> vertex;   ///< per grid node: a source terrain vertex there, or ~0u
    std::vector<double> height;          ///< per grid node: that vertex's height, NaN without one
    /// The source terrain's triangles (set by the caller): the surface bound is checked along every edge of the
    /// refined triangulation against them (raw edges crossed), besides at the nodes inside.
    const TerrainLocator* raw = nullptr;

    /// Maps every terrain vertex of `mesh` that sits on a node of `grid` (to 1e-6 m).
    TerrainNodes(const TriangleMesh& mesh, const geo::ElevationGrid& grid);

    double x(int col) const { return grid->node_x(col) - origin.x; }
    double y(int row) const { return grid->node_y(row) - origin.y; }
    /// Columns (rows) whose nodes lie in [lo, hi] (local metres), clamped to the grid; empty when c0 > c1.
    void cols_in(double lo, double hi, int& c0, int& c1) const {
        c0 = std::max(0, int(std::ceil((lo + origin.x - grid->origin_x) / grid->cell_dx - 0.5 - 1e-9)));
        c1 = std::min(grid->cols - 1, int(std::floor((hi + origin.x - grid->origin_x) / grid->cell_dx - 0.5 + 1e-9)));
    }
    void rows_in(double lo, double hi, int& r0, int& r1) const {
        // node_y decreases with the row: y in [lo, hi] ⇔ row in [(origin_y − hi)/dy − ½, (origin_y − lo)/dy − ½]
        r0 = std::max(0, int(std::ceil((grid->origin_y - (hi + origin.y)) / grid->cell_dy - 0.5 - 1e-9)));
        r1 = std::min(grid->rows - 1, int(std::floor((grid->origin_y - (lo + origin.y)) / grid->cell_dy - 0.5 + 1e-9)));
    }
};

struct RefineStats {
    std::size_t inserted = 0;  ///< Steiner points (grid nodes) inserted by greedy insertion, in all rounds
    std::size_t removed = 0;   ///< of those, removed again by the vertex-removal pass
};

/// Triangulates one terrain polygon (rings of source vertex ids: outer CCW seen from above, holes CW; the caller has
/// checked that its plain CDT tiles it) and refines it until the source terrain is within `bound_m` of it vertically
/// everywhere (a surface bound): the worst point of a triangle (the grid node of largest vertical error inside, or the
/// worst crossing of one of its edges with a source edge) is fixed by inserting a grid node (Garland & Heckbert 1995
/// greedy insertion, restricted to the polygon: the node itself, or the end of the crossed source edge of larger
/// error), or, when both ends of that source edge are vertices already, by making the source edge a constraint;
/// then a vertex-removal pass drops inserted vertices whose removal keeps their star within the bound, and a last
/// sweep checks every triangle. Triangles are source vertex ids, counter-clockwise seen from above. Returns false
/// when the bound fails on a ring edge or a node out of bound lies on one (inserting it there would split an edge
/// the neighbouring polygon shares): the caller then takes the rings unsimplified.
/// `edge_error_m` (optional, with `nodes.raw` set): per output triangle, the largest segment_vertical_error over its
/// three edges (and 0), the value surface_vertical_error computes for it, from the walks the last sweep made anyway.
bool refine_terrain_polygon(const std::vector<Vec3>& vertices, const std::vector<std::vector<std::uint32_t>>& rings,
                            const TerrainNodes& nodes, double bound_m,
                            std::vector<std::array<std::uint32_t, 3>>& triangles, RefineStats& stats,
                            std::vector<double>* edge_error_m = nullptr);

}  // namespace umbra::modeling::internal
