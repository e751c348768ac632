// Terrain from iso-altitude contours (see slices_terrain.hpp): automated contour closing (thesis Algorithm 4) along
// the map rectangle or the data's own border, the slice reconstruction between levels, scoring against a grid, and
// the plain CDT TIN baseline. Every step is about n log n in the contour vertices (spatial indexes of
// internal/contour_index.hpp and internal/segment_index.hpp) and runs in a local frame.
#include <algorithm>
#include <ctime>
#include <cmath>
#include <cstdlib>
#include <map>
#include <tuple>
#include <memory>
#include <numeric>
#include <queue>
#include <unordered_map>
#include <unordered_set>

#include "internal/cdt.hpp"
#include "internal/contour_index.hpp"
#include "internal/segment_index.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/geometry2d.hpp"
#include "umbra/base/union_find.hpp"
#include "umbra/modeling/slices_terrain.hpp"

namespace umbra::modeling {

namespace {

using internal::NearestSegment;
using internal::RingLocator;

/// CPU seconds of the calling thread (the steps are serial; on a shared machine wall time says little).
double thread_cpu_s() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double seconds_since(double t0) { return thread_cpu_s() - t0; }

std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) {
    return (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
}

struct PointHash {
    std::size_t operator()(const std::pair<double, double>& p) const {
        return std::hash<double>()(p.first) * 31 + std::hash<double>()(p.second);
    }
};

/// The border lines are closed along: a counter-clockwise polygon (the map rectangle, or the data's own border),
/// with a perimeter coordinate s.
struct Border {
    std::vector<Vec2> ring;
    std::vector<double> cum;  // perimeter coordinate of each vertex; cum[0] = 0
    double P = 0;
    std::unordered_map<std::pair<double, double>, double, PointHash> vertex_s;
    explicit Border(std::vector<Vec2> r) : ring(std::move(r)) {
        cum.resize(ring.size());
        for (std::size_t i = 0; i < ring.size(); ++i) {
            cum[i] = P;
            P += norm(ring[(i + 1) % ring.size()] - ring[i]);
            vertex_s.emplace(std::make_pair(ring[i].x, ring[i].y), cum[i]);
        }
    }
    double perimeter() const { return P; }
    /// Index of the side nearest to p.
    std::size_t side_of(const Vec2& p) const {
        std::size_t best = 0;
        double d = 1e300;
        for (std::size_t i = 0; i < ring.size(); ++i) {
            const double e = point_segment_distance(p, ring[i], ring[(i + 1) % ring.size()]);
            if (e < d) d = e, best = i;
        }
        return best;
    }
    double distance(const Vec2& p) const {
        if (vertex_s.count({p.x, p.y})) return 0;
        return point_segment_distance(p, ring[side_of(p)], ring[(side_of(p) + 1) % ring.size()]);
    }
    /// Counter-clockwise perimeter coordinate of a point on the border (its projection on the nearest side).
    double s(const Vec2& p) const {
        const auto it = vertex_s.find({p.x, p.y});
        if (it != vertex_s.end()) return it->second;
        const std::size_t i = side_of(p);
        const Vec2 a = ring[i], b = ring[(i + 1) % ring.size()];
        const double len = norm(b - a);
        const double t = len > 0 ? std::clamp(dot(p - a, b - a) / len, 0.0, len) : 0.0;
        return std::fmod(cum[i] + t, P);
    }
    /// Unit tangent (counter-clockwise) of the side at perimeter coordinate s.
    Vec2 tangent(double s_at) const {
        std::size_t i = static_cast<std::size_t>(std::upper_bound(cum.begin(), cum.end(), s_at) - cum.begin());
        i = i == 0 ? 0 : i - 1;
        const Vec2 d = ring[(i + 1) % ring.size()] - ring[i];
        const double n = norm(d);
        return n > 0 ? d * (1 / n) : Vec2{1, 0};
    }
    /// Vertices strictly inside the counter-clockwise arc from s0 to s1, in order.
    std::vector<Vec2> corners_between(double s0, double s1) const {
        std::vector<Vec2> out;
        double len = s1 - s0;
        if (len <= 0) len += P;
        const double eps = 1e-12 * std::max(1.0, P);
        // First vertex after s0, then walk around.
        std::size_t i = static_cast<std::size_t>(std::upper_bound(cum.begin(), cum.end(), s0 + eps) - cum.begin());
        for (std::size_t k = 0; k < ring.size(); ++k, ++i) {
            const std::size_t j = i % ring.size();
            double d = cum[j] - s0;
            while (d <= eps) d += P;
            if (d >= len - eps) break;
            out.push_back(ring[j]);
        }
        return out;
    }
};

std::vector<Vec2> rect_ring(const MapRect& r) { return {{r.x0, r.y0}, {r.x1, r.y0}, {r.x1, r.y1}, {r.x0, r.y1}}; }

// ---------------------------------------------------------------------------------------------------------------
// Repairs of lines as tools write them

/// Proper or touching intersection of segments p1p2 and q1q2 (plain double orientations; the repair only needs to
/// find the loops rounding made, the topology of the surface is decided later by CGAL's exact predicates).
bool segments_meet(Vec2 p1, Vec2 p2, Vec2 q1, Vec2 q2, Vec2& x) {
    const double d1 = orient(q1, q2, p1), d2 = orient(q1, q2, p2), d3 = orient(p1, p2, q1), d4 = orient(p1, p2, q2);
    auto on = [](Vec2 a, Vec2 b, Vec2 c) {  // c on segment a-b, given collinear
        return std::min(a.x, b.x) <= c.x && c.x <= std::max(a.x, b.x) && std::min(a.y, b.y) <= c.y &&
               c.y <= std::max(a.y, b.y);
    };
    if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) {
        const double t = d1 / (d1 - d2);
        x = p1 + (p2 - p1) * t;
        return true;
    }
    if (d1 == 0 && on(q1, q2, p1)) return x = p1, true;
    if (d2 == 0 && on(q1, q2, p2)) return x = p2, true;
    if (d3 == 0 && on(p1, p2, q1)) return x = q1, true;
    if (d4 == 0 && on(p1, p2, q2)) return x = q2, true;
    return false;
}

/// Repairs a line that crosses or touches itself: between the two segments that meet, the loop is cut off at the
/// meeting point (for a ring, the side with fewer vertices). A loop of some area (a ring pinched at a saddle, which
/// rounding made touch) becomes a ring of its own in `loops`; a sliver (a rounding bow-tie) goes. Returns true when
/// it changed.
bool repair_line(IsoLine& l, std::vector<IsoLine>* loops = nullptr) {
    bool changed = false;
    for (int round = 0; round < 1000; ++round) {
        auto& p = l.points;
        const std::size_t n = p.size();
        if (n < (l.closed ? 4u : 3u)) break;
        const std::size_t m = l.closed ? n : n - 1;  // segments: k joins p[k] and p[(k + 1) % n]
        std::vector<internal::IndexedSegment> segs(m);
        for (std::size_t k = 0; k < m; ++k) segs[k] = {p[k], p[(k + 1) % n]};
        std::size_t best_i = 0, best_j = 0;
        Vec2 best_x{};
        bool found = false;
        internal::near_segment_pairs(segs, 0.0, [&](std::size_t i, std::size_t j) {
            if (i > j) std::swap(i, j);
            if (j == i + 1 || (l.closed && i == 0 && j == m - 1)) return;  // neighbours share a vertex
            Vec2 x;
            if (!segments_meet(segs[i].a, segs[i].b, segs[j].a, segs[j].b, x)) return;
            if (!found || i < best_i || (i == best_i && j < best_j)) best_i = i, best_j = j, best_x = x, found = true;
        });
        if (!found) break;
        std::vector<Vec2> q;
        if (loops) {
            // The loop cut off: p[i+1 .. j] closed by x, or (the ring's larger side kept) the rest.
            IsoLine loop;
            loop.elevation_m = l.elevation_m;
            loop.closed = true;
            loop.id = l.id + ".loop" + std::to_string(loops->size());
            if (!l.closed || 2 * (best_j - best_i) <= n) {
                loop.points.push_back(best_x);
                loop.points.insert(loop.points.end(), p.begin() + static_cast<long>(best_i + 1),
                                   p.begin() + static_cast<long>(best_j + 1));
            } else {
                loop.points.push_back(best_x);
                loop.points.insert(loop.points.end(), p.begin() + static_cast<long>(best_j + 1), p.end());
                loop.points.insert(loop.points.end(), p.begin(), p.begin() + static_cast<long>(best_i + 1));
            }
            loop.points.erase(std::unique(loop.points.begin(), loop.points.end(),
                                          [](Vec2 a, Vec2 b) { return a.x == b.x && a.y == b.y; }),
                              loop.points.end());
            while (loop.points.size() > 1 && loop.points.front().x == loop.points.back().x &&
                   loop.points.front().y == loop.points.back().y)
                loop.points.pop_back();
            double len = 0;
            for (std::size_t k = 0; k < loop.points.size(); ++k)
                len += norm(loop.points[(k + 1) % loop.points.size()] - loop.points[k]);
            // Area against the perimeter: a sliver's is about zero; 1 % of a square's (len^2 / 16).
            if (loop.points.size() >= 3 && std::abs(umbra::signed_area(loop.points)) > 1e-2 * len * len / 16) {
                repair_line(loop);  // its own loops, if any, go
                if (loop.points.size() >= 3) loops->push_back(std::move(loop));
            } else {
                // A sliver (a spike there and back: the level met exactly along a row of grid nodes) still says
                // where the terrain is at that level: its vertices stay as spot heights.
                for (std::size_t k = 1; k < loop.points.size(); ++k) {
                    IsoLine spot;
                    spot.elevation_m = l.elevation_m;
                    spot.closed = true;
                    spot.id = l.id + ".spot" + std::to_string(loops->size());
                    spot.points = {loop.points[k]};
                    loops->push_back(std::move(spot));
                }
            }
        }
        if (!l.closed || 2 * (best_j - best_i) <= n) {
            // Drop p[i+1 .. j]: ... p[i], x, p[j+1] ...
            q.assign(p.begin(), p.begin() + static_cast<long>(best_i + 1));
            q.push_back(best_x);
            q.insert(q.end(), p.begin() + static_cast<long>(best_j + 1), p.end());
        } else {
            // A ring keeps the loop p[i+1 .. j] closed by x.
            q.push_back(best_x);
            q.insert(q.end(), p.begin() + static_cast<long>(best_i + 1), p.begin() + static_cast<long>(best_j + 1));
        }
        q.erase(std::unique(q.begin(), q.end(), [](Vec2 a, Vec2 b) { return a.x == b.x && a.y == b.y; }), q.end());
        if (l.closed && q.size() > 1 && q.front().x == q.back().x && q.front().y == q.back().y) q.pop_back();
        p = std::move(q);
        changed = true;
    }
    if (l.closed && l.points.size() < 3) l.points.resize(std::min<std::size_t>(l.points.size(), 1));
    return changed;
}

/// Joins open lines of one level that share an end (tracers split lines at tile or segment boundaries); a chain
/// whose ends meet becomes a ring. Ends are matched through a hash grid of cells of 4 tol (each end looks in the
/// 3 x 3 cells around its own), so the cost is linear in the lines.
std::vector<IsoLine> join_lines(std::vector<IsoLine> in, double tol, std::size_t& joined) {
    auto same = [&](const Vec2& a, const Vec2& b) { return std::hypot(a.x - b.x, a.y - b.y) <= tol; };
    const std::size_t n = in.size();
    std::vector<std::int64_t> partner(2 * n, -1);  // end 2i = front of line i, 2i + 1 = back
    auto end_point = [&](std::size_t e) -> const Vec2& {
        return (e % 2) ? in[e / 2].points.back() : in[e / 2].points.front();
    };
    const double cell = 4 * tol;
    struct CellHash {
        std::size_t operator()(const std::pair<std::int64_t, std::int64_t>& c) const {
            return std::hash<std::int64_t>()(c.first * 1000003 + c.second);
        }
    };
    std::unordered_map<std::pair<std::int64_t, std::int64_t>, std::vector<std::size_t>, CellHash> grid;
    auto cell_of = [&](const Vec2& p) {
        return std::make_pair(static_cast<std::int64_t>(std::floor(p.x / cell)),
                              static_cast<std::int64_t>(std::floor(p.y / cell)));
    };
    for (std::size_t i = 0; i < n; ++i)
        if (!in[i].closed && in[i].points.size() >= 2)
            for (std::size_t e : {2 * i, 2 * i + 1}) grid[cell_of(end_point(e))].push_back(e);
    for (std::size_t e = 0; e < 2 * n; ++e) {
        const std::size_t i = e / 2;
        if (in[i].closed || in[i].points.size() < 2 || partner[e] >= 0) continue;
        const auto c = cell_of(end_point(e));
        std::int64_t best = -1;
        for (std::int64_t dy = -1; dy <= 1 && best < 0; ++dy)
            for (std::int64_t dx = -1; dx <= 1 && best < 0; ++dx) {
                const auto it = grid.find({c.first + dx, c.second + dy});
                if (it == grid.end()) continue;
                for (std::size_t f : it->second)
                    if (f / 2 != i && partner[f] < 0 && in[f / 2].elevation_m == in[i].elevation_m &&
                        same(end_point(e), end_point(f)) && (best < 0 || f < static_cast<std::size_t>(best)))
                        best = static_cast<std::int64_t>(f);
            }
        if (best >= 0) partner[e] = best, partner[static_cast<std::size_t>(best)] = static_cast<std::int64_t>(e);
    }
    // Spikes at the joins: the shared end often comes with a shared last segment (both lines run to the border
    // along the same grid edge), a zero-width spike, removed.
    auto despike = [&](std::vector<Vec2>& a) {
        std::vector<Vec2> out;
        for (const auto& p : a) {
            if (!out.empty() && same(out.back(), p)) continue;
            if (out.size() >= 2 && same(out[out.size() - 2], p)) {
                out.pop_back();
                continue;
            }
            out.push_back(p);
        }
        a = std::move(out);
    };
    std::vector<IsoLine> out;
    std::vector<char> used(n, 0);
    auto walk = [&](std::size_t start_line, bool from_front) {
        IsoLine chain = in[start_line];
        if (!from_front) std::reverse(chain.points.begin(), chain.points.end());
        used[start_line] = 1;
        std::size_t exit_end = from_front ? 2 * start_line + 1 : 2 * start_line;
        while (partner[exit_end] >= 0) {
            const auto f = static_cast<std::size_t>(partner[exit_end]);
            const std::size_t j = f / 2;
            if (used[j]) break;  // back at the start: a ring
            used[j] = 1;
            auto pts = in[j].points;
            if (f % 2) std::reverse(pts.begin(), pts.end());
            chain.points.insert(chain.points.end(), pts.begin() + 1, pts.end());
            chain.id += "+" + in[j].id;
            ++joined;
            exit_end = (f % 2) ? 2 * j : 2 * j + 1;
        }
        if (chain.id.find('+') != std::string::npos) despike(chain.points);
        if (chain.points.size() >= 4 && same(chain.points.front(), chain.points.back())) {
            chain.points.pop_back();
            chain.closed = true;
        }
        out.push_back(std::move(chain));
    };
    for (std::size_t i = 0; i < n; ++i) {
        if (used[i]) continue;
        if (in[i].closed || in[i].points.size() < 2) {
            used[i] = 1;
            out.push_back(in[i]);
            continue;
        }
        // Chains start at a free end; a line with both ends joined waits for the cycles below.
        if (partner[2 * i] < 0) walk(i, true);
        else if (partner[2 * i + 1] < 0) walk(i, false);
    }
    for (std::size_t i = 0; i < n; ++i)
        if (!used[i]) walk(i, true);  // cycles
    return out;
}

/// Appends the vertices of `l` to `pts` (their level to `level`) and its edges to `cons` as constraints, with the
/// closing edge of a ring; returns the index of its first vertex.
std::uint32_t append_line(const IsoLine& l, std::vector<Vec2>& pts, std::vector<double>& level,
                          std::vector<std::array<std::uint32_t, 2>>& cons) {
    const auto base = static_cast<std::uint32_t>(pts.size());
    const auto n = static_cast<std::uint32_t>(l.points.size());
    for (const auto& p : l.points) {
        pts.push_back(p);
        level.push_back(l.elevation_m);
    }
    for (std::uint32_t k = 0; k + 1 < n; ++k) cons.push_back({base + k, base + k + 1});
    if (l.closed) cons.push_back({base + n - 1, base});
    return base;
}

// ---------------------------------------------------------------------------------------------------------------
// The data's own border

/// The border of the data when lines end inside the map rectangle: the chi-shape carving of the constrained
/// Delaunay triangulation of the line vertices (see terrain_from_contours in slices_terrain.hpp). Returns the
/// counter-clockwise boundary of the carved region; `on_border` says which line ends it passes through.
std::vector<Vec2> data_border(const std::vector<IsoLine>& lines, std::vector<std::string>& notes) {
    // Unique points (lines of one level may share vertices), line edges as constraints.
    std::vector<Vec2> pts;
    std::vector<char> is_end, in_ring;
    std::unordered_map<std::pair<double, double>, std::uint32_t, PointHash> id_of;
    std::vector<std::array<std::uint32_t, 2>> cons;
    auto id = [&](const Vec2& p) {
        const auto [it, fresh] = id_of.emplace(std::make_pair(p.x, p.y), static_cast<std::uint32_t>(pts.size()));
        if (fresh) pts.push_back(p), is_end.push_back(0), in_ring.push_back(0);
        return it->second;
    };
    for (const auto& l : lines) {
        if (l.points.empty()) continue;
        std::uint32_t prev = id(l.points[0]);
        const std::uint32_t first = prev;
        for (std::size_t k = 1; k < l.points.size(); ++k) {
            const std::uint32_t v = id(l.points[k]);
            if (v != prev) cons.push_back({prev, v});
            prev = v;
        }
        if (l.closed && l.points.size() >= 3 && prev != first) cons.push_back({prev, first});
        if (!l.closed && l.points.size() >= 2) is_end[first] = 1, is_end[prev] = 1;
        if (l.closed)
            for (const auto& p : l.points) in_ring[id(p)] = 1;
    }
    const auto cdt = internal::constrained_delaunay(pts, cons);
    const auto& T = cdt.triangles;
    std::unordered_set<std::uint64_t> constrained;
    for (const auto& c : cons) constrained.insert(edge_key(c[0], c[1]));
    // The spacing of the ends along the border: the median distance from an end to its nearest end (along the
    // triangulation's edges). A border edge longer than 3 such spacings spans a bay of the NoData outside.
    double max_free_edge = 0, max_long_edge = 0;
    {
        // The typical gap between lines: the median length of the triangulation's edges between two lines.
        std::vector<std::int64_t> line_of(pts.size(), -1);
        {
            std::int64_t k = 0;
            for (const auto& l : lines) {
                for (const auto& p : l.points) line_of[id_of.at({p.x, p.y})] = k;
                ++k;
            }
        }
        std::vector<double> len;
        for (const auto& t : T)
            for (int k = 0; k < 3; ++k) {
                const std::uint32_t a = t.v[k], b = t.v[(k + 1) % 3];
                if (a < b && line_of[a] != line_of[b]) len.push_back(norm(pts[a] - pts[b]));
            }
        if (!len.empty()) {
            std::nth_element(len.begin(), len.begin() + static_cast<long>(len.size() / 2), len.end());
            max_long_edge = 4 * len[len.size() / 2];
        }
        std::vector<double> nearest(pts.size(), 1e300);
        for (const auto& t : T)
            for (int k = 0; k < 3; ++k) {
                const std::uint32_t a = t.v[k], b = t.v[(k + 1) % 3];
                if (!is_end[a] || !is_end[b]) continue;
                const double d = norm(pts[a] - pts[b]);
                nearest[a] = std::min(nearest[a], d), nearest[b] = std::min(nearest[b], d);
            }
        std::vector<double> d;
        for (std::size_t v = 0; v < pts.size(); ++v)
            if (is_end[v] && nearest[v] < 1e300) d.push_back(nearest[v]);
        if (!d.empty()) {
            std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
            max_free_edge = 3 * d[d.size() / 2];
        }
    }
    // Triangles by edge.
    std::unordered_map<std::uint64_t, std::array<std::int64_t, 2>> tris_of;
    for (std::uint32_t t = 0; t < T.size(); ++t)
        for (int k = 0; k < 3; ++k) {
            auto [it, fresh] = tris_of.emplace(edge_key(T[t].v[k], T[t].v[(k + 1) % 3]), std::array<std::int64_t, 2>{t, -1});
            if (!fresh) it->second[1] = t;
        }
    std::vector<char> alive(T.size(), 1);
    std::vector<std::uint32_t> boundary_count(pts.size(), 0);
    struct Item {
        double length;
        std::uint32_t a, b, t;
        bool operator<(const Item& o) const {
            return length != o.length ? length < o.length : std::tie(a, b, t) < std::tie(o.a, o.b, o.t);
        }
    };
    std::priority_queue<Item> queue;  // longest boundary edge first
    auto push = [&](std::uint32_t a, std::uint32_t b, std::uint32_t t) { queue.push({norm(pts[a] - pts[b]), a, b, t}); };
    for (const auto& [key, ts] : tris_of)
        if (ts[1] < 0) {
            const auto a = static_cast<std::uint32_t>(key >> 32), b = static_cast<std::uint32_t>(key & 0xffffffffu);
            ++boundary_count[a], ++boundary_count[b];
            push(a, b, static_cast<std::uint32_t>(ts[0]));
        }
    std::size_t carved = 0;
    while (!queue.empty()) {
        const Item it = queue.top();
        queue.pop();
        if (!alive[it.t]) continue;
        if (constrained.count(edge_key(it.a, it.b))) continue;  // a line edge stays inside
        std::uint32_t c = 0;
        for (auto v : T[it.t].v)
            if (v != it.a && v != it.b) c = v;
        if (boundary_count[c] > 0) continue;  // carving would pinch the region at c
        if (in_ring[c]) continue;              // a closed ring lies wholly inside the data
        // Only line ends lie on the border of the data (a tracer ends a line where the data ends): a triangle whose
        // third vertex is inside a line stays. Towards an end, the triangle goes when its outer edge is longer
        // than 3 end spacings (a bay) or c lies in the edge's diametral circle (c is further along the border than
        // the chord a-b).
        // Only across a bay (an edge longer than 4 typical gaps between lines) may a line edge become border:
        // elsewhere the border runs between lines, not along them.
        if (it.length <= max_long_edge &&
            (constrained.count(edge_key(it.a, c)) || constrained.count(edge_key(c, it.b))))
            continue;
        if (it.length <= max_long_edge) {
            if (!is_end[c]) continue;
            if (it.length <= max_free_edge && dot(pts[it.a] - pts[c], pts[it.b] - pts[c]) >= 0) continue;
        }
        alive[it.t] = 0;
        ++carved;
        --boundary_count[it.a], --boundary_count[it.b];
        for (auto [u, w] : {std::pair{it.a, c}, std::pair{c, it.b}}) {
            ++boundary_count[u], ++boundary_count[w];
            const auto& ts = tris_of.at(edge_key(u, w));
            const std::int64_t other = ts[0] == static_cast<std::int64_t>(it.t) ? ts[1] : ts[0];
            if (other >= 0 && alive[static_cast<std::size_t>(other)]) push(u, w, static_cast<std::uint32_t>(other));
        }
    }
    // The boundary of the alive triangles, directed with the region on its left (triangles are counter-clockwise).
    std::unordered_map<std::uint32_t, std::uint32_t> next;
    for (std::uint32_t t = 0; t < T.size(); ++t) {
        if (!alive[t]) continue;
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t a = T[t].v[k], b = T[t].v[(k + 1) % 3];
            const auto& ts = tris_of.at(edge_key(a, b));
            const std::int64_t other = ts[0] == static_cast<std::int64_t>(t) ? ts[1] : ts[0];
            if (other < 0 || !alive[static_cast<std::size_t>(other)]) next[a] = b;
        }
    }
    std::vector<Vec2> ring;
    if (next.empty()) return ring;
    std::uint32_t start = next.begin()->first;
    for (const auto& [a, b] : next) start = std::min(start, a);  // deterministic start
    std::uint32_t v = start;
    for (std::size_t guard = 0; guard <= next.size(); ++guard) {
        ring.push_back(pts[v]);
        const auto it = next.find(v);
        if (it == next.end()) break;
        v = it->second;
        if (v == start) break;
    }
    if (ring.size() != next.size())
        notes.push_back("data border: the carved region's boundary is not one loop (" + std::to_string(ring.size()) +
                        " of " + std::to_string(next.size()) + " boundary vertices followed)");
    notes.push_back("data border: " + std::to_string(ring.size()) + " vertices, " + std::to_string(carved) +
                    " triangle(s) carved from the convex hull of the lines (border edges kept up to " +
                    std::to_string(max_free_edge) + " m)");
    return ring;
}

