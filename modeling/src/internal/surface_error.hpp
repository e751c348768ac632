// The vertical distance between two piecewise-linear terrain surfaces over the same plan domain, exact: the
// difference of two piecewise-linear functions is linear on every cell of their overlay (each raw triangle ∩ each
// scene triangle, a convex polygon), so its largest absolute value is attained at a vertex of the overlay: a raw
// vertex, a scene vertex, or a point where a raw edge crosses a scene edge. Private to the modeling module.
#pragma once
#include <cstdint>
#include <limits>
#include <vector>

#include "internal/locate.hpp"
#include "internal/scene_change.hpp"
#include "umbra/base/mesh.hpp"

namespace umbra::modeling::internal {

/// Where a segment is farthest (vertically) from the raw terrain.
struct SegmentError {
    double err = -1;       ///< |raw z − segment z|, metres (−1: the segment meets no raw terrain triangle)
    double t = 0;          ///< parameter along the segment (0 at A, 1 at B)
    std::uint32_t a = ~0u, b = ~0u;  ///< the raw edge crossed there (source vertex ids); ~0u at an end of the segment
};

/// Largest vertical distance between segment A–B (z linear along it) and the raw terrain under it, over the points
/// where the segment enters or leaves a raw terrain triangle (raw edges and vertices crossed, and its own ends where
/// they lie on raw terrain): exact, since between two such points both are linear. Returns early, with an error
/// above `stop_above`, once a point is beyond it. `raw`: a locator of the raw terrain triangles.
SegmentError segment_vertical_error(const TerrainLocator& raw, const Vec3& A, const Vec3& B,
                                    double stop_above = std::numeric_limits<double>::infinity());

struct SurfaceError {
    double max_m = 0;                 ///< largest vertical distance over the overlay's vertices
    std::size_t raw_vertices = 0;     ///< raw terrain vertices checked
    std::size_t scene_edges = 0;      ///< scene terrain edges walked (each triangle's three)
    std::size_t uncovered = 0;        ///< raw terrain vertices with no scene terrain over them (a hole)
    std::vector<std::uint32_t> uncovered_vertices;  ///< those vertices (raw ids), at most 1000
};

/// Vertical distance between the terrain of `scene` and the terrain of `raw` (the faceted source) at every vertex of
/// their overlay: every raw terrain vertex located in the scene, every scene terrain edge walked over the raw
/// triangles. `per_triangle` (optional): per scene triangle, the largest error found on it or its edges (0 for other
/// kinds). Deterministic whatever `threads`.
SurfaceError surface_vertical_error(const TriangleMesh& scene, const TriangleMesh& raw, int threads,
                                    std::vector<double>* per_triangle = nullptr);

/// The per-point and per-triangle results of one surface_vertical_error, for the next call on a mesh that differs
/// from this one in a few triangles (decimation passes).
struct SurfaceErrorState {
    bool valid = false;
    std::vector<std::uint32_t> verts;  ///< raw terrain vertices, ascending
    std::vector<double> verr;          ///< per raw terrain vertex: |scene z − raw z| there, −1 when uncovered
    std::vector<std::uint32_t> vtri;   ///< per raw terrain vertex: the scene triangle located over it
    std::vector<double> terr;          ///< per scene triangle: the largest error along its edges (0: not terrain)
};

/// surface_vertical_error, reusing `state` (the results on the previous mesh, when valid) where `change` (that
/// mesh to `scene`; nullptr: nothing reused) shows that nothing changed: a raw vertex away from every changed
/// triangle is over the same triangle as before (point location returns the lowest-index triangle containing the
/// point, and triangles that kept their place keep their order), and a triangle that kept its place has the same
/// edges. The result is the one surface_vertical_error gives on `scene`, to the bit; `state` is updated to it.
/// `raw_locator`: a locator of `raw`'s terrain (built here when nullptr). `known_edge_error` (optional): per scene
/// triangle, its edges' largest error where the caller has it already (NaN where not), exactly as computed here
/// (the largest segment_vertical_error over its three edges, from 0); those triangles are not walked again.
SurfaceError surface_vertical_error(const TriangleMesh& scene, const TriangleMesh& raw, int threads,
                                    SurfaceErrorState& state, const SceneChange* change,
                                    std::vector<double>* per_triangle, const TerrainLocator* raw_locator = nullptr,
                                    const std::vector<double>* known_edge_error = nullptr);

}  // namespace umbra::modeling::internal
