// Tiling between slices and shell joining (thesis §3.2.3-3.2.4, Algorithm 3): Boissonnat-Geiger Delaunay tiling per
// mapping group, caps at mid-height for contours that end, one closed oriented B-rep.
#include <algorithm>
#include <functional>
#include <map>
#include <cmath>
#include <cstring>
#include <memory>
#include <numeric>
#include <set>
#include <unordered_map>
#include <unordered_set>

#include "internal/cdt.hpp"
#include "slices/internal.hpp"
#include "slices/segment_grid.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/geometry2d.hpp"
#include "umbra/base/union_find.hpp"

namespace umbra::modeling {
using namespace slices_internal;

namespace {

struct PairHash {
    std::size_t operator()(const std::pair<std::uint64_t, std::uint64_t>& k) const {
        return std::hash<std::uint64_t>()(k.first * 0x9E3779B97F4A7C15ull ^ k.second);
    }
};

std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) {
    return (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
}

/// A slice after conforming: every contour edge is a Gabriel edge of the slice's points (its diametral circle holds
/// no other point), so it is an edge of every Delaunay triangulation of any subset of those points containing it.
struct SliceData {
    double z = 0;
    std::vector<std::vector<Vec2>> pts;        ///< refined contours (same orientation as the input)
    std::vector<std::vector<std::uint32_t>> ids;  ///< global vertex ids
    std::shared_ptr<SegmentGrid> grid;            ///< over `pts` (which it references)
};

/// Whether the closed segments ab and cd meet (exact orientation predicates; touching and overlap count).
bool segments_meet(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
    const int o1 = orientation_2d(a, b, c), o2 = orientation_2d(a, b, d), o3 = orientation_2d(c, d, a),
              o4 = orientation_2d(c, d, b);
    if (o1 * o2 < 0 && o3 * o4 < 0) return true;
    auto within = [](const Vec2& p, const Vec2& q, const Vec2& r) {  // r on the line pq: inside its box?
        return std::min(p.x, q.x) <= r.x && r.x <= std::max(p.x, q.x) && std::min(p.y, q.y) <= r.y &&
               r.y <= std::max(p.y, q.y);
    };
    return (o1 == 0 && within(a, b, c)) || (o2 == 0 && within(a, b, d)) || (o3 == 0 && within(c, d, a)) ||
           (o4 == 0 && within(c, d, b));
}

/// Splits encroached contour edges at their midpoints until none is left (rounds over all edges; a grid of points).
std::size_t conform_slice(std::vector<std::vector<Vec2>>& contours, double min_length) {
    std::size_t added = 0;
    // Input vertices: edges at them are split on concentric shells (distances 2^k from the vertex, Ruppert 1995),
    // so that the splits on two edges meeting at a sharp corner do not encroach on each other without end.
    std::vector<std::vector<char>> original;
    std::size_t input_points = 0;
    for (const auto& c : contours) original.emplace_back(c.size(), 1), input_points += c.size();
    // A budget: two contours of the slice that nearly touch (a terrain chain passing a ring or itself at a pinch
    // of the map's border) make the splits encroach on each other in a cascade (on a Luxembourg level, 500
    // points became 394,000 in 31 rounds). Beyond 4 added points per input point the slice stays as it is: the
    // tiling then may not be closed, which the mesh checks report, instead of running for hours.
    const std::size_t max_added = 4 * input_points + 64;
    for (int round = 0; round < 64 && added <= max_added; ++round) {
        // Point grid.
        double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
        std::size_t n = 0, elen_n = 0;
        double elen = 0;
        for (const auto& c : contours) {
            n += c.size();
            for (std::size_t i = 0; i < c.size(); ++i) {
                x0 = std::min(x0, c[i].x); y0 = std::min(y0, c[i].y);
                x1 = std::max(x1, c[i].x); y1 = std::max(y1, c[i].y);
                elen += std::hypot(c[(i + 1) % c.size()].x - c[i].x, c[(i + 1) % c.size()].y - c[i].y);
                ++elen_n;
            }
        }
        const double cell = std::max({elen / std::max<std::size_t>(1, elen_n), (x1 - x0) / 4096, (y1 - y0) / 4096,
                                      1e-300});
        const long nx = static_cast<long>((x1 - x0) / cell) + 1, ny = static_cast<long>((y1 - y0) / cell) + 1;
        std::unordered_map<long long, std::vector<Vec2>> grid;
        grid.reserve(n);
        auto cx = [&](double x) { return std::clamp(static_cast<long>((x - x0) / cell), 0L, nx - 1); };
        auto cy = [&](double y) { return std::clamp(static_cast<long>((y - y0) / cell), 0L, ny - 1); };
        for (const auto& c : contours)
            for (const auto& p : c) grid[static_cast<long long>(cy(p.y)) * nx + cx(p.x)].push_back(p);
        bool changed = false;
        for (std::size_t ci = 0; ci < contours.size(); ++ci) {
            auto& c = contours[ci];
            auto& orig = original[ci];
            std::vector<Vec2> out;
            std::vector<char> out_orig;
            out.reserve(c.size());
            for (std::size_t i = 0; i < c.size(); ++i) {
                const Vec2 a = c[i], b = c[(i + 1) % c.size()];
                const bool oa = orig[i], ob = orig[(i + 1) % c.size()];
                out.push_back(a);
                out_orig.push_back(oa);
                const Vec2 m{(a.x + b.x) / 2, (a.y + b.y) / 2};
                const double r = 0.5 * std::hypot(b.x - a.x, b.y - a.y);
                if (2 * r < min_length) continue;
                const double r2 = r * r * (1 + 1e-9);
                bool encroached = false;
                for (long gy = cy(m.y - r); gy <= cy(m.y + r) && !encroached; ++gy)
                    for (long gx = cx(m.x - r); gx <= cx(m.x + r) && !encroached; ++gx) {
                        const auto it = grid.find(static_cast<long long>(gy) * nx + gx);
                        if (it == grid.end()) continue;
                        for (const auto& p : it->second) {
                            if ((p.x == a.x && p.y == a.y) || (p.x == b.x && p.y == b.y)) continue;
                            const double d2 = (p.x - m.x) * (p.x - m.x) + (p.y - m.y) * (p.y - m.y);
                            if (d2 <= r2) { encroached = true; break; }
                        }
                    }
                if (encroached) {
                    const double len = 2 * r;
                    Vec2 split = m;
                    if (oa != ob) {
                        const double shell = std::exp2(std::round(std::log2(0.5 * len)));
                        const double t = std::clamp(shell / len, 0.25, 0.75);
                        split = oa ? Vec2{a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)}
                                   : Vec2{b.x + t * (a.x - b.x), b.y + t * (a.y - b.y)};
                    }
                    out.push_back(split);
                    out_orig.push_back(0);
                    ++added;
                    changed = true;
                }
            }
            c = std::move(out);
            orig = std::move(out_orig);
        }
        if (!changed) break;
    }
    return added;
}

/// Drops degenerate vertices (on the chord of their neighbours within 1e-7 of the coordinate scale, near-duplicates,
/// tips of zero-width spikes): dense polylines traced along straight lines would give zero-area triangles and
/// T-junctions. The region changes by at most tol times the perimeter.
std::vector<Vec2> drop_collinear(const std::vector<Vec2>& in) {
    std::vector<Vec2> out = in;
    double scale = 1;
    for (const auto& p : in) scale = std::max({scale, std::abs(p.x), std::abs(p.y)});
    const double tol = 1e-7 * scale;
    for (bool changed = true; changed && out.size() > 3;) {
        changed = false;
        std::vector<Vec2> next;
        const std::size_t n = out.size();
        for (std::size_t i = 0; i < n; ++i) {
            const Vec2 &a = out[(i + n - 1) % n], &p = out[i], &b = out[(i + 1) % n];
            // Degenerate corner: (a, p, b) has a height under tol over its longest side — p on the chord ab,
            // a near-duplicate, or the tip of a zero-width spike (a contour that runs out and back).
            const double lmax = std::max({std::hypot(b.x - a.x, b.y - a.y), std::hypot(p.x - a.x, p.y - a.y),
                                          std::hypot(b.x - p.x, b.y - p.y)});
            const double height = lmax > 0 ? std::abs(orient(a, p, b)) / lmax : 0;
            if (height <= tol && !changed) {
                changed = true;  // one at a time keeps the neighbour test exact
                continue;
            }
            next.push_back(p);
        }
        out = std::move(next);
    }
    return out;
}

/// One side of a mapping group: faces (region-left rings) and the contours they use.
struct Side {
    std::vector<int> contours;
    std::vector<Rings> faces;  ///< inside = inside (even-odd) any face
    bool inside(const Vec2& p) const {
        for (const auto& f : faces)
            if (point_in_rings(f, p)) return true;
        return false;
    }
};

struct Builder {
    std::vector<Vec3> vertices;
    std::vector<std::array<std::uint32_t, 3>> triangles;
    std::size_t repaired = 0, degenerate_cells = 0, caps_up = 0, caps_down = 0, split_vertices = 0, filled = 0;
    std::vector<std::int32_t> dome_of;  ///< per vertex: the dome cap whose raised vertex it is, −1 for none
    std::vector<double> dome_base;      ///< per dome cap: the z of its slice
    std::vector<std::int32_t> joint_vertex;  ///< per vertex: 1 + the slab of the staircase joint it is a vertex of, or 0
    std::vector<std::string> warnings;
    // Volume bookkeeping (ReconstructReport::volume_by_source): the source of the caps made now, and half the slab
    // they stand for.
    std::string category = "?";
    double cap_half_height = 0;
    std::map<std::string, ReconstructReport::VolumeShare> volume;
};

/// Σ (z_c − z0)·A_xy over triangles [first, end): the divergence-theorem volume with F = (0, 0, z − z0).
double z_flux(const Builder& b, std::size_t first, std::size_t end, double z0) {
    double v = 0;
    for (std::size_t t = first; t < end; ++t) {
        const Vec3 &p = b.vertices[b.triangles[t][0]], &q = b.vertices[b.triangles[t][1]], &r = b.vertices[b.triangles[t][2]];
        const double axy = 0.5 * ((q.x - p.x) * (r.y - p.y) - (q.y - p.y) * (r.x - p.x));
        v += ((p.z + q.z + r.z) / 3 - z0) * axy;
    }
    return v;
}

/// Boissonnat-Geiger tiling of one group between slices L (below) and U (above). `void_group`: the group tiles
/// holes, so the kept tetrahedra are void and the faces turn to point into them.
/// What is wrong with the lateral surface of one group, triangles [first, end) of `tris` ("" when nothing): it must
/// be an oriented 2-manifold whose border is exactly the group's contour edges — every contour edge in one
/// triangle, every other edge in two of opposite directions, and the triangles at each vertex one fan.
std::string group_surface_problem(const std::vector<std::array<std::uint32_t, 3>>& tris, std::size_t first,
                                  const std::unordered_set<std::uint64_t>& contour_edges,
                                  const std::unordered_set<std::uint32_t>& lower_ids,
                                  const std::unordered_set<std::uint32_t>& upper_ids) {
    std::unordered_map<std::uint64_t, std::pair<int, int>> uses;  // key -> (a->b with a < b, b->a)
    std::unordered_map<std::uint32_t, std::vector<std::size_t>> at;
    for (std::size_t t = first; t < tris.size(); ++t)
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t a = tris[t][k], b = tris[t][(k + 1) % 3];
            auto& u = uses[edge_key(a, b)];
            (a < b ? u.first : u.second) += 1;
            at[a].push_back(t);
        }
    std::size_t bad_contour = 0, bad_inner = 0, pinched = 0;
    // An edge in a slice plane may be completed by the next slab (a fold of the surface along a contour edge or a
    // chord: two triangles on one side, none on the other), so only more than two triangles count there; an edge
    // between the slices (or at a pinch copy) belongs to this group alone and needs exactly two.
    // A pinch copy (in neither set) goes with its slice, whichever it is (the global pass checks again).
    auto in_plane = [&](std::uint64_t key) {
        const auto a = static_cast<std::uint32_t>(key >> 32), b = static_cast<std::uint32_t>(key);
        const bool ca = !lower_ids.count(a) && !upper_ids.count(a), cb = !lower_ids.count(b) && !upper_ids.count(b);
        return ((ca || lower_ids.count(a)) && (cb || lower_ids.count(b))) ||
               ((ca || upper_ids.count(a)) && (cb || upper_ids.count(b)));
    };
    for (const auto& [key, u] : uses) {
        if (in_plane(key)) (contour_edges.count(key) ? bad_contour : bad_inner) += u.first > 1 || u.second > 1;
        else bad_inner += !(u.first == 1 && u.second == 1);
    }
    for (const auto& [v, ts] : at) {
        // Fans: triangles at v joined through their edges at v that are in exactly two triangles.
        std::unordered_map<std::uint32_t, std::vector<std::size_t>> by_other;
        for (auto t : ts)
            for (int k = 0; k < 3; ++k)
                if (tris[t][k] != v) by_other[tris[t][k]].push_back(t);
        std::unordered_map<std::size_t, std::size_t> parent;
        for (auto t : ts) parent[t] = t;
        std::function<std::size_t(std::size_t)> find = [&](std::size_t x) {
            return parent[x] == x ? x : parent[x] = find(parent[x]);
        };
        for (const auto& [w, l] : by_other)
            if (l.size() == 2) parent[find(l[0])] = find(l[1]);
        std::unordered_set<std::size_t> roots;
        for (auto t : ts) roots.insert(find(t));
        pinched += roots.size() > 1;
    }
    if (!bad_contour && !bad_inner && !pinched) return "";
    return std::to_string(bad_contour) + " contour edge(s) in more than one lateral triangle of a direction, " +
           std::to_string(bad_inner) + " other edge(s) not in two (or, in a slice, in more), " + std::to_string(pinched) +
           " vertex(es) where the triangles form more than one fan";
}