/// The lines whose ends are not on the border (an inner NoData hole, or where the carving stopped short): each such
/// end is joined by a straight segment to one of the 8 nearest ends of its level (the contour crossed the hole),
/// greedily shortest first over all levels, when the segment crosses no line, the border, or a join taken before;
/// an end left over stays (the closing takes its nearest border point; the tiling's face there is bounded by more
/// than two levels, see tile_bands). Returns the number of dangling ends.
std::size_t join_dangling(std::vector<IsoLine>& lines, const Border& border, double tol,
                          std::vector<std::string>& notes) {
    struct End {
        std::size_t line;
        bool back;
    };
    std::map<double, std::vector<End>> by_level;
    std::size_t count = 0;
    for (std::size_t i = 0; i < lines.size(); ++i) {
        const auto& l = lines[i];
        if (l.closed || l.points.size() < 2) continue;
        for (bool back : {false, true})
            if (border.distance(back ? l.points.back() : l.points.front()) > tol) by_level[l.elevation_m].push_back({i, back}), ++count;
    }
    if (!count) return 0;
    std::size_t joined = 0;
    // Union of lines as they are chained: a chain is followed end to end when the pairs are applied.
    std::vector<std::int64_t> partner_of(2 * lines.size(), -1);
    auto end_of = [&](const End& e) -> const Vec2& {
        return e.back ? lines[e.line].points.back() : lines[e.line].points.front();
    };
    // Candidate joins: each end with the k nearest ends of its level (no distance limit: a hole of the data is as
    // wide as it is, and a straight segment that crosses no line lies in one face of the map anyway).
    struct Candidate {
        double d;
        double level;
        std::size_t a, b;  // indices into by_level[level]
    };
    std::vector<Candidate> candidates;
    constexpr std::size_t k_nearest = 8;
    for (auto& [h, ends] : by_level) {
        std::vector<std::pair<double, std::size_t>> near;
        for (std::size_t a = 0; a < ends.size(); ++a) {
            near.clear();
            for (std::size_t b = 0; b < ends.size(); ++b)
                if (b != a) near.push_back({norm(end_of(ends[a]) - end_of(ends[b])), b});
            const std::size_t k = std::min(k_nearest, near.size());
            std::partial_sort(near.begin(), near.begin() + static_cast<long>(k), near.end());
            for (std::size_t q = 0; q < k; ++q)
                candidates.push_back({near[q].first, h, std::min(a, near[q].second), std::max(a, near[q].second)});
        }
    }
    std::sort(candidates.begin(), candidates.end(), [](const Candidate& x, const Candidate& y) {
        return std::tie(x.d, x.level, x.a, x.b) < std::tie(y.d, y.level, y.a, y.b);
    });
    candidates.erase(std::unique(candidates.begin(), candidates.end(),
                                 [](const Candidate& x, const Candidate& y) {
                                     return x.level == y.level && x.a == y.a && x.b == y.b;
                                 }),
                     candidates.end());
    // A candidate crossing a line or the border goes.
    std::vector<internal::IndexedSegment> segs;
    for (const auto& l : lines)
        for (std::size_t k = 0; k + 1 < l.points.size() + (l.closed ? 1 : 0); ++k)
            segs.push_back({l.points[k], l.points[(k + 1) % l.points.size()]});
    for (std::size_t k = 0; k < border.ring.size(); ++k)
        segs.push_back({border.ring[k], border.ring[(k + 1) % border.ring.size()]});
    const std::size_t first_candidate = segs.size();
    auto proper_cross = [](const internal::IndexedSegment& p, const internal::IndexedSegment& q) {
        const double d1 = orient(q.a, q.b, p.a), d2 = orient(q.a, q.b, p.b), d3 = orient(p.a, p.b, q.a),
                     d4 = orient(p.a, p.b, q.b);
        return ((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0));
    };
    for (const auto& c : candidates) {
        const auto& ends = by_level.at(c.level);
        segs.push_back({end_of(ends[c.a]), end_of(ends[c.b])});
    }
    std::vector<char> crosses(candidates.size(), 0);
    internal::near_segment_pairs(segs, 0.0, [&](std::size_t i, std::size_t j) {
        if (i > j) std::swap(i, j);
        if (j < first_candidate || i >= first_candidate) return;  // a candidate against a line segment only
        if (proper_cross(segs[j], segs[i])) crosses[j - first_candidate] = 1;
    });
    // Greedily, shortest first over all levels: a join is taken when both its ends are free and it crosses no
    // join taken before (so that the joins, of any levels, never cross: lines of different levels stay apart).
    // Taken joins are listed in a hash grid of cells of the median candidate length (by bounding box).
    double cell = 1;
    {
        std::vector<double> d;
        for (const auto& c : candidates) d.push_back(c.d);
        if (!d.empty()) {
            std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
            cell = std::max(d[d.size() / 2], 1e-6);
        }
    }
    struct CellHash {
        std::size_t operator()(const std::pair<std::int64_t, std::int64_t>& c) const {
            return std::hash<std::int64_t>()(c.first * 1000003 + c.second);
        }
    };
    std::unordered_map<std::pair<std::int64_t, std::int64_t>, std::vector<std::size_t>, CellHash> taken_grid;
    std::vector<std::size_t> taken_segs;  // indices into segs
    std::vector<std::size_t> stamp;       // per taken join: the last candidate that tested it
    std::map<double, std::vector<char>> taken;
    for (const auto& [h, ends] : by_level) taken[h].assign(ends.size(), 0);
    for (std::size_t k = 0; k < candidates.size(); ++k) {
        if (crosses[k]) continue;
        const auto& c = candidates[k];
        auto& tk = taken.at(c.level);
        if (tk[c.a] || tk[c.b]) continue;
        const auto& s = segs[first_candidate + k];
        const std::int64_t cx0 = static_cast<std::int64_t>(std::floor(std::min(s.a.x, s.b.x) / cell)),
                           cx1 = static_cast<std::int64_t>(std::floor(std::max(s.a.x, s.b.x) / cell)),
                           cy0 = static_cast<std::int64_t>(std::floor(std::min(s.a.y, s.b.y) / cell)),
                           cy1 = static_cast<std::int64_t>(std::floor(std::max(s.a.y, s.b.y) / cell));
        bool blocked = false;
        for (std::int64_t y = cy0; y <= cy1 && !blocked; ++y)
            for (std::int64_t x = cx0; x <= cx1 && !blocked; ++x) {
                const auto it = taken_grid.find({x, y});
                if (it == taken_grid.end()) continue;
                for (std::size_t t : it->second) {
                    if (stamp[t] == k + 1) continue;
                    stamp[t] = k + 1;
                    if (proper_cross(s, segs[taken_segs[t]])) {
                        blocked = true;
                        break;
                    }
                }
            }
        if (blocked) continue;
        tk[c.a] = tk[c.b] = 1;
        const auto& ends = by_level.at(c.level);
        const std::size_t ea = 2 * ends[c.a].line + ends[c.a].back, eb = 2 * ends[c.b].line + ends[c.b].back;
        partner_of[ea] = static_cast<std::int64_t>(eb);
        partner_of[eb] = static_cast<std::int64_t>(ea);
        ++joined;
        taken_segs.push_back(first_candidate + k);
        stamp.push_back(0);
        for (std::int64_t y = cy0; y <= cy1; ++y)
            for (std::int64_t x = cx0; x <= cx1; ++x) taken_grid[{x, y}].push_back(taken_segs.size() - 1);
    }
    // An end left over keeps its line as it is: the closing takes the end's nearest border point (dropping the
    // line loses more: on the Luxembourg 5 m map 2.70 m RMS against 1.77 m), the tiling leaves it free in its face.
    // Apply: follow chains of partnered ends (as join_lines does).
    std::vector<IsoLine> out;
    std::vector<char> used(lines.size(), 0);
    auto walk = [&](std::size_t i, bool from_front) {
        IsoLine chain = lines[i];
        if (!from_front) std::reverse(chain.points.begin(), chain.points.end());
        used[i] = 1;
        std::size_t exit_end = from_front ? 2 * i + 1 : 2 * i;
        bool ring = false;
        while (partner_of[exit_end] >= 0) {
            const auto f = static_cast<std::size_t>(partner_of[exit_end]);
            const std::size_t j = f / 2;
            if (used[j]) {
                ring = true;
                break;
            }
            used[j] = 1;
            auto pts = lines[j].points;
            if (f % 2) std::reverse(pts.begin(), pts.end());
            chain.points.insert(chain.points.end(), pts.begin(), pts.end());
            chain.id += "+" + lines[j].id;
            exit_end = (f % 2) ? 2 * j : 2 * j + 1;
        }
        if (ring && chain.points.size() >= 3) chain.closed = true;
        out.push_back(std::move(chain));
    };
    for (std::size_t i = 0; i < lines.size(); ++i) {
        if (used[i]) continue;
        if (lines[i].closed || lines[i].points.size() < 2) {
            used[i] = 1;
            out.push_back(lines[i]);
            continue;
        }
        if (partner_of[2 * i] < 0) walk(i, true);
        else if (partner_of[2 * i + 1] < 0) walk(i, false);
    }
    for (std::size_t i = 0; i < lines.size(); ++i)
        if (!used[i]) walk(i, true);
    lines = std::move(out);
    notes.push_back(std::to_string(count) + " line end(s) off the border (an inner NoData hole): " +
                    std::to_string(joined) + " pair(s) joined across it, the others closed at their nearest border point");
    return count;
}

