// Decimation by merging near-coplanar faces (thesis Algorithms 6–8):
//   1. adjacency (twin half-edges),
//   2. clusters by region growing against a least-squares (terrain: z = ax + by + c) or PCA (walls, roofs) plane,
//   3. chains: the boundary between two clusters (or a cluster and the border) as vertex paths between corners,
//      each simplified once (Douglas–Peucker) so both sides use the same vertices,
//   4. one polygon per cluster (rings from its boundary half-edges), re-triangulated by CDT; a polygon that CGAL
//      cannot triangulate as given (crossing simplified chains, pinches, folds) is redone with raw chains, then kept;
//      with a DEM, once every polygon is valid, terrain polygons are refined with their own grid nodes
//      (decimate_refine.cpp: greedy insertion, then vertex removal) until the source terrain is within the bound of
//      them everywhere (at the nodes and where their edges cross source edges: a surface bound),
//   5. the vertical error measured at every DEM node and over the whole surface (internal/surface_error.hpp: exact,
//      at the vertices of the overlay); clusters out of bound are redone with raw chains, then kept.
// Why terrain is refined rather than merged only where planar: on a DEM quantized to 1 m (Taunton) a sloped plane
// cannot hold its nodes within 3/4 of 0.5 m, so planar clustering merged only exactly flat regions (3.6x, max error
// 0.000 m); refined polygons use the whole error budget. With the bound held at the nodes only (surface_bound false)
// Taunton decimates 6.1x, but between the nodes the terrain is then up to 1.3 m off at a 0.5 m bound; the surface
// bound costs about 2.1x the triangles (bench/scene.cpp --surface-bound).
#include "umbra/base/constants.hpp"
#include "umbra/modeling/decimate.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <numeric>
#include <optional>
#include <sstream>

#include "internal/cdt.hpp"
#include "internal/decimate_refine.hpp"
#include "internal/locate.hpp"
#include "internal/scene_change.hpp"
#include "internal/surface_error.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/geometry2d.hpp"
#include "umbra/base/geometry3d.hpp"
#include "umbra/base/parallel.hpp"
#include "umbra/modeling/mesh_checks.hpp"

namespace umbra::modeling {
namespace {

constexpr std::uint32_t none = ~0u;

// 3×3 symmetric eigen-decomposition (cyclic Jacobi); returns the eigenvector of the smallest eigenvalue.
Vec3 smallest_eigenvector(double a[3][3]) {
    double v[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int sweep = 0; sweep < 50; ++sweep) {
        const double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        if (off < 1e-30) break;
        for (int p = 0; p < 2; ++p)
            for (int q = p + 1; q < 3; ++q) {
                if (std::abs(a[p][q]) < 1e-300) continue;
                const double theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
                const double t = (theta >= 0 ? 1 : -1) / (std::abs(theta) + std::sqrt(theta * theta + 1));
                const double c = 1 / std::sqrt(t * t + 1), s = t * c;
                for (int k = 0; k < 3; ++k) {
                    const double akp = a[k][p], akq = a[k][q];
                    a[k][p] = c * akp - s * akq, a[k][q] = s * akp + c * akq;
                }
                for (int k = 0; k < 3; ++k) {
                    const double apk = a[p][k], aqk = a[q][k];
                    a[p][k] = c * apk - s * aqk, a[q][k] = s * apk + c * aqk;
                }
                for (int k = 0; k < 3; ++k) {
                    const double vkp = v[k][p], vkq = v[k][q];
                    v[k][p] = c * vkp - s * vkq, v[k][q] = s * vkp + c * vkq;
                }
            }
    }
    int m = 0;
    for (int k = 1; k < 3; ++k)
        if (a[k][k] < a[m][m]) m = k;
    return Vec3{v[0][m], v[1][m], v[2][m]};
}

// A cluster's plane. Terrain: z = ref.z + a·(x − ref.x) + b·(y − ref.y) + c (vertical least squares: the error that
// the bound is about). Walls and roofs: n·(p − ref) = d (PCA: orthogonal least squares).
struct Plane {
    bool vertical = true;
    Vec3 ref;
    double a = 0, b = 0, c = 0;
    Vec3 n{0, 0, 1};
    double d = 0;
    double distance(const Vec3& p) const {
        const Vec3 q = p - ref;
        return vertical ? std::abs(q.z - (a * q.x + b * q.y + c)) : std::abs(dot(n, q) - d);
    }
    Vec3 normal() const {
        if (!vertical) return n;
        const Vec3 m{-a, -b, 1};
        return m / norm(m);
    }
};

struct Sums {
    double n = 0, x = 0, y = 0, z = 0, xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
    void add(const Vec3& p) {
        n += 1, x += p.x, y += p.y, z += p.z;
        xx += p.x * p.x, xy += p.x * p.y, xz += p.x * p.z, yy += p.y * p.y, yz += p.y * p.z, zz += p.z * p.z;
    }
};

bool fit(const Sums& s, Plane& p, const Vec3& mean_normal) {
    if (p.vertical) {
        // Normal equations [xx xy x; xy yy y; x y n] (a b c) = (xz yz z), by Cramer's rule.
        const double m[3][3] = {{s.xx, s.xy, s.x}, {s.xy, s.yy, s.y}, {s.x, s.y, s.n}};
        const double r[3] = {s.xz, s.yz, s.z};
        auto det3 = [](const double q[3][3]) {
            return q[0][0] * (q[1][1] * q[2][2] - q[1][2] * q[2][1]) - q[0][1] * (q[1][0] * q[2][2] - q[1][2] * q[2][0]) +
                   q[0][2] * (q[1][0] * q[2][1] - q[1][1] * q[2][0]);
        };
        const double det = det3(m);
        const double scale = std::max({std::abs(s.xx * s.yy * s.n), 1e-300});
        if (!(std::abs(det) > 1e-12 * scale)) return false;
        double sol[3];
        for (int k = 0; k < 3; ++k) {
            double q[3][3];
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j) q[i][j] = j == k ? r[i] : m[i][j];
            sol[k] = det3(q) / det;
        }
        p.a = sol[0], p.b = sol[1], p.c = sol[2];
        return std::isfinite(p.a) && std::isfinite(p.b) && std::isfinite(p.c);
    }
    const double mx = s.x / s.n, my = s.y / s.n, mz = s.z / s.n;
    double cov[3][3] = {{s.xx / s.n - mx * mx, s.xy / s.n - mx * my, s.xz / s.n - mx * mz},
                        {0, s.yy / s.n - my * my, s.yz / s.n - my * mz},
                        {0, 0, s.zz / s.n - mz * mz}};
    cov[1][0] = cov[0][1], cov[2][0] = cov[0][2], cov[2][1] = cov[1][2];
    Vec3 n = smallest_eigenvector(cov);
    const double len = norm(n);
    if (!(len > 0.5)) return false;
    n = n / len;
    if (dot(n, mean_normal) < 0) n = n * -1.0;
    p.n = n;
    p.d = n.x * mx + n.y * my + n.z * mz;
    return true;
}

struct Cluster {
    SurfaceKind kind;
    std::int32_t building;
    Plane plane;
    std::vector<std::uint32_t> faces;
    std::vector<std::uint32_t> chains;
    bool kept = false, raw = false, dirty = true;
    std::vector<std::array<std::uint32_t, 3>> out;  // re-triangulation (when not kept)
    std::vector<double> out_edge_err;  // refined terrain: per triangle of `out`, its edges' surface error (else empty)
    std::size_t rings = 0;
    std::size_t steiner = 0;  // grid nodes inside the polygon's triangulation (refined terrain)
    bool pending = false;     // refined terrain: rings valid, refinement still to run
    std::vector<std::vector<std::uint32_t>> ring_ids;  // refined terrain: the rings it is to run on
};

struct Chain {
    std::vector<std::uint32_t> verts;
    bool closed = false;
    std::uint32_t c1 = none, c2 = none;  // clusters on either side (c2 = none: the mesh border)
    bool raw = false;
};

// Classic Douglas–Peucker split rule: the vertex farthest from the segment (3-D distance), when farther than tol.
std::size_t farthest_beyond(const std::vector<Vec3>& V, const std::vector<std::uint32_t>& verts, std::size_t a,
                            std::size_t b, double tol) {
    double worst = -1;
    std::size_t at = a;
    for (std::size_t k = a + 1; k < b; ++k) {
        const double dist = point_segment_distance(V[verts[k]], V[verts[a]], V[verts[b]]);
        if (dist > worst) worst = dist, at = k;
    }
    return worst > tol ? at : 0;
}

// The same rule in plan (xy distance to the segment), for chains whose plan shape is kept.
std::size_t farthest_in_plan_beyond(const std::vector<Vec3>& V, const std::vector<std::uint32_t>& verts, std::size_t a,
                                    std::size_t b, double tol) {
    const Vec3 A{V[verts[a]].x, V[verts[a]].y, 0}, B{V[verts[b]].x, V[verts[b]].y, 0};
    double worst = -1;
    std::size_t at = a;
    for (std::size_t k = a + 1; k < b; ++k) {
        const double dist = point_segment_distance(Vec3{V[verts[k]].x, V[verts[k]].y, 0}, A, B);
        if (dist > worst) worst = dist, at = k;
    }
    return worst > tol ? at : 0;
}

// A polygon may touch itself at a pinch vertex of the source: two copies of one vertex at one position (facet_grid
// splits such a vertex per fan, so the source is a 2-manifold there). A CDT merges coincident points, so every corner
// there comes back with one copy's id, which would weld the fans again (a non-manifold vertex). Each corner is given
// back the copy whose ring wedge holds it: at a ring occurrence of the position, the polygon's inside is the angle
// from the outgoing ring edge counter-clockwise to the incoming one (region on the left of every ring edge), and a
// triangle's corner lies in exactly one such wedge (the corner's bisector is tested). (u, w): the projection the
// polygon was triangulated in, u × w along its outward normal.
void split_pinched_corners(const std::vector<Vec3>& V, const std::vector<std::vector<std::uint32_t>>& rings,
                           const Vec3& u, const Vec3& w, std::vector<std::array<std::uint32_t, 3>>& tris) {
    struct Occurrence {
        Vec3 p;
        std::uint32_t id, prev, next;
    };
    std::vector<Occurrence> occ;
    for (const auto& r : rings)
        for (std::size_t i = 0; i < r.size(); ++i)
            occ.push_back({V[r[i]], r[i], r[(i + r.size() - 1) % r.size()], r[(i + 1) % r.size()]});
    auto before = [](const Vec3& a, const Vec3& b) {
        return a.x < b.x || (a.x == b.x && (a.y < b.y || (a.y == b.y && a.z < b.z)));
    };
    std::sort(occ.begin(), occ.end(), [&](const Occurrence& a, const Occurrence& b) {
        return before(a.p, b.p) || (!before(b.p, a.p) && a.id < b.id);
    });
    auto proj = [&](const Vec3& p) { return Vec2{dot(p, u), dot(p, w)}; };
    auto sub = [](const Vec2& a, const Vec2& b) { return Vec2{a.x - b.x, a.y - b.y}; };
    auto angle = [](const Vec2& d) { return std::atan2(d.y, d.x); };
    auto ccw_from = [](double from, double to) {  // counter-clockwise turn from `from` to `to`, in [0, 2π)
        double a = std::fmod(to - from, 2 * umbra::pi);
        return a < 0 ? a + 2 * umbra::pi : a;
    };
    for (std::size_t g0 = 0; g0 < occ.size();) {
        std::size_t g1 = g0 + 1;
        while (g1 < occ.size() && !before(occ[g0].p, occ[g1].p) && !before(occ[g1].p, occ[g0].p)) ++g1;
        if (occ[g1 - 1].id != occ[g0].id) {  // distinct copies at one position
            const Vec2 P = proj(occ[g0].p);
            for (auto& t : tris)
                for (int k = 0; k < 3; ++k) {
                    bool copy = false;
                    for (std::size_t i = g0; i < g1; ++i) copy = copy || occ[i].id == t[k];
                    if (!copy) continue;
                    const Vec2 q = sub(proj(V[t[(k + 1) % 3]]), P), r = sub(proj(V[t[(k + 2) % 3]]), P);
                    const double lq = std::hypot(q.x, q.y), lr = std::hypot(r.x, r.y);
                    if (!(lq > 0 && lr > 0)) continue;
                    const double bisector = angle(Vec2{q.x / lq + r.x / lr, q.y / lq + r.y / lr});
                    for (std::size_t i = g0; i < g1; ++i) {
                        const double out = angle(sub(proj(V[occ[i].next]), P)), in = angle(sub(proj(V[occ[i].prev]), P));
                        const double span = ccw_from(out, in);
                        if (span > 0 && ccw_from(out, bisector) < span) {
                            t[k] = occ[i].id;
                            break;
                        }
                    }
                }
        }
        g0 = g1;
    }
}

class Decimator {
public:
    Decimator(const TriangleMesh& mesh, const DecimateOptions& o) : M(mesh), opt(o) {}

