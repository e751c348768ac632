// Point location in the xy projection of a mesh's terrain triangles (uniform bucket grid), and the vertical error of
// a mesh at the nodes of a DEM. Private to the modeling module.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "umbra/geo/raster.hpp"
#include "umbra/base/mesh.hpp"

namespace umbra::modeling::internal {

/// Pairs of triangles (indexes) that cross, as count_self_intersections counts them (certificate.cpp); with
/// `only_with` (per triangle), only the pairs of which at least one triangle is flagged.
std::vector<std::pair<std::uint32_t, std::uint32_t>> crossing_triangle_pairs(
    const TriangleMesh& mesh, const std::vector<std::uint8_t>* only_with = nullptr);

class TerrainLocator {
public:
    explicit TerrainLocator(const TriangleMesh& mesh, SurfaceKind of = SurfaceKind::terrain) : m_mesh(mesh) {
        double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300, total = 0;
        std::size_t n = 0;
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
            if (mesh.kind[t] != of) continue;
            for (auto v : mesh.triangles[t]) {
                x0 = std::min(x0, mesh.vertices[v].x), x1 = std::max(x1, mesh.vertices[v].x);
                y0 = std::min(y0, mesh.vertices[v].y), y1 = std::max(y1, mesh.vertices[v].y);
            }
            ++n;
            total += mesh.area(t);
        }
        if (n == 0) return;
        m_x0 = x0, m_y0 = y0;
        m_cell = std::max(1e-3, 2.0 * std::sqrt(total / double(n)));
        m_nx = std::max(1, std::min(8192, int((x1 - x0) / m_cell) + 1));
        m_ny = std::max(1, std::min(8192, int((y1 - y0) / m_cell) + 1));
        m_cell = std::max((x1 - x0) / m_nx, (y1 - y0) / m_ny) * (1 + 1e-12) + 1e-9;
        std::vector<std::uint32_t> count(std::size_t(m_nx) * m_ny + 1, 0);
        auto each_cell = [&](std::size_t t, auto&& f) {
            const auto& tri = mesh.triangles[t];
            double bx0 = 1e300, by0 = 1e300, bx1 = -1e300, by1 = -1e300;
            for (auto v : tri) {
                bx0 = std::min(bx0, mesh.vertices[v].x), bx1 = std::max(bx1, mesh.vertices[v].x);
                by0 = std::min(by0, mesh.vertices[v].y), by1 = std::max(by1, mesh.vertices[v].y);
            }
            const int i0 = cx(bx0 - 1e-6), i1 = cx(bx1 + 1e-6), j0 = cy(by0 - 1e-6), j1 = cy(by1 + 1e-6);
            for (int j = j0; j <= j1; ++j)
                for (int i = i0; i <= i1; ++i) f(std::size_t(j) * m_nx + i);
        };
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
            if (mesh.kind[t] == of) each_cell(t, [&](std::size_t c) { ++count[c + 1]; });
        for (std::size_t c = 1; c < count.size(); ++c) count[c] += count[c - 1];
        m_start = count;
        m_items.resize(count.back());
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
            if (mesh.kind[t] == of)
                each_cell(t, [&](std::size_t c) { m_items[count[c]++] = std::uint32_t(t); });
    }

    /// The terrain triangle over (x, y) and the surface height there; false when none (void, building, outside).
    bool locate(double x, double y, std::uint32_t& tri, double& z) const {
        if (m_items.empty()) return false;
        const int i = cx(x), j = cy(y);
        const std::size_t c = std::size_t(j) * m_nx + i;
        const double eps = 1e-9;
        for (std::uint32_t k = m_start[c]; k < m_start[c + 1]; ++k) {
            const auto& t = m_mesh.triangles[m_items[k]];
            const Vec3 &a = m_mesh.vertices[t[0]], &b = m_mesh.vertices[t[1]], &p = m_mesh.vertices[t[2]];
            const double det = (b.x - a.x) * (p.y - a.y) - (p.x - a.x) * (b.y - a.y);
            if (!(std::abs(det) > 0)) continue;
            const double l1 = ((x - a.x) * (p.y - a.y) - (p.x - a.x) * (y - a.y)) / det;
            const double l2 = ((b.x - a.x) * (y - a.y) - (x - a.x) * (b.y - a.y)) / det;
            if (l1 >= -eps && l2 >= -eps && l1 + l2 <= 1 + eps) {
                tri = m_items[k];
                z = a.z + l1 * (b.z - a.z) + l2 * (p.z - a.z);
                return true;
            }
        }
        return false;
    }

    /// Calls f(triangle) for every triangle listed in a bucket that segment (ax, ay)–(bx, by) passes through (each
    /// bucket column the segment spans, the rows its y-range covers there, widened by 1e-6 m): every triangle the
    /// segment meets is among them, some more than once.
    template <class F>
    void for_each_on_segment(double ax, double ay, double bx, double by, F&& f) const {
        if (m_items.empty()) return;
        if (ax > bx) std::swap(ax, bx), std::swap(ay, by);
        const int i0 = cx(ax - 1e-6), i1 = cx(bx + 1e-6);
        for (int i = i0; i <= i1; ++i) {
            // The segment's y-range within the column [x0 + i·cell, x0 + (i + 1)·cell].
            const double xa = std::max(ax, m_x0 + i * m_cell), xb = std::min(bx, m_x0 + (i + 1) * m_cell);
            auto y_at = [&](double x) { return bx > ax ? ay + (by - ay) * std::clamp((x - ax) / (bx - ax), 0.0, 1.0) : ay; };
            const double ya = i0 == i1 ? ay : y_at(xa), yb = i0 == i1 ? by : y_at(xb);
            const int j0 = cy(std::min(ya, yb) - 1e-6), j1 = cy(std::max(ya, yb) + 1e-6);
            for (int j = j0; j <= j1; ++j) {
                const std::size_t c = std::size_t(j) * m_nx + i;
                for (std::uint32_t k = m_start[c]; k < m_start[c + 1]; ++k) f(m_items[k]);
            }
        }
    }
    const TriangleMesh& mesh() const { return m_mesh; }

private:
    int cx(double x) const { return std::clamp(int(std::floor((x - m_x0) / m_cell)), 0, m_nx - 1); }
    int cy(double y) const { return std::clamp(int(std::floor((y - m_y0) / m_cell)), 0, m_ny - 1); }
    const TriangleMesh& m_mesh;
    double m_x0 = 0, m_y0 = 0, m_cell = 1;
    int m_nx = 1, m_ny = 1;
    std::vector<std::uint32_t> m_start, m_items;
};

}  // namespace umbra::modeling::internal
