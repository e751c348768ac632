// Refinement of a terrain polygon of the decimation (see internal/decimate_refine.hpp).
//
// Why: a cluster whose re-triangulation uses only its ring vertices (thesis Algorithm 8) must be planar to within the
// bound, and on a DEM quantized to 1 m a sloped plane cannot hold its nodes within 3/4 of 0.5 m, so only exactly flat
// regions merged. Here a terrain cluster grows by angle alone and its polygon is triangulated as a
// constrained Delaunay triangulation of its rings, refined by greedy insertion (Garland & Heckbert 1995, "Fast
// polygonal approximation of terrains and height fields") of the grid node of largest vertical error,
// restricted to the polygon, until every node inside is within the bound, and every edge is within it of the source
// terrain where it crosses source edges (the surface bound: inside a triangle the difference of the two surfaces is
// linear between those points). A crossing out of bound inserts an end of the crossed source edge, or makes that
// source edge a constraint when both ends are in. The Steiner points are grid nodes the source terrain has a vertex
// at, so the output's vertices stay a subset of the input's; the rings are constraints, so the shared boundary chains
// are untouched and neighbouring polygons still meet vertex to vertex.
//
// Greedy insertion never takes a point back: a node inserted early, when its triangle was large, is often redundant
// once finer nodes around it are in. So a vertex-removal pass follows (decimation after refinement) and tries each
// inserted vertex in insertion order: remove it, let the CDT re-triangulate its star (Delaunay hole filling), and
// keep the removal when the new triangles are within the bound (nodes and edges); otherwise the vertex is put back.
// Greedy insertion then runs again for any triangle left out of bound (a vertex put back can get a different
// Delaunay star where nodes are cocircular), and a last sweep scans every triangle, so the bound holds on exit.
#include "internal/decimate_refine.hpp"
#include "internal/surface_error.hpp"

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <algorithm>
#include <deque>
#include <limits>
#include <queue>
#include <unordered_map>

namespace umbra::modeling::internal {

TerrainNodes::TerrainNodes(const TriangleMesh& mesh, const geo::ElevationGrid& g) : grid(&g), origin(mesh.origin) {
    vertex.assign(std::size_t(g.cols) * std::size_t(g.rows), ~0u);
    height.assign(vertex.size(), std::numeric_limits<double>::quiet_NaN());
    std::vector<std::uint8_t> terrain(mesh.vertices.size(), 0);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
        if (mesh.kind[t] == SurfaceKind::terrain)
            for (auto v : mesh.triangles[t]) terrain[v] = 1;
    for (std::uint32_t v = 0; v < mesh.vertices.size(); ++v) {
        if (!terrain[v]) continue;
        const Vec3& p = mesh.vertices[v];
        const int c = int(std::lround((p.x + origin.x - g.origin_x) / g.cell_dx - 0.5));
        const int r = int(std::lround((g.origin_y - (p.y + origin.y)) / g.cell_dy - 0.5));
        if (c < 0 || r < 0 || c >= g.cols || r >= g.rows || !g.is_valid(c, r)) continue;
        if (std::abs(x(c) - p.x) > 1e-6 || std::abs(y(r) - p.y) > 1e-6) continue;
        std::uint32_t& slot = vertex[g.index(c, r)];
        if (slot == ~0u) slot = v, height[g.index(c, r)] = p.z;  // pinch copies (facet_grid) share a node
    }
}

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
struct VertexInfo {
    std::uint32_t id = ~0u;  // source vertex
};
struct FaceInfo {
    signed char in = -1;  // 1 inside the polygon, 0 outside, −1 not yet known (a face CGAL just made)
    bool ok = false;      // scanned since it was made (or last changed), every node inside within the bound
};
using Vb = CGAL::Triangulation_vertex_base_with_info_2<VertexInfo, K>;
using Fbb = CGAL::Triangulation_face_base_with_info_2<FaceInfo, K>;
using Fb = CGAL::Constrained_triangulation_face_base_2<K, Fbb>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using Cdt = CGAL::Constrained_Delaunay_triangulation_2<K, Tds, CGAL::Exact_predicates_tag>;
using VH = Cdt::Vertex_handle;
using FH = Cdt::Face_handle;

// The worst point of a triangle: a grid node inside (edge −1), or where its edge `edge` (opposite its vertex `edge`)
// crosses the source edge (ra, rb).
struct Worst {
    double err = -1;
    std::uint32_t node = 0;
    int edge = -1;
    std::uint32_t ra = ~0u, rb = ~0u;
};

struct Entry {
    double err;
    std::uint32_t node;
    VH v[3];
    int edge;
    std::uint32_t ra, rb;
    // Largest error first; ties by node index, so the order does not depend on addresses.
    bool operator<(const Entry& o) const { return err < o.err || (err == o.err && node > o.node); }
};

class Refiner {
public:
    Refiner(const std::vector<Vec3>& V, const TerrainNodes& nodes, double bound) : V(V), N(nodes), bound(bound) {}

