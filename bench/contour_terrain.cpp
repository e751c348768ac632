// Contour-terrain benchmark (issue 13 item 5): terrain_from_contours on real contour maps, where its time goes (per
// step), its accuracy against the DEM the lines were traced from (RMS, max) next to a plain CDT TIN of the same
// vertices, the same map translated by 1e6 m (same mesh up to the offset, same time), and the growth of the time
// with the vertex count, printed as ratios against n log n (1.00 = n log n). Times are process CPU seconds, the
// median of --repeats runs (the machine is shared: wall time is printed beside it).
//   build/bench/umbra_bench_contour_terrain [--quick] [--no-solid] [--repeats N] [--hills]
// Maps: the volcano's 5 m contours (gdal_contour, tests/data/shared), the Luxembourg DEM's 10 m and 5 m contours
// (gdal_contour at run time: geographic lines that end at the country's NoData border), and for the growth the
// Luxembourg DEM resampled to UTM 32N (gdalwarp, cubic spline) at 720, 360, 240 and 180 m cells and contoured at
// 1 m: about 5,700 lines each, up to about 550k vertices (the figure: ~5,000 lines / 500k vertices < 30 s).
// --hills adds synthetic hills with a NoData rim (gdal_contour at 3 m, ~5,000 lines, up to ~580k vertices);
// --no-solid skips the closed solid of the real maps. gdal_contour and gdalwarp (gdal-bin) must be on the PATH for
// all but the volcano.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <ctime>
#include <unistd.h>
#include <string>
#include <vector>

#include "umbra/geo/contours.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/modeling/slices_terrain.hpp"

using namespace umbra;
using namespace umbra::modeling;
namespace fs = std::filesystem;

