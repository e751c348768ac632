// Buildings as protrusions of the terrain shell: footprints validated, cut into the terrain, extruded to flat roofs.
#pragma once
#include <string>
#include <vector>

#include "umbra/geo/raster.hpp"
#include "umbra/modeling/terrain.hpp"

namespace umbra::modeling {

/// A building that made it into the scene, in local coordinates.
struct PlacedBuilding {
    std::string id;                      ///< footprint id(s) from the source file ("12+13" for a merged block)
    std::vector<std::vector<Vec2>> rings;  ///< local xy; rings[0] outer CCW, holes CW
    double base_z = 0;                   ///< lowest terrain height along the outline, metres
    double roof_z = 0;                   ///< flat roof height, metres
    double height_m = 0;                 ///< requested height above ground
};

/// A footprint that was not used, and why.
struct RejectedBuilding {
    std::string id;
    std::string reason;  ///< e.g. "self-intersecting outer ring near (321002.1, 130511.7)"
};

struct JoinOptions {
    /// Roof height = reference ground height along the outline (its mean) + building height, but never less than
    /// `min_wall_height_m` above the highest ground point of the outline (walls must not invert on steep ground).
    double min_wall_height_m = 2.0;
    /// Footprints closer than this to each other (metres) form one group: touching or overlapping (terraced houses).
    /// A vertex within this distance of a neighbour's edge is first moved 1 mm past it (hairline gaps close), then the
    /// group is united (CGAL Boolean union on the exact kernel) into blocks named "a+b+c", height = their maximum.
    /// Parts of the union that meet in a single point are pulled 2 cm apart there and stay separate blocks; a courtyard
    /// that closes in a single point opens there into a ~3 cm slit. When the
    /// union cannot be made valid, the largest footprint is kept and the others are rejected
    /// ("overlaps/touches building X (why)"); such rejections never throw.
    double touch_tolerance_m = 0.02;
    /// A footprint vertex closer than this to a grid line, cell diagonal or node, or a footprint edge closer than this
    /// to a grid node, is moved by `nudge_step_m`..2.25·`nudge_step_m` (counted in JoinResult::nudged_vertices), so
    /// that no footprint vertex lies on a mesh edge and no footprint edge passes through a mesh vertex.
    /// Requires nudge_step_m ≥ 2·degeneracy_tolerance_m and touch_tolerance_m > 2·nudge_step_m (else InputError).
    double degeneracy_tolerance_m = 1e-3;
    /// Footprints leaving the grid's node rectangle are clipped to it, 0.3 cell inside the border (walls then stand
    /// on the cut); false: such footprints are rejected ("outline is outside the terrain"). Footprints crossing a
    /// NoData void inside the grid are always rejected.
    bool clip_to_terrain = true;
    double nudge_step_m = 4e-3;
};

struct JoinResult {
    TriangleMesh mesh;                          ///< terrain with buildings as protrusions
    std::vector<PlacedBuilding> buildings;      ///< mesh.building indexes this
    std::vector<RejectedBuilding> rejected;
    std::vector<std::string> clipped;           ///< "building ID: clipped to the terrain border near (x, y) (a -> b m2)"
    std::size_t merged_groups = 0;              ///< groups of touching/overlapping footprints united into one block
    std::size_t nudged_vertices = 0;            ///< footprint vertex moves (4–9 mm each) off grid lines and nodes
    std::size_t cut_triangles = 0;              ///< terrain triangles re-triangulated along footprint edges
    std::size_t removed_terrain_triangles = 0;  ///< terrain triangles entirely under a building
    /// Internal anomalies (CGAL added a vertex, a roof with an unexpected triangle count): never expected; each
    /// entry names the building. A non-empty list means check_mesh is likely to fail too.
    std::vector<std::string> diagnostics;
};

/// Joins building footprints (scene CRS) to the faceted terrain (the ∪* operation of the thesis, flat roofs):
/// the terrain triangles are cut along every footprint edge, triangles inside footprints removed, walls rise from the
/// terrain's own vertices along the outline to the roof, and the roof (with courtyards) is triangulated (CGAL CDT).
/// Footprints with `problem` set, invalid rings, or outlines leaving the valid terrain are rejected with a reason;
/// when `fail_on_bad_building` is true the first such footprint throws InputError instead.
/// Preconditions: `terrain` = facet_grid(grid, terrain.mesh.origin); footprints in the grid's CRS.
/// Every rejection reason starts with "building ID: " and gives a scene-CRS coordinate where one applies.
JoinResult join_buildings(const TerrainMesh& terrain, const geo::ElevationGrid& grid,
                          const std::vector<geo::Footprint>& footprints, const JoinOptions& options,
                          bool fail_on_bad_building);

}  // namespace umbra::modeling
