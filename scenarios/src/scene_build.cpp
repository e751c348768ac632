// The scene half of the pipeline (see scene_build.hpp): inputs → terrain → buildings → checks → Embree; receivers.
#include "umbra/scenarios/scene_build.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include "internal/objects.hpp"
#include "umbra/geo/contours.hpp"
#include "umbra/geo/crs.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/geometry2d.hpp"
#include "umbra/base/memory_budget.hpp"
#include "umbra/modeling/slices_terrain.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "umbra/scenarios/adapters.hpp"

namespace umbra::scenarios {
namespace {

/// terrain.contours: iso-lines through OGR → slice reconstruction (thesis §4.2.2.1) → the surface sampled at
/// terrain.cell_m, in the lines' CRS. The rest of the pipeline sees an ordinary grid.
geo::ElevationGrid contour_terrain_grid(const Scenario& sc, const std::function<void(const std::string&)>& note) {
    const auto lines = geo::read_contour_lines(sc.terrain.contours_path, sc.terrain.elevation_attribute);
    if (!lines.reprojection.empty()) note("contour lines " + lines.reprojection);
    // The surface only: the scene's certificate checks the final mesh, and the stack's closed solid (a diagnostic,
    // umbra_bench_contour_terrain) costs a 3-D tiling per slab.
    modeling::ContourTerrainOptions options;
    options.closed_solid = false;
    modeling::ContourTerrain t;
    try {
        t = modeling::terrain_from_contours(modeling::iso_lines_from(lines), options);
    } catch (const InputError& e) {
        throw InputError(sc.terrain.contours_path, e.what());  // named by its file
    }
    geo::ElevationGrid g = modeling::grid_from_surface(t.surface, t.rect, sc.terrain.cell_m);
    g.crs_wkt = lines.crs_wkt;
    g.source = sc.terrain.contours_path;
    std::ostringstream os;
    std::set<double> levels;
    for (const auto& l : lines.lines) levels.insert(l.elevation_m);
    os << "contour terrain: " << lines.lines.size() << " lines, " << levels.size() << " levels, "
       << t.surface.triangles.size() << " triangles over " << (t.data_border ? "the data's own border" : "the map rectangle")
       << " (" << t.ambiguous_levels << " ambiguous closing(s), " << t.repaired_lines << " line(s) repaired, "
       << t.dangling_ends << " end(s) off the border), sampled to " << g.cols << " x " << g.rows << " nodes at "
       << g.cell_dx << " m";
    note(os.str());
    return g;
}

}  // namespace

bool point_in_building(const modeling::PlacedBuilding& b, double x, double y) {
    return point_in_polygon(b.rings, {x, y});
}

namespace {

/// For every coverage cell, the building whose footprint contains its centre (−1: none). Buildings are rasterized
/// over their bounding boxes, so the cost is the buildings' area, not cells × buildings.
std::vector<std::int32_t> building_mask(const geo::RasterGrid& g, const Vec3& origin,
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

}  // namespace

ReceiverSet place_receivers(const Scenario& sc, const geo::ElevationGrid& grid, const Vec3& origin,
                            const std::vector<modeling::PlacedBuilding>& buildings) {
    ReceiverSet rs;
    const auto& rc = sc.receivers;
    auto height_at = [&](double x_local, double y_local, std::int32_t building) -> std::optional<double> {
        if (building >= 0) {
            if (rc.indoor.value_or(false)) {   // receivers.indoor: on the ground inside (transmission reaches it)
                auto ground = modeling::terrain_height_at(grid, origin, x_local, y_local);
                if (!ground) return std::nullopt;
                return *ground + rc.height_m;
            }
            if (!rc.above_roofs) return std::nullopt;
            // Stepped blocks: the roof of the cell under the receiver, not the block's highest.
            return modeling::roof_z_at(buildings[std::size_t(building)], x_local, y_local) + rc.height_m;
        }
        auto ground = modeling::terrain_height_at(grid, origin, x_local, y_local);
        if (!ground) return std::nullopt;
        return *ground + rc.height_m;
    };
    if (rc.grid) {
        std::array<double, 4> extent{grid.origin_x, grid.origin_y - grid.rows * grid.cell_dy,
                                     grid.origin_x + grid.cols * grid.cell_dx, grid.origin_y};
        if (rc.extent) extent = *rc.extent;
        geo::RasterGrid& g = rs.coverage;
        g.spacing_m = rc.grid_spacing_m;
        g.origin_x = extent[0];
        g.origin_y = extent[3];
        // Sized in double first: a tiny spacing or a huge extent must be refused, not overflow int or exhaust memory.
        const double cols = std::max(1.0, std::floor((extent[2] - extent[0]) / g.spacing_m + 1e-9));
        const double rows = std::max(1.0, std::floor((extent[3] - extent[1]) / g.spacing_m + 1e-9));
        if (!(cols * rows <= kMaxGridReceivers)) {
            // Per receiver at least: its position, name, cell index and building-mask entry.
            const double bytes = cols * rows * double(sizeof(Vec3) + sizeof(std::string) + sizeof(std::int64_t) +
                                                      sizeof(std::int32_t));
            std::ostringstream os;
            os.precision(6);
            os << "receivers.grid_spacing_m = " << g.spacing_m << " over ";
            if (rc.extent)
                os << "receivers.extent = [" << extent[0] << ", " << extent[1] << ", " << extent[2] << ", "
                   << extent[3] << "] (" << sc.location_of("receivers.extent") << ")";
            else
                os << "the terrain extent [" << extent[0] << ", " << extent[1] << ", " << extent[2] << ", " << extent[3]
                   << "]";
            os << " needs " << cols << " x " << rows << " = " << cols * rows << " receivers (at least "
               << bytes / double(1u << 30) << " GiB); the limit is " << static_cast<long long>(kMaxGridReceivers)
               << " receivers: use a larger receivers.grid_spacing_m or a smaller receivers.extent";
            throw InputError(sc.location_of("receivers.grid_spacing_m"), os.str());
        }
        {
            // Per receiver: its placement (position, name, cell, mask), its trace result, the coverage bands and,
            // when paths.csv is written, at least one kept path and its CSV row (~200 characters).
            const bool paths = sc.output.paths.value_or(cols * rows <= 10000);
            const double per_receiver = double(sizeof(Vec3) + sizeof(std::string) + sizeof(std::int64_t) +
                                               sizeof(std::int32_t) + sizeof(raytrace::ReceiverResult) +
                                               10 * sizeof(float)) +
                                        (paths ? double(sizeof(raytrace::Path)) + 200.0 : 0.0);
            std::ostringstream os;
            os.precision(6);
            os << "a receiver grid of " << cols << " x " << rows << " receivers (receivers.grid_spacing_m = "
               << g.spacing_m << (paths ? ", with output.paths" : "") << ")";
            check_memory(cols * rows * per_receiver, sc.location_of("receivers.grid_spacing_m"), os.str());
        }
        g.cols = int(cols);
        g.rows = int(rows);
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
                if (mask[cell] >= 0 && rc.indoor.value_or(false)) {
                    // Indoor: inside the footprint and below the roof of its cell (a taller height_m is above it).
                    const bool below_roof = *z < modeling::roof_z_at(buildings[std::size_t(mask[cell])], x, y);
                    if (below_roof) ++rs.indoor_receivers;
                    rs.indoor.resize(rs.positions.size(), 0);
                    rs.indoor.back() = below_roof ? 1 : 0;
                }
                rs.names.emplace_back();
                rs.cell.push_back(std::int64_t(cell));
            }
        rs.grid_receivers = rs.positions.size();
        if (!rs.indoor.empty()) rs.indoor.resize(rs.positions.size(), 0);
    }
    for (const auto& p : rc.points) {
        const double x = p.position.x - origin.x, y = p.position.y - origin.y;
        std::int32_t building = -1;
        for (std::size_t bi = 0; bi < buildings.size() && building < 0; ++bi)
            if (point_in_building(buildings[bi], x, y)) building = std::int32_t(bi);
        auto ground = building >= 0 ? std::optional<double>(modeling::roof_z_at(buildings[std::size_t(building)], x, y))
                                    : modeling::terrain_height_at(grid, origin, x, y);
        if (!ground) {
            std::ostringstream os;
            os.precision(10);
            os << "receivers.point '" << p.name << "' at (" << p.position.x << ", " << p.position.y
               << ") is outside the terrain or over a void";
            throw InputError(sc.path, os.str());
        }
        rs.positions.push_back({x, y, *ground + p.height_m});
        if (!rs.indoor.empty()) rs.indoor.push_back(0);   // named points stand on the roof (as before)
        rs.names.push_back(p.name);
        rs.cell.push_back(-1);
    }
    if (rs.positions.empty()) throw InputError(sc.path, "no receiver is placed: the grid is empty and no point is given");
    return rs;
}

namespace {

/// buildings.material_attribute: each placed building's walls and roof get the material that buildings.materials maps
/// its footprint's attribute value to (a merged block: its first member with a mapped value). No value: the defaults;
/// a value not in the table: the defaults, reported by building id (one note per building).
void assign_building_materials(const Scenario& sc, const BuiltScene& s, std::vector<raytrace::Material>& materials,
                               std::vector<std::uint16_t>& material_of_triangle,
                               const std::function<void(const std::string&)>& note) {
    const BuildingsConfig& bc = sc.buildings;
    if (bc.material_attribute.empty()) return;
    std::map<std::string, const std::string*> value_of_id;
    for (const geo::Footprint& f : s.footprints) value_of_id[f.id] = &f.material_value;
    std::vector<int> slot_of_building(s.joined.buildings.size(), -1);
    for (std::size_t b = 0; b < s.joined.buildings.size(); ++b) {
        const std::string& id = s.joined.buildings[b].id;
        std::string chosen, unknown;
        for (std::size_t start = 0; start <= id.size();) {  // "12+13": the footprints of a merged block
            const std::size_t plus = std::min(id.find('+', start), id.size());
            const auto it = value_of_id.find(id.substr(start, plus - start));
            start = plus + 1;
            if (it == value_of_id.end() || it->second->empty()) continue;
            const auto m = bc.material_of_value.find(*it->second);
            if (m == bc.material_of_value.end()) {
                if (unknown.empty()) unknown = *it->second;
            } else if (chosen.empty()) {
                chosen = m->second;
            }
        }
        if (chosen.empty()) {
            if (!unknown.empty())
                note("building " + id + ": " + bc.material_attribute + " = \"" + unknown +
                     "\" is not in buildings.materials; its walls and roof keep materials.walls / materials.roofs");
            continue;
        }
        const auto it = std::find_if(materials.begin() + 3, materials.end(),
                                     [&](const raytrace::Material& m) { return m.name == chosen; });
        if (it != materials.end()) {
            slot_of_building[b] = int(it - materials.begin());
        } else {
            materials.push_back(scenario_material(sc.materials, chosen));
            slot_of_building[b] = int(materials.size() - 1);
        }
    }
    const TriangleMesh& mesh = s.joined.mesh;
    for (std::size_t t = 0; t < material_of_triangle.size(); ++t) {
        const std::int32_t b = t < mesh.building.size() ? mesh.building[t] : -1;
        if (b >= 0 && std::size_t(b) < slot_of_building.size() && slot_of_building[std::size_t(b)] >= 0 &&
            mesh.kind[t] != SurfaceKind::terrain)
            material_of_triangle[t] = std::uint16_t(slot_of_building[std::size_t(b)]);
    }
}

}  // namespace

std::unique_ptr<BuiltScene> build_scene(const Scenario& sc, const StageHooks& hooks, const SceneBuildOptions& build) {
    auto begin = [&](const std::string& name) {
        if (hooks.begin) hooks.begin(name);
    };
    auto end = [&] {
        if (hooks.end) hooks.end();
    };
    auto note = [&](const std::string& text) {
        if (hooks.note) hooks.note(text);
    };
    // Materials first: a frequency outside a material's range stops the run before any work.
    // materials.terrain only where there is a ground (terrain.kind = "none" traces objects alone).
    const raytrace::Material terrain_material = scenario_material(sc.materials, sc.materials.terrain);
    const raytrace::Material wall_material = scenario_material(sc.materials, sc.materials.walls);
    const raytrace::Material roof_material = scenario_material(sc.materials, sc.materials.roofs);
    if (sc.terrain.kind != TerrainConfig::Kind::none) terrain_material.check_frequency(sc.source.frequency_hz);
    for (const auto* m : {&wall_material, &roof_material}) m->check_frequency(sc.source.frequency_hz);

    auto out = std::make_unique<BuiltScene>();
    BuiltScene& s = *out;
    const bool contours = sc.terrain.kind == TerrainConfig::Kind::contours;
    begin("reading terrain " + (sc.terrain.kind == TerrainConfig::Kind::dem ? sc.terrain.dem_label()
                                : contours ? sc.terrain.contours_path + " (contours)" : std::string("(synthetic)")));
    s.grid = sc.terrain.kind == TerrainConfig::Kind::dem ? geo::read_elevation_tiles(sc.terrain.dem_paths, sc.terrain.dem_options)
             : contours ? contour_terrain_grid(sc, note)
                        : internal::synthetic_terrain_grid(sc);   // flat / none
    end();
    const geo::ElevationGrid& grid = s.grid;
    if (!grid.reprojection.empty()) note("terrain " + grid.reprojection);

    if (!sc.buildings.footprints_path.empty()) {
        begin("reading footprints " + sc.buildings.footprints_path);
        s.footprints = geo::read_footprints(sc.buildings.footprints_path, footprint_options(sc.buildings, grid.crs_wkt),
                                            &s.footprint_report);
        end();
        const geo::FootprintReadReport& fr = s.footprint_report;
        if (!fr.layers_skipped.empty() || fr.not_buildings || !fr.skipped.empty()) {
            std::string text = std::to_string(s.footprints.size()) + " footprint(s) read";
            if (fr.not_buildings) text += ", " + std::to_string(fr.not_buildings) + " area(s) that are not buildings skipped";
            if (!fr.skipped.empty())
                text += ", " + std::to_string(fr.skipped.size()) + " building(s) skipped (first: " + fr.skipped.front().id +
                        ": " + fr.skipped.front().reason + ")";
            if (!fr.layers_skipped.empty()) {
                text += "; layers not read:";
                for (const auto& l : fr.layers_skipped) text += " " + l;
            }
            note(text);
        }
        for (const auto& w : fr.warnings) note("warning: " + w);
    }

    // The local frame: the grid's centre, rounded to whole metres, so Embree's floats stay within ~1 km of 0.
    const double cx = grid.origin_x + 0.5 * grid.cols * grid.cell_dx;
    const double cy = grid.origin_y - 0.5 * grid.rows * grid.cell_dy;
    s.origin = Vec3{std::round(cx), std::round(cy), 0.0};
    s.convergence_deg = geo::grid_convergence_deg(grid.crs_wkt, s.origin.x, s.origin.y);

    begin("faceting terrain (thesis Algorithm 5)");
    s.terrain = modeling::facet_grid(grid, s.origin);
    end();

    begin("joining buildings to the terrain");
    s.joined = modeling::join_buildings(s.terrain, grid, s.footprints, join_options(sc.buildings),
                                        sc.buildings.fail_on_bad_building);
    end();
    if (!s.joined.rejected.empty())
        note(std::to_string(s.joined.rejected.size()) + " building(s) rejected (see summary.json), first: " +
             s.joined.rejected.front().id + ": " + s.joined.rejected.front().reason);

    if (sc.scene.decimate) {
        begin("decimating the scene (thesis Algorithms 6-8)");
        modeling::DecimateResult d = modeling::decimate(s.joined.mesh, decimate_options(sc.scene, sc.trace), &grid);
        s.undecimated = std::move(s.joined.mesh);
        s.joined.mesh = std::move(d.mesh);
        d.mesh = TriangleMesh{};
        s.decimation = std::move(d);
        end();
        note("decimation: " + std::to_string(s.decimation->triangles_before) + " -> " +
             std::to_string(s.decimation->polygons) + " polygons / " + std::to_string(s.decimation->contours) +
             " contours -> " + std::to_string(s.decimation->triangles_after) + " triangles");
    }

    // The traced mesh is the joined surface plus the [[objects]]. The objects are free-standing solids and surfaces,
    // not joined to the terrain as buildings are: where one stands on the ground its corners lie on terrain edges
    // (T-junctions by construction), so the 2-manifold checks and the certificate cover the joined surface, and the
    // objects are counted beside it. Only with terrain.kind = "none" (no ground: add_scenario_objects removes the
    // synthetic one) are the objects the whole scene, and then they are what is certified — never a phantom ground.
    std::vector<std::uint16_t> material_of_triangle(s.joined.mesh.triangle_count());
    for (std::size_t t = 0; t < material_of_triangle.size(); ++t)
        material_of_triangle[t] = std::uint16_t(s.joined.mesh.kind[t]);  // 0 terrain, 1 wall, 2 roof
    std::vector<raytrace::Material> materials{terrain_material, wall_material, roof_material};
    assign_building_materials(sc, s, materials, material_of_triangle, note);
    const bool objects_only = sc.terrain.kind == TerrainConfig::Kind::none;
    const std::size_t surface_triangles = s.joined.mesh.triangle_count();
    auto add_objects = [&] {
        internal::add_scenario_objects(sc, s.origin, s.joined.mesh, materials, material_of_triangle);
        s.object_triangles = objects_only ? s.joined.mesh.triangle_count()
                                          : s.joined.mesh.triangle_count() - surface_triangles;
    };
    if (objects_only) {
        add_objects();
        if (s.decimation) {
            // The reference of the Hausdorff distance is the same objects, undecimated (materials not needed).
            std::vector<raytrace::Material> scratch_materials = materials;
            std::vector<std::uint16_t> scratch(s.undecimated.triangle_count(), 0);
            internal::add_scenario_objects(sc, s.origin, s.undecimated, scratch_materials, scratch);
        }
    }

    // Deferred (certify_built_scene, later) only when the certified surface is the whole traced mesh: no [[objects]]
    // appended after it.
    const bool defer = build.certify && build.defer_certificate && (objects_only || sc.objects.empty());
    if (build.certify && !defer) {
        begin("certifying the scene mesh");
        s.certificate_pending = true;
        certify_built_scene(sc, s, {});
        end();
    }
    if (!objects_only && !sc.objects.empty()) add_objects();
    if (build.certify && !defer) note(certificate_line(s));
    s.certificate_pending = defer;

    begin("building the ray scene (Embree)");
    s.ray_scene = std::make_unique<raytrace::RayScene>(s.joined.mesh, std::move(materials), std::move(material_of_triangle));
    end();
    return out;
}

std::string certificate_line(const BuiltScene& s) {
    const auto& report = s.report;
    std::ostringstream os;
    os << "mesh: " << report.triangles << " triangles, " << report.boundary_loops << " boundary loop(s), "
       << report.non_manifold_edges << " non-manifold edges, " << report.t_junctions << " T-junctions, "
       << report.inconsistent_edges << " inconsistently oriented edges -> " << (report.ok() ? "OK" : "NOT OK");
    return os.str();
}

void certify_built_scene(const Scenario& sc, BuiltScene& s, const StageHooks& hooks) {
    if (!s.certificate_pending) return;
    // terrain.kind = "none": no ground, so no DEM to measure the scene against.
    const geo::ElevationGrid* dem = sc.terrain.kind == TerrainConfig::Kind::none ? nullptr : &s.grid;
    s.certificate = modeling::certify_scene(s.joined.mesh, s.joined.buildings, dem,
                                            s.decimation ? &s.undecimated : nullptr, 2.0);
    s.report = s.certificate.mesh;
    s.certificate_pending = false;
    if (hooks.note) hooks.note(certificate_line(s));
}

modeling::SceneMaterials export_materials(const Scenario& sc, const BuiltScene& scene) {
    modeling::SceneMaterials materials;
    materials.by_kind = {sc.materials.terrain, sc.materials.walls, sc.materials.roofs};
    // The exports speak P.2040 names (Sionna RT's ITU types): a [[materials.custom]] with a `base` exports as its base,
    // a P.527 ground as the P.2040 ground of its moisture class (an approximation: Sionna's ITU grounds stop at
    // 10 GHz too); a custom material of its own numbers has no such name.
    for (const auto& m : scene.ray_scene->materials()) {
        std::string name = m.name;
        for (const CustomMaterial& c : sc.materials.custom) {
            if (c.name != name) continue;
            if (c.model != CustomMaterial::Model::base)
                throw InputError(sc.location_of("materials.custom"),
                                 "material `" + name + "` ([[materials.custom]], its own numbers) has no ITU-R P.2040 "
                                 "name for the Sionna RT / Mitsuba export; give it `base = \"...\"` to export it");
            name = c.base;
        }
        const std::string suffix = "_p527";
        if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
            name = name.substr(0, name.size() - suffix.size());
        materials.names.push_back(name);
    }
    for (std::uint32_t t = 0; t < scene.joined.mesh.triangle_count(); ++t)
        materials.of_triangle.push_back(scene.ray_scene->material_index_of(t));
    return materials;
}

std::optional<double> surface_height_at(const BuiltScene& scene, double x, double y) {
    for (const auto& b : scene.joined.buildings)
        if (point_in_building(b, x, y)) return modeling::roof_z_at(b, x, y);
    return modeling::terrain_height_at(scene.grid, scene.origin, x, y);
}

Vec2 scene_xy_from_geodetic(const BuiltScene& scene, const geo::GeodeticPoint& p) {
    if (scene.grid.crs_wkt.empty())
        throw InputError(scene.grid.source, "the terrain has no CRS: a WGS84 site cannot be placed in the scene");
    try {
        return geo::projected_from_geodetic(scene.grid.crs_wkt, p);
    } catch (const InputError& e) {
        throw InputError(scene.grid.source, "cannot place the site in the scene CRS: " + e.message());
    }
}

}  // namespace umbra::scenarios
