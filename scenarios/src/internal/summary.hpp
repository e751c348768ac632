// summary.json, the last output of a study run (umbra run, the GNSS study).
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "umbra/scenarios/outputs.hpp"

namespace umbra::scenarios::internal {

/// Writes `summary` (indented by 2, one trailing newline) atomically to OUT_DIR/summary.json. Its path is appended to
/// `outputs` first and `summary["outputs"]` set to the list, so that the summary names every output, itself included.
inline void write_summary_json(nlohmann::json& summary, const std::filesystem::path& out_dir,
                               std::vector<std::string>& outputs) {
    const std::filesystem::path path = out_dir / "summary.json";
    outputs.push_back(path.string());
    summary["outputs"] = outputs;
    write_file_atomically(path.string(), summary.dump(2) + "\n");
}

}  // namespace umbra::scenarios::internal
