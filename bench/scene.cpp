// Scene benchmark: Taunton and synthetic cities built, decimated and certified; time per stage (median of
// repeats), peak memory per case (each case runs in a child process), triangle counts, n log n ratios; decimation
// at max_vertical_error_m = 0.5 against the raw joined mesh and against a greedy-insertion TIN, in the same run.
//   build/bench/umbra_bench_scene            Taunton (3 repeats) + cities of 1k and 10k buildings
//   build/bench/umbra_bench_scene --full     + the 100k-building city
//   build/bench/umbra_bench_scene --quick    Taunton once, 1k city
//   build/bench/umbra_bench_scene --city N   one synthetic city of N buildings
//   build/bench/umbra_bench_scene --decimation   Taunton decimation only (joined and bare terrain vs greedy TIN,
//                                                median of 3, no certificate): the quick loop for tuning decimation
//   build/bench/umbra_bench_scene --surface-bound   what the surface bound costs against the node bound (same run,
//                                                medians of 3; --quick: 1): Taunton joined and bare, Luxembourg
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "umbra/base/constants.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/certificate.hpp"
#include "umbra/modeling/decimate.hpp"
#include "umbra/modeling/mesh_checks.hpp"
#include "umbra/modeling/terrain.hpp"
#include "timing.hpp"

using namespace umbra;
using namespace umbra::modeling;

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

using umbra::bench::cpu_s;
using umbra::bench::median;

struct Case {
    std::string name;
    geo::ElevationGrid grid;
    std::vector<geo::Footprint> footprints;
};

Case taunton() {
    const std::string dir = std::string(UMBRA_SCENARIOS_DIR) + "/taunton/data/";
    Case c;
    c.name = "taunton";
    c.grid = geo::read_elevation_grid(dir + "dtm.tif");
    geo::FootprintReadOptions fo;
    fo.default_height_m = 8.0;
    fo.target_crs_wkt = c.grid.crs_wkt;
    c.footprints = geo::read_footprints(dir + "buildings.shp", fo);
    return c;
}

// A synthetic city: 2000 x 2000 nodes at 2 m (4 km square), rolling hills with 5 cm noise, `n` rotated rectangular
// buildings on a jittered lattice (one in five with a terraced neighbour sharing a wall, different height).
Case synthetic_city(int n) {
    Case c;
    c.name = "city_" + std::to_string(n / 1000) + "k";
    geo::ElevationGrid& g = c.grid;
    g.cols = g.rows = 2000;
    g.cell_dx = g.cell_dy = 2.0;
    g.origin_x = 500000, g.origin_y = 5000000;
    g.height_m.resize(std::size_t(g.cols) * g.rows);
    g.valid.assign(g.height_m.size(), 1);
    std::mt19937 rng(42);
    std::normal_distribution<double> noise(0, 0.05);
    for (int r = 0; r < g.rows; ++r)
        for (int q = 0; q < g.cols; ++q)
            g.height_m[g.index(q, r)] =
                50 + 12 * std::sin(q * 0.004) * std::cos(r * 0.003) + 4 * std::sin(q * 0.02 + r * 0.013) + noise(rng);
    g.source = c.name;
    const double extent = g.cols * g.cell_dx - 40;
    const int per_side = int(std::ceil(std::sqrt(double(n))));
    const double pitch = extent / per_side;
    std::uniform_real_distribution<double> u(0, 1);
    int made = 0;
    for (int i = 0; i < per_side && made < n; ++i)
        for (int j = 0; j < per_side && made < n; ++j) {
            const double cx = g.origin_x + 20 + (i + 0.5) * pitch, cy = g.origin_y - 20 - (j + 0.5) * pitch;
            const double w = pitch * (0.25 + 0.15 * u(rng)), h = pitch * (0.2 + 0.15 * u(rng));
            const double a = u(rng) * umbra::pi, ca = std::cos(a), sa = std::sin(a);
            auto corner = [&](double x, double y) { return Vec2{cx + ca * x - sa * y, cy + sa * x + ca * y}; };
            const bool terrace = (made % 5 == 0) && made + 1 < n;
            geo::Footprint f;
            f.id = std::to_string(made);
            f.height_m = 6 + 20 * u(rng);
            f.rings = {{corner(-w, -h), corner(0, -h), corner(0, h), corner(-w, h)}};
            if (!terrace) f.rings = {{corner(-w, -h), corner(w, -h), corner(w, h), corner(-w, h)}};
            c.footprints.push_back(f);
            ++made;
            if (terrace) {
                geo::Footprint t;
                t.id = std::to_string(made);
                t.height_m = 6 + 20 * u(rng);
                t.rings = {{corner(0, -h), corner(w, -h), corner(w, h), corner(0, h)}};
                c.footprints.push_back(t);
                ++made;
            }
        }
    return c;
}

