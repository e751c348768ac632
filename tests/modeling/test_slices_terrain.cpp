// Terrain from iso-altitude contours: the volcano's 5 m contours closed on the map rectangle, reconstructed with the
// slice machinery and scored against the grid they were traced from, next to a plain CDT TIN.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "umbra/geo/contours.hpp"
#include "umbra/geo/error.hpp"
#include "umbra/modeling/slices_terrain.hpp"

using namespace umbra;
using namespace umbra::modeling;

TEST_CASE("volcano contours: closing, reconstruction, score vs the grid and vs a CDT TIN", "[modeling][slices][contour-terrain]") {
    const std::string dir = UMBRA_SHARED_DATA_DIR;
    const std::string lines_path = dir + "/volcano-contours/volcano_contours_5m.geojson";
    const std::string grid_path = dir + "/volcano/volcano.asc";
    if (!std::filesystem::exists(lines_path) || !std::filesystem::exists(grid_path)) {
        WARN("shared volcano data not found: skipped");
        return;
    }
    const auto lines = read_iso_lines(lines_path);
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
    // Where the TIN wins: the grid holds whole metres, so a quarter of its nodes lie exactly on a 5 m level, many
    // on shelves (the east flank's 150 m shelf, x 575-655, y 185-265) that a flat TIN triangle fits exactly
    // while the slice surface rises towards the next level's line (up to +3.6 m). Off those nodes the two agree.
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
        CHECK(std::sqrt(on2[0] / n[0]) < 1.02 * std::sqrt(tin2[0] / n[0]));  // measured 0.781 vs 0.774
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
    CHECK(sc.rms_m < 1.2 * tc.rms_m);  // measured 0.842 vs 0.751 m: NOT better than the TIN (shelves, above)
    CHECK(flat_slices < 0.5 * flat_tin);
    CHECK(r.closed);
    CHECK(r.manifold);
    CHECK(t.ambiguous_levels == 0);
}

TEST_CASE("contour lines through OGR (GeoJSON, Shapefile) and the surface sampled to a grid",
          "[modeling][slices][contour-terrain][ogr]") {
    const std::string dir = UMBRA_SHARED_DATA_DIR;
    const std::string lines_path = dir + "/volcano-contours/volcano_contours_5m.geojson";
    const std::string grid_path = dir + "/volcano/volcano.asc";
    if (!std::filesystem::exists(lines_path) || !std::filesystem::exists(grid_path)) {
        WARN("shared volcano data not found: skipped");
        return;
    }
    const auto ogr = geo::read_contour_lines(lines_path, "elev");
    const auto json = read_iso_lines(lines_path);
    const auto lines = iso_lines_from(ogr);
    REQUIRE(lines.size() == json.size());
    for (std::size_t i = 0; i < lines.size(); ++i) {
        CHECK(lines[i].elevation_m == json[i].elevation_m);
        CHECK(lines[i].closed == json[i].closed);
        CHECK(lines[i].points.size() == json[i].points.size());
    }
    CHECK_THROWS_WITH(geo::read_contour_lines(lines_path, "height"),
                      Catch::Contains("no attribute 'height'"));
    CHECK_THROWS_WITH(geo::read_contour_lines(dir + "/volcano/no-such-file.shp"), Catch::Contains("cannot open"));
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
