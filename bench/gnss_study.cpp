// GNSS study benchmark: the Taunton scene, the GPS constellation of tests/data/shared/gnss-2012 (brdc3050.12n),
// receivers on a grid, a time window at 5-minute steps; then GPS + GLONASS (brdc3050.12g) + a Galileo-size
// constellation (a Walker 24/3/1 TLE set at 29 600 km, 56°, epoch 2012-10-31, written by the benchmark: no Galileo
// broadcast file of that day exists), line of sight only, without and with the position-error maps; and GPS with
// first-order reflections, without and with the position-error maps. Prints run times (medians over repeats),
// satellite-epoch-receiver evaluations per second, peak memory, and ratios against a baseline measured in the same
// run: one raytrace::trace call over the same receivers from one direction (the unit of work the study repeats).
//
// Also: one reflection trace per direction over a spread of elevations (5-70°, the study's mix: low elevations cost
// more), CPU seconds of every run next to its wall time, and each target's 24 h figure (a shorter window is
// extrapolated: fixed costs once, the sweep scaled by 24 h / window) with what it is on idle cores (wall · CPU/wall /
// threads: the figure this shared machine would give alone, when the run is CPU-bound).
// The position-error overheads are judged in CPU time (medians of each run's CPU seconds, the scene build's CPU
// once and the rest scaled to 24 h), with the run-time figure beside them: on a shared machine run times of
// neighbouring runs differ by tens of per cent (CPU/wall), CPU seconds by a few.
//
//   umbra_bench_gnss [--smoke | --full] [--hours H] [--spacing M] [--repeats N] [--refl-repeats N] [--refl-hours H]
//                    [--no-reflections] [--no-multi] [--baseline-only] [--profile-rounds N] [--out DIR]
//     --profile-rounds N: the 18-direction reflection baseline N times over (a steady loop for a profiler: perf
//                     record -D <ms past the scene build> ... --baseline-only --profile-rounds 4)
//     --refl-hours H: the runs with reflections cover only the first H hours (their figures are then also
//                     extrapolated to the whole window, from their time per evaluation: the sweep is linear)
//     --hours H, --spacing M: the window and receiver spacing of the chosen size replaced (a reduced case that
//                     scales: e.g. --full --hours 2 keeps the 5 m receivers and extrapolates the 24 h targets)
//     --baseline-only: the baselines only (scene, one trace per direction), no study
//     default  20 m receivers, 2 h
//     --full   5 m receivers, 24 h     (targets of issue 16, reported as met or not: GPS + GLONASS + Galileo-size
//                                       LOS only < 120 s; GPS with first-order reflections < 120 s; the position-
//                                       error maps add < 20 %)
//     --smoke  40 m receivers, 30 min  (CTest)
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "umbra/base/error.hpp"
#include "umbra/base/parallel.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "umbra/scenarios/scenario.hpp"
#include "umbra/scenarios/scene_build.hpp"
#include "umbra/scenarios/study.hpp"

namespace fs = std::filesystem;
using namespace umbra;
using Clock = std::chrono::steady_clock;

namespace {

struct Size {
    const char* name;
    double spacing_m, hours;
};

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double cpu_seconds() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double peak_rss_mib() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_maxrss) / 1024.0;  // Linux: KiB
}

/// A Walker 24/3/1 constellation of Galileo's size and orbit (a = 29 600 km: 1.70475 rev/day, i = 56°), as a TLE set
/// with epoch 2012-10-31 00:00 UTC, named E01–E24 (read as Galileo).
std::string galileo_size_tle() {
    auto checksum = [](const std::string& l) {
        int sum = 0;
        for (char c : l) sum += (c >= '0' && c <= '9') ? c - '0' : (c == '-' ? 1 : 0);
        return char('0' + sum % 10);
    };
    std::string out;
    for (int p = 0; p < 3; ++p)
        for (int j = 0; j < 8; ++j) {
            const int n = p * 8 + j + 1;
            char name[8], l1[80], l2[80];
            std::snprintf(name, sizeof name, "E%02d", n);
            std::snprintf(l1, sizeof l1, "1 %05dU 12900%-3c 12305.00000000  .00000000  00000-0  00000-0 0  999",
                          90000 + n, char('A' + j));
            std::snprintf(l2, sizeof l2, "2 %05d %8.4f %8.4f %07d %8.4f %8.4f %11.8f%5d", 90000 + n, 56.0,
                          120.0 * p, 1, 0.0, std::fmod(45.0 * j + 15.0 * p, 360.0), 1.70475, 1);
            std::string a(l1), b(l2);
            out += std::string(name) + "\n" + a + checksum(a) + "\n" + b + checksum(b) + "\n";
        }
    return out;
}

