// Closed surfaces from planar slice contours (thesis chapter 3): contour stacks, orientation and inclusion forests,
// mapping groups (Algorithms 1-2), Boissonnat-Geiger tiling per mapping group and shell joining (Algorithm 3).
//
// Units: whatever the input uses (mm for DICOM, m for terrain); every length below is in those units.
// Slices are planes z = const, stacked along +z.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "umbra/base/geometry2d.hpp"
#include "umbra/base/mesh.hpp"
#include "umbra/base/vec.hpp"
#include "umbra/modeling/mesh_checks.hpp"

namespace umbra::modeling {

/// A planar region given by closed rings, each oriented with the region on its left (solids CCW, holes CW).
using umbra::Rings;

// ---------------------------------------------------------------------------------------------------------------
// Model and readers

/// One closed planar polygon: vertices in order, no closing repetition, at least 3 distinct vertices.
struct Contour {
    std::vector<Vec2> points;
    std::string id;  ///< from the file (or "s<slice>c<contour>"); named in every error and report
};

/// All contours of one plane z = `z`.
struct Slice {
    double z = 0;
    std::vector<Contour> contours;
};

/// Slices of one object (one ROI), sorted by strictly increasing z.
struct ContourStack {
    std::string name;
    std::string source;  ///< file the stack came from (for error messages)
    std::vector<Slice> slices;
};

/// Reads every stack of a contour file. Formats (detected from the content):
///  - umbra text: `umbra-contours 1`, then `stack NAME`, `slice Z`, `contour ID N` followed by N lines `x y`;
///    `#` starts a comment; several stacks per file.
///  - umbra JSON: {"format": "umbra-contours", "version": 1, "stacks": [{"name": ..., "slices": [{"z": Z,
///    "contours": [{"id": ..., "points": [[x, y], ...]}]}]}]}.
///  - DICOM RT-structure dumps (shared/data/prostate-slices): text with `ROI <number> <name> <ncontours>`, then per
///    contour `CONTOUR <npts> <type> <z>` and npts lines `x y z`; or the equivalent JSON {"rois": [{"name",
///    "contours": [{"type", "z", "points": [[x, y, z]]}]}]}. One stack per ROI; only CLOSED_PLANAR contours.
/// Consecutive duplicate vertices and a closing repetition are dropped. Contours of equal z form one slice.
/// Throws InputError "file:line: ..." (text) or "file: roi/slice/contour ...: ..." (JSON) naming the value and the
/// expectation: unreadable file, malformed numbers, a point off its contour's plane (|z − z_contour| >
/// 1e-3 · max(1, |z_contour|)), fewer than 3 distinct vertices, a stack without a closed contour.
std::vector<ContourStack> read_contour_stacks(const std::string& path);
/// The same from the file's content; `source` names it in the errors.
std::vector<ContourStack> parse_contour_stacks(const std::string& text, const std::string& source);

/// Writes a stack in the umbra text format (round-trips through parse_contour_stacks).
std::string format_contour_stacks(const std::vector<ContourStack>& stacks);

// ---------------------------------------------------------------------------------------------------------------
// Step 1: orientation and inclusion forest (thesis §3.2.2.1)

struct ContourNode {
    int parent = -1;            ///< index of the smallest contour of the slice containing this one, −1 for a root
    std::vector<int> children;
    int depth = 0;              ///< 0 for roots; solids have even depth, holes odd
    bool solid = true;
    double signed_area = 0;     ///< after orientation: > 0 for solids (CCW about +z), < 0 for holes (CW)
};

struct SliceForest {
    std::vector<ContourNode> nodes;  ///< one per contour of the slice, same order
    std::vector<int> roots;
};

/// Orients every contour of `slice` in place (solids CCW, holes CW) and computes its inclusion forest.
/// Throws InputError naming the stack, slice (index and z) and contour ids for a self-intersecting contour, two
/// contours that cross or touch, or a contour of zero area.
SliceForest orient_and_nest(Slice& slice, const std::string& location);

// ---------------------------------------------------------------------------------------------------------------
// Steps 2-4: mapping groups between slice i (lower) and i+1 (upper)

enum class GroupKind : std::uint8_t {
    solids,       ///< solids of both slices, tiled together (includes branchings and holes merged as 1-handles)
    holes,        ///< holes of both slices (void tiled to void)
    solid_cap,    ///< solid region with nothing on the other side: a cap at mid-height (0-handle below, 2-handle above)
    hole_cap,     ///< hole under/over a solid of the other slice (Area(X∩R)/Area(X) ≥ 1 − threshold): a cap
};
const char* to_string(GroupKind kind);

/// mg_k = [G_k,i, G_k,i+1]: contour indexes into the lower and upper slice; either side may be empty.
struct MappingGroup {
    std::vector<int> lower, upper;
    GroupKind kind = GroupKind::solids;
};

struct SlabMapping {
    std::vector<MappingGroup> candidates;  ///< connected components of the 2-D overlap relation (thesis Figure 9)
    std::vector<MappingGroup> depurated;   ///< after Algorithm 1 (Figure 11)
    std::vector<MappingGroup> groups;      ///< after Algorithm 2: what is tiled
    std::size_t one_handles = 0;           ///< holes merged into their parent's group (X∩R ≤ threshold: a tunnel opens)
    std::size_t direct_holes = 0;          ///< holes merged because threshold < X∩R/X < 1 − threshold
    std::size_t discarded_hole_groups = 0; ///< hole-to-hole groups whose parents do not map (Algorithm 2)
};

/// Computes the mapping groups. Regions overlap when the 2-D intersection of their solid (or void) regions has
/// area > 1e-9 of the smaller one. `threshold` in [0, 0.5]: the tolerance of equations 5-6.
/// Preconditions: both slices went through orient_and_nest.
SlabMapping map_slices(const Slice& lower, const SliceForest& lower_forest, const Slice& upper,
                       const SliceForest& upper_forest, double threshold);

// ---------------------------------------------------------------------------------------------------------------
// Steps 5-6: tiling and shells

enum class EndCaps : std::uint8_t {
    dome,  ///< first/last slice closed by a cap bulging half a slice spacing outwards (default)
    flat,  ///< flat lids in the first/last slice plane
    open,  ///< left open (boundary loops at the first/last slice)
};

/// Shape of the caps that close a region with nothing on the other side of a slab (a contour that ends, the first
/// and last slices, a group capped instead of tiled).
enum class CapShape : std::uint8_t {
    dome,   ///< elliptic profile of the distance to the boundary (thesis): smooth contours of a smooth organ
    /// vertical wall and a flat lid at the cap height: the region holds exactly its area × the cap height, as the
    /// slab of thickness h a label slice (voxels) or an RT-structure contour stands for; for label volumes
    prism,
};

struct ReconstructOptions {
    double threshold = 0.1;         ///< Algorithm 2, in [0, 0.5]
    EndCaps end_caps = EndCaps::dome;
    CapShape caps = CapShape::dome;
    bool mapping_groups = true;     ///< false: the naive baseline, one BG tiling of whole slices per slab
    bool check_self_intersection = true;
    /// Dense contours are simplified first (Douglas-Peucker, simplify_ring) at this fraction of the smaller slice
    /// spacing next to the slice, in [0, 0.1]; 0 turns it off. A segmentation traced at sub-pixel steps (the
    /// prostate stack's rectum: 3329 vertices on a 14-corner polygon, 0.02 mm apart, between 16-vertex slices 5 mm
    /// away) otherwise gives a tiling of needles; 0.002 × 5 mm = 0.01 mm is far below any in-plane resolution. A
    /// slice whose simplified contours would cross keeps its input contours (reported).
    double simplify_fraction = 0.002;
};

struct ComponentReport {
    std::size_t vertices = 0, triangles = 0;
    long euler_characteristic = 0;
    long genus = 0;        ///< (2 − χ)/2 for a closed component; −1 when it is not closed
    bool closed = false;
};

struct ReconstructReport {
    std::size_t slices = 0, contours = 0, contour_vertices = 0;
    std::size_t added_vertices = 0;              ///< midpoints inserted so that contour edges are Delaunay edges
    std::size_t simplified_vertices = 0;         ///< input vertices dropped by the simplification
    double simplify_tolerance_max = 0;           ///< the largest simplification tolerance used (units of the input)
    std::map<std::string, std::size_t> groups;   ///< by GroupKind name
    std::size_t zero_handles = 0, one_handles = 0, two_handles = 0;
    std::size_t discarded_hole_groups = 0;
    std::size_t repaired_tetrahedra = 0;         ///< tetrahedra removed to keep the tiling manifold
    std::size_t filled_tetrahedra = 0;           ///< removable tetrahedra put back to join two wedges at an edge
    std::size_t split_vertices = 0;              ///< pinch vertices given a copy moved 1% of a slab into it
    /// mapping groups whose Delaunay tiling was not a manifold strip (named in `warnings`): both sides were capped
    /// at 0.45 of the slice spacing instead, so the region is cut in that slab
    std::size_t capped_groups = 0;
    /// of those, solids groups joined at mid-height instead of capped (prism caps: the lower outline stands up to
    /// mid-height, the upper hangs down to it, lids only where the two regions differ; see staircase_joint)
    std::size_t staircase_joints = 0;
    std::size_t covered_groups = 0;  ///< hole groups left out because the solid around their holes was capped
    /// dome caps lowered (to a quarter of their height at a time) because they met a neighbouring tiling (see reconstruct.cpp)
    std::size_t lowered_caps = 0;
    /// Where the volume is (before caps are lowered), by source: "tiled_solids", "tiled_holes" (negative: void),
    /// "solid_cap", "hole_cap", "capped_instead", "end": the volume the surface encloses there (`actual`) against
    /// the slabs its contours stand for (`expected`: ½ (A_lower + A_upper)·h for a tiling, ½ A·h for a cap), and
    /// how many tilings or caps
    struct VolumeShare {
        double expected = 0, actual = 0;
        std::size_t count = 0;
    };
    std::map<std::string, VolumeShare> volume_by_source;
    std::size_t triangles = 0, vertices = 0;
    MeshReport mesh;
    bool closed = false, manifold = false, oriented = false;
    bool self_intersection_checked = false, self_intersection_free = false;
    std::vector<ComponentReport> components;
    std::vector<std::string> warnings;
};

struct Reconstruction {
    TriangleMesh mesh;  ///< outward-oriented triangles; vertices of the input contours keep their coordinates
    ReconstructReport report;
};

/// Reconstructs the closed surface bounded by the contours of `stack` (orients its contours in place, and replaces
/// those of a slice by their simplification when it is used).
/// Throws InputError for bad contours (see orient_and_nest), a stack with < 1 slice or non-increasing z, an option
/// out of its range, or flat end caps on a single slice (no volume).
Reconstruction reconstruct_surface(ContourStack& stack, const ReconstructOptions& options = {});

// ---------------------------------------------------------------------------------------------------------------
// Utilities (used by the checks and the tests)

/// Signed area of a ring, positive for counter-clockwise, by the trapezoid rule ½ Σ (x_j + x_i)(y_i − y_j) over the
/// edges j → i. The orientation, nesting and overlap ratios of the reconstruction all use this form; it rounds
/// differently from umbra::signed_area (the shoelace form), so call it qualified where both are visible.
double signed_area(const std::vector<Vec2>& ring);
/// Douglas-Peucker simplification of a closed ring (umbra::simplify_ring): every dropped vertex lies within
/// `tolerance` of the chord that replaces it; returns the ring unchanged for tolerance <= 0 or when fewer than 3
/// vertices would remain. The result may self-intersect where the ring passes closer than `tolerance` to itself
/// (callers check).
using umbra::simplify_ring;
/// Area of A ∩ B for two regions (boundaries split at crossings, Green's theorem on the pieces inside the other).
/// Boundary pieces shared by A and B count once when they run the same way; 0 when either is empty.
double region_intersection_area(const Rings& a, const Rings& b);
/// Area of a region: the sum of the signed areas of its rings (holes, clockwise, subtract).
double region_area(const Rings& a);

/// Cuts `mesh` with the plane z = `z` and returns the section as oriented rings (region on the left, for an
/// outward-oriented closed mesh), in the mesh's local coordinates (origin not added). A vertex on the plane counts
/// as above it; chains of fewer than 3 points are dropped.
Rings slice_mesh(const TriangleMesh& mesh, double z);

/// Writes `mesh` as PLY (binary little-endian, double coordinates) or OBJ (12 significant digits), chosen by the
/// extension (.ply, .obj), with `mesh.origin` added to every vertex; atomically (umbra/base/files.hpp). Throws
/// InputError for another extension or a write failure.
void write_mesh_file(const std::string& path, const TriangleMesh& mesh);

}  // namespace umbra::modeling