/// Returns what is wrong with the group's lateral surface (group_surface_problem), "" when it is a manifold strip.
std::string tile_group(const SliceData& L, const Side& lower, const SliceData& U, const Side& upper, bool void_group,
                Builder& out) {
    const std::size_t first_triangle = out.triangles.size();
    std::vector<std::uint32_t> gid;
    std::vector<Vec3> pts;
    std::unordered_set<std::uint64_t> contour_edges;
    std::size_t nl = 0;
    for (int pass = 0; pass < 2; ++pass) {
        const SliceData& s = pass == 0 ? L : U;
        for (int c : (pass == 0 ? lower : upper).contours) {
            const auto& ids = s.ids[c];
            for (std::size_t i = 0; i < ids.size(); ++i) {
                gid.push_back(ids[i]);
                pts.push_back({s.pts[c][i].x, s.pts[c][i].y, s.z});
                contour_edges.insert(edge_key(ids[i], ids[(i + 1) % ids.size()]));
            }
        }
        if (pass == 0) nl = pts.size();
    }
    // Work in a frame at the group's first point so that the Delaunay predicates see small numbers; a point of the
    // data (not a mean) so that an exactly translated stack gives bit-identical local coordinates, hence the same
    // resolution of its cospherical ties.
    const Vec3 c0 = pts.front();
    std::vector<Vec3> local(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) local[i] = pts[i] - c0;
    const auto tets = delaunay_tetrahedra(local);
    auto is_low = [&](std::uint32_t v) { return v < nl; };
    auto xy = [&](std::uint32_t v) { return Vec2{pts[v].x, pts[v].y}; };
    // Slice triangles are classified exactly where they rest on a contour edge (the third vertex on the region's
    // side of it, by the exact orientation predicate): split points are rounded off their segment, so slivers
    // along a contour are common and a centroid test would be a coin toss. Other triangles: centroid test.
    // Chords take the class of the slice triangles beside them.
    std::unordered_set<std::uint64_t> directed;  // region-left contour edges, (u << 32) | v on local indices
    {
        std::uint32_t base = 0;
        for (int pass = 0; pass < 2; ++pass) {
            const SliceData& sd = pass == 0 ? L : U;
            for (int c : (pass == 0 ? lower : upper).contours) {
                const auto n = static_cast<std::uint32_t>(sd.ids[c].size());
                // Stored orientation is region-left for the solids of a solids group; a void group reverses it.
                for (std::uint32_t i = 0; i < n; ++i) {
                    std::uint32_t u = base + i, v = base + (i + 1) % n;
                    if (void_group) std::swap(u, v);
                    directed.insert((static_cast<std::uint64_t>(u) << 32) | v);
                }
                base += n;
            }
        }
    }
    std::unordered_map<std::uint64_t, char> chord_inside;
    auto tri_inside = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c, const Side& side) {
        const std::uint32_t v[3] = {a, b, c};
        int verdict = -1;
        for (int k = 0; k < 3 && verdict < 0; ++k) {
            const std::uint32_t x = v[k], y = v[(k + 1) % 3], z = v[(k + 2) % 3];
            if (directed.count((static_cast<std::uint64_t>(x) << 32) | y))
                verdict = orientation_2d(xy(x), xy(y), xy(z)) > 0;
            else if (directed.count((static_cast<std::uint64_t>(y) << 32) | x))
                verdict = orientation_2d(xy(y), xy(x), xy(z)) > 0;
        }
        if (verdict < 0) {
            const Vec2 p = xy(a), q = xy(b), r = xy(c);
            verdict = side.inside({(p.x + q.x + r.x) / 3, (p.y + q.y + r.y) / 3});
        }
        for (int k = 0; k < 3; ++k) {
            const auto key = edge_key(gid[v[k]], gid[v[(k + 1) % 3]]);
            if (!contour_edges.count(key)) chord_inside[key] = static_cast<char>(verdict);
        }
        return verdict == 1;
    };
    auto edge_ok = [&](std::uint32_t a, std::uint32_t b, const Side& side) {
        const auto key = edge_key(gid[a], gid[b]);
        if (contour_edges.count(key)) return true;
        const auto it = chord_inside.find(key);
        if (it != chord_inside.end()) return it->second == 1;
        return side.inside({(pts[a].x + pts[b].x) / 2, (pts[a].y + pts[b].y) / 2});
    };
    // Classification (BG): a tetrahedron with a face in a slice is kept when that face lies inside the slice's region;
    // one joining an edge of each slice is kept when neither edge runs outside its region.
    const std::size_t T = tets.size();
    std::vector<char> keep(T, 0), removable(T, 0);
    for (std::size_t t = 0; t < T; ++t) {
        std::array<std::uint32_t, 4> lo{}, up{};
        int a = 0, b = 0;
        for (auto v : tets[t]) (is_low(v) ? lo[a++] : up[b++]) = v;
        if (a == 3) keep[t] = tri_inside(lo[0], lo[1], lo[2], lower);
        else if (b == 3) keep[t] = tri_inside(up[0], up[1], up[2], upper);
    }
    for (std::size_t t = 0; t < T; ++t) {
        std::array<std::uint32_t, 4> lo{}, up{};
        int a = 0, b = 0;
        for (auto v : tets[t]) (is_low(v) ? lo[a++] : up[b++]) = v;
        if (a == 3 || b == 3) {
            continue;
        } else if (a == 2) {
            keep[t] = edge_ok(lo[0], lo[1], lower) && edge_ok(up[0], up[1], upper);
            removable[t] = 1;
        } else {
            ++out.degenerate_cells;
        }
    }
    // Vertex -> tetrahedra, for stars of edges.
    std::vector<std::vector<std::uint32_t>> vt(pts.size());
    for (std::size_t t = 0; t < T; ++t)
        for (auto v : tets[t]) vt[v].push_back(static_cast<std::uint32_t>(t));
    struct Face {
        std::array<std::uint32_t, 3> v;
        std::uint32_t tet;
        bool outward;  ///< v is ordered with the normal pointing out of the tetrahedron
    };
    // The faces of all tetrahedra, sorted by their vertex set once (each face is in one or two tetrahedra); only the
    // faces with vertices in both slices can be lateral. boundary_faces() then walks these runs each repair round,
    // in key order, without sorting again.
    std::vector<std::pair<std::uint64_t, Face>> all_faces;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> face_runs;  // [first, end) of one vertex set, lateral ones
    {
        all_faces.reserve(4 * T);
        for (std::size_t t = 0; t < T; ++t) {
            for (int k = 0; k < 4; ++k) {
                std::array<std::uint32_t, 3> f{tets[t][(k + 1) % 4], tets[t][(k + 2) % 4], tets[t][(k + 3) % 4]};
                const bool all_low = is_low(f[0]) && is_low(f[1]) && is_low(f[2]);
                const bool all_up = !is_low(f[0]) && !is_low(f[1]) && !is_low(f[2]);
                if (all_low || all_up) continue;
                std::array<std::uint32_t, 3> sv = f;
                std::sort(sv.begin(), sv.end());
                const std::uint64_t key = (static_cast<std::uint64_t>(sv[0]) << 42) |
                                          (static_cast<std::uint64_t>(sv[1]) << 21) | sv[2];
                // CGAL cells are positively oriented: the face opposite vertex k, taken (k+1, k+2, k+3), points
                // outwards for even k and inwards for odd k. Exact, unlike a floating-point test on slivers.
                all_faces.push_back({key, Face{f, static_cast<std::uint32_t>(t), k % 2 == 0}});
            }
        }
        std::sort(all_faces.begin(), all_faces.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
        for (std::size_t i = 0; i < all_faces.size();) {
            std::size_t j = i + 1;
            while (j < all_faces.size() && all_faces[j].first == all_faces[i].first) ++j;
            face_runs.push_back({static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j)});
            i = j;
        }
    }
    auto boundary_faces = [&]() {
        std::vector<Face> lateral;
        for (const auto& [i, j] : face_runs) {
            int kept = 0;
            const Face* f = nullptr;
            for (std::size_t k = i; k < j; ++k)
                if (keep[all_faces[k].second.tet]) { ++kept; f = &all_faces[k].second; }
            if (kept == 1) lateral.push_back(*f);
        }
        return lateral;
    };
    // Manifold repair ("non-solid connections"): around every edge the kept tetrahedra must form one run (two for an
    // inside diagonal of a slice, whose both end tetrahedra are kept); extra runs of removable tetrahedra go.
    // Pinched vertices: the kept tetrahedra around a vertex must be face-connected through faces at that vertex;
    // removable tetrahedra of the other components go.
    auto repair_vertices = [&](const std::vector<Face>& lat) {
        std::unordered_map<std::uint32_t, std::vector<std::uint32_t>> faces_at;
        for (std::uint32_t i = 0; i < lat.size(); ++i)
            for (auto v : lat[i].v) faces_at[v].push_back(i);
        std::size_t removed = 0;
        for (const auto& [v, fs] : faces_at) {
            // Fan components of the lateral faces at v (linked through edges at v).
            std::unordered_map<std::uint32_t, std::vector<std::uint32_t>> by_edge;
            for (auto i : fs)
                for (auto w : lat[i].v)
                    if (w != v) by_edge[w].push_back(i);
            std::unordered_map<std::uint32_t, std::uint32_t> comp;
            for (auto i : fs) comp[i] = i;
            std::function<std::uint32_t(std::uint32_t)> find = [&](std::uint32_t x) {
                return comp[x] == x ? x : comp[x] = find(comp[x]);
            };
            for (const auto& [w, l] : by_edge)
                for (std::size_t k = 1; k < l.size(); ++k) comp[find(l[k])] = find(l[0]);
            std::unordered_set<std::uint32_t> roots;
            for (auto i : fs) roots.insert(find(i));
            if (roots.size() <= 1) continue;
            // Components of kept tetrahedra around v.
            std::vector<std::uint32_t> star;
            for (auto t : vt[v])
                if (keep[t]) star.push_back(t);
            std::vector<std::uint32_t> tc(star.size());
            std::iota(tc.begin(), tc.end(), 0u);
            std::function<std::uint32_t(std::uint32_t)> tfind = [&](std::uint32_t x) {
                return tc[x] == x ? x : tc[x] = tfind(tc[x]);
            };
            for (std::size_t x = 0; x < star.size(); ++x)
                for (std::size_t y = x + 1; y < star.size(); ++y) {
                    int common = 0;
                    for (auto p : tets[star[x]])
                        for (auto q : tets[star[y]]) common += p == q;
                    if (common == 3) tc[tfind(static_cast<std::uint32_t>(x))] = tfind(static_cast<std::uint32_t>(y));
                }
            std::unordered_map<std::uint32_t, std::pair<std::size_t, bool>> size_fixed;
            for (std::size_t x = 0; x < star.size(); ++x) {
                auto& sf = size_fixed[tfind(static_cast<std::uint32_t>(x))];
                ++sf.first;
                sf.second = sf.second || !removable[star[x]];
            }
            if (size_fixed.size() <= 1) continue;
            std::uint32_t best = 0;
            std::size_t best_score = 0;
            for (const auto& [r, sf] : size_fixed) {
                const std::size_t score = sf.first + (sf.second ? star.size() + 1 : 0);
                if (score > best_score) { best_score = score; best = r; }
            }
            for (std::size_t x = 0; x < star.size(); ++x)
                if (tfind(static_cast<std::uint32_t>(x)) != best && removable[star[x]] && keep[star[x]]) {
                    keep[star[x]] = 0;
                    ++removed;
                }
            if (removed) break;  // faces changed: recompute before the next vertex
        }
        return removed;
    };
    std::vector<Face> lateral;
    for (int iter = 0; iter < 200; ++iter) {
        lateral = boundary_faces();
        std::unordered_map<std::uint64_t, int> count;
        for (const auto& f : lateral)
            for (int k = 0; k < 3; ++k) ++count[edge_key(f.v[k], f.v[(k + 1) % 3])];
        std::size_t removed = 0;
        for (const auto& [key, n] : count) {
            const std::uint32_t a = static_cast<std::uint32_t>(key >> 32), b = static_cast<std::uint32_t>(key);
            const bool on_contour = contour_edges.count(edge_key(gid[a], gid[b])) > 0;
            if (n <= 2 && !(on_contour && n != 1)) continue;
            // Star of ab: tets containing both, linked through their other two vertices.
            std::vector<std::uint32_t> star;
            for (auto t : vt[a]) {
                const auto& q = tets[t];
                if (std::find(q.begin(), q.end(), b) != q.end()) star.push_back(t);
            }
            std::unordered_map<std::uint32_t, std::vector<std::pair<std::uint32_t, std::uint32_t>>> link;
            for (auto t : star) {
                std::uint32_t o[2];
                int m = 0;
                for (auto v : tets[t])
                    if (v != a && v != b) o[m++] = v;
                link[o[0]].push_back({t, o[1]});
                link[o[1]].push_back({t, o[0]});
            }
            // Start at an end of the path (a link vertex with one tet); prefer the in-plane inside end.
            std::uint32_t start = UINT32_MAX;
            const bool in_plane = is_low(a) == is_low(b);
            for (const auto& [v, l] : link) {
                if (l.size() != 1) continue;
                if (start == UINT32_MAX) start = v;
                if (in_plane && is_low(v) == is_low(a) && keep[l[0].first]) start = v;
            }
            const bool cyclic = start == UINT32_MAX;
            if (cyclic) start = link.begin()->first;
            std::vector<std::uint32_t> order;
            std::unordered_set<std::uint32_t> seen;
            std::uint32_t v = start;
            while (true) {
                std::uint32_t nt = UINT32_MAX, nv = 0;
                for (const auto& [t, w] : link[v])
                    if (!seen.count(t)) { nt = t; nv = w; break; }
                if (nt == UINT32_MAX) break;
                seen.insert(nt);
                order.push_back(nt);
                v = nv;
            }
            // Runs of kept tets.
            std::vector<std::pair<std::size_t, std::size_t>> runs;
            for (std::size_t i = 0; i < order.size();) {
                if (!keep[order[i]]) { ++i; continue; }
                std::size_t j = i;
                while (j < order.size() && keep[order[j]]) ++j;
                runs.push_back({i, j});
                i = j;
            }
            if (cyclic && runs.size() > 1 && runs.front().first == 0 && runs.back().second == order.size()) {
                runs.front().first = runs.back().first;  // wrap: merge (indices handled below by membership)
                runs.pop_back();
            }
            std::vector<char> keep_run(runs.size(), 0);
            if (in_plane && !cyclic) {
                keep_run[0] = runs.empty() ? 0 : (runs[0].first == 0);
                if (!on_contour && !runs.empty() && runs.back().second == order.size()) keep_run.back() = 1;
                if (std::none_of(keep_run.begin(), keep_run.end(), [](char c) { return c; }) && !runs.empty())
                    keep_run[0] = 1;
            } else {
                // Two runs anchored on slice triangles (a solid wedge of each slice meeting along this edge): fill
                // the smaller gap of removable tetrahedra between them instead, so that the wedges join.
                std::size_t fixed_runs = 0;
                for (std::size_t r = 0; r < runs.size(); ++r) {
                    bool fixed = false;
                    for (std::size_t i = 0; i < order.size(); ++i) {
                        const bool inr = runs[r].first <= runs[r].second
                                             ? (i >= runs[r].first && i < runs[r].second)
                                             : (i >= runs[r].first || i < runs[r].second);
                        fixed = fixed || (inr && !removable[order[i]]);
                    }
                    fixed_runs += fixed;
                }
                if (fixed_runs >= 2) {
                    const std::size_t m = order.size();
                    std::size_t best_start = 0, best_size = SIZE_MAX;
                    for (std::size_t i = 0; i < m; ++i) {
                        // a gap starts after a kept tet
                        const std::size_t prev = (i + m - 1) % m;
                        if (keep[order[i]] || !(keep[order[prev]] && (cyclic || i > 0))) continue;
                        std::size_t j = i, size = 0;
                        bool fillable = true;
                        while (!keep[order[j]]) {
                            fillable = fillable && removable[order[j]];
                            ++size;
                            j = (j + 1) % m;
                            if (!cyclic && j == 0) { fillable = false; break; }
                            if (size > m) { fillable = false; break; }
                        }
                        if (fillable && size < best_size) { best_size = size; best_start = i; }
                    }
                    if (best_size != SIZE_MAX) {
                        for (std::size_t k = 0, i = best_start; k < best_size; ++k, i = (i + 1) % m) keep[order[i]] = 1;
                        removed += best_size;
                        out.filled += best_size;
                        continue;
                    }
                }
                // Keep the run holding an unremovable tet, else the longest.
                std::size_t best = 0, best_len = 0;
                for (std::size_t r = 0; r < runs.size(); ++r) {
                    std::size_t len = 0;
                    bool fixed = false;
                    for (std::size_t i = 0; i < order.size(); ++i) {
                        const bool inr = runs[r].first <= runs[r].second
                                             ? (i >= runs[r].first && i < runs[r].second)
                                             : (i >= runs[r].first || i < runs[r].second);
                        if (!inr) continue;
                        ++len;
                        fixed = fixed || !removable[order[i]];
                    }
                    if (fixed) len += order.size() + 1;
                    if (len > best_len) { best_len = len; best = r; }
                }
                if (!runs.empty()) keep_run[best] = 1;
            }
            for (std::size_t r = 0; r < runs.size(); ++r) {
                if (keep_run[r]) continue;
                for (std::size_t i = 0; i < order.size(); ++i) {
                    const bool inr = runs[r].first <= runs[r].second ? (i >= runs[r].first && i < runs[r].second)
                                                                     : (i >= runs[r].first || i < runs[r].second);
                    if (inr && removable[order[i]] && keep[order[i]]) {
                        keep[order[i]] = 0;
                        ++removed;
                    }
                }
            }
        }
        if (removed == 0) removed = repair_vertices(lateral);
        out.repaired += removed;
        if (removed == 0) break;
    }
    {
        // Diagnostics: contour edges must carry exactly one lateral face.
        std::unordered_map<std::uint64_t, int> cnt;
        for (const auto& f : lateral)
            for (int k = 0; k < 3; ++k) ++cnt[edge_key(gid[f.v[k]], gid[f.v[(k + 1) % 3]])];
        std::size_t missing = 0, extra = 0;
        for (auto e : contour_edges) {
            const int c = cnt.count(e) ? cnt[e] : 0;
            missing += c == 0;
            extra += c > 1;
        }
        if (missing || extra)
            out.warnings.push_back("slab z = " + std::to_string(L.z) + " .. " + std::to_string(U.z) + ": " +
                                   std::to_string(missing) + " contour edge(s) without and " + std::to_string(extra) +
                                   " with several lateral faces");
    }
    // Pinches left (two cones of kept tetrahedra touching at one slice vertex, both anchored on slice triangles):
    // the fans at the vertex that hold none of its contour edges get their own copy of it, moved into the cone the
    // fan closes around the vertex (along the mean of the unit vectors to the fan's other vertices, 1% of the
    // shortest fan edge), so that the surface is a 2-manifold and stays free of self-contact. (A vertical move
    // is not enough: the other sheet through the vertex can lean over the cone, and the copy would cross it.)
    std::vector<std::uint32_t> local_gid(lateral.size() * 3);
    for (std::size_t i = 0; i < lateral.size(); ++i)
        for (int k = 0; k < 3; ++k) local_gid[3 * i + k] = gid[lateral[i].v[k]];
    {
        std::unordered_map<std::uint32_t, std::vector<std::uint32_t>> faces_at;
        for (std::uint32_t i = 0; i < lateral.size(); ++i)
            for (auto v : lateral[i].v) faces_at[v].push_back(i);
        const double dz = pts.back().z - pts.front().z;
        for (const auto& [v, fs] : faces_at) {
            std::unordered_map<std::uint32_t, std::uint32_t> comp;
            for (auto i : fs) comp[i] = i;
            std::function<std::uint32_t(std::uint32_t)> find = [&](std::uint32_t x) {
                return comp[x] == x ? x : comp[x] = find(comp[x]);
            };
            std::unordered_map<std::uint32_t, std::vector<std::uint32_t>> by_edge;
            for (auto i : fs)
                for (auto w : lateral[i].v)
                    if (w != v) by_edge[w].push_back(i);
            for (const auto& [w, l] : by_edge) {
                if (l.size() <= 2 || is_low(v) == is_low(w)) {
                    for (std::size_t k = 1; k < l.size(); ++k) comp[find(l[k])] = find(l[0]);
                    continue;
                }
                // A non-manifold edge vw (two wedges of kept tetrahedra meeting only along it, each anchored on a
                // slice triangle, with unremovable outside tetrahedra between them): its faces belong together
                // only when their tetrahedra are joined around vw through kept tetrahedra (faces holding v and w).
                // Each wedge then forms its own fan at v, and the one without v's contour edges gets a copy of v
                // below, which takes the wedges apart.
                std::vector<std::uint32_t> star;
                for (auto t : vt[v])
                    if (keep[t] && std::find(tets[t].begin(), tets[t].end(), w) != tets[t].end()) star.push_back(t);
                std::unordered_map<std::uint32_t, std::uint32_t> run;
                for (auto t : star) run[t] = t;
                std::function<std::uint32_t(std::uint32_t)> rfind = [&](std::uint32_t x) {
                    return run[x] == x ? x : run[x] = rfind(run[x]);
                };
                for (std::size_t x = 0; x < star.size(); ++x)
                    for (std::size_t y = x + 1; y < star.size(); ++y) {
                        int common = 0;
                        for (auto p : tets[star[x]])
                            for (auto q : tets[star[y]]) common += p == q;
                        if (common == 3) run[rfind(star[x])] = rfind(star[y]);
                    }
                std::unordered_map<std::uint32_t, std::uint32_t> first_of_run;
                for (auto i : l) {
                    const auto it = run.find(lateral[i].tet);
                    if (it == run.end()) continue;
                    const auto r = rfind(lateral[i].tet);
                    const auto f = first_of_run.emplace(r, i).first->second;
                    comp[find(i)] = find(f);
                }
            }
            std::unordered_map<std::uint32_t, bool> has_contour;
            for (const auto& [w, l] : by_edge) {
                const bool ce = contour_edges.count(edge_key(gid[v], gid[w])) > 0;
                for (auto i : l) has_contour[find(i)] = has_contour[find(i)] || ce;
            }
            if (has_contour.size() <= 1) continue;
            for (const auto& [root, ce] : has_contour) {
                if (ce) continue;
                const std::uint32_t copy = static_cast<std::uint32_t>(out.vertices.size());
                Vec3 dir{0, 0, 0};
                double shortest = dz;
                for (const auto& [w, l] : by_edge) {
                    if (find(l[0]) != root) continue;
                    const Vec3 e = pts[w] - pts[v];
                    const double len = norm(e);
                    if (len <= 0) continue;
                    dir += e / len;
                    shortest = std::min(shortest, len);
                }
                const double dlen = norm(dir);
                Vec3 p = pts[v];
                if (dlen > 1e-9) p += dir * (0.01 * shortest / dlen);
                else p.z += is_low(v) ? 0.01 * dz : -0.01 * dz;
                out.vertices.push_back(p);
                ++out.split_vertices;
                for (auto i : fs)
                    if (find(i) == root)
                        for (int k = 0; k < 3; ++k)
                            if (lateral[i].v[k] == v) local_gid[3 * i + k] = copy;
            }
        }
    }
    // Emit, oriented away from the kept (solid) tetrahedron, or towards it for a void group.
    for (std::size_t i = 0; i < lateral.size(); ++i) {
        std::array<std::uint32_t, 3> t{local_gid[3 * i], local_gid[3 * i + 1], local_gid[3 * i + 2]};
        if (lateral[i].outward == void_group) std::swap(t[1], t[2]);
        out.triangles.push_back(t);
    }
    std::unordered_set<std::uint32_t> lower_ids(gid.begin(), gid.begin() + static_cast<std::ptrdiff_t>(nl)),
        upper_ids(gid.begin() + static_cast<std::ptrdiff_t>(nl), gid.end());
    // A lateral edge in a slice plane that is not a contour edge (a chord: a fold the next slab completes) must not
    // meet a contour of another group of that slice: the other group's wall or cap starts there, and the two would
    // touch (on staircase outlines a chord can run exactly through another contour's vertex).
    std::string chord;
    if (L.grid && U.grid) {
        std::vector<char> member_l(L.pts.size(), 0), member_u(U.pts.size(), 0);
        for (int c : lower.contours) member_l[c] = 1;
        for (int c : upper.contours) member_u[c] = 1;
        std::unordered_set<std::uint64_t> seen;
        for (const auto& f : lateral) {
            for (int k = 0; k < 3 && chord.empty(); ++k) {
                const std::uint32_t x = f.v[k], y = f.v[(k + 1) % 3];
                const auto key = edge_key(gid[x], gid[y]);
                if (contour_edges.count(key) || !seen.insert(key).second) continue;
                const Vec2 a = xy(x), c = xy(y);
                // An edge between the slices passes over the contours of other groups of either slice far from its
                // own end there only when the tiling reaches across the slab to a far vertex (a Delaunay
                // tetrahedron whose circumsphere spans a region of the other slice with no vertex of this group: a
                // sheet through the region). Near its end (within one slab spacing of it in plan) it is the
                // staircase of a label outline, whose neighbouring contours come within 1/8 voxel of each other;
                // there the walls are checked against each other for crossing (self-intersection) instead: counted
                // as a problem, these edges capped 257 of label 6's 319 capped groups (brain MRI, every slice,
                // voxel faces), and a capped group puts two lids across the slab where the region is solid on both
                // sides.
                const double slab = pts.back().z - pts.front().z;
                for (int side = 0; side < 2 && chord.empty(); ++side) {
                    const bool low = side == 0;
                    if (is_low(x) == is_low(y) && is_low(x) != low) continue;
                    const SliceData& sd = low ? L : U;
                    const auto& member = low ? member_l : member_u;
                    sd.grid->query(std::min(a.x, c.x), std::min(a.y, c.y), std::max(a.x, c.x), std::max(a.y, c.y),
                                   [&](EdgeRef e) {
                                       if (!chord.empty() || member[e.ring]) return;
                                       const auto& r = sd.pts[e.ring];
                                       const Vec2 &r0 = r[e.index], &r1 = r[(e.index + 1) % r.size()];
                                       if (!segments_meet(a, c, r0, r1)) return;
                                       if (is_low(x) != is_low(y)) {
                                           // Where it crosses, in plan, from its end in this slice.
                                           const Vec2 end = is_low(x) == low ? a : c, far = is_low(x) == low ? c : a;
                                           const double o0 = orient(r0, r1, end), o1 = orient(r0, r1, far);
                                           double from_end = point_segment_distance(end, r0, r1);
                                           if (o0 != o1) {
                                               const double t = o0 / (o0 - o1);
                                               from_end = std::hypot(t * (far.x - end.x), t * (far.y - end.y));
                                           }
                                           if (from_end <= slab) return;
                                       }
                                       chord = std::string(is_low(x) == is_low(y) ? "a chord in" : "an edge over") +
                                                   " slice z = " + number_text(sd.z) +
                                                   " that meets a contour of another group";
                                   });
                }
            }
            if (!chord.empty()) break;
        }
    }
    const std::string problem = group_surface_problem(out.triangles, first_triangle, contour_edges, lower_ids, upper_ids);
    if (chord.empty()) return problem;
    return problem.empty() ? chord : problem + ", " + chord;
}

