// Terrain from iso-altitude contours: the volcano's 5 m contours closed on the map rectangle, reconstructed with the
// slice machinery and scored against the grid they were traced from, next to a plain CDT TIN.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "umbra/base/constants.hpp"
#include "umbra/geo/contours.hpp"
#include "umbra/base/error.hpp"
#include "umbra/modeling/mesh_checks.hpp"
#include "umbra/modeling/slices_terrain.hpp"

using namespace umbra;
using namespace umbra::modeling;

namespace {
// Copies of shared/data/volcano{,-contours} live in the repo (tests/data/shared): a missing file is a failure.
const std::string k_volcano_lines = UMBRA_SHARED_DATA_DIR "/volcano-contours/volcano_contours_5m.geojson";
const std::string k_volcano_grid = UMBRA_SHARED_DATA_DIR "/volcano/volcano.asc";
}  // namespace

TEST_CASE("volcano contours: closing, reconstruction, score vs the grid and vs a CDT TIN",
          "[modeling][slices][contour-terrain]") {
    const std::string lines_path = k_volcano_lines, grid_path = k_volcano_grid;
    const auto lines = iso_lines_from(geo::read_contour_lines(lines_path, "elev"));
    CHECK(lines.size() == 39);
    const auto grid = geo::read_elevation_grid(grid_path);
    const auto t = terrain_from_contours(lines);
    for (const auto& n : t.closing_notes) INFO(n);
    const auto& r = t.report;
    const auto s = score_against_grid(t.surface, grid);
    const auto tin = contour_tin(lines);
    const auto st = score_against_grid(tin, grid);
    WARN("volcano slices: " << r.slices << " levels, " << t.surface.triangles.size() << " terrain triangles, "
                            << "closed " << r.closed << ", manifold " << r.manifold << ", ambiguous levels "
                            << t.ambiguous_levels << "; RMS " << s.rms_m << " m, max " << s.max_m << " m, mean "
                            << s.mean_m << " m over " << s.nodes << " nodes (" << s.missed << " missed)");
    WARN("volcano CDT TIN: RMS " << st.rms_m << " m, max " << st.max_m << " m, mean " << st.mean_m << " m over "
                                 << st.nodes << " nodes (" << st.missed << " missed)");
    // On the nodes inside the TIN (the convex hull of the contour vertices): the nodes below the lowest contour
    // have no data for either method.
    const auto sc = common_nodes(s, st), tc = common_nodes(st, s);
    WARN("common " << sc.nodes << " nodes: slices RMS " << sc.rms_m << " m, max " << sc.max_m << " m; TIN RMS "
                   << tc.rms_m << " m, max " << tc.max_m << " m");
    // On and off the 5 m levels: the grid holds whole metres, so a quarter of its nodes lie exactly on a level,
    // many on shelves (the east flank's 150 m shelf, x 575-655, y 185-265) that a flat TIN triangle fits exactly.
    // The skeleton points lift such patches, so the gain is off the levels (and on the nodes of flat TIN
    // triangles that are not shelves: ridges, valleys, the summit).
    {
        double on2[2] = {0, 0}, tin2[2] = {0, 0};
        std::size_t n[2] = {0, 0};
        for (std::size_t i = 0; i < s.error_m.size(); ++i) {
            if (std::isnan(s.error_m[i]) || std::isnan(st.error_m[i])) continue;
            const int k = std::fmod(grid.height_m[i], 5.0) == 0 ? 1 : 0;
            on2[k] += s.error_m[i] * s.error_m[i];
            tin2[k] += st.error_m[i] * st.error_m[i];
            ++n[k];
        }
        WARN("nodes off a level (" << n[0] << "): slices RMS " << std::sqrt(on2[0] / n[0]) << " m, TIN "
                                   << std::sqrt(tin2[0] / n[0]) << " m; on a level (" << n[1] << "): slices "
                                   << std::sqrt(on2[1] / n[1]) << " m, TIN " << std::sqrt(tin2[1] / n[1]) << " m");
        CHECK(std::sqrt(on2[0] / n[0]) < std::sqrt(tin2[0] / n[0]));
    }
    // The summit is a spot height (gdal_contour's ring around the single 195 m node comes as one point): a vertex,
    // so the highest node is met exactly.
    {
        std::size_t top = 0;
        for (std::size_t i = 0; i < grid.height_m.size(); ++i)
            if (grid.height_m[i] > grid.height_m[top]) top = i;
        REQUIRE(grid.height_m[top] == 195.0);
        CHECK(std::abs(s.error_m[top]) < 1e-9);
    }
    // A height field: every triangle counter-clockwise seen from above, the projected areas summing to the map
    // rectangle's (with no node missed, the rectangle is covered once), and a 2-manifold with the rectangle as
    // its only boundary.
    {
        double area = 0;
        std::size_t clockwise = 0;
        for (const auto& tr : t.surface.triangles) {
            const Vec3 &a = t.surface.vertices[tr[0]], &b = t.surface.vertices[tr[1]], &c = t.surface.vertices[tr[2]];
            const double a2 = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
            clockwise += a2 <= 0;
            area += 0.5 * a2;
        }
        CHECK(clockwise == 0);
        const double rect_area = (t.rect.x1 - t.rect.x0) * (t.rect.y1 - t.rect.y0);
        CHECK(std::abs(area - rect_area) < 1e-9 * rect_area);
        const auto mc = check_mesh(t.surface);
        CHECK(mc.non_manifold_edges == 0);
        CHECK(mc.non_manifold_vertices == 0);
        CHECK(mc.inconsistent_edges == 0);
    }
    // Terraces: the share of the map covered by flat triangles (all three vertices on one level).
    auto flat_share = [](const TriangleMesh& m) {
        double flat = 0, all = 0;
        for (std::size_t i = 0; i < m.triangles.size(); ++i) {
            const auto& t = m.triangles[i];
            const Vec3 &a = m.vertices[t[0]], &b = m.vertices[t[1]], &c = m.vertices[t[2]];
            const double area = 0.5 * std::abs((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x));
            all += area;
            if (a.z == b.z && b.z == c.z) flat += area;
        }
        return flat / all;
    };
    const double flat_slices = flat_share(t.surface), flat_tin = flat_share(tin);
    WARN("flat (terrace) share of the map: slices " << flat_slices * 100 << " %, TIN " << flat_tin * 100 << " %");
    CHECK(s.missed == 0);            // the slice surface covers the whole map rectangle
    CHECK(st.missed > 0);            // the TIN only its convex hull
    CHECK(s.rms_m < 1.0);            // 5 m contour interval
    // Better than the TIN on the same nodes, in RMS and in the maximum.
    CHECK(sc.rms_m < tc.rms_m);
    CHECK(sc.max_m < tc.max_m);
    CHECK(t.tiling.flat_triangles == 0);
    CHECK(flat_slices == 0);
    CHECK(flat_tin > 0.05);
    CHECK(t.tiling.spot_heights == 2);  // the summit (195 m) and a 170 m knoll (a node above its eight neighbours)
    CHECK(r.closed);
    CHECK(r.manifold);
    CHECK(t.ambiguous_levels == 0);
}

