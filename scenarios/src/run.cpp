// The propagation study pipeline, as a few named stages joined by explicit data:
// read inputs → facet terrain → join buildings → certify mesh → build ray scene → place receivers → trace → write.
#include "umbra/scenarios/run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "umbra/geo/error.hpp"
#include "umbra/geo/frames.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/mesh_checks.hpp"
#include "umbra/modeling/terrain.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/scene.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "umbra/scenarios/outputs.hpp"

namespace umbra::scenarios {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

/// Stage timer and progress lines on stderr.
class Stages {
public:
    explicit Stages(bool quiet) : m_quiet(quiet) {}
    void begin(const std::string& name) {
        m_name = name;
        m_start = Clock::now();
        if (!m_quiet) std::cerr << "[umbra] " << name << " ..." << std::endl;
    }
    void end() {
        const double s = std::chrono::duration<double>(Clock::now() - m_start).count();
        m_timings[m_name] = std::round(s * 1000.0) / 1000.0;
        if (!m_quiet) std::cerr << "[umbra] " << m_name << " done in " << s << " s" << std::endl;
    }
    const json& timings() const { return m_timings; }
    bool quiet() const { return m_quiet; }

private:
    bool m_quiet;
    std::string m_name;
    Clock::time_point m_start;
    json m_timings = json::object();
};

/// A text progress bar on stderr, redrawn at most every percent.
class ProgressBar {
public:
    ProgressBar(bool quiet, std::string label) : m_quiet(quiet), m_label(std::move(label)) {}
    void operator()(std::size_t done, std::size_t total) {
        if (m_quiet || total == 0) return;
        const int percent = int(100.0 * double(done) / double(total));
        if (percent == m_last) return;
        m_last = percent;
        const int width = 40, filled = percent * width / 100;
        std::cerr << "\r[umbra] " << m_label << " [" << std::string(std::size_t(filled), '#')
                  << std::string(std::size_t(width - filled), '.') << "] " << percent << "% (" << done << "/" << total
                  << ")" << (done == total ? "\n" : "") << std::flush;
    }

private:
    bool m_quiet;
    std::string m_label;
    int m_last = -1;
};

/// Receivers in the local frame, and where each grid receiver goes in the coverage raster.
struct ReceiverSet {
    std::vector<Vec3> positions;       ///< local frame
    std::vector<std::string> names;    ///< "" for grid receivers
    std::vector<std::int64_t> cell;    ///< coverage cell index, −1 for named points
    CoverageGrid coverage;             ///< filled after tracing
    std::size_t grid_cells = 0, grid_receivers = 0, in_buildings = 0, over_voids = 0;
};

bool point_in_ring(const std::vector<Vec2>& ring, double x, double y) {
    bool inside = false;
    for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
        const Vec2 &a = ring[i], &b = ring[j];
        if ((a.y > y) != (b.y > y) && x < (b.x - a.x) * (y - a.y) / (b.y - a.y) + a.x) inside = !inside;
    }
    return inside;
}

bool point_in_building(const modeling::PlacedBuilding& b, double x, double y) {
    if (b.rings.empty() || !point_in_ring(b.rings[0], x, y)) return false;
    for (std::size_t h = 1; h < b.rings.size(); ++h)
        if (point_in_ring(b.rings[h], x, y)) return false;
    return true;
}

