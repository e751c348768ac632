// Buildings as protrusions of the terrain shell (the ∪* join of the thesis, flat roofs, stepped in joined blocks):
//   1. validate footprints (local coordinates, rings cleaned and oriented),
//   2. group touching/overlapping footprints and unite each group; a block of different heights is split into roof
//      cells (one per height, the taller member owning an overlap),
//   3. nudge vertices off the grid's lines so no footprint vertex lies on a mesh edge,
//   4. locate the outline on the terrain and compute every footprint-edge × mesh-edge crossing once per mesh edge,
//   5. re-triangulate the cut terrain triangles (CDT), drop what lies under a building,
//   6. walls from the ground vertices along each ring to the roof of the cell behind them, step walls between cells
//      of different heights, each cell's roof by CDT,
//   7. compact the vertex list.
#include "umbra/modeling/buildings.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <iomanip>
#include <map>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "internal/cdt.hpp"
#include "umbra/base/error.hpp"

namespace umbra::modeling {
namespace {

using Ring = std::vector<Vec2>;
using Rings = std::vector<Ring>;

Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
Vec2 operator*(Vec2 a, double s) { return {a.x * s, a.y * s}; }
double dot2(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
double len2d(Vec2 a) { return std::sqrt(dot2(a, a)); }
// > 0 when c is left of a→b.
double orient(Vec2 a, Vec2 b, Vec2 c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }

double signed_area(const Ring& r) {
    double a = 0;
    for (std::size_t i = 0, n = r.size(); i < n; ++i) a += r[i].x * r[(i + 1) % n].y - r[(i + 1) % n].x * r[i].y;
    return 0.5 * a;
}

bool point_in_ring(Vec2 p, const Ring& r) {
    bool inside = false;
    for (std::size_t i = 0, j = r.size() - 1; i < r.size(); j = i++) {
        if ((r[i].y > p.y) != (r[j].y > p.y)) {
            const double x = r[j].x + (p.y - r[j].y) * (r[i].x - r[j].x) / (r[i].y - r[j].y);
            if (p.x < x) inside = !inside;
        }
    }
    return inside;
}

bool point_in_polygon(Vec2 p, const Rings& rings) {
    if (!point_in_ring(p, rings[0])) return false;
    for (std::size_t h = 1; h < rings.size(); ++h)
        if (point_in_ring(p, rings[h])) return false;
    return true;
}

double point_segment_distance(Vec2 p, Vec2 a, Vec2 b) {
    const Vec2 d = b - a;
    const double l2 = dot2(d, d);
    double t = l2 > 0 ? dot2(p - a, d) / l2 : 0;
    t = std::clamp(t, 0.0, 1.0);
    return len2d(p - (a + d * t));
}

// Closed segments a-b and c-d share a point.
bool segments_touch(Vec2 a, Vec2 b, Vec2 c, Vec2 d) {
    const double o1 = orient(a, b, c), o2 = orient(a, b, d), o3 = orient(c, d, a), o4 = orient(c, d, b);
    if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0))) return true;
    auto on = [](Vec2 p, Vec2 q, Vec2 r, double o) {  // r on segment p-q given orient(p,q,r) = o
        return o == 0 && std::min(p.x, q.x) <= r.x && r.x <= std::max(p.x, q.x) && std::min(p.y, q.y) <= r.y &&
               r.y <= std::max(p.y, q.y);
    };
    return on(a, b, c, o1) || on(a, b, d, o2) || on(c, d, a, o3) || on(c, d, b, o4);
}

double segment_distance(Vec2 a, Vec2 b, Vec2 c, Vec2 d) {
    if (segments_touch(a, b, c, d)) return 0;
    return std::min({point_segment_distance(a, c, d), point_segment_distance(b, c, d), point_segment_distance(c, a, b),
                     point_segment_distance(d, a, b)});
}

// Formatting of scene-CRS coordinates in messages.
struct Where {
    Vec3 origin;
    std::string operator()(Vec2 p) const {
        std::ostringstream os;
        os << std::fixed << std::setprecision(2) << "(" << p.x + origin.x << ", " << p.y + origin.y << ")";
        return os.str();
    }
};

std::string ring_name(std::size_t k) { return k == 0 ? "outer ring" : "hole " + std::to_string(k); }

// Ring self-intersection (closed segments; adjacent segments may only share their common vertex). Returns the index
// of an offending segment or -1.
long self_intersection(const Ring& r) {
    const std::size_t n = r.size();
    for (std::size_t i = 0; i < n; ++i) {
        const Vec2 a = r[i], b = r[(i + 1) % n];
        for (std::size_t j = i + 1; j < n; ++j) {
            const Vec2 c = r[j], d = r[(j + 1) % n];
            const bool next = j == i + 1, prev = (j + 1) % n == i;
            if (next || prev) {
                // Adjacent: fold-back (collinear, opposite directions) is a self-overlap.
                const Vec2 u = next ? a - b : b - a, v = next ? d - c : c - d;
                if (orient({0, 0}, u, v) == 0 && dot2(u, v) > 0) return long(i);
                continue;
            }
            if (segments_touch(a, b, c, d)) return long(i);
        }
    }
    return -1;
}

// Cleans one ring: local coordinates, no closing repetition, no consecutive duplicates.
Ring clean_ring(const geo::Ring& in, const Vec3& origin) {
    Ring r;
    r.reserve(in.size());
    for (const auto& p : in) {
        const Vec2 q{p.x - origin.x, p.y - origin.y};
        if (!r.empty() && len2d(q - r.back()) < 1e-6) continue;
        r.push_back(q);
    }
    while (r.size() > 1 && len2d(r.back() - r.front()) < 1e-6) r.pop_back();
    return r;
}

// Validates and orients rings (outer CCW, holes CW). Returns "" or the reason (without the id prefix).
std::string validate_rings(Rings& rings, const Where& where) {
    if (rings.empty()) return "no rings";
    for (std::size_t k = 0; k < rings.size(); ++k) {
        Ring& r = rings[k];
        if (r.size() < 3) {
            std::ostringstream os;
            os << ring_name(k) << " has fewer than 3 distinct vertices (" << r.size() << ")";
            if (!r.empty()) os << " at " << where(r[0]);
            return os.str();
        }
        // All vertices on one line: zero area (checked first: such a ring also folds back on itself).
        std::size_t far = 1;
        for (std::size_t i = 1; i < r.size(); ++i)
            if (len2d(r[i] - r[0]) > len2d(r[far] - r[0])) far = i;
        double off_line = 0;
        for (const auto& p : r) off_line = std::max(off_line, std::abs(orient(r[0], r[far], p)) / len2d(r[far] - r[0]));
        if (off_line < 1e-6) return ring_name(k) + " has zero area near " + where(r[0]);
        const long s = self_intersection(r);
        if (s >= 0) return "self-intersecting " + ring_name(k) + " near " + where(r[std::size_t(s)]);
        if (std::abs(signed_area(r)) < 1e-6) return ring_name(k) + " has zero area near " + where(r[0]);
        const bool ccw = signed_area(r) > 0;
        if ((k == 0) != ccw) std::reverse(r.begin(), r.end());
    }
    const Ring& outer = rings[0];
    for (std::size_t h = 1; h < rings.size(); ++h) {
        const Ring& hole = rings[h];
        bool crosses = false;
        for (std::size_t i = 0; i < hole.size() && !crosses; ++i)
            for (std::size_t j = 0; j < outer.size() && !crosses; ++j)
                crosses = segments_touch(hole[i], hole[(i + 1) % hole.size()], outer[j], outer[(j + 1) % outer.size()]);
        if (crosses || !point_in_ring(hole[0], outer)) return ring_name(h) + " outside its shell near " + where(hole[0]);
        for (std::size_t g = 1; g < h; ++g) {
            const Ring& other = rings[g];
            bool touch = point_in_ring(hole[0], other) || point_in_ring(other[0], hole);
            for (std::size_t i = 0; i < hole.size() && !touch; ++i)
                for (std::size_t j = 0; j < other.size() && !touch; ++j)
                    touch = segments_touch(hole[i], hole[(i + 1) % hole.size()], other[j],
                                           other[(j + 1) % other.size()]);
            if (touch) return ring_name(h) + " overlaps " + ring_name(g) + " near " + where(hole[0]);
        }
    }
    return "";
}