/// A cap over a face of slice s (region-left rings with their global ids), bulging by `height` in direction `dir`
/// (+1 up, −1 down) with an elliptic profile of the distance to the boundary; flat when height is 0.
void cap_face(const std::vector<std::vector<Vec2>>& rings, const std::vector<std::vector<std::uint32_t>>& ids,
              double z, int dir, double height, bool solid, CapShape shape, Builder& out) {
    std::vector<Vec2> p2;
    std::vector<std::uint32_t> gids;
    std::vector<std::array<std::uint32_t, 2>> cons;
    std::unordered_set<std::uint64_t> boundary;
    for (std::size_t r = 0; r < rings.size(); ++r) {
        const std::uint32_t base = static_cast<std::uint32_t>(p2.size());
        const std::uint32_t n = static_cast<std::uint32_t>(rings[r].size());
        for (std::uint32_t i = 0; i < n; ++i) {
            p2.push_back(rings[r][i]);
            gids.push_back(ids[r][i]);
            cons.push_back({base + i, base + (i + 1) % n});
            boundary.insert(edge_key(ids[r][i], ids[r][(i + 1) % n]));
        }
    }
    const auto cdt = internal::constrained_delaunay(p2, cons);
    if (cdt.added_vertices || cdt.merged_points)
        out.warnings.push_back("cap at z = " + std::to_string(z) + ": the constrained triangulation merged or added " +
                               std::to_string(cdt.added_vertices + cdt.merged_points) + " vertices");
    const bool flip = solid != (dir > 0);
    const std::size_t first_tri = out.triangles.size();
    double region_a = 0;
    for (const auto& r : rings) region_a += modeling::signed_area(r);
    struct Tally {
        Builder& b; std::size_t first; double z, expected;
        ~Tally() {
            auto& v = b.volume[b.category];
            v.expected += expected;
            v.actual += z_flux(b, first, b.triangles.size(), z);
            ++v.count;
        }
    } tally{out, first_tri, z, (solid ? 1.0 : -1.0) * std::abs(region_a) * out.cap_half_height};
    auto emit = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
        if (flip) out.triangles.push_back({a, c, b});
        else out.triangles.push_back({a, b, c});
    };
    if (dir > 0) ++out.caps_up;
    else ++out.caps_down;
    if (height <= 0) {
        for (const auto& t : cdt.triangles)
            if (t.nesting % 2 == 1) emit(gids[t.v[0]], gids[t.v[1]], gids[t.v[2]]);
        return;
    }
    if (shape == CapShape::prism) {
        // A copy of every boundary vertex at z + dir·height; the wall quads (u, v, v', u') of the region-left rings
        // face right of each edge, i.e. out of the solid, when the cap goes up (turned for a cap going down); the lid
        // is the triangulation at the copies' height.
        const auto dome = static_cast<std::int32_t>(out.dome_base.size());
        out.dome_base.push_back(z);
        std::vector<std::uint32_t> top(p2.size());
        for (std::size_t i = 0; i < p2.size(); ++i) {
            top[i] = static_cast<std::uint32_t>(out.vertices.size());
            out.vertices.push_back({p2[i].x, p2[i].y, z + dir * height});
        }
        out.dome_of.resize(out.vertices.size(), -1);
        for (auto v : top) out.dome_of[v] = dome;
        for (const auto& c : cons) {
            const std::uint32_t u = gids[c[0]], v = gids[c[1]], u2 = top[c[0]], v2 = top[c[1]];
            if (dir > 0) {
                out.triangles.push_back({u, v, v2});
                out.triangles.push_back({u, v2, u2});
            } else {
                out.triangles.push_back({u, v2, v});
                out.triangles.push_back({u, u2, v2});
            }
        }
        for (const auto& t : cdt.triangles)
            if (t.nesting % 2 == 1) emit(top[t.v[0]], top[t.v[1]], top[t.v[2]]);
        return;
    }
    // Dome: a vertex at each triangle's centroid and at each interior edge's midpoint.
    struct NewVertex {
        Vec2 p;
        std::uint32_t id;
    };
    std::vector<NewVertex> added;
    std::unordered_map<std::uint64_t, std::uint32_t> mid;
    auto new_vertex = [&](const Vec2& p) {
        const std::uint32_t id = static_cast<std::uint32_t>(out.vertices.size());
        out.vertices.push_back({p.x, p.y, z});
        added.push_back({p, id});
        return id;
    };
    std::vector<std::array<std::uint32_t, 3>> tris;
    for (const auto& t : cdt.triangles) {
        if (t.nesting % 2 != 1) continue;
        const Vec2 a = p2[t.v[0]], b = p2[t.v[1]], c = p2[t.v[2]];
        const std::uint32_t g = new_vertex({(a.x + b.x + c.x) / 3, (a.y + b.y + c.y) / 3});
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t u = t.v[k], v = t.v[(k + 1) % 3];
            const std::uint64_t key = edge_key(gids[u], gids[v]);
            if (boundary.count(key)) {
                tris.push_back({gids[u], gids[v], g});
                continue;
            }
            auto it = mid.find(key);
            if (it == mid.end())
                it = mid.emplace(key, new_vertex({(p2[u].x + p2[v].x) / 2, (p2[u].y + p2[v].y) / 2})).first;
            tris.push_back({gids[u], it->second, g});
            tris.push_back({it->second, gids[v], g});
        }
    }
    // Heights from the distance to the boundary.
    std::vector<double> d(added.size(), 1e300);
    double dmax = 0;
    for (std::size_t i = 0; i < added.size(); ++i) {
        for (const auto& r : rings)
            for (std::size_t k = 0; k < r.size(); ++k)
                d[i] = std::min(d[i], point_segment_distance(added[i].p, r[k], r[(k + 1) % r.size()]));
        dmax = std::max(dmax, d[i]);
    }
    const auto dome = static_cast<std::int32_t>(out.dome_base.size());
    out.dome_base.push_back(z);
    out.dome_of.resize(out.vertices.size(), -1);
    for (std::size_t i = 0; i < added.size(); ++i) {
        const double s = dmax > 0 ? 1 - d[i] / dmax : 1;
        out.vertices[added[i].id].z = z + dir * height * std::sqrt(std::max(0.0, 1 - s * s));
        out.dome_of[added[i].id] = dome;
    }
    for (const auto& t : tris) emit(t[0], t[1], t[2]);
}