/// For every coverage cell, the building whose footprint contains its centre (−1: none). Buildings are rasterized
/// over their bounding boxes, so the cost is the buildings' area, not cells × buildings.
std::vector<std::int32_t> building_mask(const CoverageGrid& g, const Vec3& origin,
                                        const std::vector<modeling::PlacedBuilding>& buildings) {
    std::vector<std::int32_t> mask(std::size_t(g.cols) * std::size_t(g.rows), -1);
    for (std::size_t bi = 0; bi < buildings.size(); ++bi) {
        const auto& b = buildings[bi];
        if (b.rings.empty()) continue;
        double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
        for (const auto& p : b.rings[0]) {
            xmin = std::min(xmin, p.x), xmax = std::max(xmax, p.x);
            ymin = std::min(ymin, p.y), ymax = std::max(ymax, p.y);
        }
        // Local → scene CRS → cell range.
        const int c0 = std::max(0, int(std::floor((xmin + origin.x - g.origin_x) / g.spacing_m)));
        const int c1 = std::min(g.cols - 1, int(std::floor((xmax + origin.x - g.origin_x) / g.spacing_m)));
        const int r0 = std::max(0, int(std::floor((g.origin_y - (ymax + origin.y)) / g.spacing_m)));
        const int r1 = std::min(g.rows - 1, int(std::floor((g.origin_y - (ymin + origin.y)) / g.spacing_m)));
        for (int r = r0; r <= r1; ++r)
            for (int c = c0; c <= c1; ++c) {
                const double x = g.origin_x + (c + 0.5) * g.spacing_m - origin.x;
                const double y = g.origin_y - (r + 0.5) * g.spacing_m - origin.y;
                if (point_in_building(b, x, y)) mask[std::size_t(r) * std::size_t(g.cols) + std::size_t(c)] = int(bi);
            }
    }
    return mask;
}

ReceiverSet place_receivers(const Scenario& sc, const geo::ElevationGrid& grid, const Vec3& origin,
                            const std::vector<modeling::PlacedBuilding>& buildings) {
    ReceiverSet rs;
    const auto& rc = sc.receivers;
    auto height_at = [&](double x_local, double y_local, std::int32_t building) -> std::optional<double> {
        if (building >= 0) {
            if (!rc.above_roofs) return std::nullopt;
            return buildings[std::size_t(building)].roof_z + rc.height_m;
        }
        auto ground = modeling::terrain_height_at(grid, origin, x_local, y_local);
        if (!ground) return std::nullopt;
        return *ground + rc.height_m;
    };
    if (rc.grid) {
        std::array<double, 4> extent{grid.origin_x, grid.origin_y - grid.rows * grid.cell_dy,
                                     grid.origin_x + grid.cols * grid.cell_dx, grid.origin_y};
        if (rc.extent) extent = *rc.extent;
        CoverageGrid& g = rs.coverage;
        g.spacing_m = rc.grid_spacing_m;
        g.origin_x = extent[0];
        g.origin_y = extent[3];
        g.cols = std::max(1, int(std::floor((extent[2] - extent[0]) / g.spacing_m + 1e-9)));
        g.rows = std::max(1, int(std::floor((extent[3] - extent[1]) / g.spacing_m + 1e-9)));
        rs.grid_cells = std::size_t(g.cols) * std::size_t(g.rows);
        const auto mask = building_mask(g, origin, buildings);
        for (int r = 0; r < g.rows; ++r)
            for (int c = 0; c < g.cols; ++c) {
                const std::size_t cell = std::size_t(r) * std::size_t(g.cols) + std::size_t(c);
                const double x = g.origin_x + (c + 0.5) * g.spacing_m - origin.x;
                const double y = g.origin_y - (r + 0.5) * g.spacing_m - origin.y;
                const auto z = height_at(x, y, mask[cell]);
                if (!z) {
                    (mask[cell] >= 0 ? rs.in_buildings : rs.over_voids) += 1;
                    continue;
                }
                rs.positions.push_back({x, y, *z});
                rs.names.emplace_back();
                rs.cell.push_back(std::int64_t(cell));
            }
        rs.grid_receivers = rs.positions.size();
    }
    for (const auto& p : rc.points) {
        const double x = p.position.x - origin.x, y = p.position.y - origin.y;
        std::int32_t building = -1;
        for (std::size_t bi = 0; bi < buildings.size() && building < 0; ++bi)
            if (point_in_building(buildings[bi], x, y)) building = std::int32_t(bi);
        auto ground = building >= 0 ? std::optional<double>(buildings[std::size_t(building)].roof_z)
                                    : modeling::terrain_height_at(grid, origin, x, y);
        if (!ground) {
            std::ostringstream os;
            os.precision(10);
            os << "receivers.point '" << p.name << "' at (" << p.position.x << ", " << p.position.y
               << ") is outside the terrain or over a void";
            throw InputError(sc.path, os.str());
        }
        rs.positions.push_back({x, y, *ground + p.height_m});
        rs.names.push_back(p.name);
        rs.cell.push_back(-1);
    }
    if (rs.positions.empty()) throw InputError(sc.path, "no receiver is placed: the grid is empty and no point is given");
    return rs;
}

