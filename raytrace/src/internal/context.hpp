// What every tracing stage shares: the scene, the source, derived constants, complex field vectors, and the
// multipath structures (faces, edges, candidate indices). Private to umbra_raytrace.
#pragma once
#include <array>
#include <complex>
#include <cstdint>
#include <memory>
#include <vector>

#include "internal/steep_index.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/raytrace/edges.hpp"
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


using Complex = std::complex<double>;

/// A complex field 3-vector.
struct Field {
    Complex x, y, z;
};
inline Field scaled(const Vec3& v, Complex s) { return {s * v.x, s * v.y, s * v.z}; }
inline Field operator+(const Field& a, const Field& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Field operator*(const Field& a, Complex s) { return {a.x * s, a.y * s, a.z * s}; }
inline Complex dot(const Field& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
using CVec = std::array<Complex, 3>;
inline Field field_of(const CVec& v) { return {v[0], v[1], v[2]}; }
/// conj(p)·E: the voltage of an antenna matched to p.
inline Complex received(const CVec& p, const Field& e) {
    return std::conj(p[0]) * e.x + std::conj(p[1]) * e.y + std::conj(p[2]) * e.z;
}

struct ChainIndex;   // multipath.cpp
struct EdgeIndex;
struct PairIndex;
struct FaceGrids;

struct Context {
    const RayScene& scene;
    Source source;
    TraceOptions options;
    bool plane = true;
    Vec3 u;              // plane wave: unit direction to the source
    Vec3 k_i;            // plane wave: propagation direction (−u)
    double lambda = 0, k = 0;
    Source::Polarization tx_pol = Source::Polarization::vertical, rx_pol = Source::Polarization::vertical;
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

    explicit Context(const RayScene& s) : scene(s) {}
};

/// Field vector E (already carrying spreading and phase) arriving along k: fills a path's co/cross amplitudes.
void finish_path_field(const Context& c, const Field& e, const Vec3& k_arrival, Path& p);
/// Amplitude λ/(4π·D)·e^{−jk(L − L_ref)} of a path of (plane wave: relative) length L.
Complex path_amplitude(const Context& c, double length_m);
double direct_length(const Context& c, const Vec3& rx);
/// E_r = Γ_TE (E·e_s) e_s + Γ_TM (E·e_p,i) e_p,r (P.2040-3 §2.2, reference vectors as in materials.hpp).
Field reflect_field(const Field& e, const Vec3& k_in, const Vec3& k_out, const Vec3& n, const FresnelCoefficients& g);

/// Builds faces, edges, candidate chains and indices, on up to thread_count(c.options.threads) workers.
void build_multipath(Context& c, const std::vector<Vec3>& receivers);
/// Adds the reflection paths of order 2..max_reflection_order for receiver rx.
void higher_order_reflections(const Context& c, const Vec3& rx, ReceiverResult& out);
/// Adds D, R-D and D-R paths for receiver rx.
void diffraction_paths(const Context& c, const Vec3& rx, ReceiverResult& out);

}  // namespace umbra::raytrace::internal