/// A staircase joint for a solids group capped instead (prism caps): the lower outline stands up to mid-height, the
/// upper one hangs down to it, and the mid-height plane is lidded only where one outline's region is not under the
/// other's — on L \ U facing up, on U \ L facing down; where both are there the solid goes straight through, as the
/// label's voxels do (a voxel of slice k reaches z_k ± h/2). The two outlines are overlaid at mid-height: every edge
/// is split where it meets an edge of the other side (exact orientation predicates; a proper crossing point is
/// rounded to double), the arrangement is triangulated (constrained Delaunay of the split edges), and each triangle
/// is lidded by which regions hold its centroid. `lower` / `upper`: region-left rings and their vertex ids. Returns
/// "" and leaves the triangles in `out`, or says why not (crossing constraints after rounding, two outlines touching
/// from opposite sides, a pinch) and leaves `out` as it was.
std::string staircase_joint(const std::vector<std::vector<Vec2>>& lower_rings,
                            const std::vector<std::vector<std::uint32_t>>& lower_ids,
                            const std::vector<std::vector<Vec2>>& upper_rings,
                            const std::vector<std::vector<std::uint32_t>>& upper_ids, double z_lower, double z_upper,
                            std::int32_t slab, Builder& out) {
    struct Edge {
        Vec2 a, b;
        std::uint32_t ia, ib;
        std::vector<std::pair<double, Vec2>> splits;  // (parameter along ab, point)
    };
    std::vector<Edge> edges[2];
    const std::vector<std::vector<Vec2>>* rings[2] = {&lower_rings, &upper_rings};
    const std::vector<std::vector<std::uint32_t>>* ids[2] = {&lower_ids, &upper_ids};
    double lo_x = 1e300, lo_y = 1e300, hi_x = -1e300, hi_y = -1e300, length = 0;
    for (int s = 0; s < 2; ++s)
        for (std::size_t r = 0; r < rings[s]->size(); ++r) {
            const auto& ring = (*rings[s])[r];
            const std::size_t n = ring.size();
            for (std::size_t k = 0; k < n; ++k) {
                edges[s].push_back({ring[k], ring[(k + 1) % n], (*ids[s])[r][k], (*ids[s])[r][(k + 1) % n], {}});
                lo_x = std::min(lo_x, ring[k].x);
                lo_y = std::min(lo_y, ring[k].y);
                hi_x = std::max(hi_x, ring[k].x);
                hi_y = std::max(hi_y, ring[k].y);
                length += std::hypot(ring[(k + 1) % n].x - ring[k].x, ring[(k + 1) % n].y - ring[k].y);
            }
        }
    if (edges[0].empty() || edges[1].empty()) return "a side without contours";
    // Parameter of p along ab (p on the line ab), by the longer axis.
    auto param = [](const Vec2& a, const Vec2& b, const Vec2& p) {
        return std::abs(b.x - a.x) >= std::abs(b.y - a.y) ? (p.x - a.x) / (b.x - a.x) : (p.y - a.y) / (b.y - a.y);
    };
    auto same = [](const Vec2& p, const Vec2& q) { return p.x == q.x && p.y == q.y; };
    auto add_split = [&](Edge& e, const Vec2& p) {
        if (same(p, e.a) || same(p, e.b)) return;
        e.splits.push_back({param(e.a, e.b, p), p});
    };
    // A vertex within snap_m of the other side's edge is taken to lie on it (split there; a point traced at 45°
    // by marching squares and rounded lies 1e-14 off the other slice's edge through it, which would leave a sliver
    // lid between them); otherwise the exact orientation.
    const double snap_m = 1e-9 * std::max({1.0, hi_x - lo_x, hi_y - lo_y, std::abs(lo_x), std::abs(lo_y)});
    auto side_of = [&](const Vec2& a, const Vec2& b, const Vec2& c) {
        const double len = std::hypot(b.x - a.x, b.y - a.y);
        const double cr = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        if (std::abs(cr) <= snap_m * len) return 0;
        return orientation_2d(a, b, c);
    };
    // Upper edges in a grid of cells about two mean edge lengths wide.
    const double cell = std::max(2 * length / static_cast<double>(edges[0].size() + edges[1].size()), 1e-9);
    const auto nx = static_cast<long>(std::floor((hi_x - lo_x) / cell)) + 1;
    auto cx = [&](double x) { return static_cast<long>(std::floor((x - lo_x) / cell)); };
    auto cy = [&](double y) { return static_cast<long>(std::floor((y - lo_y) / cell)); };
    std::unordered_map<long, std::vector<std::uint32_t>> grid;
    for (std::uint32_t k = 0; k < edges[1].size(); ++k) {
        const auto& e = edges[1][k];
        for (long x = cx(std::min(e.a.x, e.b.x)); x <= cx(std::max(e.a.x, e.b.x)); ++x)
            for (long y = cy(std::min(e.a.y, e.b.y)); y <= cy(std::max(e.a.y, e.b.y)); ++y) grid[y * nx + x].push_back(k);
    }
    std::vector<std::uint32_t> seen(edges[1].size(), 0xFFFFFFFFu);
    for (std::uint32_t i = 0; i < edges[0].size(); ++i) {
        auto& e = edges[0][i];
        const Vec2 a = e.a, b = e.b;
        for (long x = cx(std::min(a.x, b.x)); x <= cx(std::max(a.x, b.x)); ++x)
            for (long y = cy(std::min(a.y, b.y)); y <= cy(std::max(a.y, b.y)); ++y) {
                const auto it = grid.find(y * nx + x);
                if (it == grid.end()) continue;
                for (auto k : it->second) {
                    if (seen[k] == i) continue;
                    seen[k] = i;
                    auto& f = edges[1][k];
                    const Vec2 c = f.a, d = f.b;
                    if (std::max(a.x, b.x) < std::min(c.x, d.x) || std::max(c.x, d.x) < std::min(a.x, b.x) ||
                        std::max(a.y, b.y) < std::min(c.y, d.y) || std::max(c.y, d.y) < std::min(a.y, b.y))
                        continue;
                    const int o1 = side_of(a, b, c), o2 = side_of(a, b, d), o3 = side_of(c, d, a),
                              o4 = side_of(c, d, b);
                    auto inside = [&](const Vec2& p, const Vec2& q, const Vec2& r) {  // r on line pq strictly inside
                        const double t = param(p, q, r);
                        return t > 0 && t < 1;
                    };
                    if (o1 == 0 && o2 == 0) {  // collinear: overlap splits at the endpoints inside the other
                        if (inside(a, b, c)) add_split(e, c);
                        if (inside(a, b, d)) add_split(e, d);
                        if (inside(c, d, a)) add_split(f, a);
                        if (inside(c, d, b)) add_split(f, b);
                        continue;
                    }
                    if (o1 * o2 > 0 || o3 * o4 > 0) continue;
                    if (o1 == 0) add_split(e, c);
                    if (o2 == 0) add_split(e, d);
                    if (o3 == 0) add_split(f, a);
                    if (o4 == 0) add_split(f, b);
                    if (o1 && o2 && o3 && o4) {
                        const double ux = b.x - a.x, uy = b.y - a.y, vx = d.x - c.x, vy = d.y - c.y;
                        const double t = ((c.x - a.x) * vy - (c.y - a.y) * vx) / (ux * vy - uy * vx);
                        const Vec2 p{a.x + t * ux, a.y + t * uy};
                        add_split(e, p);
                        add_split(f, p);
                    }
                }
            }
    }
    // Mid-height vertices: one per distinct point of the overlay.
    const double z_mid = 0.5 * (z_lower + z_upper);
    const std::size_t first_vertex = out.vertices.size(), first_triangle = out.triangles.size();
    std::map<std::pair<double, double>, std::uint32_t> at_point;
    std::vector<Vec2> p2;
    auto mid_id = [&](const Vec2& p) {
        auto it = at_point.find({p.x, p.y});
        if (it != at_point.end()) return it->second;
        const auto local = static_cast<std::uint32_t>(p2.size());
        p2.push_back(p);
        at_point.emplace(std::make_pair(p.x, p.y), local);
        return local;
    };
    std::vector<std::array<std::uint32_t, 2>> cons;
    std::vector<std::vector<std::uint32_t>> chains[2];
    for (int s = 0; s < 2; ++s)
        for (auto& e : edges[s]) {
            std::sort(e.splits.begin(), e.splits.end(),
                      [](const auto& u, const auto& v) { return u.first < v.first; });
            std::vector<std::uint32_t> chain{mid_id(e.a)};
            for (const auto& sp : e.splits)
                if (!(sp.first > 0 && sp.first < 1)) return "a split point off its edge after rounding";
                else if (mid_id(sp.second) != chain.back()) chain.push_back(mid_id(sp.second));
            chain.push_back(mid_id(e.b));
            for (std::size_t k = 0; k + 1 < chain.size(); ++k) cons.push_back({chain[k], chain[k + 1]});
            chains[s].push_back(std::move(chain));
        }
    const auto cdt = internal::constrained_delaunay(p2, cons);
    if (cdt.added_vertices || cdt.merged_points) return "the overlay's edges cross after rounding";
    Rings lower_r(lower_rings.begin(), lower_rings.end()), upper_r(upper_rings.begin(), upper_rings.end());
    std::vector<std::uint32_t> gid(p2.size());
    for (std::size_t k = 0; k < p2.size(); ++k) {
        gid[k] = static_cast<std::uint32_t>(out.vertices.size());
        out.vertices.push_back({p2[k].x, p2[k].y, z_mid});
    }
    // Walls: the lower edge (u, v) at z_lower fans to its chain at mid-height, facing out (right of the edge); the
    // upper edge likewise from z_upper.
    for (int s = 0; s < 2; ++s)
        for (std::size_t k = 0; k < edges[s].size(); ++k) {
            const std::uint32_t u = edges[s][k].ia, v = edges[s][k].ib;
            const auto& ch = chains[s][k];
            const std::size_t m = ch.size() - 1;
            if (s == 0) {
                out.triangles.push_back({u, v, gid[ch[m]]});
                for (std::size_t j = m; j-- > 0;) out.triangles.push_back({u, gid[ch[j + 1]], gid[ch[j]]});
            } else {
                out.triangles.push_back({u, gid[ch[m]], v});
                for (std::size_t j = 0; j < m; ++j) out.triangles.push_back({u, gid[ch[j]], gid[ch[j + 1]]});
            }
        }
    // Which sheet each triangle is on: 0 the lower one (lower walls, lids facing up), 1 the upper one.
    std::vector<char> sheet(out.triangles.size() - first_triangle, 1);
    {
        std::size_t lower_walls = 0;  // the lower edge k has chain size triangles
        for (std::size_t k = 0; k < edges[0].size(); ++k) lower_walls += chains[0][k].size();
        std::fill(sheet.begin(), sheet.begin() + static_cast<long>(lower_walls), 0);
    }
    // Which regions hold each triangle: from outside (a hull edge), each step across an edge of the lower outline
    // flips "in the lower region", across an edge of the upper one "in the upper region" (even-odd, as
    // point_in_rings, without a ring walk per triangle).
    std::vector<int> region(cdt.triangles.size(), -1);
    {
        std::unordered_map<std::uint64_t, int> bits;  // local edge -> 1 lower, 2 upper, 3 both
        for (int s = 0; s < 2; ++s)
            for (const auto& ch : chains[s])
                for (std::size_t k = 0; k + 1 < ch.size(); ++k) bits[edge_key(ch[k], ch[k + 1])] |= 1 << s;
        std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> tri_at;
        for (std::uint32_t t = 0; t < cdt.triangles.size(); ++t)
            for (int k = 0; k < 3; ++k)
                tri_at[edge_key(cdt.triangles[t].v[k], cdt.triangles[t].v[(k + 1) % 3])].push_back(t);
        auto flips = [&](std::uint64_t key) {
            const auto it = bits.find(key);
            return it == bits.end() ? 0 : it->second;
        };
        std::vector<std::uint32_t> queue;
        for (std::uint32_t t = 0; t < cdt.triangles.size(); ++t)
            for (int k = 0; k < 3; ++k) {
                const auto key = edge_key(cdt.triangles[t].v[k], cdt.triangles[t].v[(k + 1) % 3]);
                if (region[t] < 0 && tri_at[key].size() == 1) {
                    region[t] = flips(key);
                    queue.push_back(t);
                }
            }
        for (std::size_t q = 0; q < queue.size(); ++q) {
            const auto t = queue[q];
            for (int k = 0; k < 3; ++k) {
                const auto key = edge_key(cdt.triangles[t].v[k], cdt.triangles[t].v[(k + 1) % 3]);
                for (auto o : tri_at[key])
                    if (o != t && region[o] < 0) {
                        region[o] = region[t] ^ flips(key);
                        queue.push_back(o);
                    }
            }
        }
    }
    for (std::size_t ti = 0; ti < cdt.triangles.size(); ++ti) {
        const auto& t = cdt.triangles[ti];
        const Vec2 c{(p2[t.v[0]].x + p2[t.v[1]].x + p2[t.v[2]].x) / 3, (p2[t.v[0]].y + p2[t.v[1]].y + p2[t.v[2]].y) / 3};
        const bool in_l = region[ti] >= 0 ? (region[ti] & 1) != 0 : point_in_rings(lower_r, c),
                   in_u = region[ti] >= 0 ? (region[ti] & 2) != 0 : point_in_rings(upper_r, c);
        if (in_l && !in_u) {
            out.triangles.push_back({gid[t.v[0]], gid[t.v[1]], gid[t.v[2]]});
            sheet.push_back(0);
        } else if (in_u && !in_l) {
            out.triangles.push_back({gid[t.v[0]], gid[t.v[2]], gid[t.v[1]]});
            sheet.push_back(1);
        }
    }
    // Where the two outlines run along one edge with their regions on opposite sides (a voxel of the lower slice
    // meeting one of the upper slice along an edge only), four triangles meet at the mid-height edge. There the two
    // sheets are kept apart: at every end of such an edge the upper sheet's triangles move onto a copy of the
    // vertex raised by 1 % of the spacing (as the pinch copies of the tiling), and where the two sheets go on into
    // each other (an edge with a lower- and an upper-sheet triangle) the gap of height 0.01 h is closed by a
    // vertical filler in the plane of that edge. The voxels' edge contact becomes two surfaces 0.01 h apart.
    {
        const std::size_t nt = out.triangles.size() - first_triangle;
        std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> at_edge;  // local triangle indexes
        for (std::uint32_t t = 0; t < nt; ++t)
            for (int k = 0; k < 3; ++k)
                at_edge[edge_key(out.triangles[first_triangle + t][k], out.triangles[first_triangle + t][(k + 1) % 3])]
                    .push_back(t);
        std::map<std::uint32_t, std::uint32_t> copy_of;  // vertex -> its raised copy
        for (const auto& [key, l] : at_edge)
            if (l.size() == 4)
                for (auto v : {static_cast<std::uint32_t>(key >> 32), static_cast<std::uint32_t>(key)}) copy_of[v] = 0;
        const double raise = 0.01 * (z_upper - z_lower);
        for (auto& [v, c] : copy_of) {  // in vertex order: deterministic
            c = static_cast<std::uint32_t>(out.vertices.size());
            Vec3 p = out.vertices[v];
            p.z += raise;
            out.vertices.push_back(p);
        }
        if (!copy_of.empty()) {
            auto star = [&](std::uint32_t v) {
                const auto it = copy_of.find(v);
                return it == copy_of.end() ? v : it->second;
            };
            // Fillers first, from the edges as they are: every edge with one triangle of each sheet and a moved end.
            std::vector<std::array<std::uint32_t, 3>> fillers;
            for (std::uint32_t t = 0; t < nt; ++t) {
                if (sheet[t] != 0) continue;
                const auto tri = out.triangles[first_triangle + t];
                for (int k = 0; k < 3; ++k) {
                    const std::uint32_t a = tri[k], b = tri[(k + 1) % 3];  // a -> b in the lower-sheet triangle
                    const auto& l = at_edge[edge_key(a, b)];
                    if (l.size() != 2) continue;
                    const std::uint32_t other = l[0] == t ? l[1] : l[0];
                    if (sheet[other] != 1) continue;
                    const std::uint32_t as = star(a), bs = star(b);
                    if (as == a && bs == b) continue;
                    if (as != a && bs != b) {
                        fillers.push_back({b, a, as});
                        fillers.push_back({b, as, bs});
                    } else if (as != a) {
                        fillers.push_back({b, a, as});
                    } else {
                        fillers.push_back({b, a, bs});
                    }
                }
            }
            for (std::uint32_t t = 0; t < nt; ++t)
                if (sheet[t] == 1)
                    for (auto& w : out.triangles[first_triangle + t]) w = star(w);
            out.triangles.insert(out.triangles.end(), fillers.begin(), fillers.end());
        }
    }
    // Pinches: a mid-height vertex where the joint's triangles form more than one fan (two lids meeting at a corner
    // only, as voxels of a checkerboard do). Each fan but the largest gets a copy of the vertex moved 1 % of the way
    // to the centroid of its fan's other vertices (as the pinch copies of the tiling).
    {
        std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> at_edge;
        std::map<std::uint32_t, std::vector<std::uint32_t>> at_vertex;
        for (std::uint32_t t = first_triangle; t < out.triangles.size(); ++t)
            for (int k = 0; k < 3; ++k) {
                const auto v = out.triangles[t][k];
                at_edge[edge_key(v, out.triangles[t][(k + 1) % 3])].push_back(t);
                if (v >= first_vertex) at_vertex[v].push_back(t);
            }
        for (const auto& [v, ts] : at_vertex) {
            std::unordered_map<std::uint32_t, std::uint32_t> parent;
            for (auto t : ts) parent[t] = t;
            std::function<std::uint32_t(std::uint32_t)> find = [&](std::uint32_t x) {
                return parent[x] == x ? x : parent[x] = find(parent[x]);
            };
            for (auto t : ts)
                for (auto w : out.triangles[t])
                    if (w != v) {
                        const auto& l = at_edge[edge_key(v, w)];
                        if (l.size() == 2) parent[find(l[0])] = find(l[1]);
                    }
            std::map<std::uint32_t, std::vector<std::uint32_t>> fans;
            for (auto t : ts) fans[find(t)].push_back(t);
            if (fans.size() < 2) continue;
            std::uint32_t keep = fans.begin()->first;
            for (const auto& [r, l] : fans)
                if (l.size() > fans[keep].size()) keep = r;
            for (const auto& [r, l] : fans) {
                if (r == keep) continue;
                Vec3 c{0, 0, 0};
                double n = 0;
                for (auto t : l)
                    for (auto w : out.triangles[t])
                        if (w != v) {
                            c = {c.x + out.vertices[w].x, c.y + out.vertices[w].y, c.z + out.vertices[w].z};
                            n += 1;
                        }
                const Vec3 p = out.vertices[v];
                const auto copy = static_cast<std::uint32_t>(out.vertices.size());
                out.vertices.push_back({p.x + 0.01 * (c.x / n - p.x), p.y + 0.01 * (c.y / n - p.y),
                                        p.z + 0.01 * (c.z / n - p.z)});
                for (auto t : l) {
                    for (auto w : out.triangles[t]) {
                        if (w == v) continue;
                        auto& old_list = at_edge[edge_key(v, w)];
                        old_list.erase(std::remove(old_list.begin(), old_list.end(), t), old_list.end());
                        at_edge[edge_key(copy, w)].push_back(t);
                    }
                    for (auto& w : out.triangles[t])
                        if (w == v) w = copy;
                }
            }
        }
    }
    // No sliver: every triangle of the joint has an area above check_mesh's degenerate bound.
    for (std::size_t t = first_triangle; t < out.triangles.size(); ++t) {
        const auto& tri = out.triangles[t];
        const Vec3 e0 = out.vertices[tri[1]] - out.vertices[tri[0]], e1 = out.vertices[tri[2]] - out.vertices[tri[1]],
                   e2 = out.vertices[tri[0]] - out.vertices[tri[2]];
        const double longest = std::max({norm(e0), norm(e1), norm(e2)});
        if (!(norm(cross(e0, e2)) > 1e-8 * longest * longest)) {
            out.triangles.resize(first_triangle);
            out.vertices.resize(first_vertex);
            return "a sliver triangle at mid-height";
        }
    }
    // The joint must be an oriented manifold strip whose border is exactly the group's contour edges.
    std::unordered_set<std::uint64_t> contour_edges;
    std::unordered_set<std::uint32_t> lo_set, up_set;
    for (const auto& e : edges[0]) {
        contour_edges.insert(edge_key(e.ia, e.ib));
        lo_set.insert(e.ia);
    }
    for (const auto& e : edges[1]) {
        contour_edges.insert(edge_key(e.ia, e.ib));
        up_set.insert(e.ia);
    }
    std::unordered_map<std::uint64_t, std::pair<int, int>> uses;
    for (std::size_t t = first_triangle; t < out.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t a = out.triangles[t][k], b = out.triangles[t][(k + 1) % 3];
            auto& u = uses[edge_key(a, b)];
            (a < b ? u.first : u.second) += 1;
        }
    std::size_t bad = 0;
    for (const auto& [key, u] : uses)
        bad += contour_edges.count(key) ? u.first + u.second != 1 : !(u.first == 1 && u.second == 1);
    std::string problem = bad ? std::to_string(bad) + " edge(s) of the joint not in two triangles" : "";
    if (problem.empty()) problem = group_surface_problem(out.triangles, first_triangle, contour_edges, lo_set, up_set);
    if (!problem.empty()) {
        out.triangles.resize(first_triangle);
        out.vertices.resize(first_vertex);
        return problem;
    }
    out.joint_vertex.resize(out.vertices.size(), 0);
    std::fill(out.joint_vertex.begin() + static_cast<long>(first_vertex), out.joint_vertex.end(), slab + 1);
    double al = 0, au = 0;
    for (const auto& r : lower_rings) al += modeling::signed_area(r);
    for (const auto& r : upper_rings) au += modeling::signed_area(r);
    const double h = z_upper - z_lower;
    auto& v = out.volume["staircase_joint"];
    v.expected += 0.5 * (al + au) * h;
    v.actual += z_flux(out, first_triangle, out.triangles.size(), z_lower) + h * au;
    ++v.count;
    return "";
}