namespace {

double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double cpu_s() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n == 0 ? 0.0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int g_repeats = 3;

/// terrain_from_contours run g_repeats times: the last result, the median CPU and wall seconds.
ContourTerrain timed_terrain(const std::vector<IsoLine>& lines, const ContourTerrainOptions& o, double& cpu,
                             double& wall) {
    std::vector<double> c, w;
    ContourTerrain t;
    for (int k = 0; k < g_repeats; ++k) {
        const double c0 = cpu_s(), w0 = now_s();
        t = terrain_from_contours(lines, o);
        c.push_back(cpu_s() - c0);
        w.push_back(now_s() - w0);
    }
    cpu = median(c);
    wall = median(w);
    return t;
}

struct MapResult {
    std::size_t lines = 0, vertices = 0;
    double seconds = 0;  ///< median CPU seconds
    double rms_ratio = 0;
};

std::size_t vertex_count(const std::vector<IsoLine>& lines) {
    std::size_t n = 0;
    for (const auto& l : lines) n += l.points.size();
    return n;
}

/// Largest distance of a cap vertex (a surface vertex off the lines) from the nearest level, over the interval.
double worst_cap_excess(const ContourTerrain& t, const std::vector<IsoLine>& lines) {
    std::vector<double> levels;
    for (const auto& l : lines) levels.push_back(l.elevation_m);
    std::sort(levels.begin(), levels.end());
    levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
    double interval = 1e300;
    for (std::size_t k = 1; k < levels.size(); ++k) interval = std::min(interval, levels[k] - levels[k - 1]);
    double worst = 0;
    for (const auto& v : t.surface.vertices) {
        double d = 1e300;
        for (double h : levels) d = std::min(d, std::abs(v.z - h));
        // Between two levels a vertex is within half an interval of one of them; outside the range of the levels
        // (a summit or the lowest part) likewise.
        worst = std::max(worst, d / interval);
    }
    return worst;
}

MapResult run_map(const std::string& name, const std::vector<IsoLine>& lines, const geo::ElevationGrid* dem,
                  bool solid, bool translate) {
    MapResult r;
    r.lines = lines.size();
    r.vertices = vertex_count(lines);
    ContourTerrainOptions o;
    o.closed_solid = solid;
    double wall = 0;
    const auto t = timed_terrain(lines, o, r.seconds, wall);
    const auto& tm = t.timings;
    std::printf("%-22s %6zu lines %8zu vertices: %7.3f s CPU (median of %d; wall %.3f s; last run's steps, CPU: "
                "repair %.3f, join %.3f, border %.3f, closing %.3f, tiling %.3f, closed solid %.3f); %zu triangles, "
                "border %s, %zu repaired, %zu dangling ends\n",
                name.c_str(), r.lines, r.vertices, r.seconds, g_repeats, wall, tm.repair_s, tm.join_s, tm.border_s,
                tm.closing_s,
                tm.tiling_s, tm.closed_solid_s, t.surface.triangles.size(), t.data_border ? "data" : "rectangle",
                t.repaired_lines, t.dangling_ends);
    if (solid)
        std::printf("%-22s closed solid: closed %d, manifold %d, %zu components, %zu boundary edges, %zu "
                    "non-manifold edges, self-intersection free %d\n",
                    "", t.report.closed, t.report.manifold, t.report.components.size(),
                    t.report.mesh.boundary_edges, t.report.mesh.non_manifold_edges, t.report.self_intersection_free);
    std::printf("%-22s worst vertex distance to its nearest level: %.3f interval(s) (limit 0.5)\n", "",
                worst_cap_excess(t, lines));
    if (dem) {
        const auto s = score_against_grid(t.surface, *dem);
        const auto tin = contour_tin(lines);
        const auto st = score_against_grid(tin, *dem);
        const auto sc = common_nodes(s, st), tc = common_nodes(st, s);
        std::printf("%-22s vs the DEM: contour terrain RMS %.3f m, max %.3f m over %zu nodes (%zu missed); on the "
                    "%zu nodes both cover: terrain RMS %.3f / max %.3f m, TIN RMS %.3f / max %.3f m (ratio %.3f)\n",
                    "", s.rms_m, s.max_m, s.nodes, s.missed, sc.nodes, sc.rms_m, sc.max_m, tc.rms_m, tc.max_m,
                    tc.rms_m > 0 ? sc.rms_m / tc.rms_m : 0.0);
        r.rms_ratio = tc.rms_m > 0 ? sc.rms_m / tc.rms_m : 0.0;
        std::printf("%-22s %s\n", "", sc.rms_m < tc.rms_m ? "beats the TIN" : "DOES NOT beat the TIN");
    }
    if (translate) {
        std::vector<IsoLine> moved = lines;
        for (auto& l : moved)
            for (auto& p : l.points) p.x += 1e6, p.y += 1e6;
        double secs = 0, moved_wall = 0;
        const auto u = timed_terrain(moved, o, secs, moved_wall);
        double worst = 0;
        const bool same = u.surface.vertices.size() == t.surface.vertices.size() &&
                          u.surface.triangles == t.surface.triangles;
        if (same)
            for (std::size_t i = 0; i < t.surface.vertices.size(); ++i) {
                const auto &a = t.surface.vertices[i], &b = u.surface.vertices[i];
                worst = std::max({worst, std::abs(b.x - 1e6 - a.x), std::abs(b.y - 1e6 - a.y), std::abs(b.z - a.z)});
            }
        std::printf("%-22s translated by 1e6 m: %.3f s CPU (ratio %.2f), same triangles %d (%zu vs %zu), largest "
                    "vertex difference %.2e m\n",
                    "", secs, secs / std::max(r.seconds, 1e-9), same, u.surface.triangles.size(),
                    t.surface.triangles.size(), worst);
    }
    return r;
}

bool have_gdal_contour() { return std::system("command -v gdal_contour >/dev/null 2>&1") == 0; }

std::vector<IsoLine> contour(const std::string& dem, double interval, const fs::path& out) {
    fs::remove(out);
    const std::string cmd = "gdal_contour -q -a elev -i " + std::to_string(interval) + " '" + dem + "' '" +
                            out.string() + "'";
    if (std::system(cmd.c_str()) != 0) throw std::runtime_error("failed: " + cmd);
    return iso_lines_from(geo::read_contour_lines(out.string(), "elev"));
}

/// The DEM resampled to `crs` at `cell_m` (gdalwarp, cubic spline, as floats; NoData kept). Kept as Int16, whole-metre
/// heights fall on the 1 m levels at many nodes and gdal_contour traces lines through the nodes themselves.
std::string warp(const std::string& dem, const std::string& crs, double cell_m, const fs::path& out) {
    fs::remove(out);
    const std::string c = std::to_string(cell_m);
    const std::string cmd = "gdalwarp -q -ot Float32 -t_srs " + crs + " -tr " + c + " " + c + " -r cubicspline '" + dem + "' '" +
                            out.string() + "'";
    if (std::system(cmd.c_str()) != 0) throw std::runtime_error("failed: " + cmd);
    return out.string();
}

/// Synthetic hills: 2,500 Gaussian bumps (widths 0.4-1.6 % of the map, heights +-60 m) on a tilted plane, on an
/// n x n grid of 10 m cells, NoData outside an ellipse with a wavy rim, written as an ESRI ASCII grid in local
/// metres. The same terrain at every n (coordinates scale with the map), so that contoured at 3 m it gives about
/// the same ~5,000 lines at every size, with a vertex count that grows with n.
void write_hills(const fs::path& path, int n) {
    std::ofstream f(path);
    f << "ncols " << n << "\nnrows " << n << "\nxllcorner 0\nyllcorner 0\ncellsize 10\nNODATA_value -9999\n";
    const double L = 10.0 * n;
    const int bumps = 2500;
    for (int r = 0; r < n; ++r) {
        for (int c = 0; c < n; ++c) {
            const double x = (c + 0.5) * 10, y = L - (r + 0.5) * 10;
            const double u = x / L - 0.5, v = y / L - 0.5;
            const double rim = 0.45 + 0.03 * std::sin(9 * std::atan2(v, u));
            if (std::hypot(u, v * 1.1) > rim) {
                f << "-9999 ";
                continue;
            }
            double z = 100 + 40 * u + 20 * v;
            for (int k = 0; k < bumps; ++k) {
                const double cx = 0.5 + 0.45 * std::sin(1.7 * k + 0.3 * k * k);
                const double cy = 0.5 + 0.45 * std::cos(2.3 * k + 1.1 + 0.7 * k * k);
                const double w = 0.004 * (1 + 3 * (0.5 + 0.5 * std::sin(3.1 * k)));
                const double du = x / L - cx, dv = y / L - cy;
                const double q = (du * du + dv * dv) / (2 * w * w);
                if (q < 30) z += 60 * std::sin(0.9 * k + 0.4) * std::exp(-q);
            }
            f << z << ' ';
        }
        f << '\n';
    }
}

}  // namespace

