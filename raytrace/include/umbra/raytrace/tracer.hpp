// Propagation paths: line of sight and first-order specular reflection, exact by the image method, with Fresnel
// coefficients; per receiver the coherent sum gives the path gain.
//
// Conventions
// - Time dependence e^{+jωt}; a path of length L carries the phase e^{−jkL}, k = 2π/λ.
// - Amplitude (Friis, isotropic unit-gain antennas): a LOS path of length d has amplitude (λ/4πd)·e^{−jkd}; a
//   specular reflection of unfolded length L = |image − receiver| has (λ/4πL)·e^{−jkL}·ρ, where ρ is the
//   polarimetric reflection factor below (ρ = Γ_TM or Γ_TE for the vertical / horizontal cases over flat ground).
//   path_gain_db = 10·log10|Σ amplitudes|² = 10·log10(P_r/P_t); a lone LOS path gives exactly
//   free_space_path_gain_db(d) = 20·log10(λ/(4πd)).
// - Plane wave (satellite): the spreading distance of every path is `range_m` (a reflection off a plane does not
//   change a plane wave's spreading), so a lone LOS path gives free_space_path_gain_db(range_m). Phases are
//   referenced to the plane wave at the local origin: the common factor e^{−jk·range_m} is left out and a path's
//   phase is e^{−jk(L − range_m)} with L = range_m − u·p_first + (length of the rest of the path), u the unit
//   direction to the source and p_first the first point of the path in the scene (receiver for LOS, reflection
//   point otherwise). Path::length_m is this L.
// - Polarization: the field is a complex 3-vector. The transmitter radiates a unit vector p(k) along each departing
//   ray k; the receiver is co-polarized, of the same kind, projecting the arriving field on p(k) of the arriving ray.
//   For a ray of unit propagation direction k:
//     horizontal  h(k) = z × k / |z × k|,
//     vertical    v(k) = k × h(k)  (= the unit vector in the plane of k and z, perpendicular to k, with v·z > 0),
//   and for a vertical ray (|z × k| = 0) h = +y (the limit of a ray heading east).
//   At a reflection the field is split into TE/TM w.r.t. the plane of incidence with the reference vectors of
//   ITU-R P.2040-3 §2.2 (see materials.hpp): E_r = Γ_TE (E·e_s) e_s + Γ_TM (E·e_p,i) e_p,r (eqs. 31a/31b).
//   Over flat ground e_p,i = v(k_i) and e_p,r = v(k_r), so vertical polarization reflects with Γ_TM and
//   horizontal (e_s = −h) with Γ_TE.
// - Surfaces: triangles with |n_z| ≥ 0.5 ("gentle": terrain, roofs) are found by a fixed-point search from the
//   receiver (at most one such reflection per receiver); steeper ones ("walls") through a 2-D index, each exact by
//   the image method. Reflection happens only on a triangle's front (outward, CCW) side.
//   Exactness on a faceted mesh: a receiver behind a convex fold between two facets has no specular point on either
//   (no gentle reflection: visible as thin stripes on LiDAR terrain, ~10 % of receivers on Taunton's 2 m DTM at
//   35° elevation); in front of a concave fold it has two, of which the search keeps the one it converges to.
//   Coplanar neighbours sharing an edge count once. Only first-order paths (no wall-then-ground double bounce).
#pragma once
#include <complex>
#include <cstdint>
#include <functional>
#include <vector>

#include "umbra/geo/vec.hpp"
#include "umbra/raytrace/scene.hpp"

namespace umbra::raytrace {

/// Where the wave comes from. A plane wave models a distant satellite: `direction_to_source` is the unit vector from
/// the scene towards the satellite (local frame), `range_m` the distance used for free-space spreading.
/// A point source is a terrestrial transmitter at `position` (local frame).
struct Source {
    enum class Kind { plane_wave, point } kind = Kind::plane_wave;
    Vec3 direction_to_source{0, 0, 1};
    double range_m = 20'200'000.0;
    Vec3 position;
    double frequency_hz = 1575.42e6;
    double eirp_dbm = 0;
    /// Transmit polarization, linear, w.r.t. each departing ray: "vertical" v(k) or "horizontal" h(k) (see the
    /// conventions above). The receiving antenna is of the same kind. Default: vertical.
    enum class Polarization { vertical, horizontal } polarization = Polarization::vertical;
};

enum class PathType : std::uint8_t { los = 0, reflection = 1 };

struct Path {
    PathType type = PathType::los;
    Vec3 interaction;                  ///< reflection point (unused for LOS)
    std::uint32_t triangle = 0;        ///< reflecting triangle
    double length_m = 0;               ///< total length from source to receiver (for a plane wave: relative, see below)
    double excess_delay_s = 0;         ///< relative to the direct (LOS geometry) path
    std::complex<double> amplitude;    ///< complex field relative to the free-space field of the source at 1 m ·λ/4π
};

/// Per receiver.
struct ReceiverResult {
    bool los = false;
    std::vector<Path> paths;           ///< LOS first, then the gentle-surface reflection, then walls by triangle
    double path_gain_db = -300;        ///< 10·log10(|Σ amplitudes|²) with isotropic antennas; −300 when no path
    double power_dbm = -300;           ///< eirp + path gain
};

struct TraceOptions {
    bool reflections = true;
    /// Reflection candidates farther than this from the receiver (horizontal distance) are not considered.
    double max_reflection_distance_m = 500;
    int threads = 0;                   ///< 0: all hardware threads
};

/// Traces every receiver (local frame). Deterministic whatever the thread count.
/// `progress(done, total)` is called from the calling thread now and then when given.
/// Throws InputError when the source is malformed (zero direction, range ≤ 0, frequency ≤ 0) or when a material
/// used by the mesh is not defined at the source frequency.
std::vector<ReceiverResult> trace(const RayScene& scene, const Source& source, const std::vector<Vec3>& receivers,
                                  const TraceOptions& options,
                                  const std::function<void(std::size_t, std::size_t)>& progress = {});

/// Free-space path gain 20·log10(λ / (4π d)) in dB (Friis, isotropic antennas).
double free_space_path_gain_db(double distance_m, double frequency_hz);

/// Polarization unit vectors of a ray with unit propagation direction k (see the conventions above).
Vec3 horizontal_polarization(const Vec3& k);
Vec3 vertical_polarization(const Vec3& k);

}  // namespace umbra::raytrace