    DecimateResult run(const geo::ElevationGrid* dem) {
        DecimateResult res;
        res.triangles_before = M.triangles.size();
        m_has_dem = dem != nullptr;
        m_raw = std::make_unique<internal::TerrainLocator>(M);
        if (dem) {
            m_nodes = std::make_unique<internal::TerrainNodes>(M, *dem);
            if (opt.surface_bound) m_nodes->raw = m_raw.get();
            m_cell_m = std::max(dem->cell_dx, dem->cell_dy);
        }
        build_twins();
        grow_clusters();
        absorb_fragments();
        build_chains();
        std::vector<Node> nodes;
        if (dem) nodes = dem_nodes(*dem);
        simplify_chains();
        for (int pass = 0;; ++pass) {
            res.passes = std::size_t(pass) + 1;
            triangulate_dirty();
            assemble(res);
            const bool last = pass >= 40;
            // Clusters that fail a check are escalated once per pass however many of their nodes or triangles
            // fail (raw rings first, then source triangles), so one defect does not cost a whole terrain tile.
            std::vector<std::uint32_t> offenders;
            bool again = check_nodes(nodes, res, last, offenders);
            // The surface bound (between the nodes too), measured exactly, with or without a DEM.
            if (!again) again = check_surface(res, last, offenders);
            if (!again && !last) {
                // Chains simplified independently may cut through a neighbouring polygon: crossing triangles are
                // escalated like clusters out of bound (raw rings, then kept; the source mesh has no crossing).
                // Both checks only read the assembled mesh, so they run side by side (an exception in either is
                // re-thrown here).
                std::vector<std::pair<std::uint32_t, std::uint32_t>> crossings;
                Topology topo;
                parallel_invoke([&] { crossings = crossing_pairs(res.mesh); },
                                [&] { topo = topology_offenders(res.mesh); }, opt.threads);
                for (const auto& pr : crossings) {
                    offenders.push_back(out_cluster[pr.first]);
                    offenders.push_back(out_cluster[pr.second]);
                }
                if (offenders.empty()) {
                    for (auto t : topo.under_roof) offenders.push_back(out_cluster[t]);
                    t_junction_offenders(topo, offenders);
                }
                again = !offenders.empty();
            }
            std::sort(offenders.begin(), offenders.end());
            offenders.erase(std::unique(offenders.begin(), offenders.end()), offenders.end());
            for (auto id : offenders) escalate(id);
            if (!again || last) break;
        }
        assemble(res);
        res.polygons = clusters.size();
        for (const auto& c : clusters) {
            res.contours += c.rings;
            res.kept_polygons += c.kept ? 1 : 0;
            res.raw_boundary_polygons += (c.raw && !c.kept) ? 1 : 0;
            res.steiner_points += c.kept ? 0 : c.steiner;
        }
        res.triangles_after = res.mesh.triangles.size();
        return res;
    }

private:
    const TriangleMesh& M;
    DecimateOptions opt;
    std::vector<std::uint32_t> twin;     // per half-edge 3t+k: twin half-edge or none
    std::vector<std::uint32_t> cluster;  // per triangle
    std::vector<Cluster> clusters;
    std::vector<Chain> chains;
    std::vector<std::uint8_t> corner, kept;
    std::vector<std::uint32_t> out_cluster;  // per output triangle (assemble)
    std::vector<std::array<std::uint32_t, 3>> out_src;  // per output triangle: its source vertex ids (assemble)
    std::vector<double> out_edge_err;  // per output triangle: its edges' surface error when the refinement has it, NaN

