// The propagation study: scenario → terrain + buildings → one scene → Embree → rays → outputs in a folder.
#pragma once
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "umbra/scenarios/scenario.hpp"

namespace umbra::geo { struct RasterGrid; }
namespace umbra::raytrace {
class RayScene;
struct Source;
struct TraceOptions;
struct ReceiverResult;
}  // namespace umbra::raytrace

namespace umbra::scenarios {

struct RunResults;  // run_results.hpp
struct ReceiverSet;  // scene_build.hpp
struct BuiltScene;   // scene_build.hpp
namespace internal {
struct StudyTraceRequest;  // internal/distributed_study.hpp
struct StudyTally;         // internal/study_stages.hpp
}  // namespace internal

/// What run_study hands a distributed trace (RunOptions::distributed; scenarios/distributed.hpp).
struct TraceRequest {
    const raytrace::RayScene& scene;
    const raytrace::Source& source;
    const ReceiverSet& receivers;  ///< every receiver, as placed (grid cells, then named points)
    const raytrace::TraceOptions& options;
    const Scenario* scenario = nullptr;  ///< the run's scenario (a tile's coverage bands: their metadata)
    const BuiltScene* built = nullptr;   ///< the scene as built (scene.glb, the CRS and origin of the tile outputs)
};

/// The hooks of a distributed run (scenarios/distributed.hpp makes them); empty members leave run_study as it is.
struct DistributedHooks {
    /// false on a rank that writes nothing (an MPI worker): no output folder is opened, and run_study returns an
    /// empty RunResult right after `trace`.
    bool writes_outputs = true;
    /// Traces the receivers instead of raytrace::trace: every receiver's result in the receivers' order, or nullopt
    /// on a rank that writes nothing.
    std::function<std::optional<std::vector<raytrace::ReceiverResult>>(const TraceRequest&)> trace;
    /// A constellation study's epochs over the receivers instead of internal::trace_epochs: fills the whole study's
    /// tally and returns true, or returns false on a rank that writes nothing.
    std::function<bool(const internal::StudyTraceRequest&, internal::StudyTally&)> trace_study;
    /// Called once the coverage grid is final (before the maps): writes more outputs (per-tile GeoTIFFs, their VRT)
    /// into the folder and returns their paths.
    std::function<std::vector<std::string>(const geo::RasterGrid& coverage, const std::string& crs_wkt)> more_outputs;
    /// true when the ranks wrote the coverage grid as tiles and receivers.csv as pieces (a run of several tiles,
    /// distributed.hpp "layout"): coverage.tif is then not written, and receivers.csv is join_receivers_csv's.
    std::function<bool()> tiled_layout;
    /// Writes receivers.csv at `path` (atomically) from the ranks' pieces (tiled_layout only).
    std::function<void(const std::string& path)> join_receivers_csv;
    /// true when another rank wrote scene.glb (the same bytes): run_study does not write it again.
    std::function<bool()> scene_glb_written;
    /// summary.json's "distributed" section, a JSON object as text ("" for none).
    std::function<std::string()> summary_section;
};

struct RunOptions {
    std::string out_dir;   ///< created if missing; outputs replace same-named files atomically
    bool quiet = false;    ///< no progress on stderr
    /// When set, filled with the results in memory (run_results.hpp) besides the files.
    RunResults* results = nullptr;
    /// When set, called now and then from the calling thread while tracing; it may throw to abort the run (the
    /// output folder is then left as a killed run leaves it: without manifest.json).
    std::function<void()> poll;
    /// A distributed run (tiles over MPI ranks); default: one process traces everything.
    DistributedHooks distributed;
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
