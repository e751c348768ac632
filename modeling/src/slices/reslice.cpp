// Re-slicing: the section of a triangle mesh by a plane z = const, as oriented rings (used to check a
// reconstruction against its input contours).
#include <algorithm>
#include <cstdint>
#include <unordered_map>

#include "umbra/modeling/slices.hpp"

namespace umbra::modeling {

Rings slice_mesh(const TriangleMesh& mesh, double z) {
    // A vertex exactly on the plane counts as above (a symbolic perturbation of the plane downwards).
    auto above = [&](std::uint32_t v) { return mesh.vertices[v].z >= z; };
    auto key = [](std::uint32_t a, std::uint32_t b) {
        return (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
    };
    std::unordered_map<std::uint64_t, std::uint64_t> next;  // segment start edge -> end edge
    std::unordered_map<std::uint64_t, Vec2> point;
    auto cut = [&](std::uint32_t a, std::uint32_t b) {
        const auto k = key(a, b);
        if (!point.count(k)) {
            const Vec3& p = mesh.vertices[a];
            const Vec3& q = mesh.vertices[b];
            const double t = (z - p.z) / (q.z - p.z);
            point[k] = {p.x + t * (q.x - p.x), p.y + t * (q.y - p.y)};
        }
        return k;
    };
    for (const auto& t : mesh.triangles) {
        for (int i = 0; i < 3; ++i) {
            const std::uint32_t a = t[i], b = t[(i + 1) % 3], c = t[(i + 2) % 3];
            // The edge a->b goes above->below and b->c goes below->above (or c->a ...): find the pattern once.
            if (above(a) && !above(b)) {
                // the next crossing along the triangle after a->b
                const std::uint64_t start = cut(a, b);
                const std::uint64_t end = above(c) ? cut(b, c) : cut(c, a);
                next[start] = end;
            }
        }
    }
    Rings rings;
    std::unordered_map<std::uint64_t, char> used;
    for (const auto& [s, e] : next) {
        if (used.count(s)) continue;
        std::vector<Vec2> ring;
        std::uint64_t k = s;
        while (!used.count(k)) {
            used[k] = 1;
            ring.push_back(point[k]);
            const auto it = next.find(k);
            if (it == next.end()) break;
            k = it->second;
        }
        if (ring.size() >= 3) rings.push_back(std::move(ring));
    }
    return rings;
}

}  // namespace umbra::modeling
