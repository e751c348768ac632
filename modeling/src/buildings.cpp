// join_buildings: the steps in order (internal/buildings_internal.hpp names the file of each).
//   1. footprints validated (local coordinates, rings cleaned and oriented) and clipped to the terrain,
//   2. touching/overlapping footprints grouped and each group united; a block of different heights is split into
//      roof cells (one per height, the taller member owning an overlap),
//   3. vertices nudged off the grid's lines so that no footprint vertex lies on a mesh edge,
//   4. each outline located on the terrain, every footprint-edge × mesh-edge crossing computed once per mesh edge,
//   5. ground vertices along the outlines; the cut terrain triangles re-triangulated (CDT), what lies under a
//      building dropped,
//   6. walls from the ground vertices along each ring to the roof of the cell behind them, step walls between cells
//      of different heights, each cell's roof by CDT,
//   7. the vertex list compacted.
#include "umbra/modeling/buildings.hpp"

#include <algorithm>
#include <sstream>

#include "internal/buildings_internal.hpp"
#include "umbra/base/error.hpp"

namespace umbra::modeling {

namespace internal {

void SceneBuilder::compact() {
    auto& mesh = result.mesh;
    std::vector<std::int64_t> remap(vertices.size(), -1);
    for (auto& tri : mesh.triangles)
        for (auto& v : tri) {
            if (remap[v] < 0) {
                remap[v] = std::int64_t(mesh.vertices.size());
                mesh.vertices.push_back(vertices[v]);
            }
            v = std::uint32_t(remap[v]);
        }
}

}  // namespace internal

double roof_z_at(const PlacedBuilding& b, double x, double y) {
    double z = -1e300;
    for (const auto& c : b.cells)
        if (point_in_polygon(c.rings, Vec2{x, y})) z = std::max(z, c.roof_z);
    return z > -1e300 ? z : b.roof_z;
}

JoinResult join_buildings(const TerrainMesh& terrain, const geo::ElevationGrid& grid,
                          const std::vector<geo::Footprint>& footprints, const JoinOptions& options,
                          bool fail_on_bad_building) {
    using namespace internal;
    UMBRA_CHECK(terrain.cell_triangles.size() == 2 * std::size_t(grid.cols - 1) * std::size_t(grid.rows - 1),
                "terrain was not faceted from this grid");
    if (!(options.degeneracy_tolerance_m > 0) || !(options.nudge_step_m >= 2 * options.degeneracy_tolerance_m) ||
        !(options.touch_tolerance_m > 2 * options.nudge_step_m) || !(options.min_wall_height_m > 0)) {
        std::ostringstream os;
        os << "join options: need degeneracy_tolerance_m > 0 (" << options.degeneracy_tolerance_m
           << "), nudge_step_m >= 2 x degeneracy_tolerance_m (" << options.nudge_step_m
           << "), touch_tolerance_m > 2 x nudge_step_m (" << options.touch_tolerance_m << ") and min_wall_height_m > 0 ("
           << options.min_wall_height_m << ")";
        throw InputError("JoinOptions", os.str());
    }
    JoinResult result;
    const Vec3 origin = terrain.mesh.origin;
    const Where where{origin};
    // A bad building is a fault of the footprint file, not of the terrain: messages carry the footprints' source.
    std::string footprint_source = "buildings";
    for (const auto& fp : footprints)
        if (!fp.source.empty()) { footprint_source = fp.source; break; }
    auto reject = [&](const std::string& id, const std::string& reason, bool is_input_error) {
        const std::string text = "building " + id + ": " + reason;
        if (fail_on_bad_building && is_input_error) throw InputError(footprint_source, text);
        result.rejected.push_back(RejectedBuilding{id, text});
    };

    std::vector<Candidate> cands = validate_footprints(footprints, origin, where, reject);
    if (options.clip_to_terrain) {
        const double mx = 0.3 * grid.cell_dx, my = 0.3 * grid.cell_dy;
        clip_to_terrain(cands, Vec2{grid.node_x(0) - origin.x + mx, grid.node_y(grid.rows - 1) - origin.y + my},
                        Vec2{grid.node_x(grid.cols - 1) - origin.x - mx, grid.node_y(0) - origin.y - my}, where, reject,
                        result.clipped);
    }
    std::vector<Candidate> blocks = unite_touching(cands, options, where, reject, result.merged_groups, result);
    const GridFrame g{grid.node_x(0) - origin.x, grid.node_y(0) - origin.y, grid.cell_dx, grid.cell_dy, grid.cols, grid.rows};
    const Locator loc{terrain, g};
    std::vector<Candidate> placed;
    std::vector<Placement> placements;
    nudge_and_place(blocks, loc, options, where, reject, result.nudged_vertices, placed, placements, result.flat_roofed);

    result.mesh.origin = origin;
    SceneBuilder scene{terrain, loc, where, result, terrain.mesh.vertices, {}, {}};
    std::vector<std::vector<std::vector<std::uint32_t>>> ground;
    for (std::size_t bi = 0; bi < placed.size(); ++bi)
        ground.push_back(scene.commit_ground(std::int32_t(bi), placed[bi], placements[bi]));
    for (auto& kv : scene.edge_splits) std::sort(kv.second.begin(), kv.second.end());
    result.cut_triangles = scene.cut.size();
    result.mesh.triangles.reserve(terrain.mesh.triangles.size() + 8 * scene.cut.size());
    scene.keep_uncut_terrain(placed);
    scene.retriangulate_cut(placed);
    for (std::size_t bi = 0; bi < placed.size(); ++bi) {
        std::string why;
        if (scene.add_walls_and_roofs(placed[bi], ground[bi], placed[bi].cells, options, why)) continue;
        std::ostringstream os;
        os << "building " << placed[bi].id << ": " << why << "; one flat roof at " << placed[bi].height_m << " m";
        result.flat_roofed.push_back(os.str());
        scene.add_walls_and_roofs(placed[bi], ground[bi], {}, options, why);  // flat: never refuses
    }
    scene.compact();
    return result;
}

}  // namespace umbra::modeling
