// Scene exporters: PLY, OBJ + MTL, and a Mitsuba 3 scene (one PLY per material) that Sionna RT loads.
// Coordinates are the scene's local frame (metres; x grid east, y grid north, z up, relative to mesh.origin in the
// scene CRS); the frame is written beside the meshes by write_scene_frame.
#pragma once
#include <array>
#include <string>

#include "umbra/base/mesh.hpp"

namespace umbra::modeling {

/// Radio material name per surface kind (ITU-R P.2040 names as in umbra's materials: "medium_dry_ground", …).
struct SceneMaterials {
    std::array<std::string, 3> by_kind{"medium_dry_ground", "brick", "concrete"};  ///< terrain, wall, roof
};

/// Binary little-endian PLY: double vertices, faces with `uchar material` (0 terrain, 1 wall, 2 roof) and
/// `int building` (−1 terrain). Throws InputError naming the file when it cannot be written.
void write_scene_ply(const std::string& path, const TriangleMesh& mesh);

/// Wavefront OBJ with one `usemtl` group per material and `PATH.mtl` beside it (diffuse colours per kind).
void write_scene_obj(const std::string& path, const TriangleMesh& mesh, const SceneMaterials& materials);

/// Mitsuba 3 scene `DIR/scene.xml` plus `DIR/meshes/<material>.ply` (float vertices, one file per material), with
/// Sionna RT's `itu-radio-material` BSDFs (ids `mat-itu_<name>`): `sionna.rt.load_scene("DIR/scene.xml")`.
/// Returns the number of PLY files written.
int write_mitsuba_scene(const std::string& dir, const TriangleMesh& mesh, const SceneMaterials& materials);

/// `PATH` (JSON): the local frame's origin in the scene CRS, the CRS (name and WKT), axes and units, and the
/// meridian convergence at the origin.
void write_scene_frame(const std::string& path, const Vec3& origin, const std::string& crs_name,
                       const std::string& crs_wkt, double convergence_deg);

}  // namespace umbra::modeling