    bool run(const std::vector<std::vector<std::uint32_t>>& rings, std::vector<std::array<std::uint32_t, 3>>& out,
             RefineStats& stats, std::vector<double>* edge_error_m) {
        build(rings);
        for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f)
            if (f->info().in == 1) push(f);
        if (!insert_all(stats)) return false;
        // One removal pass: on Taunton (bare terrain, 0.5 m) it takes greedy insertion's 312.5k triangles to 263.1k;
        // a second pass would give only 1.6 % fewer (259.0k) for another full pass over the inserted vertices.
        removal_pass(stats);
        if (!insert_all(stats)) return false;
        // A last sweep over every triangle, whatever the bookkeeping above marked: a constraint inserted for a source
        // edge may flip faces away from it, which only a full scan sees.
        for (int sweep = 0;; ++sweep) {
            bool clean = true;
            for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
                if (f->info().in == -1) return false;  // a face left unclassified: never expected
                if (f->info().in == 1 && push(f) > bound) clean = false;
            }
            if (clean) break;
            if (sweep >= 16 || !insert_all(stats)) return false;
        }
        out.clear();
        if (edge_error_m) edge_error_m->clear();
        for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f)
            if (f->info().in == 1) {
                out.push_back({f->vertex(0)->info().id, f->vertex(1)->info().id, f->vertex(2)->info().id});
                // The clean sweep walked every edge of every face in full (no stop), so these are remembered; the
                // maximum is taken as surface_vertical_error takes it (from 0, over the three directed edges).
                if (edge_error_m && N.raw) {
                    double e_max = 0;
                    for (int k = 0; k < 3; ++k)
                        e_max = std::max(e_max, edge_error(out.back()[k], out.back()[(k + 1) % 3],
                                                           std::numeric_limits<double>::infinity())
                                                    .err);
                    edge_error_m->push_back(e_max);
                }
            }
        return true;
    }