    // The assembled mesh a check last ran on, so that the next pass re-checks only around what changed.
    struct Snapshot {
        bool valid = false;
        std::vector<std::array<std::uint32_t, 3>> src;
        std::vector<std::uint32_t> cluster;
        void take(const std::vector<std::array<std::uint32_t, 3>>& s, const std::vector<std::uint32_t>& c) {
            valid = true, src = s, cluster = c;
        }
    };
    Snapshot m_nodes_snapshot, m_surface_snapshot, m_crossing_snapshot;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> m_crossings;  // the pairs found on m_crossing_snapshot's mesh
    std::vector<double> m_node_err;          // per node: the last check's error (1e300: no terrain over it)
    std::vector<std::uint32_t> m_node_tri;   // per node: the triangle it was located in (that check's mesh)
    internal::SurfaceErrorState m_surface_state;

    // The change from a snapshot to the current assembly: assemble lists clusters in id order, so a cluster whose
    // output triangles are the same source-id triples as before kept them (in the same order); every triangle of the
    // other clusters, before and after, is marked on a plan grid (widened by 1 mm, far beyond the point-location
    // tolerance of 1e-9 in barycentric coordinates).
    internal::SceneChange change_since(const Snapshot& snap) const {
        internal::SceneChange ch;
        ch.new_of_old.assign(snap.src.size(), none);
        ch.fresh.assign(out_src.size(), 0);
        double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
        for (const auto& v : M.vertices)
            x0 = std::min(x0, v.x), y0 = std::min(y0, v.y), x1 = std::max(x1, v.x), y1 = std::max(y1, v.y);
        ch.reset_grid(x0, y0, x1, y1, 4 * m_cell_m);
        auto mark = [&](const std::array<std::uint32_t, 3>& t) {
            ch.mark_triangle(M.vertices[t[0]], M.vertices[t[1]], M.vertices[t[2]], 1e-3);
        };
        std::size_t a = 0, b = 0;
        const std::size_t na = snap.src.size(), nb = out_src.size();
        while (a < na || b < nb) {
            const std::uint32_t id = std::min(a < na ? snap.cluster[a] : none, b < nb ? out_cluster[b] : none);
            std::size_t a1 = a, b1 = b;
            while (a1 < na && snap.cluster[a1] == id) ++a1;
            while (b1 < nb && out_cluster[b1] == id) ++b1;
            const bool same = a1 - a == b1 - b && std::equal(snap.src.begin() + std::ptrdiff_t(a),
                                                             snap.src.begin() + std::ptrdiff_t(a1),
                                                             out_src.begin() + std::ptrdiff_t(b));
            if (same) {
                for (std::size_t i = 0; i < a1 - a; ++i) ch.new_of_old[a + i] = std::uint32_t(b + i);
            } else {
                for (std::size_t i = a; i < a1; ++i) mark(snap.src[i]);
                for (std::size_t i = b; i < b1; ++i) mark(out_src[i]), ch.fresh[i] = 1;
                ch.changed_triangles += (a1 - a) + (b1 - b);
            }
            a = a1, b = b1;
        }
        return ch;
    }

    // Crossing triangle pairs of the assembled mesh. After the first check, only pairs with a triangle new since the
    // last check are tested: two triangles that kept their place (same source vertices) cross now exactly when they
    // crossed then, so the earlier pairs of such triangles are carried over (at their new indexes).
    std::vector<std::pair<std::uint32_t, std::uint32_t>> crossing_pairs(const TriangleMesh& mesh) {
        std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
        if (opt.incremental_checks && m_crossing_snapshot.valid) {
            const internal::SceneChange change = change_since(m_crossing_snapshot);
            pairs = internal::crossing_triangle_pairs(mesh, &change.fresh);
            for (const auto& [p, q] : m_crossings)
                if (change.new_of_old[p] != none && change.new_of_old[q] != none)
                    pairs.emplace_back(change.new_of_old[p], change.new_of_old[q]);
        } else {
            pairs = internal::crossing_triangle_pairs(mesh);
        }
        m_crossing_snapshot.take(out_src, out_cluster);
        m_crossings = pairs;
        return pairs;
    }

    // Vertices of a cluster stay this close to its plane. With 3/4 of the bound, a re-triangulated polygon may depart
    // from a node by up to 1.5 times the bound: such clusters are found by measuring and escalated (raw rings, then
    // kept), so the bound holds where a DEM is given; without a DEM half the bound is used (guaranteed by
    // construction: boundary and nodes within b/2 of one plane are within b of each other).
    double plane_tolerance() const { return (m_has_dem ? 0.75 : 0.5) * opt.max_vertical_error_m; }
    bool m_has_dem = false;
    // With a DEM, terrain polygons are refined (decimate_refine.cpp): their clusters grow by angle only, since the
    // bound does not depend on the cluster being planar, and it is met by inserting grid nodes.
    std::unique_ptr<internal::TerrainNodes> m_nodes;
    std::unique_ptr<internal::TerrainLocator> m_raw;  // the source terrain's triangles
    double m_cell_m = 1;
    bool refined(SurfaceKind kind) const { return m_nodes && kind == SurfaceKind::terrain; }
    // The plane tolerance a cluster of this kind grows with (infinite: angle only).
    double growth_tolerance(SurfaceKind kind) const {
        if (refined(kind)) return std::numeric_limits<double>::infinity();
        return kind == SurfaceKind::terrain ? plane_tolerance() : std::min(plane_tolerance(), 1e-3);
    }

    std::uint32_t vert(std::uint32_t he) const { return M.triangles[he / 3][he % 3]; }
    std::uint32_t vert_next(std::uint32_t he) const { return M.triangles[he / 3][(he % 3 + 1) % 3]; }

