// Steps 3 and 4 of join_buildings: footprint vertices moved off the grid's lines, cell diagonals and nodes (so that
// no footprint vertex lies on a mesh edge and no footprint edge passes through a mesh vertex), then each outline
// located on the terrain with every footprint-edge × mesh-edge crossing.
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <sstream>

#include "internal/buildings_internal.hpp"

namespace umbra::modeling::internal {
namespace {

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

}  // namespace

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

}  // namespace umbra::modeling::internal
