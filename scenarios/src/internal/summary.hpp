// summary.json of a run: written last, listing every output of the run, itself included.
#pragma once
#include <filesystem>
#include <nlohmann/json.hpp>

#include "umbra/scenarios/outputs.hpp"
#include "umbra/scenarios/run.hpp"

namespace umbra::scenarios::internal {

/// Appends out/summary.json to rr.outputs, sets summary["outputs"] to the whole list and writes `summary` there
/// (JSON indented by 2, a final newline; atomically, see write_file_atomically).
inline void write_summary_json(const std::filesystem::path& out, nlohmann::json& summary, RunResult& rr) {
    const std::filesystem::path summary_path = out / "summary.json";
    rr.outputs.push_back(summary_path.string());
    summary["outputs"] = rr.outputs;
    write_file_atomically(summary_path.string(), summary.dump(2) + "\n");
}

}  // namespace umbra::scenarios::internal