private:
    const std::vector<Vec3>& V;
    const TerrainNodes& N;
    const double bound;
    Cdt cdt;
    std::priority_queue<Entry> heap;
    std::vector<VH> steiner;  // inserted vertices, in insertion order (null once removed)
    mutable std::unordered_map<std::uint64_t, SegmentError> m_edges;  // edge_error's results

    K::Point_2 point_of(std::uint32_t v) const { return K::Point_2(V[v].x, V[v].y); }

    void build(const std::vector<std::vector<std::uint32_t>>& rings) {
        std::vector<std::vector<VH>> handles;
        for (const auto& r : rings) {
            auto& h = handles.emplace_back();
            for (auto v : r) {
                VH vh = cdt.insert(point_of(v));
                if (vh->info().id == ~0u) vh->info().id = v;
                h.push_back(vh);
            }
        }
        for (const auto& h : handles)
            for (std::size_t i = 0; i < h.size(); ++i)
                if (h[i] != h[(i + 1) % h.size()]) cdt.insert_constraint(h[i], h[(i + 1) % h.size()]);
        // Inside = odd number of constrained edges crossed from the infinite face (CGAL polygon_triangulation example).
        for (auto f = cdt.all_faces_begin(); f != cdt.all_faces_end(); ++f) f->info().in = -1;
        std::deque<std::pair<FH, int>> border{{cdt.infinite_face(), 0}};
        while (!border.empty()) {
            auto [start, level] = border.front();
            border.pop_front();
            if (start->info().in != -1) continue;
            std::deque<FH> queue{start};
            start->info().in = static_cast<signed char>(level % 2);
            while (!queue.empty()) {
                FH f = queue.front();
                queue.pop_front();
                for (int i = 0; i < 3; ++i) {
                    FH n = f->neighbor(i);
                    if (n->info().in != -1) continue;
                    if (cdt.is_constrained(Cdt::Edge(f, i))) {
                        border.push_back({n, level + 1});
                    } else {
                        n->info().in = static_cast<signed char>(level % 2);
                        queue.push_back(n);
                    }
                }
            }
        }
    }

    // The node of largest vertical error inside triangle f (grid nodes with a source vertex; edges and corners
    // included, so a node on an edge is seen from both sides). Rows are scanned over the triangle's span at that row
    // (scanline), the height of the triangle's plane linear in (x, y). Returns early, with an error above
    // `stop_above`, once a node is beyond it.
    Worst scan(FH f, double stop_above = std::numeric_limits<double>::infinity(), bool edges = true) const {
        Worst w;
        const Vec3 &a = V[f->vertex(0)->info().id], &b = V[f->vertex(1)->info().id], &c = V[f->vertex(2)->info().id];
        const double det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
        if (!(std::abs(det) > 0)) return w;
        // z(x, y) = a.z + gx (x − a.x) + gy (y − a.y)
        const double gx = ((c.y - a.y) * (b.z - a.z) - (b.y - a.y) * (c.z - a.z)) / det;
        const double gy = ((b.x - a.x) * (c.z - a.z) - (c.x - a.x) * (b.z - a.z)) / det;
        int r0, r1;
        N.rows_in(std::min({a.y, b.y, c.y}), std::max({a.y, b.y, c.y}), r0, r1);
        const geo::ElevationGrid& g = *N.grid;
        const Vec3* P[3] = {&a, &b, &c};
        for (int r = r0; r <= r1; ++r) {
            const double y = N.y(r);
            double lo = std::numeric_limits<double>::infinity(), hi = -lo;
            for (int k = 0; k < 3; ++k) {
                const Vec3 &p = *P[k], &q = *P[(k + 1) % 3];
                if ((y - p.y) * (y - q.y) > 0) continue;
                if (p.y == q.y) {
                    lo = std::min({lo, p.x, q.x}), hi = std::max({hi, p.x, q.x});
                } else {
                    const double x = p.x + (y - p.y) / (q.y - p.y) * (q.x - p.x);
                    lo = std::min(lo, x), hi = std::max(hi, x);
                }
            }
            if (!(lo <= hi)) continue;
            int c0, c1;
            const double eps = 1e-9 * (1 + std::abs(lo) + std::abs(hi));
            N.cols_in(lo - eps, hi + eps, c0, c1);
            const double zrow = a.z + gy * (y - a.y);
            const double* h = N.height.data() + g.index(0, r);
            for (int col = c0; col <= c1; ++col) {
                const double e = std::abs(zrow + gx * (N.x(col) - a.x) - h[col]);  // NaN (no vertex): never larger
                if (e > w.err) {
                    w.err = e, w.node = std::uint32_t(g.index(col, r));
                    if (e > stop_above) return w;
                }
            }
        }
        // The surface bound between the nodes: along each edge, where it crosses source edges (inside the triangle
        // the difference is linear between the nodes and these crossings).
        if (N.raw && edges)
            for (int i = 0; i < 3; ++i) {
                const SegmentError s =
                    edge_error(f->vertex((i + 1) % 3)->info().id, f->vertex((i + 2) % 3)->info().id, stop_above);
                if (s.err > w.err) {
                    w.err = s.err, w.edge = i, w.ra = s.a, w.rb = s.b;
                    if (s.err > stop_above) return w;
                }
            }
        return w;
    }

    // A finite face of the polygon. The star of a ring vertex (an end of a source edge made a constraint, below)
    // reaches outside the polygon and, on the convex hull, into the infinite faces: those are never scanned, queued
    // or split (an infinite face has no source vertex; a node inserted outside would grow the polygon over its
    // neighbour).
    bool inside(FH f) const { return !cdt.is_infinite(f) && f->info().in == 1; }

    // segment_vertical_error along the directed edge u → v (source vertex ids), remembered: a face's edge keeps its
    // direction (counter-clockwise around the face on its left) as long as it exists, so the edges opposite a new
    // vertex, and every edge again in the last sweep, are found here instead of walked over the source terrain
    // again. The same call gives the same result, so the refinement is unchanged. A walk stopped early (an error
    // beyond `stop_above`) is not kept; a complete one is (it is the result without a stop, and a caller with a stop
    // only asks whether the error exceeds it).
    SegmentError edge_error(std::uint32_t u, std::uint32_t v, double stop_above) const {
        const std::uint64_t key = (std::uint64_t(u) << 32) | v;
        if (auto it = m_edges.find(key); it != m_edges.end()) return it->second;
        const SegmentError s = segment_vertical_error(*N.raw, V[u], V[v], stop_above);
        if (!(s.err > stop_above)) m_edges.emplace(key, s);
        return s;
    }

    // Scans f and queues it when a node inside is out of bound; returns that node's error (−1 for a face outside the
    // polygon, which is left alone).
    double push(FH f) {
        if (!inside(f)) return -1;
        const Worst w = scan(f);
        f->info().ok = !(w.err > bound);
        if (w.err > bound)
            heap.push(Entry{w.err, w.node, {f->vertex(0), f->vertex(1), f->vertex(2)}, w.edge, w.ra, w.rb});
        return w.err;
    }

    // Where point v would go: true when it is strictly inside the polygon, in a face or on an unconstrained edge
    // (whose other side is then inside too); `at` is the face that holds it.
    bool insertable(std::uint32_t v, FH hint, FH& at) const {
        Cdt::Locate_type lt;
        int li;
        at = cdt.locate(point_of(v), lt, li, hint);
        if (lt == Cdt::EDGE && cdt.is_constrained(Cdt::Edge(at, li))) return false;
        return (lt == Cdt::FACE || lt == Cdt::EDGE) && inside(at);
    }

    // Inserts a grid node found insertable at `at` (the star it makes is all inside the polygon).
    VH insert_node(std::uint32_t v, FH hint) {
        VH vh = cdt.insert(point_of(v), hint);
        vh->info().id = v;
        // Delaunay insertion re-triangulates exactly the star of the new vertex, all inside the polygon (the conflict
        // region never crosses a constrained edge).
        Cdt::Face_circulator fc = cdt.incident_faces(vh), done = fc;
        do {
            fc->info().in = 1;
        } while (++fc != done);
        return vh;
    }

    void push_star(VH vh) {
        Cdt::Face_circulator fc = cdt.incident_faces(vh), done = fc;
        do {
            push(fc);
        } while (++fc != done);
    }

    // Greedy insertion until the heap is empty. False when a node out of bound sits on a ring edge or vertex.
    bool insert_all(RefineStats& stats) {
        while (!heap.empty()) {
            const Entry e = heap.top();
            heap.pop();
            FH f;
            if (!cdt.is_face(e.v[0], e.v[1], e.v[2], f)) continue;  // stale: the face was split since
            if (e.edge >= 0) {
                if (!fix_crossing(f, e, stats)) return false;
                continue;
            }
            // The node lies in f or on its boundary (to the scan's tolerance): on a ring edge or vertex, or just
            // outside a ring edge, it cannot be inserted.
            const std::uint32_t v = N.vertex[e.node];
            FH at;
            if (!insertable(v, f, at)) return false;
            VH vh = insert_node(v, at);
            steiner.push_back(vh);
            ++stats.inserted;
            push_star(vh);
        }
        return true;
    }

    // A triangle edge crosses source edge (ra, rb) out of bound: insert the end of that source edge of larger
    // vertical error that is inside the polygon and not yet a vertex; when both ends are vertices, make the source
    // edge a constraint (its points are then exact, and no edge crosses it again). Each step adds a vertex or a
    // constraint, so the refinement ends. False when neither is possible (the crossing is on a ring edge, an end
    // lies outside the polygon or on its ring, or the constraint would cross a ring edge).
    bool fix_crossing(FH f, const Entry& e, RefineStats& stats) {
        if (cdt.is_constrained(Cdt::Edge(f, f->index(e.v[e.edge]))) || e.ra == ~0u) return false;
        const std::uint32_t cand[2] = {e.ra, e.rb};
        VH present[2];
        int best = -1;
        double best_err = -1;
        FH best_face;
        for (int k = 0; k < 2; ++k) {
            Cdt::Locate_type lt;
            int li;
            FH at = cdt.locate(point_of(cand[k]), lt, li, f);
            if (lt == Cdt::VERTEX) {
                present[k] = at->vertex(li);
                continue;
            }
            if (lt != Cdt::FACE && lt != Cdt::EDGE) continue;
            if (!inside(at)) continue;
            if (lt == Cdt::EDGE && cdt.is_constrained(Cdt::Edge(at, li))) continue;
            const Vec3 &a = V[at->vertex(0)->info().id], &b = V[at->vertex(1)->info().id],
                       &c = V[at->vertex(2)->info().id], &p = V[cand[k]];
            const double det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
            const double l1 = ((p.x - a.x) * (c.y - a.y) - (c.x - a.x) * (p.y - a.y)) / det;
            const double l2 = ((b.x - a.x) * (p.y - a.y) - (p.x - a.x) * (b.y - a.y)) / det;
            const double err = std::abs(a.z + l1 * (b.z - a.z) + l2 * (c.z - a.z) - p.z);
            if (err > best_err) best_err = err, best = k, best_face = at;
        }
        if (best >= 0) {
            VH vh = insert_node(cand[best], best_face);
            steiner.push_back(vh);
            ++stats.inserted;
            push_star(vh);
            return true;
        }
        if (present[0] == VH() || present[1] == VH() || cdt.is_edge(present[0], present[1])) {
            // An end of the source edge lies on the ring or outside: insert the worst node of the two triangles
            // beside the crossed edge instead (each step still adds a vertex).
            const int i = f->index(e.v[e.edge]);
            Worst w = scan(f, std::numeric_limits<double>::infinity(), false);
            const FH g = f->neighbor(i);
            if (!cdt.is_infinite(g) && g->info().in == 1) {
                const Worst w2 = scan(g, std::numeric_limits<double>::infinity(), false);
                if (w2.err > w.err) w = w2;
            }
            if (!(w.err > 0)) return false;
            const std::uint32_t v = N.vertex[w.node];
            FH at;
            if (!insertable(v, f, at)) return false;
            VH vh = insert_node(v, at);
            steiner.push_back(vh);
            ++stats.inserted;
            push_star(vh);
            return true;
        }
        const auto vertices = cdt.number_of_vertices();
        cdt.insert_constraint(present[0], present[1]);
        if (cdt.number_of_vertices() != vertices) return false;  // it crossed a ring edge
        // The faces CGAL made along the constraint (info −1), all inside: classified and scanned.
        std::vector<FH> stack;
        for (VH vh : present) {
            Cdt::Face_circulator fc = cdt.incident_faces(vh), done = fc;
            do {
                if (!cdt.is_infinite(fc) && fc->info().in == -1) fc->info().in = 1, stack.push_back(fc);
            } while (++fc != done);
        }
        while (!stack.empty()) {
            FH g = stack.back();
            stack.pop_back();
            push(g);
            for (int i = 0; i < 3; ++i) {
                FH n = g->neighbor(i);
                if (!cdt.is_infinite(n) && n->info().in == -1) n->info().in = 1, stack.push_back(n);
            }
        }
        // The ends' stars: only their faces inside the polygon are scanned (an end may be a ring vertex).
        for (VH vh : present) push_star(vh);
        return true;
    }

    void removal_pass(RefineStats& stats) {
        std::vector<VH> around, after;
        std::vector<FH> fresh;
        std::vector<std::array<VH, 3>> fresh_vertices;
        const std::size_t count = steiner.size();
        for (std::size_t i = 0; i < count; ++i) {
            VH vh = steiner[i];
            if (vh == VH()) continue;
            if (cdt.are_there_incident_constraints(vh)) continue;  // an end of a source edge made a constraint
            around.clear();
            const std::uint32_t id = vh->info().id;
            // Whatever triangulates the hole interpolates the neighbours' heights, so a vertex more than the bound
            // above all of them or below all of them (a peak or a pit, most of greedy insertion's vertices on a
            // quantized DEM) cannot go: skip it without touching the triangulation.
            double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
            Cdt::Vertex_circulator vc = cdt.incident_vertices(vh), done = vc;
            bool hull = false;
            do {
                around.push_back(vc);
                if (cdt.is_infinite(vc)) {
                    hull = true;
                    break;
                }
                const double z = V[vc->info().id].z;
                zmin = std::min(zmin, z), zmax = std::max(zmax, z);
            } while (++vc != done);
            if (hull || V[id].z < zmin - bound || V[id].z > zmax + bound) continue;
            bool star_ok = true;
            Cdt::Face_circulator sc = cdt.incident_faces(vh), sdone = sc;
            do {
                star_ok = star_ok && sc->info().ok;
            } while (++sc != sdone);
            cdt.remove(vh);
            // The faces filling the hole are the new ones (info −1) around the former neighbours.
            fresh.clear();
            for (VH u : around) {
                Cdt::Face_circulator fc = cdt.incident_faces(u), fdone = fc;
                do {
                    if (!cdt.is_infinite(fc) && fc->info().in == -1) {
                        fc->info().in = 1;
                        fresh.push_back(fc);
                    }
                } while (++fc != fdone);
            }
            bool ok = true;
            for (FH f : fresh)
                if (!(scan(f, bound).err <= bound)) {
                    ok = false;
                    break;
                }
            if (ok) {
                for (FH f : fresh) f->info().ok = true;
                steiner[i] = VH();
                ++stats.removed;
                continue;
            }
            fresh_vertices.clear();
            for (FH f : fresh) fresh_vertices.push_back({f->vertex(0), f->vertex(1), f->vertex(2)});
            VH back = insert_node(id, fresh.empty() ? FH() : fresh.front());
            steiner[i] = back;
            // Where nodes are cocircular the Delaunay star of the vertex put back may differ from the one it had:
            // then its faces are scanned again, and so is any hole face that survived it. The same neighbours give
            // the same fan, whose faces were all in bound when star_ok.
            after.clear();
            Cdt::Vertex_circulator ac = cdt.incident_vertices(back), adone = ac;
            do {
                after.push_back(ac);
            } while (++ac != adone);
            std::sort(around.begin(), around.end());
            std::sort(after.begin(), after.end());
            if (star_ok && after == around) {
                Cdt::Face_circulator fc = cdt.incident_faces(back), fdone = fc;
                do {
                    fc->info().ok = true;
                } while (++fc != fdone);
            } else {
                push_star(back);
                for (const auto& t : fresh_vertices) {
                    FH f;
                    if (cdt.is_face(t[0], t[1], t[2], f)) push(f);
                }
            }
        }
    }
};

}  // namespace

bool refine_terrain_polygon(const std::vector<Vec3>& vertices, const std::vector<std::vector<std::uint32_t>>& rings,
                            const TerrainNodes& nodes, double bound_m,
                            std::vector<std::array<std::uint32_t, 3>>& triangles, RefineStats& stats,
                            std::vector<double>* edge_error_m) {
    Refiner r(vertices, nodes, bound_m);
    return r.run(rings, triangles, stats, edge_error_m);
}

}  // namespace umbra::modeling::internal
