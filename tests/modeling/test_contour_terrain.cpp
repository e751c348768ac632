// Terrain from contour maps as tools write them (issue 13 item 5): gdal_contour's lines of the Luxembourg DEM
// (geographic, ending at the country's NoData border inside the map rectangle), translation invariance, caps
// within half an interval of their level, the sampled grid covering the whole rectangle, self-touching lines from
// coordinate rounding, and finite JSON for lines without a CRS.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>

#include <gdal_alg.h>
#include <gdal_priv.h>
#include <ogrsf_frmts.h>
#include <nlohmann/json.hpp>

#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/geometry2d.hpp"
#include "umbra/geo/contours.hpp"
#include "umbra/geo/crs.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/modeling/mesh_checks.hpp"
#include "umbra/modeling/scene_export.hpp"
#include "umbra/modeling/slices_terrain.hpp"
#include "umbra/modeling/terrain.hpp"

using namespace umbra;
using namespace umbra::modeling;

namespace {

std::string worst_where;  // the ring and vertex of worst_cap's answer
const std::string k_lux_lines = UMBRA_TEST_DATA_DIR "/contours/lux_contours_10m.geojson";
const std::string k_lux_dem = UMBRA_SHARED_DATA_DIR "/luxembourg/elev.tif";
const std::string k_volcano_lines = UMBRA_SHARED_DATA_DIR "/volcano-contours/volcano_contours_5m.geojson";
const std::string k_volcano_grid = UMBRA_SHARED_DATA_DIR "/volcano/volcano.asc";

double seconds(const std::function<void()>& f) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Projected area of a height-field mesh (counter-clockwise triangles) and the number of clockwise ones.
std::pair<double, std::size_t> projected_area(const TriangleMesh& m) {
    double area = 0;
    std::size_t clockwise = 0;
    for (const auto& t : m.triangles) {
        const Vec3 &a = m.vertices[t[0]], &b = m.vertices[t[1]], &c = m.vertices[t[2]];
        const double a2 = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        clockwise += a2 <= 0;
        area += 0.5 * a2;
    }
    return {area, clockwise};
}

/// Every vertex of the surface inside an innermost ring (no other line vertex inside it: a summit or a
/// depression cap) lies within half an interval of the ring's level. Returns the worst |z - level| / interval.
double worst_cap(const ContourTerrain& t, const std::vector<IsoLine>& lines, double interval, std::size_t& caps) {
    std::vector<Vec2> all;
    for (const auto& l : lines)
        for (const auto& p : l.points) all.push_back(p);
    double worst = 0;
    caps = 0;
    for (const auto& l : lines) {
        if (!l.closed || l.points.size() < 3) continue;
        double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
        for (const auto& p : l.points) x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y),
                                       y1 = std::max(y1, p.y);
        bool innermost = true;
        std::set<std::pair<double, double>> own;
        for (const auto& p : l.points) own.insert({p.x, p.y});
        for (const auto& p : all)
            if (p.x > x0 && p.x < x1 && p.y > y0 && p.y < y1 && !own.count({p.x, p.y}) && point_in_ring(l.points, p)) {
                innermost = false;
                break;
            }
        if (!innermost) continue;
        ++caps;
        for (const auto& v : t.surface.vertices) {
            const Vec2 p{v.x, v.y};
            if (p.x <= x0 || p.x >= x1 || p.y <= y0 || p.y >= y1 || own.count({p.x, p.y})) continue;
            if (!point_in_ring(l.points, p)) continue;
            const double e = std::abs(v.z - l.elevation_m) / interval;
            if (e > worst) worst_where = l.id + " at " + std::to_string(l.elevation_m) + " m, vertex (" +
                                         std::to_string(v.x) + ", " + std::to_string(v.y) + ", " + std::to_string(v.z) + ")";
            worst = std::max(worst, e);
        }
    }
    return worst;
}

