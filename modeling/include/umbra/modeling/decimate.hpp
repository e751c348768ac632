// Decimation of a scene mesh by merging near-coplanar faces (thesis Algorithms 6–8, mergeFaces).
#pragma once
#include <cstddef>
#include <string>
#include <vector>

#include "umbra/geo/raster.hpp"
#include "umbra/base/mesh.hpp"

namespace umbra::modeling {

struct DecimateOptions {
    /// Thesis mergeGrade in [0, 1]: a terrain face joins a cluster when the angle between its normal and the
    /// cluster's best plane is at most merge_grade × 45° (0: only faces with the same normal merge). Walls and roofs
    /// merge only within one plane (1 mm, 0.01°), so building outlines are kept exactly.
    double merge_grade = 1.0;
    /// Bound on the vertical distance between the decimated terrain and the source (faceted) terrain, metres (> 0):
    /// a surface bound, every point of the source terrain within it of the decimated terrain over it (not only the
    /// grid nodes). With a DEM, terrain clusters grow by angle alone (within tiles of 256 cells, fragments of < 32
    /// faces absorbed) and each terrain polygon is refined by greedy insertion of its own grid nodes (and source edges
    /// made constraints where both ends are in), then thinned by vertex removal, until the bound holds at the nodes
    /// inside it and along every edge (where it crosses source edges). Without a DEM, faces join a cluster only while
    /// all its vertices stay within 1/2 of the bound of the cluster's plane and no point is inserted. Either way the
    /// result is measured exactly (every vertex of the overlay of both triangulations, and every node with a DEM),
    /// and a cluster out of bound is redone without boundary simplification, then kept as its source triangles,
    /// until the bound holds everywhere. Walls and roofs are kept exact (merged only within one plane).
    double max_vertical_error_m = 0.5;
    /// false: the bound is enforced at the grid nodes only (between them the terrain may depart further; the
    /// surface error is still measured and reported). For benchmarks of what the surface bound costs.
    bool surface_bound = true;
    /// true: after the first pass the node and surface checks re-measure only around the polygons that changed and
    /// reuse the previous pass's figures elsewhere (the same result to the bit: see internal/scene_change.hpp);
    /// false: every pass measures the whole mesh again (the reference, for tests and benchmarks).
    bool incremental_checks = true;
    /// Worker threads (≥ 0; 0: every core, or the enclosing umbra::parallel_for's workers when called inside one).
    /// The result is the same whatever the count: each task writes only its own polygons / node range and results
    /// are assembled in a fixed order.
    int threads = 0;
};

struct DecimateResult {
    TriangleMesh mesh;                       ///< same origin, kinds and owners; vertices are a subset of the input's
    std::size_t triangles_before = 0;
    std::size_t polygons = 0;                ///< clusters (one polygon with holes each)
    std::size_t contours = 0;                ///< polygon rings: outer CCW about the outward normal, holes CW
    std::size_t triangles_after = 0;
    std::size_t kept_polygons = 0;           ///< clusters left as their source triangles (pinched or folding polygon)
    std::size_t raw_boundary_polygons = 0;   ///< clusters whose boundaries were not simplified (crossing or error)
    std::size_t passes = 0;                  ///< re-triangulation passes until every polygon was valid and in bound
    std::size_t steiner_points = 0;          ///< grid nodes inserted into terrain polygons by the refinement (kept ones)
    double max_vertical_error_m = 0;         ///< measured at the grid nodes (when a DEM was given), metres
    std::size_t nodes_checked = 0;
    /// The surface bound measured: the largest vertical distance from a point of the source terrain to the decimated
    /// terrain over it (exact: at every vertex of the overlay of the two triangulations), metres.
    double surface_max_vertical_error_m = 0;
    std::size_t surface_uncovered = 0;       ///< source terrain vertices with no decimated terrain over them (0)
};

/// Decimates `mesh` (thesis Algorithm 6: region growing with a least-squares/PCA best plane per cluster; Algorithm 7:
/// one polygon per cluster, rings from the cluster's boundary edges; Algorithm 8: each polygon re-triangulated by a
/// CGAL constrained Delaunay triangulation of its ring vertices). Walls and roofs: no Steiner point, so they stay
/// exactly planar. Terrain with a DEM: the polygon's triangulation is refined with grid nodes the input has a vertex
/// at (Garland–Heckbert greedy insertion restricted to the polygon, then a vertex-removal pass), so the output's
/// vertices are a subset of the input's. Clusters never mix surface kinds or buildings. The boundary between two
/// clusters is one chain of vertices simplified once (Douglas–Peucker: 3/4 of the bound in 3-D next to walls and
/// roofs; between terrain polygons one cell in plan and the bound in height, every node on a simplified edge within
/// the bound; along the mesh border and a footprint's base the plan is kept) and used by both, so the result stays
/// watertight without T-junctions. Deterministic: terrain polygons are refined in parallel, each on its own.
/// `dem`: the grid the terrain was faceted from (nullptr: the bound is not measured, only built in); nodes are
/// checked where the input mesh has terrain over them (not under buildings).
/// Throws InputError for merge_grade outside [0, 1] or max_vertical_error_m ≤ 0.
DecimateResult decimate(const TriangleMesh& mesh, const DecimateOptions& options, const geo::ElevationGrid* dem = nullptr);

/// Greedy-insertion TIN of a grid (Garland & Heckbert 1995, "Fast polygonal approximation of terrains and height
/// fields"): starting from the grid's corners, the node with the largest vertical error is inserted into a Delaunay
/// triangulation until every valid node is within `max_vertical_error_m`. Needs a grid without NoData (InputError
/// otherwise). Returns the triangles (local frame, as facet_grid with the same origin). A baseline for benchmarks.
TriangleMesh greedy_insertion_tin(const geo::ElevationGrid& grid, const Vec3& origin, double max_vertical_error_m);

}  // namespace umbra::modeling
