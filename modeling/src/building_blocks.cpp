// Step 2 of join_buildings: footprints within the touch tolerance grouped (union-find over a sweep of boxes), each
// group united (CGAL, exact) into blocks; a block whose members differ in height split into roof cells.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <numeric>
#include <sstream>

#include "internal/buildings_internal.hpp"
#include "internal/cdt.hpp"
#include "umbra/base/union_find.hpp"

namespace umbra::modeling::internal {
namespace {

std::string join_ids(const std::vector<std::string>& ids) {
    std::string s;
    for (const auto& id : ids) s += (s.empty() ? "" : "+") + id;
    return s;
}

// Points 5 cm inside a footprint, one per edge of its outer ring longer than 20 cm (which cells it reaches).
std::vector<Vec2> edge_probes(const Rings& rings) {
    std::vector<Vec2> probes;
    const Ring& r = rings[0];
    for (std::size_t i = 0; i < r.size(); ++i) {
        const Vec2 a = r[i], b = r[(i + 1) % r.size()], d = b - a;
        const double l = norm(d);
        if (l < 0.2) continue;
        const Vec2 probe = (a + b) * 0.5 + Vec2{-d.y / l, d.x / l} * 0.05;  // left of a CCW ring: inside
        if (point_in_polygon(rings, probe)) probes.push_back(probe);
    }
    return probes;
}

// A point strictly inside a footprint: the first of its edge probes, else its first vertex.
Vec2 interior_probe(const Candidate& c) {
    const std::vector<Vec2> probes = edge_probes(c.rings);
    return probes.empty() ? c.rings[0][0] : probes[0];
}

// `r` with every one of `points` that lies within `eps_m` of the inside of one of its edges inserted into that edge,
// in order along it (a point equal to the vertex before it is not repeated).
Ring with_points_on_edges(const Ring& r, const std::vector<Vec2>& points, double eps_m) {
    Ring out;
    for (std::size_t i = 0; i < r.size(); ++i) {
        const Vec2 a = r[i], e = r[(i + 1) % r.size()];
        out.push_back(a);
        std::vector<std::pair<double, Vec2>> on;
        for (const Vec2& p : points) {
            if (same_xy(p, a) || same_xy(p, e) || point_segment_distance(p, a, e) >= eps_m) continue;
            const double t = dot(p - a, e - a) / dot(e - a, e - a);
            if (t > 0 && t < 1) on.emplace_back(t, p);
        }
        std::sort(on.begin(), on.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
        for (const auto& [t, p] : on)
            if (!same_xy(out.back(), p)) out.push_back(p);
    }
    return out;
}

// Makes the cells' outline vertices the block's own: a cell vertex within 1e-7 m of a block vertex becomes it bit for
// bit, and a cell vertex on a block edge (where a step wall meets the outline, when the union dropped the member's
// corner there) is inserted into the block's ring, so that the outer walls are split there and meet the step wall
// without a T-junction.
void attach_cells_to_outline(Candidate& b) {
    constexpr double eps_m = 1e-7;
    std::vector<Vec2*> cell_points;
    for (auto& c : b.cells)
        for (auto& r : c.rings)
            for (auto& p : r) cell_points.push_back(&p);
    for (Vec2* p : cell_points)
        for (const auto& r : b.rings)
            for (const auto& q : r)
                if (norm(*p - q) < eps_m) *p = q;
    std::vector<Vec2> cell_xy;
    for (const Vec2* p : cell_points) cell_xy.push_back(*p);
    for (auto& r : b.rings) r = with_points_on_edges(r, cell_xy, eps_m);
    // And the other way round: a block vertex on a cell edge (a corner the cell's ring passes straight through)
    // becomes a vertex of that cell, so that the cell follows it when the outline is moved off the grid's lines.
    std::vector<Vec2> outline_xy;
    for (const auto& r : b.rings) outline_xy.insert(outline_xy.end(), r.begin(), r.end());
    for (auto& c : b.cells)
        for (auto& r : c.rings) r = with_points_on_edges(r, outline_xy, eps_m);
}

}  // namespace

// Removes what rounding to double (and snapping to the outline) can leave of a cell ring: repeated vertices, spikes
// (a → b → a) and rings of fewer than 3 vertices or no area; a cell whose outer ring goes takes its holes along.
void clean_cells(Candidate& b) {
    std::vector<CellDraft> kept;
    for (auto& c : b.cells) {
        Rings rings;
        for (std::size_t k = 0; k < c.rings.size(); ++k) {
            Ring r;
            for (const Vec2& p : c.rings[k]) {
                if (!r.empty() && same_xy(r.back(), p)) continue;
                r.push_back(p);
                while (r.size() >= 3 && same_xy(r[r.size() - 3], r.back())) r.resize(r.size() - 2);  // spike
            }
            for (bool changed = true; changed && r.size() >= 3;) {  // the same across the ring's closing point
                changed = false;
                if (same_xy(r.front(), r.back())) r.pop_back(), changed = true;
                else if (same_xy(r[r.size() - 2], r.front())) r.pop_back(), r.erase(r.begin()), changed = true;  // spike at the end
                else if (same_xy(r.back(), r[1])) r.erase(r.begin(), r.begin() + 2), changed = true;  // spike at r[0]
            }
            // Spikes a few nanometres wide: the block's vertices are rounded intersections, the members' edges exact,
            // so a member edge along the outline leaves a sliver between them. A vertex v whose ring comes back
            // along (a neighbour within 1e-7 m of the other edge at v) is dropped; the cell edges are split at
            // every vertex within the same 1e-7 m when the mesh is built.
            for (bool changed = true; changed && r.size() >= 3;) {
                changed = false;
                for (std::size_t i = 0; i < r.size() && r.size() >= 3; ++i) {
                    const Vec2 u = r[(i + r.size() - 1) % r.size()], v = r[i], w = r[(i + 1) % r.size()];
                    if (point_segment_distance(w, u, v) < 1e-7 || point_segment_distance(u, v, w) < 1e-7) {
                        r.erase(r.begin() + std::ptrdiff_t(i));
                        changed = true;
                    }
                }
            }
            const bool usable = r.size() >= 3 && std::abs(signed_area(r)) > 1e-12;
            if (k == 0 && !usable) break;
            if (usable) rings.push_back(std::move(r));
        }
        if (rings.empty()) continue;
        c.rings = std::move(rings);
        kept.push_back(std::move(c));
    }
    b.cells = std::move(kept);
}

// "" when the cells tile the block: no cell edge crosses another, every cell has area, and their areas add up to the
// block's.
std::string cells_consistent(const Candidate& b, const Where& where) {
    double sum = 0;
    std::vector<std::array<Vec2, 2>> edges;
    for (const auto& c : b.cells)
        for (const auto& r : c.rings) {
            if (r.size() < 3) return "a roof cell ring has fewer than 3 vertices near " + where(r.empty() ? Vec2{} : r[0]);
            sum += signed_area(r);
            for (std::size_t i = 0; i < r.size(); ++i) {
                Vec2 a = r[i], e = r[(i + 1) % r.size()];
                if (a.x > e.x || (a.x == e.x && a.y > e.y)) std::swap(a, e);
                edges.push_back({a, e});
            }
        }
    if (std::abs(sum - b.area) > 1e-6 * std::max(1.0, b.area)) {
        std::ostringstream os;
        os << "the roof cells cover " << sum << " m2 of the block's " << b.area << " m2";
        return os.str();
    }
    std::sort(edges.begin(), edges.end(), [](const auto& x, const auto& y) {
        return x[0].x < y[0].x || (x[0].x == y[0].x && (x[0].y < y[0].y || (x[0].y == y[0].y && (x[1].x < y[1].x || (x[1].x == y[1].x && x[1].y < y[1].y)))));
    });
    for (std::size_t i = 0; i < edges.size(); ++i)
        for (std::size_t j = i + 1; j < edges.size() && edges[j][0].x <= edges[i][1].x; ++j) {
            const Vec2 a = edges[i][0], e = edges[i][1], c = edges[j][0], d = edges[j][1];
            const double o1 = orient(a, e, c), o2 = orient(a, e, d), o3 = orient(c, d, a), o4 = orient(c, d, e);
            if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0)))
                return "two roof cell edges cross near " + where(a);
        }
    return "";
}