/// Contours of a raster at `interval_m`, as `gdal_contour -a elev -i interval_m` writes them (GDAL's own contour
/// generator, so that no command-line tool is needed), into a GeoJSON file in the raster's CRS.
void write_contours(const std::string& raster, double interval_m, const std::string& out) {
    GDALAllRegister();
    std::unique_ptr<GDALDataset> src(GDALDataset::Open(raster.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
    REQUIRE(src);
    GDALDriver* drv = GetGDALDriverManager()->GetDriverByName("GeoJSON");
    REQUIRE(drv);
    std::filesystem::remove(out);
    std::unique_ptr<GDALDataset> dst(drv->Create(out.c_str(), 0, 0, 0, GDT_Unknown, nullptr));
    REQUIRE(dst);
    OGRSpatialReference srs(*src->GetSpatialRef());
    OGRLayer* layer = dst->CreateLayer("contour", &srs, wkbLineString, nullptr);
    REQUIRE(layer);
    OGRFieldDefn id("ID", OFTInteger), elev("elev", OFTReal);
    REQUIRE(layer->CreateField(&id) == OGRERR_NONE);
    REQUIRE(layer->CreateField(&elev) == OGRERR_NONE);
    const std::string interval = "LEVEL_INTERVAL=" + std::to_string(interval_m);
    // gdal_contour passes the band's NoData value on (else the lines would climb out of -32768 m).
    int has_nodata = 0;
    const double nodata = src->GetRasterBand(1)->GetNoDataValue(&has_nodata);
    REQUIRE(has_nodata);
    const std::string nodata_option = "NODATA=" + std::to_string(nodata);
    const char* options[] = {interval.c_str(), "ID_FIELD=0", "ELEV_FIELD=1", nodata_option.c_str(), nullptr};
    REQUIRE(GDALContourGenerateEx(src->GetRasterBand(1), layer, const_cast<char**>(options), nullptr, nullptr) ==
            CE_None);
}

std::vector<IsoLine> translated(std::vector<IsoLine> lines, double d) {
    for (auto& l : lines)
        for (auto& p : l.points) p.x += d, p.y += d;
    return lines;
}

}  // namespace

TEST_CASE("geographic contour lines are projected to UTM; lines in metres without a CRS keep none",
          "[modeling][contour-terrain][ogr]") {
    const auto lux = geo::read_contour_lines(k_lux_lines, "elev");
    CHECK(lux.lines.size() == 1044);
    INFO(lux.reprojection);
    CHECK(lux.reprojection.find("EPSG:32632") != std::string::npos);  // Luxembourg, 6.1 E: UTM zone 32N
    CHECK(geo::crs_name(lux.crs_wkt).find("32N") != std::string::npos);
    // Metres now: the country spans about 57 x 82 km.
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const auto& l : lux.lines)
        for (const auto& p : l.points) x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y),
                                       y1 = std::max(y1, p.y);
    CHECK(x1 - x0 > 50000);
    CHECK(x1 - x0 < 60000);
    CHECK(y1 - y0 > 75000);
    CHECK(y1 - y0 < 85000);
    // The volcano's GeoJSON has no `crs` member (GDAL then says WGS84) but its coordinates are metres: no CRS, so
    // the meridian convergence is 0, not the NaN a 100 m step north of "latitude 610" gave.
    const auto volcano = geo::read_contour_lines(k_volcano_lines, "elev");
    CHECK(volcano.crs_wkt.empty());
    CHECK(volcano.reprojection.find("not degrees") != std::string::npos);
    CHECK(geo::grid_convergence_deg(volcano.crs_wkt, 435, 305) == 0.0);
    const double gamma = geo::grid_convergence_deg(lux.crs_wkt, 0.5 * (x0 + x1), 0.5 * (y0 + y1));
    CHECK(std::isfinite(gamma));
    // 6.1 E is 2.9 degrees west of the zone's central meridian (9 E): gamma ~ (lon - lon0) sin(lat) = -2.2 deg.
    CHECK(gamma < -2.0);
    CHECK(gamma > -2.4);
    // frame.json: every number finite, a NaN written as null.
    const auto dir = std::filesystem::temp_directory_path() / "umbra_test_contour_frame";
    std::filesystem::create_directories(dir);
    write_scene_frame((dir / "frame.json").string(), {435, 305, 0}, "", "", std::nan(""));
    std::ifstream f(dir / "frame.json");
    const auto j = nlohmann::json::parse(f);  // throws on "nan"
    CHECK(j.at("meridian_convergence_deg").is_null());
    std::filesystem::remove_all(dir);
}

