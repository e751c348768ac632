// Scene exporters (see scene_export.hpp). Each file is written whole to a unique temporary file beside it and renamed
// onto it (umbra/base/files.hpp), so readers never see a partial file and concurrent runs do not collide.
#include "umbra/modeling/scene_export.hpp"

#include <algorithm>
#include <cctype>
#include <map>
#include <set>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "internal/json_text.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"

namespace umbra::modeling {
namespace {

template <class T>
void put(std::string& s, T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    s.append(b, sizeof(T));
}

const double kind_rgb[3][3] = {{0.55, 0.45, 0.30}, {0.70, 0.35, 0.25}, {0.50, 0.50, 0.55}};

}  // namespace

void write_scene_ply(const std::string& path, const TriangleMesh& mesh) {
    std::ostringstream h;
    h << "ply\nformat binary_little_endian 1.0\ncomment umbra scene, local frame: x east, y north, z up [m]\n"
      << "comment origin (scene CRS) " << std::setprecision(15) << mesh.origin.x << " " << mesh.origin.y << " "
      << mesh.origin.z << "\ncomment material 0 terrain, 1 wall, 2 roof\n"
      << "element vertex " << mesh.vertices.size() << "\nproperty double x\nproperty double y\nproperty double z\n"
      << "element face " << mesh.triangles.size() << "\nproperty list uchar int vertex_indices\n"
      << "property uchar material\nproperty int building\nend_header\n";
    std::string s = h.str();
    s.reserve(s.size() + mesh.vertices.size() * 24 + mesh.triangles.size() * 18);
    for (const auto& v : mesh.vertices) put(s, v.x), put(s, v.y), put(s, v.z);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        put(s, std::uint8_t(3));
        for (auto v : mesh.triangles[t]) put(s, std::int32_t(v));
        put(s, std::uint8_t(mesh.kind[t]));
        put(s, std::int32_t(mesh.building[t]));
    }
    write_text_atomically(path, s);
}

void write_scene_obj(const std::string& path, const TriangleMesh& mesh, const SceneMaterials& materials) {
    namespace fs = std::filesystem;
    const fs::path p(path);
    const std::string mtl_name = p.stem().string() + ".mtl";
    std::ostringstream mtl;
    for (int k = 0; k < 3; ++k)
        mtl << "newmtl " << materials.by_kind[std::size_t(k)] << "\nKd " << kind_rgb[k][0] << " " << kind_rgb[k][1]
            << " " << kind_rgb[k][2] << "\n\n";
    write_text_atomically((p.parent_path() / mtl_name).string(), mtl.str());
    std::ostringstream o;
    o << "# umbra scene: local frame x east, y north, z up [m], origin (scene CRS) " << std::setprecision(15)
      << mesh.origin.x << " " << mesh.origin.y << " " << mesh.origin.z << "\nmtllib " << mtl_name << "\n";
    o << std::setprecision(10);
    for (const auto& v : mesh.vertices) o << "v " << v.x << " " << v.y << " " << v.z << "\n";
    for (int k = 0; k < 3; ++k) {
        bool any = false;
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
            if (int(mesh.kind[t]) != k) continue;
            if (!any) o << "g " << to_string(SurfaceKind(k)) << "\nusemtl " << materials.by_kind[std::size_t(k)] << "\n";
            any = true;
            const auto& tri = mesh.triangles[t];
            o << "f " << tri[0] + 1 << " " << tri[1] + 1 << " " << tri[2] + 1 << "\n";
        }
    }
    write_text_atomically(path, o.str());
}

const std::vector<std::string>& sionna_itu_types() {
    static const std::vector<std::string> types{"concrete", "brick", "plasterboard", "wood", "glass",
                                                "ceiling_board", "chipboard", "plywood", "marble", "floorboard",
                                                "metal", "very_dry_ground", "medium_dry_ground", "wet_ground"};
    return types;
}

std::string sionna_type_of(const std::string& umbra_material) {
    if (umbra_material == "vacuum") return "";
    if (umbra_material == "perfect_electric_conductor") return "metal";
    if (umbra_material == "glass_thz") return "glass";
    if (umbra_material == "ceiling_board_thz") return "ceiling_board";
    const auto& t = sionna_itu_types();
    UMBRA_CHECK(std::find(t.begin(), t.end(), umbra_material) != t.end(),
                "material '" + umbra_material + "' has no Sionna RT counterpart");
    return umbra_material;
}

namespace {

/// A Mitsuba id / file stem from a footprint id: letters, digits, '-', '_', '.', '+' kept, others '_'.
std::string safe_id(const std::string& s) {
    std::string o;
    for (unsigned char c : s) o += std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '+' ? char(c) : '_';
    return o.empty() ? "_" : o;
}

}  // namespace