std::string scenario_text(const Size& size, bool reflections, double hours, const std::string& ephemeris = "",
                          const std::string& gnss = "") {
    const std::string data = std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data";
    const int minutes = int(hours * 60.0 + 0.5) - 5;  // end is included: hours·12 epochs
    char end[64];
    std::snprintf(end, sizeof end, "2012-10-31T%02d:%02d:00Z", minutes / 60, minutes % 60);
    std::ostringstream s;
    s << "version = 1\nname = \"taunton_gnss_bench\"\n"
      << "[terrain]\ndem = \"" << data << "/dtm.tif\"\n"
      << "[buildings]\nfootprints = \"" << data << "/buildings.shp\"\nid_attribute = \"ogc_fid\"\n"
      << "default_height_m = 8.0\n"
      << "[materials]\nterrain = \"medium_dry_ground\"\nwalls = \"brick\"\nroofs = \"concrete\"\n"
      << "[constellation]\nephemeris = "
      << (ephemeris.empty() ? "\"" + std::string(UMBRA_GNSS_DATA_DIR) + "/brdc3050.12n\"" : ephemeris) << "\n"
      << "start = \"2012-10-31T00:00:00Z\"\nend = \"" << (hours >= 24 ? "2012-10-31T23:55:00Z" : end) << "\"\n"
      << "step_s = 300\nelevation_mask_deg = 5\n"
      << "[receivers]\ngrid_spacing_m = " << size.spacing_m << "\nheight_m = 1.5\n"
      << "[trace]\nreflections = " << (reflections ? "true" : "false") << "\n";
    if (!gnss.empty()) s << "[gnss]\n" << gnss << "\n";
    return s.str();
}

scenarios::Scenario write_and_parse(const fs::path& dir, const std::string& name, const std::string& text) {
    fs::create_directories(dir);
    const fs::path p = dir / name;
    std::ofstream(p) << text;
    return scenarios::parse_scenario(p.string());
}

struct StudyFigures {
    double median_s = 0, evaluations = 0, traces = 0, trace_s = 0, aggregate_s = 0, build_s = 0, availability = 0,
           rss_mib = 0, cpu_per_wall = 0, p95_horizontal_m = -1, cpu_s = 0;
    int repeats = 0;
};

StudyFigures run_study(const scenarios::Scenario& sc, const fs::path& out, int repeats) {
    StudyFigures f;
    std::vector<double> times, cpus;
    const double cpu0 = cpu_seconds();
    const auto wall0 = Clock::now();
    for (int r = 0; r < repeats; ++r) {
        scenarios::RunOptions o;
        o.out_dir = out.string();
        o.quiet = true;
        const auto t0 = Clock::now();
        const double c0 = cpu_seconds();
        scenarios::run_gnss_study(sc, o);
        times.push_back(seconds_since(t0));
        cpus.push_back(cpu_seconds() - c0);
    }
    f.cpu_s = median(cpus);
    std::ifstream in(out / "summary.json");
    const auto s = nlohmann::json::parse(in);
    f.median_s = median(times);
    f.cpu_per_wall = (cpu_seconds() - cpu0) / seconds_since(wall0);
    f.repeats = repeats;
    f.evaluations = s["results"]["performance"]["satellite_epoch_receiver_evaluations"].get<double>();
    f.traces = s["results"]["performance"]["traces"].get<double>();
    f.trace_s = s["timings"]["trace_s"].get<double>();
    f.aggregate_s = s["timings"]["aggregate_s"].get<double>();
    for (const auto& [k, v] : s["timings"].items())
        if (k.rfind("reading", 0) == 0 || k.rfind("faceting", 0) == 0 || k.rfind("joining", 0) == 0 ||
            k.rfind("checking", 0) == 0 || k.rfind("certifying", 0) == 0 || k.rfind("building", 0) == 0)
            f.build_s += v.get<double>();
    f.availability = s["results"]["aggregates"]["mean_availability_pct"].get<double>();
    if (s["results"].contains("position_error"))
        f.p95_horizontal_m = s["results"]["position_error"]["mean_p95_horizontal_error_m"].get<double>();
    f.rss_mib = peak_rss_mib();
    return f;
}

}  // namespace

