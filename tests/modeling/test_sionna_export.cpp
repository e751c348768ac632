// The Mitsuba 3 export checked against Sionna RT's scene loader rules (sionna.rt.load_scene, Sionna 1.x and 2.x):
// every BSDF is an `itu-radio-material` whose `type` is one of Sionna's ITU material names (ITU_MATERIALS_PROPERTIES
// of sionna/rt/radio_materials/itu.py; written out here, not taken from umbra), every shape is a PLY file that exists
// and references a defined BSDF, ids are unique; per-triangle materials are kept and buildings can be named shapes.
#include <catch2/catch.hpp>

// GDAL's XML parser (the test links umbra::modeling, which links GDAL); headers in /usr/include/gdal on Debian.
#if __has_include(<cpl_minixml.h>)
#include <cpl_minixml.h>
#else
#include <gdal/cpl_minixml.h>
#endif

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include "umbra/modeling/scene_export.hpp"

namespace fs = std::filesystem;
using namespace umbra;
using namespace umbra::modeling;

namespace {

// Sionna RT's ITU material types present in both 1.x and 2.x (2.x adds clear_acrylic, vinyl_tile, carpet_tile,
// asphalt_concrete and vacuum, which 1.x lacks), as documented in Sionna's "Radio Materials" table.
const std::set<std::string> kSionnaTypes{"concrete", "brick", "plasterboard", "wood", "glass", "ceiling_board",
                                         "chipboard", "plywood", "marble", "floorboard", "metal",
                                         "very_dry_ground", "medium_dry_ground", "wet_ground"};

/// Terrain (2 triangles), building 0 (walls 2, roof 2), building 1 (walls 2, roof 2), then an object screen of
/// PEC (2), a glass_thz pane (2) and a vacuum patch (2): per-triangle materials.
struct Fixture {
    TriangleMesh mesh;
    SceneMaterials materials;
};
Fixture fixture() {
    Fixture f;
    auto quad = [&](double x0, SurfaceKind kind, int building, std::uint16_t material) {
        const auto base = std::uint32_t(f.mesh.vertices.size());
        f.mesh.vertices.insert(f.mesh.vertices.end(), {{x0, 0, 0}, {x0 + 1, 0, 0}, {x0 + 1, 1, 0}, {x0, 1, 0}});
        f.mesh.triangles.push_back({base, base + 1, base + 2});
        f.mesh.triangles.push_back({base, base + 2, base + 3});
        for (int k = 0; k < 2; ++k) {
            f.mesh.kind.push_back(kind);
            f.mesh.building.push_back(building);
            f.materials.of_triangle.push_back(material);
        }
    };
    f.materials.names = {"medium_dry_ground", "brick", "concrete", "perfect_electric_conductor", "glass_thz", "vacuum"};
    quad(0, SurfaceKind::terrain, -1, 0);
    quad(2, SurfaceKind::wall, 0, 1);
    quad(4, SurfaceKind::roof, 0, 2);
    quad(6, SurfaceKind::wall, 1, 2);  // building 1: walls and roof of concrete, one material
    quad(8, SurfaceKind::roof, 1, 2);
    quad(10, SurfaceKind::wall, -1, 3);
    quad(12, SurfaceKind::wall, -1, 4);
    quad(14, SurfaceKind::wall, -1, 5);
    return f;
}

std::string attr(const CPLXMLNode* n, const char* name) {
    const char* v = CPLGetXMLValue(n, name, nullptr);
    return v ? v : "";
}

/// A child element `<TAG name="NAME" value="…"/>`'s value, or "".
std::string child_value(const CPLXMLNode* n, const char* tag, const char* name) {
    for (const CPLXMLNode* c = n->psChild; c; c = c->psNext)
        if (c->eType == CXT_Element && std::string(c->pszValue) == tag && attr(c, "name") == name) return attr(c, "value");
    return "";
}

/// The loader rules; returns shape id → BSDF type and counts the faces of the PLY files.
std::map<std::string, std::string> check_scene(const fs::path& dir, std::size_t& faces) {
    std::ifstream in(dir / "scene.xml");
    std::stringstream ss;
    ss << in.rdbuf();
    CPLXMLNode* root = CPLParseXMLString(ss.str().c_str());
    REQUIRE(root != nullptr);
    const CPLXMLNode* scene = CPLGetXMLNode(root, "=scene");
    REQUIRE(scene != nullptr);
    std::set<std::string> ids;
    std::map<std::string, std::string> bsdf_type, shapes;
    for (const CPLXMLNode* c = scene->psChild; c; c = c->psNext) {
        if (c->eType != CXT_Element) continue;
        const std::string id = attr(c, "id");
        CHECK(!id.empty());
        CHECK(ids.insert(id).second);  // unique
        if (std::string(c->pszValue) == "bsdf") {
            CHECK(attr(c, "type") == "itu-radio-material");
            const std::string type = child_value(c, "string", "type");
            INFO("bsdf " << id << " type " << type);
            CHECK(kSionnaTypes.count(type) == 1);
            CHECK(!child_value(c, "float", "thickness").empty());
            bsdf_type[id] = type;
        }
    }
    faces = 0;
    for (const CPLXMLNode* c = scene->psChild; c; c = c->psNext) {
        if (c->eType != CXT_Element || std::string(c->pszValue) != "shape") continue;
        const std::string id = attr(c, "id");
        CHECK(attr(c, "type") == "ply");
        const std::string file = child_value(c, "string", "filename");
        REQUIRE(fs::exists(dir / file));
        std::string ref;
        for (const CPLXMLNode* r = c->psChild; r; r = r->psNext)
            if (r->eType == CXT_Element && std::string(r->pszValue) == "ref" && attr(r, "name") == "bsdf") ref = attr(r, "id");
        INFO("shape " << id << " bsdf " << ref);
        REQUIRE(bsdf_type.count(ref) == 1);  // defined before use, in this file
        shapes[id] = bsdf_type[ref];
        std::ifstream ply(dir / file, std::ios::binary);
        std::string line;
        std::getline(ply, line);
        CHECK(line == "ply");
        while (std::getline(ply, line) && line != "end_header")
            if (line.rfind("element face ", 0) == 0) faces += std::stoul(line.substr(13));
    }
    CPLDestroyXMLNode(root);
    return shapes;
}

}  // namespace