// ---------------------------------------------------------------------------------------------------------------
// The surface

/// The terrain between consecutive levels (thesis §4.2.2.1 surface): the slab between levels h and h'
/// is tiled over its band, region(h) \ region(h'), by the lifted 2-D constrained Delaunay triangulation of the
/// band (the projection tiling for nested slices; with every level's lines and the border as constraints,
/// all bands come out of one triangulation, each band face bounded by its own lines only). Terrain does not use
/// the 3-D Boissonnat-Geiger tiling: its tetrahedra, projected, are not a height field (on the volcano 256
/// of 5307 grid nodes lie under two sheets, up to 17 m apart) and they link each contour to the nearest points of
/// the next level rather than to its visible neighbours. The tiling alone is the plain contour TIN's; the slices
/// add what the TIN cannot know:
///  - Flat triangles (all three vertices on one line level) get a Steiner point on the band's skeleton (the
///    triangle's circumcentre, a vertex of the Voronoi diagram of the contour points, when it lies in the
///    triangle, else its centroid), at the height interpolated from its distances to the band's two levels
///    (Thibault & Gold 2000, "Terrain reconstruction from contours by skeleton construction", GeoInformatica 4(4)).
///    Whether the flat patch is a spur going up or a valley going down is not a guess: the closed regions of
///    Algorithm 4 say on which side of its level the patch lies.
///  - A band face bounded by one level only (a summit above the last ring, a depression, the map below the
///    lowest level) is a cap: heights continue the slope of the neighbouring levels (rise = interval × distance
///    to the ring / local spacing of the ring from the next level out), bounded by half an interval, since a
///    further contour would otherwise have been drawn. The face's levels are those of the line edges on its
///    boundary (never a guess from a sample point), so a cap is within half an interval of its own ring's level.
///    The skeleton crosses the flat triangle's chords (its edges that are not line edges): they are split at their
///    midpoints, heights alike, and the triangle beside each chord is split with it, so that no flat edge is left
///    for the lift to stop at (on the volcano, the 194 m node beside the 195 m spot height sat on a 190 m chord).
///  - Spot heights (a ring traced around one grid node comes as a single point) are vertices: summits, pits.
///  - The border's vertices and the line ends on it close the triangulation, so the surface covers the whole
///    border polygon (vertices off the lines take the height of their band like Steiner points).
/// One planar triangulation lifted: a height field and a 2-manifold with the border as its boundary.
struct BandTiling {
    std::vector<Vec3> vertices;
    std::vector<std::array<std::uint32_t, 3>> triangles;
    std::size_t steiner = 0, faces = 0, cap_faces = 0, flat_left = 0, spot_heights = 0, crossings = 0;
    std::vector<std::string> notes;
};

