// One .cpp per umbra command. Each registers its subcommand and, when parsed, sets `action` to its body.
#pragma once
#include <CLI/CLI.hpp>

#include <functional>
#include <string>

#include "umbra/base/memory_budget.hpp"

namespace umbra::tools {

using Action = std::function<int()>;

/// umbra's exit statuses, the same for every command (umbra --help; README.md, "Exit status").
enum ExitStatus : int {
    exit_ok = 0,                  ///< success; also --help and --version
    exit_internal_error = 1,      ///< a bug or an environment failure ("error: internal: …")
    exit_bad_input = 2,           ///< a command-line error or bad data (InputError): "error: …" on stderr
    exit_certificate_failed = 3,  ///< run, scene, GNSS study: the scene certificate failed; reconstruct: a surface
                                  ///< is not a closed manifold. The outputs are written.
};

/// The exit statuses as umbra --help prints them.
inline constexpr const char* exit_status_help =
    "Exit status: 0 success, 1 internal error, 2 bad input (command line or data; \"error: ...\" on stderr), "
    "3 check failed (run, scene and GNSS studies: the scene certificate; reconstruct: a surface is not a closed "
    "manifold; the outputs are written).";

void register_run(CLI::App& app, Action& action);
void register_reconstruct(CLI::App& app, Action& action);
void register_sky(CLI::App& app, Action& action);
void register_scene(CLI::App& app, Action& action);

/// `umbra --version`: umbra's version, the build type and compiler, the libraries' versions, MPI (version.cpp).
std::string version_text();

/// The first unknown subcommand or long option of the command line, as an error message with a "did you mean"
/// suggestion; "" when every name is known (suggest_args.cpp). Cost: one bounded edit distance per known name.
std::string unknown_argument(const CLI::App& app, int argc, const char* const* argv);
/// --max-memory SIZE on a command (base/memory_budget.hpp): the text is kept and applied by apply_max_memory when the
/// command runs, so a bad size is an InputError like any other.
inline void add_max_memory_option(CLI::App* cmd, std::string& text) {
    cmd->add_option("--max-memory", text,
                    "refuse inputs whose estimated memory exceeds SIZE (e.g. 8G, 512M; default 3/4 of the machine's "
                    "physical memory)");
}
inline void apply_max_memory(const std::string& text) {
    if (!text.empty()) set_memory_limit(parse_memory_size(text, "--max-memory"));
}

}  // namespace umbra::tools
