// The constellation study (scenario [constellation]): every epoch's satellites traced over the scene's receivers,
// aggregated per receiver. Includes the scene queries (gnss_scene.hpp) and receiver models (gnss_receiver.hpp) it
// is made of.
#pragma once
#include <memory>
#include <string>

#include "umbra/geo/ephemeris.hpp"
#include "umbra/scenarios/gnss_receiver.hpp"
#include "umbra/scenarios/gnss_scene.hpp"
#include "umbra/scenarios/run.hpp"
#include "umbra/scenarios/scenario.hpp"

namespace umbra::scenarios {

/// Loads an ephemeris file in `format` ("tle", "rinex" navigation, "sp3"; "auto" or empty: detected from the first
/// line). Throws InputError for an unreadable file or an unknown format.
std::unique_ptr<geo::Ephemeris> load_ephemeris(const std::string& path, const std::string& format);

/// Runs a constellation study (Scenario::source.kind == constellation): the scene and its ray structures are built
/// once, every epoch's satellites above the mask are traced once per receiver (one trace per distinct direction),
/// and per receiver the aggregates are written: gnss.tif (bands availability_pct, mean_los, mean_nlos_only,
/// mean_blocked, mean_pdop, p95_multipath_m, mean_cn0_dbhz), PNG maps, per-epoch CSV and plots for the series
/// receivers, summary.json (scenarios/README.md, GNSS study outputs). The outputs do not depend on trace.threads.
/// Throws InputError for bad input and when no satellite is above the mask in the whole window; satellites with bad
/// records are skipped and reported.
RunResult run_gnss_study(const Scenario& scenario, const RunOptions& options);

}  // namespace umbra::scenarios
