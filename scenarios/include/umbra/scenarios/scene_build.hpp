// The scene half of the study pipeline, shared by `umbra run`, `umbra sky --scene` and GNSS study runs:
// read inputs → facet terrain → join buildings → (decimate) → add [[objects]] → certify mesh → build the ray scene;
// and the receivers on it.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "umbra/geo/frames.hpp"
#include "umbra/geo/footprints.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/certificate.hpp"
#include "umbra/modeling/decimate.hpp"
#include "umbra/modeling/mesh_checks.hpp"
#include "umbra/modeling/scene_export.hpp"
#include "umbra/modeling/terrain.hpp"
#include "umbra/raytrace/scene.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "umbra/scenarios/adapters.hpp"  // the scenario → options conversions (trace_options, ...)
#include "umbra/scenarios/outputs.hpp"
#include "umbra/scenarios/scenario.hpp"

namespace umbra::scenarios {

/// Progress of the stages: `begin(name)` and `end()` around each stage, `note(text)` for a remark between stages
/// (rejected buildings, the mesh check summary). Any may be empty.
struct StageHooks {
    std::function<void(const std::string&)> begin;
    std::function<void()> end;
    std::function<void(const std::string&)> note;
};

/// Everything the scenario's scene is made of. Not movable: `ray_scene` references `joined.mesh`.
struct BuiltScene {
    geo::ElevationGrid grid;
    std::vector<geo::Footprint> footprints;   ///< as read (problems included)
    geo::FootprintReadReport footprint_report;  ///< layers skipped, non-buildings, skipped features, read errors
    Vec3 origin;                              ///< local frame origin in the scene CRS: the grid centre, whole metres
    double convergence_deg = 0;               ///< meridian convergence at the origin (azimuth_grid = true − this)
    modeling::TerrainMesh terrain;
    /// Terrain and buildings joined; `joined.mesh` is the traced mesh: decimated when [scene] decimate, with the
    /// [[objects]] appended (the last `object_triangles` triangles), and without the synthetic ground for
    /// terrain.kind = "none".
    modeling::JoinResult joined;
    /// Triangles of the [[objects]] at the end of joined.mesh. They are free-standing, not joined to the terrain:
    /// the checks and the certificate cover the joined surface without them, except for terrain.kind = "none",
    /// where the objects are the whole scene and are what is certified.
    std::size_t object_triangles = 0;
    modeling::MeshReport report;                ///< of the certified mesh (certificate.mesh)
    /// [scene] decimate: the statistics, and the joined mesh before decimation (joined.mesh is then the decimated one).
    std::optional<modeling::DecimateResult> decimation;
    TriangleMesh undecimated;                   ///< (terrain.kind = "none": with the same [[objects]] appended)
    /// Of the joined surface (the objects alone for terrain.kind = "none"), vs the DEM (none for "none") and vs
    /// `undecimated` when decimated.
    modeling::SceneCertificate certificate;
    /// Built with SceneBuildOptions::defer_certificate: the certificate is still to be made (certify_built_scene).
    bool certificate_pending = false;
    /// Of joined.mesh; materials: 0 terrain, 1 walls, 2 roofs, then one per distinct [[objects]] material.
    std::unique_ptr<raytrace::RayScene> ray_scene;

    BuiltScene() = default;
    BuiltScene(const BuiltScene&) = delete;
    BuiltScene& operator=(const BuiltScene&) = delete;
};

/// What build_scene may leave out.
struct SceneBuildOptions {
    /// false: no certificate (BuiltScene::certificate and ::report stay empty). The traced mesh is the same bytes:
    /// certifying only measures it. A distributed run's worker ranks write no summary, so they skip it
    /// (docs/cluster.md, "Where the time goes").
    bool certify = true;
    /// With `certify`: leave the certificate for certify_built_scene, later (BuiltScene::certificate_pending), so
    /// that it can run on a thread beside other work — a distributed run's rank 0 certifies while it traces
    /// (docs/cluster.md). Certified now anyway when [[objects]] are appended after the certified surface.
    bool defer_certificate = false;
};

/// The certificate of a scene built with SceneBuildOptions::defer_certificate: fills certificate and report (the
/// same as build_scene certifying) and clears certificate_pending, then notes the mesh line; nothing when none is
/// pending. Reads the scene only but those two members, so that it may run beside tracing the same scene.
void certify_built_scene(const Scenario& scenario, BuiltScene& scene, const StageHooks& hooks = {});

/// "mesh: N triangles, … -> OK" of the scene's certificate report.
std::string certificate_line(const BuiltScene& scene);

/// Builds the scene of a scenario. Checks the materials at the source frequency first; throws InputError for bad
/// input (files, a bad building in "fail" mode).
std::unique_ptr<BuiltScene> build_scene(const Scenario& scenario, const StageHooks& hooks = {},
                                        const SceneBuildOptions& build = {});

/// Receivers in the local frame, and where each grid receiver goes in the coverage raster.
struct ReceiverSet {
    std::vector<Vec3> positions;       ///< local frame
    std::vector<std::string> names;    ///< "" for grid receivers
    std::vector<std::int64_t> cell;    ///< coverage cell index, −1 for named points
    geo::RasterGrid coverage;          ///< geometry set here; bands filled after tracing
    std::size_t grid_cells = 0, grid_receivers = 0, in_buildings = 0, over_voids = 0;
    /// receivers.indoor: per receiver, 1 for a grid receiver inside a building footprint below its roof, else 0;
    /// empty when no grid receiver falls in a footprint (or receivers.indoor is off). `indoor_receivers` counts
    /// the ones.
    std::vector<std::uint8_t> indoor;
    std::size_t indoor_receivers = 0;
};

/// Places the scenario's receivers (grid and named points, see scenarios/README.md [receivers]) on the scene.
/// With receivers.indoor, grid receivers inside building footprints are kept at height_m above the ground there.
/// Throws InputError for a named point outside the terrain and when no receiver is placed.
ReceiverSet place_receivers(const Scenario& scenario, const geo::ElevationGrid& grid, const Vec3& origin,
                            const std::vector<modeling::PlacedBuilding>& buildings);

/// True when local (x, y) lies inside the building's outer ring and outside its holes.
bool point_in_building(const modeling::PlacedBuilding& building, double x, double y);

/// Height of the surface a receiver stands on at local (x, y): the roof inside a building, else the terrain;
/// nullopt outside the terrain or over a void.
std::optional<double> surface_height_at(const BuiltScene& scene, double x, double y);

/// The materials of the scene's exports (OBJ, Mitsuba/Sionna): the scenario's material per surface kind, and each
/// triangle's own material as traced (an [[objects]] screen of PEC stays metal), by its ITU-R P.2040 name: a
/// [[materials.custom]] with `base` as the base, a "*_p527" ground as its P.2040 moisture class; a custom material of
/// its own numbers is an InputError (no Sionna RT type). Used by `umbra scene` and Python.
modeling::SceneMaterials export_materials(const Scenario& scenario, const BuiltScene& scene);

/// A WGS84 point in the scene CRS (x, y; PROJ through OGR). Throws InputError when the grid has no CRS or the
/// transformation fails.
Vec2 scene_xy_from_geodetic(const BuiltScene& scene, const geo::GeodeticPoint& p);

}  // namespace umbra::scenarios
