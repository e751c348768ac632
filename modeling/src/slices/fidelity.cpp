// A reconstructed surface against the voxels it was traced from: volumes, per-slice sections, and the distances
// between the mesh and the voxel boundary (uniform grids, nearest item by rings of cells).
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include "umbra/base/error.hpp"
#include "umbra/modeling/slices_volume.hpp"

namespace umbra::modeling {
namespace {

/// Axis-aligned box (a voxel face: one extent is zero).
struct Box3 {
    Vec3 lo, hi;
};

double point_box_distance(const Vec3& p, const Box3& b) {
    const double dx = std::max({b.lo.x - p.x, 0.0, p.x - b.hi.x});
    const double dy = std::max({b.lo.y - p.y, 0.0, p.y - b.hi.y});
    const double dz = std::max({b.lo.z - p.z, 0.0, p.z - b.hi.z});
    return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// Ericson, Real-Time Collision Detection (2005) §5.1.5: closest point of a triangle.
double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = dot(ab, ap), d2 = dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return norm(p - a);
    const Vec3 bp = p - b;
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return norm(p - b);
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return norm(p - (a + ab * (d1 / (d1 - d3))));
    const Vec3 cp = p - c;
    const double d5 = dot(ab, cp), d6 = dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return norm(p - c);
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return norm(p - (a + ac * (d2 / (d2 - d6))));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
        return norm(p - (b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))));
    const double denom = 1 / (va + vb + vc);
    return norm(p - (a + ab * (vb * denom) + ac * (vc * denom)));
}

/// Items binned by their bounding boxes; nearest(p) visits rings of cells around p's cell until no unseen item can
/// be nearer than the best found (an item first met in ring r + 1 lies at least r cells away).
class NearestGrid {
public:
    NearestGrid(const std::vector<Box3>& bounds, double cell, std::function<double(std::size_t, const Vec3&)> dist)
        : m_dist(std::move(dist)), m_cell(cell), m_stamp(bounds.size(), 0) {
        m_lo = {1e300, 1e300, 1e300};
        Vec3 hi{-1e300, -1e300, -1e300};
        for (const auto& b : bounds) {
            m_lo = {std::min(m_lo.x, b.lo.x), std::min(m_lo.y, b.lo.y), std::min(m_lo.z, b.lo.z)};
            hi = {std::max(hi.x, b.hi.x), std::max(hi.y, b.hi.y), std::max(hi.z, b.hi.z)};
        }
        for (int a = 0; a < 3; ++a) m_n[a] = std::max(1L, static_cast<long>(((&hi.x)[a] - (&m_lo.x)[a]) / cell) + 1);
        m_cells.resize(static_cast<std::size_t>(m_n[0] * m_n[1] * m_n[2]));
        for (std::size_t i = 0; i < bounds.size(); ++i) {
            const auto a = index(bounds[i].lo), b = index(bounds[i].hi);
            for (long z = a[2]; z <= b[2]; ++z)
                for (long y = a[1]; y <= b[1]; ++y)
                    for (long x = a[0]; x <= b[0]; ++x) m_cells[flat(x, y, z)].push_back(i);
        }
    }
    double nearest(const Vec3& p) {
        ++m_query;
        const auto c = index(p);
        double best = std::numeric_limits<double>::infinity();
        const long rmax = std::max({m_n[0], m_n[1], m_n[2]});
        for (long r = 0; r <= rmax; ++r) {
            for (long z = c[2] - r; z <= c[2] + r; ++z)
                for (long y = c[1] - r; y <= c[1] + r; ++y)
                    for (long x = c[0] - r; x <= c[0] + r; ++x) {
                        if (std::max({std::abs(x - c[0]), std::abs(y - c[1]), std::abs(z - c[2])}) != r) continue;
                        if (x < 0 || y < 0 || z < 0 || x >= m_n[0] || y >= m_n[1] || z >= m_n[2]) continue;
                        for (auto i : m_cells[flat(x, y, z)]) {
                            if (m_stamp[i] == m_query) continue;
                            m_stamp[i] = m_query;
                            best = std::min(best, m_dist(i, p));
                        }
                    }
            // p may lie outside the grid: its distance to the grid box counts too (a lower bound on the rest).
            if (best <= r * m_cell) break;
        }
        return best;
    }

private:
    std::array<long, 3> index(const Vec3& p) const {
        std::array<long, 3> r{};
        for (int a = 0; a < 3; ++a)
            r[a] = std::clamp(static_cast<long>(std::floor(((&p.x)[a] - (&m_lo.x)[a]) / m_cell)), 0L, m_n[a] - 1);
        return r;
    }
    std::size_t flat(long x, long y, long z) const { return static_cast<std::size_t>((z * m_n[1] + y) * m_n[0] + x); }
    std::function<double(std::size_t, const Vec3&)> m_dist;
    double m_cell;
    Vec3 m_lo;
    std::array<long, 3> m_n{};
    std::vector<std::vector<std::size_t>> m_cells;
    std::vector<std::size_t> m_stamp;
    std::size_t m_query = 0;
};

}  // namespace