raytrace::Source make_source(const Scenario& sc, const geo::ElevationGrid& grid, const Vec3& origin,
                             double convergence_deg) {
    const auto& s = sc.source;
    raytrace::Source src;
    src.frequency_hz = s.frequency_hz;
    src.eirp_dbm = s.eirp_dbm;
    src.polarization = s.polarization == "horizontal" ? raytrace::Source::Polarization::horizontal
                                                      : raytrace::Source::Polarization::vertical;
    if (s.kind == SourceConfig::Kind::satellite) {
        src.kind = raytrace::Source::Kind::plane_wave;
        // The scene frame is the grid's (x = grid east, y = grid north): rotate the true azimuth by the meridian
        // convergence so that the satellite is where it is in the sky, not where grid north suggests.
        src.direction_to_source = geo::enu_direction_from_az_el(s.azimuth_deg - convergence_deg, s.elevation_deg);
        src.range_m = s.range_m;
    } else {
        src.kind = raytrace::Source::Kind::point;
        const double x = s.position.x - origin.x, y = s.position.y - origin.y;
        const auto ground = modeling::terrain_height_at(grid, origin, x, y);
        if (!ground) {
            std::ostringstream os;
            os.precision(10);
            os << "source.position (" << s.position.x << ", " << s.position.y << ") is outside the terrain or over a void";
            throw InputError(sc.path, os.str());
        }
        src.position = {x, y, *ground + s.height_above_ground_m};
    }
    return src;
}

json mesh_report_json(const modeling::MeshReport& r) {
    return json{{"ok", r.ok()},
                {"vertices", r.vertices},
                {"triangles", r.triangles},
                {"edges", r.edges},
                {"boundary_edges", r.boundary_edges},
                {"boundary_loops", r.boundary_loops},
                {"non_manifold_edges", r.non_manifold_edges},
                {"inconsistently_oriented_edges", r.inconsistent_edges},
                {"non_manifold_vertices", r.non_manifold_vertices},
                {"t_junctions", r.t_junctions},
                {"degenerate_triangles", r.degenerate_triangles},
                {"unreferenced_vertices", r.unreferenced_vertices},
                {"euler_characteristic", r.euler_characteristic},
                {"min_angle_deg", r.min_angle_deg},
                {"problems", r.problems}};
}

std::string format_receivers_csv(const ReceiverSet& rs, const std::vector<raytrace::ReceiverResult>& results,
                                 const Vec3& origin) {
    std::string out = "rx,name,x,y,z,los,n_paths,path_gain_db,power_dbm\n";
    out.reserve(rs.positions.size() * 72);
    char line[256];
    for (std::size_t i = 0; i < rs.positions.size(); ++i) {
        const Vec3& p = rs.positions[i];
        const auto& r = results[i];
        const int n = std::snprintf(line, sizeof line, "%zu,%s,%.3f,%.3f,%.3f,%d,%zu,%.3f,%.3f\n", i,
                                    rs.names[i].c_str(), p.x + origin.x, p.y + origin.y, p.z + origin.z, r.los ? 1 : 0,
                                    r.paths.size(), r.path_gain_db, r.power_dbm);
        out.append(line, std::size_t(n));
    }
    return out;
}

