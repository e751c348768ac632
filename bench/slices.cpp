// Slice-reconstruction benchmark: time and peak memory for the prostate RT structure set, synthetic stacks
// of S slices × 50 contours (10 vertices each; S = 25, 50, 100, 200 -> 12.5k .. 100k contour vertices) and the volcano
// contours (with the score against the grid next to a CDT TIN, and their ratio on the common nodes). Each case runs
// in a child process so that its peak resident memory is its own.
//   build/bench/umbra_bench_slices [--quick]
//   build/bench/umbra_bench_slices --label L STEP [faces]   one brain stack (L = 0: the mask) in this process;
//                                               UMBRA_SLICES_WHERE=1 also prints where the fidelity's one-sided
//                                               maxima are and every warning (which groups were capped, and why)
//   build/bench/umbra_bench_slices --diagnose   where the volcano's error comes from (by triangle kind, error map);
//                                               UMBRA_DIAG_DUMP=PREFIX also writes PREFIXs.txt / PREFIXC.txt, one
//                                               line per node: col row grid top-most lowest kind
#include <sys/resource.h>
#include <time.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "umbra/base/constants.hpp"
#include "umbra/geo/contours.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/modeling/slices.hpp"
#include "umbra/modeling/slices_terrain.hpp"
#include "umbra/modeling/slices_volume.hpp"
#include "modeling/slices_volumes.hpp"

using namespace umbra;
using namespace umbra::modeling;

