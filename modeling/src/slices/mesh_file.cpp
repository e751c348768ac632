// Mesh files of the reconstruction: binary little-endian PLY or OBJ, written atomically.
#include <cstdint>
#include <filesystem>
#include <sstream>

#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"
#include "umbra/modeling/slices.hpp"

namespace umbra::modeling {

void write_mesh_file(const std::string& path, const TriangleMesh& mesh) {
    const std::string ext = std::filesystem::path(path).extension().string();
    std::string data;
    if (ext == ".ply") {
        std::ostringstream h;
        h << "ply\nformat binary_little_endian 1.0\ncomment umbra reconstruct\nelement vertex " << mesh.vertices.size()
          << "\nproperty double x\nproperty double y\nproperty double z\nelement face " << mesh.triangles.size()
          << "\nproperty list uchar int vertex_indices\nend_header\n";
        data = h.str();
        auto put = [&](const void* p, std::size_t n) { data.append(static_cast<const char*>(p), n); };
        for (const auto& v : mesh.vertices) {
            const double xyz[3] = {v.x + mesh.origin.x, v.y + mesh.origin.y, v.z + mesh.origin.z};
            put(xyz, sizeof xyz);
        }
        for (const auto& t : mesh.triangles) {
            const unsigned char n = 3;
            const std::int32_t idx[3] = {static_cast<std::int32_t>(t[0]), static_cast<std::int32_t>(t[1]),
                                         static_cast<std::int32_t>(t[2])};
            put(&n, 1);
            put(idx, sizeof idx);
        }
    } else if (ext == ".obj") {
        std::ostringstream o;
        o.precision(12);
        o << "# umbra reconstruct: " << mesh.vertices.size() << " vertices, " << mesh.triangles.size()
          << " triangles\n";
        for (const auto& v : mesh.vertices)
            o << "v " << v.x + mesh.origin.x << " " << v.y + mesh.origin.y << " " << v.z + mesh.origin.z << "\n";
        for (const auto& t : mesh.triangles) o << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
        data = o.str();
    } else {
        throw InputError(path, "mesh file extension '" + ext + "' is not supported; expected .ply or .obj");
    }
    write_text_atomically(path, data);
}

}  // namespace umbra::modeling
