// Running the umbra tool from tests: exit status, stdout and stderr captured in files under the build folder.
#pragma once
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace umbra::test {

struct ToolRun {
    int status = -1;
    std::string out, err;
};

inline std::string slurp(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

/// Runs `umbra ARGS`, keeping its stdout and stderr in files of the folder `dir` (created if missing).
inline ToolRun run_tool_in(const std::string& args, const std::filesystem::path& dir) {
    std::filesystem::create_directories(dir);
    const std::string cmd = std::string(UMBRA_TOOL_PATH) + " " + args + " >" + (dir / "stdout").string() + " 2>" +
                            (dir / "stderr").string();
    ToolRun r;
    const int raw = std::system(cmd.c_str());
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    r.out = slurp(dir / "stdout");
    r.err = slurp(dir / "stderr");
    return r;
}

/// Runs `umbra ARGS`; `tag` names the folder (under UMBRA_BINARY_DIR/cli-test) that keeps its stdout and stderr.
inline ToolRun run_tool(const std::string& args, const std::string& tag) {
    return run_tool_in(args, std::filesystem::path(UMBRA_BINARY_DIR) / "cli-test" / tag);
}

/// UMBRA_BINARY_DIR/cli-test/NAME, removed first: the output folder of one test, without a previous run's files.
inline std::filesystem::path fresh_output_dir(const std::string& name) {
    const std::filesystem::path dir = std::filesystem::path(UMBRA_BINARY_DIR) / "cli-test" / name;
    std::filesystem::remove_all(dir);
    return dir;
}

/// The small Taunton scenario of the test data (a DTM tile with footprints).
inline std::string small_taunton_scenario() { return std::string(UMBRA_TEST_DATA_DIR) + "/taunton_small/small.toml"; }

}  // namespace umbra::test
