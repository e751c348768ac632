// Spatial indexes of the building steps, so that a footprint of n vertices costs n log n, not n²: the pairs of
// segments that may touch (ring self-intersection, hole against shell, footprint against footprint) and
// point-in-polygon queries (terrain triangles under a building). Both answer exactly what the plain loops over every
// segment answer (the same predicates on the same operands); they only skip pairs and edges that cannot count.
#pragma once
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "umbra/base/geometry2d.hpp"

namespace umbra::modeling::internal {

/// One segment a–b of a ring.
struct IndexedSegment {
    Vec2 a, b;
};

/// Calls visit(i, j), i < j indices into `segs`, for every pair of segments that come within `pad` metres of each
/// other (at least once; some pairs more than once, and some that do not come that close: the caller tests each).
/// A uniform grid of cells about the mean segment length, each segment listed in the cells along it (not its
/// bounding box, so a long diagonal edge costs its length in cells), the list sorted: O(n log n) for rings whose
/// cells hold a bounded number of segments, whatever the segment lengths. Few segments: every pair.
void near_segment_pairs(const std::vector<IndexedSegment>& segs, double pad,
                        const std::function<void(std::size_t, std::size_t)>& visit);

/// point_in_polygon(rings, p) answered from horizontal bands over the rings' edges: a query visits only the edges
/// whose y-range holds p.y (those the crossing test can count), in O(log n + k). The result is the same bit for bit.
/// Holds a copy of the rings.
class PolygonIndex {
public:
    explicit PolygonIndex(const Rings& rings);
    bool contains(Vec2 p) const;

private:
    struct RingBands {
        Ring ring;
        double y0 = 0, y1 = 0, band_m = 1;
        std::int64_t bands = 0;
        std::vector<std::uint32_t> first;  // bands + 1 offsets into edges
        std::vector<std::uint32_t> edges;  // edge i joins ring[i] and ring[i - 1] (point_in_ring's order)
        std::int64_t band_of(double y) const;  // monotone in y, in [0, bands)
        bool contains(Vec2 p) const;
    };
    std::vector<RingBands> m_rings;
};

}  // namespace umbra::modeling::internal