TEST_CASE("Luxembourg contours (gdal_contour, NoData border inside the map): closed along the data's own border",
          "[modeling][contour-terrain]") {
    const auto read = geo::read_contour_lines(k_lux_lines, "elev");
    const auto lines = iso_lines_from(read);
    ContourTerrainOptions o;
    o.closed_solid = false;  // the slab tiling of this stack is the slice reconstruction's (reported separately)
    ContourTerrain t;
    const double secs = seconds([&] { t = terrain_from_contours(lines, o); });
    for (const auto& n : t.closing_notes)
        if (n.rfind("level", 0) != 0) WARN(n);
    REQUIRE(t.data_border);
    // Most lines end on the border the carving found; the few that do not (the interior NoData cell, a notch)
    // are counted, and few.
    std::size_t open_ends = 0;
    for (const auto& l : lines) open_ends += l.closed ? 0 : 2;
    WARN("Luxembourg 10 m: " << lines.size() << " lines, " << t.surface.triangles.size() << " triangles in " << secs
                             << " s; border of " << t.border.size() << " vertices; " << t.dangling_ends << " of "
                             << open_ends << " ends off it; " << t.repaired_lines << " lines repaired");
    CHECK(t.dangling_ends * 10 < open_ends);
    CHECK(t.repaired_lines > 0);  // gdal_contour's lines touch themselves at saddles: cut into line + ring
    // Every line end still in use lies on the border (a vertex of it).
    // (Outputs are back in the input's coordinates, snapped to 2^-10 m: compared at the millimetre.)
    auto key = [](const Vec2& p) { return std::make_pair(std::llround(p.x * 1e3), std::llround(p.y * 1e3)); };
    std::set<std::pair<long long, long long>> border;
    for (const auto& p : t.border) border.insert(key(p));
    CHECK(border.size() == t.border.size());  // a simple loop: no vertex twice
    // The ends (less those joined to a neighbour of their level) lie on the border, up to the local frame's
    // snapping.
    std::size_t ends_on_border = 0;
    for (const auto& l : lines)
        if (!l.closed)
            for (const auto& e : {l.points.front(), l.points.back()}) {
                double d = 1e300;
                for (const auto& p : t.border) d = std::min(d, std::hypot(p.x - e.x, p.y - e.y));
                ends_on_border += d < 1e-3;
            }
    CHECK(ends_on_border + t.dangling_ends + 12 >= open_ends);
    // A height field over exactly the border polygon, manifold.
    const auto [area, clockwise] = projected_area(t.surface);
    CHECK(clockwise == 0);
    const double border_area = umbra::signed_area(t.border);
    CHECK(border_area > 0);  // counter-clockwise
    CHECK(std::abs(area - border_area) < 1e-6 * border_area);
    const auto mc = check_mesh(t.surface);
    CHECK(mc.non_manifold_edges == 0);
    CHECK(mc.non_manifold_vertices == 0);
    CHECK(mc.inconsistent_edges == 0);
    CHECK(mc.boundary_loops == 1);  // the border only: no holes from crossing lines
    // The country: about 2,590 km² (the DEM's valid cells are 2,600 km² at 600 x 925 m); the lines stop at the
    // last cell of valid data, so the border encloses a little less.
    WARN("border area " << border_area / 1e6 << " km²");
    CHECK(border_area > 2.2e9);
    CHECK(border_area < 2.7e9);
    // Accuracy against the DEM the lines were traced from (resampled to the same UTM zone), next to a TIN of the
    // same vertices; the terrain covers all but a few valid nodes (those outside the last full cell).
    const auto dem = geo::read_elevation_grid(k_lux_dem);
    const auto s = score_against_grid(t.surface, dem);
    const auto tin = score_against_grid(contour_tin(lines), dem);
    const auto sc = common_nodes(s, tin), tc = common_nodes(tin, s);
    WARN("vs the DEM: contour terrain RMS " << s.rms_m << " m, max " << s.max_m << " m over " << s.nodes
                                            << " nodes (" << s.missed << " missed); common " << sc.nodes
                                            << " nodes: terrain RMS " << sc.rms_m << " m, TIN RMS " << tc.rms_m
                                            << " m (max " << sc.max_m << " / " << tc.max_m << " m)");
    CHECK(s.missed * 100 < s.nodes);
    CHECK(sc.rms_m < tc.rms_m);
    CHECK(s.rms_m < 5.0);  // 10 m interval
    // Caps of innermost rings stay within half an interval (10 m) of their level (the issue: 54-60 m below).
    std::size_t caps = 0;
    const double w = worst_cap(t, lines, 10.0, caps);
    WARN(caps << " innermost rings, worst cap vertex " << w << " interval from its ring's level: " << worst_where);
    CHECK(caps > 100);
    CHECK(w <= 0.5 + 1e-9);
}

