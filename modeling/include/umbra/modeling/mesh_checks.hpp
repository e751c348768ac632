// Invariants of a scene mesh, computed (never assumed) and reported.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "umbra/base/mesh.hpp"

namespace umbra::modeling {

struct MeshReport {
    std::size_t vertices = 0, triangles = 0, edges = 0;
    std::size_t boundary_edges = 0;          ///< edges with one triangle
    std::size_t boundary_loops = 0;          ///< connected components of the boundary edges (two loops that meet in a
                                             ///< vertex count once; that vertex is then non-manifold)
    std::size_t non_manifold_edges = 0;      ///< edges with more than two triangles
    std::size_t inconsistent_edges = 0;      ///< interior edges whose two triangles traverse it the same way
    std::size_t non_manifold_vertices = 0;   ///< vertices whose triangle fan is not one disk or half-disk
    std::size_t t_junctions = 0;             ///< vertices lying strictly inside another edge
    std::size_t degenerate_triangles = 0;    ///< zero area or repeated vertex
    std::size_t unreferenced_vertices = 0;
    long euler_characteristic = 0;           ///< V − E + F (V: referenced vertices); 1 for a disk, 2 for a sphere
    double min_angle_deg = 0;                ///< smallest triangle angle (non-degenerate triangles)
    bool ok() const {
        return non_manifold_edges == 0 && inconsistent_edges == 0 && non_manifold_vertices == 0 && t_junctions == 0 &&
               degenerate_triangles == 0;
    }
    std::vector<std::string> problems;       ///< the first few offending edges/vertices, with coordinates
    /// The T-junctions found (up to 100000): vertex, and the edge (its two vertices) it lies on.
    std::vector<std::array<std::uint32_t, 3>> t_junction_list;
};

/// Computes the report in O(n) (half-edges bucketed by their smaller vertex, union-find over triangle corners for
/// the fans, a uniform xy grid of vertices for T-junctions). `t_junction_tolerance_m` (metres, > 0): a vertex closer
/// than this to the interior of an edge it is not an end of counts as a T-junction.
MeshReport check_mesh(const TriangleMesh& mesh, double t_junction_tolerance_m = 1e-6);

}  // namespace umbra::modeling
