// umbra — command-line entry point. Thin: parse arguments, call the libraries, report errors at main.
#include <CLI/CLI.hpp>

#include <exception>
#include <filesystem>
#include <iostream>

#include "umbra/geo/error.hpp"
#include "umbra/scenarios/run.hpp"
#include "umbra/scenarios/scenario.hpp"

namespace {

int run_command(const std::string& scenario_path, std::string out_dir, bool quiet) {
    const auto scenario = umbra::scenarios::parse_scenario(scenario_path);
    if (out_dir.empty()) {
        const std::string stem = scenario.name.empty()
                                     ? std::filesystem::path(scenario_path).stem().string()
                                     : scenario.name;
        out_dir = (std::filesystem::path("umbra-out") / stem).string();
    }
    umbra::scenarios::RunOptions options;
    options.out_dir = out_dir;
    options.quiet = quiet;
    const auto result = umbra::scenarios::run_study(scenario, options);
    std::cout << "receivers: " << result.receivers << ", line of sight: " << result.los_fraction * 100.0 << " %\n";
    std::cout << "scene mesh checks: " << (result.mesh_ok ? "passed" : "FAILED (see summary.json)") << "\n";
    std::cout << "outputs in " << std::filesystem::absolute(out_dir).lexically_normal().string() << ":\n";
    for (const auto& p : result.outputs) std::cout << "  " << p << "\n";
    return result.mesh_ok ? 0 : 3;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"umbra - ray-tracing propagation workbench"};
    app.require_subcommand(1);
    std::string scenario_path, out_dir;
    bool quiet = false;
    CLI::App* run = app.add_subcommand("run", "run a propagation study: scenario -> scene -> rays -> coverage outputs");
    run->add_option("scenario", scenario_path, "scenario file (TOML); keys: scenarios/README.md")->required();
    run->add_option("--out", out_dir, "output folder (default: umbra-out/<scenario name>)");
    run->add_flag("--quiet,-q", quiet, "no progress on stderr");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    }
    try {
        if (*run) return run_command(scenario_path, out_dir, quiet);
    } catch (const umbra::InputError& e) {
        std::cerr << "error: " << e.what() << "\n";
        return 2;
    } catch (const std::exception& e) {
        std::cerr << "error: internal: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
