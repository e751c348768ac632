// The scene certificate: mesh invariants, self-intersections, and the distance between the scene and its source data
// (vertical errors at the DEM nodes, the Hausdorff distance with a proven upper bound), all computed from the
// triangles, for summary.json. Lengths in metres, in the scene's local frame.
#pragma once
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "umbra/geo/raster.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/mesh_checks.hpp"

namespace umbra::modeling {

/// Vertical distance between a scene's terrain and the DEM, at the DEM nodes.
struct VerticalErrorStats {
    std::size_t nodes = 0;      ///< nodes checked (valid, with terrain over them in the reference scene)
    std::size_t uncovered = 0;  ///< of those, nodes with no terrain over them in the scene (a hole: never expected)
    double max_m = 0, rms_m = 0, mean_m = 0;
    /// A resampled DEM (ElevationGrid::source_pixels): the same errors at the input's own pixels, i.e. what the
    /// resampling (and decimation) cost against the data as downloaded. Reported; not part of ok(bound).
    struct InputPixels {
        std::size_t points = 0, uncovered = 0;
        double max_m = 0, rms_m = 0, mean_m = 0;
    };
    std::optional<InputPixels> input_pixels;
    /// With a reference: the surface bound, the largest vertical distance from a point of the reference's terrain
    /// to the scene's terrain over it, exact (measured at every vertex of the overlay of the two triangulations:
    /// reference vertices, scene vertices, crossings of their edges; the difference is linear in between).
    bool surface_checked = false;
    double surface_max_m = 0;
    std::size_t surface_uncovered = 0;  ///< reference terrain vertices with no scene terrain over them
};

/// Errors at every valid DEM node that `reference` (the undecimated scene: nullptr = `scene` itself) has terrain
/// over (nodes under buildings and in voids are skipped). Piecewise-linear surface height vs node height. A grid
/// resampled from other pixels (dem.source_pixels not empty) is also measured at those pixels (input_pixels). With a
/// reference, also the surface bound (scene terrain vs reference terrain everywhere, not
/// only at the nodes).
VerticalErrorStats vertical_error_at_nodes(const TriangleMesh& scene, const geo::ElevationGrid& dem,
                                           const TriangleMesh* reference = nullptr);

/// Hausdorff distance between two surfaces (their triangles; unreferenced vertices are not part of a surface),
/// metres, by branch and bound on the triangles of each side (Guthe, Borodin & Klein 2005). The
/// distance from a point to the other surface is exact (nearest triangle by a uniform grid search); the maximum over
/// a triangle is bounded above by convexity (the distance to one triangle of the other surface is convex, so its
/// maximum over a triangle is at a corner), by the 1-Lipschitz bound, and by projecting the other surface onto the
/// triangle's plane (the largest offset over the overlay, where the projected pieces tile the triangle), and
/// triangles are split in four until every bound is within `tolerance_m` of the largest distance evaluated. So the
/// true one-sided distance D satisfies a_to_b_m <= D <= a_to_b_upper_m <= a_to_b_m + tolerance_m (when
/// `within_tolerance`). The two sides run concurrently; the result does not depend on the number of cores.
struct HausdorffStats {
    double a_to_b_m = 0, b_to_a_m = 0;  ///< one-sided: largest distance attained (a lower bound of the sup)
    double symmetric_m = 0;             ///< max of the two
    double a_to_b_upper_m = 0, b_to_a_upper_m = 0, symmetric_upper_m = 0;  ///< proven upper bounds
    double tolerance_m = 0;
    bool within_tolerance = true;       ///< false: the work cap was hit; the upper bounds hold but are looser
    /// Root mean square distance over each surface (area-weighted corner rule on the leaves of the subdivision:
    /// an estimate, not a bound).
    double a_to_b_rms_m = 0, b_to_a_rms_m = 0;
    std::size_t samples_a = 0, samples_b = 0;  ///< points of a (of b) where the distance was evaluated
    std::size_t leaves_a = 0, leaves_b = 0;    ///< (sub)triangles whose bound was accepted
};
HausdorffStats hausdorff_distance(const TriangleMesh& a, const TriangleMesh& b, double tolerance_m = 1e-3);

/// Pairs of triangles that cross (an edge of one passes strictly through the interior of the other, more than 1e-9 m
/// from its plane and edges). Triangles sharing an edge are not tested (a fold shows in check_mesh as orientation);
/// coplanar overlaps are not detected. Spatial hash of triangle boxes: O(n) for a scene of even triangle sizes.
/// `examples`: the first few crossings, with coordinates.
std::size_t count_self_intersections(const TriangleMesh& mesh, std::vector<std::string>* examples = nullptr);

struct SceneCertificate {
    MeshReport mesh;                      ///< check_mesh: boundary loops, non-manifold, T-junctions, Euler, min angle
    bool bounded = false;                 ///< every vertex finite, at least one triangle
    bool closed = false;                  ///< no boundary edge (a terrain scene has its border: false is expected)
    std::size_t self_intersections = 0;
    double sliver_angle_deg = 1.0;        ///< triangles with a smaller angle count as slivers (reported, not fatal)
    std::size_t sliver_triangles = 0;
    std::size_t faces_under_buildings = 0;  ///< terrain triangles whose centroid is inside a footprint (must be 0)
    std::optional<VerticalErrorStats> vertical;  ///< vs the DEM (when given)
    std::optional<HausdorffStats> hausdorff;     ///< scene (a) vs source surface (b) (when given)
    /// The source's border loops and Euler characteristic (when a source is given): a decimated scene must keep
    /// both (a terrain disk with protrusions: one loop, χ = 1), or decimation opened a hole or joined two borders.
    std::optional<std::size_t> source_boundary_loops;
    std::optional<long> source_euler_characteristic;
    std::vector<std::string> problems;
    /// Manifold, consistently oriented, no T-junction, no degenerate triangle, no crossing, nothing under a building,
    /// no terrain hole over a DEM node, the source's border loops and Euler characteristic (when a source was given),
    /// and (when `max_vertical_error_m` > 0) vertical error within it, at the nodes
    /// and, where a reference was given, over the whole surface.
    bool ok(double max_vertical_error_m = 0) const;
    /// A JSON object (keys as the fields, snake_case), indented by `indent` spaces after each newline.
    std::string to_json(int indent = 2) const;
};

/// Certifies a scene. `dem`: the grid the terrain came from (vertical errors); `source`: the undecimated scene
/// (Algorithm 5 faceting through the DEM nodes + footprints extruded to their roofs: the source data as a surface)
/// for the Hausdorff distance and the set of nodes checked; nullptr skips them. `hausdorff_tolerance_m`: the gap
/// allowed between the Hausdorff distance reported and its proven upper bound, metres (> 0; values above 1 cm are
/// taken as 1 cm, so the bound is always tight). The Hausdorff distance and the crossings run concurrently with the
/// other checks; the result does not depend on the number of cores.
SceneCertificate certify_scene(const TriangleMesh& scene, const std::vector<PlacedBuilding>& buildings,
                               const geo::ElevationGrid* dem = nullptr, const TriangleMesh* source = nullptr,
                               double hausdorff_tolerance_m = 1e-3);

}  // namespace umbra::modeling
