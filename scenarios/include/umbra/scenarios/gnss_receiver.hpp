// Receiver-side GNSS models: dilution of precision of a satellite geometry, the code tracking error of a delay lock
// loop under multipath, thermal noise density, nominal satellite EIRP and the carrier-to-noise density ratio.
#pragma once
#include <complex>
#include <cstdint>
#include <optional>
#include <vector>

#include "umbra/base/vec.hpp"

namespace umbra::scenarios {

/// Dilution of precision from unit vectors receiver → satellite (any right-handed local frame with z up): design
/// matrix rows (−e_x, −e_y, −e_z, 1), Q = (GᵀG)⁻¹; GDOP = √tr Q, PDOP = √(Q11+Q22+Q33), HDOP = √(Q11+Q22),
/// VDOP = √Q33, TDOP = √Q44. `valid` is false (values NaN) with fewer than 4 directions or a singular geometry.
struct Dop {
    bool valid = false;
    double gdop, pdop, hdop, vdop, tdop;
};
Dop dop_from_directions(const std::vector<Vec3>& directions);

/// DOP of a multi-system geometry with one receiver clock per system: design matrix rows (−e_x, −e_y, −e_z, then
/// 1 in the column of the satellite's clock `clock[k]` ∈ [0, n_clocks)), Q = (GᵀG)⁻¹ over the clocks that have a
/// satellite (the others are left out). GDOP = √tr Q (every clock), PDOP, HDOP, VDOP as above, TDOP = √Q of the
/// lowest clock present. With one clock this is dop_from_directions. `valid` is false with fewer than
/// 3 + (clocks present) directions or a singular geometry.
Dop dop_from_geometry(const std::vector<Vec3>& directions, const std::vector<int>& clock, int n_clocks);

/// One pseudorange of a single-point solution (linearised at the true receiver position and clocks).
struct RangeMeasurement {
    Vec3 direction;      ///< unit vector receiver → satellite, local frame (z up)
    int clock = 0;       ///< the receiver clock it carries (one per system), [0, n_clocks)
    double bias_m = 0;   ///< pseudorange minus (true range + clock) [m]: multipath, NLOS and noise
    double weight = 1;   ///< 1/σ² [1/m²], > 0
};

/// Position error of the weighted least-squares single-point solution [m], local frame (x east, y north, z up of the
/// scene), when the pseudoranges carry `bias_m`: δ = (HᵀWH)⁻¹HᵀW·b with H the rows of dop_from_geometry and
/// W = diag(weight). One Gauss–Newton step from the true position: exact for the linearised problem; the neglected
/// curvature of the ranges is below b²/ρ ≈ 1e-5 m for biases b of 100 m at GNSS ranges ρ. nullopt with fewer than
/// 3 + (clocks present) measurements or a singular HᵀWH.
std::optional<Vec3> position_error_m(const std::vector<RangeMeasurement>& measurements, int n_clocks);

/// The position rows of (HᵀWH)⁻¹HᵀW for `measurements` (their bias_m unused): `gain[r * n + k]`, r = x, y, z,
/// n = measurements.size(), so that the position error is Σ_k gain[r·n + k]·b_k (what position_error_m computes).
/// False (gain cleared) when there is no solution.
bool position_error_gain(const std::vector<RangeMeasurement>& measurements, int n_clocks, std::vector<double>& gain);

/// Pseudorange standard deviation [m] of the study's noise model: σ² = σ_el² + σ_th², with
/// σ_el = sigma_zenith_m / sin(el) (elevation-dependent residual errors: troposphere, satellite orbit and clock) and
/// σ_th = (c / chip_rate_hz)·√(B_L·d / (2·C/N0)) the thermal noise of a coherent early–late DLL with an
/// infinite-bandwidth front end (Van Dierendonck, Fenton & Ford 1992, NAVIGATION 39(3), the coherent case), B_L =
/// `dll_bandwidth_hz`, d = `spacing_chips`, C/N0 = 10^(cn0_dbhz/10) Hz. Elevation floored at 1°, σ at 1 mm.
double pseudorange_sigma_m(double el_deg, double cn0_dbhz, double sigma_zenith_m, double dll_bandwidth_hz,
                           double chip_rate_hz, double spacing_chips);

/// A standard normal deviate determined by (seed, a, b, c) alone (splitmix64 of the key, Marsaglia's polar method):
/// noise that does not depend on the order or thread in which it is drawn.
double seeded_normal(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t c);

/// The same deviate in two steps, for loops over c with (seed, a, b) fixed (a receiver's satellites in one epoch):
/// seeded_normal(seed, a, b, c) == seeded_normal_of(seeded_key(seed, a, b), c), bit for bit.
inline std::uint64_t seeded_mix(std::uint64_t z) {  // splitmix64 finaliser
    z += 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}
inline std::uint64_t seeded_key(std::uint64_t seed, std::uint64_t a, std::uint64_t b) {
    return seeded_mix(seeded_mix(seeded_mix(seed) ^ a) ^ b);
}
double seeded_normal_of(std::uint64_t key, std::uint64_t c);

/// One arriving path for the code tracking model: delay relative to the direct (LOS geometry) path [s] and
/// complex amplitude (any common scale).
struct CodePath {
    double delay_s;
    std::complex<double> amplitude;
};

/// Pseudorange error [m] of a non-coherent early-minus-late power delay lock loop (discriminator
/// |E|² − |L|², E and L at ∓spacing/2) for an ideal (infinite-bandwidth, triangular) code autocorrelation, with the
/// given paths: the stable zero crossing nearest the strongest path. Relative to the direct path's delay: a lone
/// direct path gives 0; a lone reflection gives its delay (·c). For two paths in or out of phase this equals the
/// coherent DLL's error, whose closed form is the classical multipath error envelope. NaN for no path, and where
/// the discriminator has no stable zero within 2 + spacing chips of the strongest path. `chip_rate_hz` and
/// `spacing_chips` must be positive (checked: a failed check is a bug in the caller).
double code_multipath_error_m(const std::vector<CodePath>& paths, double chip_rate_hz, double spacing_chips);

/// Noise power density N0 [dBW/Hz] = 10·log10(k·T_sys), T_sys = T_ant + 290 K·(10^(NF/10) − 1) (Friis; T_sys
/// floored at 1 mK).
double noise_density_dbw_hz(double antenna_noise_temperature_k, double noise_figure_db);

/// Nominal EIRP [dBW] of a system's open signal (letters as geo::SatelliteInfo::system); GPS's for unknown ones.
double nominal_eirp_dbw(char system);

/// Carrier-to-noise density ratio C/N0 [dB-Hz] of a signal sent with `eirp_dbw`, arriving with the propagation
/// gain `path_gain_db` (≤ 0 dB: free space, reflections, polarization), received with `antenna_gain_dbi` over the
/// noise density `noise_density_dbw_hz`.
inline double carrier_to_noise_dbhz(double eirp_dbw, double path_gain_db, double antenna_gain_dbi,
                                    double noise_density_dbw_hz) {
    return eirp_dbw + path_gain_db + antenna_gain_dbi - noise_density_dbw_hz;
}

}  // namespace umbra::scenarios
