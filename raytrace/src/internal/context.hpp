// What every tracing stage shares: the scene, the source, derived constants, complex field vectors, and the
// multipath structures (faces, edges, candidate indices). Private to umbra_raytrace.
#pragma once
#include <array>
#include <complex>
#include <cstdint>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "internal/field_vector.hpp"
#include "internal/steep_index.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/raytrace/edges.hpp"
#include "umbra/raytrace/field.hpp"
#include "umbra/raytrace/path_geometry.hpp"
#include "umbra/raytrace/scene.hpp"
#include "umbra/raytrace/tracer.hpp"

namespace umbra::raytrace::internal {

/// Is p (on the triangle's plane) inside triangle abc, barycentric coordinates ≥ −tol? Edges are inclusive
/// (callers remove duplicates on shared edges); a degenerate triangle contains nothing.
inline bool inside_triangle(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& p, double tol) {
    const Vec3 N = cross(b - a, c - a);
    const double nn = dot(N, N);
    if (nn == 0) return false;
    const double l0 = dot(cross(c - b, p - b), N) / nn;
    const double l1 = dot(cross(a - c, p - c), N) / nn;
    const double l2 = dot(cross(b - a, p - a), N) / nn;
    return l0 >= -tol && l1 >= -tol && l2 >= -tol;
}


struct ChainIndex;   // multipath.cpp
struct EdgeIndex;
struct PairIndex;
struct FaceGrids;
struct TransmissionSetup;   // transmission.hpp
struct ScatteringPatches;   // scattering_paths.cpp
struct DoubleDiffractionIndex;   // diffraction_series.cpp

struct Context {
    const RayScene& scene;
    Source source;
    TraceOptions options;
    bool plane = true;
    Vec3 u;              // plane wave: unit direction to the source
    Vec3 k_i;            // plane wave: propagation direction (−u)
    double lambda = 0, k = 0;
    const SteepIndex* steep = nullptr;   // first-order walls
    // LOS polarization match |p_rx*·p_tx|², |p_⊥*·p_tx|² [dB]; plane wave: free-space gain at range_m [dB].
    double los_co_db = 0, los_cross_db = no_path_db, los_plane_fs_db = 0;

    // Multipath (built when max_reflection_order ≥ 2 or diffraction).
    PlanarFaces faces;
    std::vector<std::uint32_t> eligible;      // faces taking part in multi-bounce / R-D / D-R
    std::vector<Edge> edges;
    std::vector<std::vector<std::uint32_t>> chains;   // candidate face sequences (order ≥ 2)
    bool exhaustive = true;                   // small scene: every chain / (edge, face) pair for every receiver
    std::shared_ptr<ChainIndex> chain_index;
    std::shared_ptr<EdgeIndex> edge_index;
    std::shared_ptr<PairIndex> pair_index;    // large scenes: R-D / D-R candidates (edge, face) per receiver cell
    std::shared_ptr<FaceGrids> face_grids;
    double terrain_top_z = 0;                 // terrain profile: highest vertex of the scene [m]
    std::shared_ptr<DoubleDiffractionIndex> double_diffraction;   // D-D candidates (options.double_diffraction)

    std::optional<FieldStage> field;          // the field stage of this source
    // Transmission (transmission.hpp): null when off (max_transmissions = 0 or no material with a thickness).
    std::shared_ptr<const TransmissionSetup> transmission;
    std::shared_ptr<const ScatteringPatches> scattering;   // lit patches and their index (options.scattering)

    explicit Context(const RayScene& s) : scene(s) {}
};

/// Length of the direct (LOS geometry) path to rx (plane wave: relative, tracer.hpp "Conventions").
double direct_length(const Context& c, const Vec3& rx);

/// Is the segment a → b free? Both ends are offset by the surface tolerance (multipath.cpp).
bool segment_free(const Context& c, const Vec3& a, const Vec3& b);
/// Is the leg from p towards the source free (plane wave: along u)?
bool source_leg_free(const Context& c, const Vec3& p);

/// A specular reflection appended to a candidate path: what every reflecting mechanism (R, R-R…, R-D, D-R, R-T)
/// fills alike — the point on triangle `triangle` (its material), the directions and the face normal.
inline GeometryInteraction& add_reflection_interaction(PathGeometry& p, const RayScene& scene, const Vec3& point,
                                                       std::uint32_t triangle, const Vec3& k_in, const Vec3& k_out,
                                                       const Vec3& normal) {
    GeometryInteraction& r = p.add(Interaction::Kind::reflection);
    r.point = point;
    r.triangle = triangle;
    r.material = scene.material_index_of(triangle);
    r.k_in = k_in;
    r.k_out = k_out;
    r.normal = normal;
    return r;
}

/// A UTD edge interaction appended to a candidate path: what every diffraction mechanism (D, R-D, D-R, D-D) fills
/// alike — the Keller point, the edge with its faces' materials, the directions and the wedge angles (path_geometry.hpp).
/// The lengths (length_before_m, s_in_m, s_out_m) and the series terms are the caller's.
inline GeometryInteraction& add_edge_interaction(PathGeometry& p, const Context& c, std::uint32_t edge_index,
                                                 const Vec3& point, const Vec3& k_in, const Vec3& k_out, double phi,
                                                 double phi_p) {
    const Edge& e = c.edges[edge_index];
    GeometryInteraction& d = p.add(Interaction::Kind::diffraction);
    d.point = point;
    d.triangle = e.tri0;
    d.edge = edge_index;
    d.material = c.scene.material_index_of(e.tri0);
    d.material_n = c.scene.material_index_of(e.trin);
    d.k_in = k_in;
    d.k_out = k_out;
    d.edge_dir = e.e;
    d.wedge_n = e.n;
    d.phi = phi;
    d.phi_p = phi_p;
    return d;
}

/// Builds faces, edges, candidate chains and indices, on up to thread_count(c.options.threads) workers.
void build_multipath(Context& c, const std::vector<Vec3>& receivers);
/// Candidate stage, reflection chains: appends the geometries of order 2..max_reflection_order for receiver rx.
void higher_order_reflections(const Context& c, const Vec3& rx, std::vector<PathGeometry>& out);
/// Large scenes (an edge index): the edges of the receiver's cell (within max_diffraction_distance_m of it).
std::pair<const std::uint32_t*, const std::uint32_t*> edges_near(const Context& c, const Vec3& rx);
/// Candidate stage, diffraction: appends the D, R-D and D-R geometries for receiver rx. `out` holds the receiver's
/// geometries so far (LOS, first-order reflections), which decide the side of a shadow / reflection boundary.
void diffraction_paths(const Context& c, const Vec3& rx, std::vector<PathGeometry>& out);

}  // namespace umbra::raytrace::internal
