// Terrain faceting from an elevation grid (thesis Algorithm 5).
#pragma once
#include <cstdint>
#include <optional>
#include <vector>

#include "umbra/geo/raster.hpp"
#include "umbra/base/mesh.hpp"

namespace umbra::modeling {

/// The faceted terrain and what is needed to find the triangle under a point.
struct TerrainMesh {
    TriangleMesh mesh;                           ///< all triangles have kind terrain, building −1
    std::vector<std::int64_t> node_vertex;       ///< grid node index → vertex index, −1 for void nodes
    std::size_t cells = 0;                       ///< 2×2 blocks examined: (cols−1)·(rows−1)
    std::size_t full_cells = 0;                  ///< blocks with 4 valid nodes (2 triangles)
    std::size_t partial_cells = 0;               ///< blocks with exactly 3 valid nodes (1 triangle)
    std::size_t void_nodes = 0;                  ///< grid nodes without a value
    std::size_t pinch_vertices = 0;              ///< vertex copies added to repair pinches (see facet_grid)
    /// Two slots per 2×2 block (block index = row·(cols−1) + col): the triangle indexes it produced, −1 for none.
    /// Full blocks: [0] = (NW, SW, SE), [1] = (NW, SE, NE). Used for point location by join_buildings.
    std::vector<std::int64_t> cell_triangles;
};

/// Thesis Algorithm 5: every 2×2 block of grid nodes yields triangles from the nodes that have a value — two
/// triangles when all four are valid (split along the NW–SE diagonal), one when exactly three are, none otherwise —
/// so NoData nodes become voids whose rims are inner borders. Vertices are node positions minus `origin`
/// (z is the height, not shifted); only nodes used by a triangle get a vertex. Triangles are CCW seen from above.
/// Throws InputError when the grid is malformed (sizes, cell size ≤ 0) or yields no triangle.
/// A void whose rim reaches the border, or two voids touching diagonally, make Algorithm 5's surface meet itself in a
/// single vertex; that vertex is duplicated per triangle fan (`pinch_vertices` copies, appended after the node
/// vertices), so the result is a 2-manifold with boundary. Non-square cells (cell_dx ≠ cell_dy), ragged valid areas and
/// single-node holes need nothing special. Tiles of a mosaic: see geo::mosaic_grids.
TerrainMesh facet_grid(const geo::ElevationGrid& grid, const Vec3& origin);

/// Height of the faceted terrain surface at local (x, y) — the same piecewise-linear surface as facet_grid —
/// or nullopt over a void or outside the grid.
std::optional<double> terrain_height_at(const geo::ElevationGrid& grid, const Vec3& origin, double x, double y);

}  // namespace umbra::modeling