double mesh_volume(const TriangleMesh& mesh) {
    if (mesh.vertices.empty()) return 0;
    const Vec3 o = mesh.vertices[0];
    double v = 0;
    for (const auto& t : mesh.triangles)
        v += dot(mesh.vertices[t[0]] - o, cross(mesh.vertices[t[1]] - o, mesh.vertices[t[2]] - o)) / 6;
    return v;
}

StackFidelity measure_fidelity(const TriangleMesh& mesh, const ContourStack& stack, const LabelVolume& volume,
                               const LabelTraceOptions& options) {
    StackFidelity f;
    const double sx = volume.spacing[0], sy = volume.spacing[1], H = volume.spacing[2] * options.slice_step;
    f.voxel_diagonal = std::sqrt(sx * sx + sy * sy + H * H);
    std::vector<std::int32_t> wanted = options.labels;
    std::sort(wanted.begin(), wanted.end());
    const int nx = volume.size[0], ny = volume.size[1];
    std::vector<int> ks;
    for (int k = options.first_slice; k < volume.size[2]; k += options.slice_step) ks.push_back(k);
    auto in = [&](int i, int j, int t) {
        if (i < 0 || j < 0 || i >= nx || j >= ny || t < 0 || t >= static_cast<int>(ks.size())) return false;
        return std::binary_search(wanted.begin(), wanted.end(), volume.at(i, j, ks[t]));
    };
    // Voxel boundary faces, each traced voxel a slab H thick about its slice.
    std::vector<Box3> faces;
    std::size_t count = 0;
    const Vec3 o = options.offset;
    for (int t = 0; t < static_cast<int>(ks.size()); ++t) {
        const double zc = ks[t] * volume.spacing[2] + o.z;
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i) {
                if (!in(i, j, t)) continue;
                ++count;
                const double x0 = (i - 0.5) * sx + o.x, x1 = (i + 0.5) * sx + o.x;
                const double y0 = (j - 0.5) * sy + o.y, y1 = (j + 0.5) * sy + o.y;
                const double z0 = zc - 0.5 * H, z1 = zc + 0.5 * H;
                if (!in(i - 1, j, t)) faces.push_back({{x0, y0, z0}, {x0, y1, z1}});
                if (!in(i + 1, j, t)) faces.push_back({{x1, y0, z0}, {x1, y1, z1}});
                if (!in(i, j - 1, t)) faces.push_back({{x0, y0, z0}, {x1, y0, z1}});
                if (!in(i, j + 1, t)) faces.push_back({{x0, y1, z0}, {x1, y1, z1}});
                if (!in(i, j, t - 1)) faces.push_back({{x0, y0, z0}, {x1, y1, z0}});
                if (!in(i, j, t + 1)) faces.push_back({{x0, y0, z1}, {x1, y1, z1}});
            }
    }
    f.voxel_volume = static_cast<double>(count) * sx * sy * H;
    f.mesh_volume = mesh_volume(mesh);
    f.volume_error = f.voxel_volume > 0 ? (f.mesh_volume - f.voxel_volume) / f.voxel_volume : 0;
    // Sections just above each slice plane (a vertex on the plane counts as above it) vs the contours' region.
    std::vector<double> errors;
    for (const auto& s : stack.slices) {
        Slice copy = s;
        orient_and_nest(copy, stack.source + ": fidelity");
        Rings input;
        for (const auto& c : copy.contours) input.push_back(c.points);
        const double a = region_area(input);
        if (!(a > 0)) continue;
        f.contour_volume += a * H;
        Rings cut = slice_mesh(mesh, s.z - mesh.origin.z);
        for (auto& r : cut)
            for (auto& p : r) p = {p.x + mesh.origin.x, p.y + mesh.origin.y};
        errors.push_back(std::abs(region_area(cut) - a) / a);
    }
    f.area_slices = errors.size();
    f.contour_volume_error = f.contour_volume > 0 ? (f.mesh_volume - f.contour_volume) / f.contour_volume : 0;
    if (!errors.empty()) {
        std::sort(errors.begin(), errors.end());
        const std::size_t m = errors.size();
        f.area_error_median = m % 2 ? errors[m / 2] : 0.5 * (errors[m / 2 - 1] + errors[m / 2]);
        f.area_error_max = errors.back();
    }
    if (faces.empty() || mesh.triangles.empty()) return f;
    // Distances, both ways.
    std::vector<Vec3> mv(mesh.vertices.size());
    for (std::size_t i = 0; i < mv.size(); ++i) mv[i] = mesh.vertices[i] + mesh.origin;
    std::vector<Box3> tri_bounds;
    tri_bounds.reserve(mesh.triangles.size());
    for (const auto& t : mesh.triangles) {
        const Vec3 &a = mv[t[0]], &b = mv[t[1]], &c = mv[t[2]];
        tri_bounds.push_back({{std::min({a.x, b.x, c.x}), std::min({a.y, b.y, c.y}), std::min({a.z, b.z, c.z})},
                              {std::max({a.x, b.x, c.x}), std::max({a.y, b.y, c.y}), std::max({a.z, b.z, c.z})}});
    }
    const double cell = std::max({sx, sy, H});
    NearestGrid face_grid(faces, cell, [&](std::size_t i, const Vec3& p) { return point_box_distance(p, faces[i]); });
    NearestGrid tri_grid(tri_bounds, cell, [&](std::size_t i, const Vec3& p) {
        const auto& t = mesh.triangles[i];
        return point_triangle_distance(p, mv[t[0]], mv[t[1]], mv[t[2]]);
    });
    double sum_a = 0, max_a = 0;
    std::size_t n_a = 0;
    auto sample_mesh = [&](const Vec3& p) {
        const double d = face_grid.nearest(p);
        sum_a += d;
        if (d > max_a) { max_a = d; f.mesh_to_voxels_at = p; }
        ++n_a;
    };
    for (const auto& p : mv) sample_mesh(p);
    for (const auto& t : mesh.triangles) sample_mesh((mv[t[0]] + mv[t[1]] + mv[t[2]]) / 3.0);
    double sum_b = 0, max_b = 0;
    std::size_t n_b = 0;
    for (const auto& b : faces) {
        const Vec3 c = (b.lo + b.hi) * 0.5;
        for (const Vec3& p : {c, b.lo, b.hi}) {
            const double d = tri_grid.nearest(p);
            sum_b += d;
            if (d > max_b) { max_b = d; f.voxels_to_mesh_at = p; }
            ++n_b;
        }
    }
    f.mesh_to_voxels = max_a / f.voxel_diagonal;
    f.voxels_to_mesh = max_b / f.voxel_diagonal;
    f.hausdorff = std::max(f.mesh_to_voxels, f.voxels_to_mesh);
    f.mean_distance = 0.5 * (sum_a / n_a + sum_b / n_b) / f.voxel_diagonal;
    return f;
}

}  // namespace umbra::modeling