namespace {

ContourStack synthetic(int slices, int contours, int vertices) {
    ContourStack s;
    s.name = "synthetic";
    s.source = "synthetic";
    const int cols = 10;
    for (int k = 0; k < slices; ++k) {
        Slice sl;
        sl.z = k;
        const double t = static_cast<double>(k) / std::max(1, slices - 1);
        for (int c = 0; c < contours; ++c) {
            const double cx = 4.0 * (c % cols) + 0.4 * std::sin(7 * t + c);
            const double cy = 4.0 * (c / cols) + 0.4 * std::cos(5 * t + c);
            const double r = 1.0 + 0.5 * std::sin(3 * t + 0.7 * c);
            Contour con;
            con.id = "s" + std::to_string(k) + "c" + std::to_string(c);
            for (int v = 0; v < vertices; ++v) {
                const double a = 2 * umbra::pi * (v + 0.1 * c) / vertices;
                con.points.push_back({cx + r * std::cos(a), cy + r * std::sin(a) * (1 + 0.2 * std::sin(2 * a + t))});
            }
            sl.contours.push_back(std::move(con));
        }
        s.slices.push_back(std::move(sl));
    }
    return s;
}

/// Runs `body` in a child; prints its line with the child's wall time, peak RSS and CPU time; returns the CPU time (s).
double run_case(const std::string& name, const std::function<std::string()>& body) {
    int pipefd[2];
    if (pipe(pipefd) != 0) return -1;
    std::fflush(stdout);
    const pid_t pid = fork();
    if (pid == 0) {
        close(pipefd[0]);
        const auto t0 = std::chrono::steady_clock::now();
        std::string text;
        try {
            text = body();
        } catch (const std::exception& e) {
            text = std::string("FAILED: ") + e.what();
        }
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        char buf[64];
        std::snprintf(buf, sizeof buf, "%9.3f s  ", s);
        text = buf + text;
        if (write(pipefd[1], text.data(), text.size()) < 0) _exit(1);
        _exit(0);
    }
    close(pipefd[1]);
    std::string text;
    char buf[4096];
    ssize_t n;
    while ((n = read(pipefd[0], buf, sizeof buf)) > 0) text.append(buf, static_cast<std::size_t>(n));
    close(pipefd[0]);
    int status = 0;
    rusage ru{};
    wait4(pid, &status, 0, &ru);
    const double cpu = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                       1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
    std::printf("%-28s %s  peak %7.1f MB, child CPU %.2f s\n", name.c_str(), text.c_str(), ru.ru_maxrss / 1024.0, cpu);
    std::fflush(stdout);
    // The child's CPU time (user + system): on a shared, loaded machine its wall time says more about the others.
    return cpu;
}

std::string summary(const ReconstructReport& r) {
    char buf[256];
    long genus = 0;
    for (const auto& c : r.components) genus += c.genus;
    std::snprintf(buf, sizeof buf, "%7zu vertices in, %8zu triangles, closed %d manifold %d, components %zu, genus %ld",
                  r.contour_vertices, r.triangles, r.closed, r.manifold, r.components.size(), genus);
    return buf;
}

/// Where the volcano's error comes from: every grid node is scored on the top-most triangle over it, and
/// the triangle is put in one category by its vertices' heights: "flat" (all three at one height), "steiner" (a
/// vertex off every level: a Steiner point, a corner, a dome vertex), "border" (a vertex on the map rectangle),
/// "base" (a vertex below the lowest level), "sloped" (vertices on two levels). Also counted: nodes under more than
/// one surface height (a surface that is not a height field; the score takes the top-most). Per category: nodes,
/// RMS, mean, max |error|, and the split of the nodes whose grid height is exactly on a 5 m level. Then an error
/// map, one character per node (north up).
void diagnose_volcano(const TriangleMesh& m, const geo::ElevationGrid& g, const std::vector<double>& levels,
                      const MapRect& rect, const char* name) {
    auto on_level = [&](double z) {
        for (double h : levels)
            if (std::abs(z - h) < 1e-9) return true;
        return false;
    };
    const double tol = 1e-6;
    auto on_border = [&](const Vec3& v) {
        return std::abs(v.x - rect.x0) < tol || std::abs(v.x - rect.x1) < tol || std::abs(v.y - rect.y0) < tol ||
               std::abs(v.y - rect.y1) < tol;
    };
    const char* names[] = {"flat", "steiner", "border", "base", "sloped"};
    struct Acc {
        std::size_t n = 0, n_level = 0;
        double s = 0, s2 = 0, s2_level = 0, mx = 0;
    } acc[5];
    std::string map;
    const char* dump_prefix = std::getenv("UMBRA_DIAG_DUMP");
    std::FILE* dump = dump_prefix ? std::fopen((std::string(dump_prefix) + name[0] + ".txt").c_str(), "w") : nullptr;
    std::size_t folded = 0;
    double fold_max = 0;
    for (int r = 0; r < g.rows; ++r) {
        for (int c = 0; c < g.cols; ++c) {
            const Vec2 p{g.node_x(c), g.node_y(r)};
            double z = -1e300, zlow = 1e300;
            int cat = -1;
            for (const auto& t : m.triangles) {
                const Vec3 &a = m.vertices[t[0]], &b = m.vertices[t[1]], &d = m.vertices[t[2]];
                const double det = (b.x - a.x) * (d.y - a.y) - (b.y - a.y) * (d.x - a.x);
                if (std::abs(det) < 1e-12) continue;
                const double u = ((p.x - a.x) * (d.y - a.y) - (p.y - a.y) * (d.x - a.x)) / det;
                const double v = ((b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)) / det;
                if (u < -1e-9 || v < -1e-9 || u + v > 1 + 1e-9) continue;
                const double zt = a.z + u * (b.z - a.z) + v * (d.z - a.z);
                zlow = std::min(zlow, zt);
                if (zt <= z) continue;
                z = zt;
                if (a.z == b.z && b.z == d.z) cat = 0;
                else if (!on_level(a.z) || !on_level(b.z) || !on_level(d.z))
                    cat = a.z < levels.front() || b.z < levels.front() || d.z < levels.front() ? 3 : 1;
                else if (on_border(a) || on_border(b) || on_border(d)) cat = 2;
                else cat = 4;
            }
            if (cat < 0) {
                map += ' ';
                continue;
            }
            const double e = z - g.height_m[g.index(c, r)];
            if (z - zlow > 1e-6) {
                ++folded;
                fold_max = std::max(fold_max, z - zlow);
            }
            if (dump) std::fprintf(dump, "%d %d %g %.4f %.4f %d\n", c, r, g.height_m[g.index(c, r)], z, zlow, cat);
            auto& A = acc[cat];
            ++A.n;
            A.s += e;
            A.s2 += e * e;
            A.mx = std::max(A.mx, std::abs(e));
            if (std::fmod(g.height_m[g.index(c, r)], 5.0) == 0) {
                ++A.n_level;
                A.s2_level += e * e;
            }
            // map: category letter, upper case when |e| >= 1 m; '.' for |e| < 0.5 m
            const char letter = "fpbBs"[cat];
            map += std::abs(e) < 0.5 ? '.'
                   : std::abs(e) < 1 ? static_cast<char>(letter)
                                     : static_cast<char>(std::toupper(letter));
        }
        map += '\n';
    }
    std::size_t total = 0;
    double total2 = 0;
    for (const auto& A : acc) {
        total += A.n;
        total2 += A.s2;
    }
    std::printf("%s: %zu nodes, RMS %.3f m; %zu nodes under more than one surface height (fold, up to %.2f m)\n",
                name, total, std::sqrt(total2 / std::max<std::size_t>(1, total)), folded, fold_max);
    std::printf("  %-7s %6s %8s %8s %8s %10s %12s %10s\n", "kind", "nodes", "RMS m", "mean m", "max m", "share e^2",
                "on-level n", "on-lvl RMS");
    for (int k = 0; k < 5; ++k) {
        const auto& A = acc[k];
        if (!A.n) continue;
        std::printf("  %-7s %6zu %8.3f %8.3f %8.2f %9.1f%% %12zu %10.3f\n", names[k], A.n, std::sqrt(A.s2 / A.n),
                    A.s / A.n, A.mx, 100 * A.s2 / total2, A.n_level,
                    A.n_level ? std::sqrt(A.s2_level / A.n_level) : 0.0);
    }
    if (dump) std::fclose(dump);
    std::printf("  map ('.' |e| < 0.5 m; letter = kind f p b B(base) s, capital |e| >= 1 m):\n%s", map.c_str());
}

/// One traced stack: reconstruction checks and fidelity against its voxels, on one line.
std::string traced_case(const LabelVolume& v, const LabelTraceOptions& o, const std::string& name,
                        bool fidelity = true) {
    auto st = trace_label_stack(v, o, name);
    const ContourStack input = st;
    const auto t0 = std::chrono::steady_clock::now();
    timespec c0{}, c1{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c0);
    ReconstructOptions ro;
    if (const char* c = std::getenv("UMBRA_SLICES_CAPS"); c && std::string(c) == "dome") ro.caps = CapShape::dome;
    else ro.caps = CapShape::prism;  // label slices stand for voxel slabs
    const auto r = reconstruct_surface(st, ro);
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c1);
    const double cpu = static_cast<double>(c1.tv_sec - c0.tv_sec) + 1e-9 * static_cast<double>(c1.tv_nsec - c0.tv_nsec);
    const auto& rep = r.report;
    std::string gen;
    for (const auto& c : rep.components) gen += (gen.empty() ? "" : ",") + std::to_string(c.genus);
    if (rep.components.size() > 8) gen = std::to_string(rep.components.size()) + " components";
    char buf[768];
    int n = std::snprintf(buf, sizeof buf,
                          "%zu sl %zu ct %6zu v -> %6zu tri, %.2f s (%.2f s CPU); closed %d manifold %d oriented %d "
                          "self-x-free %s; genus [%s]",
                          rep.slices, rep.contours, rep.contour_vertices, rep.triangles, sec, cpu, rep.closed, rep.manifold,
                          rep.oriented,
                          rep.self_intersection_checked ? (rep.self_intersection_free ? "1" : "0") : "unchecked",
                          gen.c_str());
    if (fidelity) {
        const auto f = measure_fidelity(r.mesh, input, v, o);
        std::snprintf(buf + n, sizeof buf - n,
                      "; volume vs voxels %+.2f %% vs contours %+.2f %%, area median %.2f %% max %.2f %%, "
                      "Hausdorff %.2f mean %.3f voxel diagonals; capped groups %zu (%zu joined at mid-height)",
                      100 * f.volume_error, 100 * f.contour_volume_error, 100 * f.area_error_median,
                      100 * f.area_error_max, f.hausdorff, f.mean_distance, rep.capped_groups, rep.staircase_joints);
        if (std::getenv("UMBRA_SLICES_WHERE")) {
            // Where the one-sided maxima are (UMBRA_SLICES_WHERE=1), and every warning of the report.
            const auto& a = f.mesh_to_voxels_at;
            const auto& c = f.voxels_to_mesh_at;
            std::printf("  mesh->voxels %.3f at (%.2f, %.2f, %.2f); voxels->mesh %.3f at (%.2f, %.2f, %.2f)\n",
                        f.mesh_to_voxels, a.x, a.y, a.z, f.voxels_to_mesh, c.x, c.y, c.z);
            for (const auto& w : rep.warnings) std::printf("  warning: %s\n", w.c_str());
        }
    }
    std::string out = buf;
    if (!rep.mesh.problems.empty())
        out += " {" + std::to_string(rep.mesh.problems.size()) + " mesh problems: " + rep.mesh.problems[0] + "}";
    if (!rep.warnings.empty()) out += " [" + std::to_string(rep.warnings.size()) + " warnings: " + rep.warnings[0] + "]";
    return out;
}