/// mesh_self_intersects over the triangles near the `changed` ones only (those whose boxes meet a changed
/// triangle's box): every pair that involves a changed triangle is among them. `pairs` receives the pairs found
/// there, in indexes of `mesh`, and the pairs of `previous` in which neither triangle changed (their geometry is
/// the same). Same return values as mesh_self_intersects.
int self_intersections_near(const TriangleMesh& mesh, const std::vector<char>& changed,
                            const std::vector<std::array<std::size_t, 2>>& previous,
                            std::vector<std::array<std::size_t, 2>>& pairs) {
    struct B {
        Vec3 lo, hi;
    };
    auto box = [&](std::size_t t) {
        const auto& tr = mesh.triangles[t];
        B b{mesh.vertices[tr[0]], mesh.vertices[tr[0]]};
        for (int k = 1; k < 3; ++k) {
            const Vec3& p = mesh.vertices[tr[k]];
            b.lo = {std::min(b.lo.x, p.x), std::min(b.lo.y, p.y), std::min(b.lo.z, p.z)};
            b.hi = {std::max(b.hi.x, p.x), std::max(b.hi.y, p.y), std::max(b.hi.z, p.z)};
        }
        return b;
    };
    std::vector<std::size_t> moved;
    double extent = 0;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
        if (changed[t]) {
            moved.push_back(t);
            const B b = box(t);
            extent = std::max({extent, b.hi.x - b.lo.x, b.hi.y - b.lo.y, b.hi.z - b.lo.z});
        }
    pairs.clear();
    for (const auto& p : previous)
        if (!changed[p[0]] && !changed[p[1]]) pairs.push_back(p);
    if (moved.empty()) return pairs.empty() ? 0 : 1;
    // Cells as large as the largest changed triangle: each changed box is in at most 8 of them.
    const double cell = std::max(extent, 1e-9);
    std::unordered_map<std::uint64_t, std::vector<std::size_t>> grid;
    auto key = [&](long x, long y, long z) {
        return (static_cast<std::uint64_t>(x & 0x1FFFFF) << 42) | (static_cast<std::uint64_t>(y & 0x1FFFFF) << 21) |
               static_cast<std::uint64_t>(z & 0x1FFFFF);
    };
    auto cellof = [&](double v) { return static_cast<long>(std::floor(v / cell)); };
    for (auto t : moved) {
        const B b = box(t);
        for (long x = cellof(b.lo.x); x <= cellof(b.hi.x); ++x)
            for (long y = cellof(b.lo.y); y <= cellof(b.hi.y); ++y)
                for (long z = cellof(b.lo.z); z <= cellof(b.hi.z); ++z) grid[key(x, y, z)].push_back(t);
    }
    std::vector<char> near(mesh.triangles.size(), 0);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        if (changed[t]) { near[t] = 1; continue; }
        const B b = box(t);
        const long x0 = cellof(b.lo.x), x1 = cellof(b.hi.x), y0 = cellof(b.lo.y), y1 = cellof(b.hi.y),
                   z0 = cellof(b.lo.z), z1 = cellof(b.hi.z);
        if ((x1 - x0 + 1) * (y1 - y0 + 1) * (z1 - z0 + 1) > 4096) { near[t] = 1; continue; }  // a huge triangle
        for (long x = x0; x <= x1 && !near[t]; ++x)
            for (long y = y0; y <= y1 && !near[t]; ++y)
                for (long z = z0; z <= z1 && !near[t]; ++z) {
                    const auto it = grid.find(key(x, y, z));
                    if (it == grid.end()) continue;
                    for (auto m : it->second) {
                        const B o = box(m);
                        if (o.lo.x <= b.hi.x && b.lo.x <= o.hi.x && o.lo.y <= b.hi.y && b.lo.y <= o.hi.y &&
                            o.lo.z <= b.hi.z && b.lo.z <= o.hi.z) { near[t] = 1; break; }
                    }
                }
    }
    TriangleMesh sub;
    std::vector<std::size_t> sub_to_mesh;
    std::unordered_map<std::uint32_t, std::uint32_t> vmap;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        if (!near[t]) continue;
        std::array<std::uint32_t, 3> tr{};
        for (int k = 0; k < 3; ++k) {
            const auto v = mesh.triangles[t][k];
            auto it = vmap.find(v);
            if (it == vmap.end()) {
                it = vmap.emplace(v, static_cast<std::uint32_t>(sub.vertices.size())).first;
                sub.vertices.push_back(mesh.vertices[v]);
            }
            tr[k] = it->second;
        }
        sub.triangles.push_back(tr);
        sub_to_mesh.push_back(t);
    }
    std::vector<std::array<std::size_t, 2>> local;
    const int si = mesh_self_intersects(sub, local);
    if (si < 0) return -1;
    std::set<std::array<std::size_t, 2>> all;
    for (auto p : pairs) all.insert({std::min(p[0], p[1]), std::max(p[0], p[1])});
    for (const auto& p : local) {
        const std::size_t a = sub_to_mesh[p[0]], b = sub_to_mesh[p[1]];
        all.insert({std::min(a, b), std::max(a, b)});
    }
    pairs.assign(all.begin(), all.end());
    return pairs.empty() ? 0 : 1;
}