namespace {

// Splits block `b` into roof cells by its members (moved outlines `member_rings`, heights, ids); "" or why not.
std::string split_into_cells(Candidate& b, const std::vector<Rings>& member_rings, const std::vector<double>& heights,
                             const std::vector<std::string>& ids, const Where& where) {
    std::vector<internal::RoofCellRings> cells;
    std::string error;
    if (!internal::roof_cells(b.rings, member_rings, heights, cells, error)) return "CGAL cannot split the roof (" + error + ")";
    b.cells.clear();
    for (auto& c : cells) {
        CellDraft d;
        d.rings = std::move(c.rings);
        d.height_m = c.height_m;
        std::vector<std::string> here;
        for (std::size_t m = 0; m < member_rings.size(); ++m) {
            if (heights[m] != d.height_m) continue;
            bool reaches = false;
            for (const Vec2 p : edge_probes(member_rings[m])) reaches = reaches || point_in_polygon(d.rings, p);
            if (reaches) here.push_back(ids[m]);
        }
        d.id = join_ids(here);
        b.cells.push_back(std::move(d));
    }
    attach_cells_to_outline(b);
    clean_cells(b);
    const std::string why = validate_rings(b.rings, where);
    if (!why.empty()) return "the outline with the cells' corners is not valid (" + why + ")";
    compute_box(b);
    return cells_consistent(b, where);
}

// Splits a ring that touches itself (a vertex visited twice, as CGAL writes a union whose parts meet in one point)
// into simple loops; the repeated points are collected in `pinches`.
std::vector<Ring> split_at_repeats(const Ring& ring, std::vector<Vec2>& pinches) {
    std::vector<Ring> loops;
    Ring stack;
    for (const auto& p : ring) {
        auto it = std::find_if(stack.begin(), stack.end(), [&](Vec2 q) { return norm(q - p) < 1e-7; });
        if (it == stack.end()) {
            stack.push_back(p);
            continue;
        }
        loops.emplace_back(it, stack.end());
        stack.erase(it + 1, stack.end());
        pinches.push_back(p);
    }
    loops.push_back(stack);
    return loops;
}

// Unites a group of touching/overlapping footprints (CGAL, exact), then makes the result usable for meshing: rings
// touching themselves in a point are split there and the touching corners pulled 2 cm apart (each into its own
// material), tiny sliver holes between almost-touching footprints are filled. Each resulting polygon becomes a block
// named after the footprints inside it ("a+b+c"), height = their maximum. False (with `error`) when the result is not
// a set of valid, separated polygons.
bool unite_group(const std::vector<Candidate>& cands, const std::vector<std::size_t>& group, const Where& where,
                 double touch_tol, std::vector<Candidate>& parts, std::string& error,
                 std::vector<std::string>& flat_roofed) {
    std::vector<internal::PolygonRings> polys;
    for (const std::size_t i : group) polys.push_back(cands[i].rings);
    // Footprints that almost touch (digitised a few mm apart): a vertex within the tolerance of another footprint's
    // edge is moved 1 mm past that edge, so that the exact union joins them instead of leaving a hairline gap.
    for (std::size_t a = 0; a < polys.size(); ++a) {
        internal::PolygonRings moved = polys[a];
        bool any = false;
        for (auto& ring : moved)
            for (auto& v : ring) {
                double best = touch_tol;
                Vec2 target = v;
                for (std::size_t b = 0; b < polys.size(); ++b) {
                    if (b == a || point_in_polygon(polys[b], v)) continue;
                    for (const auto& o : polys[b])
                        for (std::size_t j = 0; j < o.size(); ++j) {
                            const Vec2 c = o[j], d = o[(j + 1) % o.size()], e = d - c;
                            const double t = std::clamp(dot(v - c, e) / dot(e, e), 0.0, 1.0);
                            const Vec2 foot = c + e * t;
                            const double dist = norm(foot - v);
                            if (dist > 0 && dist < best) {
                                best = dist;
                                target = foot + (foot - v) * (1e-3 / dist);
                            }
                        }
                }
                if (best < touch_tol) {
                    v = target;
                    any = true;
                }
            }
        if (any && validate_rings(moved, where).empty()) polys[a] = std::move(moved);
    }
    std::vector<internal::PolygonRings> united;
    if (!internal::polygon_union(polys, united, error)) {
        error = "CGAL union failed: " + error;
        return false;
    }
    constexpr double pull_m = 0.02, sliver_m2 = 0.05;
    auto same = [](Vec2 a, Vec2 b) { return norm(a - b) < 1e-7; };
    // Material = inside an odd number of the union's rings (as CGAL gave them).
    std::vector<Ring> union_rings;
    // Rings to resolve: a hole that touches its shell in a vertex is spliced into it, so that every pinch of a shell
    // is a vertex its ring visits twice.
    std::vector<Ring> work;
    for (const auto& pwh : united) {
        std::vector<Ring> rings;
        for (const auto& ring : pwh) rings.push_back(without_repeats(ring));
        union_rings.insert(union_rings.end(), rings.begin(), rings.end());
        Ring outer = rings[0];
        for (std::size_t h = 1; h < rings.size(); ++h) {
            bool spliced = false;
            for (std::size_t a = 0; a < outer.size() && !spliced; ++a)
                for (std::size_t b = 0; b < rings[h].size() && !spliced; ++b)
                    if (same(outer[a], rings[h][b])) {
                        Ring merged(outer.begin(), outer.begin() + std::ptrdiff_t(a) + 1);
                        for (std::size_t k = 1; k <= rings[h].size(); ++k)
                            merged.push_back(rings[h][(b + k) % rings[h].size()]);
                        merged.insert(merged.end(), outer.begin() + std::ptrdiff_t(a) + 1, outer.end());
                        outer = std::move(merged);
                        spliced = true;
                    }
            if (!spliced) work.push_back(rings[h]);
        }
        work.push_back(std::move(outer));
    }
    auto in_material = [&](Vec2 p) {
        bool inside = false;
        for (const auto& r : union_rings) inside = inside != point_in_ring(r, p);
        return inside;
    };
    // Material side (left of the traversal) of the corner a → v → b.
    auto pulled = [&](Vec2 a, Vec2 v, Vec2 b) {
        const Vec2 d1 = (v - a) * (1.0 / norm(v - a)), d2 = (b - v) * (1.0 / norm(b - v));
        Vec2 bis = Vec2{-d1.y, d1.x} + Vec2{-d2.y, d2.x};
        if (norm(bis) < 1e-9) bis = Vec2{-d1.y, d1.x};
        return v + bis * (pull_m / norm(bis));
    };
    // Pinches where each visit's own corner points into material (a courtyard closing in one point): move each visit
    // 2 cm into its corner; the ring stays one ring (the yard opens through a 3 cm slit). Where a visit's corner spans
    // the outside too (two blocks meeting in a corner) the ring is split into loops below instead.
    for (auto& r : work) {
        const Ring orig = r;
        const std::size_t n = orig.size();
        for (std::size_t i = 0; i < n; ++i) {
            std::vector<std::size_t> visits;
            for (std::size_t k = 0; k < n; ++k)
                if (same(orig[k], orig[i])) visits.push_back(k);
            if (visits.size() < 2 || visits[0] != i) continue;
            std::vector<Vec2> moved;
            bool all_inside = true;
            for (const std::size_t k : visits) {
                moved.push_back(pulled(orig[(k + n - 1) % n], orig[k], orig[(k + 1) % n]));
                all_inside = all_inside && in_material(moved.back());
            }
            if (!all_inside) continue;
            Ring trial = r;
            for (std::size_t m = 0; m < visits.size(); ++m) trial[visits[m]] = moved[m];
            // The moved corners' edges must not touch any other edge (else: split mode).
            bool simple = true;
            for (const std::size_t k : visits)
                for (const std::size_t e : {(k + n - 1) % n, k}) {  // edges e → e+1 adjacent to visit k
                    for (std::size_t f = 0; f < n && simple; ++f) {
                        if (f == e || (f + 1) % n == e || (e + 1) % n == f) continue;
                        simple = !segments_touch(trial[e], trial[(e + 1) % n], trial[f], trial[(f + 1) % n]);
                    }
                }
            if (simple) r = std::move(trial);
        }
    }
    // Remaining pinches: visited twice by one ring, or shared by two rings.
    std::vector<Vec2> pinches;
    {
        std::vector<std::pair<double, double>> all;
        for (const auto& r : work)
            for (const auto& p : r) all.emplace_back(p.x, p.y);
        std::sort(all.begin(), all.end());
        for (std::size_t i = 1; i < all.size(); ++i)
            if (all[i] == all[i - 1] && (i < 2 || all[i - 1] != all[i - 2])) pinches.push_back({all[i].first, all[i].second});
    }
    std::vector<Ring> outers, holes;
    for (const auto& ring : work) {
        std::vector<Vec2> repeats;
        std::vector<Ring> loops = split_at_repeats(ring, repeats);
        for (auto& loop : loops) {
            if (loop.size() < 3) continue;
            const Ring orig = loop;
            for (std::size_t i = 0; i < loop.size(); ++i) {
                bool pinch = false;
                for (const auto& q : pinches) pinch = pinch || same(orig[i], q);
                if (pinch) loop[i] = pulled(orig[(i + orig.size() - 1) % orig.size()], orig[i], orig[(i + 1) % orig.size()]);
            }
            const double area = signed_area(loop);
            if (area > 0) outers.push_back(std::move(loop));
            else if (-area >= sliver_m2) holes.push_back(std::move(loop));
        }
    }
    std::vector<Candidate> out(outers.size());
    for (std::size_t k = 0; k < outers.size(); ++k) out[k].rings.push_back(outers[k]);
    for (auto& h : holes) {
        std::size_t best = out.size();
        for (std::size_t k = 0; k < out.size(); ++k)
            if (point_in_ring(out[k].rings[0], h[0]) &&
                (best == out.size() || signed_area(out[k].rings[0]) < signed_area(out[best].rings[0])))
                best = k;
        if (best == out.size()) {
            error = "a hole of the union lies in no outer ring near " + where(h[0]);
            return false;
        }
        out[best].rings.push_back(std::move(h));
    }
    std::vector<std::vector<std::string>> member_ids(out.size());
    std::vector<std::vector<std::size_t>> member_pos(out.size());  // positions in `group` (and `polys`)
    std::vector<double> heights(out.size(), 0.0);
    for (std::size_t g = 0; g < group.size(); ++g) {
        const std::size_t i = group[g];
        const Vec2 probe = interior_probe(cands[i]);
        for (std::size_t k = 0; k < out.size(); ++k)
            if (point_in_polygon(out[k].rings, probe)) {
                member_ids[k].push_back(cands[i].id);
                member_pos[k].push_back(g);
                heights[k] = std::max(heights[k], cands[i].height_m);
                break;
            }
    }
    for (std::size_t k = 0; k < out.size(); ++k) {
        if (member_ids[k].empty()) {
            error = "a part of the union contains no footprint near " + where(out[k].rings[0][0]);
            return false;
        }
        out[k].id = join_ids(member_ids[k]);
        out[k].members = member_ids[k].size();
        out[k].height_m = heights[k];
        const std::string why = validate_rings(out[k].rings, where);
        if (!why.empty()) {
            error = "their union is not a valid polygon: " + why;
            return false;
        }
        compute_box(out[k]);
    }
    for (std::size_t a = 0; a < out.size(); ++a)
        for (std::size_t b = a + 1; b < out.size(); ++b)
            if (candidates_touch(out[a], out[b], 0.01)) {
                error = "parts of their union are closer than 1 cm near " + where(out[b].rings[0][0]);
                return false;
            }
    // Stepped roofs: a block whose members differ in height is split into one roof cell per height.
    for (std::size_t k = 0; k < out.size(); ++k) {
        std::vector<Rings> member_rings;
        std::vector<double> member_heights;
        std::vector<std::string> ids;
        for (const std::size_t g : member_pos[k]) {
            member_rings.push_back(polys[g]);
            member_heights.push_back(cands[group[g]].height_m);
            ids.push_back(cands[group[g]].id);
        }
        if (std::all_of(member_heights.begin(), member_heights.end(), [&](double h) { return h == member_heights[0]; }))
            continue;
        const Rings outline = out[k].rings;
        const std::string why = split_into_cells(out[k], member_rings, member_heights, ids, where);
        if (!why.empty()) {
            std::ostringstream os;
            os << "building " << out[k].id << ": " << why << "; one flat roof at " << out[k].height_m << " m";
            flat_roofed.push_back(os.str());
            out[k].cells.clear();
            out[k].rings = outline;
            compute_box(out[k]);
        }
    }
    parts = std::move(out);
    return true;
}

// Footprints of one group whose areas overlap (as read, before hairline gaps were closed), each pair reported once.
void report_overlaps(const std::vector<Candidate>& cands, const std::vector<std::size_t>& group, const Where& where,
                     std::vector<std::string>& overlaps) {
    for (std::size_t a = 0; a < group.size(); ++a)
        for (std::size_t b = a + 1; b < group.size(); ++b) {
            const Candidate& p = cands[group[a]];
            const Candidate& q = cands[group[b]];
            if (p.lo.x >= q.hi.x || q.lo.x >= p.hi.x || p.lo.y >= q.hi.y || q.lo.y >= p.hi.y) continue;
            double area = 0;
            std::string error;
            if (!internal::polygon_intersection_area(p.rings, q.rings, area, error) || !(area > 1e-6)) continue;
            std::ostringstream os;
            os << std::fixed << std::setprecision(2) << "buildings " << p.id << " and " << q.id << " overlap (" << area
               << " m2) near " << where(p.rings[0][0]) << ": ";
            os.unsetf(std::ios::fixed);
            os << std::setprecision(6);
            if (p.height_m == q.height_m) os << "one roof (both " << p.height_m << " m)";
            else {
                const Candidate& tall = p.height_m > q.height_m ? p : q;
                os << "the overlap takes " << tall.id << "'s roof (" << tall.height_m << " m)";
            }
            overlaps.push_back(os.str());
        }
}

}  // namespace

