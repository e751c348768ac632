// umbra_bench_scale — scaling of distributed `umbra run` (docs/cluster.md, "Scaling"), every baseline measured in
// the same run:
//   1. strong scaling, Taunton full coverage: one plain process, then mpirun -n 1, 2 and 4 (4 oversubscribed on a
//      2-core machine); and "one core a rank" (OpenMPI --bind-to core: each rank and its threads on one core), the
//      strong scaling of ranks rather than of threads;
//   2. strong scaling, the 24 h GNSS line-of-sight study (scenarios/taunton/gps_24h.toml): the same launches, and
//      2 ranks with --halo-scenes (each unit against its tile + shadow halo scene: triangles kept, build time);
//   3. weak scaling: the coverage at 4 m receivers on 1 rank against 2 m (4× the receivers, 4× the work units of
//      the same tile size) on 4 ranks: the time per work unit;
//   4. halo overhead and the cost model's terms, from the runs' summary.json (per-rank timings).
// Efficiency = time_1 / (N · time_N) against mpirun -n 1 (and against the plain process).
//
//   build/bench/umbra_bench_scale [--quick] [--repeat K] [--tile-size CELLS] [--only coverage|gnss|weak] [--no-bind]
//                                 [--no-4]   (--no-bind: no one-core-a-rank runs; --no-4: no 4-rank runs)
//   --quick: the small Taunton corner and a 2 h study (seconds); default: the full cases (minutes each).
#include <nlohmann/json.hpp>
#include <sys/resource.h>
#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "timing.hpp"
#include "umbra/base/mpi.hpp"

namespace fs = std::filesystem;