    // Half-edges bucketed by their smaller vertex (a counting sort: linear in the half-edges, where a sort of all 3n
    // keys is not), then matched within each bucket by the larger one. Same pairs as a full sort by (edge, half-edge):
    // buckets are filled in half-edge order and sorted stably.
    void build_twins() {
        const std::size_t nt = M.triangles.size(), nv = M.vertices.size();
        auto lo_of = [&](std::uint32_t he) { return std::min(vert(he), vert_next(he)); };
        auto hi_of = [&](std::uint32_t he) { return std::max(vert(he), vert_next(he)); };
        std::vector<std::uint32_t> start(nv + 1, 0);
        for (std::uint32_t he = 0; he < 3 * nt; ++he) ++start[lo_of(he) + 1];
        for (std::size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
        std::vector<std::uint32_t> items(3 * nt), fill(start.begin(), start.end() - 1);
        for (std::uint32_t he = 0; he < 3 * nt; ++he) items[fill[lo_of(he)]++] = he;
        twin.assign(3 * nt, none);
        corner.assign(nv, 0);
        for (std::size_t v = 0; v < nv; ++v) {
            const auto b = items.begin() + start[v], e = items.begin() + start[v + 1];
            std::stable_sort(b, e, [&](std::uint32_t x, std::uint32_t y) { return hi_of(x) < hi_of(y); });
            for (auto i = b; i != e;) {
                auto j = i;
                while (j != e && hi_of(*j) == hi_of(*i)) ++j;
                if (j - i == 2 && vert(*i) != vert(*(i + 1))) {
                    twin[*i] = *(i + 1);
                    twin[*(i + 1)] = *i;
                } else if (j - i != 1) {
                    // Non-manifold or inconsistently oriented edge: its ends are corners (never simplified away).
                    corner[v] = corner[hi_of(*i)] = 1;
                }
                i = j;
            }
        }
    }

    // Thesis Algorithm 6: breadth-first region growing from each unassigned face, the plane refitted each time the
    // cluster doubles (and the refit kept only if every cluster vertex is still within tolerance).
    void grow_clusters() {
        const std::size_t nt = M.triangles.size();
        cluster.assign(nt, none);
        const double cos_max = std::cos(std::max(1e-4, opt.merge_grade * 45.0) * umbra::pi / 180.0);
        std::vector<std::uint32_t> queue;
        for (std::uint32_t seed = 0; seed < nt; ++seed) {
            if (cluster[seed] != none) continue;
            const std::uint32_t id = std::uint32_t(clusters.size());
            clusters.push_back(
                Cluster{M.kind[seed], M.building[seed], {}, {}, {}, false, false, true, {}, {}, 0, 0, false, {}});
            Cluster& C = clusters.back();
            cluster[seed] = id;
            C.faces.push_back(seed);
            const Vec3 n0 = M.normal(seed);
            if (!(norm(n0) > 0.5)) {  // degenerate face: a cluster of its own, kept as is
                C.kept = true;
                continue;
            }
            const auto& st = M.triangles[seed];
            // Walls and roofs merge only within one plane (1 mm, 0.01°): footprint corners stay exact, so the
            // decimated buildings keep their outlines and no terrain creeps under a footprint.
            const bool flat_only = C.kind != SurfaceKind::terrain;
            const double ftol = growth_tolerance(C.kind);
            const bool by_angle = refined(C.kind);
            const std::uint64_t seed_tile = by_angle ? tile_of(seed) : 0;
            const double fcos = flat_only ? std::cos(0.01 * umbra::pi / 180.0) : cos_max;
            Plane& P = C.plane;
            P.ref = M.vertices[st[0]];
            P.vertical = M.kind[seed] == SurfaceKind::terrain && n0.z > 1e-3;
            if (P.vertical) P.a = -n0.x / n0.z, P.b = -n0.y / n0.z, P.c = 0;
            else P.n = n0, P.d = 0;
            Sums sums;
            Vec3 normal_sum = n0 * M.area(seed);
            for (auto v : st) sums.add(M.vertices[v] - P.ref);
            bool refit = true;
            std::size_t next_refit = 4;
            Vec3 pn = P.normal();
            queue.assign(1, seed);
            for (std::size_t qi = 0; qi < queue.size(); ++qi) {
                const std::uint32_t f = queue[qi];
                for (std::uint32_t k = 0; k < 3; ++k) {
                    const std::uint32_t h = twin[3 * f + k];
                    if (h == none) continue;
                    const std::uint32_t g = h / 3;
                    if (cluster[g] != none || M.kind[g] != C.kind || M.building[g] != C.building) continue;
                    if (by_angle && tile_of(g) != seed_tile) continue;
                    const Vec3 ng = M.normal(g);
                    if (dot(ng, pn) < fcos) continue;
                    const auto& gt = M.triangles[g];
                    if (!by_angle && (P.distance(M.vertices[gt[0]]) > ftol || P.distance(M.vertices[gt[1]]) > ftol ||
                                      P.distance(M.vertices[gt[2]]) > ftol))
                        continue;
                    cluster[g] = id;
                    C.faces.push_back(g);
                    queue.push_back(g);
                    for (auto v : gt) sums.add(M.vertices[v] - P.ref);
                    normal_sum = normal_sum + ng * M.area(g);
                    if (refit && C.faces.size() >= next_refit) {
                        next_refit *= 2;
                        Plane Q = P;
                        bool ok = fit(sums, Q, normal_sum);
                        for (std::size_t i = 0; ok && !by_angle && i < C.faces.size(); ++i)
                            for (auto v : M.triangles[C.faces[i]]) ok = ok && Q.distance(M.vertices[v]) <= ftol;
                        if (ok) P = Q, pn = P.normal();
                        else refit = false;
                    }
                }
            }
        }
    }

    // Region growing leaves fragments of one to a few faces between large clusters. A fragment face whose vertices
    // are all within tolerance of an adjacent large cluster's plane moves into it (the plane is not refitted, so the
    // cluster's invariant holds); emptied clusters are dropped and the ids compacted.
    void absorb_fragments() {
        const double tol = growth_tolerance(SurfaceKind::terrain);
        // Refined terrain: the bound does not depend on a cluster's shape, so fragments up to 32 faces join a
        // neighbour (fewer chains, fewer polygons).
        const std::size_t small = m_nodes ? fragment_faces() : 4;
        for (int round = 0; round < 3; ++round) {
            bool moved = false;
            for (std::uint32_t id = 0; id < clusters.size(); ++id) {
                Cluster& C = clusters[id];
                if (C.faces.size() >= small || C.kept || C.kind != SurfaceKind::terrain) continue;
                for (std::size_t i = 0; i < C.faces.size();) {
                    const std::uint32_t f = C.faces[i];
                    std::uint32_t target = none;
                    for (std::uint32_t k = 0; k < 3 && target == none; ++k) {
                        const std::uint32_t h = twin[3 * f + k];
                        if (h == none) continue;
                        const std::uint32_t c = cluster[h / 3];
                        const Cluster& D = clusters[c];
                        if (c == id || D.faces.size() < small || D.kept || D.kind != C.kind || D.building != C.building)
                            continue;
                        bool ok = dot(M.normal(f), D.plane.normal()) > 0;
                        for (auto v : M.triangles[f]) ok = ok && D.plane.distance(M.vertices[v]) <= tol;
                        if (ok) target = c;
                    }
                    if (target == none) {
                        ++i;
                        continue;
                    }
                    clusters[target].faces.push_back(f);
                    cluster[f] = target;
                    C.faces[i] = C.faces.back();
                    C.faces.pop_back();
                    moved = true;
                }
            }
            if (!moved) break;
        }
        std::vector<std::uint32_t> remap(clusters.size(), none);
        std::vector<Cluster> kept_clusters;
        for (std::uint32_t id = 0; id < clusters.size(); ++id) {
            if (clusters[id].faces.empty()) continue;
            remap[id] = std::uint32_t(kept_clusters.size());
            kept_clusters.push_back(std::move(clusters[id]));
        }
        clusters = std::move(kept_clusters);
        for (auto& c : cluster) c = remap[c];
    }

    // Chains: the boundary edges between clusters (and along the border), split at corner vertices (boundary degree
    // ≠ 2, or where the pair of clusters changes).
    void build_chains() {
        const std::size_t nv = M.vertices.size();
        struct Edge {
            std::uint32_t a, b, c1, c2;
        };
        std::vector<Edge> edges;
        for (std::uint32_t he = 0; he < twin.size(); ++he) {
            const std::uint32_t t = he / 3, o = twin[he];
            if (o != none && cluster[o / 3] == cluster[t]) continue;
            if (o != none && o < he) continue;  // each shared edge once
            const std::uint32_t c1 = cluster[t], c2 = o == none ? none : cluster[o / 3];
            edges.push_back({vert(he), vert_next(he), std::min(c1, c2), std::max(c1, c2)});
        }
        std::vector<std::uint32_t> start(nv + 1, 0);
        for (const auto& e : edges) ++start[e.a + 1], ++start[e.b + 1];
        for (std::size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
        std::vector<std::uint32_t> inc(start.back()), fill(start.begin(), start.end() - 1);
        for (std::uint32_t i = 0; i < edges.size(); ++i) inc[fill[edges[i].a]++] = i, inc[fill[edges[i].b]++] = i;
        for (std::size_t v = 0; v < nv; ++v) {
            const std::uint32_t deg = start[v + 1] - start[v];
            if (deg == 0) continue;
            if (deg != 2) corner[v] = 1;
            else {
                const Edge &e = edges[inc[start[v]]], &f = edges[inc[start[v] + 1]];
                if (e.c1 != f.c1 || e.c2 != f.c2) corner[v] = 1;
            }
        }
        std::vector<std::uint8_t> used(edges.size(), 0);
        auto walk = [&](std::uint32_t v, std::uint32_t e, bool closed) {
            Chain ch;
            ch.c1 = edges[e].c1, ch.c2 = edges[e].c2, ch.closed = closed;
            ch.verts.push_back(v);
            std::uint32_t cur = v;
            while (true) {
                used[e] = 1;
                const std::uint32_t w = edges[e].a == cur ? edges[e].b : edges[e].a;
                if (closed && w == v) break;
                ch.verts.push_back(w);
                if (corner[w]) break;
                const std::uint32_t e0 = inc[start[w]], e1 = inc[start[w] + 1];
                e = e0 == e ? e1 : e0;
                cur = w;
                if (used[e]) break;
            }
            const std::uint32_t id = std::uint32_t(chains.size());
            clusters[ch.c1].chains.push_back(id);
            if (ch.c2 != none) clusters[ch.c2].chains.push_back(id);
            chains.push_back(std::move(ch));
        };
        for (std::uint32_t v = 0; v < nv; ++v)
            if (corner[v])
                for (std::uint32_t k = start[v]; k < start[v + 1]; ++k)
                    if (!used[inc[k]]) walk(v, inc[k], false);
        for (std::uint32_t i = 0; i < edges.size(); ++i)
            if (!used[i]) walk(edges[i].a, i, true);
    }

    void simplify_chains() {
        kept.assign(M.vertices.size(), 0);
        for (std::size_t v = 0; v < kept.size(); ++v) kept[v] = corner[v];
        const double tol = plane_tolerance();
        std::vector<std::uint8_t> keep;
        for (auto& ch : chains) {
            const std::size_t n = ch.verts.size();
            keep.assign(n, ch.raw ? 1 : 0);
            const bool terrain = refined(clusters[ch.c1].kind) && (ch.c2 == none || refined(clusters[ch.c2].kind));
            // Along the mesh border (grid edge, void rims) the plan shape is kept: cutting a corner would leave
            // nodes uncovered or lay terrain over a void; only collinear vertices go.
            const double plan_tol = ch.c2 == none ? 1e-9 : terrain_chain_cells() * m_cell_m;
            const std::vector<std::uint32_t>* vs = &ch.verts;
            // A chain between refined terrain and a wall (a footprint's base): the 3-D rule, and the surface bound
            // along the segment, which the terrain polygon keeps as a ring edge (else the whole polygon would have to
            // take its rings unsimplified).
            const bool footprint_base =
                refined(clusters[ch.c1].kind) || (ch.c2 != none && refined(clusters[ch.c2].kind));
            const bool beside_terrain = opt.surface_bound && footprint_base;
            auto split = [&](std::size_t a, std::size_t b) {
                if (terrain) return terrain_split(*vs, a, b, plan_tol);
                std::size_t at = farthest_beyond(M.vertices, *vs, a, b, tol);
                // A footprint's base keeps its plan shape, as the border does: a wall is planar to 1 mm only, so a
                // base vertex within the 3-D tolerance can still be off the segment in plan, and dropping it left a
                // sliver of source terrain uncovered (or laid terrain under the wall). Only collinear vertices go.
                // (Each such vertex made its whole terrain tile escalate: raw rings, the neighbouring tiles refined
                // again, and on the benchmark town tiles of 130k faces kept as their source triangles.)
                if (at == 0 && footprint_base) at = farthest_in_plan_beyond(M.vertices, *vs, a, b, 1e-9);
                if (at == 0 && beside_terrain && b > a + 1 &&
                    !(internal::segment_vertical_error(*m_raw, M.vertices[(*vs)[a]], M.vertices[(*vs)[b]],
                                                       opt.max_vertical_error_m)
                          .err <= opt.max_vertical_error_m))
                    at = (a + b) / 2;
                return at;
            };
            if (!ch.raw) {
                if (!ch.closed) {
                    keep[0] = keep[n - 1] = 1;
                    douglas_peucker(0, n - 1, keep, split);
                } else {
                    std::size_t far = 0;
                    double best = -1;
                    for (std::size_t k = 1; k < n; ++k) {
                        const double d = norm(M.vertices[ch.verts[k]] - M.vertices[ch.verts[0]]);
                        if (d > best) best = d, far = k;
                    }
                    std::vector<std::uint32_t> loop = ch.verts;
                    loop.push_back(ch.verts[0]);
                    keep.push_back(0);
                    keep[0] = keep[far] = 1;
                    vs = &loop;
                    douglas_peucker(0, far, keep, split);
                    douglas_peucker(far, n, keep, split);
                    keep.pop_back();
                    if (std::count(keep.begin(), keep.end(), 1) < 3) std::fill(keep.begin(), keep.end(), 1);
                }
            }
            for (std::size_t k = 0; k < n; ++k)
                if (keep[k]) kept[ch.verts[k]] = 1;
        }
    }

    // Split rule for a chain between two refined terrain polygons (or one and the border). The chain is a staircase
    // of grid edges, so the plain 3-D rule at 3/4 of the bound would keep nearly every step. Here a segment may
    // replace the span when every vertex of the span is within xy_tol of it in plan and within
    // the bound of its height there (the refinement inserts what the polygons then need), and the source terrain is
    // within the bound all along the segment (the surface bound on an edge both polygons share, where neither may
    // insert a point). Otherwise the span is split at the vertex of largest deviation (in units of those tolerances).
    std::size_t terrain_split(const std::vector<std::uint32_t>& verts, std::size_t a, std::size_t b,
                              double xy_tol) const {
        const Vec3 &A = M.vertices[verts[a]], &B = M.vertices[verts[b]];
        const double bound = opt.max_vertical_error_m;
        const double dx = B.x - A.x, dy = B.y - A.y, l2 = dx * dx + dy * dy;
        double worst = -1;
        std::size_t at = a + 1;
        for (std::size_t k = a + 1; k < b; ++k) {
            const Vec3& P = M.vertices[verts[k]];
            const double t = l2 > 0 ? std::clamp(((P.x - A.x) * dx + (P.y - A.y) * dy) / l2, 0.0, 1.0) : 0.0;
            const double plan = std::hypot(P.x - (A.x + t * dx), P.y - (A.y + t * dy));
            const double vertical = std::abs(P.z - (A.z + t * (B.z - A.z)));
            const double dev = std::max(plan / xy_tol, vertical / bound);
            if (dev > worst) worst = dev, at = k;
        }
        // The segment is an edge both polygons keep: the source terrain must be within the bound along it (at every
        // source edge it crosses and source vertex it passes, grid nodes on it included).
        if (worst > 1) return at;
        if (opt.surface_bound ? !(internal::segment_vertical_error(*m_raw, A, B, bound).err <= bound)
                              : !nodes_on_segment_within(A, B))
            return at;
        return 0;
    }

    // Node bound only (DecimateOptions::surface_bound false): true when every grid node (with a source terrain
    // vertex) lying on segment A–B in plan is within the bound of the segment's height there.
    bool nodes_on_segment_within(const Vec3& A, const Vec3& B) const {
        const internal::TerrainNodes& N = *m_nodes;
        const double bound = opt.max_vertical_error_m, eps = 1e-7;
        const double dx = B.x - A.x, dy = B.y - A.y;
        auto check = [&](int c, int r, double t) {
            const std::uint32_t v = N.vertex[N.grid->index(c, r)];
            return v == none || std::abs(A.z + t * (B.z - A.z) - M.vertices[v].z) <= bound;
        };
        // Walk the segment along its major axis (columns when it runs more east–west, rows otherwise), one node
        // line at a time, and take the nodes of the minor axis within eps of the segment on that line.
        const bool along_x = std::abs(dx) >= std::abs(dy);
        if (along_x && dx == 0) return true;  // a point
        auto nodes_in = [&](bool cols, double lo, double hi, int& i0, int& i1) {
            if (cols) N.cols_in(lo, hi, i0, i1);
            else N.rows_in(lo, hi, i0, i1);
        };
        const double a0 = along_x ? A.x : A.y, b0 = along_x ? B.x : B.y, d0 = along_x ? dx : dy;
        const double a1 = along_x ? A.y : A.x, d1 = along_x ? dy : dx;
        int i0, i1;
        nodes_in(along_x, std::min(a0, b0), std::max(a0, b0), i0, i1);
        for (int i = i0; i <= i1; ++i) {
            const double t = ((along_x ? N.x(i) : N.y(i)) - a0) / d0, m = a1 + t * d1;
            int j0, j1;
            nodes_in(!along_x, m - eps, m + eps, j0, j1);
            for (int j = j0; j <= j1; ++j)
                if (!(along_x ? check(i, j, t) : check(j, i, t))) return false;
        }
        return true;
    }


    // Refined terrain clusters stay within tiles of refine_tile_cells() × refine_tile_cells() grid cells, fixed by the
    // grid (not by the thread count), so that refine_pending has several polygons of similar size to spread over the
    // cores; the tile borders are straight chains, which simplify to a few vertices.
    std::uint64_t tile_of(std::uint32_t t) const {
        const auto& tri = M.triangles[t];
        const Vec3 c = (M.vertices[tri[0]] + M.vertices[tri[1]] + M.vertices[tri[2]]) / 3.0;
        const geo::ElevationGrid& g = *m_nodes->grid;
        const double tile = refine_tile_cells();
        const auto i = std::int64_t(std::floor((c.x + M.origin.x - g.origin_x) / g.cell_dx / tile));
        const auto j = std::int64_t(std::floor((g.origin_y - (c.y + M.origin.y)) / g.cell_dy / tile));
        return (std::uint64_t(std::uint32_t(i)) << 32) | std::uint32_t(j);
    }
    // Chosen on Taunton at 0.5 m (bench --decimation, fragments of 4 faces): tiles of 128 / 256 / 512 cells give
    // 274.7k / 272.7k / 271.3k joined triangles, for CPU time in the ratio 1 : 1.17 : 1.30 (larger polygons refine
    // more slowly); a plan tolerance of 0.5 / 1 / 2 cells 286.9k / 272.7k / 272.7k triangles; fragments of 32 faces
    // 271.6k (bare terrain: 167 → 21 polygons).
    static double refine_tile_cells() { return 256; }
    static double terrain_chain_cells() { return 1.0; }
    static std::size_t fragment_faces() { return 32; }

    void make_raw(std::uint32_t c) {
        Cluster& C = clusters[c];
        C.raw = true;
        C.dirty = true;
        for (auto id : C.chains) {
            Chain& ch = chains[id];
            if (ch.raw) continue;
            ch.raw = true;
            for (auto v : ch.verts) kept[v] = 1;
            clusters[ch.c1].dirty = true;
            if (ch.c2 != none) clusters[ch.c2].dirty = true;
        }
    }

    // Thesis Algorithms 7–8 for one cluster: rings from the boundary half-edges (region on their left), reduced to the
    // kept vertices, projected on the cluster's plane and triangulated (CDT, no Steiner point). False when the polygon
    // is pinched, folded or its simplified rings cross.
    bool triangulate(Cluster& C, std::uint32_t id) {
        C.out.clear();
        C.out_edge_err.clear();
        C.rings = 0;
        // Boundary half-edges of the cluster; the one after h is found by turning around h's end vertex inside the
        // cluster, so a polygon that touches itself in a vertex (a pinch) still gives simple rings.
        auto is_boundary = [&](std::uint32_t he) {
            const std::uint32_t o = twin[he];
            return o == none || cluster[o / 3] != id;
        };
        auto next_of = [](std::uint32_t he) { return 3 * (he / 3) + (he % 3 + 1) % 3; };
        std::vector<std::uint32_t> boundary;
        for (auto f : C.faces)
            for (std::uint32_t k = 0; k < 3; ++k)
                if (is_boundary(3 * f + k)) boundary.push_back(3 * f + k);
        std::sort(boundary.begin(), boundary.end());
        std::vector<std::uint8_t> done(boundary.size(), 0);
        auto index_of = [&](std::uint32_t he) {
            return std::size_t(std::lower_bound(boundary.begin(), boundary.end(), he) - boundary.begin());
        };
        std::vector<std::vector<std::uint32_t>> rings;
        for (std::size_t i = 0; i < boundary.size(); ++i) {
            if (done[i]) continue;
            std::vector<std::uint32_t> ring;
            std::uint32_t he = boundary[i];
            for (std::size_t guard = 0; guard <= boundary.size(); ++guard) {
                const std::size_t k = index_of(he);
                if (k >= boundary.size() || boundary[k] != he) return false;
                if (done[k]) break;
                done[k] = 1;
                if (kept[vert(he)]) ring.push_back(vert(he));
                std::uint32_t h = next_of(he);
                for (int turn = 0; !is_boundary(h); ++turn) {
                    if (turn > 1000) return false;
                    h = next_of(twin[h]);
                }
                he = h;
            }
            if (he != boundary[i]) return false;
            if (ring.size() < 3) return false;
            rings.push_back(std::move(ring));
        }
        C.rings = rings.size();
        // Projection: xy for terrain and roofs (heights are what matters there), the best plane for walls, with
        // u × v = outward normal so that rings keep their orientation.
        const Vec3 n = C.plane.normal();
        const bool xy = C.kind != SurfaceKind::wall && n.z > 0.2;
        Vec3 u{1, 0, 0}, w{0, 1, 0};
        if (!xy) {
            const Vec3 axis = std::abs(n.z) < 0.9 ? Vec3{0, 0, 1} : Vec3{1, 0, 0};
            u = cross(n, axis);
            u = u / norm(u);
            u = u * -1.0;
            w = cross(n, u);
        }
        const Vec3 up = xy ? Vec3{0, 0, 1} : n;
        std::vector<Vec2> pts;
        std::vector<std::uint32_t> ids;
        std::vector<std::array<std::uint32_t, 2>> cons;
        double ring_area = 0;
        Ring projected;
        for (const auto& r : rings) {
            const std::uint32_t first = std::uint32_t(pts.size());
            projected.clear();
            for (std::size_t i = 0; i < r.size(); ++i) {
                const Vec3 p = M.vertices[r[i]];
                projected.push_back(Vec2{dot(p, u), dot(p, w)});
                ids.push_back(r[i]);
                cons.push_back({first + std::uint32_t(i), first + std::uint32_t((i + 1) % r.size())});
            }
            pts.insert(pts.end(), projected.begin(), projected.end());
            ring_area += signed_area(projected);
        }
        if (!(ring_area > 0)) return false;
        const internal::CdtResult cdt = internal::constrained_delaunay(pts, cons);
        if (cdt.added_vertices) return false;
        double tri_area = 0;
        for (const auto& t : cdt.triangles) {
            if (t.nesting % 2 != 1) continue;
            const std::array<std::uint32_t, 3> tri{ids[t.v[0]], ids[t.v[1]], ids[t.v[2]]};
            const Vec3 a = M.vertices[tri[0]], b = M.vertices[tri[1]], c = M.vertices[tri[2]];
            const Vec3 nn = cross(b - a, c - a);
            if (!(dot(nn, up) > 1e-12 * dot(nn, nn))) return false;  // folded over the projection
            tri_area += 0.5 * orient(pts[t.v[0]], pts[t.v[1]], pts[t.v[2]]);
            C.out.push_back(tri);
        }
        // The triangles must tile the polygon: same area (rings crossing or nested wrongly fail this), and without a
        // pinch exactly n + 2h − 2 of them.
        if (std::abs(tri_area - ring_area) > 1e-9 * ring_area + 1e-12) return false;
        if (!(cdt.merged_points || C.out.size() == pts.size() + 2 * (rings.size() - 1) - 2)) return false;
        split_pinched_corners(M.vertices, rings, u, w, C.out);
        C.steiner = 0;
        C.pending = refined(C.kind);
        // A pinched polygon (a ring vertex twice) is fine for the refinement: its CDT merges the repeated vertex too.
        if (C.pending) C.ring_ids = std::move(rings);
        return true;
    }

    // Refines the pending terrain polygons (decimate_refine.cpp) in parallel, one task each, listed largest first so
    // the long ones start early: each polygon is refined on its own from its own rings and writes only its own
    // cluster, so the result does not depend on the thread count or the order. Returns the clusters whose refinement
    // failed (a node out of bound on a ring edge).
    std::vector<std::uint32_t> refine_pending() {
        std::vector<std::uint32_t> todo;
        for (std::uint32_t id = 0; id < clusters.size(); ++id)
            if (clusters[id].pending) todo.push_back(id);
        std::stable_sort(todo.begin(), todo.end(), [&](std::uint32_t a, std::uint32_t b) {
            return clusters[a].faces.size() > clusters[b].faces.size();
        });
        std::vector<std::uint8_t> ok(todo.size(), 0);
        parallel_for_each_index(todo.size(), opt.threads, [&](std::size_t i) {
            Cluster& C = clusters[todo[i]];
            internal::RefineStats stats;
            ok[i] = internal::refine_terrain_polygon(M.vertices, C.ring_ids, *m_nodes, opt.max_vertical_error_m, C.out,
                                                     stats, m_nodes->raw ? &C.out_edge_err : nullptr);
            if (!ok[i]) C.out_edge_err.clear();
            C.steiner = stats.inserted - stats.removed;
            if (ok[i]) split_pinched_corners(M.vertices, C.ring_ids, Vec3{1, 0, 0}, Vec3{0, 1, 0}, C.out);
        });
        std::vector<std::uint32_t> failed;
        for (std::size_t i = 0; i < todo.size(); ++i) {
            Cluster& C = clusters[todo[i]];
            C.pending = false;
            C.ring_ids.clear();
            C.ring_ids.shrink_to_fit();
            if (!ok[i]) failed.push_back(todo[i]);
        }
        return failed;
    }

    void triangulate_dirty() {
        for (int round = 0; round < 64; ++round) {
            bool any = false;
            for (std::uint32_t id = 0; id < clusters.size(); ++id) {
                Cluster& C = clusters[id];
                if (!C.dirty) continue;
                C.dirty = false;
                any = true;
                if (C.kept) continue;
                if (C.faces.size() == 1 && C.chains.empty()) {
                    C.kept = true;
                    continue;
                }
                C.pending = false;
                if (triangulate(C, id)) continue;
                if (!C.raw) {
                    make_raw(id);
                } else {
                    C.kept = true;
                }
            }
            if (any) continue;
            // Every polygon is valid: refine terrain now (a polygon made raw because of a neighbour would otherwise be
            // refined twice).
            const std::vector<std::uint32_t> failed = refine_pending();
            if (failed.empty()) return;
            for (auto id : failed) escalate(id);
        }
    }

    struct Node {
        double x, y, h;
        std::uint32_t source_cluster;
    };

    std::vector<Node> dem_nodes(const geo::ElevationGrid& g) const {
        const internal::TerrainLocator& loc = *m_raw;
        std::vector<std::vector<Node>> per_row(std::size_t(g.rows));
        parallel_for(per_row.size(), 16, opt.threads, [&](std::size_t r0, std::size_t r1) {
            for (std::size_t r = r0; r < r1; ++r)
                for (int c = 0; c < g.cols; ++c) {
                    if (!g.is_valid(c, int(r))) continue;
                    const double x = g.node_x(c) - M.origin.x, y = g.node_y(int(r)) - M.origin.y;
                    std::uint32_t t;
                    double z;
                    if (!loc.locate(x, y, t, z)) continue;  // under a building or in a void
                    per_row[r].push_back({x, y, g.height_m[g.index(c, int(r))], cluster[t]});
                }
        });
        std::vector<Node> nodes;
        for (const auto& row : per_row) nodes.insert(nodes.end(), row.begin(), row.end());
        return nodes;
    }

    // Final checks on the assembled mesh (independently simplified chains can still pass through another polygon's
    // vertex, or pull terrain over a footprint): T-junctions (check_mesh) and terrain triangles whose centroid lies
    // under a roof (read-only: runs beside the crossing check).
    struct Topology {
        std::vector<std::array<std::uint32_t, 3>> t_junctions;  // output vertex, and the edge it lies on
        std::vector<std::uint32_t> under_roof;                  // output terrain triangles
        std::vector<std::vector<std::uint32_t>> star;           // per output vertex of a T-junction: its triangles
        std::vector<std::uint32_t> star_of;                     // per output vertex: index in `star`, or none
    };
    static Topology topology_offenders(const TriangleMesh& mesh) {
        Topology out;
        const MeshReport rep = check_mesh(mesh);
        out.t_junctions = rep.t_junction_list;
        if (!out.t_junctions.empty()) {
            out.star_of.assign(mesh.vertices.size(), none);
            for (const auto& tj : out.t_junctions)
                for (auto v : tj)
                    if (out.star_of[v] == none) out.star_of[v] = std::uint32_t(out.star.size()), out.star.emplace_back();
            for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
                for (auto v : mesh.triangles[t])
                    if (out.star_of[v] != none) {
                        auto& st = out.star[out.star_of[v]];
                        if (st.empty() || st.back() != t) st.push_back(std::uint32_t(t));
                    }
        }
        std::vector<std::uint32_t>& under = out.under_roof;
        internal::TerrainLocator roofs(mesh, SurfaceKind::roof);
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
            if (mesh.kind[t] != SurfaceKind::terrain) continue;
            const auto& tri = mesh.triangles[t];
            const Vec3 c = (mesh.vertices[tri[0]] + mesh.vertices[tri[1]] + mesh.vertices[tri[2]]) / 3.0;
            std::uint32_t rt;
            double z;
            if (roofs.locate(c.x, c.y, rt, z)) under.push_back(std::uint32_t(t));
        }
        return out;
    }

    // Per T-junction, the smallest cluster (fewest source faces, then lowest id) around it that is not kept yet:
    // its vertex and its edge's ends are on the clusters' shared chains, so taking one side's rings raw (then its
    // source triangles) puts the missing vertex on both sides. The small side first: a footprint detail of a few mm
    // between a wall and a terrain tile otherwise escalated the whole tile (~130k source faces kept).
    void t_junction_offenders(const Topology& topo, std::vector<std::uint32_t>& offenders) const {
        std::vector<std::uint32_t> around;
        for (const auto& tj : topo.t_junctions) {
            around.clear();
            for (auto v : tj)
                for (auto t : topo.star[topo.star_of[v]]) around.push_back(out_cluster[t]);
            std::uint32_t best = none;
            for (auto c : around) {
                if (clusters[c].kept) continue;
                if (best == none || clusters[c].faces.size() < clusters[best].faces.size() ||
                    (clusters[c].faces.size() == clusters[best].faces.size() && c < best))
                    best = c;
            }
            if (best != none) offenders.push_back(best);
        }
    }

    // A cluster out of bound: first its rings are taken unsimplified (its region is then exactly the cluster's), then
    // its source triangles are kept (exact).
    void escalate(std::uint32_t id) {
        Cluster& C = clusters[id];
        if (!C.raw) make_raw(id);
        else if (!C.kept) C.kept = true, C.dirty = true;
    }

    // The surface bound: every point of the source terrain within the bound of the decimated terrain over it
    // (internal/surface_error.hpp: exact, at the vertices of the overlay). Returns true when it fails somewhere; the
    // clusters of the decimated triangles out of bound, and of the source triangles at a source vertex left
    // uncovered, are added to `offenders`.
    bool check_surface(DecimateResult& res, bool final_pass, std::vector<std::uint32_t>& offenders) {
        std::vector<double> per_triangle;
        std::optional<internal::SceneChange> change;
        if (opt.incremental_checks && m_surface_snapshot.valid) change = change_since(m_surface_snapshot);
        const internal::SurfaceError e = internal::surface_vertical_error(res.mesh, M, opt.threads, m_surface_state,
                                                                          change ? &*change : nullptr, &per_triangle,
                                                                          m_raw.get(), &out_edge_err);
        m_surface_snapshot.take(out_src, out_cluster);
        res.surface_max_vertical_error_m = e.max_m;
        res.surface_uncovered = e.uncovered;
        const double bound = opt.max_vertical_error_m * (1 + 1e-9) + 1e-9;
        if (!opt.surface_bound) return false;  // measured for the report only
        bool violated = e.uncovered > 0;
        for (std::size_t t = 0; t < per_triangle.size(); ++t)
            if (per_triangle[t] > bound) {
                violated = true;
                if (!final_pass) offenders.push_back(out_cluster[t]);
            }
        if (!e.uncovered_vertices.empty() && !final_pass) {
            std::vector<std::uint32_t> of_vertex(M.vertices.size(), none);
            for (std::size_t t = 0; t < M.triangles.size(); ++t)
                if (M.kind[t] == SurfaceKind::terrain)
                    for (auto v : M.triangles[t]) of_vertex[v] = cluster[t];
            for (auto v : e.uncovered_vertices)
                if (of_vertex[v] != none) offenders.push_back(of_vertex[v]);
        }
        return violated;
    }

    // Returns true when some node was out of bound (its clusters are added to `offenders`).
    bool check_nodes(const std::vector<Node>& nodes, DecimateResult& res, bool final_pass,
                     std::vector<std::uint32_t>& offenders) {
        if (nodes.empty()) return false;
        const double bound = opt.max_vertical_error_m * (1 + 1e-9) + 1e-9;
        bool violated = false;
        res.max_vertical_error_m = 0;
        res.nodes_checked = nodes.size();
        std::vector<double>& errs = m_node_err;
        std::vector<std::uint32_t>& tris = m_node_tri;
        // After the first pass only the nodes near a changed triangle are located again: elsewhere the node is over
        // the same triangle (the lowest-index one containing it, and unchanged triangles keep their order).
        std::vector<std::uint8_t> redo;
        const bool reuse = opt.incremental_checks && m_nodes_snapshot.valid;
        if (reuse) {
            const internal::SceneChange change = change_since(m_nodes_snapshot);
            redo.assign(nodes.size(), 0);
            for (std::size_t i = 0; i < nodes.size(); ++i) {
                if (change.near_change(nodes[i].x, nodes[i].y)) redo[i] = 1;
                else if (errs[i] < 1e300) {
                    tris[i] = change.new_of_old[tris[i]];
                    UMBRA_CHECK(tris[i] != none, "decimation: a node away from the change was over a changed triangle");
                }
            }
        } else {
            errs.assign(nodes.size(), 1e300);
            tris.assign(nodes.size(), 0);
        }
        m_nodes_snapshot.take(out_src, out_cluster);
        if (!reuse || std::find(redo.begin(), redo.end(), 1) != redo.end()) {
            internal::TerrainLocator loc(res.mesh);
            parallel_for(nodes.size(), 4096, opt.threads, [&](std::size_t i0, std::size_t i1) {
                for (std::size_t i = i0; i < i1; ++i) {
                    if (reuse && !redo[i]) continue;
                    double z;
                    errs[i] = loc.locate(nodes[i].x, nodes[i].y, tris[i], z) ? std::abs(z - nodes[i].h) : 1e300;
                }
            });
        }
        for (std::size_t i = 0; i < nodes.size(); ++i) {
            const Node& nd = nodes[i];
            const std::uint32_t t = tris[i];
            const double err = errs[i];
            const bool found = err < 1e300;
            res.max_vertical_error_m = std::max(res.max_vertical_error_m, err);
            if (err <= bound) continue;
            violated = true;
            if (final_pass) continue;
            offenders.push_back(nd.source_cluster);
            if (found) offenders.push_back(out_cluster[t]);
        }
        return violated;
    }

    void assemble(DecimateResult& res) {
        TriangleMesh& out = res.mesh;
        out = TriangleMesh{};
        out.origin = M.origin;
        out_cluster.clear();
        out_src.clear();
        out_edge_err.clear();
        std::vector<std::uint32_t> remap(M.vertices.size(), none);
        auto add = [&](const std::array<std::uint32_t, 3>& tri, const Cluster& C, std::uint32_t id) {
            std::array<std::uint32_t, 3> t{};
            for (int k = 0; k < 3; ++k) {
                if (remap[tri[k]] == none) {
                    remap[tri[k]] = std::uint32_t(out.vertices.size());
                    out.vertices.push_back(M.vertices[tri[k]]);
                }
                t[k] = remap[tri[k]];
            }
            out.triangles.push_back(t);
            out_src.push_back(tri);
            out.kind.push_back(C.kind);
            out.building.push_back(C.building);
            out_cluster.push_back(id);
        };
        const double unknown = std::numeric_limits<double>::quiet_NaN();
        for (std::uint32_t id = 0; id < clusters.size(); ++id) {
            const Cluster& C = clusters[id];
            if (C.kept) {
                for (auto f : C.faces) add(M.triangles[f], C, id);
                out_edge_err.resize(out_src.size(), unknown);
            } else {
                for (const auto& t : C.out) add(t, C, id);
                if (C.out_edge_err.size() == C.out.size())
                    out_edge_err.insert(out_edge_err.end(), C.out_edge_err.begin(), C.out_edge_err.end());
                else
                    out_edge_err.resize(out_src.size(), unknown);
            }
        }
    }
};

}  // namespace

DecimateResult decimate(const TriangleMesh& mesh, const DecimateOptions& options, const geo::ElevationGrid* dem) {
    if (!(options.merge_grade >= 0 && options.merge_grade <= 1) || !(options.max_vertical_error_m > 0) ||
        options.threads < 0) {
        std::ostringstream os;
        os << "decimation: merge_grade = " << options.merge_grade << " must be in [0, 1], max_vertical_error_m = "
           << options.max_vertical_error_m << " must be > 0 and threads = " << options.threads << " must be >= 0";
        throw InputError("DecimateOptions", os.str());
    }
    UMBRA_CHECK(mesh.kind.size() == mesh.triangles.size() && mesh.building.size() == mesh.triangles.size(),
                "mesh needs a kind and an owner per triangle");
    Decimator d(mesh, options);
    return d.run(dem);
}

}  // namespace umbra::modeling
