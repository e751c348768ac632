// Axis-aligned boxes and a uniform grid over the edges of a set of rings: the spatial index of the slice code's
// crossing search (nesting.cpp) and overlap areas (mapping.cpp). Private to modeling/src/slices.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "umbra/base/geometry2d.hpp"
#include "umbra/base/vec.hpp"

namespace umbra::modeling::slices_internal {

/// A closed axis-aligned box; empty (inverted) until a point is added.
struct Box {
    double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
    void add(const Vec2& p) {
        x0 = std::min(x0, p.x); y0 = std::min(y0, p.y);
        x1 = std::max(x1, p.x); y1 = std::max(y1, p.y);
    }
    bool overlaps(const Box& o) const { return x0 <= o.x1 && o.x0 <= x1 && y0 <= o.y1 && o.y0 <= y1; }
    bool contains(const Box& o) const { return x0 <= o.x0 && o.x1 <= x1 && y0 <= o.y0 && o.y1 <= y1; }
    double diag() const { return std::hypot(x1 - x0, y1 - y0); }
};

inline Box box_of(const std::vector<Vec2>& pts) {
    Box b;
    for (const auto& p : pts) b.add(p);
    return b;
}

/// Edge `index` of ring `ring`: from vertex index to vertex index + 1 (mod the ring's size).
struct EdgeRef {
    std::uint32_t ring, index;
};

/// A uniform grid over the edges of `rings` (about one edge per cell, at most 4096 × 4096 cells). Holds a reference
/// to `rings`, which must outlive it.
class SegmentGrid {
public:
    SegmentGrid(const Rings& rings, std::size_t edge_count) : m_rings(rings) {
        for (const auto& r : rings)
            for (const auto& p : r) m_box.add(p);
        const double w = std::max(m_box.x1 - m_box.x0, 1e-300), h = std::max(m_box.y1 - m_box.y0, 1e-300);
        const double cells = std::max<double>(1.0, static_cast<double>(edge_count));
        m_cell = std::max(std::sqrt(w * h / cells), std::max(w, h) / 2048.0);
        m_nx = std::min<long>(4096, static_cast<long>(w / m_cell) + 1);
        m_ny = std::min<long>(4096, static_cast<long>(h / m_cell) + 1);
        m_cells.resize(static_cast<std::size_t>(m_nx * m_ny));
        for (std::uint32_t ri = 0; ri < rings.size(); ++ri) {
            const auto& r = rings[ri];
            for (std::uint32_t i = 0; i < r.size(); ++i) {
                const Vec2& a = r[i];
                const Vec2& b = r[(i + 1) % r.size()];
                long cx0, cy0, cx1, cy1;
                cell_range(std::min(a.x, b.x), std::min(a.y, b.y), std::max(a.x, b.x), std::max(a.y, b.y), cx0, cy0,
                           cx1, cy1);
                for (long cy = cy0; cy <= cy1; ++cy)
                    for (long cx = cx0; cx <= cx1; ++cx) m_cells[cy * m_nx + cx].push_back({ri, i});
            }
        }
        m_stamp.resize(rings.size());
        for (std::size_t ri = 0; ri < rings.size(); ++ri) m_stamp[ri].assign(rings[ri].size(), 0);
    }
    /// Calls f(EdgeRef) once for every edge whose cells meet the box.
    template <class F>
    void query(double x0, double y0, double x1, double y1, F&& f) {
        if (x1 < m_box.x0 || x0 > m_box.x1 || y1 < m_box.y0 || y0 > m_box.y1) return;
        ++m_query;
        long cx0, cy0, cx1, cy1;
        cell_range(x0, y0, x1, y1, cx0, cy0, cx1, cy1);
        for (long cy = cy0; cy <= cy1; ++cy)
            for (long cx = cx0; cx <= cx1; ++cx)
                for (const auto& e : m_cells[cy * m_nx + cx]) {
                    auto& s = m_stamp[e.ring][e.index];
                    if (s == m_query) continue;
                    s = m_query;
                    f(e);
                }
    }
    const Rings& rings() const { return m_rings; }
    /// The edges of each cell, row-major (an edge spanning several cells is listed in each).
    const std::vector<std::vector<EdgeRef>>& cells() const { return m_cells; }

private:
    void cell_range(double x0, double y0, double x1, double y1, long& cx0, long& cy0, long& cx1, long& cy1) const {
        auto cl = [](double v, long n) { return std::clamp(static_cast<long>(std::floor(v)), 0L, n - 1); };
        cx0 = cl((x0 - m_box.x0) / m_cell, m_nx);
        cx1 = cl((x1 - m_box.x0) / m_cell, m_nx);
        cy0 = cl((y0 - m_box.y0) / m_cell, m_ny);
        cy1 = cl((y1 - m_box.y0) / m_cell, m_ny);
    }
    const Rings& m_rings;
    Box m_box;
    double m_cell = 1;
    long m_nx = 1, m_ny = 1;
    std::vector<std::vector<EdgeRef>> m_cells;
    std::vector<std::vector<std::uint32_t>> m_stamp;
    std::uint32_t m_query = 0;
};

}  // namespace umbra::modeling::slices_internal
