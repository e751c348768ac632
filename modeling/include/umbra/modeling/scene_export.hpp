// Scene exporters: PLY, OBJ + MTL, and a Mitsuba 3 scene (one PLY per material) that Sionna RT loads.
// Coordinates are the scene's local frame (metres; x grid east, y grid north, z up, relative to mesh.origin in the
// scene CRS); the frame is written beside the meshes by write_scene_frame.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "umbra/base/mesh.hpp"

namespace umbra::modeling {

/// Radio material name per surface kind (ITU-R P.2040 names as in umbra's materials: "medium_dry_ground", …), or
/// per triangle.
struct SceneMaterials {
    std::array<std::string, 3> by_kind{"medium_dry_ground", "brick", "concrete"};  ///< terrain, wall, roof
    /// Optional per-triangle materials (the ray scene's: [[objects]] keep their own): `of_triangle[t]` indexes
    /// `names`. Empty: every triangle takes its kind's material.
    std::vector<std::string> names = {};
    std::vector<std::uint16_t> of_triangle = {};
    /// The material of triangle t.
    const std::string& of(const TriangleMesh& mesh, std::size_t t) const {
        return of_triangle.empty() ? by_kind[std::size_t(mesh.kind[t])] : names[of_triangle[t]];
    }
};

/// Sionna RT's ITU radio-material types that both Sionna 1.x and 2.x accept in an `itu-radio-material` BSDF's
/// `type` (the ITU-R P.2040 Table 3 names of sionna.rt's ITU_MATERIALS_PROPERTIES, less `vacuum`, which 1.x lacks).
const std::vector<std::string>& sionna_itu_types();
/// The Sionna type of an umbra material (README "Sionna RT"): the same name where Sionna has it;
/// perfect_electric_conductor → metal (σ = 10⁷ S/m); glass_thz → glass and ceiling_board_thz → ceiling_board
/// (Sionna picks the 220–450 GHz coefficients of its base names from the scene frequency); vacuum → "" (a surface
/// of vacuum reflects nothing: it is left out of the export). InternalError for a name neither knows.
std::string sionna_type_of(const std::string& umbra_material);

/// How write_mitsuba_scene groups the triangles into shapes.
struct MitsubaOptions {
    /// One shape per building (its walls and roof; per material when they differ), named by its footprint id
    /// ("building-<id>", "building-<id>-<type>"); the terrain and the other triangles one shape per material.
    bool shape_per_building = false;
    std::vector<std::string> building_ids = {};  ///< footprint id per mesh.building index (PlacedBuilding::id)
};

/// What write_mitsuba_scene wrote.
struct MitsubaExport {
    std::vector<std::string> files;          ///< relative to DIR: "scene.xml", "meshes/….ply"
    std::size_t shapes = 0;
    std::size_t vacuum_triangles = 0;        ///< left out (material vacuum)
};

/// Binary little-endian PLY: double vertices, faces with `uchar material` (0 terrain, 1 wall, 2 roof) and
/// `int building` (−1 terrain). Throws InputError naming the file when it cannot be written.
void write_scene_ply(const std::string& path, const TriangleMesh& mesh);

/// Wavefront OBJ with one `usemtl` group per material and `PATH.mtl` beside it (diffuse colours per kind).
void write_scene_obj(const std::string& path, const TriangleMesh& mesh, const SceneMaterials& materials);

/// Mitsuba 3 scene `DIR/scene.xml` plus `DIR/meshes/<shape>.ply` (float vertices, one file per shape), with
/// Sionna RT's `itu-radio-material` BSDFs (id `mat-itu_<type>`, string `type` from sionna_type_of, thickness 0.1 m)
/// that `sionna.rt.load_scene("DIR/scene.xml")` loads unchanged. Shapes: one per material (id `mesh-<type>`), or
/// per building with options.shape_per_building. `frequency_hz` is noted in the file (Sionna takes the scene's).
MitsubaExport write_mitsuba_scene(const std::string& dir, const TriangleMesh& mesh, const SceneMaterials& materials,
                                  const MitsubaOptions& options = {}, double frequency_hz = 0);

/// `PATH` (JSON): the local frame's origin in the scene CRS, the CRS (name and WKT), axes and units, and the
/// meridian convergence at the origin.
void write_scene_frame(const std::string& path, const Vec3& origin, const std::string& crs_name,
                       const std::string& crs_wkt, double convergence_deg);

}  // namespace umbra::modeling
