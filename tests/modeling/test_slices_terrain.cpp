// Terrain from iso-altitude contours: the volcano's 5 m contours closed on the map rectangle, reconstructed with the
// slice machinery and scored against the grid they were traced from, next to a plain CDT TIN.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>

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
    CHECK(sc.rms_m < 1.2 * tc.rms_m);  // measured 0.84 vs 0.75 m: NOT better than the TIN yet (see the report)
    CHECK(flat_slices < 0.5 * flat_tin);
    CHECK(r.closed);
    CHECK(r.manifold);
    CHECK(t.ambiguous_levels == 0);
}
