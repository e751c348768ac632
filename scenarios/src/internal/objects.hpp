// Scenes without a DEM ([terrain] kind = "flat" | "none") and explicit [[objects]] (boxes, walls, screens,
// wedges) for canonical propagation scenes. See scenarios/README.md.
#pragma once
#include <cstdint>
#include <vector>

#include "umbra/geo/raster.hpp"
#include "umbra/base/mesh.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/scenarios/scenario.hpp"

namespace umbra::scenarios::internal {

/// The terrain grid of a scene without a DEM: 3 × 3 nodes spanning terrain.extent at terrain.height_m, no CRS
/// (local metres). For kind "none" the grid only gives receivers and sources their base height (0 m + height).
geo::ElevationGrid synthetic_terrain_grid(const Scenario& scenario);

/// Appends the scenario's objects to `mesh` (local frame: scene coordinates minus `origin`) with their materials
/// (appended to `materials` after its first three, one slot per distinct name; indices in `material_of_triangle`,
/// one per triangle of `mesh`); for terrain kind "none" removes the terrain's triangles first.
void add_scenario_objects(const Scenario& scenario, const Vec3& origin, TriangleMesh& mesh,
                          std::vector<raytrace::Material>& materials, std::vector<std::uint16_t>& material_of_triangle);

}  // namespace umbra::scenarios::internal
