// Mesh invariants, computed from the triangles alone: edge multiplicity, orientation, fans, boundary loops and
// T-junctions (spatial hash). Sized for scenes of a few million triangles: sorting and flat arrays, no node maps.
#include "umbra/modeling/mesh_checks.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <sstream>

namespace umbra::modeling {
namespace {

constexpr std::size_t max_problems = 20;

struct UnionFind {
    std::vector<std::uint32_t> parent;
    explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
    std::uint32_t find(std::uint32_t x) {
        while (parent[x] != x) {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        return x;
    }
    void unite(std::uint32_t a, std::uint32_t b) {
        a = find(a), b = find(b);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
};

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

// Open-addressing hash of spatial cells → range in a vertex list sorted by cell.
class CellHash {
public:
    void build(const std::vector<std::uint64_t>& sorted_keys) {
        std::size_t distinct = 0;
        for (std::size_t i = 0; i < sorted_keys.size(); ++i)
            if (i == 0 || sorted_keys[i] != sorted_keys[i - 1]) ++distinct;
        std::size_t cap = 16;
        m_shift = 60;
        while (cap < 2 * distinct) cap <<= 1, --m_shift;
        m_mask = cap - 1;
        m_slots.assign(cap, Slot{empty_key, 0, 0});
        for (std::size_t i = 0; i < sorted_keys.size();) {
            std::size_t j = i;
            while (j < sorted_keys.size() && sorted_keys[j] == sorted_keys[i]) ++j;
            std::size_t h = slot_of(sorted_keys[i]);
            while (m_slots[h].key != empty_key) h = (h + 1) & m_mask;
            m_slots[h] = Slot{sorted_keys[i], std::uint32_t(i), std::uint32_t(j)};
            i = j;
        }
    }
    // [begin, end) in the sorted list, or an empty range.
    std::pair<std::uint32_t, std::uint32_t> find(std::uint64_t key) const {
        std::size_t h = slot_of(key);
        while (m_slots[h].key != empty_key) {
            if (m_slots[h].key == key) return {m_slots[h].begin, m_slots[h].end};
            h = (h + 1) & m_mask;
        }
        return {0, 0};
    }

private:
    static constexpr std::uint64_t empty_key = ~std::uint64_t(0);
    struct Slot {
        std::uint64_t key;
        std::uint32_t begin, end;
    };
    // Fibonacci hashing: the top bits of the product depend on every bit of the key (the low bits taken before
    // ignored the x cell, bits 42 and up, so a row of cells shared one probe chain).
    std::size_t slot_of(std::uint64_t key) const { return std::size_t((key * 0x9E3779B97F4A7C15ull) >> m_shift); }
    std::vector<Slot> m_slots;
    std::size_t m_mask = 0;
    int m_shift = 60;
};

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
    r.min_angle_deg = any_angle ? std::asin(std::min(1.0, min_sin)) * 180.0 / M_PI : 0.0;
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
        if (on_boundary[v] && boundary_uf.find(std::uint32_t(v)) == v) ++r.boundary_loops;

    // 4. Vertex fans: the corners of a vertex joined across its interior edges must form one component.
    {
        std::vector<std::uint32_t> first_root(nv, ~0u);
        std::vector<std::uint8_t> flagged(nv, 0);
        for (std::size_t t = 0; t < nt; ++t) {
            const auto& tri = mesh.triangles[t];
            for (int k = 0; k < 3; ++k) {
                const std::uint32_t v = tri[k];
                if (v >= nv) continue;
                const std::uint32_t root = corners.find(std::uint32_t(3 * t + k));
                if (first_root[v] == ~0u) first_root[v] = root;
                else if (first_root[v] != root && !flagged[v]) {
                    flagged[v] = 1;
                    ++r.non_manifold_vertices;
                    note(r, "non-manifold vertex " + at(V[v]) + " (its triangles form more than one fan)");
                }
            }
        }
    }

    // 5. T-junctions: a vertex strictly inside an edge it does not end. Spatial hash of the used vertices with a cell
    //    about the mean edge length, so an edge visits a handful of cells.
    if (!unique_edges.empty() && r.vertices > 0) {
        double total_len = 0;
        for (const auto& e : unique_edges) total_len += norm(V[e[1]] - V[e[0]]);
        const double tol = t_junction_tolerance_m;
        const double cell = std::max(total_len / double(unique_edges.size()), 100 * tol);
        Vec3 lo{1e300, 1e300, 1e300};
        for (std::size_t v = 0; v < nv; ++v)
            if (used[v]) lo = Vec3{std::min(lo.x, V[v].x), std::min(lo.y, V[v].y), std::min(lo.z, V[v].z)};
        const double inv = 1.0 / cell;
        auto coord = [&](double x, double l) -> std::int64_t {
            return std::clamp<std::int64_t>(std::int64_t(std::floor((x - l) * inv)) + 1, 0, (1 << 21) - 1);
        };
        auto key_of = [](std::int64_t ix, std::int64_t iy, std::int64_t iz) {
            return (std::uint64_t(ix) << 42) | (std::uint64_t(iy) << 21) | std::uint64_t(iz);
        };
        std::vector<std::pair<std::uint64_t, std::uint32_t>> cells;
        cells.reserve(r.vertices);
        for (std::size_t v = 0; v < nv; ++v)
            if (used[v])
                cells.emplace_back(key_of(coord(V[v].x, lo.x), coord(V[v].y, lo.y), coord(V[v].z, lo.z)),
                                   std::uint32_t(v));
        std::sort(cells.begin(), cells.end());
        std::vector<std::uint64_t> keys(cells.size());
        std::vector<std::uint32_t> ids(cells.size());
        for (std::size_t i = 0; i < cells.size(); ++i) keys[i] = cells[i].first, ids[i] = cells[i].second;
        CellHash hash;
        hash.build(keys);
        for (const auto& e : unique_edges) {
            const Vec3 A = V[e[0]], B = V[e[1]];
            const Vec3 d = B - A;
            const double len2 = dot(d, d);
            if (!(len2 > 0)) continue;
            const double len = std::sqrt(len2);
            const std::int64_t x0 = coord(std::min(A.x, B.x) - tol, lo.x), x1 = coord(std::max(A.x, B.x) + tol, lo.x);
            const std::int64_t y0 = coord(std::min(A.y, B.y) - tol, lo.y), y1 = coord(std::max(A.y, B.y) + tol, lo.y);
            const std::int64_t z0 = coord(std::min(A.z, B.z) - tol, lo.z), z1 = coord(std::max(A.z, B.z) + tol, lo.z);
            for (std::int64_t ix = x0; ix <= x1; ++ix)
                for (std::int64_t iy = y0; iy <= y1; ++iy)
                    for (std::int64_t iz = z0; iz <= z1; ++iz) {
                        const auto range = hash.find(key_of(ix, iy, iz));
                        for (std::uint32_t k = range.first; k < range.second; ++k) {
                            const std::uint32_t v = ids[k];
                            if (v == e[0] || v == e[1]) continue;
                            const Vec3 ap = V[v] - A;
                            const double s = dot(ap, d) / len2;
                            // Strictly inside: further than the tolerance from both ends.
                            if (s * len <= tol || (1 - s) * len <= tol) continue;
                            const Vec3 off = ap - d * s;
                            if (dot(off, off) < tol * tol) {
                                ++r.t_junctions;
                                if (r.t_junction_list.size() < 100000) r.t_junction_list.push_back({v, e[0], e[1]});
                                note(r, "T-junction: vertex " + at(V[v]) + " lies on edge " + at(A) + " - " + at(B));
                            }
                        }
                    }
        }
    }
    return r;
}

}  // namespace umbra::modeling