TEST_CASE("contour lines through OGR (GeoJSON, Shapefile) and the surface sampled to a grid",
          "[modeling][slices][contour-terrain][ogr]") {
    const std::string lines_path = k_volcano_lines, grid_path = k_volcano_grid;
    const auto ogr = geo::read_contour_lines(lines_path, "elev");
    const auto lines = iso_lines_from(ogr);
    // The file's content: 39 lines from 95 to 195 m, 22 of them closed rings, two of those rings around a single
    // grid node (one point: spot heights), 3004 vertices in all once closing repetitions are dropped.
    REQUIRE(lines.size() == 39);
    std::size_t closed = 0, points = 0, spots = 0;
    double lowest = 1e300, highest = -1e300;
    for (std::size_t i = 0; i < lines.size(); ++i) {
        CHECK(lines[i].elevation_m == ogr.lines[i].elevation_m);
        CHECK(lines[i].closed == ogr.lines[i].closed);
        CHECK(lines[i].points.size() == ogr.lines[i].points.size());
        CHECK(std::fmod(lines[i].elevation_m, 5.0) == 0);
        closed += lines[i].closed;
        points += lines[i].points.size();
        spots += lines[i].points.size() == 1;
        lowest = std::min(lowest, lines[i].elevation_m);
        highest = std::max(highest, lines[i].elevation_m);
    }
    CHECK(closed == 22);
    CHECK(points == 3004);
    CHECK(spots == 2);
    CHECK(lowest == 95);
    CHECK(highest == 195);
    CHECK_THROWS_WITH(geo::read_contour_lines(lines_path, "height"),
                      Catch::Contains("no attribute 'height'"));
    CHECK_THROWS_WITH(geo::read_contour_lines(std::string(UMBRA_SHARED_DATA_DIR) + "/volcano/no-such-file.shp"),
                      Catch::Contains("cannot open"));
    // The same lines as an ESRI Shapefile (when ogr2ogr is installed).
    const auto shp_dir = std::filesystem::temp_directory_path() / "umbra_test_contours_shp";
    std::filesystem::remove_all(shp_dir);
    const std::string cmd = "ogr2ogr -f 'ESRI Shapefile' '" + shp_dir.string() + "' '" + lines_path + "' 2>/dev/null";
    if (std::system(cmd.c_str()) == 0) {
        std::string shp;
        for (const auto& e : std::filesystem::directory_iterator(shp_dir))
            if (e.path().extension() == ".shp") shp = e.path().string();
        REQUIRE(!shp.empty());
        const auto s = geo::read_contour_lines(shp, "elev");
        CHECK(s.lines.size() == ogr.lines.size());
        std::size_t pa = 0, pb = 0;
        for (const auto& l : s.lines) pa += l.points.size();
        for (const auto& l : ogr.lines) pb += l.points.size();
        CHECK(pa == pb);
    } else {
        WARN("ogr2ogr not available: the Shapefile half is skipped");
    }
    std::filesystem::remove_all(shp_dir);
    // The reconstructed surface sampled at the volcano grid's own nodes reproduces its score.
    const auto grid = geo::read_elevation_grid(grid_path);
    const auto t = terrain_from_contours(lines);
    const auto g = grid_from_surface(t.surface, t.rect, grid.cell_dx);
    CHECK(g.void_count() == 0);
    double sum2 = 0;
    std::size_t n = 0;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            // The map rectangle is the lines' bounding box, so its nodes are not the volcano's: compare at the
            // nearest volcano node within half a cell.
            const double x = g.node_x(c), y = g.node_y(r);
            const int gc = static_cast<int>(std::floor((x - grid.origin_x) / grid.cell_dx));
            const int gr = static_cast<int>(std::floor((grid.origin_y - y) / grid.cell_dy));
            if (gc < 0 || gr < 0 || gc >= grid.cols || gr >= grid.rows) continue;
            if (std::abs(grid.node_x(gc) - x) > 1e-6 || std::abs(grid.node_y(gr) - y) > 1e-6) continue;
            const double e = g.height_m[g.index(c, r)] - grid.height_m[grid.index(gc, gr)];
            sum2 += e * e;
            ++n;
        }
    const auto s = score_against_grid(t.surface, grid);
    WARN("grid_from_surface: " << g.cols << " x " << g.rows << " nodes, " << n << " on volcano nodes, RMS "
                               << (n ? std::sqrt(sum2 / n) : -1) << " m (score_against_grid " << s.rms_m << " m)");
    CHECK(g.cols * g.rows > 4000);
}

