// Multipath beyond first order: multi-bounce specular chains (image method) and UTD edge diffraction (D, R-D, D-R).
// The candidate stage of these mechanisms (tracer.hpp "Stages"): candidate search (every chain / edge / (edge, face)
// pair in small scenes; rays shot from the source and 2-D cell indices of chains, edges and R-D / D-R pairs in large
// ones) → exact geometry in double (images, Keller points) → validation (inside faces, legs unoccluded) →
// PathGeometry records. The field (Fresnel, UTD, polarization) is the field stage's (field.cpp).
// Per-worker results are gathered in tbb::enumerable_thread_specific (thread-local storage, not a thread pool: the
// work runs on umbra::parallel_for) and merged in a sorted order, so that nothing depends on the thread count.
#include <tbb/enumerable_thread_specific.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <limits>
#include <map>
#include <tuple>
#include <unordered_set>

#include "internal/context.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/base/parallel.hpp"
#include "umbra/raytrace/utd.hpp"

namespace umbra::raytrace::internal {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::size_t kExhaustiveFaces = 64;    // eligible faces up to which every chain is tried
constexpr std::size_t kExhaustiveEdges = 512;   // edges up to which every edge is tried for every receiver
// R-D / D-R: an edge within this height of the reflecting face's plane lies in that face (the faces' own rounding
// and decimation): the face is one of the wedge's own, and its reflection at the edge is already in the UTD
// coefficient (Kouyoumjian–Pathak 1974: the reflection shadow-boundary terms). Such a "reflection" would sit on the
// edge itself (a zero-length leg) and count the diffraction twice.
constexpr double kOwnFaceHeight_m = 1e-3;


/// Projection of a point onto the face's dominant plane (the two axes other than the normal's largest).
struct FaceAxes {
    int u = 0, v = 1;
};
FaceAxes axes_of(const Vec3& n) {
    const double ax = std::abs(n.x), ay = std::abs(n.y), az = std::abs(n.z);
    if (az >= ax && az >= ay) return {0, 1};
    if (ay >= ax) return {0, 2};
    return {1, 2};
}
double coord(const Vec3& p, int i) { return i == 0 ? p.x : i == 1 ? p.y : p.z; }

}  // namespace

// Leg checks (context.hpp).
bool segment_free(const Context& c, const Vec3& a, const Vec3& b) {
    const Vec3 d = b - a;
    const double len = norm(d);
    const double ea = surface_offset_m(a), eb = surface_offset_m(b);
    if (len <= ea + eb) return true;
    return !c.scene.occluded(a, d / len, ea, len - eb);
}

bool source_leg_free(const Context& c, const Vec3& p) {
    if (c.plane) return !c.scene.occluded(p, c.u, surface_offset_m(p), kInf);
    return segment_free(c, p, c.source.position);
}

/// Per eligible face with many triangles, a uniform 2-D grid (in the face's dominant plane) of triangle lists.
struct FaceGrids {
    struct Grid {
        FaceAxes axes;
        double u0 = 0, v0 = 0, cu = 1, cv = 1;
        int nu = 0, nv = 0;
        std::vector<std::uint32_t> offsets, ids;
    };
    std::vector<std::int32_t> grid_of_face;   // −1: scan the face's triangles
    std::vector<Grid> grids;
};

namespace {

constexpr std::size_t kFaceGridMin = 12;   // faces with more triangles get a grid

void build_face_grids(Context& c) {
    auto g = std::make_shared<FaceGrids>();
    g->grid_of_face.assign(c.faces.faces.size(), -1);
    const auto& mesh = c.scene.mesh();
    for (std::uint32_t f : c.eligible) {
        const PlanarFace& F = c.faces.faces[f];
        if (F.triangles.size() < kFaceGridMin) continue;
        FaceGrids::Grid G;
        G.axes = axes_of(F.n);
        const double ulo = coord(F.lo, G.axes.u), uhi = coord(F.hi, G.axes.u);
        const double vlo = coord(F.lo, G.axes.v), vhi = coord(F.hi, G.axes.v);
        const int side = std::max(1, int(std::sqrt(double(F.triangles.size()))));
        G.nu = G.nv = side;
        G.u0 = ulo, G.v0 = vlo;
        G.cu = std::max(1e-9, (uhi - ulo) / side);
        G.cv = std::max(1e-9, (vhi - vlo) / side);
        std::vector<std::vector<std::uint32_t>> cells(std::size_t(side) * std::size_t(side));
        for (std::uint32_t t : F.triangles) {
            double a0 = 1e300, a1 = -1e300, b0 = 1e300, b1 = -1e300;
            for (std::uint32_t vi : mesh.triangles[t]) {
                const Vec3& p = mesh.vertices[vi];
                a0 = std::min(a0, coord(p, G.axes.u)), a1 = std::max(a1, coord(p, G.axes.u));
                b0 = std::min(b0, coord(p, G.axes.v)), b1 = std::max(b1, coord(p, G.axes.v));
            }
            const int i0 = std::clamp(int(std::floor((a0 - G.u0) / G.cu - 1e-6)), 0, side - 1);
            const int i1 = std::clamp(int(std::floor((a1 - G.u0) / G.cu + 1e-6)), 0, side - 1);
            const int j0 = std::clamp(int(std::floor((b0 - G.v0) / G.cv - 1e-6)), 0, side - 1);
            const int j1 = std::clamp(int(std::floor((b1 - G.v0) / G.cv + 1e-6)), 0, side - 1);
            for (int j = j0; j <= j1; ++j)
                for (int i = i0; i <= i1; ++i) cells[std::size_t(j) * std::size_t(side) + std::size_t(i)].push_back(t);
        }
        G.offsets.assign(cells.size() + 1, 0);
        for (std::size_t k = 0; k < cells.size(); ++k) G.offsets[k + 1] = G.offsets[k] + std::uint32_t(cells[k].size());
        for (const auto& cl : cells) G.ids.insert(G.ids.end(), cl.begin(), cl.end());
        g->grid_of_face[f] = std::int32_t(g->grids.size());
        g->grids.push_back(std::move(G));
    }
    c.face_grids = g;
}

/// The triangle of face f holding p, or −1.
std::int64_t triangle_of_point(const Context& c, std::uint32_t f, const Vec3& p) {
    const PlanarFace& F = c.faces.faces[f];
    const double m = 1e-6;
    if (p.x < F.lo.x - m || p.y < F.lo.y - m || p.z < F.lo.z - m || p.x > F.hi.x + m || p.y > F.hi.y + m ||
        p.z > F.hi.z + m)
        return -1;
    const auto& mesh = c.scene.mesh();
    auto test = [&](std::uint32_t t) {
        const auto& tr = mesh.triangles[t];
        return inside_triangle(mesh.vertices[tr[0]], mesh.vertices[tr[1]], mesh.vertices[tr[2]], p, 1e-9);
    };
    const std::int32_t gi = c.face_grids ? c.face_grids->grid_of_face[f] : -1;
    if (gi >= 0) {
        const FaceGrids::Grid& G = c.face_grids->grids[std::size_t(gi)];
        const int i = std::clamp(int(std::floor((coord(p, G.axes.u) - G.u0) / G.cu)), 0, G.nu - 1);
        const int j = std::clamp(int(std::floor((coord(p, G.axes.v) - G.v0) / G.cv)), 0, G.nv - 1);
        const std::size_t cell = std::size_t(j) * std::size_t(G.nu) + std::size_t(i);
        for (std::uint32_t k = G.offsets[cell]; k < G.offsets[cell + 1]; ++k)
            if (test(G.ids[k])) return G.ids[k];
        return -1;
    }
    for (std::uint32_t t : F.triangles)
        if (test(t)) return t;
    return -1;
}

double plane_height(const PlanarFace& f, const Vec3& p) { return dot(f.n, p) - f.d; }
Vec3 mirror_point(const PlanarFace& f, const Vec3& p) { return p - 2.0 * plane_height(f, p) * f.n; }
Vec3 mirror_dir(const Vec3& n, const Vec3& k) { return k - 2.0 * dot(k, n) * n; }

// ---------------------------------------------------------------------------------------------------------------
// Candidate index: a 2-D grid over the receivers, cell → candidate ids (chains or edges).

struct CellGrid {
    double x0 = 0, y0 = 0, cell = 8;
    int nx = 0, ny = 0;
    std::vector<std::uint64_t> offsets;
    std::vector<std::uint32_t> ids;
    std::int64_t cell_of(double x, double y) const {
        const long ix = long(std::floor((x - x0) / cell)), iy = long(std::floor((y - y0) / cell));
        if (ix < 0 || iy < 0 || ix >= nx || iy >= ny) return -1;
        return std::int64_t(iy) * nx + ix;
    }
    void setup(const std::vector<Vec3>& receivers) {
        double xa = receivers[0].x, xb = xa, ya = receivers[0].y, yb = ya;
        for (const Vec3& r : receivers) xa = std::min(xa, r.x), xb = std::max(xb, r.x), ya = std::min(ya, r.y), yb = std::max(yb, r.y);
        cell = std::max(8.0, std::max(xb - xa, yb - ya) / 2048.0);
        x0 = xa - 0.5 * cell;
        y0 = ya - 0.5 * cell;
        nx = int((xb - x0) / cell) + 1;
        ny = int((yb - y0) / cell) + 1;
    }
    /// entries: (cell << 32 | id), sorted and made unique here (on up to thread_count(threads) workers).
    void fill(std::vector<std::uint64_t>& entries, int threads) {
        parallel_sort(entries, threads);
        entries.erase(std::unique(entries.begin(), entries.end()), entries.end());
        offsets.assign(std::size_t(nx) * std::size_t(ny) + 1, 0);
        ids.resize(entries.size());
        for (std::size_t k = 0; k < entries.size(); ++k) {
            ids[k] = std::uint32_t(entries[k] & 0xFFFFFFFFu);
            ++offsets[(entries[k] >> 32) + 1];
        }
        for (std::size_t i = 1; i < offsets.size(); ++i) offsets[i] += offsets[i - 1];
    }
    std::pair<const std::uint32_t*, const std::uint32_t*> at(const Vec3& p) const {
        const std::int64_t c = cell_of(p.x, p.y);
        if (c < 0 || offsets.empty()) return {nullptr, nullptr};
        return {ids.data() + offsets[std::size_t(c)], ids.data() + offsets[std::size_t(c) + 1]};
    }
};

}  // namespace

