// umbra run SCENARIO.toml [--out DIR] [--quiet] [--tile-size CELLS] [--resume] [--max-memory-per-rank SIZE] [--layout tiles|single] —
// the propagation study (coverage, constellation study or trajectory); under an MPI launcher (mpirun -n N umbra
// run …, srun umbra run …) a coverage run or a constellation study runs distributed over the ranks
// (umbra/scenarios/distributed.hpp, docs/cluster.md).
#include <filesystem>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/memory_budget.hpp"
#include "umbra/base/mpi.hpp"
#include "umbra/scenarios/distributed.hpp"
#include "umbra/scenarios/run.hpp"
#include "umbra/scenarios/scenario.hpp"
#include "umbra/scenarios/work_units.hpp"

namespace umbra::tools {
namespace {

struct RunArgs {
    std::string scenario_path, out_dir, max_memory, max_memory_per_rank, layout;
    bool quiet = false, resume = false, halo_scenes = false;
    int tile_size = 0;  // 0: not given
};

/// Tile side when the run is distributed and --tile-size is not given [cells]: 256 × 256 receivers a unit, so that
/// a unit's trace is long against handing it out and short against the run (a 900 × 900 grid: 16 units).
constexpr int default_tile_cells = 256;

std::string default_out_dir(const scenarios::Scenario& scenario) {
    // The default folder stays under umbra-out/: the parser admits only safe names, and a name taken from the file's
    // stem that is not one (".hidden.toml") is not used as a path.
    return (std::filesystem::path("umbra-out") /
            (scenarios::is_safe_name(scenario.name) ? scenario.name : std::string("scenario")))
        .string();
}

void print_result(const scenarios::RunResult& result, const std::string& out_dir) {
    std::cout << "receivers: " << result.receivers << ", line of sight: " << result.los_fraction * 100.0 << " %\n";
    // The one pass/fail rule of every command: the scene certificate (umbra/scenarios/summary.hpp).
    std::cout << "scene certificate: " << (result.certificate_ok ? "OK" : "NOT OK (see summary.json)") << "\n";
    std::cout << "outputs in " << std::filesystem::absolute(out_dir).lexically_normal().string() << ":\n";
    // A distributed run's work unit files and tiles are summed up, not listed one by one.
    std::size_t units = 0, tiles = 0;
    for (const auto& p : result.outputs) {
        const std::string parent = std::filesystem::path(p).parent_path().filename().string();
        if (parent == "units") ++units;
        else if (parent == "tiles") ++tiles;
        else std::cout << "  " << p << "\n";
    }
    if (tiles) std::cout << "  " << (std::filesystem::path(out_dir) / "tiles").string() << "/: " << tiles << " files (per-tile GeoTIFFs)\n";
    if (units) std::cout << "  " << (std::filesystem::path(out_dir) / "units").string() << "/: " << units << " files (work units and their manifest)\n";
}

int run_command(const RunArgs& args) {
    apply_max_memory(args.max_memory);
    const auto scenario = scenarios::parse_scenario(args.scenario_path);
    const std::string out_dir = args.out_dir.empty() ? default_out_dir(scenario) : args.out_dir;
    scenarios::RunOptions options;
    options.out_dir = out_dir;
    options.quiet = args.quiet;
    const auto result = scenarios::run_study(scenario, options);
    print_result(result, out_dir);
    return result.certificate_ok ? exit_ok : exit_certificate_failed;
}

/// The distributed run: every rank parses, builds and traces its units; rank 0 writes the outputs. Errors are not
/// thrown from here: DistributedRun::finish prints one error for the whole job and returns the job's status.
int run_distributed(const RunArgs& args, const mpi::World& world) {
    scenarios::DistributedOptions d;
    d.scenario_path = args.scenario_path;
    d.tile_cells = args.tile_size > 0 ? args.tile_size : default_tile_cells;
    d.tile_cells_given = args.tile_size > 0;
    d.resume = args.resume;
    d.single_layout = args.layout == "single";
    d.halo_scenes = args.halo_scenes;
    d.quiet = args.quiet || world.rank() != 0;
    std::unique_ptr<scenarios::DistributedRun> run;
    int code = exit_ok;
    std::string message;
    try {
        run = std::make_unique<scenarios::DistributedRun>(world, d);
    } catch (const InputError& e) {
        // Every rank sees the same bad option: rank 0 says it.
        if (world.rank() == 0) std::cerr << "error: " << e.what() << "\n";
        return exit_bad_input;
    }
    try {
        apply_max_memory(args.max_memory);
        // The budget of one rank: --max-memory-per-rank, else --max-memory, else the machine's default limit shared
        // by the ranks of this node. It is also every rank's process-wide limit (base/memory_budget.hpp).
        std::uint64_t per_rank = 0;
        const char* source = "--max-memory-per-rank";
        if (!args.max_memory_per_rank.empty()) {
            per_rank = parse_memory_size(args.max_memory_per_rank, "--max-memory-per-rank");
        } else if (!args.max_memory.empty()) {
            per_rank = memory_limit_bytes();
            source = "--max-memory";
        } else {
            per_rank = default_memory_limit_bytes() / std::uint64_t(scenarios::ranks_on_this_node());
            source = "--max-memory-per-rank; default: 75 % of the machine's memory shared by the ranks of this node";
        }
        set_memory_limit(per_rank, source);
        d.max_memory_per_rank_bytes = double(per_rank);
        const auto scenario = scenarios::parse_scenario(args.scenario_path);
        const std::string out_dir = args.out_dir.empty() ? default_out_dir(scenario) : args.out_dir;
        // Coverage runs and constellation studies are cut into receiver tiles (docs/cluster.md); a trajectory is
        // one receiver moving: nothing to cut.
        if (scenario.trajectory)
            throw InputError(args.scenario_path,
                             "a trajectory study cannot be cut into work units: run it as one process, without "
                             "--tile-size, --resume or more than one MPI rank");
        scenarios::RunOptions options;
        options.out_dir = out_dir;
        options.quiet = d.quiet;
        d.out_dir = out_dir;
        run = std::make_unique<scenarios::DistributedRun>(world, d);
        options.distributed = run->hooks();
        const auto result = scenarios::run_study(scenario, options);
        if (world.rank() == 0) {
            print_result(result, out_dir);
            code = result.certificate_ok ? exit_ok : exit_certificate_failed;
        }
    } catch (const scenarios::JobStopped&) {
        // Another rank's error: it is printed by finish.
    } catch (const InputError& e) {
        code = exit_bad_input, message = std::string("error: ") + e.what();
    } catch (const std::exception& e) {
        code = exit_internal_error, message = std::string("error: internal: ") + e.what();
    }
    return run->finish(code, message);
}

}  // namespace

void register_run(CLI::App& app, Action& action) {
    auto args = std::make_shared<RunArgs>();
    CLI::App* cmd = app.add_subcommand("run", "run a propagation study: scenario -> scene -> rays -> coverage outputs");
    cmd->add_option("scenario", args->scenario_path, "scenario file (TOML); keys: scenarios/README.md")->required();
    cmd->add_option("--out", args->out_dir, "output folder (default: umbra-out/<scenario name>)");
    cmd->add_flag("--quiet,-q", args->quiet, "no progress on stderr");
    cmd->add_option("--tile-size", args->tile_size,
                    "cut the receiver grid into tiles of CELLS x CELLS cells, the work units of a distributed run "
                    "(default under mpirun: 256; docs/cluster.md)");
    cmd->add_flag("--resume", args->resume,
                  "go on with a distributed run that was stopped: skip the work units OUT/units/manifest.json lists "
                  "as done (refused when the scenario changed)");
    cmd->add_option("--layout", args->layout,
                    "outputs of a distributed run of several tiles: `tiles` (default: each rank writes its tiles' "
                    "GeoTIFFs into OUT/tiles/ and rank 0 their VRT coverage_tiles.vrt, no coverage.tif) or `single` "
                    "(rank 0 writes coverage.tif as one process does); docs/cluster.md")
        ->check(CLI::IsMember({"tiles", "single"}));
    cmd->add_flag("--halo-scenes", args->halo_scenes,
                  "a line-of-sight constellation study: trace each work unit against its tile + shadow halo of the "
                  "scene (highest obstacle / tan(lowest elevation)), the same results (docs/cluster.md, \"Memory\")");
    add_max_memory_option(cmd, args->max_memory);
    cmd->add_option("--max-memory-per-rank", args->max_memory_per_rank,
                    "memory budget of one rank of a distributed run (e.g. 4G; default: --max-memory, else 3/4 of the "
                    "machine's memory shared by the ranks of the node): the tile size is cut to fit it, the run "
                    "refused when nothing fits (docs/cluster.md)");
    cmd->callback([args, &action] {
        action = [args] {
            // Under an MPI launcher, or asked for tiles or a resume, the run is distributed (one rank: one process
            // with work units). Otherwise it is the plain single-process run.
            if (mpi::launched_by_mpi() || args->tile_size != 0 || args->resume || !args->max_memory_per_rank.empty() ||
                !args->layout.empty() || args->halo_scenes) {
                mpi::World world;
                return run_distributed(*args, world);
            }
            return run_command(*args);
        };
    });
}

}  // namespace umbra::tools
