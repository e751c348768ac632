// Slice-reconstruction benchmark (issue 5): time and peak memory for the prostate RT structure set, synthetic stacks
// of S slices × 50 contours (10 vertices each; S = 25, 50, 100, 200 -> 12.5k .. 100k contour vertices) and the volcano
// contours (with the score against the grid next to a CDT TIN). Each case runs in a child process so that its peak
// resident memory is its own.
//   build/bench/umbra_bench_slices [--quick]
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <string>

#include "umbra/geo/raster.hpp"
#include "umbra/modeling/slices.hpp"
#include "umbra/modeling/slices_terrain.hpp"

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
            const double cx = 4.0 * (c % cols) + 0.4 * std::sin(7 * t + c), cy = 4.0 * (c / cols) + 0.4 * std::cos(5 * t + c);
            const double r = 1.0 + 0.5 * std::sin(3 * t + 0.7 * c);
            Contour con;
            con.id = "s" + std::to_string(k) + "c" + std::to_string(c);
            for (int v = 0; v < vertices; ++v) {
                const double a = 2 * M_PI * (v + 0.1 * c) / vertices;
                con.points.push_back({cx + r * std::cos(a), cy + r * std::sin(a) * (1 + 0.2 * std::sin(2 * a + t))});
            }
            sl.contours.push_back(std::move(con));
        }
        s.slices.push_back(std::move(sl));
    }
    return s;
}

/// Runs `body` in a child; prints its line with the child's wall time and peak RSS.
void run_case(const std::string& name, const std::function<std::string()>& body) {
    int pipefd[2];
    if (pipe(pipefd) != 0) return;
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
    std::printf("%-28s %s  peak %7.1f MB\n", name.c_str(), text.c_str(), ru.ru_maxrss / 1024.0);
    std::fflush(stdout);
}

std::string summary(const ReconstructReport& r) {
    char buf[256];
    long genus = 0;
    for (const auto& c : r.components) genus += c.genus;
    std::snprintf(buf, sizeof buf, "%7zu vertices in, %8zu triangles, closed %d manifold %d, components %zu, genus %ld",
                  r.contour_vertices, r.triangles, r.closed, r.manifold, r.components.size(), genus);
    return buf;
}

}  // namespace

int main(int argc, char** argv) {
    const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
    std::printf("umbra slice reconstruction benchmark (each case in its own process)\n");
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
    for (int slices : {25, 50, 100, 200}) {
        if (quick && slices > 50) break;
        run_case("synthetic " + std::to_string(slices) + " x 50 contours", [=] {
            auto s = synthetic(slices, 50, 10);
            ReconstructOptions o;
            o.check_self_intersection = false;
            return summary(reconstruct_surface(s, o).report);
        });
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
            const auto lines = read_iso_lines(volcano);
            const auto t = terrain_from_contours(lines);
            const auto g = geo::read_elevation_grid(grid);
            const auto s = score_against_grid(t.surface, g);
            char buf[256];
            std::snprintf(buf, sizeof buf, "%zu levels, %zu triangles, RMS %.3f m, max %.2f m (%zu nodes)",
                          t.report.slices, t.surface.triangles.size(), s.rms_m, s.max_m, s.nodes);
            return std::string(buf);
        });
        run_case("volcano contours (CDT TIN)", [&] {
            const auto lines = read_iso_lines(volcano);
            const auto tin = contour_tin(lines);
            const auto g = geo::read_elevation_grid(grid);
            const auto s = score_against_grid(tin, g);
            char buf[256];
            std::snprintf(buf, sizeof buf, "%zu triangles, RMS %.3f m, max %.2f m (%zu nodes, %zu outside)",
                          tin.triangles.size(), s.rms_m, s.max_m, s.nodes, s.missed);
            return std::string(buf);
        });
    }
    return 0;
}