namespace {

/// CPU seconds (user + system) of the waited-for children of this process so far (mpirun waits for its ranks).
double children_cpu_s() {
    rusage ru{};
    getrusage(RUSAGE_CHILDREN, &ru);
    return double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) + 1e-6 * double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

/// The 1-minute load average (/proc/loadavg): how busy the machine was with other jobs.
double load_average() {
    double l = -1;
    if (FILE* f = std::fopen("/proc/loadavg", "r")) {
        if (std::fscanf(f, "%lf", &l) != 1) l = -1;
        std::fclose(f);
    }
    return l;
}

double g_last_cpu_s = 0;  // CPU of the last run_wall_s command (every process it waited for)

double run_wall_s(const std::string& command) {
    const auto t0 = std::chrono::steady_clock::now();
    const double cpu0 = children_cpu_s();
    const int raw = std::system(command.c_str());
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    g_last_cpu_s = children_cpu_s() - cpu0;
    if (!WIFEXITED(raw) || WEXITSTATUS(raw) != 0) {
        std::cerr << "umbra_bench_scale: failed (" << raw << "): " << command << "\n";
        std::exit(1);
    }
    return s;
}

bool open_mpi() {
    static const bool yes = [] {
        std::string version;
        if (FILE* p = popen((std::string(UMBRA_MPIEXEC) + " --version 2>&1").c_str(), "r")) {
            char b[256];
            while (fgets(b, sizeof b, p)) version += b;
            pclose(p);
        }
        return version.find("Open MPI") != std::string::npos || version.find("OpenRTE") != std::string::npos;
    }();
    return yes;
}

/// The launcher for n ranks; `bind`: each rank bound to one core (OpenMPI), else no binding.
std::string launcher(int n, bool bind = false) {
    std::string l = UMBRA_MPIEXEC;
    if (open_mpi())
        l = "OMPI_MCA_btl_vader_single_copy_mechanism=none " + l + " --oversubscribe --allow-run-as-root --mca btl self,vader" +
            (bind ? " --bind-to core --map-by core" : " --bind-to none");
    return l + " -n " + std::to_string(n) + " ";
}

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

/// `scenario` copied into `dir` with its relative input paths made absolute and `grid_spacing_m` replaced when > 0.
fs::path scenario_copy(const fs::path& scenario, const fs::path& dir, const std::string& name, double spacing_m) {
    std::string text = slurp(scenario);
    // The input paths (relative to the scenario's folder) made absolute.
    for (const std::string key : {"dem = \"", "footprints = \"", "ephemeris = \""}) {
        const auto p = text.find(key);
        if (p == std::string::npos || text[p + key.size()] == '/') continue;
        text.insert(p + key.size(), scenario.parent_path().string() + "/");
    }
    if (spacing_m > 0) {
        const auto p = text.find("grid_spacing_m");
        const auto e = text.find('\n', p);
        if (p != std::string::npos) text.replace(p, e - p, "grid_spacing_m = " + std::to_string(spacing_m));
    }
    const fs::path out = dir / (name + ".toml");
    std::ofstream(out) << text;
    return out;
}

struct Measured {
    double median_s = 0;
    double median_cpu_s = 0;  // CPU of every process of the run (all ranks, all threads)
    nlohmann::json distributed;  // summary.json's "distributed" section of the last run (null for a plain run)
};

Measured measure(const std::string& label, const std::string& prefix, const std::string& scenario,
                 const std::string& extra, const fs::path& out, int repeat) {
    std::vector<double> t, cpu;
    const double load0 = load_average();
    for (int k = 0; k < repeat; ++k) {
        fs::remove_all(out);
        t.push_back(run_wall_s(prefix + UMBRA_TOOL_PATH + " run " + scenario + " -q --out " + out.string() + extra + " >/dev/null"));
        cpu.push_back(g_last_cpu_s);
    }
    Measured m;
    m.median_s = umbra::bench::median(t);
    m.median_cpu_s = umbra::bench::median(cpu);
    std::printf("  %-36s median %8.2f s wall, %8.2f s CPU  (", label.c_str(), m.median_s, m.median_cpu_s);
    for (double v : t) std::printf(" %.2f", v);
    std::printf(" ) load %.1f -> %.1f\n", load0, load_average());
    std::fflush(stdout);
    const auto j = nlohmann::json::parse(slurp(out / "summary.json"), nullptr, false);
    if (j.is_object() && j.contains("distributed")) m.distributed = j.at("distributed");
    return m;
}

void per_rank(const nlohmann::json& d) {
    if (d.is_null()) return;
    std::printf("    layout %s, load imbalance %.3f, max peak RSS %.0f MiB, work phase %.2f s, rank 0 reading the units "
                "back %.2f s (beside the units; left after them %.2f s), joining receivers.csv %.2f s\n",
                d.value("layout", std::string("single")).c_str(), d.at("load_imbalance").get<double>(),
                d.at("max_peak_rss_mib").get<double>(), d.at("work_wall_s").get<double>(), d.value("assemble_s", 0.0),
                d.value("assemble_tail_s", 0.0), d.value("join_receivers_csv_s", 0.0));
    for (const auto& r : d.at("per_rank"))
        std::printf("    rank %d: %3zu units, %7zu receivers, setup %6.2f s, trace %6.2f s (%6.2f s CPU), write %5.2f s "
                    "(tiles + CSV pieces %5.2f s; beside the tracing), scene.glb %4.2f s (beside), wait %5.2f s, peak RSS %.0f MiB\n",
                    r.at("rank").get<int>(), r.at("units").get<std::size_t>(), r.at("receivers").get<std::size_t>(),
                    r.at("setup_s").get<double>(), r.at("trace_s").get<double>(), r.value("trace_cpu_s", 0.0),
                    r.at("write_s").get<double>(), r.value("pieces_s", 0.0), r.value("side_job_s", 0.0),
                    r.at("wait_s").get<double>(), r.at("peak_rss_mib").get<double>());
}

/// Strong scaling of one scenario: plain, mpirun -n 1, 2, 4, and one core a rank for 1 and 2.
bool g_bind = true, g_four = true;  // --no-bind, --no-4

void strong(const std::string& title, const std::string& scenario, int tile, int repeat, const fs::path& work,
            bool halo_scenes = false) {
    std::printf("\n%s: %s, tiles of %d cells, median of %d runs each\n", title.c_str(), scenario.c_str(), tile, repeat);
    const std::string tiles = " --tile-size " + std::to_string(tile);
    const Measured lone = measure("one process (baseline)", "", scenario, "", work / "lone", repeat);
    const Measured n1 = measure("mpirun -n 1", launcher(1), scenario, tiles, work / "np1", repeat);
    const Measured n2 = measure("mpirun -n 2", launcher(2), scenario, tiles, work / "np2", repeat);
    Measured n4;
    if (g_four) n4 = measure("mpirun -n 4 (oversubscribed)", launcher(4), scenario, tiles, work / "np4", repeat);
    Measured b1, b2;
    if (open_mpi() && g_bind) {
        b1 = measure("mpirun -n 1, one core a rank", launcher(1, true), scenario, tiles, work / "bind1", repeat);
        b2 = measure("mpirun -n 2, one core a rank", launcher(2, true), scenario, tiles, work / "bind2", repeat);
    }
    if (halo_scenes) {
        // The same 2-rank run, each unit traced against its tile + shadow halo scene (--halo-scenes).
        const Measured h = measure("mpirun -n 2 --halo-scenes", launcher(2), scenario, tiles + " --halo-scenes", work / "halo2", repeat);
        double tri = 0, build = 0, halo_m = 0;
        for (const auto& r : h.distributed.at("per_rank"))
            tri += r.at("halo_triangles").get<double>(), build += r.at("halo_build_s").get<double>(),
                halo_m = std::max(halo_m, r.at("halo_m_max").get<double>());
        const auto j = nlohmann::json::parse(slurp(work / "halo2" / "summary.json"));
        const double units = h.distributed.at("work_units").get<double>(), whole = j.at("scene").at("triangles").get<double>();
        std::printf("  halo scenes: up to %.0f m; a unit's scene holds %.1f %% of the triangles on average (%.0f of %.0f); "
                    "cutting + Embree builds %.2f s in all (%.3f s a unit); time against the plain 2-rank run %.3f wall, "
                    "%.3f CPU\n", halo_m, 100 * tri / (units * whole), tri / units, whole, build, build / units,
                    h.median_s / n2.median_s, h.median_cpu_s / n2.median_cpu_s);
    }
    std::printf("  launcher + tiling overhead (mpirun -n 1 / plain): %.3f wall, %.3f CPU\n", n1.median_s / lone.median_s,
                n1.median_cpu_s / lone.median_cpu_s);
    std::printf("  CPU of 2 ranks / CPU of 1 rank = %.3f (1: the ranks add no work; the replicated scene builds add)\n",
                n2.median_cpu_s / n1.median_cpu_s);
    std::printf("  2 ranks: speed-up %.3f, efficiency time_1 / (2 time_2) = %.3f (target >= 0.85); against the plain "
                "process %.3f\n", n1.median_s / n2.median_s, n1.median_s / (2 * n2.median_s), lone.median_s / (2 * n2.median_s));
    if (g_four) std::printf("  4 ranks / 2 ranks time = %.3f (target <= 1: not slower than 2)\n", n4.median_s / n2.median_s);
    if (b1.median_s > 0)
        std::printf("  one core a rank: speed-up %.3f, efficiency %.3f\n", b1.median_s / b2.median_s,
                    b1.median_s / (2 * b2.median_s));
    std::printf("  2 ranks, per rank:\n");
    per_rank(n2.distributed);
    if (!n2.distributed.is_null() && n2.distributed.contains("halo") && n2.distributed.at("halo").contains("halo_m")) {
        const auto& h = n2.distributed.at("halo");
        if (!h.at("halo_m").is_null())
            std::printf("  halo (measured, not used): %.0f m (shadow %.0f m + reach %.0f m); a tile + halo scene would "
                        "hold %.1f %% of the triangles (max %.1f %%), %.1f %% more than the tile alone\n",
                        h.at("halo_m").get<double>(), h.at("shadow_length_m").get<double>(),
                        h.at("interaction_reach_m").get<double>(), 100 * h.value("mean_scene_fraction", 0.0),
                        100 * h.value("max_scene_fraction", 0.0), 100 * h.value("mean_halo_overhead", 0.0));
    }
    // Rays: a coverage unit traces its receivers plus up to 4 anchors (work_units.hpp).
    if (!n2.distributed.is_null()) {
        std::size_t rx = 0;
        for (const auto& r : n2.distributed.at("per_rank")) rx += r.at("receivers").get<std::size_t>();
        const double units = n2.distributed.at("work_units").get<double>();
        std::printf("  extra rays (anchors): at most %.4f %% of the receivers traced\n", 100.0 * 4.0 * units / double(rx));
        // The cost model's terms (docs/cluster.md): per unit c and h, serial S and W, from the 2-rank run.
        double trace = 0, write = 0, setup0 = 0, wait = 0;
        for (const auto& r : n2.distributed.at("per_rank")) {
            trace += r.at("trace_s").get<double>(), write += r.at("write_s").get<double>(), wait += r.at("wait_s").get<double>();
            if (r.at("rank").get<int>() == 0) setup0 = r.at("setup_s").get<double>();
        }
        const double work_wall = n2.distributed.at("work_wall_s").get<double>();
        const double w = n2.median_s - setup0 - work_wall;
        std::printf("  cost model terms (2 ranks): c = %.3f s a unit (trace), h = %.3f s a unit (unit file), "
                    "S0 = %.2f s (rank 0 setup), W = %.2f s (rank 0 after the units: read back + outputs + launch), "
                    "waiting %.3f s a unit\n",
                    trace / units, write / units, setup0, w, wait / units);
        std::printf("  model T(N) = S0 + U (c + h) / N + W: T(1) = %.1f s, T(2) = %.1f s, T(8) = %.1f s, T(64) = %.1f s\n",
                    setup0 + (trace + write) + w, setup0 + (trace + write) / 2 + w, setup0 + (trace + write) / 8 + w,
                    setup0 + (trace + write) / 64 + w);
    }
}

}  // namespace

