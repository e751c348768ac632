// Step 1 of join_buildings: footprint rings in local coordinates, cleaned, validated, oriented (outer CCW, holes CW)
// and clipped to the terrain; the plane tests the later steps share (segment contact, candidate contact).
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "internal/buildings_internal.hpp"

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
                if (orient({0, 0}, u, v) == 0 && dot(u, v) > 0) return long(i);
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
    const Ring& outer = rings[0];
    for (std::size_t h = 1; h < rings.size(); ++h) {
        const Ring& hole = rings[h];
        bool crosses = false;
        for (std::size_t i = 0; i < hole.size() && !crosses; ++i)
            for (std::size_t j = 0; j < outer.size() && !crosses; ++j)
                crosses = segments_touch(hole[i], hole[(i + 1) % hole.size()], outer[j], outer[(j + 1) % outer.size()]);
        if (crosses || !point_in_ring(outer, hole[0])) return ring_name(h) + " outside its shell near " + where(hole[0]);
        for (std::size_t g = 1; g < h; ++g) {
            const Ring& other = rings[g];
            bool touch = point_in_ring(other, hole[0]) || point_in_ring(hole, other[0]);
            for (std::size_t i = 0; i < hole.size() && !touch; ++i)
                for (std::size_t j = 0; j < other.size() && !touch; ++j)
                    touch = segments_touch(hole[i], hole[(i + 1) % hole.size()], other[j],
                                           other[(j + 1) % other.size()]);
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
    for (const auto& ra : a.rings)
        for (std::size_t i = 0; i < ra.size(); ++i)
            for (const auto& rb : b.rings)
                for (std::size_t j = 0; j < rb.size(); ++j)
                    if (segment_distance(ra[i], ra[(i + 1) % ra.size()], rb[j], rb[(j + 1) % rb.size()]) <= tol)
                        return true;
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