TEST_CASE("contour terrain: the same map translated by 1e6 m gives the same mesh up to the offset",
          "[modeling][contour-terrain][translation]") {
    for (const std::string& path : {k_volcano_lines, k_lux_lines}) {
        const auto lines = iso_lines_from(geo::read_contour_lines(path, "elev"));
        ContourTerrainOptions o;
        o.closed_solid = path == k_volcano_lines;  // small: the closed solid too
        ContourTerrain a, b;
        const double ta = seconds([&] { a = terrain_from_contours(lines, o); });
        const double tb = seconds([&] { b = terrain_from_contours(translated(lines, 1e6), o); });
        INFO(path << ": " << ta << " s, translated " << tb << " s");
        REQUIRE(a.surface.vertices.size() == b.surface.vertices.size());
        REQUIRE(a.surface.triangles.size() == b.surface.triangles.size());
        // Same triangles as sets of vertex positions (up to the offset).
        auto key = [](const TriangleMesh& m, std::size_t i, double d) {
            std::array<std::array<long long, 3>, 3> k;
            for (int c = 0; c < 3; ++c) {
                const Vec3& v = m.vertices[m.triangles[i][c]];
                k[c] = {std::llround((v.x - d) * 1e4), std::llround((v.y - d) * 1e4), std::llround(v.z * 1e4)};
            }
            std::sort(k.begin(), k.end());
            return k;
        };
        std::multiset<std::array<std::array<long long, 3>, 3>> ka, kb;
        for (std::size_t i = 0; i < a.surface.triangles.size(); ++i) ka.insert(key(a.surface, i, 0));
        for (std::size_t i = 0; i < b.surface.triangles.size(); ++i) kb.insert(key(b.surface, i, 1e6));
        CHECK(ka == kb);
    // Not just the same up to rounding: the local frame makes the arithmetic the same.
    CHECK(a.surface.triangles == b.surface.triangles);
        CHECK(a.data_border == b.data_border);
        CHECK(a.report.closed == b.report.closed);
        CHECK(a.report.manifold == b.report.manifold);
        CHECK(std::abs(b.rect.x0 - 1e6 - a.rect.x0) < 1e-6);
        // Similar time (the issue: 1.5 s near the origin, more than 15 minutes after the translation).
        CHECK(tb < 3 * ta + 0.5);
    }
}

