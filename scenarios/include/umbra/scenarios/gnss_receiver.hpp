// Receiver-side GNSS models: dilution of precision of a satellite geometry, the code tracking error of a delay lock
// loop under multipath, thermal noise density, nominal satellite EIRP and the carrier-to-noise density ratio.
#pragma once
#include <complex>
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
