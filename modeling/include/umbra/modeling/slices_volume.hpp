// Slice stacks from label volumes (NIfTI-1 reader, marching squares per slice) and the fidelity of a reconstructed
// surface against the voxels it was traced from.
//
// Frame: voxel (i, j, k) has its centre at (i·sx, j·sy, k·sz) + offset, in the units of the header (mm for
// NIfTI with xyzt_units = 2); k is the slice axis (the third array axis). The header's affine is not applied: the
// stack is traced in the voxel frame, so that every contour vertex lies on a voxel edge midpoint.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "umbra/base/mesh.hpp"
#include "umbra/base/vec.hpp"
#include "umbra/modeling/slices.hpp"

namespace umbra::modeling {

/// A 3-D array of integer labels, x fastest: label(i, j, k) = labels[i + nx·(j + ny·k)].
struct LabelVolume {
    std::array<int, 3> size{0, 0, 0};                ///< nx, ny, nz (voxels)
    std::array<double, 3> spacing{1, 1, 1};          ///< voxel size along i, j, k (header units, > 0)
    std::vector<std::int32_t> labels;
    std::string source;                              ///< file it came from (for messages)
    std::int32_t at(int i, int j, int k) const {
        return labels[static_cast<std::size_t>(i) + static_cast<std::size_t>(size[0]) *
                                                        (static_cast<std::size_t>(j) +
                                                         static_cast<std::size_t>(size[1]) * k)];
    }
};

/// Reads a NIfTI-1 single-file volume (`.nii`, or gzip-compressed `.nii.gz`; detected from the bytes), either byte
/// order, 3-D (a 4-D file with dim[4] = 1 too), of an integer datatype (uint8, int8, int16, uint16, int32, uint32)
/// or float32/float64 holding integers; scl_slope/scl_inter are not applied (labels). Spacing = |pixdim[1..3]|.
/// Throws InputError naming the file and the offending header field (bad magic, sizeof_hdr, dims, datatype,
/// vox_offset, a truncated file, a non-integer float label).
LabelVolume read_nifti_labels(const std::string& path);

/// Where the traced outline runs (trace_label_stack).
enum class LabelOutline : std::uint8_t {
    /// marching squares: vertices at the midpoints of the voxel-centre edges that cross the border; every convex
    /// corner of the voxel outline is cut by 1/8 voxel (a lone voxel becomes a diamond of half its area), so a
    /// speckled label's contours hold several % less than its voxels
    midpoints,
    /// the voxel faces themselves (the marching-squares path through the voxel corners where it turns): the contours
    /// hold exactly the voxels' area, less 1/128 voxel at each side of a saddle, where the two 4-connected regions'
    /// corners are cut 1/8 voxel back so that the contours stay apart
    voxel_faces,
};

/// Options of trace_label_stack.
struct LabelTraceOptions {
    std::vector<std::int32_t> labels;  ///< the region is the voxels whose label is one of these (non-empty)
    int slice_step = 1;                ///< trace every slice_step-th slice (k = first, first + step, ...), ≥ 1
    int first_slice = 0;               ///< k of the first traced slice, in [0, nz)
    Vec3 offset{0, 0, 0};              ///< added to every coordinate (translation tests)
    LabelOutline outline = LabelOutline::midpoints;
};

/// Traces the region of `options.labels` on slices k = first, first + step, ... by marching squares on the binary
/// mask (contour vertices at the midpoints of voxel-centre edges that cross the region's border, i.e. the staircase
/// outline of a segmentation; the volume is padded with one voxel of background, so regions touching the image
/// border close along it). Saddles keep the two region voxels apart (4-connected region). Contours are simple and
/// pairwise disjoint; ids "k<slice>c<n>"; slices without region are left out. Throws InputError for bad options.
ContourStack trace_label_stack(const LabelVolume& volume, const LabelTraceOptions& options, const std::string& name);

/// A reconstructed surface measured against the voxels (of the traced slices) it came from.
struct StackFidelity {
    double mesh_volume = 0;        ///< enclosed volume of the mesh (divergence theorem)
    double voxel_volume = 0;       ///< region voxels of the traced slices × sx·sy·(sz·slice_step)
    double volume_error = 0;       ///< (mesh − voxel) / voxel
    /// Σ over traced slices of the contours' area × sz·step: the volume the contours themselves stand for (marching
    /// squares cuts 1/8 voxel at each convex outline corner, so a speckled label's contours hold less than its voxels)
    double contour_volume = 0;
    double contour_volume_error = 0;  ///< (mesh − contour volume) / contour volume
    double area_error_median = 0;  ///< median over traced slices of |A(mesh ∩ plane) − A(contours)| / A(contours)
    double area_error_max = 0;
    std::size_t area_slices = 0;   ///< slices measured
    double voxel_diagonal = 0;     ///< √(sx² + sy² + (sz·step)²)
    double hausdorff = 0;          ///< symmetric Hausdorff distance mesh ↔ voxel boundary, in voxel diagonals
    double mean_distance = 0;      ///< mean of both one-sided mean distances, in voxel diagonals
    double mesh_to_voxels = 0, voxels_to_mesh = 0;  ///< the one-sided maxima, in voxel diagonals
    /// where the one-sided maxima are attained: the mesh sample farthest from the voxel boundary, the voxel-boundary
    /// sample farthest from the mesh (input coordinates)
    Vec3 mesh_to_voxels_at{0, 0, 0}, voxels_to_mesh_at{0, 0, 0};
};

/// Measures `mesh` (as reconstruct_surface returns it: input coordinates, origin added) against the region of
/// `options` in `volume`: `stack` is the traced input (its contours' areas). The voxel boundary is the set of voxel
/// faces between region and background, each traced voxel standing for a slab sz·step thick; distances are
/// sampled at mesh vertices and triangle centroids, and at the centres and corners of the boundary faces.
StackFidelity measure_fidelity(const TriangleMesh& mesh, const ContourStack& stack, const LabelVolume& volume,
                               const LabelTraceOptions& options);

/// Enclosed volume of a closed outward-oriented mesh, in a frame at its first vertex (origin added).
double mesh_volume(const TriangleMesh& mesh);

}  // namespace umbra::modeling