/// Nearest-neighbour in-plane upsampling (f × f voxels of spacing / f): the same anatomy with f times the contour
/// vertices, for the growth figures.
LabelVolume upsample(const LabelVolume& v, int f) {
    LabelVolume u;
    u.size = {v.size[0] * f, v.size[1] * f, v.size[2]};
    u.spacing = {v.spacing[0] / f, v.spacing[1] / f, v.spacing[2]};
    u.source = v.source + " (x" + std::to_string(f) + ")";
    u.labels.resize(static_cast<std::size_t>(u.size[0]) * u.size[1] * u.size[2]);
    for (int k = 0; k < u.size[2]; ++k)
        for (int j = 0; j < u.size[1]; ++j)
            for (int i = 0; i < u.size[0]; ++i)
                u.labels[static_cast<std::size_t>(i) + static_cast<std::size_t>(u.size[0]) * (j + u.size[1] * k)] =
                    v.at(i / f, j / f, k);
    return u;
}

void stacks_part(bool quick) {
    const std::string brain = UMBRA_SLICES_DATA_DIR "-brain/";
    const auto labels = read_nifti_labels(brain + "KmeansTest_T1KmeansPrelimSegmentation.nii.gz");
    const auto mask = read_nifti_labels(brain + "KmeansTest_T1RawSkullStrip.nii.gz");
    std::printf("-- traced stacks (marching squares per slice): checks and fidelity vs the voxels\n");
    for (int step : {3, 1}) {
        if (quick && step == 1) break;
        const std::string sfx = step == 1 ? "" : " every 3rd";
        run_case("brain mask" + sfx, [&] { return traced_case(mask, {{4, 5, 6}, step}, "brain mask"); });
        for (int l = 2; l <= 6; ++l)
            for (auto outline : {LabelOutline::voxel_faces, LabelOutline::midpoints}) {
                LabelTraceOptions o{{l}, step};
                o.outline = outline;
                run_case("brain label " + std::to_string(l) + sfx +
                             (outline == LabelOutline::voxel_faces ? " faces" : " midpts"),
                         [&] { return traced_case(labels, o, "label " + std::to_string(l)); });
            }
    }
    for (const auto& name : umbra::test::analytic_volume_names()) {
        const auto v = umbra::test::analytic_volume(name);
        run_case(name, [&] { return traced_case(v, {{1, 2}, 1}, name); });
    }
    // Growth: the brain mask upsampled in-plane (f = 1, 2, 4, 8, 16: ~f times the contour vertices, up to ~200k).
    std::printf("-- growth (brain mask upsampled in-plane by f)\n");
    std::vector<std::pair<double, double>> growth;
    for (int f : {1, 2, 4, 8, 16}) {
        if (quick && f > 2) break;
        const auto u = upsample(mask, f);
        std::size_t nv = 0;
        for (const auto& s : trace_label_stack(u, {{4, 5, 6}, 1}, "mask").slices)
            for (const auto& c : s.contours) nv += c.points.size();
        const double sec = run_case("brain mask x" + std::to_string(f),
                                    [&] { return traced_case(u, {{4, 5, 6}, 1}, "brain mask", false); });
        growth.push_back({static_cast<double>(nv), sec});
    }
    for (std::size_t k = 1; k < growth.size(); ++k) {
        const double n0 = growth[k - 1].first, n1 = growth[k].first;
        std::printf("  %7.0f -> %7.0f contour vertices: time x %.2f (n log n: x %.2f; ratio %.2f)\n", n0, n1,
                    growth[k].second / growth[k - 1].second, n1 * std::log(n1) / (n0 * std::log(n0)),
                    (growth[k].second / growth[k - 1].second) / (n1 * std::log(n1) / (n0 * std::log(n0))));
    }
}

}  // namespace

