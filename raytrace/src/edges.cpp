// Wedge extraction and planar-face grouping on the scene mesh.
#include "umbra/raytrace/edges.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <tuple>
#include <utility>

#include "umbra/base/constants.hpp"

namespace umbra::raytrace {
namespace {

Vec3 tri_normal(const TriangleMesh& m, std::uint32_t t) {
    const auto& tr = m.triangles[t];
    const Vec3 n = cross(m.vertices[tr[1]] - m.vertices[tr[0]], m.vertices[tr[2]] - m.vertices[tr[0]]);
    const double l = norm(n);
    return l > 0 ? n / l : Vec3{0, 0, 0};
}

bool same(const Vec3& a, const Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

/// The vertex of triangle t that is at neither end of edge (a, b) (compared by position).
std::uint32_t third_vertex(const TriangleMesh& m, const std::array<std::uint32_t, 3>& t, std::uint32_t a,
                           std::uint32_t b) {
    for (std::uint32_t v : t)
        if (!same(m.vertices[v], m.vertices[a]) && !same(m.vertices[v], m.vertices[b])) return v;
    return t[0];
}

/// Undirected edges and the triangles using each. Vertices at the same position count as one (meshes built quad
/// by quad repeat them); an edge is keyed by the lowest vertex index at each of its positions.
struct EdgeList {
    std::vector<std::pair<std::uint32_t, std::uint32_t>> keys;   // (a, b), a < b, sorted
    std::vector<std::uint32_t> offsets, tris;                     // CSR: triangles of keys[i]
};

EdgeList edge_list(const TriangleMesh& m) {
    const std::size_t V = m.vertices.size();
    std::vector<std::uint32_t> order(V);
    std::iota(order.begin(), order.end(), 0u);
    auto less = [&](std::uint32_t a, std::uint32_t b) {
        const Vec3 &p = m.vertices[a], &q = m.vertices[b];
        if (p.x != q.x) return p.x < q.x;
        if (p.y != q.y) return p.y < q.y;
        if (p.z != q.z) return p.z < q.z;
        return a < b;
    };
    std::sort(order.begin(), order.end(), less);
    std::vector<std::uint32_t> weld(V);
    for (std::size_t i = 0; i < V; ++i)
        weld[order[i]] = i > 0 && same(m.vertices[order[i]], m.vertices[order[i - 1]]) ? weld[order[i - 1]] : order[i];
    std::vector<std::pair<std::uint64_t, std::uint32_t>> e;
    e.reserve(3 * m.triangles.size());
    for (std::uint32_t t = 0; t < m.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) {
            std::uint32_t a = weld[m.triangles[t][k]], b = weld[m.triangles[t][(k + 1) % 3]];
            if (a > b) std::swap(a, b);
            if (a != b) e.push_back({(std::uint64_t(a) << 32) | b, t});
        }
    std::sort(e.begin(), e.end());
    EdgeList out;
    for (std::size_t i = 0; i < e.size(); ++i) {
        if (i == 0 || e[i].first != e[i - 1].first) {
            out.keys.push_back({std::uint32_t(e[i].first >> 32), std::uint32_t(e[i].first & 0xFFFFFFFFu)});
            out.offsets.push_back(std::uint32_t(out.tris.size()));
        }
        out.tris.push_back(e[i].second);
    }
    out.offsets.push_back(std::uint32_t(out.tris.size()));
    return out;
}

}  // namespace

double edge_angle(const Edge& edge, const Vec3& p) {
    const Vec3 d = p - edge.a;
    double phi = std::atan2(dot(d, edge.n0), dot(d, edge.f0));
    if (phi < 0) phi += 2 * pi;
    return phi;
}

std::vector<Edge> extract_edges(const TriangleMesh& m, double min_turn_deg) {
    std::vector<Edge> out;
    const double min_turn = min_turn_deg * pi / 180;
    const EdgeList el = edge_list(m);
    for (std::size_t ei = 0; ei < el.keys.size(); ++ei) {
        const auto& key = el.keys[ei];
        const std::vector<std::uint32_t> tris(el.tris.begin() + el.offsets[ei], el.tris.begin() + el.offsets[ei + 1]);
        if (tris.size() != 2) continue;
        const Vec3 A = m.vertices[key.first], B = m.vertices[key.second];
        const double len = norm(B - A);
        if (len <= 0) continue;
        const Vec3 e_ab = (B - A) / len;
        auto in_face = [&](std::uint32_t t) {
            const Vec3 c = m.vertices[third_vertex(m, m.triangles[t], key.first, key.second)] - A;
            const Vec3 p = c - dot(c, e_ab) * e_ab;
            const double l = norm(p);
            return l > 0 ? p / l : Vec3{0, 0, 0};
        };
        Edge E;
        E.tri0 = tris[0];
        E.trin = tris[1];
        E.f0 = in_face(tris[0]);
        E.n0 = tri_normal(m, tris[0]);
        E.nn = tri_normal(m, tris[1]);
        const Vec3 f1 = in_face(tris[1]);
        if (dot(E.f0, E.f0) == 0 || dot(f1, f1) == 0 || dot(E.n0, E.n0) == 0) continue;
        // Edge direction such that φ turns from face 0 (x̂ = f0) towards its outward normal (ŷ = n0).
        E.e = cross(E.f0, E.n0);
        if (dot(E.e, e_ab) > 0) { E.a = A; E.b = B; } else { E.a = B; E.b = A; }
        E.e = normalized(E.b - E.a);
        E.length = len;
        double psi = std::atan2(dot(f1, E.n0), dot(f1, E.f0));
        if (psi <= 1e-9) psi += 2 * pi;   // f1 = f0: a screen (triangle and its reversed twin), ψ = 2π
        // Face n must face the exterior: its outward normal points back towards φ < nπ.
        const Vec3 rot = std::cos(psi - pi / 2) * E.f0 + std::sin(psi - pi / 2) * E.n0;  // direction φ = ψ − 90°
        if (dot(rot, E.nn) < 0.5) continue;   // inconsistent orientation: not a wedge the UTD can treat
        if (psi < pi + min_turn) continue;  // flat or concave
        E.n = psi / pi;
        out.push_back(E);
    }
    return out;
}

PlanarFaces planar_faces(const TriangleMesh& m) {
    const std::size_t T = m.triangles.size();
    std::vector<std::uint32_t> parent(T);
    std::iota(parent.begin(), parent.end(), 0u);
    auto find = [&](std::uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    std::vector<Vec3> normals(T);
    for (std::uint32_t t = 0; t < T; ++t) normals[t] = tri_normal(m, t);
    const EdgeList el = edge_list(m);
    for (std::size_t ei = 0; ei < el.keys.size(); ++ei) {
        const auto& key = el.keys[ei];
        const std::vector<std::uint32_t> tris(el.tris.begin() + el.offsets[ei], el.tris.begin() + el.offsets[ei + 1]);
        for (std::size_t i = 0; i < tris.size(); ++i)
            for (std::size_t j = i + 1; j < tris.size(); ++j) {
                const std::uint32_t a = tris[i], b = tris[j];
                if (dot(normals[a], normals[b]) < 1 - 1e-12) continue;
                const Vec3 c = m.vertices[third_vertex(m, m.triangles[b], key.first, key.second)];
                if (std::abs(dot(normals[a], c - m.vertices[key.first])) > 1e-6) continue;
                const std::uint32_t ra = find(a), rb = find(b);
                if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
            }
    }
    PlanarFaces pf;
    pf.face_of_triangle.assign(T, 0);
    std::vector<std::int64_t> face_of_root(T, -1);
    for (std::uint32_t t = 0; t < T; ++t) {
        if (dot(normals[t], normals[t]) == 0) {
            pf.face_of_triangle[t] = ~0u;
            continue;
        }
        const std::uint32_t r = find(t);
        if (face_of_root[r] < 0) {
            face_of_root[r] = std::int64_t(pf.faces.size());
            PlanarFace f;
            f.n = normals[r];
            f.d = dot(f.n, m.vertices[m.triangles[r][0]]);
            f.lo = {1e300, 1e300, 1e300};
            f.hi = {-1e300, -1e300, -1e300};
            pf.faces.push_back(f);
        }
        PlanarFace& f = pf.faces[std::size_t(face_of_root[r])];
        f.triangles.push_back(t);
        f.area += m.area(t);
        for (std::uint32_t v : m.triangles[t]) {
            const Vec3& p = m.vertices[v];
            f.lo = {std::min(f.lo.x, p.x), std::min(f.lo.y, p.y), std::min(f.lo.z, p.z)};
            f.hi = {std::max(f.hi.x, p.x), std::max(f.hi.y, p.y), std::max(f.hi.z, p.z)};
        }
        pf.face_of_triangle[t] = std::uint32_t(face_of_root[r]);
    }
    return pf;
}

}  // namespace umbra::raytrace