// Per-case times written by the child processes into memory shared with the parent, for the n log n lines.
struct CaseTimes {
    double joined_tris, build_s, decimate_s, certify_s, certify_raw_s;
};
constexpr int max_results = 8;
CaseTimes* g_results = nullptr;
int g_result_count = 0;  // the parent counts the children; a child writes the slot of its number

struct Row {
    std::map<std::string, std::vector<double>> t;  // stage → seconds per repeat
    std::size_t terrain_tris = 0, joined_tris = 0, decimated_tris = 0, polygons = 0, contours = 0, tin_tris = 0,
                bare_decimated_tris = 0, buildings = 0, rejected = 0;
    double dec_err = 0, tin_err = 0, bare_err = 0;
    SceneCertificate raw, dec;
};

void run_case(const Case& c, int repeats, bool with_tin, bool hausdorff) {
    Row row;
    const Vec3 origin{std::round(c.grid.origin_x + 0.5 * c.grid.cols * c.grid.cell_dx),
                      std::round(c.grid.origin_y - 0.5 * c.grid.rows * c.grid.cell_dy), 0};
    DecimateOptions dopt;
    dopt.max_vertical_error_m = 0.5;
    dopt.merge_grade = 1.0;
    for (int rep = 0; rep < repeats; ++rep) {
        auto t0 = Clock::now();
        const TerrainMesh terrain = facet_grid(c.grid, origin);
        row.t["facet"].push_back(since(t0));
        t0 = Clock::now();
        const JoinResult j = join_buildings(terrain, c.grid, c.footprints, JoinOptions{}, false);
        row.t["join"].push_back(since(t0));
        t0 = Clock::now();
        const MeshReport rep_raw = check_mesh(j.mesh);
        row.t["check_mesh"].push_back(since(t0));
        t0 = Clock::now();
        const DecimateResult d = decimate(j.mesh, dopt, &c.grid);
        row.t["decimate"].push_back(since(t0));
        t0 = Clock::now();
        const SceneCertificate cert = certify_scene(d.mesh, j.buildings, &c.grid, hausdorff ? &j.mesh : nullptr, 1e-2);
        row.t["certify_decimated"].push_back(since(t0));
        if (rep == 0) {
            t0 = Clock::now();
            row.raw = certify_scene(j.mesh, j.buildings, &c.grid, nullptr);
            row.t["certify_raw"].push_back(since(t0));
            row.dec = cert;
            row.terrain_tris = terrain.mesh.triangle_count(), row.joined_tris = j.mesh.triangle_count();
            row.decimated_tris = d.triangles_after, row.polygons = d.polygons, row.contours = d.contours;
            row.dec_err = d.max_vertical_error_m, row.buildings = j.buildings.size(), row.rejected = j.rejected.size();
            (void)rep_raw;
            if (with_tin) {
                // Same error, same run: the bare terrain decimated vs a greedy-insertion TIN of the grid.
                t0 = Clock::now();
                const DecimateResult bare = decimate(terrain.mesh, dopt, &c.grid);
                row.t["decimate_bare_terrain"].push_back(since(t0));
                row.bare_decimated_tris = bare.triangles_after, row.bare_err = bare.max_vertical_error_m;
                t0 = Clock::now();
                const TriangleMesh tin = greedy_insertion_tin(c.grid, origin, 0.5);
                row.t["greedy_tin"].push_back(since(t0));
                row.tin_tris = tin.triangle_count();
                row.tin_err = vertical_error_at_nodes(tin, c.grid).max_m;
            }
        }
    }
    double build = median(row.t["facet"]) + median(row.t["join"]);
    std::printf("\n== %s: grid %dx%d, %zu footprints -> %zu buildings (%zu rejected), %d repeat(s), medians\n",
                c.name.c_str(), c.grid.cols, c.grid.rows, c.footprints.size(), row.buildings, row.rejected, repeats);
    for (const auto& [k, v] : row.t) std::printf("  %-24s %8.3f s\n", k.c_str(), median(v));
    std::printf("  build (facet + join)     %8.3f s; build + decimate + certify(decimated) %8.3f s\n", build,
                build + median(row.t["decimate"]) + median(row.t["certify_decimated"]));
    std::printf("  triangles: terrain %zu, joined %zu, decimated %zu (%zu polygons / %zu contours), ratio %.2fx; "
                "measured max vertical error %.3f m\n",
                row.terrain_tris, row.joined_tris, row.decimated_tris, row.polygons, row.contours,
                double(row.joined_tris) / double(std::max<std::size_t>(1, row.decimated_tris)), row.dec_err);
    if (with_tin)
        std::printf("  bare terrain at 0.5 m: decimation %zu triangles (max err %.3f m) vs greedy-insertion TIN %zu "
                    "triangles (max err %.3f m)\n",
                    row.bare_decimated_tris, row.bare_err, row.tin_tris, row.tin_err);
    for (const auto* cert : {&row.raw, &row.dec}) {
        std::printf("  certificate %-9s ok=%d loops=%zu nonmanifold_e=%zu nonmanifold_v=%zu tjunctions=%zu "
                    "inconsistent=%zu degenerate=%zu self_x=%zu under_bldg=%zu euler=%ld min_angle=%.4f deg slivers<1deg=%zu",
                    cert == &row.raw ? "raw" : "decimated", int(cert->ok()), cert->mesh.boundary_loops,
                    cert->mesh.non_manifold_edges, cert->mesh.non_manifold_vertices, cert->mesh.t_junctions,
                    cert->mesh.inconsistent_edges, cert->mesh.degenerate_triangles, cert->self_intersections,
                    cert->faces_under_buildings, cert->mesh.euler_characteristic, cert->mesh.min_angle_deg,
                    cert->sliver_triangles);
        if (cert->vertical)
            std::printf(" vert_max=%.3f vert_rms=%.3f m", cert->vertical->max_m, cert->vertical->rms_m);
        if (cert->hausdorff)
            std::printf(" hausdorff scene->src=%.3f src->scene=%.3f sym=%.3f m", cert->hausdorff->a_to_b_m,
                        cert->hausdorff->b_to_a_m, cert->hausdorff->symmetric_m);
        std::printf("\n");
    }
    std::printf("RESULT %s buildings=%zu joined=%zu build_s=%.4f decimate_s=%.4f certify_s=%.4f\n", c.name.c_str(),
                c.footprints.size(), row.joined_tris, build, median(row.t["decimate"]),
                median(row.t["certify_decimated"]));
    if (g_results && g_result_count < max_results)
        g_results[g_result_count] = CaseTimes{double(row.joined_tris), build, median(row.t["decimate"]),
                                                median(row.t["certify_decimated"]), median(row.t["certify_raw"])};
    std::fflush(stdout);
}