TEST_CASE("sionna_type_of: PEC is metal, the THz variants their base names, vacuum left out", "[modeling][export][sionna]") {
    CHECK(sionna_type_of("perfect_electric_conductor") == "metal");
    CHECK(sionna_type_of("glass_thz") == "glass");
    CHECK(sionna_type_of("ceiling_board_thz") == "ceiling_board");
    CHECK(sionna_type_of("vacuum").empty());
    for (const char* same : {"concrete", "brick", "medium_dry_ground", "wet_ground", "metal", "floorboard"})
        CHECK(sionna_type_of(same) == same);
    for (const std::string& t : sionna_itu_types()) CHECK(kSionnaTypes.count(t) == 1);
    CHECK(sionna_itu_types().size() == kSionnaTypes.size());
    CHECK_THROWS(sionna_type_of("unobtainium"));
}

TEST_CASE("Mitsuba export follows Sionna's loader rules and keeps per-triangle materials", "[modeling][export][sionna]") {
    const Fixture f = fixture();
    const fs::path dir = fs::temp_directory_path() / "umbra_test_sionna";
    fs::remove_all(dir);
    const MitsubaExport e = write_mitsuba_scene(dir.string(), f.mesh, f.materials, {}, 1575.42e6);
    CHECK(e.vacuum_triangles == 2);
    std::size_t faces = 0;
    const auto shapes = check_scene(dir, faces);
    CHECK(faces == f.mesh.triangle_count() - 2);
    // One shape per Sionna type: ground, brick, concrete, metal (the PEC screen), glass (glass_thz).
    CHECK(shapes == std::map<std::string, std::string>{{"mesh-medium_dry_ground", "medium_dry_ground"},
                                                       {"mesh-brick", "brick"},
                                                       {"mesh-concrete", "concrete"},
                                                       {"mesh-metal", "metal"},
                                                       {"mesh-glass", "glass"}});
    CHECK(e.files.size() == 1 + shapes.size());
    for (const auto& file : e.files) CHECK(fs::exists(dir / file));
    fs::remove_all(dir);
}

TEST_CASE("Mitsuba export with one shape per building, named by footprint id", "[modeling][export][sionna]") {
    const Fixture f = fixture();
    const fs::path dir = fs::temp_directory_path() / "umbra_test_sionna_buildings";
    fs::remove_all(dir);
    MitsubaOptions o;
    o.shape_per_building = true;
    o.building_ids = {"osm/12", "77+78"};  // a '/' is not kept in an id or a file name
    write_mitsuba_scene(dir.string(), f.mesh, f.materials, o);
    std::size_t faces = 0;
    const auto shapes = check_scene(dir, faces);
    CHECK(faces == f.mesh.triangle_count() - 2);
    // Building 0 has brick walls and a concrete roof: a shape per material; building 1 is all concrete: one shape.
    CHECK(shapes == std::map<std::string, std::string>{{"mesh-medium_dry_ground", "medium_dry_ground"},
                                                       {"building-osm_12-brick", "brick"},
                                                       {"building-osm_12-concrete", "concrete"},
                                                       {"building-77+78", "concrete"},
                                                       {"mesh-metal", "metal"},
                                                       {"mesh-glass", "glass"}});
    fs::remove_all(dir);
}