// One flat part of a stepped roof, in local coordinates (its vertices on the block's outline are outline vertices).
struct CellDraft {
    std::string id;  // footprint ids of this height inside it
    Rings rings;     // outer CCW, holes CW, as CGAL gave them
    double height_m = 0;
};

struct Candidate {
    std::string id;
    Rings rings;
    double height_m = 0;
    double area = 0;
    Vec2 lo, hi;              // bounding box
    std::size_t members = 1;  // footprints united into it
    std::vector<CellDraft> cells;  // empty: one flat roof at height_m
};

void compute_box(Candidate& c) {
    c.lo = {1e300, 1e300};
    c.hi = {-1e300, -1e300};
    for (const auto& p : c.rings[0]) {
        c.lo = {std::min(c.lo.x, p.x), std::min(c.lo.y, p.y)};
        c.hi = {std::max(c.hi.x, p.x), std::max(c.hi.y, p.y)};
    }
    c.area = 0;
    for (const auto& r : c.rings) c.area += signed_area(r);  // holes are CW: they subtract
}

bool candidates_touch(const Candidate& a, const Candidate& b, double tol) {
    if (a.lo.x > b.hi.x + tol || b.lo.x > a.hi.x + tol || a.lo.y > b.hi.y + tol || b.lo.y > a.hi.y + tol) return false;
    for (const auto& ra : a.rings)
        for (std::size_t i = 0; i < ra.size(); ++i)
            for (const auto& rb : b.rings)
                for (std::size_t j = 0; j < rb.size(); ++j)
                    if (segment_distance(ra[i], ra[(i + 1) % ra.size()], rb[j], rb[(j + 1) % rb.size()]) <= tol)
                        return true;
    return point_in_polygon(a.rings[0][0], b.rings) || point_in_polygon(b.rings[0][0], a.rings);
}

std::string join_ids(const std::vector<std::string>& ids) {
    std::string s;
    for (const auto& id : ids) s += (s.empty() ? "" : "+") + id;
    return s;
}

// A point strictly inside a footprint: 5 cm to the material side of an edge midpoint.
Vec2 interior_probe(const Candidate& c) {
    const Ring& r = c.rings[0];
    for (std::size_t i = 0; i < r.size(); ++i) {
        const Vec2 a = r[i], b = r[(i + 1) % r.size()], d = b - a;
        const double l = len2d(d);
        if (l < 0.2) continue;
        const Vec2 probe = (a + b) * 0.5 + Vec2{-d.y / l, d.x / l} * 0.05;  // left of a CCW ring: inside
        if (point_in_polygon(probe, c.rings)) return probe;
    }
    return r[0];
}

bool same_xy(Vec2 a, Vec2 b) { return a.x == b.x && a.y == b.y; }

