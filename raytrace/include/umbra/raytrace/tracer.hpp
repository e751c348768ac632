// Propagation paths: line of sight and first-order specular reflection, exact by the image method, with Fresnel
// coefficients; per receiver the coherent sum gives the path gain.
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
    /// Transmit polarization, a unit (complex) Jones vector in the plane transverse to the ray, expressed in the
    /// basis (e_theta-like "vertical", e_phi-like "horizontal") of the departing ray. Default: vertical.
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
    std::vector<Path> paths;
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
std::vector<ReceiverResult> trace(const RayScene& scene, const Source& source, const std::vector<Vec3>& receivers,
                                  const TraceOptions& options,
                                  const std::function<void(std::size_t, std::size_t)>& progress = {});

/// Free-space path gain 20·log10(λ / (4π d)) in dB (Friis, isotropic antennas).
double free_space_path_gain_db(double distance_m, double frequency_hz);

}  // namespace umbra::raytrace
