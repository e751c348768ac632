// Mesh invariants, computed from the triangles alone: edge multiplicity, orientation, fans, boundary loops and
// T-junctions (uniform grid). Sized for scenes of a few million triangles: sorting and flat arrays, no node maps.
#include "umbra/base/constants.hpp"
#include "umbra/modeling/mesh_checks.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>

#include "umbra/base/union_find.hpp"

namespace umbra::modeling {
namespace {

constexpr std::size_t max_problems = 20;

struct HalfEdge {
    std::uint64_t key;     // (min vertex << 32) | max vertex
    std::uint32_t corner;  // 3·triangle + local index of the edge's start vertex
    bool forward;          // traversed from min to max
    bool operator<(const HalfEdge& o) const { return key < o.key || (key == o.key && corner < o.corner); }
};

std::string at(const Vec3& p) {
    std::ostringstream os;
    os.precision(10);
    os << "(" << p.x << ", " << p.y << ", " << p.z << ")";
    return os.str();
}

void note(MeshReport& r, const std::string& s) {
    if (r.problems.size() < max_problems) r.problems.push_back(s);
}

}  // namespace

MeshReport check_mesh(const TriangleMesh& mesh, double t_junction_tolerance_m) {
    MeshReport r;
    const std::size_t nv = mesh.vertices.size(), nt = mesh.triangles.size();
    r.triangles = nt;
    const auto& V = mesh.vertices;

    // 1. Referenced vertices, degenerate triangles, min angle.
    std::vector<std::uint8_t> used(nv, 0);
    double min_sin = 1.0;
    bool any_angle = false;
    for (std::size_t t = 0; t < nt; ++t) {
        const auto& tri = mesh.triangles[t];
        bool bad_index = false;
        for (auto v : tri) {
            if (v >= nv) bad_index = true;
            else used[v] = 1;
        }
        if (bad_index) {
            ++r.degenerate_triangles;
            note(r, "triangle " + std::to_string(t) + " has a vertex index out of range");
            continue;
        }
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) {
            ++r.degenerate_triangles;
            note(r, "triangle " + std::to_string(t) + " repeats a vertex at " + at(V[tri[0]]));
            continue;
        }
        const Vec3 e[3] = {V[tri[1]] - V[tri[0]], V[tri[2]] - V[tri[1]], V[tri[0]] - V[tri[2]]};
        const double l[3] = {norm(e[0]), norm(e[1]), norm(e[2])};
        const double twice_area = norm(cross(e[0], e[2]));
        const double longest = std::max({l[0], l[1], l[2]});
        if (!(twice_area > 1e-10 * longest * longest) || !(longest > 0)) {
            ++r.degenerate_triangles;
            note(r, "degenerate (zero-area) triangle " + std::to_string(t) + " at " + at(V[tri[0]]));
            continue;
        }
        // The smallest angle is opposite the shortest edge; sin = 2A / (product of the two other edges).
        const int s = l[0] <= l[1] && l[0] <= l[2] ? 0 : (l[1] <= l[2] ? 1 : 2);
        const double sin_min = twice_area / (l[(s + 1) % 3] * l[(s + 2) % 3]);
        min_sin = std::min(min_sin, sin_min);
        any_angle = true;
    }
    r.min_angle_deg = any_angle ? std::asin(std::min(1.0, min_sin)) * 180.0 / umbra::pi : 0.0;
    for (std::size_t v = 0; v < nv; ++v) {
        if (used[v]) ++r.vertices;
        else ++r.unreferenced_vertices;
    }