// Decimation figures only (no certificate), medians of `repeats`: joined Taunton and its bare terrain against the
// greedy-insertion TIN at the same bound, each result's bound measured independently (vertical_error_at_nodes).
void run_decimation(const Case& c, int repeats) {
    const Vec3 origin{std::round(c.grid.origin_x + 0.5 * c.grid.cols * c.grid.cell_dx),
                      std::round(c.grid.origin_y - 0.5 * c.grid.rows * c.grid.cell_dy), 0};
    DecimateOptions dopt;
    dopt.max_vertical_error_m = 0.5;
    const TerrainMesh terrain = facet_grid(c.grid, origin);
    const JoinResult j = join_buildings(terrain, c.grid, c.footprints, JoinOptions{}, false);
    std::vector<double> t_joined, t_bare, t_tin, c_joined, c_bare, c_tin;
    DecimateResult dj, db;
    TriangleMesh tin;
    for (int rep = 0; rep < repeats; ++rep) {
        auto t0 = Clock::now();
        double c0 = cpu_s();
        dj = decimate(j.mesh, dopt, &c.grid);
        t_joined.push_back(since(t0)), c_joined.push_back(cpu_s() - c0);
        t0 = Clock::now(), c0 = cpu_s();
        db = decimate(terrain.mesh, dopt, &c.grid);
        t_bare.push_back(since(t0)), c_bare.push_back(cpu_s() - c0);
        t0 = Clock::now(), c0 = cpu_s();
        tin = greedy_insertion_tin(c.grid, origin, dopt.max_vertical_error_m);
        t_tin.push_back(since(t0)), c_tin.push_back(cpu_s() - c0);
    }
    const double tin_err = vertical_error_at_nodes(tin, c.grid).max_m;
    const MeshReport rj = check_mesh(dj.mesh), rb = check_mesh(db.mesh);
    std::printf("== %s decimation at %.2f m, medians of %d\n", c.name.c_str(), dopt.max_vertical_error_m, repeats);
    for (const auto* d : {&dj, &db}) {
        const MeshReport& r = d == &dj ? rj : rb;
        std::printf("  %-7s %8zu -> %zu polygons / %zu contours -> %7zu triangles (%.2fx), %zu Steiner, kept %zu, raw "
                    "%zu, passes %zu, max err %.3f m, %.3f s (cpu %.3f s); mesh ok=%d loops=%zu tjunctions=%zu "
                    "nonmanifold=%zu\n",
                    d == &dj ? "joined" : "bare", d->triangles_before, d->polygons, d->contours, d->triangles_after,
                    double(d->triangles_before) / double(std::max<std::size_t>(1, d->triangles_after)),
                    d->steiner_points, d->kept_polygons, d->raw_boundary_polygons, d->passes, d->max_vertical_error_m,
                    median(d == &dj ? t_joined : t_bare), median(d == &dj ? c_joined : c_bare), int(r.ok()), r.boundary_loops, r.t_junctions,
                    r.non_manifold_edges);
    }
    std::printf("  greedy-insertion TIN %zu triangles, max err %.3f m, %.3f s (cpu %.3f s)\n", tin.triangle_count(),
                tin_err, median(t_tin), median(c_tin));
    std::fflush(stdout);
}

