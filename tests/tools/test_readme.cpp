// Every `build/tools/umbra …` command of README.md's ```sh blocks, run as written, must exit with status 0.
//
// The commands run in a temporary folder laid out like the repository root, so that their relative paths mean what
// they mean for a reader at the root: build/tools/umbra is a link to the umbra under test, tests/ a link to the
// source tree's, scenarios/ a folder of links to the source tree's entries. Their outputs land in the temporary
// folder. The command text is the README's; the one substitution is in the data, where a command would take too
// long for a test:
//   * scenarios/taunton/gps_24h.toml — its copy ends at 00:30 UTC instead of 23:55 (7 epochs instead of 288);
//     everything else in the file is as written.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tools/cli_support.hpp"

namespace fs = std::filesystem;
using umbra::test::slurp;

namespace {

fs::path source_root() { return fs::path(UMBRA_SCENARIOS_DIR).parent_path(); }

/// The lines of README.md's ```sh blocks that run build/tools/umbra: continuation lines joined, comments removed.
std::vector<std::string> readme_commands(const std::string& text) {
    std::vector<std::string> commands;
    std::istringstream in(text);
    std::string line, joined;
    bool in_sh = false;
    while (std::getline(in, line)) {
        if (!in_sh) {
            in_sh = line == "```sh";
            continue;
        }
        if (line.rfind("```", 0) == 0) {
            in_sh = false;
            continue;
        }
        // A comment: '#' at the start or after a blank (the commands have no '#' inside an argument).
        for (std::size_t k = 0; k < line.size(); ++k)
            if (line[k] == '#' && (k == 0 || line[k - 1] == ' ')) {
                line.erase(k);
                break;
            }
        const bool continued = !line.empty() && line.back() == '\\';
        if (continued) line.pop_back();
        joined += line;
        if (continued) continue;
        const auto first = joined.find_first_not_of(' ');
        if (first != std::string::npos && joined.compare(first, 17, "build/tools/umbra") == 0)
            commands.push_back(joined.substr(first));
        joined.clear();
    }
    return commands;
}

/// `to` made a symbolic link to `from` (an absolute path, a file or a folder).
void link_to(const fs::path& from, const fs::path& to) {
    fs::create_directories(to.parent_path());
    if (fs::is_directory(from)) fs::create_directory_symlink(from, to);
    else fs::create_symlink(from, to);
}

/// The temporary root: build/tools/umbra, tests/, scenarios/ (see the top of the file).
fs::path make_root() {
    const fs::path root = fs::path(UMBRA_BINARY_DIR) / "cli-test" / "readme-root";
    fs::remove_all(root);
    fs::create_directories(root / "build" / "tools");
    fs::create_symlink(fs::absolute(UMBRA_TOOL_PATH), root / "build" / "tools" / "umbra");
    link_to(source_root() / "tests", root / "tests");
    const fs::path scenarios = source_root() / "scenarios";
    for (const auto& e : fs::directory_iterator(scenarios))
        if (e.path().filename() != "taunton") link_to(e.path(), root / "scenarios" / e.path().filename());
    for (const auto& e : fs::directory_iterator(scenarios / "taunton")) {
        const fs::path to = root / "scenarios" / "taunton" / e.path().filename();
        if (e.path().filename() != "gps_24h.toml") {
            link_to(e.path(), to);
            continue;
        }
        std::string toml = slurp(e.path());
        const std::string end = "end = \"2012-10-31T23:55:00Z\"";
        const auto at = toml.find(end);
        REQUIRE(at != std::string::npos);  // the substitution must still apply
        toml.replace(at, end.size(), "end = \"2012-10-31T00:30:00Z\"");
        std::ofstream(to) << toml;
    }
    return root;
}

}  // namespace

TEST_CASE("README commands are found: every sh block's build/tools/umbra lines, continuations joined",
          "[tools][readme]") {
    const auto c = readme_commands("text\n```sh\nbuild/tools/umbra run a.toml  # comment\n"
                                   "build/tools/umbra sky --x 1 \\\n    --y 2\nbash other.sh\n```\n"
                                   "```text\nbuild/tools/umbra SYNOPSIS [--opt]\n```\n");
    REQUIRE(c.size() == 2);
    CHECK(c[0] == "build/tools/umbra run a.toml  ");
    CHECK(c[1] == "build/tools/umbra sky --x 1     --y 2");
}

TEST_CASE("every build/tools/umbra command in README.md runs and exits with status 0", "[tools][readme][slow]") {
    const auto commands = readme_commands(slurp(source_root() / "README.md"));
    // The README shows run, scene, sky, reconstruct, --help and --version: at least that many commands.
    REQUIRE(commands.size() >= 8);
    const fs::path root = make_root();
    int k = 0;
    for (const auto& command : commands) {
        INFO(command);
        const fs::path log = fs::path(UMBRA_BINARY_DIR) / "cli-test" / ("readme-" + std::to_string(++k));
        fs::create_directories(log);
        // The README's text, run by the shell from the temporary root (so "> sky.csv" redirects as written).
        const std::string shell = "cd '" + root.string() + "' && " + command;
        std::ofstream(log / "command.sh") << shell << "\n";
        const std::string cmd = "sh '" + (log / "command.sh").string() + "' >'" + (log / "stdout").string() +
                                "' 2>'" + (log / "stderr").string() + "'";
        const int raw = std::system(cmd.c_str());
        const int status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
        INFO(slurp(log / "stderr"));
        CHECK(status == 0);
    }
}