int main(int argc, char** argv) {
    Size size{"quick", 20.0, 2.0};
    int repeats = 3, refl_repeats = -1;
    double refl_hours = -1;
    bool reflections = true, multi = true, baseline_only = false;
    int profile_rounds = 1;  // --profile-rounds N: the 18-direction reflection baseline N times (for a profiler)
    fs::path out = fs::temp_directory_path() / "umbra_bench_gnss";
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto next = [&]() -> std::string {
            if (i + 1 >= argc) {
                std::cerr << "error: " << a << " needs a value\n";
                std::exit(64);
            }
            return argv[++i];
        };
        if (a == "--full") size = {"full", 5.0, 24.0};
        else if (a == "--smoke") size = {"smoke", 40.0, 0.5}, repeats = 1;
        else if (a == "--repeats") repeats = std::max(1, std::atoi(next().c_str()));
        else if (a == "--refl-repeats") refl_repeats = std::max(1, std::atoi(next().c_str()));
        else if (a == "--no-reflections") reflections = false;
        else if (a == "--no-multi") multi = false;
        else if (a == "--baseline-only") baseline_only = true;
        else if (a == "--profile-rounds") profile_rounds = std::max(1, std::atoi(next().c_str()));
        else if (a == "--hours") size.hours = std::atof(next().c_str());
        else if (a == "--spacing") size.spacing_m = std::atof(next().c_str());
        else if (a == "--refl-hours") refl_hours = std::atof(next().c_str());
        else if (a == "--out") out = next();
        else {
            std::cerr << "usage: umbra_bench_gnss [--smoke | --full] [--repeats N] [--refl-repeats N] "
                         "[--refl-hours H] [--no-reflections] [--no-multi] [--out DIR]\n";
            return 64;
        }
    }
    if (refl_repeats < 0) refl_repeats = size.hours >= 24 ? 1 : repeats;
    if (!(refl_hours > 0) || refl_hours > size.hours) refl_hours = size.hours;
    try {
        const auto t_all = Clock::now();
        const scenarios::Scenario los = write_and_parse(out, "los.toml", scenario_text(size, false, size.hours));
        const scenarios::Scenario half = write_and_parse(out, "half.toml", scenario_text(size, false, size.hours / 2));
        const scenarios::Scenario refl = write_and_parse(out, "refl.toml", scenario_text(size, true, refl_hours));
        const scenarios::Scenario refl_pos =
            write_and_parse(out, "refl_pos.toml", scenario_text(size, true, refl_hours, "", "position_error = true"));
        fs::create_directories(out);
        std::ofstream(out / "galileo_size.tle") << galileo_size_tle();
        const std::string multi_files = "[\"" + std::string(UMBRA_GNSS_DATA_DIR) + "/brdc3050.12n\", \"" +
                                        std::string(UMBRA_GNSS_DATA_DIR) + "/brdc3050.12g\", \"" +
                                        (out / "galileo_size.tle").string() + "\"]";
        const scenarios::Scenario multi_los =
            write_and_parse(out, "multi.toml", scenario_text(size, false, size.hours, multi_files));
        const scenarios::Scenario multi_pos = write_and_parse(
            out, "multi_pos.toml", scenario_text(size, false, size.hours, multi_files, "position_error = true"));
        const scenarios::Scenario multi_noise =
            write_and_parse(out, "multi_noise.toml", scenario_text(size, false, size.hours, multi_files,
                                                                   "position_error = true\npseudorange_noise = true"));

        // Baseline: one trace over the same receivers (LOS only, and with reflections), median over repeats.
        const auto t_build = Clock::now();
        const double build_cpu0 = cpu_seconds();
        const auto scene = scenarios::build_scene(los);
        const double build_s = seconds_since(t_build);
        const double build_cpu_s = cpu_seconds() - build_cpu0;  // a study's fixed CPU cost, about (its scene)
        const auto rs = scenarios::place_receivers(los, scene->grid, scene->origin, scene->joined.buildings);
        const std::size_t n_rx = rs.positions.size();
        raytrace::Source src;
        src.direction_to_source = scenarios::scene_direction(*scene, 135.0, 35.0);
        src.range_m = 21.0e6;
        src.polarization = raytrace::Source::Polarization::rhcp;
        auto baseline = [&](bool with_reflections, int n) {
            raytrace::TraceOptions to;
            to.reflections = with_reflections;
            std::vector<double> t;
            for (int r = 0; r < n; ++r) {
                const auto t0 = Clock::now();
                const auto res = raytrace::trace(*scene->ray_scene, src, rs.positions, to);
                t.push_back(seconds_since(t0));
                if (res.size() != n_rx) std::abort();
            }
            return median(t);
        };
        const int base_repeats = std::max(3, repeats);
        const double base_los_s = baseline(false, base_repeats);
        const double base_refl_s = reflections ? baseline(true, base_repeats) : 0.0;

        std::printf("umbra GNSS study benchmark (%s): Taunton %d x %d DEM, %zu triangles, GPS brdc3050.12n\n",
                    size.name, scene->grid.cols, scene->grid.rows, scene->joined.mesh.triangle_count());
        std::printf("  receivers every %.0f m: %zu; window %.1f h at 300 s; scene build %.2f s\n", size.spacing_m, n_rx,
                    size.hours, build_s);
        std::printf("  baseline (one trace of all receivers, median of %d): LOS %.4f s = %.3g rx/s", base_repeats,
                    base_los_s, n_rx / base_los_s);
        if (reflections) std::printf("; with reflections %.4f s = %.3g rx/s", base_refl_s, n_rx / base_refl_s);
        std::printf("\n");
        if (reflections) {
            // The study's mix of elevations: reflections cost more at low elevations (the wall index sweeps each
            // wall's beam farther before it falls below the receivers).
            raytrace::TraceOptions to;
            to.reflections = true;
            std::vector<raytrace::ReceiverResult> res;
            const double c0 = cpu_seconds();
            const auto t0 = Clock::now();
            int n = 0;
            for (int round = 0; round < profile_rounds; ++round)
            for (double el : {5.0, 10.0, 20.0, 35.0, 50.0, 70.0})
                for (double az : {30.0, 150.0, 270.0}) {
                    raytrace::Source sr = src;
                    sr.direction_to_source = scenarios::scene_direction(*scene, az, el);
                    raytrace::trace(*scene->ray_scene, sr, rs.positions, to, res);
                    ++n;
                }
            std::printf("  baseline, reflections over %d directions (el 5-70 deg, the study's mix): %.4f s per direction, "
                        "CPU %.4f s per direction\n",
                        n, seconds_since(t0) / n, (cpu_seconds() - c0) / n);
        }
        if (baseline_only) return 0;

        auto report = [&](const char* label, const StudyFigures& f, double base_s) {
            const double rate = f.evaluations / f.median_s;
            const double per_trace = f.trace_s / f.traces;  // the study's tracing time per direction
            std::printf("  %-24s %9.2f s (median of %d; CPU %.1f s)  %11.0f evaluations  %.3g eval/s  traces %5.0f  "
                        "trace time per direction vs baseline %.2fx  peak RSS %.0f MiB  (build %.1f s, trace %.1f s, "
                        "aggregate %.1f s; availability %.1f %%; CPU/wall %.2f%s)\n",
                        label, f.median_s, f.repeats, f.cpu_s, f.evaluations, rate, f.traces, per_trace / base_s, f.rss_mib,
                        f.build_s, f.trace_s, f.aggregate_s, f.availability, f.cpu_per_wall,
                        f.p95_horizontal_m >= 0
                            ? ("; mean p95 horizontal error " + std::to_string(f.p95_horizontal_m) + " m").c_str()
                            : "");
        };
        // A window shorter than 24 h: fixed costs (scene, outputs) once, the sweep (tracing + sums, linear in epochs)
        // scaled to 24 h; and what that is on `threads` idle cores when the run was CPU-bound (wall · CPU/wall /
        // threads: this machine may be shared).
        const int threads = thread_count(0);
        auto to_24h = [&](const StudyFigures& f, double hours) {
            const double sweep = f.trace_s + f.aggregate_s;
            return (f.median_s - sweep) + sweep * 24.0 / hours;
        };
        auto idle = [&](const StudyFigures& f, double wall_s) { return wall_s * std::min(1.0, f.cpu_per_wall / threads); };
        auto target_line = [&](const char* what, const StudyFigures& f, double hours, double limit_s) {
            const double w = to_24h(f, hours), e = idle(f, w);
            std::printf("  target %s < %.0f s: %s (%.1f s here%s; %.1f s on %d idle cores at this run's CPU time)\n", what,
                        limit_s, e < limit_s ? "met on idle cores" : "NOT met", w,
                        hours < 24 ? ", extrapolated from the window" : "", e, threads);
        };
        const StudyFigures f_half = run_study(half, out / "half", repeats);
        report("LOS only, half window", f_half, base_los_s);
        const StudyFigures f_los = run_study(los, out / "los", repeats);
        report("LOS only", f_los, base_los_s);
        // Linearity: sweep time (tracing + aggregation, without the fixed scene build and output writing) per
        // evaluation at the full vs the half window.
        const double lin = ((f_los.trace_s + f_los.aggregate_s) / f_los.evaluations) /
                           ((f_half.trace_s + f_half.aggregate_s) / f_half.evaluations);
        std::printf("  linearity: time per evaluation, full / half window = %.3f (1 = linear in epochs x satellites "
                    "x receivers)\n",
                    lin);
        if (multi) {
            const StudyFigures f_multi = run_study(multi_los, out / "multi", repeats);
            report("GPS+GLONASS+Galileo LOS", f_multi, base_los_s);
            const StudyFigures f_mpos = run_study(multi_pos, out / "multi_pos", repeats);
            report("  + position error", f_mpos, base_los_s);
            const StudyFigures f_mnoise = run_study(multi_noise, out / "multi_noise", repeats);
            report("  + position error, noise", f_mnoise, base_los_s);
            const double add = f_mpos.median_s / f_multi.median_s - 1.0, add_noise = f_mnoise.median_s / f_multi.median_s - 1.0;
            auto sweep = [](const StudyFigures& f) { return f.trace_s + f.aggregate_s; };
            std::printf("  position-error maps add (LOS only, 3 systems): %+.1f %% without noise, %+.1f %% with noise "
                        "(run time); tracing + sums alone: %+.1f %%, %+.1f %%\n",
                        100 * add, 100 * add_noise, 100 * (sweep(f_mpos) / sweep(f_multi) - 1),
                        100 * (sweep(f_mnoise) / sweep(f_multi) - 1));
            std::printf("  position-error maps add (LOS only, 3 systems, CPU medians): %.2f -> %.2f CPU s without noise "
                        "(%+.1f %%), %.2f CPU s with noise (%+.1f %%); without the scene build (%.2f CPU s): %+.1f %%, "
                        "%+.1f %%\n",
                        f_multi.cpu_s, f_mpos.cpu_s, 100 * (f_mpos.cpu_s / f_multi.cpu_s - 1), f_mnoise.cpu_s,
                        100 * (f_mnoise.cpu_s / f_multi.cpu_s - 1), build_cpu_s,
                        100 * ((f_mpos.cpu_s - build_cpu_s) / (f_multi.cpu_s - build_cpu_s) - 1),
                        100 * ((f_mnoise.cpu_s - build_cpu_s) / (f_multi.cpu_s - build_cpu_s) - 1));
            target_line("GPS + GLONASS + Galileo-size LOS only", f_multi, size.hours, 120);
            // The verdict in CPU time (a shared machine distorts run times, see CPU/wall): fixed part (the scene
            // build) once, the rest scaled to 24 h; the run-time figure beside it.
            const double add24 = to_24h(f_mnoise, size.hours) / to_24h(f_multi, size.hours) - 1.0;
            const double k24 = 24.0 / size.hours;
            const double cpu24_add = (build_cpu_s + (f_mnoise.cpu_s - build_cpu_s) * k24) /
                                         (build_cpu_s + (f_multi.cpu_s - build_cpu_s) * k24) - 1.0;
            std::printf("  target position-error maps add < 20 %% (LOS only, noise, 24 h, CPU): %s (%+.1f %%; run "
                        "time %+.1f %%)\n",
                        cpu24_add < 0.2 ? "met" : "NOT met", 100 * cpu24_add, 100 * add24);
        }
        if (reflections) {
            const StudyFigures f_refl = run_study(refl, out / "refl", refl_repeats);
            char label[64];
            std::snprintf(label, sizeof label, "reflections, %.1f h", refl_hours);
            report(label, f_refl, base_refl_s);
            double refl_s = f_refl.median_s;
            if (refl_hours < size.hours) {
                // Fixed costs (scene, outputs) once, the sweep per evaluation times the whole window's evaluations.
                const double fixed = f_refl.median_s - f_refl.trace_s - f_refl.aggregate_s;
                refl_s = fixed + (f_refl.trace_s + f_refl.aggregate_s) / f_refl.evaluations * f_los.evaluations;
                std::printf("  reflections extrapolated to %.1f h (%.0f evaluations): %.1f s = %.3g eval/s\n",
                            size.hours, f_los.evaluations, refl_s, f_los.evaluations / refl_s);
            }
            std::printf("  reflections / LOS-only run time: %.2fx\n", refl_s / f_los.median_s);
            const StudyFigures f_rpos = run_study(refl_pos, out / "refl_pos", refl_repeats);
            report("  + position error", f_rpos, base_refl_s);
            const double add = f_rpos.median_s / f_refl.median_s - 1.0;
            std::printf("  position-error maps add (reflections): %+.1f %% (run time); tracing + sums alone: %+.1f %%\n",
                        100 * add,
                        100 * ((f_rpos.trace_s + f_rpos.aggregate_s) / (f_refl.trace_s + f_refl.aggregate_s) - 1));
            // In CPU time (what a shared machine does not distort): medians of the runs' CPU seconds; at 24 h the
            // fixed part (the scene build, measured above) once and the rest scaled by 24 h / window.
            const double k24 = 24.0 / refl_hours;
            const double cpu24_refl = build_cpu_s + (f_refl.cpu_s - build_cpu_s) * k24;
            const double cpu24_rpos = build_cpu_s + (f_rpos.cpu_s - build_cpu_s) * k24;
            std::printf("  position-error maps add (reflections, CPU medians): %.2f -> %.2f CPU s = %+.1f %% over the "
                        "window; at 24 h (scene build %.2f CPU s once): %.0f -> %.0f CPU s = %+.1f %%\n",
                        f_refl.cpu_s, f_rpos.cpu_s, 100 * (f_rpos.cpu_s / f_refl.cpu_s - 1), build_cpu_s, cpu24_refl,
                        cpu24_rpos, 100 * (cpu24_rpos / cpu24_refl - 1));
            target_line("GPS with first-order reflections", f_refl, refl_hours, 120);
            const double add24 = to_24h(f_rpos, refl_hours) / to_24h(f_refl, refl_hours) - 1.0;
            const double cpu24_add = cpu24_rpos / cpu24_refl - 1.0;
            std::printf("  target position-error maps add < 20 %% (reflections, 24 h, CPU): %s (%+.1f %%; run time "
                        "%+.1f %%)\n",
                        cpu24_add < 0.2 ? "met" : "NOT met", 100 * cpu24_add, 100 * add24);
        }
        std::printf("  total benchmark time %.1f s; %d threads (CPU/wall above: the cores this process got, "
                    "lower when the machine is shared); outputs in %s\n",
                    seconds_since(t_all), thread_count(0), out.string().c_str());
    } catch (const std::exception& e) {
        std::cerr << "error: " << e.what() << "\n";
        return 2;
    }
    return 0;
}