BandTiling tile_bands(const std::vector<IsoLine>& lines, const Border& border, bool data_border,
                      const ContourStack& stack, double interval) {
    BandTiling out;
    std::vector<Vec2> pts;
    std::vector<double> level;  // NaN: not on a line (border vertex, Steiner point)
    std::vector<char> is_spot;  // per point (resized below): a one-point line
    std::vector<std::array<std::uint32_t, 2>> cons;
    struct BorderPoint {
        double s;
        std::uint32_t id;
    };
    std::vector<BorderPoint> on_border;
    std::unordered_map<std::pair<double, double>, std::uint32_t, PointHash> vertex_id;  // first of each point
    for (const auto& l : lines) {
        if (l.points.size() == 1) {
            // A ring traced around a single node comes as one point: a spot height (a summit or the bottom of a
            // pit at that level), kept as a vertex.
            if (!vertex_id.emplace(std::make_pair(l.points[0].x, l.points[0].y), static_cast<std::uint32_t>(pts.size()))
                     .second)
                continue;  // on a line already
            is_spot.resize(pts.size() + 1, 0);
            is_spot.back() = 1;
            pts.push_back(l.points[0]);
            level.push_back(l.elevation_m);
            ++out.spot_heights;
            continue;
        }
        if (l.points.size() < 2 || (l.closed && l.points.size() < 3)) continue;
        // One vertex per point: lines of two levels that touch (coordinate rounding, a steep edge of the data)
        // share it, so that both lines' edges are constraints of the same triangulation vertex (CGAL would merge
        // the copies and the second line's edges would no longer separate its faces).
        std::vector<std::uint32_t> ids;
        for (const auto& p : l.points) {
            const auto [it, fresh] = vertex_id.emplace(std::make_pair(p.x, p.y), static_cast<std::uint32_t>(pts.size()));
            if (fresh) {
                pts.push_back(p);
                level.push_back(l.elevation_m);
                is_spot.resize(pts.size(), 0);
            }
            ids.push_back(it->second);
        }
        for (std::size_t k = 0; k + 1 < ids.size(); ++k)
            if (ids[k] != ids[k + 1]) cons.push_back({ids[k], ids[k + 1]});
        if (l.closed && ids.back() != ids.front()) cons.push_back({ids.back(), ids.front()});
        // Ends on the border close the triangulation with it; an end off it (left by join_dangling) is a free end
        // inside its face.
        if (!l.closed)
            for (std::uint32_t v : {ids.front(), ids.back()})
                if (border.distance(pts[v]) <= 1e-9 * border.perimeter()) on_border.push_back({border.s(pts[v]), v});
    }
    // The border: its vertices (a line end where one is there, else a new point) and the line ends on it, joined
    // in perimeter order as constraints. No samples of the border between the line ends: lifted like Steiner
    // points they fit worse than the triangles from the line ends, since the border runs along shelves that a
    // distance ratio lifts (on the volcano, samples 1 to 3 mean contour edge lengths apart give 0.76-0.78 m RMS
    // against 0.73 m).
    for (std::size_t k = 0; k < border.ring.size(); ++k) {
        const Vec2& c = border.ring[k];
        const auto it = vertex_id.find({c.x, c.y});
        if (it != vertex_id.end()) {  // a line vertex (an end, or where the carving met a line)
            on_border.push_back({border.cum[k], it->second});
            continue;
        }
        on_border.push_back({border.cum[k], static_cast<std::uint32_t>(pts.size())});
        pts.push_back(c);
        level.push_back(std::nan(""));
    }
    std::sort(on_border.begin(), on_border.end(),
              [](const auto& x, const auto& y) { return x.s != y.s ? x.s < y.s : x.id < y.id; });
    for (std::size_t i = 0; i < on_border.size(); ++i) {
        const auto next = on_border[(i + 1) % on_border.size()].id;
        if (on_border[i].id != next) cons.push_back({on_border[i].id, next});
    }
    is_spot.resize(pts.size(), 0);
    std::unordered_set<std::uint64_t> constrained;
    for (const auto& c : cons) constrained.insert(edge_key(c[0], c[1]));
    // Band of a point: the highest level whose region (the closed "above h" rings of Algorithm 4) holds it.
    std::vector<double> slice_z;
    std::vector<RingLocator> regions;
    for (const auto& s : stack.slices) {
        slice_z.push_back(s.z);
        Rings rs;
        for (const auto& c : s.contours) rs.push_back(c.points);
        regions.emplace_back(rs);
    }
    auto band_of = [&](const Vec2& p) {
        double h = stack.slices.front().z;  // the base slice: below the lowest level
        for (std::size_t k = 1; k < stack.slices.size(); ++k)
            if (regions[k].inside(p)) h = stack.slices[k].z;
        return h;
    };
    auto next_level = [&](double h) {
        const auto it = std::upper_bound(slice_z.begin(), slice_z.end(), h);
        return it != slice_z.end() ? *it : h + interval;
    };
    auto prev_level = [&](double h) {
        const auto it = std::lower_bound(slice_z.begin(), slice_z.end(), h);
        return it != slice_z.begin() ? *std::prev(it) : h - interval;
    };
    std::vector<std::uint32_t> steiner_face;  // per Steiner point: the face it was put in (index into faces)
    struct Face {
        double lo = 0, hi = 0;
        bool has_lo = false, has_hi = false;
        std::vector<std::array<std::uint32_t, 2>> lo_edges, hi_edges;
        std::unique_ptr<NearestSegment> lo_index, hi_index;
        /// Levels strictly between lo and hi on the face's boundary (a face that more than two levels bound: lines
        /// that end inside the data, at a NoData hole no pairing closed), with their edges.
        std::map<double, std::vector<std::array<std::uint32_t, 2>>> mid_edges;
        std::map<double, std::unique_ptr<NearestSegment>> mid_index;
    };
    std::vector<Face> faces;
    std::vector<std::uint32_t> face_of_tri;
    const internal::CdtResult cdt = internal::constrained_delaunay(pts, cons);
    // The triangulation covers the convex hull: a data border need not be convex, the triangles outside it go.
    std::vector<internal::CdtTriangle> T;
    {
        const RingLocator inside_border(Rings{border.ring});
        for (const auto& t : cdt.triangles) {
            const Vec2 &a = pts[t.v[0]], &b = pts[t.v[1]], &c = pts[t.v[2]];
            if (!data_border || inside_border.inside({(a.x + b.x + c.x) / 3, (a.y + b.y + c.y) / 3}))
                T.push_back(t);
        }
    }
    {
        UnionFind parts(T.size());  // triangles joined across unconstrained edges
        std::unordered_map<std::uint64_t, std::uint32_t> edge_tri;
        edge_tri.reserve(3 * T.size());
        for (std::uint32_t t = 0; t < T.size(); ++t)
            for (int k = 0; k < 3; ++k) {
                const auto e = edge_key(T[t].v[k], T[t].v[(k + 1) % 3]);
                if (constrained.count(e)) continue;
                const auto it = edge_tri.find(e);
                if (it == edge_tri.end()) edge_tri.emplace(e, t);
                else parts.unite(t, it->second);
            }
        std::unordered_map<std::size_t, std::uint32_t> root_face;  // faces numbered by their first triangle
        face_of_tri.assign(T.size(), 0);
        std::vector<double> best_area;
        std::vector<Vec2> sample;
        for (std::uint32_t t = 0; t < T.size(); ++t) {
            const auto r = parts.find(t);
            auto it = root_face.find(r);
            if (it == root_face.end()) {
                it = root_face.emplace(r, static_cast<std::uint32_t>(faces.size())).first;
                faces.emplace_back();
                best_area.push_back(-1);
                sample.emplace_back();
            }
            const std::uint32_t f = it->second;
            face_of_tri[t] = f;
            const Vec2 &a = pts[T[t].v[0]], &b = pts[T[t].v[1]], &c = pts[T[t].v[2]];
            const double area = std::abs(orient(a, b, c));
            if (area > best_area[f]) {
                best_area[f] = area;
                sample[f] = {(a.x + b.x + c.x) / 3, (a.y + b.y + c.y) / 3};
            }
        }
        // Boundary edges of each face by level (a spot height in a face counts as an edge of no length of its
        // level: the summit above the last ring is then a band between the ring and the spot).
        std::vector<std::vector<std::pair<double, std::array<std::uint32_t, 2>>>> face_edges(faces.size());
        std::unordered_set<std::uint32_t> spot_seen;
        for (std::uint32_t t = 0; t < T.size(); ++t) {
            auto& E = face_edges[face_of_tri[t]];
            for (auto v : T[t].v)
                if (is_spot[v] && spot_seen.insert(v).second) E.push_back({level[v], {v, v}});
            for (int k = 0; k < 3; ++k) {
                const std::uint32_t a = T[t].v[k], b = T[t].v[(k + 1) % 3];
                if (!constrained.count(edge_key(a, b)) || std::isnan(level[a]) || level[a] != level[b]) continue;
                E.push_back({level[a], {a, b}});
            }
        }
        // The face's levels from its own boundary: two levels, a band (crossing lines may give more: the lowest
        // and the highest); one level, a cap whose side (a summit above it, or a depression or the map's lowest
        // part below it) the closed regions say; none (bounded by the border only), the band of its sample.
        for (std::size_t f = 0; f < faces.size(); ++f) {
            auto& F = faces[f];
            double lo = 1e300, hi = -1e300;
            for (const auto& [h, e] : face_edges[f]) lo = std::min(lo, h), hi = std::max(hi, h);
            if (face_edges[f].empty()) {
                F.lo = band_of(sample[f]);
                F.hi = next_level(F.lo);
            } else if (lo < hi) {
                F.lo = lo, F.hi = hi;
            } else if (band_of(sample[f]) >= lo) {
                F.lo = lo, F.hi = next_level(lo);
            } else {
                F.hi = lo, F.lo = prev_level(lo);
            }
            for (const auto& [h, e] : face_edges[f]) {
                if (h == F.lo) F.lo_edges.push_back(e), F.has_lo = true;
                else if (h == F.hi) F.hi_edges.push_back(e), F.has_hi = true;
                else if (h > F.lo && h < F.hi) F.mid_edges[h].push_back(e);
            }
        }
    }
    // Lines of different levels never cross in a contour map; crossing ones make CGAL add vertices, and the
    // triangles at them are left out (holes in the surface): said, not hidden.
    out.crossings = cdt.added_vertices;
    if (cdt.added_vertices)
        out.notes.push_back("surface: " + std::to_string(cdt.added_vertices) +
                            " crossing(s) of lines or of a line and the border; the triangles there are missing");
    if (cdt.merged_points)
        out.notes.push_back("surface: " + std::to_string(cdt.merged_points) + " duplicate point(s) merged");
    // Steiner points in the flat triangles.
    const std::size_t first_steiner = pts.size();
    std::vector<std::int64_t> steiner_of_tri(T.size(), -1);
    for (std::uint32_t t = 0; t < T.size(); ++t) {
        const auto& v = T[t].v;
        if (std::isnan(level[v[0]]) || level[v[0]] != level[v[1]] || level[v[1]] != level[v[2]]) continue;
        const Vec2 &a = pts[v[0]], &b = pts[v[1]], &c = pts[v[2]];
        const double d = 2 * orient(a, b, c);
        if (std::abs(d) < 1e-12) continue;
        Vec2 p{(a.x + b.x + c.x) / 3, (a.y + b.y + c.y) / 3};
        const double a2 = a.x * a.x + a.y * a.y, b2 = b.x * b.x + b.y * b.y, c2 = c.x * c.x + c.y * c.y;
        const Vec2 cc{(a2 * (b.y - c.y) + b2 * (c.y - a.y) + c2 * (a.y - b.y)) / d,
                      (a2 * (c.x - b.x) + b2 * (a.x - c.x) + c2 * (b.x - a.x)) / d};
        // Inside the triangle by a margin (a circumcentre on an edge would make slivers).
        const double m = 0.05 * std::abs(d) / 2;
        if (orient(a, b, cc) * (d > 0 ? 1 : -1) > m && orient(b, c, cc) * (d > 0 ? 1 : -1) > m &&
            orient(c, a, cc) * (d > 0 ? 1 : -1) > m)
            p = cc;
        steiner_of_tri[t] = static_cast<std::int64_t>(pts.size());
        pts.push_back(p);
        level.push_back(std::nan(""));
        steiner_face.push_back(face_of_tri[t]);
        ++out.steiner;
    }
    // The skeleton crosses the chords of the flat triangles (edges between two vertices of one level that are not
    // line edges): each such chord is split at its midpoint, so that the lift reaches the triangle beside it.
    std::unordered_map<std::uint64_t, std::uint32_t> chord_mid;
    for (std::uint32_t t = 0; t < T.size(); ++t) {
        if (steiner_of_tri[t] < 0) continue;
        const auto& v = T[t].v;
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t a = v[k], b = v[(k + 1) % 3];
            if (std::isnan(level[a]) || level[a] != level[b] || constrained.count(edge_key(a, b)) ||
                chord_mid.count(edge_key(a, b)))
                continue;
            chord_mid.emplace(edge_key(a, b), static_cast<std::uint32_t>(pts.size()));
            pts.push_back({(pts[a].x + pts[b].x) / 2, (pts[a].y + pts[b].y) / 2});
            level.push_back(std::nan(""));
            steiner_face.push_back(face_of_tri[t]);
            ++out.steiner;
        }
    }
    // Heights of the points off the lines, from the face they lie in (of the first triangulation: Steiner points
    // are free points inside a face, so faces do not change).
    std::vector<std::int64_t> vertex_face(pts.size(), -1);
    for (std::uint32_t t = 0; t < T.size(); ++t)
        for (auto v : T[t].v)
            if (std::isnan(level[v])) vertex_face[v] = face_of_tri[t];
    for (std::size_t i = first_steiner; i < pts.size(); ++i) vertex_face[i] = steiner_face[i - first_steiner];
    // Distance to a face's edges of one level, from an index built the first time the face asks.
    auto edge_distance = [&](Face& F, bool lo, const Vec2& p) {
        auto& index = lo ? F.lo_index : F.hi_index;
        if (!index) {
            std::vector<NearestSegment::Segment> segs;
            for (const auto& e : lo ? F.lo_edges : F.hi_edges) segs.push_back({pts[e[0]], pts[e[1]]});
            index = std::make_unique<NearestSegment>(std::move(segs));
        }
        return index->distance(p);
    };
    // Local spacing of a cap's ring from the next level out: the mean distance of the ring's vertices to the
    // nearest vertex of that level (the slope the cap continues).
    std::map<double, std::unique_ptr<NearestSegment>> vertices_at;
    {
        std::map<double, std::vector<NearestSegment::Segment>> at_level;
        for (std::uint32_t i = 0; i < first_steiner; ++i)
            if (!std::isnan(level[i])) at_level[level[i]].push_back({pts[i], pts[i]});
        for (auto& [h, v] : at_level) vertices_at[h] = std::make_unique<NearestSegment>(std::move(v));
    }
    auto ring_spacing = [&](const std::vector<std::array<std::uint32_t, 2>>& ring, double other) {
        double sum = 0;
        std::size_t n = 0;
        const auto it = vertices_at.find(other);
        if (it == vertices_at.end()) return 0.0;
        for (const auto& e : ring) {
            const double d = it->second->distance(pts[e[0]]);
            if (d < 1e300) {
                sum += d;
                ++n;
            }
        }
        return n ? sum / n : 0.0;
    };
    std::vector<double> spacing(faces.size(), -1);
    std::vector<double> z(pts.size(), 0);
    for (std::size_t i = 0; i < pts.size(); ++i) {
        if (!std::isnan(level[i])) {
            z[i] = level[i];
            continue;
        }
        if (vertex_face[i] < 0) {  // not in any triangle (a duplicate point): any height, unused
            z[i] = stack.slices.front().z;
            continue;
        }
        const auto f = static_cast<std::size_t>(vertex_face[i]);
        Face& F = faces[f];
        const double dz = F.hi - F.lo;
        if (F.has_lo && F.has_hi && !F.mid_edges.empty()) {
            // More than two levels bound the face (it leaks across a line that ends inside it): the point lies
            // between its nearest level a and the nearer of a's neighbouring levels in the face, b, and takes the
            // height interpolated from its distances to both (with two levels: the band's rule below).
            std::vector<std::pair<double, double>> d;  // (level, distance), by level
            d.push_back({F.lo, edge_distance(F, true, pts[i])});
            for (auto& [h, edges] : F.mid_edges) {
                auto& index = F.mid_index[h];
                if (!index) {
                    std::vector<NearestSegment::Segment> segs;
                    for (const auto& e : edges) segs.push_back({pts[e[0]], pts[e[1]]});
                    index = std::make_unique<NearestSegment>(std::move(segs));
                }
                d.push_back({h, index->distance(pts[i])});
            }
            d.push_back({F.hi, edge_distance(F, false, pts[i])});
            std::size_t a = 0;
            for (std::size_t k = 1; k < d.size(); ++k)
                if (d[k].second < d[a].second) a = k;
            const std::size_t b = a == 0 ? 1 : a + 1 == d.size() ? a - 1
                                  : d[a - 1].second <= d[a + 1].second ? a - 1 : a + 1;
            const double da = d[a].second, db = d[b].second;
            z[i] = d[a].first + (d[b].first - d[a].first) * (da + db > 0 ? da / (da + db) : 0.5);
        } else if (F.has_lo && F.has_hi) {
            const double dl = edge_distance(F, true, pts[i]), dh = edge_distance(F, false, pts[i]);
            z[i] = F.lo + dz * (dl + dh > 0 ? dl / (dl + dh) : 0.5);
        } else if (F.has_lo || F.has_hi) {
            // A summit over its last ring, else a depression (or the map's lowest part): within half the contour
            // interval of the ring's level, or a further contour would have been drawn.
            const bool up = F.has_lo;
            const auto& ring = up ? F.lo_edges : F.hi_edges;
            if (spacing[f] < 0) spacing[f] = ring_spacing(ring, up ? prev_level(F.lo) : next_level(F.hi));
            const double d = edge_distance(F, up, pts[i]);
            const double rise = spacing[f] > 0 ? std::min(interval * d / spacing[f], 0.5 * interval) : 0.5 * interval;
            z[i] = up ? F.lo + rise : F.hi - rise;
        } else {
            z[i] = F.lo + 0.5 * std::min(dz, interval);
        }
    }
    for (const auto& F : faces) out.cap_faces += (F.has_lo != F.has_hi);
    out.faces = faces.size();
    for (std::size_t i = 0; i < pts.size(); ++i) out.vertices.push_back({pts[i].x, pts[i].y, z[i]});
    // Each flat triangle becomes a star around its Steiner point; the sloped triangles stay as they are (a
    // Delaunay re-insertion would also re-cut sloped neighbours, whose linear fit between two levels is good).
    for (std::uint32_t t = 0; t < T.size(); ++t) {
        const auto& v = T[t].v;
        const Vec2 &a = pts[v[0]], &b = pts[v[1]], &c = pts[v[2]];
        if (orient(a, b, c) <= 0) continue;  // no area (a sliver along a nudged border end)
        const std::int64_t s = steiner_of_tri[t];
        // The triangle's boundary with the chord midpoints in it.
        std::uint32_t ring[6];
        int n = 0, mids = 0, mid_at = -1;
        for (int k = 0; k < 3; ++k) {
            ring[n++] = v[k];
            const auto it = chord_mid.find(edge_key(v[k], v[(k + 1) % 3]));
            if (it != chord_mid.end()) {
                if (mids++ == 0) mid_at = n;
                ring[n++] = it->second;
            }
        }
        if (s >= 0) {  // a star around the Steiner point (inside the triangle: the fan is valid)
            for (int k = 0; k < n; ++k)
                out.triangles.push_back({ring[k], ring[(k + 1) % n], static_cast<std::uint32_t>(s)});
            continue;
        }
        if (mids == 0) {
            out.triangles.push_back(v);
            out.flat_left += z[v[0]] == z[v[1]] && z[v[1]] == z[v[2]];
            continue;
        }
        if (mids == 1) {  // two triangles from the midpoint to the opposite vertex
            const std::uint32_t m = ring[mid_at], p = ring[(mid_at + 1) % 4], o = ring[(mid_at + 2) % 4],
                                q = ring[(mid_at + 3) % 4];
            out.triangles.push_back({m, p, o});
            out.triangles.push_back({o, q, m});
            continue;
        }
        // Two or three midpoints: cut off the corners at the midpoints, then the middle (a triangle or a convex
        // trapezoid, split along a diagonal).
        bool is_mid[6] = {};
        for (int k = 0; k < n; ++k) is_mid[k] = std::isnan(level[ring[k]]) && ring[k] >= first_steiner;
        std::vector<std::uint32_t> middle;
        for (int k = 0; k < n; ++k) {
            if (!is_mid[k] && is_mid[(k + n - 1) % n] && is_mid[(k + 1) % n]) {
                out.triangles.push_back({ring[(k + n - 1) % n], ring[k], ring[(k + 1) % n]});
                continue;
            }
            middle.push_back(ring[k]);
        }
        for (std::size_t k = 1; k + 1 < middle.size(); ++k)
            out.triangles.push_back({middle[0], middle[k], middle[k + 1]});
    }
    return out;
}

}  // namespace

