#include "umbra/base/mesh.hpp"

namespace umbra {

const char* to_string(SurfaceKind kind) {
    switch (kind) {
        case SurfaceKind::terrain: return "terrain";
        case SurfaceKind::wall: return "wall";
        case SurfaceKind::roof: return "roof";
    }
    return "unknown";
}

Vec3 TriangleMesh::normal(std::size_t t) const {
    const auto& tri = triangles[t];
    const Vec3 n = cross(vertices[tri[1]] - vertices[tri[0]], vertices[tri[2]] - vertices[tri[0]]);
    const double len = norm(n);
    return len > 0 ? n / len : Vec3{0, 0, 0};
}

double TriangleMesh::area(std::size_t t) const {
    const auto& tri = triangles[t];
    return 0.5 * norm(cross(vertices[tri[1]] - vertices[tri[0]], vertices[tri[2]] - vertices[tri[0]]));
}

}  // namespace umbra
