// The propagation study: scenario → terrain + buildings → one scene → Embree → rays → outputs in a folder.
#pragma once
#include <string>
#include <vector>

#include "umbra/scenarios/scenario.hpp"

namespace umbra::scenarios {

struct RunOptions {
    std::string out_dir;   ///< created if missing; outputs replace same-named files atomically
    bool quiet = false;    ///< no progress on stderr
};

struct RunResult {
    std::vector<std::string> outputs;  ///< paths written
    std::size_t receivers = 0;
    double los_fraction = 0;
    bool certificate_ok = false;  ///< the scene certificate passed (summary.hpp, certificate_passed): exit status 0, else 3
};

/// Runs the whole study. Throws InputError for bad input (the scenario, its files, a bad building in "fail" mode).
RunResult run_study(const Scenario& scenario, const RunOptions& options);

}  // namespace umbra::scenarios