    // 2. Edges: half-edges ordered by undirected key (then corner). A counting sort on the smaller vertex, then a
    //    sort within each vertex's few half-edges: O(n), the order a global sort would give.
    std::vector<HalfEdge> he;
    {
        std::vector<std::uint32_t> first(nv + 1, 0);
        auto each_half_edge = [&](auto&& f) {
            for (std::size_t t = 0; t < nt; ++t) {
                const auto& tri = mesh.triangles[t];
                if (tri[0] >= nv || tri[1] >= nv || tri[2] >= nv) continue;
                for (int k = 0; k < 3; ++k) {
                    const std::uint32_t a = tri[k], b = tri[(k + 1) % 3];
                    if (a != b) f(a, b, std::uint32_t(3 * t + k));
                }
            }
        };
        each_half_edge([&](std::uint32_t a, std::uint32_t b, std::uint32_t) { ++first[std::min(a, b) + 1]; });
        for (std::size_t v = 0; v < nv; ++v) first[v + 1] += first[v];
        he.resize(first[nv]);
        std::vector<std::uint32_t> fill(first.begin(), first.end() - 1);
        each_half_edge([&](std::uint32_t a, std::uint32_t b, std::uint32_t corner) {
            const std::uint32_t lo = std::min(a, b), hi = std::max(a, b);
            he[fill[lo]++] = HalfEdge{(std::uint64_t(lo) << 32) | hi, corner, a < b};
        });
        for (std::size_t v = 0; v < nv; ++v)
            if (first[v + 1] - first[v] > 1) std::sort(he.begin() + first[v], he.begin() + first[v + 1]);
    }

    auto corner_of = [&](std::uint32_t t, std::uint32_t v) -> std::uint32_t {
        const auto& tri = mesh.triangles[t];
        return 3 * t + (tri[0] == v ? 0 : (tri[1] == v ? 1 : 2));
    };
    UnionFind corners(3 * nt);
    UnionFind boundary_uf(nv);
    std::vector<std::uint8_t> on_boundary(nv, 0);
    std::vector<std::array<std::uint32_t, 2>> unique_edges;
    unique_edges.reserve(he.size() / 2 + 16);
    for (std::size_t i = 0; i < he.size();) {
        std::size_t j = i;
        while (j < he.size() && he[j].key == he[i].key) ++j;
        const std::uint32_t lo = std::uint32_t(he[i].key >> 32), hi = std::uint32_t(he[i].key & 0xffffffffu);
        unique_edges.push_back({lo, hi});
        const std::size_t count = j - i;
        if (count == 1) {
            ++r.boundary_edges;
            boundary_uf.unite(lo, hi);
            on_boundary[lo] = on_boundary[hi] = 1;
        } else if (count == 2) {
            if (he[i].forward == he[i + 1].forward) {
                ++r.inconsistent_edges;
                note(r, "inconsistently oriented edge " + at(V[lo]) + " - " + at(V[hi]));
            }
            const std::uint32_t t1 = he[i].corner / 3, t2 = he[i + 1].corner / 3;
            corners.unite(corner_of(t1, lo), corner_of(t2, lo));
            corners.unite(corner_of(t1, hi), corner_of(t2, hi));
        } else {
            ++r.non_manifold_edges;
            note(r, "non-manifold edge (" + std::to_string(count) + " triangles) " + at(V[lo]) + " - " + at(V[hi]));
        }
        i = j;
    }
    r.edges = unique_edges.size();
    r.euler_characteristic = long(r.vertices) - long(r.edges) + long(r.triangles);

    // 3. Boundary loops: connected components of the boundary-edge graph.
    for (std::size_t v = 0; v < nv; ++v)
        if (on_boundary[v] && boundary_uf.find(v) == v) ++r.boundary_loops;

    // 4. Vertex fans: the corners of a vertex joined across its interior edges must form one component.
    {
        std::vector<std::uint32_t> first_root(nv, ~0u);
        std::vector<std::uint8_t> flagged(nv, 0);
        for (std::size_t t = 0; t < nt; ++t) {
            const auto& tri = mesh.triangles[t];
            for (int k = 0; k < 3; ++k) {
                const std::uint32_t v = tri[k];
                if (v >= nv) continue;
                const std::uint32_t root = std::uint32_t(corners.find(3 * t + k));
                if (first_root[v] == ~0u) first_root[v] = root;
                else if (first_root[v] != root && !flagged[v]) {
                    flagged[v] = 1;
                    ++r.non_manifold_vertices;
                    note(r, "non-manifold vertex " + at(V[v]) + " (its triangles form more than one fan)");
                }
            }
        }
    }