/// Height of a prism cap inside a slab, in slice spacings: the lids of two caps facing each other across the slab (a
/// region that ends under one whose outline shares an edge or a vertex with it in plan, or the two sides of a group
/// capped instead) stay 0.002 h apart instead of touching, for 0.2 % of the caps' volume.
constexpr double kPrismMid = 0.499;

/// The stack's local frame (see reconstruct_surface): moves the stack there on construction; restore() moves the
/// stack and the mesh back, giving every input vertex its exact input coordinates.
class LocalFrame {
public:
    explicit LocalFrame(ContourStack& stack) {
        m_origin = {1e300, 1e300, stack.slices.front().z};
        for (const auto& s : stack.slices)
            for (const auto& c : s.contours)
                for (const auto& p : c.points) m_origin = {std::min(m_origin.x, p.x), std::min(m_origin.y, p.y), m_origin.z};
        if (!(m_origin.x < 1e300)) m_origin = {0, 0, m_origin.z};
        // Data already near its origin (within 4 extents of it, e.g. DICOM mm about the isocentre) is left where it
        // is: the frame exists for coordinates far from their origin (map grids, 1e6 m offsets).
        double extent = 0, reach = std::abs(stack.slices.back().z) + std::abs(stack.slices.front().z);
        for (const auto& s : stack.slices)
            for (const auto& c : s.contours)
                for (const auto& p : c.points) {
                    extent = std::max({extent, p.x - m_origin.x, p.y - m_origin.y});
                    reach = std::max({reach, std::abs(p.x), std::abs(p.y)});
                }
        extent = std::max(extent, stack.slices.back().z - stack.slices.front().z);
        if (reach <= 4 * extent) m_origin = {0, 0, 0};
        m_slices.resize(stack.slices.size());
        for (std::size_t i = 0; i < stack.slices.size(); ++i) {
            auto& s = stack.slices[i];
            auto& m = m_slices[i];
            m.z = s.z;
            s.z -= m_origin.z;
            m.local_z = s.z;
            for (auto& c : s.contours)
                for (auto& p : c.points) {
                    const Vec2 local{p.x - m_origin.x, p.y - m_origin.y};
                    m.original.emplace(key(local), p);
                    p = local;
                }
        }
    }
    double input_z(std::size_t i) const { return m_slices[i].z; }
    /// Slice i of the stack in input coordinates (for error messages).
    Slice input_slice(std::size_t i, const Slice& local) const {
        Slice s = local;
        s.z = m_slices[i].z;
        for (auto& c : s.contours)
            for (auto& p : c.points) p = back(i, p);
        return s;
    }
    /// Back to input coordinates: `slice_begin[i]..slice_begin[i + 1]` are the mesh vertices of slice i (numbered
    /// slice by slice), the last entry the end of them.
    void restore(ContourStack& stack, TriangleMesh& mesh, const std::vector<std::size_t>& slice_begin) const {
        for (std::size_t i = 0; i < stack.slices.size(); ++i) {
            auto& s = stack.slices[i];
            s.z = m_slices[i].z;
            for (auto& c : s.contours)
                for (auto& p : c.points) p = back(i, p);
        }
        std::vector<char> done(mesh.vertices.size(), 0);
        for (std::size_t i = 0; i + 1 < slice_begin.size() && i < m_slices.size(); ++i)
            for (std::size_t v = slice_begin[i]; v < slice_begin[i + 1]; ++v) {
                const Vec2 p = back(i, {mesh.vertices[v].x, mesh.vertices[v].y});
                mesh.vertices[v] = {p.x, p.y, m_slices[i].z};
                done[v] = 1;
            }
        for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
            if (!done[v]) mesh.vertices[v] += m_origin;
    }

private:
    struct SliceFrame {
        double z = 0, local_z = 0;
        std::unordered_map<std::pair<std::uint64_t, std::uint64_t>, Vec2, PairHash> original;
    };
    static std::pair<std::uint64_t, std::uint64_t> key(const Vec2& p) {
        std::uint64_t a, b;
        std::memcpy(&a, &p.x, 8);
        std::memcpy(&b, &p.y, 8);
        return {a, b};
    }
    Vec2 back(std::size_t slice, const Vec2& local) const {
        const auto& m = m_slices[slice].original;
        const auto it = m.find(key(local));
        return it != m.end() ? it->second : Vec2{local.x + m_origin.x, local.y + m_origin.y};
    }
    Vec3 m_origin;
    std::vector<SliceFrame> m_slices;
};

}  // namespace