ContourTerrain terrain_from_contours(const std::vector<IsoLine>& input, const ContourTerrainOptions& options) {
    if (input.empty()) throw InputError("contours", "no iso-line");
    ContourTerrain out;
    // The local frame: a whole-metre origin at the centre of the data (or of the given rectangle), subtracted
    // before anything is computed and added back to every output, so that neither the results nor the time depend
    // on where the coordinates lie (at 1e6 m, doubles resolve 1e-10 m, far below any tolerance used here).
    Vec2 origin{};
    {
        double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
        for (const auto& l : input)
            for (const auto& p : l.points) {
                if (!std::isfinite(p.x) || !std::isfinite(p.y))
                    throw InputError("line " + l.id, "a vertex is not finite");
                x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
            }
        const MapRect& r = options.rect;
        if (r.x1 > r.x0 && r.y1 > r.y0) x0 = r.x0, x1 = r.x1, y0 = r.y0, y1 = r.y1;
        if (x1 >= x0) origin = {std::round(0.5 * (x0 + x1)), std::round(0.5 * (y0 + y1))};
    }
    // Local coordinates are snapped to 2^-10 m (about a millimetre): the input translated by a large offset
    // rounds differently in its last bits (1e6 m + x has 2e-10 m steps), and a triangulation of lattice-like points
    // (a tracer's vertices on grid edges) decides its cocircular ties on those bits. Snapped, both give the same
    // numbers, so the same triangles.
    std::vector<IsoLine> lines = input;
    for (auto& l : lines) {
        for (auto& p : l.points) p = {std::round((p.x - origin.x) * 1024) / 1024, std::round((p.y - origin.y) * 1024) / 1024};
        l.points.erase(std::unique(l.points.begin(), l.points.end(),
                                   [](const Vec2& a, const Vec2& b) { return a.x == b.x && a.y == b.y; }),
                       l.points.end());
        if (l.closed && l.points.size() > 1 && l.points.front().x == l.points.back().x &&
            l.points.front().y == l.points.back().y)
            l.points.pop_back();
    }
    // Lines that cross or touch themselves (coordinate rounding): the loop goes, the line stays.
    double t0 = thread_cpu_s();
    {
        std::vector<std::string> ids;
        std::vector<IsoLine> loops;
        for (auto& l : lines)
            if (repair_line(l, &loops)) {
                ++out.repaired_lines;
                if (ids.size() < 5) ids.push_back(l.id);
            }
        lines.insert(lines.end(), loops.begin(), loops.end());
        if (out.repaired_lines) {
            std::string note = std::to_string(out.repaired_lines) +
                               " line(s) crossed or touched themselves (coordinate rounding): " + std::to_string(loops.size()) +
                               " loop(s) of some area kept as rings, slivers removed (";
            for (std::size_t k = 0; k < ids.size(); ++k) note += (k ? ", " : "") + ids[k];
            out.closing_notes.push_back(note + (out.repaired_lines > ids.size() ? ", ...)" : ")"));
        }
    }
    out.timings.repair_s = seconds_since(t0);
    t0 = thread_cpu_s();
    std::size_t joined = 0;
    lines = join_lines(std::move(lines), std::max(options.border_tolerance_m, 1e-9), joined);
    out.timings.join_s = seconds_since(t0);
    MapRect rect = options.rect;
    if (rect.x1 > rect.x0 && rect.y1 > rect.y0) {
        rect = {rect.x0 - origin.x, rect.y0 - origin.y, rect.x1 - origin.x, rect.y1 - origin.y};
    } else {
        rect = {1e300, 1e300, -1e300, -1e300};
        for (const auto& l : lines)
            for (const auto& p : l.points) {
                rect.x0 = std::min(rect.x0, p.x); rect.y0 = std::min(rect.y0, p.y);
                rect.x1 = std::max(rect.x1, p.x); rect.y1 = std::max(rect.y1, p.y);
            }
    }
    const double tol = std::max(options.border_tolerance_m, 1e-9 * ((rect.x1 - rect.x0) + (rect.y1 - rect.y0)));
    // The border: the rectangle when every open line ends on it, else the data's own (lines traced from a DEM with
    // NoData end where the data ends).
    t0 = thread_cpu_s();
    const Border rect_border(rect_ring(rect));
    bool inside_ends = false;
    for (const auto& l : lines)
        if (!l.closed && l.points.size() >= 2)
            for (const Vec2& e : {l.points.front(), l.points.back()})
                inside_ends = inside_ends || rect_border.distance(e) > tol;
    std::vector<Vec2> border_ring = rect_ring(rect);
    if (inside_ends) {
        auto ring = data_border(lines, out.closing_notes);
        if (ring.size() >= 3) {
            border_ring = std::move(ring);
            out.data_border = true;
        }
    }
    const Border border(border_ring);
    out.dangling_ends = join_dangling(lines, border, tol, out.closing_notes);
    if (out.data_border) {
        rect = {1e300, 1e300, -1e300, -1e300};
        for (const auto& p : border_ring) {
            rect.x0 = std::min(rect.x0, p.x); rect.y0 = std::min(rect.y0, p.y);
            rect.x1 = std::max(rect.x1, p.x); rect.y1 = std::max(rect.y1, p.y);
        }
    }
    out.timings.border_s = seconds_since(t0);
    t0 = thread_cpu_s();
    std::map<double, std::vector<std::size_t>> levels;
    for (std::size_t i = 0; i < lines.size(); ++i) levels[lines[i].elevation_m].push_back(i);
    if (levels.size() < 2) throw InputError("contours", "fewer than 2 levels");
    // Lines of one level that end at the same border point (a tracer splits a line where it touches the map edge):
    // each end moves 1e-6 of the perimeter along the border towards its own line, so that the closed regions stay
    // simple polygons (the pinch becomes a tiny gap or a tiny border piece). Ends are compared with their
    // neighbours in perimeter order.
    std::size_t nudged = 0;
    if (!out.data_border) {
        for (const auto& [h, ids] : levels) {
            struct EndRef {
                double s;
                std::size_t line;
                bool front;
            };
            std::vector<EndRef> ends;
            for (auto i : ids)
                if (!lines[i].closed && lines[i].points.size() >= 2) {
                    ends.push_back({border.s(lines[i].points.front()), i, true});
                    ends.push_back({border.s(lines[i].points.back()), i, false});
                }
            std::sort(ends.begin(), ends.end(), [](const EndRef& a, const EndRef& b) {
                return a.s != b.s ? a.s < b.s : std::tie(a.line, a.front) < std::tie(b.line, b.front);
            });
            auto endpoint = [&](const EndRef& e) -> Vec2& {
                return e.front ? lines[e.line].points.front() : lines[e.line].points.back();
            };
            // The first vertex of the line, from that end, off the end's normal line: the side the line leaves to.
            auto neighbour = [&](const EndRef& e, Vec2 t) {
                const auto& p = lines[e.line].points;
                const Vec2 q = e.front ? p.front() : p.back();
                for (std::size_t k = 1; k < p.size(); ++k) {
                    const Vec2 n = e.front ? p[k] : p[p.size() - 1 - k];
                    if (std::abs(dot(n - q, t)) > tol) return n;
                }
                return q;
            };
            const std::size_t m = ends.size();
            for (std::size_t a = 0; a + 1 < m + (m > 2 ? 1 : 0); ++a) {
                const EndRef ea = ends[a], eb = ends[(a + 1) % m];
                if (norm(endpoint(ea) - endpoint(eb)) > tol) continue;
                const double eps = 1e-6 * border.perimeter();
                for (const auto& e : {ea, eb}) {
                    Vec2& q = endpoint(e);
                    const Vec2 t = border.tangent(border.s(q));
                    const Vec2 n = neighbour(e, t);
                    const double dir = dot(n - q, t) > 0 ? 1 : -1;
                    q = q + t * (dir * eps);
                }
                ++nudged;
            }
        }
    }
    double interval = 1e300;
    for (auto it = std::next(levels.begin()); it != levels.end(); ++it)
        interval = std::min(interval, it->first - std::prev(it)->first);

    out.rect = rect;
    if (joined) out.closing_notes.push_back(std::to_string(joined) + " line(s) joined to a neighbour at a shared end");
    if (nudged)
        out.closing_notes.push_back(std::to_string(nudged) + " pair(s) of line ends on one border point moved apart");
    out.stack.name = "terrain";
    out.stack.source = "contours";
    // Closed rings: summit unless the smallest enclosing ring of another level is higher.
    std::vector<std::size_t> ring_lines;
    Rings all_rings;
    std::vector<double> ring_area;
    for (std::size_t i = 0; i < lines.size(); ++i)
        if (lines[i].closed && lines[i].points.size() >= 3) {
            ring_lines.push_back(i);
            all_rings.push_back(lines[i].points);
            ring_area.push_back(std::abs(modeling::signed_area(lines[i].points)));
        }
    const RingLocator ring_locator(all_rings);
    auto ring_is_depression = [&](const IsoLine& ring) {
        double best_area = 1e300, best_level = 0;
        bool found = false;
        for (const auto r : ring_locator.holders(ring.points[0])) {
            const auto& o = lines[ring_lines[r]];
            if (o.elevation_m == ring.elevation_m) continue;
            if (ring_area[r] < best_area) best_area = ring_area[r], best_level = o.elevation_m, found = true;
        }
        return found && best_level > ring.elevation_m;
    };

    Slice base{levels.begin()->first - interval, {}};
    base.contours.push_back({border_ring, "map"});
    out.stack.slices.push_back(base);
    // Evidence for the closing of a level: the interior vertices of the lines of the levels next to it (the ones
    // whose side is surest), with their level.
    std::vector<double> level_list;
    for (const auto& [h, ids] : levels) level_list.push_back(h);
    for (std::size_t li = 0; li < level_list.size(); ++li) {
        const double h = level_list[li];
        const auto& ids = levels[h];
        struct End {
            double s;
            std::size_t line;
            bool start;
        };
        std::vector<End> ends;
        Rings closed_rings;
        std::vector<std::string> closed_ids;
        std::size_t depressions = 0;
        for (auto i : ids) {
            const auto& l = lines[i];
            if (l.closed && l.points.size() < 3) {
                out.closing_notes.push_back("line " + l.id + " at " + std::to_string(h) +
                                            " m is a point (a spot height): a vertex of the surface only");
                continue;
            }
            if (l.closed) {
                closed_rings.push_back(l.points);
                closed_ids.push_back(l.id);
                depressions += ring_is_depression(l);
                continue;
            }
            ends.push_back({border.s(l.points.front()), i, true});
            ends.push_back({border.s(l.points.back()), i, false});
        }
        std::sort(ends.begin(), ends.end(), [](const End& a, const End& b) {
            return a.s != b.s ? a.s < b.s : std::tie(a.line, a.start) < std::tie(b.line, b.start);
        });
        const std::size_t n = ends.size();
        std::vector<std::size_t> other_end(n, 0);
        {
            std::unordered_map<std::size_t, std::size_t> first_seen;
            for (std::size_t m = 0; m < n; ++m) {
                const auto [it, fresh] = first_seen.emplace(ends[m].line, m);
                if (!fresh) other_end[m] = it->second, other_end[it->second] = m;
            }
        }
        auto chains = [&](int parity) {
            Rings rings;
            std::vector<char> used(n, 0);
            for (std::size_t k0 = 0; k0 < n; ++k0) {
                if (static_cast<int>(k0 % 2) != parity || used[k0]) continue;
                std::vector<Vec2> ring;
                std::size_t k = k0;
                for (std::size_t guard = 0; guard <= n && !used[k]; ++guard) {
                    used[k] = 1;
                    const std::size_t k1 = (k + 1) % n;
                    for (const auto& c : border.corners_between(ends[k].s, ends[k1].s)) ring.push_back(c);
                    // Follow the line from end k1 to its other end.
                    const auto& l = lines[ends[k1].line];
                    if (ends[k1].start) ring.insert(ring.end(), l.points.begin(), l.points.end());
                    else ring.insert(ring.end(), l.points.rbegin(), l.points.rend());
                    k = other_end[k1];
                }
                // Where the border runs along the line's last edge (across a bay), the walk goes there and back:
                // a zero-width spike, removed (cyclically).
                std::vector<Vec2> clean;
                auto same = [](const Vec2& a, const Vec2& b) { return a.x == b.x && a.y == b.y; };
                for (int pass = 0; pass < 2; ++pass) {
                    clean.clear();
                    for (const auto& p : ring) {
                        if (!clean.empty() && same(clean.back(), p)) continue;
                        if (clean.size() >= 2 && same(clean[clean.size() - 2], p)) {
                            clean.pop_back();
                            continue;
                        }
                        clean.push_back(p);
                    }
                    // Rotate so that a spike across the ring's start is met inside on the second pass.
                    std::rotate(clean.begin(), clean.begin() + static_cast<long>(clean.size() / 2), clean.end());
                    ring = clean;
                }
                while (ring.size() >= 2 && same(ring.front(), ring.back())) ring.pop_back();
                // A border through a vertex of a line (a line that reaches the border inside, not at its end)
                // makes the walk touch itself there: the smaller loop goes, as for a line that touches itself.
                IsoLine as_line;
                as_line.points = std::move(ring);
                as_line.closed = true;
                repair_line(as_line);
                ring = std::move(as_line.points);
                if (ring.size() >= 3) rings.push_back(std::move(ring));
            }
            return rings;
        };
        Slice slice{h, {}};
        std::string note = "level " + std::to_string(h) + " m: " + std::to_string(n / 2) + " open line(s), " +
                           std::to_string(closed_rings.size()) + " ring(s) (" + std::to_string(depressions) +
                           " depression(s))";
        Rings chosen;
        if (n > 0) {
            std::vector<std::pair<Vec2, double>> evidence;
            for (std::size_t lj : {li - 1, li + 1}) {
                if (lj >= level_list.size()) continue;  // li - 1 wraps for li = 0
                for (auto i : levels[level_list[lj]]) {
                    const auto& l = lines[i];
                    if (l.points.size() < 2) continue;
                    // Not the ends of open lines (on the border, on no side of it).
                    const std::size_t k0 = l.closed ? 0 : 1, k1 = l.closed ? l.points.size() : l.points.size() - 1;
                    for (std::size_t k = k0; k < k1; ++k)
                        if (out.data_border || border.distance(l.points[k]) > 10 * tol)
                            evidence.push_back({l.points[k], l.elevation_m});
                }
            }
            Rings cand[2] = {chains(0), chains(1)};
            long score[2] = {0, 0};
            double area[2] = {0, 0};
            for (int p = 0; p < 2; ++p) {
                Rings all = cand[p];
                all.insert(all.end(), closed_rings.begin(), closed_rings.end());
                const RingLocator locator(all);
                for (const auto& r : cand[p]) area[p] += std::abs(modeling::signed_area(r));
                for (const auto& [q, lv] : evidence) score[p] += (lv > h) == locator.inside(q) ? 1 : -1;
            }
            int pick = score[1] > score[0] ? 1 : 0;
            if (score[0] == score[1]) {
                pick = area[1] < area[0] ? 1 : 0;
                ++out.ambiguous_levels;
                note += "; AMBIGUOUS (equal evidence " + std::to_string(score[0]) + "): took the smaller region";
            } else {
                note += "; closed on the side with evidence " + std::to_string(std::max(score[0], score[1])) +
                        " vs " + std::to_string(std::min(score[0], score[1]));
            }
            chosen = cand[pick];
        }
        std::size_t c = 0;
        for (auto& r : chosen)
            slice.contours.push_back({std::move(r), "h" + std::to_string(h) + "_chain" + std::to_string(c++)});
        for (std::size_t k = 0; k < closed_rings.size(); ++k)
            slice.contours.push_back({closed_rings[k], "h" + std::to_string(h) + "_ring" + closed_ids[k]});
        out.closing_notes.push_back(note);
        if (!slice.contours.empty()) out.stack.slices.push_back(std::move(slice));
    }
    out.timings.closing_s = seconds_since(t0);
    // The terrain surface: each slab tiled over its band (tile_bands, above).
    t0 = thread_cpu_s();
    const BandTiling tiling = tile_bands(lines, border, out.data_border, out.stack, interval);
    // Lines of different levels that cross are not a contour map (no height is on both): bad input, not a repair.
    if (tiling.crossings)
        throw InputError("contours", std::to_string(tiling.crossings) +
                                         " crossing(s) of lines of different levels (or of a line and the border); "
                                         "expected lines that do not cross");
    out.tiling = {tiling.faces, tiling.cap_faces, tiling.steiner, tiling.spot_heights, tiling.flat_left};
    out.closing_notes.insert(out.closing_notes.end(), tiling.notes.begin(), tiling.notes.end());
    out.timings.tiling_s = seconds_since(t0);
    // The closed solid of the stack (the slice reconstruction's report: mapping groups, handles, checks), in the
    // local frame as well.
    t0 = thread_cpu_s();
    if (options.closed_solid) {
        // A diagnostic of the stack: the surface does not depend on it, so a stack the reconstruction refuses is
        // reported (closed = false, the reason in its warnings), not fatal.
        ContourStack stack = out.stack;
        try {
            auto rec = reconstruct_surface(stack, {});
            out.report = rec.report;
            out.stack = std::move(stack);
        } catch (const InputError& e) {
            out.report = {};
            out.report.warnings.push_back(std::string("closed solid not built: ") + e.what());
            out.closing_notes.push_back(out.report.warnings.back());
        }
    }
    out.timings.closed_solid_s = seconds_since(t0);
    // Back to the input's coordinates.
    // Only the vertices the triangles use (a duplicate point CGAL merged is in none).
    auto& m = out.surface;
    {
        std::vector<std::int64_t> remap(tiling.vertices.size(), -1);
        m.triangles = tiling.triangles;
        for (auto& t : m.triangles)
            for (auto& v : t) {
                if (remap[v] < 0) {
                    remap[v] = static_cast<std::int64_t>(m.vertices.size());
                    m.vertices.push_back(tiling.vertices[v]);
                }
                v = static_cast<std::uint32_t>(remap[v]);
            }
    }
    for (auto& v : m.vertices) v.x += origin.x, v.y += origin.y;
    m.kind.assign(m.triangles.size(), SurfaceKind::terrain);
    m.building.assign(m.triangles.size(), -1);
    for (auto& s : out.stack.slices)
        for (auto& c : s.contours)
            for (auto& p : c.points) p = p + origin;
    out.border = border_ring;
    for (auto& p : out.border) p = p + origin;
    out.rect = {rect.x0 + origin.x, rect.y0 + origin.y, rect.x1 + origin.x, rect.y1 + origin.y};
    return out;
}