// An analytic hill with a known answer: the elliptic cone z = 22 − 10·ρ, ρ = √((x/400)² + (y/100)²), cut at 0, 5,
// .., 20 m into closed rings (64 vertices each, uniform in the angle). Inside the top ring (the summit) and at the
// ends of the long axis (where three vertices of one ring see each other) a TIN of the contour vertices is flat;
// the slice surface rises there, so against the cone itself it must do better, and the apex (22 m, 2 m above the
// last ring) must come out above the last ring.
TEST_CASE("contour terrain of an elliptic cone: better than the TIN against the analytic surface",
          "[modeling][slices][contour-terrain]") {
    auto cone = [](double x, double y) { return 22.0 - 10.0 * std::hypot(x / 400.0, y / 100.0); };
    std::vector<IsoLine> lines;
    for (int h = 0; h <= 20; h += 5) {
        IsoLine l;
        l.elevation_m = h;
        l.closed = true;
        l.id = "ring" + std::to_string(h);
        const double rho = (22.0 - h) / 10.0;
        for (int j = 0; j < 64; ++j) {
            const double a = 2 * umbra::pi * j / 64;
            l.points.push_back({400.0 * rho * std::cos(a), 100.0 * rho * std::sin(a)});
        }
        lines.push_back(std::move(l));
    }
    ContourTerrainOptions o;
    o.rect = {-1000, -300, 1000, 300};
    const auto t = terrain_from_contours(lines, o);
    const auto tin = contour_tin(lines);
    // The truth on a 10 m grid; nodes outside the lowest ring (where the TIN has no triangles) are left out.
    geo::ElevationGrid g;
    g.cols = 200;
    g.rows = 60;
    g.cell_dx = g.cell_dy = 10;
    g.origin_x = -1000;
    g.origin_y = 300;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            const double z = cone(g.node_x(c), g.node_y(r));
            g.height_m.push_back(z);
            g.valid.push_back(z > 0.5 ? 1 : 0);
        }
    const auto s = score_against_grid(t.surface, g), st = score_against_grid(tin, g);
    const auto sc = common_nodes(s, st), tc = common_nodes(st, s);
    WARN("elliptic cone, " << sc.nodes << " nodes: slices RMS " << sc.rms_m << " m, max " << sc.max_m
                           << " m; TIN RMS " << tc.rms_m << " m, max " << tc.max_m << " m; "
                           << t.tiling.steiner_points << " Steiner points");
    CHECK(s.missed == 0);
    CHECK(sc.nodes > 3000);
    CHECK(sc.rms_m < tc.rms_m);
    CHECK(sc.max_m < tc.max_m);
    CHECK(t.tiling.flat_triangles == 0);
    CHECK(t.tiling.cap_faces == 2);  // above the 20 m ring, and the map below the 0 m ring
    // The apex: the TIN is flat at 20 m there; the slice surface continues the slope of the rings below.
    double apex = -1e300;
    for (const auto& v : t.surface.vertices)
        if (std::hypot(v.x / 400.0, v.y / 100.0) < 0.2) apex = std::max(apex, v.z);
    WARN("apex: highest vertex inside the 20 m ring " << apex << " m (the cone: 22 m)");
    CHECK(apex > 20.5);
    CHECK(apex < 22.5);
}