// Step 2: groups of touching/overlapping footprints (sweep over x-sorted boxes), each united into blocks.
std::vector<Candidate> unite_touching(std::vector<Candidate>& cands, const JoinOptions& options, const Where& where,
                                      const Reject& reject, std::size_t& merged_groups, JoinResult& result) {
    std::vector<Candidate> blocks;
    const double tol = options.touch_tolerance_m;
    UnionFind uf(cands.size());
    std::vector<std::size_t> order(cands.size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return cands[a].lo.x < cands[b].lo.x; });
    for (std::size_t i = 0; i < order.size(); ++i)
        for (std::size_t j = i + 1; j < order.size() && cands[order[j]].lo.x <= cands[order[i]].hi.x + tol; ++j)
            if (candidates_touch(cands[order[i]], cands[order[j]], tol)) uf.unite(order[i], order[j]);
    std::vector<std::vector<std::size_t>> groups(cands.size());
    for (std::size_t i = 0; i < cands.size(); ++i) groups[uf.find(i)].push_back(i);
    for (auto& group : groups) {
        if (group.empty()) continue;
        if (group.size() == 1) {
            blocks.push_back(std::move(cands[group[0]]));
            continue;
        }
        report_overlaps(cands, group, where, result.overlaps);
        std::string error;
        std::vector<Candidate> parts;
        if (unite_group(cands, group, where, tol, parts, error, result.flat_roofed)) {
            for (auto& part : parts) {
                if (part.members > 1) ++merged_groups;
                blocks.push_back(std::move(part));
            }
            continue;
        }
        // Fallback: keep the largest footprint of the group.
        std::size_t largest = group[0];
        for (const std::size_t i : group)
            if (cands[i].area > cands[largest].area) largest = i;
        for (const std::size_t i : group)
            if (i != largest)
                reject(cands[i].id,
                       "overlaps/touches building " + cands[largest].id + " near " + where(cands[i].rings[0][0]) + " (" +
                           error + ")",
                       false);
        blocks.push_back(std::move(cands[largest]));
    }
    return blocks;
}

}  // namespace umbra::modeling::internal