TEST_CASE("contour terrain: caps within half an interval of their level, on the volcano and an elliptic cone",
          "[modeling][contour-terrain][caps]") {
    const auto lines = iso_lines_from(geo::read_contour_lines(k_volcano_lines, "elev"));
    const auto t = terrain_from_contours(lines);
    std::size_t caps = 0;
    const double w = worst_cap(t, lines, 5.0, caps);
    CHECK(caps >= 3);  // the crater and two knolls (the summit and a 170 m knoll are spot heights)
    CHECK(w <= 0.5 + 1e-9);
    // Every surface vertex within the levels' range widened by half an interval.
    double lo = 1e300, hi = -1e300;
    for (const auto& l : lines) lo = std::min(lo, l.elevation_m), hi = std::max(hi, l.elevation_m);
    for (const auto& v : t.surface.vertices) {
        CHECK(v.z >= lo - 2.5 - 1e-9);
        CHECK(v.z <= hi + 2.5 + 1e-9);
    }
}

TEST_CASE("grid_from_surface: the outer nodes lie on the map rectangle, so the faceted terrain covers all of it",
          "[modeling][contour-terrain][grid]") {
    const auto lines = iso_lines_from(geo::read_contour_lines(k_volcano_lines, "elev"));
    ContourTerrainOptions o;
    o.closed_solid = false;
    const auto t = terrain_from_contours(lines, o);
    const auto g = grid_from_surface(t.surface, t.rect, 10.0);
    CHECK(g.void_count() == 0);
    CHECK(std::abs(g.node_x(0) - t.rect.x0) < 1e-9);
    CHECK(std::abs(g.node_x(g.cols - 1) - t.rect.x1) < 1e-9);
    CHECK(std::abs(g.node_y(0) - t.rect.y1) < 1e-9);
    CHECK(std::abs(g.node_y(g.rows - 1) - t.rect.y0) < 1e-9);
    // Faceted (thesis Algorithm 5) around an origin: the mesh spans the rectangle exactly.
    const Vec3 origin{435, 305, 0};
    const auto mesh = facet_grid(g, origin);
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const auto& v : mesh.mesh.vertices) x0 = std::min(x0, v.x), x1 = std::max(x1, v.x), y0 = std::min(y0, v.y),
                                        y1 = std::max(y1, v.y);
    CHECK(std::abs(x0 + origin.x - t.rect.x0) < 1e-6);
    CHECK(std::abs(x1 + origin.x - t.rect.x1) < 1e-6);
    CHECK(std::abs(y0 + origin.y - t.rect.y0) < 1e-6);
    CHECK(std::abs(y1 + origin.y - t.rect.y1) < 1e-6);
    // The sampled heights are the volcano's at the shared nodes (the volcano's nodes are 10 m apart, its
    // rectangle the lines' bounding box from node 0 to node 86).
    const auto grid = geo::read_elevation_grid(k_volcano_grid);
    const auto s = score_against_grid(t.surface, grid);
    CHECK(s.missed == 0);
}