MitsubaExport write_mitsuba_scene(const std::string& dir, const TriangleMesh& mesh, const SceneMaterials& materials,
                                  const MitsubaOptions& options, double frequency_hz) {
    namespace fs = std::filesystem;
    UMBRA_CHECK(materials.of_triangle.empty() || materials.of_triangle.size() == mesh.triangles.size(),
                "per-triangle materials must cover every triangle");
    std::error_code ec;
    fs::create_directories(fs::path(dir) / "meshes", ec);
    if (ec) throw InputError(dir, "cannot create the meshes folder (" + ec.message() + ")");
    MitsubaExport result;
    // Shapes in first-seen order of (group, Sionna type): a group is a building (per-building option) or "".
    struct Shape {
        std::string group, type, id;
        std::vector<std::size_t> triangles;
    };
    std::vector<Shape> shapes;
    std::map<std::pair<std::string, std::string>, std::size_t> index;
    std::vector<std::string> types;  // distinct Sionna types, first-seen order
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const std::string type = sionna_type_of(materials.of(mesh, t));
        if (type.empty()) {
            ++result.vacuum_triangles;
            continue;
        }
        const std::int32_t b = t < mesh.building.size() ? mesh.building[t] : -1;
        std::string group;
        if (options.shape_per_building && b >= 0)
            group = std::size_t(b) < options.building_ids.size() ? options.building_ids[std::size_t(b)] : std::to_string(b);
        const auto key = std::make_pair(group, type);
        auto it = index.find(key);
        if (it == index.end()) {
            it = index.emplace(key, shapes.size()).first;
            shapes.push_back({group, type, "", {}});
        }
        shapes[it->second].triangles.push_back(t);
        if (std::find(types.begin(), types.end(), type) == types.end()) types.push_back(type);
    }
    // Ids: "mesh-<type>" for the shared shapes; "building-<id>" for a building of one material, else
    // "building-<id>-<type>"; unique (a repeated id gets "_2", "_3", …).
    std::map<std::string, int> materials_of_group;
    for (const Shape& s : shapes) ++materials_of_group[s.group];
    std::set<std::string> used;
    for (Shape& s : shapes) {
        std::string id = s.group.empty() ? "mesh-" + s.type
                         : materials_of_group[s.group] == 1 ? "building-" + safe_id(s.group)
                                                            : "building-" + safe_id(s.group) + "-" + s.type;
        std::string unique = id;
        for (int n = 2; used.count(unique); ++n) unique = id + "_" + std::to_string(n);
        used.insert(unique);
        s.id = unique;
    }

    std::ostringstream xml;
    xml << "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n"
        << "<!-- umbra scene for Mitsuba 3 / Sionna RT (1.x and 2.x: sionna.rt.load_scene). Local frame: x east,\n"
        << "     y north, z up, metres, origin and CRS in frame.json. Materials: Sionna's ITU radio materials\n"
        << "     (ITU-R P.2040), mapped from umbra's (README, Sionna RT)";
    if (frequency_hz > 0) xml << "; the scenario's frequency: " << std::setprecision(10) << frequency_hz << " Hz";
    xml << ". -->\n<scene version=\"2.1.0\">\n";
    for (const auto& n : types)
        xml << "  <bsdf type=\"itu-radio-material\" id=\"mat-itu_" << n << "\">\n    <string name=\"type\" value=\"" << n
            << "\"/>\n    <float name=\"thickness\" value=\"0.1\"/>\n  </bsdf>\n";
    for (const Shape& shape : shapes) {
        std::vector<std::int64_t> remap(mesh.vertices.size(), -1);
        std::vector<Vec3> verts;
        std::vector<std::array<std::int32_t, 3>> tris;
        for (std::size_t t : shape.triangles) {
            std::array<std::int32_t, 3> f{};
            for (int k = 0; k < 3; ++k) {
                auto& r = remap[mesh.triangles[t][std::size_t(k)]];
                if (r < 0) r = std::int64_t(verts.size()), verts.push_back(mesh.vertices[mesh.triangles[t][std::size_t(k)]]);
                f[std::size_t(k)] = std::int32_t(r);
            }
            tris.push_back(f);
        }
        std::ostringstream h;
        h << "ply\nformat binary_little_endian 1.0\nelement vertex " << verts.size()
          << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << tris.size()
          << "\nproperty list uchar int vertex_indices\nend_header\n";
        std::string s = h.str();
        for (const auto& v : verts) put(s, float(v.x)), put(s, float(v.y)), put(s, float(v.z));
        for (const auto& f : tris) {
            put(s, std::uint8_t(3));
            for (auto v : f) put(s, v);
        }
        const std::string file = "meshes/" + shape.id + ".ply";
        write_text_atomically((fs::path(dir) / file).string(), s);
        result.files.push_back(file);
        xml << "  <shape type=\"ply\" id=\"" << shape.id << "\">\n    <string name=\"filename\" value=\"" << file
            << "\"/>\n    <boolean name=\"face_normals\" value=\"true\"/>\n    <ref id=\"mat-itu_" << shape.type
            << "\" name=\"bsdf\"/>\n  </shape>\n";
    }
    result.shapes = shapes.size();
    xml << "</scene>\n";
    write_text_atomically((fs::path(dir) / "scene.xml").string(), xml.str());
    result.files.insert(result.files.begin(), "scene.xml");
    return result;
}

void write_scene_frame(const std::string& path, const Vec3& origin, const std::string& crs_name,
                       const std::string& crs_wkt, double convergence_deg) {
    const nlohmann::ordered_json frame = {
        {"frame", "local"},
        {"axes", "x = grid east, y = grid north, z = up"},
        {"units", "m"},
        {"origin_in_crs", {origin.x, origin.y, origin.z}},
        {"crs_to_local", "local = crs - origin_in_crs (a translation; heights unchanged)"},
        {"crs_name", crs_name},
        {"crs_wkt", crs_wkt},
        {"meridian_convergence_deg", convergence_deg},
        {"convergence_note", "azimuth_grid = azimuth_true - meridian_convergence_deg"},
    };
    write_text_atomically(path, internal::json_text(frame, 15) + "\n");
}

}  // namespace umbra::modeling
