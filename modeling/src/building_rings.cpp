// Step 1 of join_buildings: footprint rings in local coordinates, cleaned, validated, oriented (outer CCW, holes CW)
// and clipped to the terrain; the plane tests the later steps share (segment contact, candidate contact).
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "internal/buildings_internal.hpp"
#include "internal/segment_index.hpp"

namespace umbra::modeling::internal {

std::string Where::operator()(Vec2 p) const {
    std::ostringstream os;
    os << std::fixed << std::setprecision(2) << "(" << p.x + origin.x << ", " << p.y + origin.y << ")";
    return os.str();
}

bool segments_touch(Vec2 a, Vec2 b, Vec2 c, Vec2 d) {
    const double o1 = orient(a, b, c), o2 = orient(a, b, d), o3 = orient(c, d, a), o4 = orient(c, d, b);
    if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0))) return true;
    auto on = [](Vec2 p, Vec2 q, Vec2 r, double o) {  // r on segment p-q given orient(p,q,r) = o
        return o == 0 && std::min(p.x, q.x) <= r.x && r.x <= std::max(p.x, q.x) && std::min(p.y, q.y) <= r.y &&
               r.y <= std::max(p.y, q.y);
    };
    return on(a, b, c, o1) || on(a, b, d, o2) || on(c, d, a, o3) || on(c, d, b, o4);
}

Ring without_repeats(const Ring& ring) {
    Ring cleaned;
    for (const auto& p : ring)
        if (cleaned.empty() || !(norm(p - cleaned.back()) < 1e-6)) cleaned.push_back(p);
    while (cleaned.size() > 1 && norm(cleaned.back() - cleaned.front()) < 1e-6) cleaned.pop_back();
    return cleaned;
}

