// Output writers: coverage.tif (geo::write_geotiff) and scene.glb (tinygltf). The coverage PNGs are in png.cpp.
#include "umbra/scenarios/outputs.hpp"

#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>

#include <tiny_gltf.h>

#include "umbra/base/error.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/base/files.hpp"
#include "umbra/base/version.hpp"

namespace umbra::scenarios {

// ---- coverage.tif ---------------------------------------------------------------------------------------------------

const std::vector<std::string>& strongest_path_type_names() {
    static const std::vector<std::string> names{"LOS", "R", "RR", "R3+", "D", "RD", "DR", "other"};
    return names;
}

const std::vector<std::string>& path_category_names() {
    static const std::vector<std::string> names{"LOS", "reflected only", "diffracted", "no path"};
    return names;
}

void mark_no_path(geo::RasterGrid& grid) {
    const geo::RasterBand* n_paths = grid.find_band("n_paths");
    UMBRA_CHECK(n_paths != nullptr && grid.find_band("los") != nullptr, "coverage grid needs its n_paths and los bands");
    const std::vector<float> paths = n_paths->values, los = grid.band("los").values;
    const geo::RasterBand* nd = grid.find_band("n_diffracted");
    const std::vector<float> diffracted = nd ? nd->values : std::vector<float>(grid.cell_count(), 0.0f);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (geo::RasterBand& b : grid.bands) {
        // Values of a received signal (dB, dBm, ns): nothing where the receiver has no path; the dB bands also where
        // their kind of path is missing (the tracer's no_path_db, or a power that small).
        const bool db = b.unit == "dB" || b.unit == "dBm";
        if (!db && b.unit != "ns") continue;
        for (std::size_t c = 0; c < b.values.size(); ++c)
            if (!(paths[c] > 0) || (db && b.values[c] <= float(no_path_db))) b.values[c] = nan;
    }
    if (geo::RasterBand* s = const_cast<geo::RasterBand*>(grid.find_band("strongest_path_type")))
        s->categories = strongest_path_type_names();
    geo::RasterBand& cat = grid.add_band("path_category", "");
    cat.categories = path_category_names();
    for (std::size_t c = 0; c < cat.values.size(); ++c) {
        if (!std::isfinite(paths[c])) continue;  // no receiver: NoData
        cat.values[c] = float(los[c] > 0            ? PathCategory::los
                              : !(paths[c] > 0)     ? PathCategory::no_path
                              : diffracted[c] > 0   ? PathCategory::diffracted
                                                    : PathCategory::reflected_only);
    }
}

std::vector<std::pair<std::string, std::string>> coverage_metadata(const Scenario& sc) {
    const auto& s = sc.source;
    std::ostringstream source;
    source.precision(10);
    if (s.kind == SourceConfig::Kind::satellite)
        source << "satellite (plane wave), azimuth " << s.azimuth_deg << " deg (true), elevation " << s.elevation_deg
               << " deg";
    else
        source << "transmitter (point source) at (" << s.position.x << ", " << s.position.y << ") scene CRS, "
               << s.height_above_ground_m << " m above the ground";
    const auto num = [](double v) {
        std::ostringstream o;
        o.precision(12);
        o << v;
        return o.str();
    };
    return {{"UMBRA_SCENARIO", sc.name},
            {"UMBRA_VERSION", umbra::version_string},
            {"FREQUENCY_HZ", num(s.frequency_hz)},
            {"SOURCE", source.str()},
            {"POLARIZATION", polarization_name(s.polarization)},
            {"RECEIVER_POLARIZATION", polarization_name(s.receiver_polarization.value_or(s.polarization))},
            {"EIRP_DBM", num(s.eirp_dbm)},
            {"RECEIVER_HEIGHT_M", num(sc.receivers.height_m)},
            {"NO_PATH", "NoData in the dB, dBm and ns bands; band path_category tells no path (3) from no receiver "
                        "(NoData)"}};
}

std::vector<std::string> write_coverage_geotiff(const std::string& path, const geo::RasterGrid& grid,
                                                const std::string& crs_wkt) {
    geo::GeoTiffLayout layout;
    layout.float_predictor = true;   // LZW then compresses the floats well
    layout.band_interleaved = true;  // written and usually read one band at a time
    layout.bigtiff_if_safer = true;
    layout.tiled_from_cells = 512;
    return geo::write_geotiff(path, grid, crs_wkt, layout);
}

std::vector<std::string> write_coverage_maps(const std::string& dir, const Scenario& sc, const geo::RasterGrid& grid,
                                             const std::string& crs_wkt, const std::string& title, bool geotiff) {
    namespace fs = std::filesystem;
    const fs::path out(dir);
    std::vector<std::string> files;
    if (geotiff) files = write_coverage_geotiff((out / "coverage.tif").string(), grid, crs_wkt);
    const auto [lo, hi] = coverage_png_range(grid, sc.output);
    write_coverage_png((out / "coverage.png").string(), grid, title, lo, hi);
    files.push_back((out / "coverage.png").string());
    write_coverage_qml((out / "coverage.qml").string(), lo, hi);
    files.push_back((out / "coverage.qml").string());
    const std::string name = sc.name.empty() ? std::string("umbra") : sc.name;
    write_category_png((out / "coverage_category.png").string(), grid, grid.band("path_category").values,
                       path_category_names(), path_category_colours(),
                       name + " — what reaches each receiver: line of sight, reflections only, a diffracted path, "
                              "nothing");
    files.push_back((out / "coverage_category.png").string());
    if (sc.output.kmz && !crs_wkt.empty()) {
        write_coverage_kmz((out / "coverage.kmz").string(), grid, crs_wkt, lo, hi, name + " path gain");
        files.push_back((out / "coverage.kmz").string());
    }
    return files;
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