void fill_coverage(ReceiverSet& rs, const std::vector<raytrace::ReceiverResult>& results) {
    CoverageGrid& g = rs.coverage;
    const std::size_t n = std::size_t(g.cols) * std::size_t(g.rows);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    g.path_gain_db.assign(n, nan);
    g.los.assign(n, nan);
    g.n_paths.assign(n, nan);
    g.power_dbm.assign(n, nan);
    for (std::size_t i = 0; i < rs.positions.size(); ++i) {
        if (rs.cell[i] < 0) continue;
        const auto c = std::size_t(rs.cell[i]);
        g.path_gain_db[c] = float(results[i].path_gain_db);
        g.los[c] = results[i].los ? 1.0f : 0.0f;
        g.n_paths[c] = float(results[i].paths.size());
        g.power_dbm[c] = float(results[i].power_dbm);
    }
}

std::string png_title(const Scenario& sc) {
    std::ostringstream os;
    os.precision(6);
    os << (sc.name.empty() ? std::string("umbra") : sc.name) << " — path gain [dB], " << sc.source.frequency_hz / 1e6
       << " MHz, ";
    if (sc.source.kind == SourceConfig::Kind::satellite)
        os << "satellite az " << sc.source.azimuth_deg << "° el " << sc.source.elevation_deg << "°";
    else
        os << "transmitter at (" << sc.source.position.x << ", " << sc.source.position.y << ") +"
           << sc.source.height_above_ground_m << " m";
    return os.str();
}

}  // namespace

