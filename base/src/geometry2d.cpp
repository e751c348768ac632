#include "umbra/base/geometry2d.hpp"

#include <algorithm>

namespace umbra {

double signed_area(const Ring& r) {
    double a = 0;
    for (std::size_t i = 0, n = r.size(); i < n; ++i) a += r[i].x * r[(i + 1) % n].y - r[(i + 1) % n].x * r[i].y;
    return 0.5 * a;
}

bool point_in_ring(const Ring& ring, Vec2 p) {
    bool inside = false;
    const std::size_t n = ring.size();
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
        const Vec2& a = ring[i];
        const Vec2& b = ring[j];
        if ((a.y > p.y) != (b.y > p.y)) {
            const double x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if (p.x < x) inside = !inside;
        }
    }
    return inside;
}

bool point_in_rings(const Rings& rings, Vec2 p) {
    bool inside = false;
    for (const auto& r : rings)
        if (point_in_ring(r, p)) inside = !inside;
    return inside;
}

bool point_in_polygon(const Rings& rings, Vec2 p) {
    if (rings.empty() || !point_in_ring(rings[0], p)) return false;
    for (std::size_t h = 1; h < rings.size(); ++h)
        if (point_in_ring(rings[h], p)) return false;
    return true;
}

double point_segment_distance(Vec2 p, Vec2 a, Vec2 b) {
    const double dx = b.x - a.x, dy = b.y - a.y;
    const double l2 = dx * dx + dy * dy;
    double t = l2 > 0 ? ((p.x - a.x) * dx + (p.y - a.y) * dy) / l2 : 0.0;
    t = std::clamp(t, 0.0, 1.0);
    return std::hypot(a.x + t * dx - p.x, a.y + t * dy - p.y);
}

Ring simplify_ring(const Ring& ring, double tolerance) {
    const std::size_t n = ring.size();
    if (n <= 3 || !(tolerance > 0)) return ring;
    std::size_t a = 0;
    for (std::size_t i = 1; i < n; ++i)
        if (ring[i].x < ring[a].x || (ring[i].x == ring[a].x && ring[i].y < ring[a].y)) a = i;
    std::size_t b = a;
    double far = -1;
    for (std::size_t i = 0; i < n; ++i) {
        const double d = std::hypot(ring[i].x - ring[a].x, ring[i].y - ring[a].y);
        if (d > far) { far = d; b = i; }
    }
    // The ring as a chain from anchor a around to a again: position k is vertex (a + k) mod n.
    auto at = [&](std::size_t k) -> const Vec2& { return ring[(a + k) % n]; };
    const std::size_t pos_b = (b + n - a) % n;
    auto split = [&](std::size_t i, std::size_t j) -> std::size_t {
        double worst = -1;
        std::size_t best = 0;
        for (std::size_t k = i + 1; k < j; ++k) {
            const double d = point_segment_distance(at(k), at(i), at(j));
            if (d > worst) { worst = d; best = k; }
        }
        return worst > tolerance ? best : 0;
    };
    std::vector<std::uint8_t> keep_chain(n + 1, 0);
    keep_chain[0] = keep_chain[pos_b] = keep_chain[n] = 1;
    if (pos_b > 0) {
        douglas_peucker(0, pos_b, keep_chain, split);
        douglas_peucker(pos_b, n, keep_chain, split);
    } else {
        douglas_peucker(0, n, keep_chain, split);
    }
    std::vector<std::uint8_t> keep(n, 0);
    for (std::size_t k = 0; k < n; ++k) keep[(a + k) % n] = keep_chain[k];
    for (const std::size_t v : {a, b}) {
        std::size_t p = (v + n - 1) % n, q = (v + 1) % n;
        while (!keep[p]) p = (p + n - 1) % n;
        while (!keep[q]) q = (q + 1) % n;
        if (p == q || p == v) continue;
        bool covered = true;
        for (std::size_t k = (p + 1) % n; k != q && covered; k = (k + 1) % n)
            covered = point_segment_distance(ring[k], ring[p], ring[q]) <= tolerance;
        if (covered) keep[v] = 0;
    }
    Ring out;
    for (std::size_t i = 0; i < n; ++i)
        if (keep[i]) out.push_back(ring[i]);
    return out.size() >= 3 ? out : ring;
}

}  // namespace umbra