    // 5. T-junctions: a vertex strictly inside an edge it does not end. A dense grid of the used vertices in xy (CSR)
    //    with a cell about the mean edge length, so an edge visits a handful of cells (z is filtered per vertex: a
    //    wall's vertices share their cells). Within an edge the junctions are reported in (x, y, z) cell order, then
    //    by vertex.
    if (!unique_edges.empty() && r.vertices > 0) {
        double total_len = 0;
        for (const auto& e : unique_edges) total_len += norm(V[e[1]] - V[e[0]]);
        const double tol = t_junction_tolerance_m;
        const double cell = std::max(total_len / double(unique_edges.size()), 100 * tol);
        Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
        for (std::size_t v = 0; v < nv; ++v)
            if (used[v]) {
                lo = Vec3{std::min(lo.x, V[v].x), std::min(lo.y, V[v].y), std::min(lo.z, V[v].z)};
                hi = Vec3{std::max(hi.x, V[v].x), std::max(hi.y, V[v].y), std::max(hi.z, V[v].z)};
            }
        const double inv = 1.0 / cell;
        auto coord = [&](double x, double l) -> std::int64_t {  // the order key of a junction
            return std::clamp<std::int64_t>(std::int64_t(std::floor((x - l) * inv)) + 1, 0, (1 << 21) - 1);
        };
        double cell2 = cell;
        int gx = 1, gy = 1;
        for (;;) {
            gx = int(std::min(1e9, (hi.x - lo.x) / cell2)) + 1, gy = int(std::min(1e9, (hi.y - lo.y) / cell2)) + 1;
            if (double(gx) * gy <= 16e6) break;
            cell2 *= 1.5;
        }
        const double inv2 = 1.0 / cell2;
        auto gcx = [&](double x) { return std::clamp(int(std::floor((x - lo.x) * inv2)), 0, gx - 1); };
        auto gcy = [&](double y) { return std::clamp(int(std::floor((y - lo.y) * inv2)), 0, gy - 1); };
        std::vector<std::uint32_t> cstart(std::size_t(gx) * gy + 1, 0);
        for (std::size_t v = 0; v < nv; ++v)
            if (used[v]) ++cstart[std::size_t(gcy(V[v].y)) * gx + gcx(V[v].x) + 1];
        for (std::size_t c = 1; c < cstart.size(); ++c) cstart[c] += cstart[c - 1];
        std::vector<std::uint32_t> ids(cstart.back()), cfill(cstart.begin(), cstart.end() - 1);
        for (std::size_t v = 0; v < nv; ++v)
            if (used[v]) ids[cfill[std::size_t(gcy(V[v].y)) * gx + gcx(V[v].x)]++] = std::uint32_t(v);
        std::vector<std::pair<std::array<std::int64_t, 3>, std::uint32_t>> hits;
        for (const auto& e : unique_edges) {
            const Vec3 A = V[e[0]], B = V[e[1]];
            const Vec3 d = B - A;
            const double len2 = dot(d, d);
            if (!(len2 > 0)) continue;
            const double len = std::sqrt(len2);
            const double z0 = std::min(A.z, B.z) - tol, z1 = std::max(A.z, B.z) + tol;
            hits.clear();
            for (int j = gcy(std::min(A.y, B.y) - tol); j <= gcy(std::max(A.y, B.y) + tol); ++j)
                for (int i = gcx(std::min(A.x, B.x) - tol); i <= gcx(std::max(A.x, B.x) + tol); ++i) {
                    const std::size_t c = std::size_t(j) * gx + i;
                    for (std::uint32_t k = cstart[c]; k < cstart[c + 1]; ++k) {
                        const std::uint32_t v = ids[k];
                        if (V[v].z < z0 || V[v].z > z1 || v == e[0] || v == e[1]) continue;
                        const Vec3 ap = V[v] - A;
                        const double s = dot(ap, d) / len2;
                        // Strictly inside: further than the tolerance from both ends.
                        if (s * len <= tol || (1 - s) * len <= tol) continue;
                        const Vec3 off = ap - d * s;
                        if (dot(off, off) < tol * tol)
                            hits.push_back({{coord(V[v].x, lo.x), coord(V[v].y, lo.y), coord(V[v].z, lo.z)}, v});
                    }
                }
            std::sort(hits.begin(), hits.end());
            for (const auto& h : hits) {
                const std::uint32_t v = h.second;
                ++r.t_junctions;
                if (r.t_junction_list.size() < 100000) r.t_junction_list.push_back({v, e[0], e[1]});
                note(r, "T-junction: vertex " + at(V[v]) + " lies on edge " + at(A) + " - " + at(B));
            }
        }
    }
    return r;
}

}  // namespace umbra::modeling
