// The propagation study: scenario → terrain + buildings → one scene → Embree → rays → outputs in a folder.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "umbra/scenarios/scenario.hpp"

namespace umbra::scenarios {

struct RunResults;  // run_results.hpp

struct RunOptions {
    std::string out_dir;   ///< created if missing; outputs replace same-named files atomically
    bool quiet = false;    ///< no progress on stderr
    /// When set, filled with the results in memory (run_results.hpp) besides the files.
    RunResults* results = nullptr;
    /// When set, called now and then from the calling thread while tracing; it may throw to abort the run (the
    /// output folder is then left as a killed run leaves it: without manifest.json).
    std::function<void()> poll;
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
