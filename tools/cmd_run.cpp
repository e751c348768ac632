// umbra run SCENARIO.toml [--out DIR] [--quiet] — the propagation study.
#include <filesystem>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "umbra/scenarios/run.hpp"
#include "umbra/scenarios/scenario.hpp"

namespace umbra::tools {
namespace {

struct RunArgs {
    std::string scenario_path, out_dir, max_memory;
    bool quiet = false;
};

int run_command(const RunArgs& args) {
    apply_max_memory(args.max_memory);
    const auto scenario = scenarios::parse_scenario(args.scenario_path);
    std::string out_dir = args.out_dir;
    // The default folder stays under umbra-out/: the parser admits only safe names, and a name taken from the file's
    // stem that is not one (".hidden.toml") is not used as a path.
    if (out_dir.empty())
        out_dir = (std::filesystem::path("umbra-out") /
                   (scenarios::is_safe_name(scenario.name) ? scenario.name : std::string("scenario")))
                      .string();
    scenarios::RunOptions options;
    options.out_dir = out_dir;
    options.quiet = args.quiet;
    const auto result = scenarios::run_study(scenario, options);
    std::cout << "receivers: " << result.receivers << ", line of sight: " << result.los_fraction * 100.0 << " %\n";
    // The one pass/fail rule of every command: the scene certificate (umbra/scenarios/summary.hpp).
    std::cout << "scene certificate: " << (result.certificate_ok ? "OK" : "NOT OK (see summary.json)") << "\n";
    std::cout << "outputs in " << std::filesystem::absolute(out_dir).lexically_normal().string() << ":\n";
    for (const auto& p : result.outputs) std::cout << "  " << p << "\n";
    return result.certificate_ok ? exit_ok : exit_certificate_failed;
}

}  // namespace

void register_run(CLI::App& app, Action& action) {
    auto args = std::make_shared<RunArgs>();
    CLI::App* cmd = app.add_subcommand("run", "run a propagation study: scenario -> scene -> rays -> coverage outputs");
    cmd->add_option("scenario", args->scenario_path, "scenario file (TOML); keys: scenarios/README.md")->required();
    cmd->add_option("--out", args->out_dir, "output folder (default: umbra-out/<scenario name>)");
    cmd->add_flag("--quiet,-q", args->quiet, "no progress on stderr");
    add_max_memory_option(cmd, args->max_memory);
    cmd->callback([args, &action] { action = [args] { return run_command(*args); }; });
}

}  // namespace umbra::tools
