// Spatial indexes of the building steps (internal/segment_index.hpp).
#include "internal/segment_index.hpp"

#include <algorithm>
#include <cmath>
#include <tuple>

namespace umbra::modeling::internal {

void near_segment_pairs(const std::vector<IndexedSegment>& segs, double pad,
                        const std::function<void(std::size_t, std::size_t)>& visit) {
    const std::size_t n = segs.size();
    if (n < 2) return;
    if (n <= 32) {
        for (std::size_t i = 0; i < n; ++i)
            for (std::size_t j = i + 1; j < n; ++j) visit(i, j);
        return;
    }
    double total = 0, scale = 1;
    for (const auto& s : segs) {
        total += norm(s.b - s.a);
        scale = std::max({scale, std::abs(s.a.x), std::abs(s.a.y), std::abs(s.b.x), std::abs(s.b.y)});
    }
    // Cells of about the mean segment length: the cells along all segments then number O(n) (sum of lengths / cell).
    // Not below what coordinates of this size resolve, nor below the padding.
    const double cell = std::max({total / double(n), 2 * pad, scale * 1e-12});
    // Every point within `pad` of a segment lies in one of its cells; the slop covers the interpolation's rounding.
    const double slop = pad + 1e-9 * cell + 1e-12 * scale;
    auto cell_of = [cell](double v) { return static_cast<std::int64_t>(std::floor(v / cell)); };
    struct Entry {
        std::int64_t cx, cy;
        std::uint32_t segment;
    };
    std::vector<Entry> entries;
    entries.reserve(4 * n);
    for (std::size_t i = 0; i < n; ++i) {
        // Walk along the segment's major axis u, one column of cells at a time, and list the cells of the minor
        // axis v that the segment (widened by slop) meets in that column.
        Vec2 p = segs[i].a, q = segs[i].b;
        const bool steep = std::abs(q.y - p.y) > std::abs(q.x - p.x);
        if (steep) std::swap(p.x, p.y), std::swap(q.x, q.y);
        if (p.x > q.x) std::swap(p, q);
        const double du = q.x - p.x, dv = q.y - p.y;
        const std::int64_t c0 = cell_of(p.x - slop), c1 = cell_of(q.x + slop);
        for (std::int64_t cu = c0; cu <= c1; ++cu) {
            const double lo = std::min(q.x, std::max(p.x, double(cu) * cell - slop));
            const double hi = std::max(lo, std::min(q.x, double(cu + 1) * cell + slop));
            const double v0 = du > 0 ? p.y + dv * ((lo - p.x) / du) : p.y;
            const double v1 = du > 0 ? p.y + dv * ((hi - p.x) / du) : q.y;
            const std::int64_t r0 = cell_of(std::min(v0, v1) - slop), r1 = cell_of(std::max(v0, v1) + slop);
            for (std::int64_t rv = r0; rv <= r1; ++rv)
                entries.push_back(steep ? Entry{rv, cu, std::uint32_t(i)} : Entry{cu, rv, std::uint32_t(i)});
        }
    }
    std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
        return std::tie(a.cx, a.cy, a.segment) < std::tie(b.cx, b.cy, b.segment);
    });
    for (std::size_t g = 0; g < entries.size();) {
        std::size_t e = g + 1;
        while (e < entries.size() && entries[e].cx == entries[g].cx && entries[e].cy == entries[g].cy) ++e;
        for (std::size_t a = g; a < e; ++a)
            for (std::size_t b = a + 1; b < e; ++b)
                if (entries[a].segment != entries[b].segment) visit(entries[a].segment, entries[b].segment);
        g = e;
    }
}

PolygonIndex::PolygonIndex(const Rings& rings) {
    for (const Ring& r : rings) {
        RingBands rb;
        rb.ring = r;
        const std::size_t n = r.size();
        if (n == 0) {
            m_rings.push_back(std::move(rb));
            continue;
        }
        double y_lo = r[0].y, y_hi = r[0].y, sum_dy = 0;
        for (std::size_t i = 0; i < n; ++i) {
            y_lo = std::min(y_lo, r[i].y), y_hi = std::max(y_hi, r[i].y);
            sum_dy += std::abs(r[i].y - r[(i + n - 1) % n].y);
        }
        // Bands so that the edges listed in them number at most about 2n (an edge spans sum_dy / band bands).
        rb.y0 = y_lo;
        rb.band_m = std::max({(y_hi - y_lo) / double(n), sum_dy / double(n), 1e-12 * (1 + std::abs(y_lo))});
        rb.bands = std::min<std::int64_t>(std::int64_t(n), std::int64_t((y_hi - y_lo) / rb.band_m) + 1);
        rb.y1 = y_hi;
        auto band_of = [&rb](double y) { return rb.band_of(y); };
        std::vector<std::uint32_t> count(std::size_t(rb.bands) + 1, 0);
        for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
            const std::int64_t b0 = band_of(std::min(r[i].y, r[j].y)), b1 = band_of(std::max(r[i].y, r[j].y));
            for (std::int64_t b = b0; b <= b1; ++b) ++count[std::size_t(b) + 1];
        }
        for (std::size_t b = 1; b < count.size(); ++b) count[b] += count[b - 1];
        rb.first = count;
        rb.edges.resize(count.back());
        for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
            const std::int64_t b0 = band_of(std::min(r[i].y, r[j].y)), b1 = band_of(std::max(r[i].y, r[j].y));
            for (std::int64_t b = b0; b <= b1; ++b) rb.edges[count[std::size_t(b)]++] = std::uint32_t(i);
        }
        m_rings.push_back(std::move(rb));
    }
}

std::int64_t PolygonIndex::RingBands::band_of(double y) const {
    const double b = std::floor((y - y0) / band_m);
    if (!(b > 0)) return 0;
    return b >= double(bands - 1) ? bands - 1 : std::int64_t(b);
}

bool PolygonIndex::RingBands::contains(Vec2 p) const {
    const std::size_t n = ring.size();
    // Below or above every vertex (or NaN): no edge counts in point_in_ring either.
    if (n == 0 || !(p.y >= y0 && p.y <= y1)) return false;
    const std::size_t b = std::size_t(band_of(p.y));  // the function the edges were listed with: monotone in y
    bool inside = false;
    // point_in_ring's test on the edges that can count, in any order (the parity does not depend on it).
    for (std::uint32_t k = first[b]; k < first[b + 1]; ++k) {
        const std::size_t i = edges[k], j = i == 0 ? n - 1 : i - 1;
        const Vec2& a = ring[i];
        const Vec2& c = ring[j];
        if ((a.y > p.y) != (c.y > p.y)) {
            const double x = a.x + (p.y - a.y) * (c.x - a.x) / (c.y - a.y);
            if (p.x < x) inside = !inside;
        }
    }
    return inside;
}

bool PolygonIndex::contains(Vec2 p) const {
    if (m_rings.empty() || !m_rings[0].contains(p)) return false;
    for (std::size_t h = 1; h < m_rings.size(); ++h)
        if (m_rings[h].contains(p)) return false;
    return true;
}

}  // namespace umbra::modeling::internal