namespace {

/// Running sums of a HeightScore: every added error counts a node and updates the maximum |error|; finish() sets
/// the RMS and the mean.
struct ErrorSums {
    double sum = 0, sum2 = 0;
    void add(HeightScore& score, double e) {
        ++score.nodes;
        sum += e;
        sum2 += e * e;
        score.max_m = std::max(score.max_m, std::abs(e));
    }
    void finish(HeightScore& score) const {
        if (!score.nodes) return;
        score.rms_m = std::sqrt(sum2 / score.nodes);
        score.mean_m = sum / score.nodes;
    }
};

}  // namespace

HeightScore score_against_grid(const TriangleMesh& s, const geo::ElevationGrid& g) {
    // Buckets over the triangles' footprints.
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (const auto& v : s.vertices) {
        x0 = std::min(x0, v.x); y0 = std::min(y0, v.y);
        x1 = std::max(x1, v.x); y1 = std::max(y1, v.y);
    }
    const int nb = 128;
    const double bx = (x1 - x0) / nb + 1e-12, by = (y1 - y0) / nb + 1e-12;
    std::vector<std::vector<std::uint32_t>> buckets(nb * nb);
    auto cl = [&](double v) { return std::clamp(static_cast<int>(v), 0, nb - 1); };
    for (std::uint32_t t = 0; t < s.triangles.size(); ++t) {
        const auto& tri = s.triangles[t];
        double tx0 = 1e300, ty0 = 1e300, tx1 = -1e300, ty1 = -1e300;
        for (auto v : tri) {
            tx0 = std::min(tx0, s.vertices[v].x); ty0 = std::min(ty0, s.vertices[v].y);
            tx1 = std::max(tx1, s.vertices[v].x); ty1 = std::max(ty1, s.vertices[v].y);
        }
        for (int j = cl((ty0 - y0) / by); j <= cl((ty1 - y0) / by); ++j)
            for (int i = cl((tx0 - x0) / bx); i <= cl((tx1 - x0) / bx); ++i) buckets[j * nb + i].push_back(t);
    }
    HeightScore sc;
    sc.error_m.assign(static_cast<std::size_t>(g.rows) * g.cols, std::nan(""));
    ErrorSums sums;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            if (!g.is_valid(c, r)) continue;
            const Vec2 p{g.node_x(c), g.node_y(r)};
            bool hit = false;
            double z = -1e300;
            if (p.x >= x0 && p.x <= x1 && p.y >= y0 && p.y <= y1)
                for (auto t : buckets[cl((p.y - y0) / by) * nb + cl((p.x - x0) / bx)]) {
                    const Vec3 &a = s.vertices[s.triangles[t][0]], &b = s.vertices[s.triangles[t][1]],
                               &d = s.vertices[s.triangles[t][2]];
                    const double det = (b.x - a.x) * (d.y - a.y) - (b.y - a.y) * (d.x - a.x);
                    if (std::abs(det) < 1e-12) continue;
                    const double u = ((p.x - a.x) * (d.y - a.y) - (p.y - a.y) * (d.x - a.x)) / det;
                    const double v = ((b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)) / det;
                    if (u < -1e-9 || v < -1e-9 || u + v > 1 + 1e-9) continue;
                    z = std::max(z, a.z + u * (b.z - a.z) + v * (d.z - a.z));
                    hit = true;
                }
            if (!hit) {
                ++sc.missed;
                continue;
            }
            const double e = z - g.height_m[g.index(c, r)];
            sc.error_m[g.index(c, r)] = e;
            sums.add(sc, e);
        }
    sums.finish(sc);
    return sc;
}