int main(int argc, char** argv) {
    const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
    const bool diagnose = argc > 1 && std::strcmp(argv[1], "--diagnose") == 0;
    if (diagnose) {
        const std::string volcano = UMBRA_SHARED_DATA_DIR "/volcano-contours/volcano_contours_5m.geojson";
        const auto lines = iso_lines_from(geo::read_contour_lines(volcano, "elev"));
        const auto g = geo::read_elevation_grid(UMBRA_SHARED_DATA_DIR "/volcano/volcano.asc");
        const auto t = terrain_from_contours(lines);
        std::vector<double> levels;
        for (const auto& l : lines) levels.push_back(l.elevation_m);
        std::sort(levels.begin(), levels.end());
        levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
        diagnose_volcano(t.surface, g, levels, t.rect, "slices");
        diagnose_volcano(contour_tin(lines), g, levels, t.rect, "CDT TIN");
        return 0;
    }
    if (argc > 3 && std::strcmp(argv[1], "--label") == 0) {
        // One brain stack: --label L STEP (L = 0: the brain mask), in this process (for profiling).
        const std::string brain = UMBRA_SLICES_DATA_DIR "-brain/";
        const int l = std::atoi(argv[2]), step = std::atoi(argv[3]);
        const auto v = read_nifti_labels(brain + (l == 0 ? "KmeansTest_T1RawSkullStrip.nii.gz"
                                                          : "KmeansTest_T1KmeansPrelimSegmentation.nii.gz"));
        LabelTraceOptions o;
        o.labels = l == 0 ? std::vector<std::int32_t>{4, 5, 6} : std::vector<std::int32_t>{l};
        o.slice_step = step;
        if (argc > 4 && std::strcmp(argv[4], "faces") == 0) o.outline = LabelOutline::voxel_faces;
        std::printf("%s\n", traced_case(v, o, "label " + std::to_string(l)).c_str());
        return 0;
    }
    std::printf("umbra slice reconstruction benchmark (each case in its own process)\n");
    const bool stacks_only = argc > 1 && std::strcmp(argv[1], "--stacks") == 0;
    stacks_part(quick);
    if (stacks_only) return 0;
    const std::string prostate = UMBRA_SLICES_DATA_DIR "/prostate_rtstruct_contours.txt";
    run_case("prostate RT structure set", [&] {
        auto stacks = read_contour_stacks(prostate);
        std::string out;
        std::size_t ok = 0;
        for (auto& s : stacks) {
            ReconstructOptions o;
            const auto r = reconstruct_surface(s, o);
            ok += r.report.closed && r.report.manifold;
        }
        return std::to_string(stacks.size()) + " ROIs, " + std::to_string(ok) + " closed manifolds";
    });
    std::vector<std::pair<double, double>> growth;  // (contour vertices, seconds)
    for (int slices : {25, 50, 100, 200}) {
        if (quick && slices > 50) break;
        const double sec = run_case("synthetic " + std::to_string(slices) + " x 50 contours", [=] {
            auto s = synthetic(slices, 50, 10);
            ReconstructOptions o;
            o.check_self_intersection = false;
            return summary(reconstruct_surface(s, o).report);
        });
        growth.push_back({slices * 50.0 * 10.0, sec});
    }
    // Cost growth: each doubling of the input against what n log n predicts for it.
    for (std::size_t k = 1; k < growth.size(); ++k) {
        const double n0 = growth[k - 1].first, n1 = growth[k].first;
        std::printf("  %6.0f -> %6.0f vertices: time x %.2f (n log n: x %.2f)\n", n0, n1,
                    growth[k].second / growth[k - 1].second, n1 * std::log(n1) / (n0 * std::log(n0)));
    }
    if (!quick)
        run_case("synthetic 200 x 50 + self-x", [=] {
            auto s = synthetic(200, 50, 10);
            const auto r = reconstruct_surface(s, {}).report;
            return summary(r) + ", self-intersection-free " + std::to_string(r.self_intersection_free);
        });
    const std::string volcano = UMBRA_SHARED_DATA_DIR "/volcano-contours/volcano_contours_5m.geojson";
    const std::string grid = UMBRA_SHARED_DATA_DIR "/volcano/volcano.asc";
    if (std::filesystem::exists(volcano) && std::filesystem::exists(grid)) {
        run_case("volcano contours (slices)", [&] {
            const auto lines = iso_lines_from(geo::read_contour_lines(volcano, "elev"));
            const auto t = terrain_from_contours(lines);
            const auto g = geo::read_elevation_grid(grid);
            const auto s = score_against_grid(t.surface, g);
            char buf[512];
            std::snprintf(buf, sizeof buf,
                          "%zu levels, %zu triangles (%zu Steiner points, %zu flat), RMS %.3f m, max %.2f m "
                          "(%zu nodes)",
                          t.report.slices, t.surface.triangles.size(), t.tiling.steiner_points,
                          t.tiling.flat_triangles, s.rms_m, s.max_m, s.nodes);
            return std::string(buf);
        });
        run_case("volcano contours (CDT TIN)", [&] {
            const auto lines = iso_lines_from(geo::read_contour_lines(volcano, "elev"));
            const auto tin = contour_tin(lines);
            const auto g = geo::read_elevation_grid(grid);
            const auto s = score_against_grid(tin, g);
            char buf[256];
            std::snprintf(buf, sizeof buf, "%zu triangles, RMS %.3f m, max %.2f m (%zu nodes, %zu outside)",
                          tin.triangles.size(), s.rms_m, s.max_m, s.nodes, s.missed);
            return std::string(buf);
        });
        // The comparison on the nodes both surfaces cover (the TIN only reaches the contours' convex hull).
        run_case("volcano slices vs TIN", [&] {
            const auto lines = iso_lines_from(geo::read_contour_lines(volcano, "elev"));
            const auto g = geo::read_elevation_grid(grid);
            const auto s = score_against_grid(terrain_from_contours(lines).surface, g);
            const auto st = score_against_grid(contour_tin(lines), g);
            const auto a = common_nodes(s, st), b = common_nodes(st, s);
            char buf[256];
            std::snprintf(buf, sizeof buf,
                          "%zu common nodes: slices RMS %.3f m, max %.2f m; TIN RMS %.3f m, max %.2f m; "
                          "ratio RMS %.3f, max %.3f",
                          a.nodes, a.rms_m, a.max_m, b.rms_m, b.max_m, a.rms_m / b.rms_m, a.max_m / b.max_m);
            return std::string(buf);
        });
    }
    return 0;
}