void print_growth(const std::vector<MapResult>& runs) {
    std::printf("== growth ratios: (t_k / t_0) / (n_k log n_k / n_0 log n_0), 1.00 = n log n (CPU medians)\n");
    for (std::size_t k = 0; k < runs.size(); ++k) {
        const double n0 = static_cast<double>(runs[0].vertices), nk = static_cast<double>(runs[k].vertices);
        const double ratio = (runs[k].seconds / runs[0].seconds) / ((nk * std::log(nk)) / (n0 * std::log(n0)));
        std::printf("  %6zu lines %8zu vertices %8.3f s   ratio vs n log n %.2f   RMS vs TIN %.3f%s\n", runs[k].lines,
                    runs[k].vertices, runs[k].seconds, ratio, runs[k].rms_ratio,
                    runs[k].vertices >= 400000 ? (runs[k].seconds < 30 ? "   (< 30 s: met)" : "   (>= 30 s: NOT met)")
                                               : "");
    }
}

int main(int argc, char** argv) {
    bool quick = false, solid = true, hills = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--quick") quick = true;
        else if (a == "--no-solid") solid = false;
        else if (a == "--hills") hills = true;
        else if (a == "--repeats" && i + 1 < argc) g_repeats = std::max(1, std::atoi(argv[++i]));
        else {
            std::fprintf(stderr, "usage: %s [--quick] [--no-solid] [--repeats N] [--hills]\n", argv[0]);
            return 2;
        }
    }
    std::setvbuf(stdout, nullptr, _IOLBF, 0);
    const std::string shared = UMBRA_SHARED_DATA_DIR;
    std::printf("== real maps (closed solid %s)\n", solid ? "on" : "off");
    {
        const auto lines = iso_lines_from(geo::read_contour_lines(shared + "/volcano-contours/volcano_contours_5m.geojson"));
        const auto grid = geo::read_elevation_grid(shared + "/volcano/volcano.asc");
        run_map("volcano 5 m", lines, &grid, solid, true);
    }
    if (!have_gdal_contour()) {
        std::printf("gdal_contour not found: the Luxembourg and synthetic maps are skipped\n");
        return 0;
    }
    const fs::path tmp = fs::temp_directory_path() / ("umbra_bench_contours_" + std::to_string(::getpid()));
    fs::create_directories(tmp);
    const std::string dem = shared + "/luxembourg/elev.tif";
    {
        const auto grid = geo::read_elevation_grid(dem);  // resampled to UTM 32N, as the lines are
        for (double iv : {10.0, 5.0}) {
            const auto lines = contour(dem, iv, tmp / ("lux" + std::to_string(int(iv)) + ".geojson"));
            run_map("luxembourg " + std::to_string(int(iv)) + " m", lines, &grid, solid, true);
        }
    }
    std::printf("== growth, real: the Luxembourg DEM resampled to UTM 32N (cubic spline) at fewer metres a cell, "
                "contoured at 1 m (surface only)\n");
    {
        std::vector<MapResult> runs;
        const std::vector<int> cells = quick ? std::vector<int>{720, 360} : std::vector<int>{720, 360, 240, 180};
        for (int c : cells) {
            const std::string up = warp(dem, "EPSG:32632", c, tmp / ("lux_" + std::to_string(c) + ".tif"));
            const auto lines = contour(up, 1.0, tmp / ("lux_" + std::to_string(c) + ".geojson"));
            const auto grid = geo::read_elevation_grid(up);
            runs.push_back(run_map("luxembourg " + std::to_string(c) + " m cells", lines, &grid, false,
                                   c == cells.back()));
        }
        print_growth(runs);
    }
    if (hills) {
        std::printf("== growth, synthetic hills with a NoData rim, 10 m cells, contoured by gdal_contour at 3 m "
                    "(surface only)\n");
        std::vector<int> sizes = quick ? std::vector<int>{250, 450} : std::vector<int>{250, 450, 650, 900};
        std::vector<MapResult> runs;
        for (int n : sizes) {
            const fs::path asc = tmp / ("hills" + std::to_string(n) + ".asc");
            write_hills(asc, n);
            const auto lines = contour(asc.string(), 3.0, tmp / ("hills" + std::to_string(n) + ".geojson"));
            const auto grid = geo::read_elevation_grid(asc.string());
            runs.push_back(run_map("hills " + std::to_string(n) + "x" + std::to_string(n), lines, &grid, false,
                                   n == sizes.back()));
        }
        print_growth(runs);
    }
    fs::remove_all(tmp);
    return 0;
}
