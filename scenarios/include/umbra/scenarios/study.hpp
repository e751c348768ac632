// GNSS over a scene: satellites of an ephemeris seen from scene points (line of sight, obstruction mask), the
// receiver-side models (DOP, C/N0, code multipath error), and the constellation study run (scenario [constellation]).
#pragma once
#include <complex>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "umbra/geo/ephemeris.hpp"
#include "umbra/scenarios/gnss_plots.hpp"
#include "umbra/scenarios/run.hpp"
#include "umbra/scenarios/scenario.hpp"
#include "umbra/scenarios/scene_build.hpp"

namespace umbra::scenarios {

// ---- geometry in the scene ----------------------------------------------------------------------------------------

/// Unit vector in the scene's local frame (x = grid east, y = grid north, z = up) towards true azimuth `az_deg`,
/// elevation `el_deg` (the grid azimuth is the true one minus the meridian convergence).
Vec3 scene_direction(const BuiltScene& scene, double az_deg, double el_deg);

/// True when nothing in the scene blocks the ray from `point_local` along `direction` (unit, local frame).
bool line_of_sight(const BuiltScene& scene, const Vec3& point_local, const Vec3& direction);

/// Line of sight from every receiver along one plane-wave direction (unit, local frame), cast exactly as the
/// tracer's first stage casts it (16-ray packets of consecutive receivers, origin moved off the surface by
/// raytrace::surface_offset_m, no far limit), so `los[i]` equals raytrace::trace(...)[i].los. `threads` as
/// trace.threads (0: all cores).
void los_sweep(const BuiltScene& scene, const std::vector<Vec3>& receivers, const Vec3& direction,
               std::vector<std::uint8_t>& los, int threads = 0);

/// The obstruction mask seen from `point_local`: one ray per cell centre of an az × el grid (true azimuth).
SkyMask sky_mask(const BuiltScene& scene, const Vec3& point_local, int az_cells = 360, int el_cells = 90);

/// A site placed in a scene: local frame position and WGS84 (for look angles).
struct ScenePoint {
    Vec3 local;                  ///< local frame [m]
    Vec2 scene_xy;               ///< scene CRS [m]
    geo::GeodeticPoint geodetic; ///< WGS84; height = scene height + geoid undulation (see place_point)
};

/// A point at scene-CRS (x, y): `height_above_surface_m` over the roof or terrain there. `geoid_undulation_m` is
/// added to scene heights to get ellipsoidal heights (0 when no geoid model is configured; affects only the look
/// angles, negligibly). Throws InputError when (x, y) is outside the terrain or over a void.
ScenePoint place_point(const BuiltScene& scene, const Vec2& scene_xy, double height_above_surface_m,
                       double geoid_undulation_m = 0);

// ---- receiver models ----------------------------------------------------------------------------------------------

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
/// coherent DLL's error, whose closed form is the classical multipath error envelope. NaN for no path.
double code_multipath_error_m(const std::vector<CodePath>& paths, double chip_rate_hz, double spacing_chips);

/// Noise power density N0 [dBW/Hz] = 10·log10(k·T_sys), T_sys = T_ant + 290 K·(10^(NF/10) − 1).
double noise_density_dbw_hz(double antenna_noise_temperature_k, double noise_figure_db);

/// Nominal EIRP [dBW] of a system's open signal (letters as geo::SatelliteInfo::system); GPS's for unknown ones.
double nominal_eirp_dbw(char system);

// ---- the study ----------------------------------------------------------------------------------------------------

/// Loads the scenario's ephemeris (constellation.format, auto-detected from the header when "auto").
std::unique_ptr<geo::Ephemeris> load_ephemeris(const std::string& path, const std::string& format);

/// Runs a constellation study (Scenario::source.kind == constellation): the scene and its ray structures are built
/// once, every epoch's satellites above the mask are traced once per receiver (one trace per distinct direction),
/// and per receiver the aggregates are written: gnss.tif (bands availability_pct, mean_los, mean_nlos_only,
/// mean_blocked, mean_pdop, p95_multipath_m, mean_cn0_dbhz), PNG maps, per-epoch CSV and plots for the series
/// receivers, summary.json (scenarios/README.md, GNSS study outputs). Throws InputError for bad input and when no
/// satellite is above the mask in the whole window; satellites with bad records are skipped and reported.
RunResult run_gnss_study(const Scenario& scenario, const RunOptions& options);

}  // namespace umbra::scenarios
