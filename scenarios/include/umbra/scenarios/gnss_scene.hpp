// Sky geometry seen from points of a built scene: the direction of a satellite in the scene's local frame, line of
// sight along it (one point, or every receiver at once), the obstruction mask of a point, and placing a site.
#pragma once
#include <cstdint>
#include <vector>

#include "umbra/base/vec.hpp"
#include "umbra/geo/frames.hpp"
#include "umbra/scenarios/gnss_plots.hpp"
#include "umbra/scenarios/scene_build.hpp"

namespace umbra::scenarios {

/// Unit vector in the scene's local frame (x = grid east, y = grid north, z = up) towards true azimuth `az_deg`
/// (degrees clockwise from true north), elevation `el_deg` (degrees above the horizontal plane). The grid azimuth is
/// the true one minus the scene's meridian convergence.
Vec3 scene_direction(const BuiltScene& scene, double az_deg, double el_deg);

/// True when nothing in the scene blocks the ray from `point_local` (local frame, m) along `direction` (unit, local
/// frame) within 1000 km; the ray starts raytrace::surface_offset_m off the point.
bool line_of_sight(const BuiltScene& scene, const Vec3& point_local, const Vec3& direction);

/// Line of sight from every receiver (local frame, m) along one plane-wave direction (unit, local frame), cast
/// exactly as the tracer's first stage casts it (16-ray packets of consecutive receivers, origin moved off the
/// surface by raytrace::surface_offset_m, no far limit), so `los[i]` (1 visible, 0 blocked) equals
/// raytrace::trace(...)[i].los. `threads` as trace.threads (0: all cores); the result does not depend on it.
void los_sweep(const BuiltScene& scene, const std::vector<Vec3>& receivers, const Vec3& direction,
               std::vector<std::uint8_t>& los, int threads = 0);

/// The obstruction mask seen from `point_local` (local frame, m): one ray per cell centre of an az × el grid
/// (true azimuth [0, 360), elevation [0, 90]), as SkyMask lays it out.
SkyMask sky_mask(const BuiltScene& scene, const Vec3& point_local, int az_cells = 360, int el_cells = 90);

/// A site placed in a scene: local frame position and WGS84 (for look angles).
struct ScenePoint {
    Vec3 local;                  ///< local frame [m]
    Vec2 scene_xy;               ///< scene CRS [m]
    geo::GeodeticPoint geodetic; ///< WGS84; height = scene height + geoid undulation (see place_point)
};

/// A point at scene-CRS (x, y) [m]: `height_above_surface_m` over the roof or terrain there. `geoid_undulation_m` is
/// added to scene heights to get ellipsoidal heights (0 when no geoid model is configured; affects only the look
/// angles, negligibly). Throws InputError when (x, y) is outside the terrain or over a void, or when the terrain has
/// no CRS.
ScenePoint place_point(const BuiltScene& scene, const Vec2& scene_xy, double height_above_surface_m,
                       double geoid_undulation_m = 0);

}  // namespace umbra::scenarios