int main(int argc, char** argv) {
    bool quick = false;
    int repeat = 1, tile = 0;
    std::string only;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--quick") quick = true;
        else if (a == "--repeat" && i + 1 < argc) repeat = std::atoi(argv[++i]);
        else if (a == "--tile-size" && i + 1 < argc) tile = std::atoi(argv[++i]);
        else if (a == "--only" && i + 1 < argc) only = argv[++i];
        else if (a == "--no-bind") g_bind = false;
        else if (a == "--no-4") g_four = false;
        else {
            std::cerr << "usage: umbra_bench_scale [--quick] [--repeat K] [--tile-size CELLS] [--only coverage|gnss|weak] [--no-bind] [--no-4]\n";
            return 2;
        }
    }
    if (!umbra::mpi::built() || std::string(UMBRA_MPIEXEC).empty()) {
        std::cout << "umbra_bench_scale: umbra was built without MPI (or no launcher): nothing to measure\n";
        return 0;
    }
    const fs::path work = fs::path(UMBRA_BENCH_WORK_DIR) / "scale";
    fs::create_directories(work);
    const fs::path taunton = UMBRA_TAUNTON_SCENARIO;
    const std::string coverage = quick ? std::string(UMBRA_SMALL_SCENARIO) : taunton.string();
    if (tile <= 0) tile = quick ? 12 : 256;

    if (only.empty() || only == "coverage") strong("1. strong scaling, coverage", coverage, tile, repeat, work / "coverage");

    if (only.empty() || only == "gnss") {
        fs::path gnss = scenario_copy(taunton.parent_path() / "gps_24h.toml", work, "gps_24h", quick ? 20.0 : 0.0);
        if (quick) {  // 2 h instead of 24
            std::string t = slurp(gnss);
            t.replace(t.find("2012-10-31T23:55:00Z"), 20, "2012-10-31T02:00:00Z");
            std::ofstream(gnss) << t;
        }
        strong("2. strong scaling, GNSS line-of-sight study", gnss.string(), quick ? 12 : 128, repeat, work / "gnss", true);
    }

    if (only.empty() || only == "weak") {
        // 4 m receivers on 1 rank, 2 m (4× the receivers and the units) on 4; tiles of the same cells.
        const int wt = quick ? 8 : 128;
        const fs::path coarse = scenario_copy(quick ? fs::path(UMBRA_SMALL_SCENARIO) : taunton, work, "weak_coarse",
                                              quick ? 8.0 : 4.0);
        const fs::path fine = scenario_copy(quick ? fs::path(UMBRA_SMALL_SCENARIO) : taunton, work, "weak_fine",
                                            quick ? 4.0 : 2.0);
        std::printf("\n3. weak scaling: tiles of %d cells; 1 rank on %s, 4 ranks on 4x the receivers (%s)\n", wt,
                    coarse.filename().c_str(), fine.filename().c_str());
        const std::string tiles = " --tile-size " + std::to_string(wt);
        const Measured a = measure("1 rank, 1/4 of the receivers", launcher(1), coarse.string(), tiles, work / "weak1", repeat);
        const Measured b = measure("4 ranks, all the receivers", launcher(4), fine.string(), tiles, work / "weak4", repeat);
        // Per unit: wall (trace + write; 4 ranks on 2 cores share them, so this doubles there) and CPU (the cost of
        // the unit whatever shares the cores).
        auto per_unit = [](const nlohmann::json& d, const char* what) {
            double t = 0;
            for (const auto& r : d.at("per_rank")) t += r.at(what).get<double>();
            return t / d.at("work_units").get<double>();
        };
        const double ua = per_unit(a.distributed, "trace_s"), ub = per_unit(b.distributed, "trace_s");
        const double ca = per_unit(a.distributed, "trace_cpu_s"), cb = per_unit(b.distributed, "trace_cpu_s");
        std::printf("  work units %zu -> %zu; CPU a unit %.4f s -> %.4f s: ratio %.3f (target within 1 +- 0.15); wall a "
                    "unit %.4f s -> %.4f s: ratio %.3f; run wall %.2f s -> %.2f s\n",
                    a.distributed.at("work_units").get<std::size_t>(), b.distributed.at("work_units").get<std::size_t>(),
                    ca, cb, cb / ca, ua, ub, ub / ua, a.median_s, b.median_s);
        // The whole run's CPU a unit (every process and thread: the setups, rank 0's certificate and outputs too).
        const double ra = a.median_cpu_s / a.distributed.at("work_units").get<double>();
        const double rb = b.median_cpu_s / b.distributed.at("work_units").get<double>();
        std::printf("  whole run's CPU a unit %.4f s -> %.4f s: ratio %.3f (rank 0's certificate thread is in "
                    "trace_cpu_s: spread over 4x the units on 4 ranks)\n", ra, rb, rb / ra);
    }
    return 0;
}
