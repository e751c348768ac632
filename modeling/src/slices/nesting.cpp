// Orientation and inclusion forest of the contours of one slice (thesis §3.2.2.1): crossing check over a grid of
// the contour edges, parents by containment, solids counter-clockwise and holes clockwise.
#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "slices/internal.hpp"
#include "slices/segment_grid.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/geometry2d.hpp"

namespace umbra::modeling {
using namespace slices_internal;

double signed_area(const std::vector<Vec2>& ring) {
    double a = 0;
    const std::size_t n = ring.size();
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) a += (ring[j].x + ring[i].x) * (ring[i].y - ring[j].y);
    return 0.5 * a;
}

namespace {

/// Segments a-b and c-d intersect (touching and collinear overlap included).
bool segments_intersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
    const double o1 = orient(a, b, c), o2 = orient(a, b, d), o3 = orient(c, d, a), o4 = orient(c, d, b);
    if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0))) return true;
    auto on = [](const Vec2& p, const Vec2& q, const Vec2& r) {  // r on segment pq, given collinear
        return std::min(p.x, q.x) <= r.x && r.x <= std::max(p.x, q.x) && std::min(p.y, q.y) <= r.y &&
               r.y <= std::max(p.y, q.y);
    };
    return (o1 == 0 && on(a, b, c)) || (o2 == 0 && on(a, b, d)) || (o3 == 0 && on(c, d, a)) ||
           (o4 == 0 && on(c, d, b));
}

}  // namespace

SliceForest orient_and_nest(Slice& slice, const std::string& location) {
    const std::size_t k = slice.contours.size();
    auto where_c = [&](std::size_t i) { return "contour '" + slice.contours[i].id + "'"; };
    const std::string loc = location + ": slice z = " + number_text(slice.z);
    if (k == 0) throw InputError(loc, "slice has no contour");
    Rings rings(k);
    std::size_t edges = 0;
    std::vector<double> area(k);
    std::vector<Box> boxes(k);
    for (std::size_t i = 0; i < k; ++i) {
        rings[i] = slice.contours[i].points;
        edges += rings[i].size();
        area[i] = modeling::signed_area(rings[i]);
        boxes[i] = box_of(rings[i]);
    }
    // Crossings: every pair of edges that share a grid cell, except consecutive edges of one contour.
    SegmentGrid grid(rings, edges);
    for (const auto& cell : grid.cells()) {
        for (std::size_t u = 0; u < cell.size(); ++u) {
            for (std::size_t v = u + 1; v < cell.size(); ++v) {
                const EdgeRef e = cell[u], f = cell[v];
                const auto& r1 = rings[e.ring];
                const auto& r2 = rings[f.ring];
                const Vec2 &a = r1[e.index], &b = r1[(e.index + 1) % r1.size()];
                const Vec2 &c = r2[f.index], &d = r2[(f.index + 1) % r2.size()];
                const std::size_t n = r1.size();
                if (e.ring == f.ring) {
                    const bool next = (e.index + 1) % n == f.index, prev = (f.index + 1) % n == e.index;
                    if (next || prev) {
                        // Consecutive edges meet at one vertex; they overlap only if they fold back on each other.
                        const Vec2 &p = next ? a : c, &q = next ? b : d, &s = next ? d : b;
                        if (orient(p, q, s) == 0 && (q.x - p.x) * (s.x - q.x) + (q.y - p.y) * (s.y - q.y) < 0)
                            throw InputError(loc, where_c(e.ring) + " self-intersects: it folds back at vertex (" +
                                                      number_text(q.x) + ", " + number_text(q.y) +
                                                      "); expected a simple polygon");
                        continue;
                    }
                }
                if (!segments_intersect(a, b, c, d)) continue;
                const Vec2 at{(a.x + b.x + c.x + d.x) / 4, (a.y + b.y + c.y + d.y) / 4};
                const std::string near = " near (" + number_text(at.x) + ", " + number_text(at.y) + ")";
                if (e.ring == f.ring)
                    throw InputError(loc, where_c(e.ring) + " self-intersects: edges " + std::to_string(e.index) +
                                              " and " + std::to_string(f.index) + " meet" + near +
                                              "; expected a simple polygon");
                throw InputError(loc, "contours '" + slice.contours[e.ring].id + "' and '" +
                                          slice.contours[f.ring].id + "' cross or touch" + near +
                                          "; expected disjoint or nested contours");
            }
        }
    }
    for (std::size_t i = 0; i < k; ++i)
        if (!(std::abs(area[i]) > 1e-12 * boxes[i].diag() * boxes[i].diag()))
            throw InputError(loc, where_c(i) + " has zero area; expected a simple closed polygon");
    // Inclusion: the parent is the smallest contour containing one of the vertices (no crossings, so any vertex).
    SliceForest forest;
    forest.nodes.resize(k);
    for (std::size_t i = 0; i < k; ++i) {
        int best = -1;
        for (std::size_t j = 0; j < k; ++j) {
            if (j == i || std::abs(area[j]) <= std::abs(area[i]) || !boxes[j].contains(boxes[i])) continue;
            if (!point_in_ring(rings[j], rings[i][0])) continue;
            if (best < 0 || std::abs(area[j]) < std::abs(area[best])) best = static_cast<int>(j);
        }
        forest.nodes[i].parent = best;
    }
    for (std::size_t i = 0; i < k; ++i) {
        const int p = forest.nodes[i].parent;
        if (p < 0) forest.roots.push_back(static_cast<int>(i));
        else forest.nodes[p].children.push_back(static_cast<int>(i));
    }
    // Depth by walking up (forests are shallow).
    for (std::size_t i = 0; i < k; ++i) {
        int d = 0;
        for (int p = forest.nodes[i].parent; p >= 0; p = forest.nodes[p].parent) ++d;
        auto& node = forest.nodes[i];
        node.depth = d;
        node.solid = d % 2 == 0;
        auto& pts = slice.contours[i].points;
        if ((area[i] > 0) != node.solid) std::reverse(pts.begin(), pts.end());
        node.signed_area = node.solid ? std::abs(area[i]) : -std::abs(area[i]);
    }
    return forest;
}

}  // namespace umbra::modeling
