// Buildings as protrusions of the terrain shell: footprints validated, cut into the terrain, extruded to flat roofs
// (one per footprint: a block of joined footprints of different heights gets a stepped roof).
#pragma once
#include <string>
#include <vector>

#include "umbra/geo/footprints.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/modeling/terrain.hpp"

namespace umbra::modeling {

/// One flat part of a block's roof: the part of the block that takes one height.
struct RoofCell {
    std::string id;                        ///< footprint id(s) of that height in the block ("12+14"); "" for none
    std::vector<std::vector<Vec2>> rings;  ///< local xy; rings[0] outer CCW, holes CW (may touch in a vertex)
    double roof_z = 0;                     ///< roof height, metres
    double height_m = 0;                   ///< requested height above ground
};

/// A building that made it into the scene, in local coordinates.
struct PlacedBuilding {
    std::string id;                      ///< footprint id(s) from the source file ("12+13" for a merged block)
    std::vector<std::vector<Vec2>> rings;  ///< local xy; rings[0] outer CCW, holes CW
    double base_z = 0;                   ///< lowest terrain height along the outline, metres
    double roof_z = 0;                   ///< highest roof height (the only one for a flat roof), metres
    double height_m = 0;                 ///< requested height above ground (the tallest member's)
    /// The roof's flat parts: one per distinct member height (more where a height's region falls apart), empty for a
    /// flat roof (one footprint, or joined footprints of one height). Together they tile `rings`.
    std::vector<RoofCell> cells;
};

/// Roof height (metres) of `b` over local point (x, y): the cell containing it, else `b.roof_z` (also for a point
/// outside the building or on a cell boundary, where the taller side wins).
double roof_z_at(const PlacedBuilding& b, double x, double y);

/// A footprint that was not used, and why.
struct RejectedBuilding {
    std::string id;
    std::string reason;  ///< e.g. "self-intersecting outer ring near (321002.1, 130511.7)"
};

struct JoinOptions {
    /// Roof height = reference ground height along the outline (its mean) + building height, but never less than
    /// `min_wall_height_m` above the highest ground point of the outline (walls must not invert on steep ground).
    /// In a stepped block each roof cell is raised alike (two cells raised to the same height meet without a step).
    double min_wall_height_m = 2.0;
    /// Footprints closer than this to each other (metres) form one group: touching or overlapping (terraced houses).
    /// A vertex within this distance of a neighbour's edge is first moved 1 mm past it (hairline gaps close), then the
    /// group is united (CGAL Boolean union on the exact kernel) into blocks named "a+b+c". Each footprint keeps its
    /// own roof height: the block's roof is split into cells by the member outlines (where footprints overlap, the
    /// overlap takes the taller roof; reported in JoinResult::overlaps), and vertical step walls stand only where two
    /// cells of different heights meet, from the lower roof up to the higher one (no wall between equal roofs, none
    /// inside the solid). All cells share the block's reference ground height (the mean along its outer ring).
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
    /// Footprints whose areas overlap (not just touch): "buildings A and B overlap (2.40 m2) near (x, y): the overlap
    /// takes B's roof (9 m)" — or "(both 6 m)".
    std::vector<std::string> overlaps;
    /// Blocks of different heights whose roof could not be split into consistent cells (why: cell edges crossing
    /// after the outline was moved off the grid's lines, cells thinner than 1e-6 m, ...); each got one flat roof at
    /// the tallest member's height. One entry per such block: "building ID: why; one flat roof at H m".
    std::vector<std::string> flat_roofed;
    std::size_t merged_groups = 0;              ///< groups of touching/overlapping footprints united into one block
    std::size_t nudged_vertices = 0;            ///< footprint vertex moves off grid lines and nodes (JoinOptions)
    std::size_t cut_triangles = 0;              ///< terrain triangles re-triangulated along footprint edges
    std::size_t removed_terrain_triangles = 0;  ///< terrain triangles entirely under a building
    /// Internal anomalies (CGAL added a vertex, a roof with an unexpected triangle count): never expected; each
    /// entry names the building. A non-empty list means check_mesh is likely to fail too.
    std::vector<std::string> diagnostics;
};

/// Joins building footprints (scene CRS) to the faceted terrain (the ∪* operation of the thesis, flat roofs, stepped
/// where joined footprints differ in height):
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