// The surface bound (DecimateOptions::surface_bound, the default) against the node bound (the bound at the grid
// nodes only), same grid, same bound, same run: triangles, time, and both errors measured on each result.
void run_surface_cost(int repeats) {
    struct Item {
        std::string name;
        geo::ElevationGrid grid;
        std::vector<geo::Footprint> footprints;
        double bound_m;
    };
    const Case t = taunton();
    const geo::ElevationGrid lux = geo::read_elevation_grid(std::string(UMBRA_SHARED_DATA_DIR) + "/luxembourg/elev.tif");
    const std::vector<Item> items{{"taunton joined", t.grid, t.footprints, 0.5},
                                  {"taunton bare", t.grid, {}, 0.5},
                                  {"luxembourg bare", lux, {}, 0.5},
                                  {"luxembourg bare", lux, {}, 5.0}};
    std::printf("== surface bound vs node bound, medians of %d (ratios: surface / node)\n", repeats);
    for (const Item& it : items) {
        const Vec3 origin{std::round(it.grid.origin_x + 0.5 * it.grid.cols * it.grid.cell_dx),
                          std::round(it.grid.origin_y - 0.5 * it.grid.rows * it.grid.cell_dy), 0};
        const TerrainMesh terrain = facet_grid(it.grid, origin);
        const JoinResult j = join_buildings(terrain, it.grid, it.footprints, JoinOptions{}, false);
        const TriangleMesh& source = it.footprints.empty() ? terrain.mesh : j.mesh;
        DecimateResult r[2];
        double wall[2], cpu[2];
        for (int mode = 0; mode < 2; ++mode) {
            DecimateOptions dopt;
            dopt.max_vertical_error_m = it.bound_m;
            dopt.surface_bound = mode == 1;
            std::vector<double> tw, tc;
            for (int rep = 0; rep < repeats; ++rep) {
                const auto t0 = Clock::now();
                const double c0 = cpu_s();
                r[mode] = decimate(source, dopt, &it.grid);
                tw.push_back(since(t0)), tc.push_back(cpu_s() - c0);
            }
            wall[mode] = median(tw), cpu[mode] = median(tc);
            std::printf("  %-16s %.1f m %-7s %8zu -> %7zu triangles, node max %.3f m, surface max %.3f m, %.3f s "
                        "(cpu %.3f s)\n",
                        it.name.c_str(), it.bound_m, mode ? "surface" : "node", r[mode].triangles_before,
                        r[mode].triangles_after, r[mode].max_vertical_error_m, r[mode].surface_max_vertical_error_m,
                        wall[mode], cpu[mode]);
        }
        std::printf("  %-16s %.1f m ratio   triangles %.2fx, time %.2fx (cpu %.2fx)\n", it.name.c_str(), it.bound_m,
                    double(r[1].triangles_after) / double(std::max<std::size_t>(1, r[0].triangles_after)),
                    wall[1] / std::max(1e-9, wall[0]), cpu[1] / std::max(1e-9, cpu[0]));
        std::fflush(stdout);
    }
}

