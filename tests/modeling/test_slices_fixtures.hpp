// Slice stacks cut from analytic solids (marching squares on an implicit function), distances to the analytic
// surfaces, and mesh measures for the slice-reconstruction tests.
#pragma once
#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "umbra/modeling/slices.hpp"

namespace umbra::test {

using Implicit = std::function<double(double, double, double)>;  ///< < 0 inside

/// Contours of {f(x, y, z) < 0} in the plane z: marching squares on an n×n grid over [-half, half]², saddles split
/// by the cell centre value. The grid is offset by an irrational fraction so that no node lies on the surface.
inline modeling::Slice slice_implicit(const Implicit& f, double z, double half, int n) {
    const double h = 2 * half / n;
    const double off = 0.000123 * h * std::sqrt(2.0);
    auto X = [&](int i) { return -half + i * h + off; };
    std::vector<double> v((n + 1) * (n + 1));
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
            double x = f(X(i), X(j), z);
            if (x == 0) x = 1e-12;
            v[j * (n + 1) + i] = x;
        }
    auto val = [&](int i, int j) { return v[j * (n + 1) + i]; };
    // Edge ids: horizontal (i,j)-(i+1,j) = 2k, vertical (i,j)-(i,j+1) = 2k+1, k = j(n+1)+i.
    auto H = [&](int i, int j) { return 2 * (j * (n + 1) + i); };
    auto V = [&](int i, int j) { return 2 * (j * (n + 1) + i) + 1; };
    std::map<int, std::vector<int>> adj;
    auto link = [&](int a, int b) { adj[a].push_back(b); adj[b].push_back(a); };
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const bool b0 = val(i, j) < 0, b1 = val(i + 1, j) < 0, b2 = val(i + 1, j + 1) < 0, b3 = val(i, j + 1) < 0;
            const int e[4] = {H(i, j), V(i + 1, j), H(i, j + 1), V(i, j)};
            const bool b[4] = {b0, b1, b2, b3};
            std::vector<int> cut;
            for (int k = 0; k < 4; ++k)
                if (b[k] != b[(k + 1) % 4]) cut.push_back(k);
            if (cut.size() == 2) link(e[cut[0]], e[cut[1]]);
            else if (cut.size() == 4) {
                const bool centre = (val(i, j) + val(i + 1, j) + val(i + 1, j + 1) + val(i, j + 1)) / 4 < 0;
                if (centre == b0) { link(e[0], e[1]); link(e[2], e[3]); }
                else { link(e[3], e[0]); link(e[1], e[2]); }
            }
        }
    auto point = [&](int id) {
        const int k = id / 2;
        const int i = k % (n + 1), j = k / (n + 1);
        const int i2 = id % 2 == 0 ? i + 1 : i, j2 = id % 2 == 0 ? j : j + 1;
        const double f0 = val(i, j), f1 = val(i2, j2);
        const double t = f0 / (f0 - f1);
        return Vec2{X(i) + t * (X(i2) - X(i)), X(j) + t * (X(j2) - X(j))};
    };
    modeling::Slice s;
    s.z = z;
    std::map<int, bool> used;
    for (const auto& [start, nb] : adj) {
        if (used[start]) continue;
        modeling::Contour c;
        int prev = -1, cur = start;
        while (!used[cur]) {
            used[cur] = true;
            c.points.push_back(point(cur));
            const auto& l = adj[cur];
            const int next = l[0] != prev ? l[0] : l[1];
            prev = cur;
            cur = next;
        }
        c.id = "z" + std::to_string(z) + "c" + std::to_string(s.contours.size());
        if (c.points.size() >= 3) s.contours.push_back(std::move(c));
    }
    return s;
}

/// Slices at z0 + (k + 0.5)·h, k = 0..count−1 (h = (z1 − z0)/count), keeping non-empty ones.
inline modeling::ContourStack stack_implicit(const std::string& name, const Implicit& f, double z0, double z1,
                                             int count, double half, int n) {
    modeling::ContourStack st;
    st.name = name;
    st.source = "analytic:" + name;
    const double h = (z1 - z0) / count;
    for (int k = 0; k < count; ++k) {
        auto s = slice_implicit(f, z0 + (k + 0.5) * h, half, n);
        if (!s.contours.empty()) st.slices.push_back(std::move(s));
    }
    return st;
}

inline double sphere_sdf(double x, double y, double z, double cx, double cy, double cz, double r) {
    return std::sqrt((x - cx) * (x - cx) + (y - cy) * (y - cy) + (z - cz) * (z - cz)) - r;
}
/// Torus about the z axis through (cx, cy, cz): exact signed distance.
inline double torus_sdf(double x, double y, double z, double cx, double cy, double cz, double R, double r) {
    const double rho = std::hypot(x - cx, y - cy);
    return std::hypot(rho - R, z - cz) - r;
}

inline double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    // Ericson, Real-Time Collision Detection §5.1.5.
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

/// Max over mesh samples (vertices, edge midpoints, centroids) of |sdf|: the mesh -> surface half of Hausdorff.
inline double mesh_to_surface(const TriangleMesh& m, const Implicit& sdf) {
    double worst = 0;
    for (const auto& t : m.triangles) {
        const Vec3 a = m.vertices[t[0]], b = m.vertices[t[1]], c = m.vertices[t[2]];
        for (const Vec3& p : {a, (a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5, (a + b + c) / 3.0})
            worst = std::max(worst, std::abs(sdf(p.x, p.y, p.z)));
    }
    return worst;
}

/// Max over surface samples of the distance to the mesh: the surface -> mesh half of Hausdorff.
inline double surface_to_mesh(const TriangleMesh& m, const std::vector<Vec3>& samples) {
    double worst = 0;
    for (const auto& p : samples) {
        double best = 1e300;
        for (const auto& t : m.triangles)
            best = std::min(best, point_triangle_distance(p, m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]));
        worst = std::max(worst, best);
    }
    return worst;
}

inline double longest_edge(const TriangleMesh& m) {
    double l = 0;
    for (const auto& t : m.triangles)
        for (int k = 0; k < 3; ++k) l = std::max(l, norm(m.vertices[t[k]] - m.vertices[t[(k + 1) % 3]]));
    return l;
}

inline double surface_area(const TriangleMesh& m) {
    double a = 0;
    for (std::size_t t = 0; t < m.triangles.size(); ++t) a += m.area(t);
    return a;
}

/// Enclosed volume (divergence theorem; positive for an outward-oriented closed mesh).
inline double volume(const TriangleMesh& m) {
    double v = 0;
    for (const auto& t : m.triangles) v += dot(m.vertices[t[0]], cross(m.vertices[t[1]], m.vertices[t[2]])) / 6;
    return v;
}

/// Symmetric difference area between the input region of a slice and the section of the mesh just above it,
/// relative to the input area.
inline double reslice_error(const TriangleMesh& m, modeling::Slice s, double dz) {
    modeling::orient_and_nest(s, "reslice");
    modeling::Rings input;
    for (const auto& c : s.contours) input.push_back(c.points);
    auto cut = modeling::slice_mesh(m, s.z + dz);
    const double a = modeling::region_area(input), b = modeling::region_area(cut);
    const double both = modeling::region_intersection_area(input, cut);
    return (a + b - 2 * both) / a;
}

}  // namespace umbra::test