namespace {

double segment_distance(Vec2 a, Vec2 b, Vec2 c, Vec2 d) {
    if (segments_touch(a, b, c, d)) return 0;
    return std::min({point_segment_distance(a, c, d), point_segment_distance(b, c, d), point_segment_distance(c, a, b),
                     point_segment_distance(d, a, b)});
}

std::string ring_name(std::size_t k) { return k == 0 ? "outer ring" : "hole " + std::to_string(k); }

// The segments of rings, segment i of ring k joining vertex i and i + 1 (mod the size).
std::vector<IndexedSegment> segments_of(const Ring& r) {
    std::vector<IndexedSegment> segs(r.size());
    for (std::size_t i = 0; i < r.size(); ++i) segs[i] = {r[i], r[(i + 1) % r.size()]};
    return segs;
}

// Segments i < j of ring r conflict: adjacent ones fold back (collinear, opposite directions: a self-overlap), others
// share a point (closed segments).
bool ring_segments_conflict(const Ring& r, std::size_t i, std::size_t j) {
    const std::size_t n = r.size();
    const Vec2 a = r[i], b = r[(i + 1) % n], c = r[j], d = r[(j + 1) % n];
    const bool next = j == i + 1, prev = (j + 1) % n == i;
    if (next || prev) {
        const Vec2 u = next ? a - b : b - a, v = next ? d - c : c - d;
        return orient({0, 0}, u, v) == 0 && dot(u, v) > 0;
    }
    return segments_touch(a, b, c, d);
}

// Ring self-intersection (closed segments; adjacent segments may only share their common vertex). Returns the
// smallest index i of a conflicting pair i < j (the first a loop over every pair finds), or -1. The pairs come from
// the segment index (n log n); adjacent pairs are tested directly, every one.
long self_intersection(const Ring& r) {
    const std::size_t n = r.size();
    long best = -1;
    auto consider = [&](std::size_t i, std::size_t j) {
        if ((best < 0 || long(i) < best) && ring_segments_conflict(r, i, j)) best = long(i);
    };
    for (std::size_t i = 0; i + 1 < n; ++i) consider(i, i + 1);
    if (n > 2) consider(0, n - 1);
    near_segment_pairs(segments_of(r), 0.0, [&](std::size_t i, std::size_t j) {
        const bool adjacent = j == i + 1 || (i == 0 && j == n - 1);
        if (!adjacent) consider(i, j);
    });
    return best;
}

// For every pair of rings g < h whose segments share a point: touching[h] holds g (sorted, unique). One segment index
// over all rings.
std::vector<std::vector<std::size_t>> touching_rings(const Rings& rings) {
    std::vector<IndexedSegment> segs;
    std::vector<std::pair<std::size_t, std::size_t>> owner;  // ring, segment index in it
    for (std::size_t k = 0; k < rings.size(); ++k)
        for (std::size_t i = 0; i < rings[k].size(); ++i) {
            segs.push_back({rings[k][i], rings[k][(i + 1) % rings[k].size()]});
            owner.emplace_back(k, i);
        }
    std::vector<std::vector<std::size_t>> touching(rings.size());
    near_segment_pairs(segs, 0.0, [&](std::size_t s, std::size_t t) {
        std::size_t g = owner[s].first, h = owner[t].first;
        if (g == h) return;
        if (g > h) std::swap(g, h), std::swap(s, t);
        auto& list = touching[h];
        if (std::find(list.begin(), list.end(), g) != list.end()) return;
        // The loops' operand order: the later ring's segment first.
        if (segments_touch(segs[t].a, segs[t].b, segs[s].a, segs[s].b)) list.push_back(g);
    });
    for (auto& list : touching) std::sort(list.begin(), list.end());
    return touching;
}

// p lies outside the bounding box [lo, hi] of a ring widened by a margin far above rounding: point_in_ring(r, p) is false then
// (no edge's crossing can lie beyond p, or every crossing does and they come in pairs).
bool surely_outside(Vec2 lo, Vec2 hi, Vec2 p) {
    const double m = 1e-9 * (1 + std::max({std::abs(lo.x), std::abs(lo.y), std::abs(hi.x), std::abs(hi.y)}));
    return p.x < lo.x - m || p.x > hi.x + m || p.y < lo.y - m || p.y > hi.y + m;
}

// Cleans one ring: local coordinates, no closing repetition, no consecutive duplicates.
Ring clean_ring(const geo::Ring& in, const Vec3& origin) {
    Ring r;
    r.reserve(in.size());
    for (const auto& p : in) r.push_back(Vec2{p.x - origin.x, p.y - origin.y});
    return without_repeats(r);
}

}  // namespace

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
            if (norm(r[i] - r[0]) > norm(r[far] - r[0])) far = i;
        double off_line = 0;
        for (const auto& p : r) off_line = std::max(off_line, std::abs(orient(r[0], r[far], p)) / norm(r[far] - r[0]));
        if (off_line < 1e-6) return ring_name(k) + " has zero area near " + where(r[0]);
        const long s = self_intersection(r);
        if (s >= 0) return "self-intersecting " + ring_name(k) + " near " + where(r[std::size_t(s)]);
        if (std::abs(signed_area(r)) < 1e-6) return ring_name(k) + " has zero area near " + where(r[0]);
        const bool ccw = signed_area(r) > 0;
        if ((k == 0) != ccw) std::reverse(r.begin(), r.end());
    }
    if (rings.size() == 1) return "";
    const Ring& outer = rings[0];
    const std::vector<std::vector<std::size_t>> touching = touching_rings(rings);
    std::vector<Vec2> lo(rings.size()), hi(rings.size());
    for (std::size_t k = 0; k < rings.size(); ++k) {
        lo[k] = hi[k] = rings[k][0];
        for (const auto& p : rings[k]) {
            lo[k] = {std::min(lo[k].x, p.x), std::min(lo[k].y, p.y)};
            hi[k] = {std::max(hi[k].x, p.x), std::max(hi[k].y, p.y)};
        }
    }
    auto inside = [&](std::size_t k, Vec2 p) {
        return !surely_outside(lo[k], hi[k], p) && point_in_ring(rings[k], p);
    };
    for (std::size_t h = 1; h < rings.size(); ++h) {
        const Ring& hole = rings[h];
        const auto& touch_h = touching[h];
        const bool crosses = !touch_h.empty() && touch_h[0] == 0;
        if (crosses || !point_in_ring(outer, hole[0])) return ring_name(h) + " outside its shell near " + where(hole[0]);
        for (std::size_t g = 1; g < h; ++g) {
            const bool touch = inside(g, hole[0]) || inside(h, rings[g][0]) ||
                               std::binary_search(touch_h.begin(), touch_h.end(), g);
            if (touch) return ring_name(h) + " overlaps " + ring_name(g) + " near " + where(hole[0]);
        }
    }
    return "";
}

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
    std::size_t na = 0, nb = 0;
    for (const auto& r : a.rings) na += r.size();
    for (const auto& r : b.rings) nb += r.size();
    if (na * nb <= 4096) {
        for (const auto& ra : a.rings)
            for (std::size_t i = 0; i < ra.size(); ++i)
                for (const auto& rb : b.rings)
                    for (std::size_t j = 0; j < rb.size(); ++j)
                        if (segment_distance(ra[i], ra[(i + 1) % ra.size()], rb[j], rb[(j + 1) % rb.size()]) <= tol)
                            return true;
    } else {
        // Large outlines: the pairs within tol from the segment index (the same distance test on each).
        std::vector<IndexedSegment> segs;
        for (const Candidate* c : {&a, &b})
            for (const auto& r : c->rings)
                for (std::size_t i = 0; i < r.size(); ++i) segs.push_back({r[i], r[(i + 1) % r.size()]});
        bool near = false;
        near_segment_pairs(segs, tol, [&](std::size_t s, std::size_t t) {
            if (near || s >= na || t < na) return;  // s < t: s in a, t in b
            near = segment_distance(segs[s].a, segs[s].b, segs[t].a, segs[t].b) <= tol;
        });
        if (near) return true;
    }
    return point_in_polygon(b.rings, a.rings[0][0]) || point_in_polygon(a.rings, b.rings[0][0]);
}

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
        return without_repeats(out);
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

}  // namespace umbra::modeling::internal