RunResult run_study(const Scenario& sc, const RunOptions& options) {
    Stages stages(options.quiet);
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::create_directories(options.out_dir, ec);
    if (ec) throw InputError(options.out_dir, "cannot create the output folder: " + ec.message());

    // Materials first: a frequency outside a material's range stops the run before any work.
    const raytrace::Material& terrain_material = raytrace::material_by_name(sc.materials.terrain);
    const raytrace::Material& wall_material = raytrace::material_by_name(sc.materials.walls);
    const raytrace::Material& roof_material = raytrace::material_by_name(sc.materials.roofs);
    for (const auto* m : {&terrain_material, &wall_material, &roof_material}) m->relative_permittivity(sc.source.frequency_hz);

    stages.begin("reading terrain " + sc.terrain.dem_path);
    const geo::ElevationGrid grid = geo::read_elevation_grid(sc.terrain.dem_path);
    stages.end();

    std::vector<geo::Footprint> footprints;
    if (!sc.buildings.footprints_path.empty()) {
        stages.begin("reading footprints " + sc.buildings.footprints_path);
        geo::FootprintReadOptions fo;
        fo.height_attribute = sc.buildings.height_attribute;
        fo.levels_attribute = sc.buildings.levels_attribute;
        fo.storey_height_m = sc.buildings.storey_height_m;
        fo.default_height_m = sc.buildings.default_height_m;
        fo.id_attribute = sc.buildings.id_attribute;
        fo.target_crs_wkt = grid.crs_wkt;
        footprints = geo::read_footprints(sc.buildings.footprints_path, fo);
        stages.end();
    }

    // The local frame: the grid's centre, rounded to whole metres, so Embree's floats stay within ~1 km of 0.
    const double cx = grid.origin_x + 0.5 * grid.cols * grid.cell_dx;
    const double cy = grid.origin_y - 0.5 * grid.rows * grid.cell_dy;
    const Vec3 origin{std::round(cx), std::round(cy), 0.0};
    const double convergence_deg = geo::grid_convergence_deg(grid.crs_wkt, origin.x, origin.y);

    stages.begin("faceting terrain (thesis Algorithm 5)");
    const modeling::TerrainMesh terrain = modeling::facet_grid(grid, origin);
    stages.end();

    stages.begin("joining buildings to the terrain");
    modeling::JoinOptions jo;
    jo.min_wall_height_m = sc.buildings.min_wall_height_m;
    modeling::JoinResult joined =
        modeling::join_buildings(terrain, grid, footprints, jo, sc.buildings.fail_on_bad_building);
    stages.end();
    if (!stages.quiet() && !joined.rejected.empty())
        std::cerr << "[umbra] " << joined.rejected.size() << " building(s) rejected (see summary.json), first: "
                  << joined.rejected.front().id << ": " << joined.rejected.front().reason << std::endl;

    stages.begin("checking the scene mesh");
    const modeling::MeshReport report = modeling::check_mesh(joined.mesh);
    stages.end();
    if (!stages.quiet())
        std::cerr << "[umbra] mesh: " << report.triangles << " triangles, " << report.boundary_loops
                  << " boundary loop(s), " << report.non_manifold_edges << " non-manifold edges, "
                  << report.t_junctions << " T-junctions, " << report.inconsistent_edges
                  << " inconsistently oriented edges -> " << (report.ok() ? "OK" : "NOT OK") << std::endl;

    stages.begin("building the ray scene (Embree)");
    std::vector<std::uint16_t> material_of_triangle(joined.mesh.triangle_count());
    for (std::size_t t = 0; t < material_of_triangle.size(); ++t)
        material_of_triangle[t] = std::uint16_t(joined.mesh.kind[t]);  // 0 terrain, 1 wall, 2 roof
    const raytrace::RayScene scene(joined.mesh, {terrain_material, wall_material, roof_material},
                                   std::move(material_of_triangle));
    stages.end();

    stages.begin("placing receivers");
    ReceiverSet receivers = place_receivers(sc, grid, origin, joined.buildings);
    const raytrace::Source source = make_source(sc, grid, origin, convergence_deg);
    stages.end();

    stages.begin("tracing " + std::to_string(receivers.positions.size()) + " receivers");
    raytrace::TraceOptions to;
    to.reflections = sc.trace.reflections;
    to.max_reflection_distance_m = sc.trace.max_reflection_distance_m;
    to.threads = sc.trace.threads;
    ProgressBar bar(options.quiet, "tracing");
    const auto results = raytrace::trace(scene, source, receivers.positions, to,
                                         [&bar](std::size_t done, std::size_t total) { bar(done, total); });
    stages.end();

    stages.begin("writing outputs");
    fill_coverage(receivers, results);
    const fs::path out(options.out_dir);
    RunResult rr;
    auto record = [&rr](const fs::path& p) { rr.outputs.push_back(p.string()); };
    if (receivers.grid_receivers > 0) {
        write_coverage_geotiff((out / "coverage.tif").string(), receivers.coverage, grid.crs_wkt);
        record(out / "coverage.tif");
        const bool auto_range = sc.output.png_auto_range;
        write_coverage_png((out / "coverage.png").string(), receivers.coverage, png_title(sc),
                           auto_range ? 0.0 : sc.output.png_min_db, auto_range ? 0.0 : sc.output.png_max_db);
        record(out / "coverage.png");
    }
    write_file_atomically((out / "receivers.csv").string(), format_receivers_csv(receivers, results, origin));
    record(out / "receivers.csv");
    write_scene_glb((out / "scene.glb").string(), joined.mesh);
    record(out / "scene.glb");
    stages.end();

    // Summary.
    std::size_t los = 0, total_paths = 0;
    double gain_sum = 0;
    for (const auto& r : results) los += r.los, total_paths += r.paths.size(), gain_sum += r.path_gain_db;
    rr.receivers = results.size();
    rr.los_fraction = results.empty() ? 0.0 : double(los) / double(results.size());
    rr.mesh_ok = report.ok();

    std::size_t read_problems = 0;
    for (const auto& f : footprints) read_problems += !f.problem.empty();
    json rejected = json::array();
    for (const auto& r : joined.rejected) rejected.push_back({{"id", r.id}, {"reason", r.reason}});
    std::size_t tri_by_kind[3] = {0, 0, 0};
    for (auto k : joined.mesh.kind) ++tri_by_kind[std::size_t(k)];
    json source_json;
    if (sc.source.kind == SourceConfig::Kind::satellite) {
        source_json = {{"kind", "satellite (plane wave)"},
                       {"azimuth_deg_true", sc.source.azimuth_deg},
                       {"azimuth_deg_grid", sc.source.azimuth_deg - convergence_deg},
                       {"elevation_deg", sc.source.elevation_deg},
                       {"range_m", sc.source.range_m}};
    } else {
        source_json = {{"kind", "transmitter (point source)"},
                       {"position_local_m", {source.position.x, source.position.y, source.position.z}},
                       {"height_above_ground_m", sc.source.height_above_ground_m}};
    }
    source_json["frequency_hz"] = sc.source.frequency_hz;
    source_json["eirp_dbm"] = sc.source.eirp_dbm;
    source_json["polarization"] = sc.source.polarization;

    json frame = {{"crs", geo::crs_name(grid.crs_wkt)},
                  {"origin_crs", {origin.x, origin.y, origin.z}},
                  {"axes", "x = grid east, y = grid north, z = height (m); local = scene CRS - origin_crs"},
                  {"meridian_convergence_deg", convergence_deg}};
    if (!grid.crs_wkt.empty()) {
        const auto g = geo::geodetic_from_crs(grid.crs_wkt, origin.x, origin.y, 0.0);
        frame["origin_wgs84"] = {{"lat_deg", g.lat_deg}, {"lon_deg", g.lon_deg}};
    }
    json summary = {
        {"umbra_version", "0.1.0"},
        {"scenario", {{"path", sc.path}, {"name", sc.name}, {"description", sc.description}}},
        {"inputs",
         {{"dem", sc.terrain.dem_path}, {"footprints", sc.buildings.footprints_path}, {"crs", geo::crs_name(grid.crs_wkt)}}},
        {"frame", frame},
        {"terrain",
         {{"grid_cols", grid.cols},
          {"grid_rows", grid.rows},
          {"cell_size_m", {grid.cell_dx, grid.cell_dy}},
          {"grid_cells", terrain.cells},
          {"void_nodes", terrain.void_nodes},
          {"full_cells", terrain.full_cells},
          {"partial_cells", terrain.partial_cells},
          {"triangles", terrain.mesh.triangle_count()}}},
        {"buildings",
         {{"read", footprints.size()},
          {"read_with_problems", read_problems},
          {"used", joined.buildings.size()},
          {"merged_groups", joined.merged_groups},
          {"rejected_count", joined.rejected.size()},
          {"rejected", rejected},
          {"nudged_vertices", joined.nudged_vertices},
          {"default_height_m", sc.buildings.default_height_m},
          {"on_bad_building", sc.buildings.fail_on_bad_building ? "fail" : "skip"}}},
        {"scene",
         {{"triangles", joined.mesh.triangle_count()},
          {"terrain_triangles", tri_by_kind[0]},
          {"wall_triangles", tri_by_kind[1]},
          {"roof_triangles", tri_by_kind[2]},
          {"checks", mesh_report_json(report)}}},
        {"materials", {{"terrain", sc.materials.terrain}, {"walls", sc.materials.walls}, {"roofs", sc.materials.roofs}}},
        {"source", source_json},
        {"receivers",
         {{"count", results.size()},
          {"grid_cells", receivers.grid_cells},
          {"grid_receivers", receivers.grid_receivers},
          {"points", sc.receivers.points.size()},
          {"skipped_inside_buildings", receivers.in_buildings},
          {"skipped_over_voids", receivers.over_voids},
          {"height_m", sc.receivers.height_m},
          {"spacing_m", sc.receivers.grid_spacing_m},
          {"los_fraction", rr.los_fraction},
          {"mean_paths", results.empty() ? 0.0 : double(total_paths) / double(results.size())},
          {"mean_path_gain_db", results.empty() ? 0.0 : gain_sum / double(results.size())}}},
        {"timings_s", stages.timings()},
        {"outputs", rr.outputs},
    };
    const fs::path summary_path = out / "summary.json";
    rr.outputs.push_back(summary_path.string());
    summary["outputs"] = rr.outputs;
    write_file_atomically(summary_path.string(), summary.dump(2) + "\n");
    return rr;
}

}  // namespace umbra::scenarios