struct ChainIndex : CellGrid {};
struct EdgeIndex : CellGrid {};

namespace {

// ---------------------------------------------------------------------------------------------------------------
// Candidate chains in large scenes: rays from the source, bounced specularly on eligible faces; each face sequence
// of length ≥ 2 is registered in the cells its rays cross after the last bounce (one cell of margin).

void discover_chains(Context& c, const std::vector<Vec3>& receivers) {
    const auto& mesh = c.scene.mesh();
    const int order = c.options.max_reflection_order;
    std::vector<char> is_eligible(c.faces.faces.size(), 0);
    for (std::uint32_t f : c.eligible) is_eligible[f] = 1;
    // Scene bounds.
    Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    for (const Vec3& v : mesh.vertices)
        lo = {std::min(lo.x, v.x), std::min(lo.y, v.y), std::min(lo.z, v.z)},
        hi = {std::max(hi.x, v.x), std::max(hi.y, v.y), std::max(hi.z, v.z)};
    const Vec3 centre = 0.5 * (lo + hi);
    const double radius = 0.5 * norm(hi - lo) + 1.0;
    const double spacing = c.options.sbr_spacing_m;
    // Launch set.
    std::vector<std::pair<Vec3, Vec3>> launches;   // origin, direction
    if (c.plane) {
        const Vec3 a = normalized(cross(c.u, std::abs(c.u.z) < 0.9 ? Vec3{0, 0, 1} : Vec3{1, 0, 0}));
        const Vec3 b = cross(c.u, a);
        const int m = int(std::ceil(radius / spacing));
        launches.reserve(std::size_t(2 * m + 1) * std::size_t(2 * m + 1));
        for (int j = -m; j <= m; ++j)
            for (int i = -m; i <= m; ++i)
                launches.push_back({centre + (i * spacing) * a + (j * spacing) * b + (radius + 10.0) * c.u, c.k_i});
    } else {
        const double r_ref = 100.0;
        const std::size_t n = std::size_t(std::min(4e6, 4 * pi * (r_ref / spacing) * (r_ref / spacing)));
        launches.reserve(n);
        const double golden = pi * (3.0 - std::sqrt(5.0));
        for (std::size_t i = 0; i < n; ++i) {
            const double z = 1 - 2 * (double(i) + 0.5) / double(n), r = std::sqrt(std::max(0.0, 1 - z * z));
            launches.push_back({c.source.position, {r * std::cos(golden * double(i)), r * std::sin(golden * double(i)), z}});
        }
    }
    // Trace.
    struct Local {
        std::map<std::vector<std::uint32_t>, std::uint32_t> chain_ids;
        std::vector<std::vector<std::uint32_t>> chains;
        std::unordered_set<std::uint64_t> entries;   // (cell << 32 | local chain id)
    };
    auto index = std::make_shared<ChainIndex>();
    index->setup(receivers);
    const CellGrid& grid = *index;
    tbb::enumerable_thread_specific<Local> locals;
    const double D = c.options.max_reflection_distance_m;
    parallel_for(launches.size(), 4096, c.options.threads, [&](std::size_t begin, std::size_t end) {
        Local& L = locals.local();
        std::vector<std::uint32_t> chain;
        std::vector<std::int64_t> cells;
        for (std::size_t i = begin; i != end; ++i) {
            Vec3 o = launches[i].first, d = launches[i].second;
            chain.clear();
            for (int bounce = 0; bounce <= order; ++bounce) {
                const Hit h = c.scene.intersect(o, d, bounce == 0 ? 0.0 : surface_offset_m(o), kInf);
                const double t_end = h.hit ? h.distance : kInf;
                if (chain.size() >= 2) {
                    auto [it, fresh] = L.chain_ids.emplace(chain, std::uint32_t(L.chains.size()));
                    if (fresh) L.chains.push_back(chain);
                    const std::uint32_t id = it->second;
                    // Cells within one ray spacing (plus a metre) of the ray: neighbouring rays of the same
                    // chain cover the rest of its beam.
                    // The limit is horizontal (try_chain): follow the ray until its horizontal reach is D.
                    const double dh = std::hypot(d.x, d.y);
                    const double len = std::min(t_end, dh > 1e-12 ? D / dh : D);
                    const double step = 0.5 * grid.cell, r = spacing + 1.0;
                    cells.clear();
                    for (double t = 0; t <= len + step; t += step) {
                        const Vec3 p = o + std::min(t, len) * d;
                        for (int corner = 0; corner < 4; ++corner) {
                            const std::int64_t cell = grid.cell_of(p.x + (corner & 1 ? r : -r), p.y + (corner & 2 ? r : -r));
                            if (cell >= 0 && (cells.empty() || cells.back() != cell)) cells.push_back(cell);
                        }
                    }
                    std::sort(cells.begin(), cells.end());
                    cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
                    for (std::int64_t cell : cells) L.entries.insert((std::uint64_t(cell) << 32) | id);
                }
                if (!h.hit || bounce == order) break;
                const std::uint32_t f = c.faces.face_of_triangle[h.triangle];
                if (f == ~0u || !is_eligible[f]) break;
                const Vec3 n = c.faces.faces[f].n;
                if (dot(d, n) >= 0) break;   // back side
                if (!chain.empty() && chain.back() == f) break;
                chain.push_back(f);
                o = o + h.distance * d;
                d = mirror_dir(n, d);
            }
        }
    });
    // Merge deterministically: chains sorted lexicographically.
    std::map<std::vector<std::uint32_t>, std::uint32_t> all;
    for (const Local& L : locals)
        for (const auto& ch : L.chains) all.emplace(ch, 0);
    std::uint32_t next = 0;
    for (auto& [ch, id] : all) id = next++, c.chains.push_back(ch);
    std::vector<std::uint64_t> entries;
    for (const Local& L : locals) {
        std::vector<std::uint32_t> remap(L.chains.size());
        for (std::size_t k = 0; k < L.chains.size(); ++k) remap[k] = all.at(L.chains[k]);
        for (std::uint64_t e : L.entries) entries.push_back((e & ~0xFFFFFFFFull) | remap[e & 0xFFFFFFFFu]);
    }
    index->fill(entries, c.options.threads);
    c.chain_index = index;
}

void index_edges(Context& c, const std::vector<Vec3>& receivers) {
    auto index = std::make_shared<EdgeIndex>();
    index->setup(receivers);
    const double D = c.options.max_diffraction_distance_m;
    const double cs = index->cell, half_diag = 0.7072 * cs;
    tbb::enumerable_thread_specific<std::vector<std::uint64_t>> locals;
    parallel_for(c.edges.size(), 64, c.options.threads, [&](std::size_t begin, std::size_t end) {
        auto& out = locals.local();
        for (std::size_t i = begin; i != end; ++i) {
            const Edge& e = c.edges[i];
            const double xa = std::min(e.a.x, e.b.x) - D - cs, xb = std::max(e.a.x, e.b.x) + D + cs;
            const double ya = std::min(e.a.y, e.b.y) - D - cs, yb = std::max(e.a.y, e.b.y) + D + cs;
            const int ix0 = std::max(0, int(std::floor((xa - index->x0) / cs)));
            const int ix1 = std::min(index->nx - 1, int(std::floor((xb - index->x0) / cs)));
            const int iy0 = std::max(0, int(std::floor((ya - index->y0) / cs)));
            const int iy1 = std::min(index->ny - 1, int(std::floor((yb - index->y0) / cs)));
            const double ex = e.b.x - e.a.x, ey = e.b.y - e.a.y, l2 = ex * ex + ey * ey;
            for (int iy = iy0; iy <= iy1; ++iy)
                for (int ix = ix0; ix <= ix1; ++ix) {
                    const double x = index->x0 + (ix + 0.5) * cs, y = index->y0 + (iy + 0.5) * cs;
                    double t = l2 > 0 ? ((x - e.a.x) * ex + (y - e.a.y) * ey) / l2 : 0;
                    t = std::clamp(t, 0.0, 1.0);
                    if (std::hypot(x - e.a.x - t * ex, y - e.a.y - t * ey) > D + half_diag) continue;
                    out.push_back((std::uint64_t(std::int64_t(iy) * index->nx + ix) << 32) | std::uint64_t(i));
                }
        }
    });
    std::vector<std::uint64_t> entries;
    for (const auto& v : locals) entries.insert(entries.end(), v.begin(), v.end());
    index->fill(entries, c.options.threads);
    c.edge_index = index;
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------------
// R-D / D-R candidates in large scenes: (edge, face) pairs, each entered in the receiver cells its diffracted
// cone can reach. The image idea makes both a plain diffraction by a "virtual" edge:
// - R-D: the wave reflected by face F (plane wave: the mirrored direction; point source: the source's image)
//   diffracted by edge E. Only the part of E that the reflected beam lights (Q whose back-projection lands inside F,
//   on F's front side) can hold the Keller point.
// - D-R: with the receiver's image rx' in F, D-R is E diffracting towards rx'; mirrored once more, the receiver
//   itself sees the mirror image E' of E, lit by the mirrored incident wave. So the cells of E' are registered.
// The cell tests are conservative (a box holding the cell's receivers against the distance limit and the Keller
// cone, plane wave or point source); the exact geometry and every validation stay in try_diffraction.

/// Q(s) = a + s·e for s ∈ [s0, s1], lit by a plane wave along `k` (plane) or from the point `src` (point source:
/// the source or its image), as seen by the receivers. `front`: the receivers must be in front of this face (D-R).
struct LitSegment {
    Vec3 a, e;
    double s0 = 0, s1 = 0;
    bool plane = true;
    Vec3 k, src;
    double cot = 0;                       // plane wave: cot β₀ = k·ê / |k × ê|
    double ss = 0, rs = 0;                // point: the source's abscissa along the edge and distance to its line
    const PlanarFace* front = nullptr;
};

/// Sets the Keller constants; false when a plane wave runs (within 1e-10) along the edge — no Keller point
/// (keller_point: none below 1e-9).
bool prepare(LitSegment& g) {
    if (!g.plane) {
        const Vec3 d = g.src - g.a;
        g.ss = dot(d, g.e), g.rs = norm(d - g.ss * g.e);
        return true;
    }
    const double cb = dot(g.k, g.e), sb = std::sqrt(std::max(0.0, 1 - cb * cb));
    if (sb < 1e-10) return false;
    g.cot = cb / sb;
    return true;
}

/// The Keller point of a target at abscissa st along the edge and distance rt from its line (keller_point):
/// plane wave s = st − rt·cot β₀; point source s = ss + (st − ss)·rs/(rs + rt) (the unfolded path is straight).
double keller_s(const LitSegment& g, double st, double rt) {
    return g.plane ? st - rt * g.cot : g.ss + (st - g.ss) * g.rs / (g.rs + rt);
}

struct PairIndex : CellGrid {
    struct Pair {
        std::uint32_t edge, face;
        std::uint8_t after;   // 0: R-D (reflection before the edge), 1: D-R
    };
    std::vector<Pair> pairs;            // sorted by (edge, face, after): the exhaustive search's order
    std::vector<LitSegment> segments;   // per pair: its lit segment as the receivers see it (front: unused)
    std::vector<double> z_lo, z_hi;     // per cell: heights of its receivers (lo > hi: none)
    static constexpr int kBlock = 4;    // blocks of kBlock × kBlock cells, tested first
    int bx = 0, by = 0;
    std::vector<double> bz_lo, bz_hi;   // per block
};

namespace {

bool pair_less(const PairIndex::Pair& p, const PairIndex::Pair& q) {
    return std::tie(p.edge, p.face, p.after) < std::tie(q.edge, q.face, q.after);
}

/// Is a plane wave along k incident on the edge from its exterior? (φ' of the incident direction; the same for
/// every point of a straight edge.) Inclusive by a margin: try_diffraction decides exactly.
bool lit_from_exterior(const Edge& e, const Vec3& k) {
    const double phi_p = edge_angle(e, e.a - k);
    return !(phi_p > e.n * pi + 1e-6 && phi_p < 2 * pi - 1e-6);
}

/// Clips [s0, s1] to where the affine function g0 + g1·s is ≥ −tol; false when empty.
bool clip_affine(double g0, double g1, double tol, double& s0, double& s1) {
    if (std::abs(g1) < 1e-300) return g0 >= -tol;
    const double root = (-tol - g0) / g1;
    if (g1 > 0) s0 = std::max(s0, root);
    else s1 = std::min(s1, root);
    return s0 <= s1;
}

/// Part of edge `e` (as s ∈ [s0, s1]) in front of face F and inside the beam that F reflects: the plane wave along
/// k_r (plane) or the rays from the image I through F (point source). The beam of a triangle is bounded by three
/// planes through its sides (parallel to k_r, or through I); Q(s) is affine, so each triangle gives an interval, and
/// the hull of the triangles' intervals is kept (conservative). Expanded by 1 mm.
bool beam_interval(const Context& c, const PlanarFace& F, const Edge& e, bool plane, const Vec3& k_r, const Vec3& I,
                   double& s0, double& s1) {
    double lo = 0, hi = e.length;
    if (!clip_affine(dot(F.n, e.a) - F.d, dot(F.n, e.e), 1e-9, lo, hi)) return false;   // in front: n·Q − d ≥ 0
    const auto& mesh = c.scene.mesh();
    // Where Q(lo), Q(hi) project onto the plane (along k_r, or from I): the projection of the segment is the segment
    // between them, so triangles whose boxes miss its box (with a margin) cannot light it.
    auto project = [&](const Vec3& q) {
        if (plane) return q - (plane_height(F, q) / dot(F.n, k_r)) * k_r;
        const double hq = plane_height(F, q), hi_ = plane_height(F, I);
        return I + (-hi_ / (hq - hi_)) * (q - I);
    };
    if (plane ? !(dot(F.n, k_r) > 0) : !(plane_height(F, I) < 0)) return false;
    const Vec3 pa = project(e.a + lo * e.e), pb = project(e.a + hi * e.e);
    const double mg = 1e-3 + 1e-6 * norm(pb - pa);
    const Vec3 plo{std::min(pa.x, pb.x) - mg, std::min(pa.y, pb.y) - mg, std::min(pa.z, pb.z) - mg};
    const Vec3 phi{std::max(pa.x, pb.x) + mg, std::max(pa.y, pb.y) + mg, std::max(pa.z, pb.z) + mg};
    if (phi.x < F.lo.x || phi.y < F.lo.y || phi.z < F.lo.z || plo.x > F.hi.x || plo.y > F.hi.y || plo.z > F.hi.z)
        return false;
    double u0 = kInf, u1 = -kInf;
    for (std::uint32_t t : F.triangles) {
        const auto& tr = mesh.triangles[t];
        const Vec3 p[3] = {mesh.vertices[tr[0]], mesh.vertices[tr[1]], mesh.vertices[tr[2]]};
        if (std::max({p[0].x, p[1].x, p[2].x}) < plo.x || std::min({p[0].x, p[1].x, p[2].x}) > phi.x ||
            std::max({p[0].y, p[1].y, p[2].y}) < plo.y || std::min({p[0].y, p[1].y, p[2].y}) > phi.y ||
            std::max({p[0].z, p[1].z, p[2].z}) < plo.z || std::min({p[0].z, p[1].z, p[2].z}) > phi.z)
            continue;
        const Vec3 centre = (1.0 / 3.0) * (p[0] + p[1] + p[2]);
        const Vec3 inside = plane ? centre + k_r : centre + (centre - I);   // a point of the beam
        double a = lo, b = hi;
        bool ok = true;
        for (int j = 0; j < 3 && ok; ++j) {
            const Vec3& p_j = p[j];
            const Vec3& p_next = p[(j + 1) % 3];
            const Vec3 m = plane ? cross(p_next - p_j, k_r) : cross(p_j - I, p_next - I);
            const double mm = norm(m);
            if (mm < 1e-300) { ok = false; break; }
            const double sign = dot(m, inside - p_j) >= 0 ? 1.0 : -1.0;
            ok = clip_affine(sign * dot(m, e.a - p_j), sign * dot(m, e.e), 1e-9 * mm * (1 + norm(e.a - p_j)), a, b);
        }
        if (ok) u0 = std::min(u0, a), u1 = std::max(u1, b);
    }
    if (!(u0 <= u1)) return false;
    s0 = std::max(0.0, u0 - 1e-3);
    s1 = std::min(e.length, u1 + 1e-3);
    return s0 <= s1;
}

/// Can a point X of the box [lo, hi] have its Keller point on [g.s0, g.s1]? Over the box, the abscissa st = (X − a)·ê
/// lies within its centre value ± Σ|ê_i|·h_i (h: half sides), and the distance rt to the edge's line within its
/// centre value ± |h| (rt is 1-Lipschitz); keller_s is monotone in st and in rt separately, so its range over that
/// rectangle is spanned by the four corners. Conservative.
bool keller_box(const LitSegment& g, const Vec3& lo, const Vec3& hi) {
    const Vec3 c = 0.5 * (lo + hi) - g.a, h = 0.5 * (hi - lo);
    const double lc = dot(c, g.e), rc = norm(c - lc * g.e);
    const double lh = std::abs(g.e.x) * h.x + std::abs(g.e.y) * h.y + std::abs(g.e.z) * h.z, hd = norm(h);
    const double r_lo = std::max(0.0, rc - hd), r_hi = rc + hd;
    if (!g.plane && g.rs + r_lo < 1e-9) return true;   // near-degenerate: keep
    double s_lo = kInf, s_hi = -kInf;
    for (double st : {lc - lh, lc + lh})
        for (double rt : {r_lo, r_hi}) {
            const double v = keller_s(g, st, rt);
            s_lo = std::min(s_lo, v), s_hi = std::max(s_hi, v);
        }
    const double m = 1e-6 * (1 + std::abs(s_lo) + std::abs(s_hi));
    return !(s_hi < g.s0 - m || s_lo > g.s1 + m);
}

/// Enters candidate `id` in every cell that may hold a receiver for which segment `g` gives a Keller point on
/// [s0, s1] within `D` (3-D distance ≥ horizontal distance; Keller cone: keller_box).
void register_cells(const PairIndex& index, const LitSegment& g, double D, std::uint32_t id,
                    std::vector<std::uint64_t>& out) {
    const double cs = index.cell;
    const Vec3 A = g.a + g.s0 * g.e, B = g.a + g.s1 * g.e;
    const int ix0 = std::max(0, int(std::floor((std::min(A.x, B.x) - D - cs - index.x0) / cs)));
    const int ix1 = std::min(index.nx - 1, int(std::floor((std::max(A.x, B.x) + D + cs - index.x0) / cs)));
    const int iy0 = std::max(0, int(std::floor((std::min(A.y, B.y) - D - cs - index.y0) / cs)));
    const int iy1 = std::min(index.ny - 1, int(std::floor((std::max(A.y, B.y) + D + cs - index.y0) / cs)));
    if (ix0 > ix1 || iy0 > iy1) return;
    const double ex = B.x - A.x, ey = B.y - A.y, l2 = ex * ex + ey * ey;
    // A box (cells [i0, i1] × [j0, j1], heights [zl, zh]) that may hold a receiver of this segment: within D
    // (horizontally, from its centre with the half diagonal) of the segment, partly in front of the face (D-R), and
    // meeting the Keller cone of the lit part.
    auto may_hold = [&](int i0, int i1, int j0, int j1, double zl, double zh) {
        if (zl > zh) return false;   // no receiver
        const double xl = index.x0 + i0 * cs, xh = index.x0 + (i1 + 1) * cs;
        const double yl = index.y0 + j0 * cs, yh = index.y0 + (j1 + 1) * cs;
        const double x = 0.5 * (xl + xh), y = 0.5 * (yl + yh), half_diag = 0.5 * std::sqrt((xh - xl) * (xh - xl) + (yh - yl) * (yh - yl)) + 1e-6;
        double t = l2 > 0 ? ((x - A.x) * ex + (y - A.y) * ey) / l2 : 0;
        t = std::clamp(t, 0.0, 1.0);
        const double dx = x - A.x - t * ex, dy = y - A.y - t * ey;
        if (dx * dx + dy * dy > (D + half_diag) * (D + half_diag)) return false;
        if (g.front) {
            double hmax = -kInf;
            for (int k = 0; k < 8; ++k) hmax = std::max(hmax, plane_height(*g.front, {k & 1 ? xh : xl, k & 2 ? yh : yl, k & 4 ? zh : zl}));
            if (hmax <= 0) return false;
        }
        return keller_box(g, {xl, yl, zl}, {xh, yh, zh});
    };
    constexpr int K = PairIndex::kBlock;
    for (int by = iy0 / K; by <= iy1 / K; ++by)
        for (int bx = ix0 / K; bx <= ix1 / K; ++bx) {
            const std::size_t b = std::size_t(by) * std::size_t(index.bx) + std::size_t(bx);
            const int ci0 = std::max(ix0, bx * K), ci1 = std::min(ix1, bx * K + K - 1);
            const int cj0 = std::max(iy0, by * K), cj1 = std::min(iy1, by * K + K - 1);
            if (!may_hold(bx * K, bx * K + K - 1, by * K, by * K + K - 1, index.bz_lo[b], index.bz_hi[b])) continue;
            for (int iy = cj0; iy <= cj1; ++iy)
                for (int ix = ci0; ix <= ci1; ++ix) {
                    const std::size_t cell = std::size_t(iy) * std::size_t(index.nx) + std::size_t(ix);
                    if (may_hold(ix, ix, iy, iy, index.z_lo[cell], index.z_hi[cell]))
                        out.push_back((std::uint64_t(cell) << 32) | id);
                }
        }
}

/// Edges bucketed by their horizontal bounding box on a uniform grid (for the face → nearby edges queries).
struct EdgeBuckets {
    double x0 = 0, y0 = 0, cell = 32;
    int nx = 1, ny = 1;
    std::vector<std::uint32_t> offsets, ids;
    double z_lo = kInf, z_hi = -kInf;   // height range of all edges
    explicit EdgeBuckets(const std::vector<Edge>& edges) {
        double xa = kInf, xb = -kInf, ya = kInf, yb = -kInf;
        for (const Edge& e : edges) {
            xa = std::min({xa, e.a.x, e.b.x}), xb = std::max({xb, e.a.x, e.b.x});
            ya = std::min({ya, e.a.y, e.b.y}), yb = std::max({yb, e.a.y, e.b.y});
            z_lo = std::min({z_lo, e.a.z, e.b.z}), z_hi = std::max({z_hi, e.a.z, e.b.z});
        }
        if (edges.empty()) xa = xb = ya = yb = 0;
        x0 = xa, y0 = ya;
        nx = int((xb - xa) / cell) + 1, ny = int((yb - ya) / cell) + 1;
        std::vector<std::uint64_t> entries;
        for (std::uint32_t i = 0; i < edges.size(); ++i) {
            const Edge& e = edges[i];
            int i0, i1, j0, j1;
            range(std::min(e.a.x, e.b.x), std::max(e.a.x, e.b.x), std::min(e.a.y, e.b.y), std::max(e.a.y, e.b.y), i0, i1, j0, j1);
            for (int j = j0; j <= j1; ++j)
                for (int k = i0; k <= i1; ++k) entries.push_back((std::uint64_t(j * nx + k) << 32) | i);
        }
        std::sort(entries.begin(), entries.end());
        offsets.assign(std::size_t(nx) * std::size_t(ny) + 1, 0);
        ids.resize(entries.size());
        for (std::size_t k = 0; k < entries.size(); ++k) ids[k] = std::uint32_t(entries[k]), ++offsets[(entries[k] >> 32) + 1];
        for (std::size_t k = 1; k < offsets.size(); ++k) offsets[k] += offsets[k - 1];
    }
    void range(double xa, double xb, double ya, double yb, int& i0, int& i1, int& j0, int& j1) const {
        i0 = std::clamp(int(std::floor((xa - x0) / cell)), 0, nx - 1), i1 = std::clamp(int(std::floor((xb - x0) / cell)), 0, nx - 1);
        j0 = std::clamp(int(std::floor((ya - y0) / cell)), 0, ny - 1), j1 = std::clamp(int(std::floor((yb - y0) / cell)), 0, ny - 1);
    }
    /// Every edge whose bucket overlaps the box, each once (`seen`: per-edge stamps, `stamp` unique per call).
    template <class F>
    void visit(double xa, double xb, double ya, double yb, std::vector<std::uint32_t>& seen, std::uint32_t stamp, F&& f) const {
        if (xb < x0 || yb < y0 || xa > x0 + nx * cell || ya > y0 + ny * cell) return;
        int i0, i1, j0, j1;
        range(xa, xb, ya, yb, i0, i1, j0, j1);
        for (int j = j0; j <= j1; ++j)
            for (int i = i0; i <= i1; ++i) {
                const std::size_t b = std::size_t(j) * std::size_t(nx) + std::size_t(i);
                for (std::uint32_t k = offsets[b]; k < offsets[b + 1]; ++k)
                    if (seen[ids[k]] != stamp) seen[ids[k]] = stamp, f(ids[k]);
            }
    }
};

void index_pairs(Context& c, const std::vector<Vec3>& receivers) {
    auto index = std::make_shared<PairIndex>();
    index->setup(receivers);
    index->z_lo.assign(std::size_t(index->nx) * std::size_t(index->ny), kInf);
    index->z_hi.assign(index->z_lo.size(), -kInf);
    for (const Vec3& r : receivers) {
        const std::int64_t cell = index->cell_of(r.x, r.y);
        if (cell < 0) continue;
        index->z_lo[std::size_t(cell)] = std::min(index->z_lo[std::size_t(cell)], r.z);
        index->z_hi[std::size_t(cell)] = std::max(index->z_hi[std::size_t(cell)], r.z);
    }
    constexpr int K = PairIndex::kBlock;
    index->bx = (index->nx + K - 1) / K, index->by = (index->ny + K - 1) / K;
    index->bz_lo.assign(std::size_t(index->bx) * std::size_t(index->by), kInf);
    index->bz_hi.assign(index->bz_lo.size(), -kInf);
    for (int iy = 0; iy < index->ny; ++iy)
        for (int ix = 0; ix < index->nx; ++ix) {
            const std::size_t cell = std::size_t(iy) * std::size_t(index->nx) + std::size_t(ix);
            const std::size_t b = std::size_t(iy / K) * std::size_t(index->bx) + std::size_t(ix / K);
            index->bz_lo[b] = std::min(index->bz_lo[b], index->z_lo[cell]);
            index->bz_hi[b] = std::max(index->bz_hi[b], index->z_hi[cell]);
        }
    const EdgeBuckets buckets(c.edges);
    const double D = c.options.max_diffraction_distance_m, R = c.options.max_reflection_distance_m;
    std::vector<char> lit(c.edges.size(), 1);   // D-R (plane wave): the edge is lit by the incident wave
    if (c.plane)
        for (std::size_t i = 0; i < c.edges.size(); ++i) lit[i] = lit_from_exterior(c.edges[i], c.k_i);
    // 1. Pairs, per face (in parallel), with their lit segments.
    struct Local {
        std::vector<PairIndex::Pair> pairs;
        std::vector<LitSegment> segments;
        std::vector<std::uint32_t> seen;
        std::uint32_t stamp = 0;
    };
    tbb::enumerable_thread_specific<Local> locals;
    parallel_for(c.eligible.size(), 16, c.options.threads, [&](std::size_t begin, std::size_t end) {
        Local& L = locals.local();
        if (L.seen.empty()) L.seen.assign(c.edges.size(), 0);
        for (std::size_t fi = begin; fi != end; ++fi) {
            const std::uint32_t f = c.eligible[fi];
            const PlanarFace& F = c.faces.faces[f];
            // R-D: edges in the reflected beam. The beam is followed to where its Keller points can still serve a
            // receiver: horizontally within R + D of the face (reflection point within R of the receiver, edge within
            // D), vertically within the edges' height range.
            bool rd = false;
            Vec3 k_r, I;
            if (c.plane) {
                rd = dot(c.k_i, F.n) < 0;
                k_r = mirror_dir(F.n, c.k_i);
            } else {
                rd = plane_height(F, c.source.position) > 0;
                I = mirror_point(F, c.source.position);
            }
            if (rd) {
                double xa = F.lo.x, xb = F.hi.x, ya = F.lo.y, yb = F.hi.y;
                if (c.plane) {
                    const double kh = std::hypot(k_r.x, k_r.y);
                    double T = kh > 1e-12 ? (R + D) / kh : kInf;
                    if (k_r.z > 1e-12) T = std::min(T, (buckets.z_hi - F.lo.z) / k_r.z);
                    if (k_r.z < -1e-12) T = std::min(T, (F.hi.z - buckets.z_lo) / -k_r.z);
                    T = std::max(T, 0.0);
                    if (std::isfinite(T)) {
                        xa = std::min(xa, F.lo.x + T * k_r.x), xb = std::max(xb, F.hi.x + T * k_r.x);
                        ya = std::min(ya, F.lo.y + T * k_r.y), yb = std::max(yb, F.hi.y + T * k_r.y);
                    } else {
                        xa -= R + D, xb += R + D, ya -= R + D, yb += R + D;
                    }
                } else {
                    // Rays from I through the face's box, out to R + D horizontally beyond it: within the hull of the
                    // box's corners and their images scaled from I by Λ = 1 + (R + D)/(horizontal distance I → box).
                    const double dx = std::max({0.0, F.lo.x - I.x, I.x - F.hi.x}), dy = std::max({0.0, F.lo.y - I.y, I.y - F.hi.y});
                    const double dmin = std::hypot(dx, dy);
                    if (dmin > 1.0) {
                        const double lam = 1 + (R + D) / dmin;
                        for (int k = 0; k < 8; ++k) {
                            const Vec3 p{k & 1 ? F.hi.x : F.lo.x, k & 2 ? F.hi.y : F.lo.y, k & 4 ? F.hi.z : F.lo.z};
                            const Vec3 q = I + lam * (p - I);
                            xa = std::min(xa, q.x), xb = std::max(xb, q.x), ya = std::min(ya, q.y), yb = std::max(yb, q.y);
                        }
                        xa = std::max(xa, F.lo.x - R - D), xb = std::min(xb, F.hi.x + R + D);
                        ya = std::max(ya, F.lo.y - R - D), yb = std::min(yb, F.hi.y + R + D);
                    } else {
                        xa -= R + D, xb += R + D, ya -= R + D, yb += R + D;
                    }
                }
                buckets.visit(xa, xb, ya, yb, L.seen, ++L.stamp, [&](std::uint32_t ei) {
                    const Edge& e = c.edges[ei];
                    if (c.plane && !lit_from_exterior(e, k_r)) return;
                    LitSegment g;
                    if (!beam_interval(c, F, e, c.plane, k_r, I, g.s0, g.s1)) return;
                    g.a = e.a, g.e = e.e, g.plane = c.plane, g.k = k_r, g.src = I;
                    if (!prepare(g)) return;
                    L.pairs.push_back({ei, f, 0});
                    L.segments.push_back(g);
                });
            }
            // D-R: edges within D of the face (the unfolded leg edge → face → receiver is at most D), lit by the
            // source, the part in front of the face; seen from the receivers as the mirror image.
            buckets.visit(F.lo.x - D, F.hi.x + D, F.lo.y - D, F.hi.y + D, L.seen, ++L.stamp, [&](std::uint32_t ei) {
                const Edge& e = c.edges[ei];
                if (!lit[ei]) return;
                LitSegment g;
                g.s0 = 0, g.s1 = e.length;
                if (!clip_affine(dot(F.n, e.a) - F.d, dot(F.n, e.e), 1e-9, g.s0, g.s1)) return;
                g.s0 = std::max(0.0, g.s0 - 1e-3), g.s1 = std::min(e.length, g.s1 + 1e-3);
                // The diffracted ray reaches the face within D: the face's box within D of the lit part and, for a
                // plane wave, on the part's Keller cone (the reflection point has the receiver's Keller point).
                const Vec3 A = e.a + g.s0 * e.e, B = e.a + g.s1 * e.e;
                if (std::min(A.x, B.x) - D > F.hi.x || std::max(A.x, B.x) + D < F.lo.x || std::min(A.y, B.y) - D > F.hi.y ||
                    std::max(A.y, B.y) + D < F.lo.y || std::min(A.z, B.z) - D > F.hi.z || std::max(A.z, B.z) + D < F.lo.z)
                    return;
                LitSegment real = g;
                real.a = e.a, real.e = e.e, real.plane = c.plane, real.k = c.k_i, real.src = c.source.position;
                if (!prepare(real) || !keller_box(real, F.lo, F.hi)) return;
                g.a = mirror_point(F, e.a), g.e = mirror_dir(F.n, e.e), g.plane = c.plane, g.k = mirror_dir(F.n, c.k_i);
                g.src = mirror_point(F, c.source.position);
                g.front = &F;
                if (!prepare(g)) return;
                L.pairs.push_back({ei, f, 1});
                L.segments.push_back(g);
            });
        }
    });
    // 2. Deterministic ids: pairs sorted as the exhaustive search visits them.
    std::vector<std::pair<PairIndex::Pair, const LitSegment*>> all;
    for (const Local& L : locals)
        for (std::size_t k = 0; k < L.pairs.size(); ++k) all.push_back({L.pairs[k], &L.segments[k]});
    parallel_sort(all, c.options.threads, [](const auto& p, const auto& q) { return pair_less(p.first, q.first); });
    index->pairs.reserve(all.size());
    index->segments.reserve(all.size());
    for (const auto& p : all) index->pairs.push_back(p.first), index->segments.push_back(*p.second);
    // 3. Cells.
    tbb::enumerable_thread_specific<std::vector<std::uint64_t>> entries_local;
    parallel_for(all.size(), 256, c.options.threads, [&](std::size_t begin, std::size_t end) {
        auto& out = entries_local.local();
        for (std::size_t i = begin; i != end; ++i) register_cells(*index, *all[i].second, D, std::uint32_t(i), out);
    });
    std::vector<std::uint64_t> entries;
    for (const auto& v : entries_local) entries.insert(entries.end(), v.begin(), v.end());
    index->fill(entries, c.options.threads);
    c.pair_index = index;
}

}  // namespace

namespace {

// ---------------------------------------------------------------------------------------------------------------
// Exact chains by the image method.

/// Points P_1..P_N of the specular path through faces f_1..f_N to rx, and the triangles holding them; false when
/// the chain has no valid geometry (an image on a face's back side, a point outside its face).
bool chain_geometry(const Context& c, const std::uint32_t* f, int N, const Vec3& rx, Vec3* P, std::uint32_t* tri,
                    Vec3* kdir) {
    const auto& F = c.faces.faces;
    if (c.plane) {
        // Propagation directions k_0 = k_i, k_j = mirror of k_{j−1} in face j; back-traced from the receiver.
        kdir[0] = c.k_i;
        for (int j = 0; j < N; ++j) {
            if (dot(kdir[j], F[f[j]].n) >= -1e-12) return false;   // must arrive on the front side
            kdir[j + 1] = mirror_dir(F[f[j]].n, kdir[j]);
        }
        Vec3 target = rx;
        for (int j = N - 1; j >= 0; --j) {
            const double h = plane_height(F[f[j]], target);
            if (h <= 0) return false;
            const double t = h / dot(F[f[j]].n, kdir[j + 1]);
            if (!(t > 0)) return false;
            P[j] = target - t * kdir[j + 1];
            const std::int64_t tr = triangle_of_point(c, f[j], P[j]);
            if (tr < 0) return false;
            tri[j] = std::uint32_t(tr);
            target = P[j];
        }
        return true;
    }
    // Point source: images I_j of the source in faces f_1..f_j, each the previous one's mirror.
    Vec3 I[8];
    Vec3 img = c.source.position;
    for (int j = 0; j < N; ++j) {
        if (plane_height(F[f[j]], img) <= 0) return false;
        img = mirror_point(F[f[j]], img);
        I[j] = img;
    }
    Vec3 target = rx;
    for (int j = N - 1; j >= 0; --j) {
        const double ht = plane_height(F[f[j]], target), hi = plane_height(F[f[j]], I[j]);
        if (ht <= 0 || hi >= 0) return false;
        P[j] = I[j] + (ht == hi ? 0.0 : (-hi / (ht - hi))) * (target - I[j]);
        const std::int64_t tr = triangle_of_point(c, f[j], P[j]);
        if (tr < 0) return false;
        tri[j] = std::uint32_t(tr);
        target = P[j];
    }
    Vec3 prev = c.source.position;
    for (int j = 0; j <= N; ++j) {
        const Vec3 next = j < N ? P[j] : rx;
        kdir[j] = normalized(next - prev);
        prev = next;
    }
    return true;
}

/// Validates chain f_1..f_N and adds its geometry.
void try_chain(const Context& c, const std::uint32_t* f, int N, const Vec3& rx, std::vector<PathGeometry>& out) {
    Vec3 P[8], kdir[8];
    std::uint32_t tri[8];
    if (!chain_geometry(c, f, N, rx, P, tri, kdir)) return;
    const auto& F = c.faces.faces;
    // Reflection distance limit (horizontal, from the receiver to each point), as for first order.
    for (int j = 0; j < N; ++j)
        if (std::hypot(P[j].x - rx.x, P[j].y - rx.y) > c.options.max_reflection_distance_m) return;
    // Legs: source → P_1 → … → P_N → rx.
    if (!segment_free(c, P[N - 1], rx)) return;
    for (int j = 0; j + 1 < N; ++j)
        if (!segment_free(c, P[j], P[j + 1])) return;
    if (!source_leg_free(c, P[0])) return;
    // Geometry.
    PathGeometry& p = out.emplace_back();
    p.type = PathType::reflection;
    double len = c.plane ? c.source.range_m - dot(c.u, P[0]) : norm(P[0] - c.source.position);
    for (int j = 0; j < N; ++j) {
        add_reflection_interaction(p, c.scene, P[j], tri[j], kdir[j], kdir[j + 1], F[f[j]].n);
        len += norm((j + 1 < N ? P[j + 1] : rx) - P[j]);
    }
    p.length_m = len;
    p.direct_length_m = direct_length(c, rx);
    p.departure = kdir[0];
    p.arrival = kdir[N];
}

void enumerate_chains(const Context& c, const Vec3& rx, std::uint32_t* f, int depth, std::vector<PathGeometry>& out) {
    const int order = c.options.max_reflection_order;
    if (depth >= 2) try_chain(c, f, depth, rx, out);
    if (depth == order) return;
    for (std::uint32_t g : c.eligible) {
        if (depth > 0 && f[depth - 1] == g) continue;
        f[depth] = g;
        enumerate_chains(c, rx, f, depth + 1, out);
    }
}

// ---------------------------------------------------------------------------------------------------------------
// Diffraction.

/// Where the wave comes from, as seen by the edge: a (virtual) point source or a plane wave direction.
struct Incoming {
    bool plane;
    Vec3 point;    // point source or image
    Vec3 k;        // plane wave propagation direction
};

/// Exterior bisector of the edge (unit), to start rays off the edge.
Vec3 bisector(const Edge& e) {
    const double a = 0.5 * e.n * pi;
    return std::cos(a) * e.f0 + std::sin(a) * e.n0;
}

/// Keller diffraction point on the edge for `in` → edge → target, in closed form (double). False when it falls
/// outside the segment [0, length) or the cone is degenerate.
bool keller_point(const Edge& e, const Incoming& in, const Vec3& target, Vec3& Q) {
    const Vec3 dt = target - e.a;
    const double st = dot(dt, e.e), rt = norm(dt - st * e.e);
    double s;
    if (in.plane) {
        const double cb = dot(in.k, e.e), sb = std::sqrt(std::max(0.0, 1 - cb * cb));
        if (sb < 1e-9) return false;
        s = st - rt * cb / sb;   // unit(target − Q)·ê = k·ê (Keller cone)
    } else {
        const Vec3 ds = in.point - e.a;
        const double ss = dot(ds, e.e), rs = norm(ds - ss * e.e);
        if (rs + rt < 1e-12) return false;
        s = ss + (st - ss) * rs / (rs + rt);   // equal angles: the unfolded path is straight
    }
    if (!(s >= 0 && s < e.length)) return false;
    Q = e.a + s * e.e;
    return true;
}

/// Exactly on a shadow or reflection boundary (within 1e-9 rad) the UTD coefficient jumps by the GO field, and
/// whether the GO path was kept there (a grazing LOS ray, a specular point on the face's border) is decided by the
/// other stages. Moves φ by 1e-7 rad to the side that matches what they decided, so that GO + D stays continuous.
double settle_boundaries(const Context& c, const Edge& e, double phi, double phi_p,
                         const std::vector<PathGeometry>& out) {
    const double tol = 1e-9, nudge = 1e-7;
    bool los = false, refl0 = false, refln = false;
    const std::uint32_t f0 = c.faces.face_of_triangle[e.tri0], fn = c.faces.face_of_triangle[e.trin];
    for (const PathGeometry& p : out) {
        if (p.type == PathType::los) los = true;
        if (p.type == PathType::reflection && p.count == 1) {
            const std::uint32_t f = c.faces.face_of_triangle[p.interactions[0].triangle];
            refl0 |= f == f0;
            refln |= f == fn;
        }
    }
    if (std::abs(phi - phi_p - pi) < tol && !los) return phi + nudge;              // ISB, φ − φ' = π
    if (std::abs(phi_p - phi - pi) < tol && !los) return phi - nudge;              // ISB, φ' − φ = π
    if (std::abs(phi + phi_p - pi) < tol && !refl0) return phi + nudge;            // RSB of face 0
    if (std::abs(phi + phi_p - (2 * e.n - 1) * pi) < tol && !refln) return phi - nudge;  // RSB of face n
    return phi;
}

/// One diffraction path: optional reflection on face `fr` before (`before`) or after the edge.
void try_diffraction(const Context& c, std::uint32_t ei, const Vec3& rx, std::int64_t fr, bool before,
                     std::vector<PathGeometry>& out) {
    const Edge& e = c.edges[ei];
    const auto& F = c.faces.faces;
    Incoming in{c.plane, c.source.position, c.k_i};
    Vec3 target = rx;
    if (fr >= 0) {
        const PlanarFace& face = F[std::size_t(fr)];
        if (before) {
            if (c.plane) {
                if (dot(c.k_i, face.n) >= 0) return;
                in.k = mirror_dir(face.n, c.k_i);
            } else {
                if (plane_height(face, c.source.position) <= 0) return;
                in.point = mirror_point(face, c.source.position);
            }
        } else {
            if (plane_height(face, rx) <= 0) return;
            target = mirror_point(face, rx);
        }
    }
    Vec3 Q;
    if (!keller_point(e, in, target, Q)) return;
    // The diffracted leg, unfolded through the reflection for D-R (edge → face → receiver = edge → image), is at most
    // max_diffraction_distance_m.
    if (norm(target - Q) > c.options.max_diffraction_distance_m) return;
    // Angles in the wedge's exterior.
    const Vec3 s_in_dir = in.plane ? in.k : normalized(Q - in.point);
    const double phi_p = edge_angle(e, Q - s_in_dir);
    double phi = edge_angle(e, target);
    const double nmax = e.n * pi;
    if (!(phi_p > 1e-9 && phi_p < nmax - 1e-9) || !(phi >= 0 && phi <= nmax)) return;
    if (fr < 0) phi = settle_boundaries(c, e, phi, phi_p, out);
    const Vec3 s_out_dir = normalized(target - Q);
    // Reflection point, if any, and validation of the legs.
    const Vec3 Qo = Q + 1e-3 * bisector(e);
    Vec3 P;
    std::uint32_t ptri = 0;
    if (fr >= 0) {
        const PlanarFace& face = F[std::size_t(fr)];
        if (before) {
            // P on the face between the (real) source and Q: where the image → Q line crosses the plane.
            if (c.plane) {
                const double h = plane_height(face, Q);
                if (h <= kOwnFaceHeight_m) return;
                const double t = h / dot(face.n, in.k);
                if (!(t > 0)) return;
                P = Q - t * in.k;
            } else {
                const double hq = plane_height(face, Q), hi = plane_height(face, in.point);
                if (hq <= kOwnFaceHeight_m || hi >= 0) return;
                P = in.point + (-hi / (hq - hi)) * (Q - in.point);
            }
        } else {
            const double hq = plane_height(face, Q), ht = plane_height(face, target);
            if (hq <= kOwnFaceHeight_m || ht >= 0) return;
            P = Q + (hq / (hq - ht)) * (target - Q);
        }
        // The reflection point within max_reflection_distance_m (horizontal) of the receiver, as for reflections.
        const double px = P.x - rx.x, py = P.y - rx.y, R = c.options.max_reflection_distance_m;
        if (px * px + py * py > R * R) return;
        const std::int64_t t = triangle_of_point(c, std::uint32_t(fr), P);
        if (t < 0) return;
        ptri = std::uint32_t(t);
        // The legs nearest the receiver first (short, and at street level the most often blocked); the long leg to
        // the source last. Every leg must be free, so the order changes only the rays cast.
        if (before) {
            if (!segment_free(c, Qo, rx) || !segment_free(c, P, Qo) || !source_leg_free(c, P)) return;
        } else {
            if (!segment_free(c, P, rx) || !segment_free(c, Qo, P) || !source_leg_free(c, Qo)) return;
        }
    } else {
        if (!segment_free(c, Qo, rx) || !source_leg_free(c, Qo)) return;
    }
    // Geometry: the reflection first for R-D, the edge, then the reflection for D-R.
    PathGeometry& p = out.emplace_back();
    p.type = PathType::diffraction;
    const Vec3 k0 = c.plane ? c.k_i : normalized((fr >= 0 && before ? P : Q) - c.source.position);
    double len_q;  // path length up to Q (plane wave: relative)
    if (fr >= 0 && before) {
        add_reflection_interaction(p, c.scene, P, ptri, k0, s_in_dir, F[std::size_t(fr)].n);
        len_q = (c.plane ? c.source.range_m - dot(c.u, P) : norm(P - c.source.position)) + norm(Q - P);
    } else {
        len_q = c.plane ? c.source.range_m - dot(c.u, Q) : norm(Q - c.source.position);
    }
    const double s_out = norm(target - Q);
    GeometryInteraction& d = add_edge_interaction(p, c, ei, Q, s_in_dir, s_out_dir, phi, phi_p);
    d.length_before_m = len_q;
    d.s_in_m = c.plane ? kInf : len_q;   // unfolded distance source → Q
    d.s_out_m = s_out;
    Vec3 k_arr = s_out_dir;
    if (fr >= 0 && !before) {
        k_arr = normalized(rx - P);
        add_reflection_interaction(p, c.scene, P, ptri, s_out_dir, k_arr, F[std::size_t(fr)].n);
    }
    p.length_m = len_q + s_out;
    p.direct_length_m = direct_length(c, rx);
    p.departure = k0;
    p.arrival = k_arr;
}

}  // namespace

void build_multipath(Context& c, const std::vector<Vec3>& receivers) {
    const bool stats = std::getenv("UMBRA_TRACE_STATS") != nullptr;
    const auto t0 = std::chrono::steady_clock::now();
    auto lap = [&](const char* what, std::size_t n) {
        if (stats)
            std::fprintf(stderr, "[trace] %s: %zu (%.2f s)\n", what, n,
                         std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    };
    const auto& mesh = c.scene.mesh();
    c.faces = planar_faces(mesh);
    // A transparent face (vacuum) neither reflects nor diffracts: it is no candidate (RayScene::transparent).
    auto transparent_face = [&](const auto& F) {
        return std::all_of(F.triangles.begin(), F.triangles.end(), [&](std::uint32_t t) { return c.scene.transparent(t); });
    };
    for (std::uint32_t f = 0; f < c.faces.faces.size(); ++f)
        if (c.faces.faces[f].area >= c.options.min_face_area_m2 && !transparent_face(c.faces.faces[f]))
            c.eligible.push_back(f);
    build_face_grids(c);
    lap("planar faces", c.faces.faces.size());
    lap("eligible faces", c.eligible.size());
    if (c.options.diffraction) {
        c.edges = extract_edges(mesh, c.options.edge_min_turn_deg);
        c.edges.erase(std::remove_if(c.edges.begin(), c.edges.end(), [&](const Edge& e) {
                          return c.scene.transparent(e.tri0) || c.scene.transparent(e.trin);
                      }), c.edges.end());
        if (!c.options.terrain_edges && mesh.kind.size() == mesh.triangles.size())
            c.edges.erase(std::remove_if(c.edges.begin(), c.edges.end(), [&](const Edge& e) {
                              return mesh.kind[e.tri0] == SurfaceKind::terrain &&
                                     mesh.kind[e.trin] == SurfaceKind::terrain;
                          }), c.edges.end());
        lap("edges", c.edges.size());
    }
    using Search = TraceOptions::CandidateSearch;
    const Search search = c.options.candidate_search;
    c.exhaustive = search == Search::exhaustive || (search == Search::automatic && c.eligible.size() <= kExhaustiveFaces);
    if (receivers.empty()) return;
    if (c.options.max_reflection_order >= 2 && c.options.reflections && !c.exhaustive) {
        discover_chains(c, receivers);
        lap("candidate chains", c.chains.size());
        lap("chain index entries", c.chain_index->ids.size());
    }
    if (c.options.diffraction && search != Search::exhaustive &&
        (search == Search::indexed || c.edges.size() > kExhaustiveEdges)) {
        index_edges(c, receivers);
        lap("edge index entries", c.edge_index->ids.size());
    }
    if (c.options.diffraction && c.options.diffraction_with_reflection && c.options.reflections && !c.exhaustive) {
        index_pairs(c, receivers);
        lap("R-D / D-R candidate pairs", c.pair_index->pairs.size());
        lap("pair index entries", c.pair_index->ids.size());
    }
}

void higher_order_reflections(const Context& c, const Vec3& rx, std::vector<PathGeometry>& out) {
    if (c.exhaustive) {
        std::uint32_t f[8];
        enumerate_chains(c, rx, f, 0, out);
        return;
    }
    if (!c.chain_index) return;
    const auto [b, e] = c.chain_index->at(rx);
    for (const std::uint32_t* it = b; it != e; ++it) {
        const auto& ch = c.chains[*it];
        try_chain(c, ch.data(), int(ch.size()), rx, out);
    }
}

std::pair<const std::uint32_t*, const std::uint32_t*> edges_near(const Context& c, const Vec3& rx) {
    if (!c.edge_index) return {nullptr, nullptr};
    return c.edge_index->at(rx);
}

void diffraction_paths(const Context& c, const Vec3& rx, std::vector<PathGeometry>& out) {
    const bool with_reflection = c.options.diffraction_with_reflection && c.options.reflections;
    const bool every_face = with_reflection && c.exhaustive;
    // Indexed R-D / D-R pairs for this receiver, sorted by (edge, face, kind): merged into the edge order so that
    // the paths come in the exhaustive search's order (per edge: D, then per face R-D, D-R).
    const std::uint32_t *pb = nullptr, *pe = nullptr;
    if (with_reflection && c.pair_index) std::tie(pb, pe) = c.pair_index->at(rx);
    // A quick test on the pair's lit segment (contiguous) before the exact one: the receiver's Keller
    // point on the lit part and within the distance limit, with margins far above rounding (conservative).
    const double D = c.options.max_diffraction_distance_m;
    auto may_reach = [&](const LitSegment& g) {
        const Vec3 d = rx - g.a;
        const double st = dot(d, g.e), rt = std::sqrt(std::max(0.0, dot(d, d) - st * st));
        if (!g.plane && g.rs + rt < 1e-9) return true;   // near-degenerate: the exact test decides
        const double s = keller_s(g, st, rt), m = 1e-6 * (1 + std::abs(s) + rt);
        if (s < g.s0 - m || s > g.s1 + m) return false;
        // |Q − rx|² = (s − st)² + rt² for Q = a + s·ê.
        const double Dm = D + 1e-6 * (1 + D);
        return (s - st) * (s - st) + rt * rt <= Dm * Dm;
    };
    auto pairs_before = [&](std::uint32_t edge_end) {
        for (; pb != pe && c.pair_index->pairs[*pb].edge < edge_end; ++pb) {
            const PairIndex::Pair& q = c.pair_index->pairs[*pb];
            if (may_reach(c.pair_index->segments[*pb])) try_diffraction(c, q.edge, rx, q.face, q.after == 0, out);
        }
    };
    auto one_edge = [&](std::uint32_t ei) {
        pairs_before(ei);
        try_diffraction(c, ei, rx, -1, false, out);
        if (every_face)
            for (std::uint32_t f : c.eligible) {
                try_diffraction(c, ei, rx, f, true, out);
                try_diffraction(c, ei, rx, f, false, out);
            }
    };
    if (!c.edge_index) {
        for (std::uint32_t ei = 0; ei < c.edges.size(); ++ei) one_edge(ei);
    } else {
        const auto [b, e] = c.edge_index->at(rx);
        for (const std::uint32_t* it = b; it != e; ++it) one_edge(*it);
    }
    pairs_before(~0u);
}

}  // namespace umbra::raytrace::internal