HeightScore common_nodes(const HeightScore& a, const HeightScore& b) {
    HeightScore o;
    ErrorSums sums;
    for (std::size_t i = 0; i < a.error_m.size() && i < b.error_m.size(); ++i) {
        if (std::isnan(a.error_m[i]) || std::isnan(b.error_m[i])) {
            ++o.missed;
            continue;
        }
        sums.add(o, a.error_m[i]);
    }
    sums.finish(o);
    return o;
}

TriangleMesh contour_tin(const std::vector<IsoLine>& lines) {
    std::vector<Vec2> pts;
    std::vector<double> z;
    std::vector<std::array<std::uint32_t, 2>> cons;
    for (const auto& l : lines) append_line(l, pts, z, cons);
    const auto cdt = internal::constrained_delaunay(pts, cons);
    TriangleMesh m;
    for (std::size_t i = 0; i < pts.size(); ++i) m.vertices.push_back({pts[i].x, pts[i].y, z[i]});
    for (const auto& t : cdt.triangles) m.triangles.push_back(t.v);
    m.kind.assign(m.triangles.size(), SurfaceKind::terrain);
    m.building.assign(m.triangles.size(), -1);
    return m;
}

std::vector<IsoLine> iso_lines_from(const geo::ContourLines& lines) { return lines.lines; }

