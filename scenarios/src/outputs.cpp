// Output writers: coverage.tif (geo::write_geotiff) and scene.glb (tinygltf). The coverage PNGs are in png.cpp.
#include "umbra/scenarios/outputs.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include <tiny_gltf.h>

#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"

namespace umbra::scenarios {

// ---- coverage.tif ---------------------------------------------------------------------------------------------------

void write_coverage_geotiff(const std::string& path, const geo::RasterGrid& grid, const std::string& crs_wkt) {
    geo::GeoTiffLayout layout;
    layout.float_predictor = true;   // LZW then compresses the floats well
    layout.band_interleaved = true;  // written and usually read one band at a time
    layout.bigtiff_if_safer = true;
    layout.tiled_from_cells = 512;
    geo::write_geotiff(path, grid, crs_wkt, layout);
}

// ---- scene.glb ------------------------------------------------------------------------------------------------------

namespace {

double srgb_to_linear(double c8) {
    const double c = c8 / 255.0;
    return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

struct KindStyle {
    SurfaceKind kind;
    const char* name;
    std::array<double, 3> srgb;  ///< 0..255
};
const KindStyle kStyles[] = {
    {SurfaceKind::terrain, "terrain", {125, 120, 70}},  // green-brown
    {SurfaceKind::wall, "walls", {205, 205, 200}},      // light grey
    {SurfaceKind::roof, "roofs", {140, 40, 35}},        // dark red
};

/// Appends raw bytes to the buffer, 4-byte aligned, and returns the new buffer view index.
int add_view(tinygltf::Model& model, const void* data, std::size_t bytes, int target) {
    auto& buf = model.buffers[0].data;
    while (buf.size() % 4) buf.push_back(0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = buf.size();
    view.byteLength = bytes;
    view.target = target;
    const auto* p = static_cast<const unsigned char*>(data);
    buf.insert(buf.end(), p, p + bytes);
    model.bufferViews.push_back(view);
    return static_cast<int>(model.bufferViews.size() - 1);
}

int add_accessor(tinygltf::Model& model, int view, int component, int type, std::size_t count,
                 std::vector<double> min = {}, std::vector<double> max = {}) {
    tinygltf::Accessor a;
    a.bufferView = view;
    a.byteOffset = 0;
    a.componentType = component;
    a.type = type;
    a.count = count;
    a.minValues = std::move(min);
    a.maxValues = std::move(max);
    model.accessors.push_back(a);
    return static_cast<int>(model.accessors.size() - 1);
}

}  // namespace

void write_scene_glb(const std::string& path, const TriangleMesh& mesh) {
    const std::size_t nv = mesh.vertices.size();
    UMBRA_CHECK(mesh.kind.size() == mesh.triangles.size(), "mesh needs one surface kind per triangle");
    for (const auto& t : mesh.triangles)
        UMBRA_CHECK(t[0] < nv && t[1] < nv && t[2] < nv, "mesh triangle refers to a vertex that does not exist");

    tinygltf::Model model;
    model.asset.version = "2.0";
    model.asset.generator = "umbra";
    model.buffers.resize(1);
    tinygltf::Mesh gmesh;
    gmesh.name = "scene";

    for (const KindStyle& style : kStyles) {
        // Re-index the triangles of this kind so that each primitive carries only its own vertices.
        std::vector<std::uint32_t> remap(nv, UINT32_MAX);
        std::vector<float> positions;
        std::vector<std::uint32_t> indices;
        std::vector<Vec3> normal_sum;
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
            if (mesh.kind[t] != style.kind) continue;
            const auto& tri = mesh.triangles[t];
            const Vec3 n = cross(mesh.vertices[tri[1]] - mesh.vertices[tri[0]],
                                 mesh.vertices[tri[2]] - mesh.vertices[tri[0]]);  // length = 2·area: area-weighted
            for (std::uint32_t v : tri) {
                if (remap[v] == UINT32_MAX) {
                    remap[v] = static_cast<std::uint32_t>(positions.size() / 3);
                    const Vec3& p = mesh.vertices[v];
                    // glTF is y-up: (x, y, z)_gltf = (x, z, −y)_local, a rotation, so winding is kept.
                    positions.insert(positions.end(),
                                     {static_cast<float>(p.x), static_cast<float>(p.z), 0.0f - static_cast<float>(p.y)});
                    normal_sum.push_back({});
                }
                indices.push_back(remap[v]);
                normal_sum[remap[v]] += n;
            }
        }
        if (indices.empty()) continue;
        const std::size_t count = positions.size() / 3;
        std::vector<double> lo(3, std::numeric_limits<double>::infinity()), hi(3, -std::numeric_limits<double>::infinity());
        for (std::size_t i = 0; i < count; ++i)
            for (int c = 0; c < 3; ++c) {
                lo[c] = std::min(lo[c], static_cast<double>(positions[3 * i + c]));
                hi[c] = std::max(hi[c], static_cast<double>(positions[3 * i + c]));
            }

        tinygltf::Primitive prim;
        prim.mode = TINYGLTF_MODE_TRIANGLES;
        const int pos_view = add_view(model, positions.data(), positions.size() * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER);
        prim.attributes["POSITION"] =
            add_accessor(model, pos_view, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, count, lo, hi);
        // Smooth normals only for terrain; walls and roofs are left without, so viewers shade them flat (glTF 2.0
        // §3.7.2.1: without NORMAL, clients compute flat normals), which keeps building edges crisp.
        if (style.kind == SurfaceKind::terrain) {
            std::vector<float> normals;
            normals.reserve(count * 3);
            for (const Vec3& s : normal_sum) {
                const double len = norm(s);
                const Vec3 n = len > 0 ? s / len : Vec3(0, 0, 1);
                normals.insert(normals.end(),
                               {static_cast<float>(n.x), static_cast<float>(n.z), 0.0f - static_cast<float>(n.y)});
            }
            const int nview = add_view(model, normals.data(), normals.size() * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER);
            prim.attributes["NORMAL"] = add_accessor(model, nview, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, count);
        }
        const int idx_view = add_view(model, indices.data(), indices.size() * sizeof(std::uint32_t),
                                      TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
        prim.indices = add_accessor(model, idx_view, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR,
                                    indices.size());

        tinygltf::Material mat;
        mat.name = style.name;
        mat.pbrMetallicRoughness.baseColorFactor = {srgb_to_linear(style.srgb[0]), srgb_to_linear(style.srgb[1]),
                                                    srgb_to_linear(style.srgb[2]), 1.0};
        mat.pbrMetallicRoughness.metallicFactor = 0.0;
        mat.pbrMetallicRoughness.roughnessFactor = 0.9;
        mat.doubleSided = true;  // open meshes (terrain edges, skipped buildings) should not look holed from below
        model.materials.push_back(mat);
        prim.material = static_cast<int>(model.materials.size() - 1);
        gmesh.primitives.push_back(prim);
    }

    tinygltf::Scene scene;
    scene.name = "umbra scene";
    if (!gmesh.primitives.empty()) {
        model.meshes.push_back(gmesh);
        tinygltf::Node node;
        node.name = "scene";
        node.mesh = 0;
        // The scene-CRS coordinates of the local origin, so that the model can be placed back on the map.
        tinygltf::Value::Array origin{tinygltf::Value(mesh.origin.x), tinygltf::Value(mesh.origin.y),
                                      tinygltf::Value(mesh.origin.z)};
        tinygltf::Value::Object extras;
        extras["umbra_origin_scene_crs"] = tinygltf::Value(origin);
        extras["umbra_axes"] = tinygltf::Value(std::string("gltf (x, y, z) = local (east, up, -north)"));
        node.extras = tinygltf::Value(extras);
        model.nodes.push_back(node);
        scene.nodes.push_back(0);
    }
    if (gmesh.primitives.empty()) model.buffers.clear();  // a zero-length buffer would make the file unreadable
    model.scenes.push_back(scene);
    model.defaultScene = 0;

    std::ostringstream out(std::ios::binary);
    tinygltf::TinyGLTF writer;
    if (!writer.WriteGltfSceneToStream(&model, out, false, true))
        throw InputError(path, "tinygltf could not serialise the scene");
    write_text_atomically(path, out.str());
}

}  // namespace umbra::scenarios
