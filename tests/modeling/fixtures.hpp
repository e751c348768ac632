// Small in-memory grids and footprints for the modeling tests.
#pragma once
#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "umbra/base/mesh.hpp"
#include "umbra/geo/footprints.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/terrain.hpp"

namespace umbra::test {

/// A cols×rows grid whose node (c, r) lies at local (x0 + c·dx, y0 − r·dy) once `origin_of(grid)` is subtracted;
/// heights from f(local x, local y).
inline geo::ElevationGrid make_grid(int cols, int rows, double dx, double dy,
                                    const std::function<double(double, double)>& f,
                                    const std::vector<std::pair<int, int>>& voids = {}) {
    geo::ElevationGrid g;
    g.cols = cols, g.rows = rows, g.cell_dx = dx, g.cell_dy = dy;
    g.origin_x = 320000.0, g.origin_y = 130000.0;
    g.height_m.resize(std::size_t(cols) * rows);
    g.valid.assign(std::size_t(cols) * rows, 1);
    for (int r = 0; r < rows; ++r)
        for (int c = 0; c < cols; ++c) g.height_m[g.index(c, r)] = f(c * dx, -(r * dy));
    for (const auto& v : voids) {
        // A fixture bug, not an input: a void outside the grid would write past the mask.
        if (v.first < 0 || v.first >= cols || v.second < 0 || v.second >= rows)
            throw std::out_of_range("make_grid: void cell (" + std::to_string(v.first) + ", " +
                                    std::to_string(v.second) + ") outside the " + std::to_string(cols) + " x " +
                                    std::to_string(rows) + " grid");
        g.valid[g.index(v.first, v.second)] = 0;
    }
    g.source = "test grid";
    return g;
}

/// The scene origin that puts node (0, 0) at local (0, 0): the grid's local y then runs 0, −dy, −2dy, …
inline Vec3 origin_of(const geo::ElevationGrid& g) { return Vec3{g.node_x(0), g.node_y(0), 0}; }

/// A grid with its scene origin (origin_of) and its faceted terrain (facet_grid): what join_buildings takes.
struct GridScene {
    geo::ElevationGrid grid;
    Vec3 origin;
    modeling::TerrainMesh terrain;
};

/// make_grid(cols, rows, dx, dy, f, voids), faceted with the origin at node (0, 0).
inline GridScene grid_scene(int cols, int rows, double dx, double dy, const std::function<double(double, double)>& f,
                            const std::vector<std::pair<int, int>>& voids = {}) {
    GridScene s;
    s.grid = make_grid(cols, rows, dx, dy, f, voids);
    s.origin = origin_of(s.grid);
    s.terrain = modeling::facet_grid(s.grid, s.origin);
    return s;
}

/// Footprints (scene CRS) joined to the scene's terrain; a bad footprint throws unless `fail_on_bad_building` is false.
inline modeling::JoinResult join(const GridScene& s, const std::vector<geo::Footprint>& footprints,
                                 const modeling::JoinOptions& options = {}, bool fail_on_bad_building = true) {
    return modeling::join_buildings(s.terrain, s.grid, footprints, options, fail_on_bad_building);
}

/// A footprint given in local coordinates (converted to scene CRS with `origin`).
inline geo::Footprint footprint(const std::string& id, const std::vector<std::vector<Vec2>>& local_rings,
                                double height_m, const Vec3& origin) {
    geo::Footprint f;
    f.id = id;
    f.height_m = height_m;
    for (const auto& r : local_rings) {
        geo::Ring ring;
        for (const auto& p : r) ring.push_back(Vec2{p.x + origin.x, p.y + origin.y});
        f.rings.push_back(ring);
    }
    return f;
}

inline std::vector<Vec2> rect(double x0, double y0, double x1, double y1, bool ccw = true) {
    std::vector<Vec2> r{{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
    if (!ccw) r = {{x0, y0}, {x0, y1}, {x1, y1}, {x1, y0}};
    return r;
}

inline double ring_area(const std::vector<Vec2>& r) {
    double a = 0;
    for (std::size_t i = 0; i < r.size(); ++i) a += r[i].x * r[(i + 1) % r.size()].y - r[(i + 1) % r.size()].x * r[i].y;
    return 0.5 * a;
}

inline bool in_ring(Vec2 p, const std::vector<Vec2>& r) {
    bool inside = false;
    for (std::size_t i = 0, j = r.size() - 1; i < r.size(); j = i++)
        if ((r[i].y > p.y) != (r[j].y > p.y) &&
            p.x < r[j].x + (p.y - r[j].y) * (r[i].x - r[j].x) / (r[i].y - r[j].y))
            inside = !inside;
    return inside;
}

inline bool in_polygon(Vec2 p, const std::vector<std::vector<Vec2>>& rings) {
    if (!in_ring(p, rings[0])) return false;
    for (std::size_t h = 1; h < rings.size(); ++h)
        if (in_ring(p, rings[h])) return false;
    return true;
}

/// Area of the triangles of one kind, projected on the xy plane when `projected`.
inline double kind_area(const TriangleMesh& m, SurfaceKind kind, bool projected) {
    double a = 0;
    for (std::size_t t = 0; t < m.triangles.size(); ++t) {
        if (m.kind[t] != kind) continue;
        if (!projected) {
            a += m.area(t);
            continue;
        }
        const auto& tri = m.triangles[t];
        const Vec3 e1 = m.vertices[tri[1]] - m.vertices[tri[0]], e2 = m.vertices[tri[2]] - m.vertices[tri[0]];
        a += 0.5 * (e1.x * e2.y - e1.y * e2.x);
    }
    return a;
}

inline Vec2 centroid_xy(const TriangleMesh& m, std::size_t t) {
    const auto& tri = m.triangles[t];
    return Vec2{(m.vertices[tri[0]].x + m.vertices[tri[1]].x + m.vertices[tri[2]].x) / 3.0,
                (m.vertices[tri[0]].y + m.vertices[tri[1]].y + m.vertices[tri[2]].y) / 3.0};
}

/// Parameters t in [0, 1] where the segment p→q crosses triangles of `m` (Möller–Trumbore; triangles parallel to the
/// segment skipped), sorted. A brute-force scan for ray-leak tests.
inline std::vector<double> segment_crossings(const TriangleMesh& m, const Vec3& p, const Vec3& q) {
    std::vector<double> ts;
    const Vec3 d = q - p;
    for (const auto& tri : m.triangles) {
        const Vec3 a = m.vertices[tri[0]], e1 = m.vertices[tri[1]] - a, e2 = m.vertices[tri[2]] - a;
        const Vec3 h = cross(d, e2);
        const double det = dot(e1, h);
        if (std::abs(det) < 1e-15) continue;
        const Vec3 s = p - a;
        const double u = dot(s, h) / det;
        if (u < 0 || u > 1) continue;
        const Vec3 qv = cross(s, e1);
        const double v = dot(d, qv) / det;
        if (v < 0 || u + v > 1) continue;
        const double t = dot(e2, qv) / det;
        if (t >= 0 && t <= 1) ts.push_back(t);
    }
    std::sort(ts.begin(), ts.end());
    return ts;
}

}  // namespace umbra::test