geo::ElevationGrid grid_from_surface(const TriangleMesh& surface, const MapRect& rect, double cell_m) {
    if (!(cell_m > 0) || !(rect.x1 > rect.x0 && rect.y1 > rect.y0))
        throw InputError("grid_from_surface", "cell_m = " + std::to_string(cell_m) +
                                                  " and the map rectangle must be > 0 and non-empty");
    geo::ElevationGrid g;
    // Whole cells span the rectangle from node to node: the outer nodes (cell centres) lie on its sides, so that a
    // terrain faceted on the nodes (thesis Algorithm 5) covers the whole rectangle, not half a cell less on each
    // side; the pixels reach half a cell beyond it.
    const double cols = std::max(1.0, std::round((rect.x1 - rect.x0) / cell_m)) + 1;
    const double rows = std::max(1.0, std::round((rect.y1 - rect.y0) / cell_m)) + 1;
    if (cols * rows > 1e8)
        throw InputError("grid_from_surface", "cell_m = " + std::to_string(cell_m) + " gives " +
                                                  std::to_string(cols) + " x " + std::to_string(rows) +
                                                  " nodes; expected at most 1e8");
    g.cols = static_cast<int>(cols);
    g.rows = static_cast<int>(rows);
    g.cell_dx = (rect.x1 - rect.x0) / (g.cols - 1);
    g.cell_dy = (rect.y1 - rect.y0) / (g.rows - 1);
    g.origin_x = rect.x0 - 0.5 * g.cell_dx;
    g.origin_y = rect.y1 + 0.5 * g.cell_dy;
    g.height_m.assign(static_cast<std::size_t>(g.cols) * g.rows, 0.0);
    g.valid.assign(g.height_m.size(), 1);
    // Sample the top-most surface at the nodes: its error against a zero grid is its height.
    const HeightScore s = score_against_grid(surface, g);
    for (std::size_t i = 0; i < g.height_m.size(); ++i) {
        if (std::isnan(s.error_m[i])) {
            g.valid[i] = 0;
            g.height_m[i] = std::nan("");
        } else {
            g.height_m[i] = s.error_m[i];
        }
    }
    return g;
}

}  // namespace umbra::modeling
