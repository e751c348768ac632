// Output writers: atomic files, coverage.tif (GDAL GTiff) and scene.glb (tinygltf). coverage.png is in png.cpp.
#include "umbra/scenarios/outputs.hpp"

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <mutex>
#include <sstream>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <tiny_gltf.h>

#include "internal/files.hpp"
#include "internal/gdal_util.hpp"
#include "umbra/base/error.hpp"

namespace umbra::scenarios {

// ---- atomic files ---------------------------------------------------------------------------------------------------

namespace internal {

namespace {
std::string folder_of(const std::string& path) {
    const std::string f = std::filesystem::path(path).parent_path().string();
    return f.empty() ? "." : f;
}
}  // namespace

std::string make_temp_beside(const std::string& path) {
    if (path.empty()) throw InputError("", "cannot write a file with an empty name");
    std::string pattern = path + ".tmp-XXXXXX";
    const int fd = ::mkstemp(pattern.data());
    if (fd < 0)
        throw InputError(path, std::string("cannot create a temporary file in folder '") + folder_of(path) +
                                   "': " + std::strerror(errno));
    // mkstemp creates 0600; outputs are ordinary files others may read.
    ::fchmod(fd, 0644);
    ::close(fd);
    return pattern;
}

void commit_temp(const std::string& temp, const std::string& path) {
    if (std::rename(temp.c_str(), path.c_str()) != 0) {
        const int e = errno;
        discard_temp(temp);
        throw InputError(path, std::string("cannot rename the temporary file onto it: ") + std::strerror(e));
    }
}

void discard_temp(const std::string& temp) noexcept {
    std::remove(temp.c_str());
    std::remove((temp + ".aux.xml").c_str());
}

void ensure_gdal_registered() {
    static std::once_flag once;
    std::call_once(once, [] { GDALAllRegister(); });
}

GdalErrorScope::GdalErrorScope() {
    CPLPushErrorHandler(CPLQuietErrorHandler);
    CPLErrorReset();
}
GdalErrorScope::~GdalErrorScope() { CPLPopErrorHandler(); }
std::string GdalErrorScope::last_message() const {
    const char* m = CPLGetLastErrorMsg();
    return m && *m ? m : "unknown GDAL error";
}
bool GdalErrorScope::failed() const { return CPLGetLastErrorType() >= CE_Failure; }

}  // namespace internal

void write_file_atomically(const std::string& path, const std::string& contents) {
    const std::string temp = internal::make_temp_beside(path);
    internal::TempGuard guard(temp);
    const int fd = ::open(temp.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC);
    if (fd < 0) throw InputError(path, std::string("cannot open the temporary file '") + temp + "': " + std::strerror(errno));
    const char* p = contents.data();
    std::size_t left = contents.size();
    while (left > 0) {
        const ssize_t n = ::write(fd, p, left);
        if (n < 0) {
            if (errno == EINTR) continue;
            const int e = errno;
            ::close(fd);
            throw InputError(path, std::string("cannot write the temporary file '") + temp + "': " + std::strerror(e));
        }
        p += n;
        left -= static_cast<std::size_t>(n);
    }
    // fsync before rename: otherwise a crash can leave a complete-looking name over empty contents.
    if (::fsync(fd) != 0 || ::close(fd) != 0)
        throw InputError(path, std::string("cannot flush the temporary file '") + temp + "': " + std::strerror(errno));
    internal::commit_temp(temp, path);
    guard.release();
}

// ---- coverage.tif ---------------------------------------------------------------------------------------------------

namespace {

constexpr float kNoData = -9999.0f;

void check_grid(const CoverageGrid& g) {
    const std::size_t n = static_cast<std::size_t>(g.cols) * static_cast<std::size_t>(g.rows);
    UMBRA_CHECK(g.cols > 0 && g.rows > 0, "coverage grid is empty");
    UMBRA_CHECK(g.spacing_m > 0 && std::isfinite(g.spacing_m), "coverage grid spacing must be positive");
    UMBRA_CHECK(g.path_gain_db.size() == n && g.los.size() == n && g.n_paths.size() == n && g.power_dbm.size() == n,
                "coverage grid bands must hold cols*rows values");
}

}  // namespace

void write_coverage_geotiff(const std::string& path, const CoverageGrid& grid, const std::string& crs_wkt) {
    check_grid(grid);
    internal::ensure_gdal_registered();
    internal::GdalErrorScope errors;

    OGRSpatialReference srs;
    if (!crs_wkt.empty()) {
        if (srs.importFromWkt(crs_wkt.c_str()) != OGRERR_NONE)
            throw InputError(path, "the scene CRS is not valid WKT: '" + crs_wkt.substr(0, 80) + "'");
        srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    }

    GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
    if (!driver) throw InputError(path, "GDAL has no GTiff driver");

    const std::string temp = internal::make_temp_beside(path);
    internal::TempGuard guard(temp);
    char** options = nullptr;
    options = CSLSetNameValue(options, "COMPRESS", "LZW");
    options = CSLSetNameValue(options, "PREDICTOR", "3");  // floating-point predictor: LZW then compresses floats well
    options = CSLSetNameValue(options, "BIGTIFF", "IF_SAFER");
    options = CSLSetNameValue(options, "INTERLEAVE", "BAND");  // written and usually read one band at a time
    if (grid.cols >= 512 && grid.rows >= 512) options = CSLSetNameValue(options, "TILED", "YES");
    const int band_count = 4 + int(grid.extra.size());
    GDALDataset* ds = driver->Create(temp.c_str(), grid.cols, grid.rows, band_count, GDT_Float32, options);
    CSLDestroy(options);
    if (!ds) throw InputError(path, "cannot create the GeoTIFF: " + errors.last_message());

    // Geotransform of the cell corners: cell (col,row) is centred at origin + (col + 0.5, −(row + 0.5))·spacing.
    double gt[6] = {grid.origin_x, grid.spacing_m, 0.0, grid.origin_y, 0.0, -grid.spacing_m};
    ds->SetGeoTransform(gt);
    if (!crs_wkt.empty()) ds->SetSpatialRef(&srs);
    ds->SetMetadataItem("AREA_OR_POINT", "Area");

    struct BandSpec {
        const std::vector<float>* values;
        const char* description;
        const char* unit;
    };
    std::vector<BandSpec> bands = {{&grid.path_gain_db, "path_gain_db", "dB"},
                                   {&grid.los, "los", ""},
                                   {&grid.n_paths, "n_paths", ""},
                                   {&grid.power_dbm, "power_dbm", "dBm"}};
    for (const auto& b : grid.extra) bands.push_back({&b.values, b.name.c_str(), b.unit.c_str()});
    std::vector<float> buffer;
    bool ok = true;
    for (int b = 0; b < band_count && ok; ++b) {
        GDALRasterBand* band = ds->GetRasterBand(b + 1);
        band->SetDescription(bands[b].description);
        if (*bands[b].unit) band->SetUnitType(bands[b].unit);
        band->SetNoDataValue(kNoData);
        buffer = *bands[b].values;
        for (float& v : buffer)
            if (!std::isfinite(v)) v = kNoData;
        ok = band->RasterIO(GF_Write, 0, 0, grid.cols, grid.rows, buffer.data(), grid.cols, grid.rows, GDT_Float32,
                            0, 0) == CE_None;
    }
    GDALClose(ds);
    if (!ok || errors.failed()) throw InputError(path, "cannot write the GeoTIFF: " + errors.last_message());
    internal::commit_temp(temp, path);
    guard.release();
    std::remove((temp + ".aux.xml").c_str());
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
    write_file_atomically(path, out.str());
}

}  // namespace umbra::scenarios