TEST_CASE("contour terrain: lines made non-simple by coordinate rounding are repaired and reported",
          "[modeling][contour-terrain][repair]") {
    // The elliptic cone's rings, one of them given a rounding bow-tie: two vertices swapped make its edges cross.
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
    std::swap(lines[2].points[10], lines[2].points[11]);  // a crossing (bow-tie) in the 10 m ring
    // A spur that comes back onto itself (touches) in the 15 m ring: a vertex repeated after a detour.
    auto& r15 = lines[3].points;
    r15.insert(r15.begin() + 21, {r15[20].x + 3, r15[20].y + 40});
    r15.insert(r15.begin() + 22, r15[20]);
    ContourTerrainOptions o;
    o.rect = {-1000, -300, 1000, 300};
    ContourTerrain t;
    REQUIRE_NOTHROW(t = terrain_from_contours(lines, o));
    CHECK(t.repaired_lines == 2);
    bool noted = false;
    for (const auto& n : t.closing_notes) noted = noted || n.find("ring10") != std::string::npos;
    CHECK(noted);
    // The closed solid of the stack is built, or says why not (a loop kept as a ring touches its line).
    CHECK((t.report.closed || !t.report.warnings.empty()));
    const auto mc = check_mesh(t.surface);
    CHECK(mc.non_manifold_edges == 0);
    CHECK(mc.boundary_loops == 1);
    // Real lines rounded: the Luxembourg lines at 50 m (projected coordinates) touch and cross themselves.
    auto lux = iso_lines_from(geo::read_contour_lines(k_lux_lines, "elev"));
    for (auto& l : lux) {
        for (auto& p : l.points) p = {50 * std::round(p.x / 50), 50 * std::round(p.y / 50)};
        l.points.erase(std::unique(l.points.begin(), l.points.end(),
                                   [](Vec2 a, Vec2 b) { return a.x == b.x && a.y == b.y; }),
                       l.points.end());
    }
    ContourTerrainOptions lo;
    lo.closed_solid = false;
    // Rounding that coarse also makes lines of different levels cross: that is not a contour map any more, and
    // it is said as bad input (self-touching lines alone are repaired).
    try {
        const auto tl = terrain_from_contours(lux, lo);
        WARN("Luxembourg rounded to 50 m: " << tl.repaired_lines << " lines repaired");
        CHECK(tl.repaired_lines > 10);
        CHECK(check_mesh(tl.surface).non_manifold_edges == 0);
    } catch (const InputError& e) {
        CHECK_THAT(e.what(), Catch::Contains("crossing(s) of lines of different levels"));
    }
}

TEST_CASE("Luxembourg 5 m contours: lines ending inside the map do not merge the bands (the terrain beats the TIN)",
          "[modeling][contour-terrain][accuracy]") {
    // At 5 m the NoData border is a staircase the border carving does not reach everywhere: 112 line ends lie off
    // it. Their lines end inside a face of the band tiling, which is then bounded by up to 29 levels; its skeleton
    // points were lifted between the lowest and the highest of them (43.7 m off the DEM where the TIN is 1.8 m off).
    const auto dir = std::filesystem::temp_directory_path() / "umbra_test_contour_lux5";
    std::filesystem::create_directories(dir);
    const std::string path = (dir / "lux5.geojson").string();
    write_contours(k_lux_dem, 5.0, path);
    const auto lines = iso_lines_from(geo::read_contour_lines(path, "elev"));
    std::filesystem::remove_all(dir);
    REQUIRE(lines.size() > 2000);
    ContourTerrainOptions o;
    o.closed_solid = false;
    const auto t = terrain_from_contours(lines, o);
    REQUIRE(t.data_border);
    const auto dem = geo::read_elevation_grid(k_lux_dem);
    const auto s = score_against_grid(t.surface, dem);
    const auto tin = score_against_grid(contour_tin(lines), dem);
    const auto sc = common_nodes(s, tin), tc = common_nodes(tin, s);
    WARN("Luxembourg 5 m: " << lines.size() << " lines, " << t.dangling_ends << " ends off the border; on "
                            << sc.nodes << " common nodes terrain RMS " << sc.rms_m << " / max " << sc.max_m
                            << " m, TIN RMS " << tc.rms_m << " / max " << tc.max_m << " m");
    CHECK(sc.nodes > 6500);
    CHECK(sc.rms_m < tc.rms_m);
    // The TIN's worst node is where the lines say little (the DEM's 600 x 925 m cells); the terrain's may be worse
    // there by less than an interval, not by several.
    CHECK(sc.max_m < tc.max_m + 5.0);
    std::size_t caps = 0;
    CHECK(worst_cap(t, lines, 5.0, caps) <= 0.5 + 1e-9);
    CHECK(caps > 100);
    const auto mc = check_mesh(t.surface);
    CHECK(mc.non_manifold_edges == 0);
    CHECK(mc.boundary_loops == 1);
}