Reconstruction reconstruct_surface(ContourStack& stack, const ReconstructOptions& options) {
    const std::string loc = stack.source + ": stack '" + stack.name + "'";
    if (stack.slices.empty()) throw InputError(loc, "no slices; expected at least 1");
    if (!(options.threshold >= 0 && options.threshold <= 0.5))
        throw InputError(loc, "threshold = " + std::to_string(options.threshold) + " is not in [0, 0.5]");
    for (std::size_t i = 1; i < stack.slices.size(); ++i)
        if (!(stack.slices[i].z > stack.slices[i - 1].z))
            throw InputError(loc, "slice " + std::to_string(i) + " z = " + std::to_string(stack.slices[i].z) +
                                      " is not above the previous slice z = " +
                                      std::to_string(stack.slices[i - 1].z) + "; expected increasing z");
    Reconstruction result;
    auto& rep = result.report;
    const std::size_t S = stack.slices.size();
    // Local frame: every decision below (orientation, nesting, overlaps, simplification, conforming, Delaunay,
    // repairs, checks) sees coordinates relative to the stack's lower bounding corner, so that a translated stack
    // gives the same mesh (bit for bit when the translation is exact in double) in the same time. The input
    // vertices get their own coordinates back at the end (looked up, not recomputed as local + origin).
    const LocalFrame frame(stack);
    rep.slices = S;
    if (!(options.simplify_fraction >= 0 && options.simplify_fraction <= 0.1))
        throw InputError(loc, "simplify_fraction = " + std::to_string(options.simplify_fraction) +
                                  " is not in [0, 0.1]");
    std::vector<SliceForest> forests(S);
    for (std::size_t i = 0; i < S; ++i) {
        // Simplification at a fraction of the nearer neighbouring slice (see ReconstructOptions::simplify_fraction);
        // kept only when the simplified slice is still valid (no crossings), else the input contours are used.
        auto& slice = stack.slices[i];
        double spacing = 1e300;
        if (i > 0) spacing = std::min(spacing, slice.z - stack.slices[i - 1].z);
        if (i + 1 < S) spacing = std::min(spacing, stack.slices[i + 1].z - slice.z);
        const double tol = S > 1 ? options.simplify_fraction * spacing : 0.0;
        bool simplified = false;
        if (tol > 0) {
            Slice s2 = slice;
            std::size_t dropped = 0;
            for (auto& c : s2.contours) {
                const std::size_t before = c.points.size();
                c.points = simplify_ring(c.points, tol);
                dropped += before - c.points.size();
            }
            if (dropped) {
                try {
                    forests[i] = orient_and_nest(s2, loc);
                    slice = std::move(s2);
                    simplified = true;
                    rep.simplified_vertices += dropped;
                    rep.simplify_tolerance_max = std::max(rep.simplify_tolerance_max, tol);
                } catch (const InputError&) {
                    rep.warnings.push_back("slice z = " + std::to_string(slice.z) +
                                           ": simplified contours would cross; the input contours are used");
                }
            }
        }
        if (!simplified) {
            try {
                forests[i] = orient_and_nest(slice, loc);
            } catch (const InputError&) {
                // The message names coordinates: say it in the input's frame.
                Slice input = frame.input_slice(i, slice);
                orient_and_nest(input, loc);
                throw;
            }
        }
        rep.contours += stack.slices[i].contours.size();
        for (const auto& c : stack.slices[i].contours) rep.contour_vertices += c.points.size();
    }
    rep.contour_vertices += rep.simplified_vertices;  // counted as input
    // Conform and number the vertices.
    Builder b;
    std::vector<SliceData> data(S);
    std::vector<std::size_t> slice_vertex_begin;  // vertices of slice i: [begin[i], begin[i + 1]), then the end
    for (std::size_t i = 0; i < S; ++i) {
        auto& d = data[i];
        slice_vertex_begin.push_back(b.vertices.size());
        d.z = stack.slices[i].z;
        for (const auto& c : stack.slices[i].contours) d.pts.push_back(drop_collinear(c.points));
        double diag = 0;
        for (const auto& c : d.pts)
            for (const auto& p : c) diag = std::max({diag, std::abs(p.x), std::abs(p.y)});
        rep.added_vertices += conform_slice(d.pts, 1e-7 * std::max(diag, 1.0));
        for (const auto& c : d.pts) {
            std::vector<std::uint32_t> ids;
            for (const auto& p : c) {
                ids.push_back(static_cast<std::uint32_t>(b.vertices.size()));
                b.vertices.push_back({p.x, p.y, d.z});
            }
            d.ids.push_back(std::move(ids));
        }
        std::size_t edges = 0;
        for (const auto& c : d.pts) edges += c.size();
        d.grid = std::make_shared<SegmentGrid>(d.pts, edges);
    }
    slice_vertex_begin.push_back(b.vertices.size());
    auto face_of = [&](std::size_t s, int outer, const std::vector<int>& inner, bool void_face) {
        Rings r{data[s].pts[outer]};
        for (int h : inner) r.push_back(data[s].pts[h]);
        if (void_face)
            for (auto& ring : r) std::reverse(ring.begin(), ring.end());
        return r;
    };
    // A side of a solids group: each solid with the group's holes whose parent it is; of a holes group: each hole.
    auto make_side = [&](std::size_t s, const std::vector<int>& members, bool holes_group) {
        Side side;
        side.contours = members;
        const auto& f = forests[s];
        for (int c : members) {
            if (holes_group) {
                side.faces.push_back(face_of(s, c, {}, true));
            } else if (f.nodes[c].solid) {
                std::vector<int> inner;
                for (int h : members)
                    if (f.nodes[h].parent == c) inner.push_back(h);
                side.faces.push_back(face_of(s, c, inner, false));
            }
        }
        return side;
    };
    auto cap_side = [&](std::size_t s, const std::vector<int>& members, bool holes, int dir, double height) {
        const auto& f = forests[s];
        for (int c : members) {
            if (holes) {
                cap_face({data[s].pts[c]}, {data[s].ids[c]}, data[s].z, dir, height, false, options.caps, b);
                continue;
            }
            if (!f.nodes[c].solid) continue;
            std::vector<std::vector<Vec2>> rings{data[s].pts[c]};
            std::vector<std::vector<std::uint32_t>> ids{data[s].ids[c]};
            for (int h : members)
                if (f.nodes[h].parent == c) {
                    rings.push_back(data[s].pts[h]);
                    ids.push_back(data[s].ids[h]);
                }
            cap_face(rings, ids, data[s].z, dir, height, true, options.caps, b);
        }
    };
    // A group whose tiling is not a manifold strip, alone or against its neighbours, is closed on both sides by caps
    // a little short of mid-height instead (0.45 of the spacing: the two caps do not touch); the region is cut in
    // that slab, and the report says where, which contours, and why.
    struct Tiled {
        std::size_t slab;
        MappingGroup group;
        std::size_t first, end;  ///< its triangles
        double expected = 0, actual = 0;  ///< volume bookkeeping (volume_by_source)
    };
    std::vector<Tiled> tiled;
    std::unordered_set<int> covered[2];  // holes of the lower / upper slice of this slab whose solid was capped
    // Solids groups capped instead with prism caps (staircase outlines): joined at mid-height after the tiling
    // rounds, all of one slab together (see staircase_joint). Their caps are the prisms [dome_first, dome_end).
    struct CappedPrism {
        std::size_t slab;
        std::array<std::vector<int>, 2> members;
        std::size_t dome_first, dome_end, warning;
    };
    std::vector<CappedPrism> capped_prisms;
    auto cap_instead = [&](std::size_t i, const MappingGroup& g, const std::string& why) {
        const bool holes = g.kind == GroupKind::holes;
        const double h = data[i + 1].z - data[i].z;
        ++rep.capped_groups;
        auto ids = [&](std::size_t s, const std::vector<int>& cs) {
            std::string t;
            for (int c : cs) t += (t.empty() ? "" : ", ") + stack.slices[s].contours[c].id;
            return "{" + t + "}";
        };
        const std::string where = "slices " + std::to_string(i) + " and " + std::to_string(i + 1) + " (z = " +
                                  number_text(frame.input_z(i)) + " .. " + number_text(frame.input_z(i + 1)) + "), " +
                                  to_string(g.kind) + " group lower " + ids(i, g.lower) + " upper " +
                                  ids(i + 1, g.upper) + ": " + why;
        // Each solid with all its holes: a hole of another group (tiled void to void, or capped) is dropped from
        // this slab (covered), since its solid no longer reaches the other slice here.
        std::vector<int> members[2] = {g.lower, g.upper};
        for (int side = 0; side < 2; ++side) {
            const auto& f = forests[i + side];
            for (int c : side == 0 ? g.lower : g.upper)
                if (f.nodes[c].solid)
                    for (int hc : f.nodes[c].children)
                        if (std::find(members[side].begin(), members[side].end(), hc) == members[side].end()) {
                            members[side].push_back(hc);
                            covered[side].insert(hc);
                        }
        }
        rep.warnings.push_back(where + "; both sides capped at " + (options.caps == CapShape::prism ? "0.499" : "0.45") +
                               " of the spacing instead");
        if (options.caps == CapShape::prism && !holes)
            capped_prisms.push_back({i, {members[0], members[1]}, b.dome_base.size(), 0, rep.warnings.size() - 1});
        for (int side = 0; side < 2; ++side) {
            b.category = "capped_instead";
            b.cap_half_height = 0.5 * h;
            cap_side(i + side, members[side], holes, side == 0 ? +1 : -1,
                     options.caps == CapShape::prism ? kPrismMid * h : 0.45 * h);
        }
        if (options.caps == CapShape::prism && !holes) capped_prisms.back().dome_end = b.dome_base.size();
    };
    auto is_covered = [&](const MappingGroup& g) {
        for (int c : g.lower)
            if (covered[0].count(c)) return true;
        for (int c : g.upper)
            if (covered[1].count(c)) return true;
        return false;
    };
    for (const char* k : {"solids", "holes", "solid_cap", "hole_cap"}) rep.groups[k] = 0;
    for (std::size_t i = 0; i + 1 < S; ++i) {
        const double h = data[i + 1].z - data[i].z;
        if (!options.mapping_groups) {
            // Naive baseline: one BG tiling of the whole slices (even-odd regions).
            Side lo, up;
            for (std::size_t c = 0; c < data[i].pts.size(); ++c) lo.contours.push_back(static_cast<int>(c));
            for (std::size_t c = 0; c < data[i + 1].pts.size(); ++c) up.contours.push_back(static_cast<int>(c));
            lo.faces.push_back(Rings(data[i].pts.begin(), data[i].pts.end()));
            up.faces.push_back(Rings(data[i + 1].pts.begin(), data[i + 1].pts.end()));
            tile_group(data[i], lo, data[i + 1], up, false, b);
            ++rep.groups["solids"];
            continue;
        }
        const auto m = map_slices(stack.slices[i], forests[i], stack.slices[i + 1], forests[i + 1], options.threshold);
        rep.one_handles += m.one_handles;
        rep.discarded_hole_groups += m.discarded_hole_groups;
        // Solids groups first: one that is capped instead covers the holes of its solids, whose own groups then
        // have nothing to do in this slab.
        covered[0].clear();
        covered[1].clear();
        std::vector<const MappingGroup*> order;
        for (const auto& g : m.groups)
            if (g.kind == GroupKind::solids) order.push_back(&g);
        for (const auto& g : m.groups)
            if (g.kind != GroupKind::solids) order.push_back(&g);
        for (const MappingGroup* gp : order) {
            const auto& g = *gp;
            ++rep.groups[to_string(g.kind)];
            if (g.kind != GroupKind::solids && is_covered(g)) {
                ++rep.covered_groups;
                continue;
            }
            switch (g.kind) {
                case GroupKind::solids:
                case GroupKind::holes: {
                    const bool holes = g.kind == GroupKind::holes;
                    const std::size_t nt = b.triangles.size(), nv = b.vertices.size(), ns = b.split_vertices;
                    const std::string problem = tile_group(data[i], make_side(i, g.lower, holes), data[i + 1],
                                                           make_side(i + 1, g.upper, holes), holes, b);
                    if (problem.empty() || g.kind != GroupKind::solids) {
                        if (!problem.empty())
                            rep.warnings.push_back("slices " + std::to_string(i) + " and " + std::to_string(i + 1) +
                                                   " (z = " + number_text(frame.input_z(i)) + " .. " +
                                                   number_text(frame.input_z(i + 1)) + "), " + to_string(g.kind) +
                                                   " group: the Delaunay tiling left " + problem +
                                                   "; kept (a void group is not capped on its own)");
                        tiled.push_back({i, g, nt, b.triangles.size()});
                        {
                            double al = 0, au = 0;
                            for (int c : g.lower) al += modeling::signed_area(data[i].pts[c]);
                            for (int c : g.upper) au += modeling::signed_area(data[i + 1].pts[c]);
                            tiled.back().expected = 0.5 * (al + au) * h;
                            tiled.back().actual = z_flux(b, nt, b.triangles.size(), data[i].z) + h * au;
                            auto& v = b.volume[holes ? "tiled_holes" : "tiled_solids"];
                            v.expected += tiled.back().expected;
                            v.actual += tiled.back().actual;
                            ++v.count;
                        }
                        break;
                    }
                    // The tiling of this group is not a manifold strip: take it out and close both sides instead.
                    b.triangles.resize(nt);
                    b.vertices.resize(nv);
                    b.split_vertices = ns;
                    cap_instead(i, g, "the Delaunay tiling left " + problem);
                    break;
                }
                case GroupKind::solid_cap:
                case GroupKind::hole_cap: {
                    const bool holes = g.kind == GroupKind::hole_cap;
                    const std::size_t nt = b.triangles.size();
                    b.category = holes ? "hole_cap" : (g.lower.empty() || g.upper.empty() ? "solid_cap" : "?");
                    b.cap_half_height = 0.5 * h;
                    const double mid = options.caps == CapShape::prism ? kPrismMid * h : 0.5 * h;
                    if (!g.lower.empty()) cap_side(i, g.lower, holes, +1, mid);
                    if (!g.upper.empty()) cap_side(i + 1, g.upper, holes, -1, mid);
                    if (holes) tiled.push_back({i, g, nt, b.triangles.size()});  // covered if its solid is capped
                    break;
                }
            }
        }
    }
    // Groups of two slabs that meet along an edge of their common slice (a chord of the region left bare from below
    // and from above: four triangles at it), or left open (a fold one slab starts and the next does not finish): the
    // smaller tiling is capped instead, until every edge has two.
    // The self-intersection pairs of the last check and, per triangle, whether it is new since then: each check
    // after the first is redone around the new triangles only (self_intersections_near).
    std::vector<std::array<std::size_t, 2>> known_pairs;
    bool known = false;
    std::vector<char> fresh;
    // Staircase joints: in each slab, the prism caps of the solids groups capped instead (and the slab's earlier
    // joint) are replaced by one joint of all their lower and upper outlines (groups of one slab that touch in plan
    // share the mid-height plane), and kept where the joint cannot be made. Run after the groups are made and after
    // each tiling round that caps more; the rounds then check the joints like any other triangles.
    std::map<std::size_t, std::string> joint_status;  // slab -> "" joined, or why not
    auto join_slabs = [&](const std::set<std::size_t>& slabs) {
        std::vector<std::int32_t> slab_of_dome(b.dome_base.size(), -1);
        for (const auto& c : capped_prisms)
            for (std::size_t d = c.dome_first; d < c.dome_end; ++d) slab_of_dome[d] = static_cast<std::int32_t>(c.slab);
        auto slab_of_triangle = [&](const std::array<std::uint32_t, 3>& t) {
            for (auto v : t) {
                if (v < b.dome_of.size() && b.dome_of[v] >= 0 && slab_of_dome[b.dome_of[v]] >= 0)
                    return slab_of_dome[b.dome_of[v]];
                if (v < b.joint_vertex.size() && b.joint_vertex[v] > 0) return b.joint_vertex[v] - 1;
            }
            return -1;
        };
        // One pass: the triangles of every slab to join now (its prisms, its earlier joint) come out together; a
        // slab whose joint cannot be made gets them back (at the end).
        std::vector<std::array<std::uint32_t, 3>> kept;
        std::map<std::int32_t, std::vector<std::array<std::uint32_t, 3>>> taken;
        std::vector<std::size_t> new_index(b.triangles.size() + 1, SIZE_MAX);
        for (std::size_t t = 0; t < b.triangles.size(); ++t) {
            const auto sl = slab_of_triangle(b.triangles[t]);
            if (sl >= 0 && slabs.count(static_cast<std::size_t>(sl))) {
                taken[sl].push_back(b.triangles[t]);
            } else {
                new_index[t] = kept.size();
                kept.push_back(b.triangles[t]);
            }
        }
        new_index[b.triangles.size()] = kept.size();
        const std::size_t before = b.triangles.size();
        b.triangles = std::move(kept);
        for (const auto i : slabs) {
            std::vector<std::vector<Vec2>> rings[2];
            std::vector<std::vector<std::uint32_t>> vids[2];
            for (const auto& c : capped_prisms)
                if (c.slab == i)
                    for (int side = 0; side < 2; ++side)
                        for (int m : c.members[side]) {
                            rings[side].push_back(data[i + side].pts[m]);
                            vids[side].push_back(data[i + side].ids[m]);
                        }
            const auto& old = taken[static_cast<std::int32_t>(i)];
            if (rings[0].empty() && rings[1].empty()) {
                b.triangles.insert(b.triangles.end(), old.begin(), old.end());
                continue;
            }
            const std::string joint = staircase_joint(rings[0], vids[0], rings[1], vids[1], data[i].z, data[i + 1].z,
                                                      static_cast<std::int32_t>(i), b);
            joint_status[i] = joint;
            if (!joint.empty()) b.triangles.insert(b.triangles.end(), old.begin(), old.end());  // as it was
        }
        // The tilings' ranges and the self-intersection pairs known from the rounds, in the new numbering (the
        // joints and the triangles put back are new). No tiling triangle was taken out: each range stays contiguous.
        for (auto& g : tiled) {
            std::size_t f = g.first;
            while (f < g.end && new_index[f] == SIZE_MAX) ++f;
            const std::size_t e = g.end;
            g.first = f < e ? new_index[f] : 0;
            g.end = f < e ? new_index[e - 1] + 1 : 0;
        }
        if (known) {
            fresh.resize(before, 1);
            std::vector<char> f2(b.triangles.size(), 1);
            for (std::size_t t = 0; t < before; ++t)
                if (new_index[t] != SIZE_MAX) f2[new_index[t]] = fresh[t];
            fresh = std::move(f2);
            std::vector<std::array<std::size_t, 2>> kp;
            for (const auto& p : known_pairs)
                if (p[0] < before && p[1] < before && new_index[p[0]] != SIZE_MAX && new_index[p[1]] != SIZE_MAX)
                    kp.push_back({new_index[p[0]], new_index[p[1]]});
            known_pairs = std::move(kp);
        }
    };
    {
        std::set<std::size_t> all_slabs;
        for (const auto& c : capped_prisms) all_slabs.insert(c.slab);
        join_slabs(all_slabs);
    }
    for (int round = 0; round < 16 && !tiled.empty(); ++round) {
        std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> at_edge;
        at_edge.reserve(3 * b.triangles.size());
        std::vector<std::int32_t> owner(b.triangles.size(), -1);
        for (std::size_t g = 0; g < tiled.size(); ++g)
            for (std::size_t t = tiled[g].first; t < tiled[g].end; ++t) owner[t] = static_cast<std::int32_t>(g);
        for (std::size_t t = 0; t < b.triangles.size(); ++t)
            for (int k = 0; k < 3; ++k)
                at_edge[edge_key(b.triangles[t][k], b.triangles[t][(k + 1) % 3])].push_back(static_cast<std::uint32_t>(t));
        std::vector<char> redo(tiled.size(), 0);
        std::vector<std::uint64_t> bad;
        // An edge of the first or last slice is open until the ends are closed below.
        auto end_slice = [&](std::uint32_t v) {
            return v < slice_vertex_begin[1] || (v >= slice_vertex_begin[S - 1] && v < slice_vertex_begin[S]);
        };
        for (const auto& [key, ts] : at_edge) {
            const auto a = static_cast<std::uint32_t>(key >> 32), c = static_cast<std::uint32_t>(key);
            const bool end_edge = end_slice(a) && end_slice(c) &&
                                  ((a < slice_vertex_begin[1]) == (c < slice_vertex_begin[1]));
            if (ts.size() > 2 || (ts.size() == 1 && !end_edge)) bad.push_back(key);
        }
        std::sort(bad.begin(), bad.end());  // deterministic order
        for (auto key : bad) {
            std::int32_t pick = -1;
            bool done = false;
            for (auto t : at_edge[key]) {
                const auto g = owner[t];
                if (g < 0 || tiled[g].group.kind != GroupKind::solids) continue;
                done = done || redo[g];
                if (pick < 0 || tiled[g].end - tiled[g].first < tiled[pick].end - tiled[pick].first) pick = g;
            }
            if (!done && pick >= 0) redo[pick] = 1;
        }
        if (bad.empty() && options.check_self_intersection) {
            // Two groups of one slab whose walls cross or touch (on staircase outlines a wall edge can run exactly
            // through another region's vertical edge): the smaller is capped instead. Domes are lowered later.
            TriangleMesh trial;
            trial.vertices = b.vertices;
            trial.triangles = b.triangles;
            std::vector<std::array<std::size_t, 2>> pairs;
            fresh.resize(b.triangles.size(), 1);
            const int si = known ? self_intersections_near(trial, fresh, known_pairs, pairs)
                                 : mesh_self_intersects(trial, pairs);
            known = si >= 0;
            known_pairs = pairs;
            std::fill(fresh.begin(), fresh.end(), 0);
            if (si == 1)
                for (const auto& p : pairs) {
                    const auto g1 = owner[p[0]], g2 = owner[p[1]];
                    // A tiling that crosses itself (the two fans of a pinch vertex and its copy, when they reach far
                    // across the slab) is capped instead too.
                    if (g1 >= 0 && g1 == g2 && !redo[g1] && tiled[g1].group.kind == GroupKind::solids) {
                        redo[g1] = 1;
                        continue;
                    }
                    // A tiling that meets a staircase joint (a wall of it in the plane of the joint's wall, on
                    // staircase outlines) is joined at mid-height too.
                    auto joint = [&](std::size_t t) {
                        for (auto v : b.triangles[t])
                            if (v < b.joint_vertex.size() && b.joint_vertex[v]) return true;
                        return false;
                    };
                    if (g1 < 0 && g2 >= 0 && !redo[g2] && tiled[g2].group.kind == GroupKind::solids && joint(p[0]))
                        redo[g2] = 1;
                    if (g2 < 0 && g1 >= 0 && !redo[g1] && tiled[g1].group.kind == GroupKind::solids && joint(p[1]))
                        redo[g1] = 1;
                    if (g1 < 0 || g2 < 0 || g1 == g2 || redo[g1] || redo[g2]) continue;
                    const bool s1 = tiled[g1].group.kind == GroupKind::solids,
                               s2 = tiled[g2].group.kind == GroupKind::solids;
                    if (!s1 && !s2) continue;
                    // A void group is not capped on its own: the solids group it meets is (when both are solids
                    // groups, the smaller).
                    if (s1 && s2) redo[tiled[g1].end - tiled[g1].first <= tiled[g2].end - tiled[g2].first ? g1 : g2] = 1;
                    else redo[s1 ? g1 : g2] = 1;
                }
        }
        if (std::none_of(redo.begin(), redo.end(), [](char c) { return c; })) break;
        // The void groups of the holes of a solid capped now go with it (see cap_instead).
        std::vector<char> gone = redo;
        for (std::size_t g = 0; g < tiled.size(); ++g) {
            if (!redo[g]) continue;
            for (int side = 0; side < 2; ++side) {
                const std::size_t s = tiled[g].slab + side;
                std::unordered_set<int> holes_of;
                for (int c : side == 0 ? tiled[g].group.lower : tiled[g].group.upper)
                    if (forests[s].nodes[c].solid)
                        for (int hc : forests[s].nodes[c].children) holes_of.insert(hc);
                for (std::size_t o = 0; o < tiled.size(); ++o) {
                    if (tiled[o].slab != tiled[g].slab || tiled[o].group.kind == GroupKind::solids) continue;
                    for (int c : side == 0 ? tiled[o].group.lower : tiled[o].group.upper)
                        if (holes_of.count(c)) gone[o] = 1;
                }
            }
        }
        for (std::size_t g = 0; g < tiled.size(); ++g) rep.covered_groups += gone[g] && !redo[g];
        for (std::size_t g = 0; g < tiled.size(); ++g)
            if (gone[g] && tiled[g].group.kind != GroupKind::hole_cap) {
                auto& v = b.volume[tiled[g].group.kind == GroupKind::holes ? "tiled_holes" : "tiled_solids"];
                v.expected -= tiled[g].expected;
                v.actual -= tiled[g].actual;
                --v.count;
            }
        std::vector<char> dead(b.triangles.size(), 0);
        std::vector<Tiled> kept;
        for (std::size_t g = 0; g < tiled.size(); ++g) {
            if (!gone[g]) continue;
            for (std::size_t t = tiled[g].first; t < tiled[g].end; ++t) dead[t] = 1;
        }
        // Compact the triangles, renumbering the ranges of the groups kept.
        std::vector<std::size_t> new_index(b.triangles.size() + 1, 0);
        std::vector<std::array<std::uint32_t, 3>> tris;
        tris.reserve(b.triangles.size());
        for (std::size_t t = 0; t < b.triangles.size(); ++t) {
            new_index[t] = tris.size();
            if (!dead[t]) tris.push_back(b.triangles[t]);
        }
        new_index[b.triangles.size()] = tris.size();
        if (known) {
            fresh.resize(b.triangles.size(), 1);
            std::vector<char> f2;
            for (std::size_t t = 0; t < b.triangles.size(); ++t)
                if (!dead[t]) f2.push_back(fresh[t]);
            fresh = std::move(f2);
            std::vector<std::array<std::size_t, 2>> kept_pairs;
            for (const auto& p : known_pairs)
                if (!dead[p[0]] && !dead[p[1]]) kept_pairs.push_back({new_index[p[0]], new_index[p[1]]});
            known_pairs = std::move(kept_pairs);
        }
        b.triangles = std::move(tris);
        std::vector<Tiled> redone;
        for (std::size_t g = 0; g < tiled.size(); ++g) {
            if (gone[g]) {
                if (redo[g]) redone.push_back(tiled[g]);
                continue;
            }
            kept.push_back({tiled[g].slab, tiled[g].group, new_index[tiled[g].first], new_index[tiled[g].end],
                            tiled[g].expected, tiled[g].actual});
        }
        tiled = std::move(kept);
        for (const auto& r : redone)
            cap_instead(r.slab, r.group,
                        "its tiling meets another tiling or itself (along an edge of slice " + std::to_string(r.slab) +
                            " or " + std::to_string(r.slab + 1) +
                            " in more than two triangles or in one, or crossing a wall)");
        std::set<std::size_t> redone_slabs;
        for (const auto& r : redone) redone_slabs.insert(r.slab);
        if (options.caps == CapShape::prism) join_slabs(redone_slabs);
    }
    for (const auto& [i, why] : joint_status)
        for (const auto& c : capped_prisms)
            if (c.slab == i) {
                rep.staircase_joints += why.empty();
                rep.warnings[c.warning] += why.empty() ? "; then joined at mid-height with the slab's other capped groups"
                                                       : " (no staircase joint: " + why + ")";
            }
    // Ends of the stack.
    if (options.end_caps != EndCaps::open) {
        const double h0 = S > 1 ? data[1].z - data[0].z : 0, h1 = S > 1 ? data[S - 1].z - data[S - 2].z : 0;
        const bool dome = options.end_caps == EndCaps::dome;
        if (S == 1 && !dome) throw InputError(loc, "one slice with flat end caps gives a surface of no volume");
        double single = 0;
        if (S == 1) {
            double area = 0;
            for (const auto& c : stack.slices[0].contours) area += modeling::signed_area(c.points);
            single = 0.25 * std::sqrt(std::abs(area));
        }
        std::vector<int> all0(data[0].pts.size()), all1(data[S - 1].pts.size());
        std::iota(all0.begin(), all0.end(), 0);
        std::iota(all1.begin(), all1.end(), 0);
        b.category = "end";
        b.cap_half_height = 0.5 * h0;
        cap_side(0, all0, false, -1, dome ? (S > 1 ? 0.5 * h0 : single) : 0.0);
        b.cap_half_height = 0.5 * h1;
        cap_side(S - 1, all1, false, +1, dome ? (S > 1 ? 0.5 * h1 : single) : 0.0);
    }
    rep.volume_by_source = b.volume;
    rep.zero_handles = b.caps_down;
    rep.two_handles = b.caps_up;
    rep.repaired_tetrahedra = b.repaired;
    rep.split_vertices = b.split_vertices;
    rep.filled_tetrahedra = b.filled;
    rep.warnings.insert(rep.warnings.end(), b.warnings.begin(), b.warnings.end());
    if (b.degenerate_cells)
        rep.warnings.push_back(std::to_string(b.degenerate_cells) + " Delaunay cells with all vertices in one slice");

    // Algorithm 3: the shells share the slice vertices, so joining is concatenation; then certify.
    auto& mesh = result.mesh;
    auto dome_of = std::move(b.dome_of);
    const auto dome_base = std::move(b.dome_base);
    mesh.vertices = std::move(b.vertices);
    mesh.triangles = std::move(b.triangles);
    mesh.kind.assign(mesh.triangles.size(), SurfaceKind::wall);
    mesh.building.assign(mesh.triangles.size(), -1);
    rep.vertices = mesh.vertices.size();
    rep.triangles = mesh.triangles.size();
    rep.mesh = check_mesh(mesh);
    rep.closed = rep.mesh.boundary_edges == 0;
    rep.manifold = rep.mesh.non_manifold_edges == 0 && rep.mesh.non_manifold_vertices == 0;
    rep.oriented = rep.mesh.inconsistent_edges == 0;
    // Components, Euler characteristic and genus.
    UnionFind uf(mesh.vertices.size());
    for (const auto& t : mesh.triangles) {
        uf.unite(t[0], t[1]);
        uf.unite(t[1], t[2]);
    }
    std::unordered_map<std::size_t, std::size_t> comp;  // root -> component, numbered by first triangle
    std::vector<std::unordered_set<std::uint64_t>> edges;
    std::vector<std::unordered_set<std::uint32_t>> verts;
    for (const auto& t : mesh.triangles) {
        const auto r = uf.find(t[0]);
        auto it = comp.find(r);
        if (it == comp.end()) {
            it = comp.emplace(r, rep.components.size()).first;
            rep.components.emplace_back();
            edges.emplace_back();
            verts.emplace_back();
        }
        auto& c = rep.components[it->second];
        ++c.triangles;
        for (int k = 0; k < 3; ++k) {
            verts[it->second].insert(t[k]);
            edges[it->second].insert(edge_key(t[k], t[(k + 1) % 3]));
        }
    }
    for (std::size_t k = 0; k < rep.components.size(); ++k) {
        auto& c = rep.components[k];
        c.vertices = verts[k].size();
        c.euler_characteristic =
            static_cast<long>(c.vertices) - static_cast<long>(edges[k].size()) + static_cast<long>(c.triangles);
        c.closed = 2 * edges[k].size() == 3 * c.triangles && rep.closed;
        c.genus = c.closed ? (2 - c.euler_characteristic) / 2 : -1;
    }
    if (options.check_self_intersection) {
        std::vector<std::array<std::size_t, 2>> pairs;
        int si;
        if (known) {
            // The checks of the tiling rounds hold for the triangles that did not change since: around the new
            // ones (the last groups capped instead, the end caps) only.
            fresh.resize(mesh.triangles.size(), 1);
            si = self_intersections_near(mesh, fresh, known_pairs, pairs);
        } else {
            si = mesh_self_intersects(mesh, pairs);
        }
        // A dome cap that meets a neighbouring tiling (a small contour that ends under a wall leaning over it; on
        // staircase outlines the wall's edge can pass exactly through the dome's apex): the dome is lowered, to a quarter of
        // its height at a time, until it clears (its triangles keep their vertices; only the raised ones move).
        dome_of.resize(mesh.vertices.size(), -1);
        std::vector<char> moved_vertex(mesh.vertices.size(), 0);
        for (int round = 0; round < 6 && si == 1; ++round) {
            std::unordered_set<std::int32_t> lower_domes;
            for (const auto& p : pairs)
                for (auto t : p)
                    for (auto v : mesh.triangles[t])
                        if (dome_of[v] >= 0) lower_domes.insert(dome_of[v]);
            if (lower_domes.empty()) break;
            rep.lowered_caps += lower_domes.size();
            if (options.caps == CapShape::prism) {
                // A prism is lowered where it meets the wall only: the raised vertices of the triangles in the
                // intersecting pairs (a large region capped under a wall that leans over one corner of it keeps
                // the rest of its slab).
                std::unordered_set<std::uint32_t> lower_vertices;
                for (const auto& p : pairs)
                    for (auto t : p)
                        for (auto v : mesh.triangles[t])
                            if (dome_of[v] >= 0) lower_vertices.insert(v);
                for (auto v : lower_vertices) {
                    mesh.vertices[v].z = dome_base[dome_of[v]] + 0.25 * (mesh.vertices[v].z - dome_base[dome_of[v]]);
                    moved_vertex[v] = 1;
                }
            } else {
                for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
                    if (dome_of[v] >= 0 && lower_domes.count(dome_of[v])) {
                        mesh.vertices[v].z =
                            dome_base[dome_of[v]] + 0.25 * (mesh.vertices[v].z - dome_base[dome_of[v]]);
                        moved_vertex[v] = 1;
                    }
            }
            // Only the triangles at moved vertices changed: the check is redone around them.
            std::vector<char> changed(mesh.triangles.size(), 0);
            for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
                for (auto v : mesh.triangles[t]) changed[t] |= moved_vertex[v];
            std::fill(moved_vertex.begin(), moved_vertex.end(), 0);
            const auto previous = pairs;
            si = self_intersections_near(mesh, changed, previous, pairs);
        }
        rep.self_intersection_checked = si >= 0;
        rep.self_intersection_free = si == 0;
        for (std::size_t i = 0; i < pairs.size() && i < 8; ++i)
            rep.warnings.push_back("triangles " + std::to_string(pairs[i][0]) + " and " + std::to_string(pairs[i][1]) +
                                   " intersect" + (i == 7 && pairs.size() > 8 ? " (and " + std::to_string(pairs.size() - 8) + " more pairs)" : ""));
        if (rep.lowered_caps) rep.mesh = check_mesh(mesh);
    }
    frame.restore(stack, mesh, slice_vertex_begin);
    return result;
}

}  // namespace umbra::modeling