// Points 5 cm inside a footprint, one per edge of its outer ring longer than 20 cm (which cells it reaches).
std::vector<Vec2> edge_probes(const Rings& rings) {
    std::vector<Vec2> probes;
    const Ring& r = rings[0];
    for (std::size_t i = 0; i < r.size(); ++i) {
        const Vec2 a = r[i], b = r[(i + 1) % r.size()], d = b - a;
        const double l = len2d(d);
        if (l < 0.2) continue;
        const Vec2 probe = (a + b) * 0.5 + Vec2{-d.y / l, d.x / l} * 0.05;  // left of a CCW ring: inside
        if (point_in_polygon(probe, rings)) probes.push_back(probe);
    }
    return probes;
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
                if (len2d(*p - q) < eps_m) *p = q;
    for (auto& r : b.rings) {
        Ring out;
        for (std::size_t i = 0; i < r.size(); ++i) {
            const Vec2 a = r[i], e = r[(i + 1) % r.size()];
            out.push_back(a);
            std::vector<std::pair<double, Vec2>> on;
            for (const Vec2* p : cell_points) {
                if (same_xy(*p, a) || same_xy(*p, e) || point_segment_distance(*p, a, e) >= eps_m) continue;
                const double t = dot2(*p - a, e - a) / dot2(e - a, e - a);
                if (t > 0 && t < 1) on.emplace_back(t, *p);
            }
            std::sort(on.begin(), on.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
            for (const auto& [t, p] : on)
                if (!same_xy(out.back(), p)) out.push_back(p);
        }
        r = std::move(out);
    }
    // And the other way round: a block vertex on a cell edge (a corner the cell's ring passes straight through)
    // becomes a vertex of that cell, so that the cell follows it when the outline is moved off the grid's lines.
    for (auto& c : b.cells)
        for (auto& r : c.rings) {
            Ring out;
            for (std::size_t i = 0; i < r.size(); ++i) {
                const Vec2 a = r[i], e = r[(i + 1) % r.size()];
                out.push_back(a);
                std::vector<std::pair<double, Vec2>> on;
                for (const auto& br : b.rings)
                    for (const Vec2& p : br) {
                        if (same_xy(p, a) || same_xy(p, e) || point_segment_distance(p, a, e) >= eps_m) continue;
                        const double t = dot2(p - a, e - a) / dot2(e - a, e - a);
                        if (t > 0 && t < 1) on.emplace_back(t, p);
                    }
                std::sort(on.begin(), on.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
                for (const auto& [t, p] : on)
                    if (!same_xy(out.back(), p)) out.push_back(p);
            }
            r = std::move(out);
        }
}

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
            for (const Vec2 p : edge_probes(member_rings[m])) reaches = reaches || point_in_polygon(p, d.rings);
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
        auto it = std::find_if(stack.begin(), stack.end(), [&](Vec2 q) { return len2d(q - p) < 1e-7; });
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
                    if (b == a || point_in_polygon(v, polys[b])) continue;
                    for (const auto& o : polys[b])
                        for (std::size_t j = 0; j < o.size(); ++j) {
                            const Vec2 c = o[j], d = o[(j + 1) % o.size()], e = d - c;
                            const double t = std::clamp(dot2(v - c, e) / dot2(e, e), 0.0, 1.0);
                            const Vec2 foot = c + e * t;
                            const double dist = len2d(foot - v);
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
    auto clean = [](const Ring& ring) {
        Ring cleaned;
        for (const auto& p : ring)
            if (cleaned.empty() || len2d(p - cleaned.back()) >= 1e-6) cleaned.push_back(p);
        while (cleaned.size() > 1 && len2d(cleaned.back() - cleaned.front()) < 1e-6) cleaned.pop_back();
        return cleaned;
    };
    auto same = [](Vec2 a, Vec2 b) { return len2d(a - b) < 1e-7; };
    // Material = inside an odd number of the union's rings (as CGAL gave them).
    std::vector<Ring> union_rings;
    // Rings to resolve: a hole that touches its shell in a vertex is spliced into it, so that every pinch of a shell
    // is a vertex its ring visits twice.
    std::vector<Ring> work;
    for (const auto& pwh : united) {
        std::vector<Ring> rings;
        for (const auto& ring : pwh) rings.push_back(clean(ring));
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
        for (const auto& r : union_rings) inside = inside != point_in_ring(p, r);
        return inside;
    };
    // Material side (left of the traversal) of the corner a → v → b.
    auto pulled = [&](Vec2 a, Vec2 v, Vec2 b) {
        const Vec2 d1 = (v - a) * (1.0 / len2d(v - a)), d2 = (b - v) * (1.0 / len2d(b - v));
        Vec2 bis = Vec2{-d1.y, d1.x} + Vec2{-d2.y, d2.x};
        if (len2d(bis) < 1e-9) bis = Vec2{-d1.y, d1.x};
        return v + bis * (pull_m / len2d(bis));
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
            if (point_in_ring(h[0], out[k].rings[0]) &&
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
            if (point_in_polygon(probe, out[k].rings)) {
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

struct UnionFind {
    std::vector<std::size_t> p;
    explicit UnionFind(std::size_t n) : p(n) { std::iota(p.begin(), p.end(), std::size_t(0)); }
    std::size_t find(std::size_t x) {
        while (p[x] != x) x = p[x] = p[p[x]];
        return x;
    }
    void unite(std::size_t a, std::size_t b) {
        a = find(a), b = find(b);
        if (a != b) p[std::max(a, b)] = std::min(a, b);
    }
};

// The grid as seen from local coordinates: node (c, r) at (x0 + c·dx, y0 − r·dy).
struct GridFrame {
    double x0, y0, dx, dy;
    int cols, rows;
    double u(double x) const { return (x - x0) / dx; }
    double w(double y) const { return (y0 - y) / dy; }
    Vec2 node(int c, int r) const { return {x0 + c * dx, y0 - r * dy}; }
};

// Distance (metres) from p to the nearest grid line, cell diagonal (both directions: partial blocks use the other
// one) or node.
double line_clearance(const GridFrame& g, Vec2 p) {
    const double u = g.u(p.x), w = g.w(p.y);
    const double du = std::abs(u - std::round(u)) * g.dx, dw = std::abs(w - std::round(w)) * g.dy;
    const double diag_scale = 1.0 / std::sqrt(1.0 / (g.dx * g.dx) + 1.0 / (g.dy * g.dy));
    const double d1 = std::abs((u - w) - std::round(u - w)) * diag_scale;
    const double d2 = std::abs((u + w) - std::round(u + w)) * diag_scale;
    return std::min({du, dw, d1, d2});
}

// Distance (metres) from segment a-b to the nearest grid node.
double node_clearance(const GridFrame& g, Vec2 a, Vec2 b) {
    const int c0 = std::max(0, int(std::floor(std::min(g.u(a.x), g.u(b.x)))) - 1);
    const int c1 = std::min(g.cols - 1, int(std::ceil(std::max(g.u(a.x), g.u(b.x)))) + 1);
    const int r0 = std::max(0, int(std::floor(std::min(g.w(a.y), g.w(b.y)))) - 1);
    const int r1 = std::min(g.rows - 1, int(std::ceil(std::max(g.w(a.y), g.w(b.y)))) + 1);
    double best = 1e300;
    for (int rr = r0; rr <= r1; ++rr)
        for (int cc = c0; cc <= c1; ++cc) best = std::min(best, point_segment_distance(g.node(cc, rr), a, b));
    return best;
}

// Moves vertices so that no vertex lies within `tol` of a grid line, cell diagonal or node and no edge passes within
// `tol` of a node. A vertex that fails (itself or through one of its two edges) is moved to the first clear position
// on a spiral of radius ≥ `step`; the test of a vertex covers both its edges, so a pass without a move ends it.
// Returns the number of vertex moves, or −1 when no clear position was found.
long nudge_rings(Rings& rings, const GridFrame& g, double tol, double step) {
    long moved = 0;
    // Moving vertex i of ring k to q must not make its two edges touch any other edge of the footprint.
    auto keeps_simple = [&](std::size_t k, std::size_t i, Vec2 q) {
        const std::size_t n = rings[k].size();
        const Vec2 prev = rings[k][(i + n - 1) % n], next = rings[k][(i + 1) % n];
        for (std::size_t m = 0; m < rings.size(); ++m) {
            const Ring& o = rings[m];
            for (std::size_t j = 0; j < o.size(); ++j) {
                const std::size_t j2 = (j + 1) % o.size();
                if (m == k && (j == i || j2 == i)) continue;  // the moved edges themselves
                const Vec2 c = o[j], d = o[j2];
                const bool prev_adjacent = m == k && (j2 == (i + n - 1) % n);  // edge ending at prev
                const bool next_adjacent = m == k && (j == (i + 1) % n);       // edge starting at next
                if (!prev_adjacent && segments_touch(prev, q, c, d)) return false;
                if (!next_adjacent && segments_touch(q, next, c, d)) return false;
            }
        }
        return true;
    };
    for (std::size_t ring_index = 0; ring_index < rings.size(); ++ring_index) {
        Ring& r = rings[ring_index];
        const std::size_t n = r.size();
        // Pass 0 clears the vertices alone (then no vertex is near a node); later passes the vertices with their edges.
        int pass = 0;
        auto ok = [&](std::size_t i, Vec2 q, double t) {
            return line_clearance(g, q) > t && (pass == 0 || (node_clearance(g, r[(i + n - 1) % n], q) > t &&
                                                              node_clearance(g, q, r[(i + 1) % n]) > t));
        };
        for (pass = 0; pass < 6; ++pass) {
            bool changed = false;
            for (std::size_t i = 0; i < n; ++i) {
                if (ok(i, r[i], tol)) continue;
                bool found = false;
                for (int k = 0; k < 48 && !found; ++k) {
                    const double angle = 0.5 + 2.39996323 * k, radius = step * (1.0 + 0.25 * (k / 8));
                    const Vec2 q{r[i].x + radius * std::cos(angle), r[i].y + radius * std::sin(angle)};
                    if (ok(i, q, 1.5 * tol) && keeps_simple(ring_index, i, q)) {
                        r[i] = q;
                        found = true;
                    }
                }
                // Not found: an edge may pass a node near its other end; the neighbour is tried on the next pass.
                if (!found && pass == 0) return -1;
                moved += found ? 1 : 0;
                changed = true;
            }
            if (!changed && pass > 0) break;
        }
        if (pass == 6) return -1;
    }
    return moved;
}

// Terrain point location through the block structure of facet_grid.
struct Locator {
    const TerrainMesh& terrain;
    GridFrame g;
    bool inside_triangle(std::size_t t, Vec2 p) const {
        const auto& tri = terrain.mesh.triangles[t];
        const auto& V = terrain.mesh.vertices;
        const Vec2 a{V[tri[0]].x, V[tri[0]].y}, b{V[tri[1]].x, V[tri[1]].y}, c{V[tri[2]].x, V[tri[2]].y};
        return orient(a, b, p) >= 0 && orient(b, c, p) >= 0 && orient(c, a, p) >= 0;
    }
    bool in_extent(Vec2 p) const {
        const double u = g.u(p.x), w = g.w(p.y);
        return u >= 0 && w >= 0 && u <= g.cols - 1 && w <= g.rows - 1;
    }
    // Triangle index containing p, or −1.
    std::int64_t locate(Vec2 p) const {
        const int c0 = int(std::floor(g.u(p.x))), r0 = int(std::floor(g.w(p.y)));
        static const int order[9][2] = {{0, 0}, {-1, 0}, {1, 0}, {0, -1}, {0, 1}, {-1, -1}, {1, -1}, {-1, 1}, {1, 1}};
        for (const auto& d : order) {
            const int c = c0 + d[0], r = r0 + d[1];
            if (c < 0 || r < 0 || c >= g.cols - 1 || r >= g.rows - 1) continue;
            const std::size_t cell = std::size_t(r) * std::size_t(g.cols - 1) + std::size_t(c);
            for (int k = 0; k < 2; ++k) {
                const std::int64_t t = terrain.cell_triangles[2 * cell + k];
                if (t >= 0 && inside_triangle(std::size_t(t), p)) return t;
            }
        }
        return -1;
    }
    double height_in(std::size_t t, Vec2 p) const {
        const auto& tri = terrain.mesh.triangles[t];
        const auto& V = terrain.mesh.vertices;
        const Vec2 a{V[tri[0]].x, V[tri[0]].y}, b{V[tri[1]].x, V[tri[1]].y}, c{V[tri[2]].x, V[tri[2]].y};
        const double det = orient(a, b, c);
        const double l1 = orient(c, a, p) / det, l2 = orient(a, b, p) / det, l0 = 1 - l1 - l2;
        return l0 * V[tri[0]].z + l1 * V[tri[1]].z + l2 * V[tri[2]].z;
    }
};

std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) {
    return (std::uint64_t(std::min(a, b)) << 32) | std::max(a, b);
}

// One footprint-edge × mesh-edge crossing.
struct Crossing {
    std::uint64_t edge;
    double t;  // along the mesh edge, from its lower to its higher vertex index
    double s;  // along the footprint edge
    Vec3 p;
};

// Everything the commit step needs for one building, computed without touching the shared mesh.
struct Placement {
    std::vector<std::vector<std::int64_t>> vertex_triangle;           // per ring, per vertex: containing triangle
    std::vector<std::vector<std::vector<Crossing>>> crossings;        // per ring, per edge: sorted by s
    std::vector<std::vector<std::vector<std::int64_t>>> piece_tri;    // per ring, per edge: triangle of each piece
};

// Locates a building's outline on the terrain. Returns "" or the reason.
std::string place(const Rings& rings, const Locator& loc, const Where& where, Placement& out) {
    const auto& V = loc.terrain.mesh.vertices;
    const auto& T = loc.terrain.mesh.triangles;
    const GridFrame& g = loc.g;
    out = Placement{};
    std::vector<std::uint64_t> edges;
    for (std::size_t k = 0; k < rings.size(); ++k) {
        const Ring& r = rings[k];
        out.vertex_triangle.emplace_back(r.size(), -1);
        out.crossings.emplace_back(r.size());
        out.piece_tri.emplace_back(r.size());
        for (std::size_t i = 0; i < r.size(); ++i) {
            const std::int64_t t = loc.locate(r[i]);
            if (t < 0)
                return loc.in_extent(r[i]) ? "outline crosses a terrain void at " + where(r[i])
                                           : "outline is outside the terrain at " + where(r[i]);
            out.vertex_triangle[k][i] = t;
        }
        for (std::size_t i = 0; i < r.size(); ++i) {
            const Vec2 p = r[i], q = r[(i + 1) % r.size()];
            // Candidate mesh edges: those of the blocks under the segment's bounding box.
            const int c0 = std::max(0, int(std::floor(std::min(g.u(p.x), g.u(q.x)))));
            const int c1 = std::min(g.cols - 2, int(std::floor(std::max(g.u(p.x), g.u(q.x)))));
            const int r0 = std::max(0, int(std::floor(std::min(g.w(p.y), g.w(q.y)))));
            const int r1 = std::min(g.rows - 2, int(std::floor(std::max(g.w(p.y), g.w(q.y)))));
            edges.clear();
            for (int rr = r0; rr <= r1; ++rr)
                for (int cc = c0; cc <= c1; ++cc) {
                    const std::size_t cell = std::size_t(rr) * std::size_t(g.cols - 1) + std::size_t(cc);
                    for (int m = 0; m < 2; ++m) {
                        const std::int64_t t = loc.terrain.cell_triangles[2 * cell + m];
                        if (t < 0) continue;
                        const auto& tri = T[std::size_t(t)];
                        for (int e = 0; e < 3; ++e) edges.push_back(edge_key(tri[e], tri[(e + 1) % 3]));
                    }
                }
            std::sort(edges.begin(), edges.end());
            edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
            auto& cross = out.crossings[k][i];
            for (const std::uint64_t key : edges) {
                const std::uint32_t ia = std::uint32_t(key >> 32), ib = std::uint32_t(key & 0xffffffffu);
                const Vec2 a{V[ia].x, V[ia].y}, b{V[ib].x, V[ib].y};
                const double o1 = orient(a, b, p), o2 = orient(a, b, q);
                const double o3 = orient(p, q, a), o4 = orient(p, q, b);
                if (!((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0))) continue;
                if (!((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0))) {
                    if (o3 == 0 || o4 == 0) return "outline passes through a terrain node near " + where(p);
                    continue;
                }
                Crossing c;
                c.edge = key;
                c.t = o3 / (o3 - o4);
                c.s = o1 / (o1 - o2);
                c.p = V[ia] + (V[ib] - V[ia]) * c.t;  // on the mesh edge: the terrain's own surface
                cross.push_back(c);
            }
            std::sort(cross.begin(), cross.end(), [](const Crossing& x, const Crossing& y) { return x.s < y.s; });
            // The pieces between consecutive crossings each lie inside one terrain triangle.
            auto& pieces = out.piece_tri[k][i];
            for (std::size_t j = 0; j <= cross.size(); ++j) {
                const Vec2 from = j == 0 ? p : Vec2{cross[j - 1].p.x, cross[j - 1].p.y};
                const Vec2 to = j == cross.size() ? q : Vec2{cross[j].p.x, cross[j].p.y};
                const Vec2 mid = (from + to) * 0.5;
                const std::int64_t t = loc.locate(mid);
                if (t < 0)
                    return loc.in_extent(mid) ? "outline crosses a terrain void at " + where(mid)
                                              : "outline is outside the terrain at " + where(mid);
                pieces.push_back(t);
            }
        }
    }
    return "";
}

struct CutTriangle {
    std::vector<std::array<std::uint32_t, 2>> segments;  // footprint pieces inside it (global vertex ids)
    std::vector<std::uint32_t> points;                   // footprint vertices inside it
    std::vector<std::int32_t> buildings;                 // candidates whose outline passes through it
};

using Reject = std::function<void(const std::string& id, const std::string& reason, bool is_input_error)>;

// Step 1: footprints in local coordinates, cleaned, validated and oriented.
std::vector<Candidate> validate_footprints(const std::vector<geo::Footprint>& footprints, const Vec3& origin,
                                           const Where& where, const Reject& reject) {
    std::vector<Candidate> cands;
    for (const auto& f : footprints) {
        if (!f.problem.empty()) {
            reject(f.id, f.problem, true);
            continue;
        }
        Candidate c;
        c.id = f.id;
        c.height_m = f.height_m;
        for (const auto& r : f.rings) c.rings.push_back(clean_ring(r, origin));
        if (!(f.height_m > 0) || !std::isfinite(f.height_m)) {
            std::ostringstream os;
            os << "height " << f.height_m << " m is not > 0";
            reject(f.id, os.str(), true);
            continue;
        }
        const std::string why = validate_rings(c.rings, where);
        if (!why.empty()) {
            reject(f.id, why, true);
            continue;
        }
        compute_box(c);
        cands.push_back(std::move(c));
    }
    return cands;
}

// Step 1b: footprints that leave the grid's node rectangle are clipped to it, inset by 0.3 cell so that the cut edge
// runs inside the border cells (not along the border's mesh edges); Sutherland–Hodgman per ring (the window is
// convex). Holes not wholly inside the window are dropped (their courtyard would open onto the cut). A clipped
// outline that is no longer a valid polygon (a concave footprint leaving and re-entering across the window) or is
// empty is rejected; each clip is reported in `clipped`.
void clip_to_terrain(std::vector<Candidate>& cands, Vec2 lo, Vec2 hi, const Where& where, const Reject& reject,
                     std::vector<std::string>& clipped) {
    auto inside_box = [&](Vec2 p) { return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y; };
    auto clip = [&](const Ring& in) {
        Ring out = in;
        for (int side = 0; side < 4 && !out.empty(); ++side) {
            auto keep = [&](Vec2 p) {
                switch (side) {
                    case 0: return p.x >= lo.x;
                    case 1: return p.x <= hi.x;
                    case 2: return p.y >= lo.y;
                    default: return p.y <= hi.y;
                }
            };
            auto cut = [&](Vec2 a, Vec2 b) {
                const double t = side == 0 ? (lo.x - a.x) / (b.x - a.x)
                               : side == 1 ? (hi.x - a.x) / (b.x - a.x)
                               : side == 2 ? (lo.y - a.y) / (b.y - a.y)
                                           : (hi.y - a.y) / (b.y - a.y);
                return a + (b - a) * t;
            };
            Ring next;
            for (std::size_t i = 0; i < out.size(); ++i) {
                const Vec2 a = out[i], b = out[(i + 1) % out.size()];
                const bool ka = keep(a), kb = keep(b);
                if (ka) next.push_back(a);
                if (ka != kb) next.push_back(cut(a, b));
            }
            out = std::move(next);
        }
        Ring cleaned;
        for (const auto& p : out)
            if (cleaned.empty() || len2d(p - cleaned.back()) >= 1e-6) cleaned.push_back(p);
        while (cleaned.size() > 1 && len2d(cleaned.back() - cleaned.front()) < 1e-6) cleaned.pop_back();
        return cleaned;
    };
    std::vector<Candidate> kept;
    for (auto& c : cands) {
        bool all_in = true;
        for (const auto& p : c.rings[0]) all_in = all_in && inside_box(p);
        if (all_in) {
            kept.push_back(std::move(c));
            continue;
        }
        const double before = c.area;
        Rings rings{clip(c.rings[0])};
        std::size_t dropped = 0;
        for (std::size_t h = 1; h < c.rings.size(); ++h) {
            bool in = true;
            for (const auto& p : c.rings[h]) in = in && inside_box(p);
            if (in) rings.push_back(c.rings[h]);
            else ++dropped;
        }
        if (rings[0].size() < 3 || std::abs(signed_area(rings[0])) < 1e-3) {
            reject(c.id, "outline is outside the terrain at " + where(c.rings[0][0]), true);
            continue;
        }
        const std::string why = validate_rings(rings, where);
        if (!why.empty()) {
            reject(c.id, "clipped to the terrain border, the outline is not a valid polygon: " + why, true);
            continue;
        }
        c.rings = std::move(rings);
        compute_box(c);
        std::ostringstream os;
        os << std::fixed << std::setprecision(1) << "building " << c.id << ": clipped to the terrain border near "
           << where(c.rings[0][0]) << " (" << before << " -> " << c.area << " m2";
        if (dropped) os << ", " << dropped << " courtyard(s) crossing the border dropped";
        os << ")";
        clipped.push_back(os.str());
        kept.push_back(std::move(c));
    }
    cands = std::move(kept);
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

// Steps 3 and 4: vertices moved off the grid's lines, blocks that then touch dropped, outlines located on the terrain.
void nudge_and_place(std::vector<Candidate>& blocks, const Locator& loc, const JoinOptions& options,
                     const Where& where, const Reject& reject, std::size_t& nudged_vertices,
                     std::vector<Candidate>& placed, std::vector<Placement>& placements,
                     std::vector<std::string>& flat_roofed) {
    const GridFrame& g = loc.g;
    std::vector<Candidate> nudged;
    std::vector<long> moves;
    for (auto& b : blocks) {
        const Rings before = b.rings;
        const long moved = nudge_rings(b.rings, g, options.degeneracy_tolerance_m, options.nudge_step_m);
        const std::string invalid = moved < 0 ? std::string() : validate_rings(b.rings, where);
        if (moved < 0 || !invalid.empty()) {
            reject(b.id,
                   "cannot be moved off the terrain grid's lines near " + where(before[0][0]) +
                       (moved < 0 ? std::string(" (no clear position found)") : " (the moved outline is invalid: " + invalid + ")"),
                   true);
            continue;
        }
        compute_box(b);
        if (!b.cells.empty() && moved > 0) {
            // The cells' outline vertices move with the outline's (bit-equal before, bit-equal after).
            std::map<std::pair<double, double>, Vec2> moved_to;
            for (std::size_t k = 0; k < b.rings.size(); ++k)
                for (std::size_t i = 0; i < b.rings[k].size(); ++i)
                    if (!same_xy(before[k][i], b.rings[k][i])) moved_to[{before[k][i].x, before[k][i].y}] = b.rings[k][i];
            for (auto& c : b.cells)
                for (auto& r : c.rings)
                    for (auto& p : r) {
                        const auto it = moved_to.find({p.x, p.y});
                        if (it != moved_to.end()) p = it->second;
                    }
            clean_cells(b);
            const std::string why = cells_consistent(b, where);
            if (!why.empty()) {
                std::ostringstream os;
                os << "building " << b.id << ": moved off the grid's lines, " << why << "; one flat roof at "
                   << b.height_m << " m";
                flat_roofed.push_back(os.str());
                b.cells.clear();
            }
        }
        nudged.push_back(std::move(b));
        moves.push_back(moved);
    }
    // Blocks are ≥ touch_tolerance apart before nudging; one that touches another afterwards (a nudge larger than the
    // gap) would cut the terrain twice along the same line: keep the larger one.
    std::vector<std::uint8_t> clash(nudged.size(), 0);
    {
        std::vector<std::size_t> order(nudged.size());
        std::iota(order.begin(), order.end(), std::size_t(0));
        std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return nudged[a].lo.x < nudged[b].lo.x; });
        const double gap = 0.5 * options.degeneracy_tolerance_m;
        for (std::size_t i = 0; i < order.size(); ++i)
            for (std::size_t k = i + 1; k < order.size() && nudged[order[k]].lo.x <= nudged[order[i]].hi.x + gap; ++k) {
                const std::size_t a = order[i], b = order[k];
                if (clash[a] || clash[b] || !candidates_touch(nudged[a], nudged[b], gap)) continue;
                const std::size_t loser = nudged[a].area < nudged[b].area ? a : b, winner = loser == a ? b : a;
                clash[loser] = 1;
                reject(nudged[loser].id,
                       "touches building " + nudged[winner].id + " after both were moved off the grid's lines near " +
                           where(nudged[loser].rings[0][0]),
                       false);
            }
    }
    for (std::size_t i = 0; i < nudged.size(); ++i) {
        if (clash[i]) continue;
        Candidate& b = nudged[i];
        // 4. Location on the terrain and the edge crossings.
        Placement pl;
        const std::string why = place(b.rings, loc, where, pl);
        if (!why.empty()) {
            reject(b.id, why, true);
            continue;
        }
        nudged_vertices += std::size_t(moves[i]);
        placed.push_back(std::move(b));
        placements.push_back(std::move(pl));
    }
}

// Needles of a triangulated cell: a cell edge that follows one member edge through several rounded intersection
// points is straight only up to the rounding (~1e-15 relative), and the CDT may join three such points into a
// triangle whose long edge passes within nanometres of its third vertex — a T-junction in all but name. Each such
// triangle (m, a, b), m within 1e-6 m (check_mesh's T-junction tolerance) of the inside of a–b, is flipped with its neighbour (b, a, q) across a–b into
// (m, a, q) and (m, q, b) when both are counter-clockwise; repeated until none is left (bounded).
// Returns the number of needles left (in a cell thinner than 1e-6 m every triangle is one).
std::size_t remove_needles(const std::vector<Vec2>& pts, std::vector<std::array<std::uint32_t, 3>>& tris) {
    auto needle = [&](std::uint32_t m, std::uint32_t a, std::uint32_t b) {
        const Vec2 pa = pts[a], pb = pts[b], pm = pts[m];
        const double s = dot2(pm - pa, pb - pa) / dot2(pb - pa, pb - pa);
        return s > 0 && s < 1 && point_segment_distance(pm, pa, pb) < 1e-6;
    };
    auto count = [&]() {
        std::size_t n = 0;
        for (const auto& t : tris) n += needle(t[0], t[1], t[2]) || needle(t[1], t[2], t[0]) || needle(t[2], t[0], t[1]);
        return n;
    };
    for (int pass = 0; pass < 16; ++pass) {
        std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> by_edge;  // directed edge → triangle
        for (std::size_t t = 0; t < tris.size(); ++t)
            for (int k = 0; k < 3; ++k) by_edge[{tris[t][k], tris[t][(k + 1) % 3]}] = t;
        bool changed = false;
        std::vector<std::uint8_t> touched(tris.size(), 0);
        for (std::size_t t = 0; t < tris.size(); ++t) {
            if (touched[t]) continue;
            for (int k = 0; k < 3; ++k) {
                const std::uint32_t m = tris[t][k], a = tris[t][(k + 1) % 3], b = tris[t][(k + 2) % 3];
                const Vec2 pa = pts[a], pb = pts[b], pm = pts[m];
                if (!needle(m, a, b)) continue;
                const auto it = by_edge.find({b, a});
                if (it == by_edge.end() || touched[it->second]) continue;
                const std::size_t u = it->second;
                std::uint32_t q = tris[u][0];
                for (int j = 0; j < 3; ++j)
                    if (tris[u][j] != a && tris[u][j] != b) q = tris[u][j];
                if (orient(pm, pa, pts[q]) <= 0 || orient(pm, pts[q], pb) <= 0) continue;
                tris[t] = {m, a, q};
                tris[u] = {m, q, b};
                touched[t] = touched[u] = 1;
                changed = true;
                break;
            }
        }
        if (!changed) break;
    }
    return count();
}

// Steps 5–7: the scene under construction — one vertex list shared by terrain, walls and roofs, the crossings owned
// by their mesh edge, the terrain triangles cut by outlines, and the output triangles.
struct SceneBuilder {
    const TerrainMesh& terrain;
    const Locator& loc;
    const Where& where;
    JoinResult& result;
    std::vector<Vec3> vertices;
    std::unordered_map<std::uint64_t, std::vector<std::pair<double, std::uint32_t>>> edge_splits;  // sorted by t
    std::unordered_map<std::uint32_t, CutTriangle> cut;

    void add_tri(std::uint32_t a, std::uint32_t b, std::uint32_t c, SurfaceKind kind, std::int32_t owner) {
        result.mesh.triangles.push_back({a, b, c});
        result.mesh.kind.push_back(kind);
        result.mesh.building.push_back(owner);
    }

    // Step 5: ground vertices of building `bi`, one per footprint vertex and one per crossing; returns the ordered
    // ground vertices of each ring.
    std::vector<std::vector<std::uint32_t>> commit_ground(std::int32_t bi, const Candidate& b, const Placement& pl) {
        std::vector<std::vector<std::uint32_t>> ground;
        for (std::size_t k = 0; k < b.rings.size(); ++k) {
            const Ring& r = b.rings[k];
            std::vector<std::uint32_t> corner(r.size());
            for (std::size_t i = 0; i < r.size(); ++i) {
                const std::size_t t = std::size_t(pl.vertex_triangle[k][i]);
                corner[i] = std::uint32_t(vertices.size());
                vertices.push_back(Vec3{r[i].x, r[i].y, loc.height_in(t, r[i])});
                auto& ct = cut[std::uint32_t(t)];
                ct.points.push_back(corner[i]);
            }
            std::vector<std::uint32_t> seq;
            for (std::size_t i = 0; i < r.size(); ++i) {
                std::uint32_t prev = corner[i];
                seq.push_back(prev);
                const auto& cross = pl.crossings[k][i];
                for (std::size_t j = 0; j <= cross.size(); ++j) {
                    std::uint32_t next;
                    if (j < cross.size()) {
                        next = std::uint32_t(vertices.size());
                        vertices.push_back(cross[j].p);
                        edge_splits[cross[j].edge].emplace_back(cross[j].t, next);
                        seq.push_back(next);
                    } else {
                        next = corner[(i + 1) % r.size()];
                    }
                    auto& ct = cut[std::uint32_t(pl.piece_tri[k][i][j])];
                    ct.segments.push_back({prev, next});
                    if (ct.buildings.empty() || ct.buildings.back() != bi)
                        ct.buildings.push_back(bi);
                    prev = next;
                }
            }
            ground.push_back(std::move(seq));
        }
        return ground;
    }

    // Step 6a: uncut terrain triangles, kept unless under a building.
    void keep_uncut_terrain(const std::vector<Candidate>& placed) {
        const GridFrame& g = loc.g;
        std::vector<std::uint8_t> removed(terrain.mesh.triangles.size(), 0);
        for (const auto& kv : cut) removed[kv.first] = 1;
        for (const auto& b : placed) {
            const int c0 = std::max(0, int(std::floor(g.u(b.lo.x)))), c1 = std::min(g.cols - 2, int(std::floor(g.u(b.hi.x))));
            const int r0 = std::max(0, int(std::floor(g.w(b.hi.y)))), r1 = std::min(g.rows - 2, int(std::floor(g.w(b.lo.y))));
            for (int rr = r0; rr <= r1; ++rr)
                for (int cc = c0; cc <= c1; ++cc) {
                    const std::size_t cell = std::size_t(rr) * std::size_t(g.cols - 1) + std::size_t(cc);
                    for (int m = 0; m < 2; ++m) {
                        const std::int64_t t = terrain.cell_triangles[2 * cell + m];
                        if (t < 0 || removed[std::size_t(t)]) continue;
                        const auto& tri = terrain.mesh.triangles[std::size_t(t)];
                        const Vec3 c3 = (vertices[tri[0]] + vertices[tri[1]] + vertices[tri[2]]) / 3.0;
                        if (point_in_polygon({c3.x, c3.y}, b.rings)) {
                            removed[std::size_t(t)] = 1;
                            ++result.removed_terrain_triangles;
                        }
                    }
                }
        }
        for (std::size_t t = 0; t < terrain.mesh.triangles.size(); ++t)
            if (!removed[t]) add_tri(terrain.mesh.triangles[t][0], terrain.mesh.triangles[t][1], terrain.mesh.triangles[t][2],
                                     SurfaceKind::terrain, -1);
    }

    // Step 6b: cut terrain triangles, re-triangulated (CDT of the boundary with the split vertices of its edges and the
    // footprint pieces inside); sub-triangles under a building dropped.
    void retriangulate_cut(const std::vector<Candidate>& placed) {
        std::vector<std::uint32_t> ids;
        std::vector<Vec2> pts;
        std::vector<std::array<std::uint32_t, 2>> cons;
        std::unordered_map<std::uint32_t, std::uint32_t> local;
        // Deterministic order (the map's iteration order is not).
        std::vector<std::uint32_t> cut_ids;
        cut_ids.reserve(cut.size());
        for (const auto& kv : cut) cut_ids.push_back(kv.first);
        std::sort(cut_ids.begin(), cut_ids.end());
        for (const std::uint32_t t : cut_ids) {
            const CutTriangle& ct = cut[t];
            ids.clear(), pts.clear(), cons.clear(), local.clear();
            auto local_of = [&](std::uint32_t v) {
                auto it = local.find(v);
                if (it != local.end()) return it->second;
                const std::uint32_t i = std::uint32_t(ids.size());
                local.emplace(v, i);
                ids.push_back(v);
                pts.push_back(Vec2{vertices[v].x, vertices[v].y});
                return i;
            };
            const auto& tri = terrain.mesh.triangles[t];
            std::vector<std::uint32_t> boundary;
            for (int e = 0; e < 3; ++e) {
                const std::uint32_t a = tri[e], b = tri[(e + 1) % 3];
                boundary.push_back(a);
                auto it = edge_splits.find(edge_key(a, b));
                if (it == edge_splits.end()) continue;
                if (a < b) for (const auto& s : it->second) boundary.push_back(s.second);
                else for (auto s = it->second.rbegin(); s != it->second.rend(); ++s) boundary.push_back(s->second);
            }
            for (std::size_t i = 0; i < boundary.size(); ++i)
                cons.push_back({local_of(boundary[i]), local_of(boundary[(i + 1) % boundary.size()])});
            for (const std::uint32_t p : ct.points) local_of(p);
            for (const auto& s : ct.segments) cons.push_back({local_of(s[0]), local_of(s[1])});
            const internal::CdtResult cdt = internal::constrained_delaunay(pts, cons);
            if (cdt.added_vertices || cdt.merged_points) {
                std::ostringstream os;
                os << "terrain triangle " << t << " near " << where(pts[0]) << ": CGAL added " << cdt.added_vertices
                   << " and merged " << cdt.merged_points << " vertices (buildings";
                for (const auto bi : ct.buildings) os << " " << placed[std::size_t(bi)].id;
                os << ")";
                result.diagnostics.push_back(os.str());
            }
            for (const auto& s : cdt.triangles) {
                if (s.nesting < 1) continue;  // outside the triangle's own boundary
                const Vec2 c{(pts[s.v[0]].x + pts[s.v[1]].x + pts[s.v[2]].x) / 3.0,
                             (pts[s.v[0]].y + pts[s.v[1]].y + pts[s.v[2]].y) / 3.0};
                bool under = false;
                for (const auto bi : ct.buildings) under = under || point_in_polygon(c, placed[std::size_t(bi)].rings);
                if (!under) add_tri(ids[s.v[0]], ids[s.v[1]], ids[s.v[2]], SurfaceKind::terrain, -1);
            }
        }
    }

    // Step 6c: walls from the ground vertices of each ring up to the roof of the cell behind them, step walls where
    // two cells of different heights meet (from the lower roof up to the higher), and each cell's roof (CDT with
    // courtyards). Every wall is a vertical panel over one planar edge whose two vertical sides carry every roof
    // height met at that point in between, so walls, step walls and roofs share their vertices exactly (no
    // T-junction, each edge in two triangles). `cells` empty: one flat roof over the whole outline. A stepped roof
    // that cannot be built consistently adds nothing and returns false with `why`; for a flat roof the same checks
    // only add diagnostics.
    bool add_walls_and_roofs(const Candidate& b, const std::vector<std::vector<std::uint32_t>>& ground,
                             const std::vector<CellDraft>& stepped_cells, const JoinOptions& options, std::string& why) {
        const bool stepped = !stepped_cells.empty();
        const std::vector<CellDraft> flat{CellDraft{b.id, b.rings, b.height_m}};
        const std::vector<CellDraft>& cells = stepped ? stepped_cells : flat;
        bool failed = false;
        auto problem = [&](const std::string& text) {
            if (stepped) {
                if (!failed) why = text;
                failed = true;
            } else {
                result.diagnostics.push_back("building " + b.id + ": " + text);
            }
        };
        // Reference ground: the mean along the outer ring; no wall lower than min_wall_height_m (JoinOptions).
        double sum = 0, zmax = -1e300, zmin = 1e300;
        for (const auto v : ground[0]) sum += vertices[v].z;
        for (const auto& r : ground)
            for (const auto v : r) zmax = std::max(zmax, vertices[v].z), zmin = std::min(zmin, vertices[v].z);
        const double mean = sum / double(ground[0].size());
        auto roof_height = [&](double h) { return std::max(mean + h, zmax + options.min_wall_height_m); };

        // Planar points (by exact coordinates): the outline's ground points, then the cells' inner vertices.
        std::map<std::pair<double, double>, std::uint32_t> pid_of;
        std::vector<Vec2> P;
        std::vector<std::int64_t> ground_of;
        auto pid = [&](Vec2 p) {
            const auto [it, fresh] = pid_of.emplace(std::make_pair(p.x, p.y), std::uint32_t(P.size()));
            if (fresh) {
                P.push_back(p);
                ground_of.push_back(-1);
            }
            return it->second;
        };
        // chain[(a, e)]: the ground points from outline corner a up to (without) the next corner e.
        std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<std::uint32_t>> chain;
        std::map<std::pair<std::uint32_t, std::uint32_t>, bool> outline_edges;  // (p, q) consecutive on the ground: used?
        for (std::size_t k = 0; k < b.rings.size(); ++k) {
            const Ring& r = b.rings[k];
            const auto& seq = ground[k];
            std::vector<std::uint32_t> seq_pid(seq.size());
            for (std::size_t s = 0; s < seq.size(); ++s) {
                seq_pid[s] = pid(Vec2{vertices[seq[s]].x, vertices[seq[s]].y});
                ground_of[seq_pid[s]] = seq[s];
            }
            for (std::size_t s = 0; s < seq.size(); ++s) outline_edges[{seq_pid[s], seq_pid[(s + 1) % seq.size()]}] = false;
            std::vector<std::size_t> at(r.size() + 1, seq.size());
            for (std::size_t i = 0, s = 0; i < r.size(); ++i) {
                while (s < seq.size() && !same_xy(P[seq_pid[s]], r[i])) ++s;
                at[i] = s;
            }
            if (at[0] != 0 || at[r.size() - 1] >= seq.size()) {
                problem("the ground ring lost a corner near " + where(r[0]));
                continue;
            }
            for (std::size_t i = 0; i < r.size(); ++i)
                chain[{pid(r[i]), pid(r[(i + 1) % r.size()])}] =
                    std::vector<std::uint32_t>(seq_pid.begin() + std::ptrdiff_t(at[i]), seq_pid.begin() + std::ptrdiff_t(at[i + 1]));
        }
        // The cells' rings as planar points, each edge split at every vertex lying on it: the outline's ground points
        // on outline edges, other cells' vertices on inner edges (where two cells of a third height's neighbours meet).
        std::vector<std::uint32_t> vertex_pids;
        for (const auto& r : b.rings)
            for (const auto& p : r) vertex_pids.push_back(pid(p));
        for (const auto& c : cells)
            for (const auto& r : c.rings)
                for (const auto& p : r) vertex_pids.push_back(pid(p));
        std::sort(vertex_pids.begin(), vertex_pids.end());
        vertex_pids.erase(std::unique(vertex_pids.begin(), vertex_pids.end()), vertex_pids.end());
        std::vector<double> z(cells.size());
        std::vector<std::vector<std::vector<std::uint32_t>>> cell_rings(cells.size());
        for (std::size_t c = 0; c < cells.size(); ++c) {
            z[c] = roof_height(cells[c].height_m);
            for (const auto& r : cells[c].rings) {
                std::vector<std::uint32_t> out;
                for (std::size_t i = 0; i < r.size(); ++i) {
                    const std::uint32_t a = pid(r[i]), e = pid(r[(i + 1) % r.size()]);
                    std::vector<std::uint32_t> sub{a};
                    if (!chain.count({a, e})) {
                        std::vector<std::pair<double, std::uint32_t>> on;
                        const Vec2 pa = P[a], pe = P[e];
                        for (const std::uint32_t q : vertex_pids) {
                            if (q == a || q == e || point_segment_distance(P[q], pa, pe) >= 1e-7) continue;
                            const double t = dot2(P[q] - pa, pe - pa) / dot2(pe - pa, pe - pa);
                            if (t > 0 && t < 1) on.emplace_back(t, q);
                        }
                        std::sort(on.begin(), on.end());
                        for (const auto& x : on) sub.push_back(x.second);
                    }
                    sub.push_back(e);
                    for (std::size_t j = 0; j + 1 < sub.size(); ++j) {
                        const auto it = chain.find({sub[j], sub[j + 1]});
                        if (it != chain.end()) out.insert(out.end(), it->second.begin(), it->second.end());
                        else out.push_back(sub[j]);
                    }
                }
                cell_rings[c].push_back(std::move(out));
            }
        }
        // Roof heights met at each planar point, and the directed edges (material on the left) of each cell.
        std::vector<std::vector<double>> heights_at(P.size());
        std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> edge_cell;
        for (std::size_t c = 0; c < cells.size(); ++c)
            for (const auto& r : cell_rings[c])
                for (std::size_t i = 0; i < r.size(); ++i) {
                    heights_at[r[i]].push_back(z[c]);
                    const std::uint32_t e = r[(i + 1) % r.size()];
                    if (r[i] == e || !edge_cell.emplace(std::make_pair(r[i], e), c).second) {
                        problem("two roof cells run along the same edge the same way near " + where(P[r[i]]));
                    }
                }
        for (auto& h : heights_at) {
            std::sort(h.begin(), h.end());
            h.erase(std::unique(h.begin(), h.end()), h.end());
        }
        std::map<std::pair<std::uint32_t, double>, std::uint32_t> lifted;
        auto at_height = [&](std::uint32_t p, double zz) {
            const auto [it, fresh] = lifted.emplace(std::make_pair(p, zz), std::uint32_t(vertices.size()));
            if (fresh) vertices.push_back(Vec3{P[p].x, P[p].y, zz});
            return it->second;
        };
        struct Tri {
            std::uint32_t a, b, c;
            SurfaceKind kind;
        };
        std::vector<Tri> tris;
        // Roofs: one CDT per cell; its triangles must cover the cell exactly, without added vertices.
        for (std::size_t c = 0; c < cells.size(); ++c) {
            std::vector<Vec2> pts;
            std::vector<std::uint32_t> ids;
            std::map<std::uint32_t, std::uint32_t> local;
            std::vector<std::array<std::uint32_t, 2>> cons;
            auto local_of = [&](std::uint32_t p) {
                const auto [it, fresh] = local.emplace(p, std::uint32_t(ids.size()));
                if (fresh) {
                    ids.push_back(p);
                    pts.push_back(P[p]);
                }
                return it->second;
            };
            double cell_area = 0;
            std::size_t n_total = 0;
            for (const auto& r : cell_rings[c]) {
                for (std::size_t i = 0; i < r.size(); ++i) {
                    cons.push_back({local_of(r[i]), local_of(r[(i + 1) % r.size()])});
                    cell_area += 0.5 * (P[r[i]].x * P[r[(i + 1) % r.size()]].y - P[r[(i + 1) % r.size()]].x * P[r[i]].y);
                }
                n_total += r.size();
            }
            const internal::CdtResult cdt = internal::constrained_delaunay(pts, cons);
            double roof_area = 0;
            std::size_t roof_tris = 0;
            std::vector<std::array<std::uint32_t, 3>> roof;
            for (const auto& t : cdt.triangles)
                if (t.nesting % 2 == 1) roof.push_back(t.v);  // odd nesting: inside the outer ring, outside every courtyard
            const std::size_t needles = remove_needles(pts, roof);
            if (needles && stepped) problem("roof cell " + cells[c].id + " is thinner than 1e-6 m near " + where(pts[0]));
            for (const auto& t : roof) {
                tris.push_back({at_height(ids[t[0]], z[c]), at_height(ids[t[1]], z[c]), at_height(ids[t[2]], z[c]),
                                SurfaceKind::roof});
                roof_area += 0.5 * orient(pts[t[0]], pts[t[1]], pts[t[2]]);
                ++roof_tris;
            }
            // A CDT of simple rings without added points has n + 2h − 2 triangles (Euler); pinched cell rings
            // (cells meeting in a point) have fewer, so stepped cells are checked by area instead.
            const std::size_t expected = n_total + 2 * (cell_rings[c].size() - 1) - 2;
            const bool bad_count = !stepped && roof_tris != expected;
            if (cdt.added_vertices || bad_count || std::abs(roof_area - cell_area) > 1e-9 * std::max(1.0, cell_area)) {
                std::ostringstream os;
                os << "roof" << (stepped ? " cell " + cells[c].id : std::string()) << " has " << roof_tris
                   << " triangles (expected " << expected << ") of " << roof_area << " m2 (cell: " << cell_area
                   << " m2), CGAL added " << cdt.added_vertices << " vertices";
                problem(os.str());
            }
        }
        // Walls: a vertical panel over each cell edge whose other side is lower (another cell, or the ground).
        auto column = [&](std::uint32_t p, std::uint32_t bottom, double z_lo, double z_hi) {
            std::vector<std::uint32_t> col{bottom};
            for (const double h : heights_at[p])
                if (h > z_lo && h < z_hi) col.push_back(at_height(p, h));
            col.push_back(at_height(p, z_hi));
            return col;
        };
        // Panel over a → e (the higher side on its left: it faces the lower side), its two vertical sides zipped
        // together from the bottom: every triangle has a side on one vertical and a corner on the other.
        auto panel = [&](const std::vector<std::uint32_t>& A, const std::vector<std::uint32_t>& B) {
            std::size_t i = 0, j = 0;
            while (i + 1 < A.size() || j + 1 < B.size()) {
                if (j + 1 < B.size() && (i + 1 == A.size() || vertices[B[j + 1]].z <= vertices[A[i + 1]].z)) {
                    tris.push_back({A[i], B[j], B[j + 1], SurfaceKind::wall});
                    ++j;
                } else {
                    tris.push_back({A[i], B[j], A[i + 1], SurfaceKind::wall});
                    ++i;
                }
            }
        };
        for (const auto& [key, c] : edge_cell) {
            const auto [a, e] = key;
            const auto other = edge_cell.find({e, a});
            if (other != edge_cell.end()) {
                const double lo = z[other->second];
                if (z[c] > lo) panel(column(a, at_height(a, lo), lo, z[c]), column(e, at_height(e, lo), lo, z[c]));
                continue;
            }
            const auto outline = outline_edges.find(key);
            if (outline == outline_edges.end() || outline->second) {
                problem("a roof cell edge is neither on the outline nor shared with another cell near " + where(P[a]));
                continue;
            }
            outline->second = true;
            const auto ga = std::uint32_t(ground_of[a]), ge = std::uint32_t(ground_of[e]);
            panel(column(a, ga, vertices[ga].z, z[c]), column(e, ge, vertices[ge].z, z[c]));
        }
        for (const auto& [key, used] : outline_edges)
            if (!used) {
                problem("the roof cells leave the outline uncovered near " + where(P[key.first]));
                break;
            }
        if (failed) return false;

        PlacedBuilding pb;
        pb.id = b.id;
        pb.rings = b.rings;
        pb.base_z = zmin;
        pb.height_m = b.height_m;
        pb.roof_z = *std::max_element(z.begin(), z.end());
        if (stepped)
            for (std::size_t c = 0; c < cells.size(); ++c)
                pb.cells.push_back(RoofCell{cells[c].id, cells[c].rings, z[c], cells[c].height_m});
        const std::int32_t owner = std::int32_t(result.buildings.size());
        for (const auto& t : tris) add_tri(t.a, t.b, t.c, t.kind, owner);
        result.buildings.push_back(std::move(pb));
        return true;
    }

    // Step 7: compact (terrain vertices under buildings are no longer referenced).
    void compact() {
        auto& mesh = result.mesh;
        std::vector<std::int64_t> remap(vertices.size(), -1);
        for (auto& tri : mesh.triangles)
            for (auto& v : tri) {
                if (remap[v] < 0) {
                    remap[v] = std::int64_t(mesh.vertices.size());
                    mesh.vertices.push_back(vertices[v]);
                }
                v = std::uint32_t(remap[v]);
            }
    }
};

}  // namespace

double roof_z_at(const PlacedBuilding& b, double x, double y) {
    double z = -1e300;
    for (const auto& c : b.cells)
        if (point_in_polygon(Vec2{x, y}, c.rings)) z = std::max(z, c.roof_z);
    return z > -1e300 ? z : b.roof_z;
}

JoinResult join_buildings(const TerrainMesh& terrain, const geo::ElevationGrid& grid,
                          const std::vector<geo::Footprint>& footprints, const JoinOptions& options,
                          bool fail_on_bad_building) {
    UMBRA_CHECK(terrain.cell_triangles.size() == 2 * std::size_t(grid.cols - 1) * std::size_t(grid.rows - 1),
                "terrain was not faceted from this grid");
    if (!(options.degeneracy_tolerance_m > 0) || !(options.nudge_step_m >= 2 * options.degeneracy_tolerance_m) ||
        !(options.touch_tolerance_m > 2 * options.nudge_step_m) || !(options.min_wall_height_m > 0)) {
        std::ostringstream os;
        os << "join options: need degeneracy_tolerance_m > 0 (" << options.degeneracy_tolerance_m
           << "), nudge_step_m >= 2 x degeneracy_tolerance_m (" << options.nudge_step_m
           << "), touch_tolerance_m > 2 x nudge_step_m (" << options.touch_tolerance_m << ") and min_wall_height_m > 0 ("
           << options.min_wall_height_m << ")";
        throw InputError("JoinOptions", os.str());
    }
    JoinResult result;
    const Vec3 origin = terrain.mesh.origin;
    const Where where{origin};
    auto reject = [&](const std::string& id, const std::string& reason, bool is_input_error) {
        const std::string text = "building " + id + ": " + reason;
        if (fail_on_bad_building && is_input_error) throw InputError(grid.source.empty() ? "buildings" : grid.source, text);
        result.rejected.push_back(RejectedBuilding{id, text});
    };

    std::vector<Candidate> cands = validate_footprints(footprints, origin, where, reject);
    if (options.clip_to_terrain) {
        const double mx = 0.3 * grid.cell_dx, my = 0.3 * grid.cell_dy;
        clip_to_terrain(cands, Vec2{grid.node_x(0) - origin.x + mx, grid.node_y(grid.rows - 1) - origin.y + my},
                        Vec2{grid.node_x(grid.cols - 1) - origin.x - mx, grid.node_y(0) - origin.y - my}, where, reject,
                        result.clipped);
    }
    std::vector<Candidate> blocks = unite_touching(cands, options, where, reject, result.merged_groups, result);
    const GridFrame g{grid.node_x(0) - origin.x, grid.node_y(0) - origin.y, grid.cell_dx, grid.cell_dy, grid.cols, grid.rows};
    const Locator loc{terrain, g};
    std::vector<Candidate> placed;
    std::vector<Placement> placements;
    nudge_and_place(blocks, loc, options, where, reject, result.nudged_vertices, placed, placements, result.flat_roofed);

    result.mesh.origin = origin;
    SceneBuilder scene{terrain, loc, where, result, terrain.mesh.vertices, {}, {}};
    std::vector<std::vector<std::vector<std::uint32_t>>> ground;
    for (std::size_t bi = 0; bi < placed.size(); ++bi)
        ground.push_back(scene.commit_ground(std::int32_t(bi), placed[bi], placements[bi]));
    for (auto& kv : scene.edge_splits) std::sort(kv.second.begin(), kv.second.end());
    result.cut_triangles = scene.cut.size();
    result.mesh.triangles.reserve(terrain.mesh.triangles.size() + 8 * scene.cut.size());
    scene.keep_uncut_terrain(placed);
    scene.retriangulate_cut(placed);
    for (std::size_t bi = 0; bi < placed.size(); ++bi) {
        std::string why;
        if (scene.add_walls_and_roofs(placed[bi], ground[bi], placed[bi].cells, options, why)) continue;
        std::ostringstream os;
        os << "building " << placed[bi].id << ": " << why << "; one flat roof at " << placed[bi].height_m << " m";
        result.flat_roofed.push_back(os.str());
        scene.add_walls_and_roofs(placed[bi], ground[bi], {}, options, why);  // flat: never refuses
    }
    scene.compact();
    return result;
}

}  // namespace umbra::modeling
