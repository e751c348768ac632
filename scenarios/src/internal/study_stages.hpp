// The stages of a constellation study and the data that passes between them, in the order run_gnss_study calls
// them: satellites (ephemeris, selection) → scene (build_scene) → receivers → sky over the window → trace epochs →
// aggregate per receiver → outputs → summary. Each stage reads only its arguments and reports progress on the
// StageLog it is given.
#pragma once
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "internal/progress.hpp"
#include "umbra/geo/ephemeris.hpp"
#include "umbra/geo/frames.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "umbra/scenarios/gnss_receiver.hpp"
#include "umbra/scenarios/run.hpp"
#include "umbra/scenarios/scenario.hpp"
#include "umbra/scenarios/scene_build.hpp"

namespace umbra::scenarios::internal {

/// The satellites of the study: the ephemeris (or the fixed geostationary set) and the selected ones.
struct StudySatellites {
    std::unique_ptr<geo::Ephemeris> ephemeris;
    std::vector<std::size_t> chosen;     ///< indices into ephemeris->satellites(), as constellation.satellites selects
                                         ///< and constellation.systems keeps
    std::vector<char> systems;           ///< the systems of the chosen satellites, in the order G R E C J I S ?
    std::string sources;                 ///< where they come from, for messages: the ephemeris path or the key
    std::vector<std::string> problems;   ///< skipped records, then satellites without a position (sky_over_window)
};

/// The study's receivers, with the order line-of-sight sweeps cast them in.
struct StudyReceivers {
    ReceiverSet set;
    std::vector<std::size_t> sweep_order;  ///< receiver index of each sweep slot
    std::vector<Vec3> sweep_positions;     ///< set.positions in sweep order (local frame, m)
    std::vector<std::size_t> series;       ///< receivers with per-epoch outputs (named points), ascending
};

/// A satellite above the mask at one epoch, seen from the scene's origin.
struct Visible {
    std::size_t sat;       ///< index into the ephemeris
    double az_deg, el_deg, range_m;  ///< true azimuth, elevation [deg]; slant range [m]
    Vec3 direction;        ///< local frame, unit, towards the satellite
    double eirp_dbw;
    int system = 0;        ///< index into StudySatellites::systems (also the receiver clock of the position solution)
    double frequency_hz;   ///< carrier of the satellite's open signal (geo::open_signal) it is traced at
    double chip_rate_hz;   ///< code chip rate for its multipath error (gnss.chip_rate_hz when written)
};

/// The epochs of the window and the satellites above the elevation mask at each.
struct StudySky {
    geo::GeodeticPoint origin_geo;              ///< the scene origin on the ground, WGS84
    std::vector<geo::UtcTime> epochs;           ///< start, start + step, … up to end (included)
    std::vector<std::vector<Visible>> visible;  ///< per epoch, in the order of StudySatellites::chosen
    std::size_t visible_total = 0;              ///< satellite-epochs above the mask
};

/// The plane wave every satellite is traced as (direction, range and EIRP are set per satellite and epoch).
struct StudySource {
    raytrace::Source source;  ///< source_for(scenario, scene) (adapters.hpp)
};

/// One (epoch, satellite) outcome at a series receiver.
struct SeriesRow {
    std::size_t epoch, sat;
    double az_deg, el_deg, range_m;
    int state;             ///< 1 LOS, 2 NLOS-only, 0 blocked
    std::size_t n_paths;
    double path_gain_db, cn0_dbhz, multipath_m, nlos_excess_m;  ///< NaN where there is no path
};

/// One epoch's position solution at a series receiver (gnss.position_error).
struct PositionRow {
    std::size_t epoch;
    int used;              ///< pseudoranges in the solution
    bool valid;            ///< a solution exists (used ≥ 3 + clocks, geometry not singular)
    Vec3 error_m;          ///< local frame (x grid east, y grid north, z up); NaN when not valid
};

/// Per-receiver sums of one system's satellites alone (multi-system studies).
struct SystemTally {
    std::vector<std::uint32_t> available, los, pdop_n, cn0_n;
    std::vector<double> pdop_sum, cn0_sum;
    std::vector<std::uint32_t> error_hist;  ///< k_error_bins per receiver
};

/// One epoch's satellite counts and DOP at a series receiver.
struct EpochRow {
    std::size_t epoch;
    int los, nlos, blocked;
    Dop dop;  ///< of the LOS satellites
};

/// |code multipath error| histogram bins per receiver (see the aggregate stage).
inline constexpr int k_error_bins = 64;

/// Per-receiver sums over the window, the series receivers' rows, and the work done.
struct StudyTally {
    std::vector<std::uint32_t> available, los, nlos, blocked;  ///< epochs available; satellite counts summed
    std::vector<std::uint32_t> pdop_n, cn0_n;
    std::vector<double> pdop_sum, cn0_sum;
    std::vector<std::uint32_t> error_hist;  ///< k_error_bins per receiver
    std::map<std::size_t, std::vector<SeriesRow>> series;    ///< series receiver → rows, epoch-major
    std::map<std::size_t, std::vector<EpochRow>> epoch_rows; ///< series receiver → one row per epoch
    /// Per system of StudySatellites::systems, only when there are two or more.
    std::vector<SystemTally> per_system;
    /// Position error (gnss.position_error): epochs with a solution; |horizontal| and |vertical| error histograms
    /// (k_error_bins per receiver); the series receivers' rows.
    std::vector<std::uint32_t> solutions, horizontal_hist, vertical_hist;
    std::map<std::size_t, std::vector<PositionRow>> position_rows;
    double position_s = 0;  ///< wall time in the position solutions
    std::uint64_t evaluations = 0, los_evaluations = 0, traces = 0;
    double trace_s = 0, aggregate_s = 0;  ///< wall time in the tracer and in the per-receiver sums
};

/// The per-receiver results the outputs show (NaN where undefined: no PDOP epoch, no path).
struct ReceiverFigures {
    std::vector<double> availability_pct, mean_los, mean_nlos_only, mean_blocked, mean_pdop, p95_multipath_m,
        mean_cn0_dbhz;
    /// One system's satellites alone (multi-system studies; `name` as system_tag).
    struct System {
        std::string name;
        std::vector<double> availability_pct, mean_los, mean_pdop, p95_multipath_m, mean_cn0_dbhz;
    };
    std::vector<System> per_system;
    /// Position error (gnss.position_error; empty otherwise): % of epochs with a solution, median and 95th
    /// percentile of the horizontal and vertical error [m].
    std::vector<double> solution_pct, median_horizontal_error_m, p95_horizontal_error_m, median_vertical_error_m,
        p95_vertical_error_m;
};

/// The lower-case tag of a system in band, column and file names: "gps", "glonass", "galileo", "beidou", "qzss",
/// "navic", "sbas", "unknown".
std::string system_tag(char system);

/// True when the study traces line of sight only (no reflections, no diffraction): sweeps instead of traces.
inline bool los_only(const TraceConfig& trace) {
    return !trace.reflections && !trace.diffraction && trace.max_transmissions.value_or(0) == 0;   // T: not a sweep
}

/// Stage 1: reads the ephemeris (or places the geostationary satellites) and selects the satellites.
StudySatellites load_satellites(const Scenario& sc, StageLog& log);

/// Stage 3: places the receivers, orders them for the sweeps, picks the series receivers.
StudyReceivers place_study_receivers(const Scenario& sc, const BuiltScene& scene, StageLog& log);

/// Stage 4: the epochs and the satellites above the mask at each; satellites without a position are added to
/// sats.problems. Throws InputError when no satellite is above the mask at any epoch.
StudySky sky_over_window(const Scenario& sc, const BuiltScene& scene, StudySatellites& sats, StageLog& log);

/// Stage 5: traces every epoch's satellites over all receivers (one trace per distinct direction) and sums the
/// outcomes per receiver. The sums do not depend on sc.trace.threads.
StudyTally trace_epochs(const Scenario& sc, const BuiltScene& scene, const StudyReceivers& receivers,
                        const StudySky& sky, const StudySource& source, StageLog& log);

/// Stage 6: the per-receiver figures over `n_epochs` epochs (`systems` as StudySatellites::systems).
ReceiverFigures aggregate_receivers(const StudyTally& tally, std::size_t n_epochs, const std::vector<char>& systems);

/// Everything a writer of the study's outputs reads.
struct StudyResults {
    const Scenario& sc;
    const BuiltScene& scene;
    const StudySatellites& sats;
    const StudyReceivers& receivers;
    const StudySky& sky;
    const StudySource& source;
    const StudyTally& tally;
    const ReceiverFigures& figures;
};

/// Stage 7: maps (gnss.tif, PNGs), the receivers table, the series receivers' CSVs and plots, into `out`; returns
/// the paths written. `maps` (may be null): receives gnss.tif's grid (a distributed study's tiles, distributed.hpp).
std::vector<std::string> write_study_outputs(const StudyResults& study, const std::filesystem::path& out,
                                             StageLog& log, geo::RasterGrid* maps = nullptr);

/// Stage 8: summary.json in `out`, listing rr.outputs (summary.json last), and rr's figures; `total_s` is the run's
/// wall time so far [s]; `distributed`: summary.json's "distributed" section (JSON text, "" for none).
void write_study_summary(const StudyResults& study, const std::filesystem::path& out, const StageLog& log,
                         double total_s, RunResult& rr, const std::string& distributed = "");

}  // namespace umbra::scenarios::internal
