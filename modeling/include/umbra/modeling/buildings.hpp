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
};

struct JoinResult {
    TriangleMesh mesh;                          ///< terrain with buildings as protrusions
    std::vector<PlacedBuilding> buildings;      ///< mesh.building indexes this
    std::vector<RejectedBuilding> rejected;
    std::size_t merged_groups = 0;              ///< groups of touching/overlapping footprints united into one block
    std::size_t nudged_vertices = 0;            ///< footprint vertices moved ≤ 1 cm off grid lines (degeneracy)
};

/// Joins building footprints (scene CRS) to the faceted terrain (the ∪* operation of the thesis, flat roofs):
/// the terrain triangles are cut along every footprint edge, triangles inside footprints removed, walls rise from the
/// terrain's own vertices along the outline to the roof, and the roof (with courtyards) is triangulated (CGAL CDT).
/// Footprints with `problem` set, invalid rings, or outlines leaving the valid terrain are rejected with a reason;
/// when `fail_on_bad_building` is true the first such footprint throws InputError instead.
JoinResult join_buildings(const TerrainMesh& terrain, const geo::ElevationGrid& grid,
                          const std::vector<geo::Footprint>& footprints, const JoinOptions& options,
                          bool fail_on_bad_building);

}  // namespace umbra::modeling