// Each case in a child process: its peak RSS is its own.
void in_child(const std::function<void()>& body, const std::string& name) {
    std::fflush(stdout);
    const pid_t pid = fork();
    if (pid == 0) {
        body();
        std::fflush(stdout);
        _exit(0);
    }
    int status = 0;
    rusage ru{};
    wait4(pid, &status, 0, &ru);
    ++g_result_count;
    std::printf("  peak memory %s: %.0f MiB (exit %d)\n", name.c_str(), ru.ru_maxrss / 1024.0, WEXITSTATUS(status));
}

}  // namespace

int main(int argc, char** argv) {
    bool full = false, quick = false;
    int only_city = 0;
    bool decimation = false, surface = false;
    for (int i = 1; i < argc; ++i) {
        surface = surface || std::strcmp(argv[i], "--surface-bound") == 0;
        decimation = decimation || std::strcmp(argv[i], "--decimation") == 0;
        full = full || std::strcmp(argv[i], "--full") == 0;
        quick = quick || std::strcmp(argv[i], "--quick") == 0;
        if (std::strcmp(argv[i], "--city") == 0 && i + 1 < argc) only_city = std::atoi(argv[++i]);
    }
    if (surface) {
        run_surface_cost(quick ? 1 : 3);
        return 0;
    }
    if (decimation) {
        run_decimation(taunton(), quick ? 1 : 3);
        return 0;
    }
    if (only_city > 0) {  // one synthetic city only: --city 100000
        in_child([&] { run_case(synthetic_city(only_city), 1, false, false); }, "city " + std::to_string(only_city));
        return 0;
    }
    g_results = static_cast<CaseTimes*>(
        mmap(nullptr, sizeof(CaseTimes) * max_results, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0));
    if (g_results == MAP_FAILED) g_results = nullptr;
    std::printf("umbra scene benchmark: decimation at max_vertical_error_m = 0.5, merge_grade = 1\n");
    in_child([&] { run_case(taunton(), quick ? 1 : 3, true, true); }, "taunton");
    std::vector<int> sizes{1000};
    if (!quick) sizes.push_back(10000);
    if (full) sizes.push_back(100000);
    for (int n : sizes) in_child([&] { run_case(synthetic_city(n), 1, false, false); }, "city " + std::to_string(n));
    std::printf("\nn log n check: time ratio between consecutive sizes vs (n2 log n2)/(n1 log n1), n = joined "
                "triangles (time ratio / n log n ratio near 1: n log n scaling); case 0 is Taunton, whose certify(decimated) "
                "also computes the Hausdorff distance (the cities' do not)\n");
    for (int i = 1; g_results && i < std::min(g_result_count, max_results); ++i) {
        const CaseTimes &a = g_results[i - 1], &b = g_results[i];
        if (!(a.joined_tris > 1 && b.joined_tris > 1)) continue;  // a child that failed wrote nothing
        const double nlogn = b.joined_tris * std::log(b.joined_tris) / (a.joined_tris * std::log(a.joined_tris));
        std::printf("  case %d -> %d: n %.0f -> %.0f, n log n ratio %.3f\n", i - 1, i, a.joined_tris, b.joined_tris,
                    nlogn);
        const char* names[] = {"build", "decimate", "certify(decimated)", "certify(raw)"};
        const double ta[] = {a.build_s, a.decimate_s, a.certify_s, a.certify_raw_s};
        const double tb[] = {b.build_s, b.decimate_s, b.certify_s, b.certify_raw_s};
        for (int k = 0; k < 4; ++k)
            std::printf("    %-20s %8.3f s -> %8.3f s: time ratio %7.3f, / n log n ratio %6.3f\n", names[k], ta[k],
                        tb[k], tb[k] / ta[k], tb[k] / ta[k] / nlogn);
    }
    return 0;
}
