// Exact vertical distance between two piecewise-linear terrains (see internal/surface_error.hpp).
#include "internal/surface_error.hpp"

#include <algorithm>
#include <cmath>

#include "umbra/base/parallel.hpp"

namespace umbra::modeling::internal {

SegmentError segment_vertical_error(const TerrainLocator& raw, const Vec3& A, const Vec3& B, double stop_above) {
    SegmentError w;
    const TriangleMesh& m = raw.mesh();
    const double dx = B.x - A.x, dy = B.y - A.y;
    bool stop = false;
    raw.for_each_on_segment(A.x, A.y, B.x, B.y, [&](std::uint32_t t) {
        if (stop) return;
        const auto& tri = m.triangles[t];
        const Vec3* p[3] = {&m.vertices[tri[0]], &m.vertices[tri[1]], &m.vertices[tri[2]]};
        const double det = (p[1]->x - p[0]->x) * (p[2]->y - p[0]->y) - (p[2]->x - p[0]->x) * (p[1]->y - p[0]->y);
        if (!(std::abs(det) > 0)) return;
        const double s = det > 0 ? 1.0 : -1.0;
        // Clip the segment to the triangle (Cyrus–Beck): inside every edge's half-plane, to 1e-9 m, so a segment
        // along a raw edge or through a raw vertex is seen there.
        double lo = 0, hi = 1;
        int elo = -1, ehi = -1;
        for (int k = 0; k < 3; ++k) {
            const Vec3 &u = *p[k], &v = *p[(k + 1) % 3];
            const double ex = v.x - u.x, ey = v.y - u.y;
            const double g0 = s * (ex * (A.y - u.y) - ey * (A.x - u.x)) + 1e-9 * std::hypot(ex, ey);
            const double g1 = s * (ex * dy - ey * dx);
            if (g1 == 0) {
                if (g0 < 0) return;
                continue;
            }
            const double tk = -g0 / g1;
            if (g1 > 0) {
                if (tk > lo) lo = tk, elo = k;
            } else if (tk < hi) {
                hi = tk, ehi = k;
            }
        }
        if (lo > hi) return;
        // The raw triangle's plane: z = p0.z + gx (x − p0.x) + gy (y − p0.y).
        const Vec3 &a = *p[0], &b = *p[1], &c = *p[2];
        const double gx = ((c.y - a.y) * (b.z - a.z) - (b.y - a.y) * (c.z - a.z)) / det;
        const double gy = ((b.x - a.x) * (c.z - a.z) - (c.x - a.x) * (b.z - a.z)) / det;
        auto eval = [&](double tt, int e) {
            const double x = A.x + tt * dx, y = A.y + tt * dy;
            const double err = std::abs(a.z + gx * (x - a.x) + gy * (y - a.y) - (A.z + tt * (B.z - A.z)));
            if (err > w.err) {
                w.err = err, w.t = tt;
                w.a = e >= 0 ? tri[e] : ~0u, w.b = e >= 0 ? tri[(e + 1) % 3] : ~0u;
            }
            if (err > stop_above) stop = true;
        };
        eval(lo, elo);
        eval(hi, ehi);
    });
    return w;
}

SurfaceError surface_vertical_error(const TriangleMesh& scene, const TriangleMesh& raw, int threads,
                                    std::vector<double>* per_triangle) {
    SurfaceError out;
    const TerrainLocator in_scene(scene), in_raw(raw);
    std::vector<std::uint8_t> terrain_vertex(raw.vertices.size(), 0);
    for (std::size_t t = 0; t < raw.triangles.size(); ++t)
        if (raw.kind[t] == SurfaceKind::terrain)
            for (auto v : raw.triangles[t]) terrain_vertex[v] = 1;
    std::vector<std::uint32_t> verts;
    for (std::uint32_t v = 0; v < raw.vertices.size(); ++v)
        if (terrain_vertex[v]) verts.push_back(v);
    // Raw vertices: the scene's height over each (both frames are local to their origins).
    const Vec3 shift = raw.origin - scene.origin;
    std::vector<double> verr(verts.size());
    std::vector<std::uint32_t> vtri(verts.size());
    parallel_for(verts.size(), 4096, threads, [&](std::size_t i0, std::size_t i1) {
        for (std::size_t i = i0; i < i1; ++i) {
            const Vec3 p = raw.vertices[verts[i]] + shift;
            double z;
            verr[i] = in_scene.locate(p.x, p.y, vtri[i], z) ? std::abs(z - p.z) : -1;
        }
    });
    // Scene edges: walked over the raw triangles (crossings, and raw vertices on them).
    std::vector<std::uint32_t> tris;
    for (std::uint32_t t = 0; t < scene.triangles.size(); ++t)
        if (scene.kind[t] == SurfaceKind::terrain) tris.push_back(t);
    std::vector<double> terr(tris.size(), 0);
    parallel_for(tris.size(), 256, threads, [&](std::size_t i0, std::size_t i1) {
        for (std::size_t i = i0; i < i1; ++i) {
            const auto& tri = scene.triangles[tris[i]];
            for (int k = 0; k < 3; ++k) {
                const SegmentError e = segment_vertical_error(in_raw, scene.vertices[tri[k]] - shift,
                                                              scene.vertices[tri[(k + 1) % 3]] - shift);
                terr[i] = std::max(terr[i], e.err);
            }
        }
    });
    if (per_triangle) per_triangle->assign(scene.triangles.size(), 0.0);
    out.raw_vertices = verts.size();
    out.scene_edges = 3 * tris.size();
    for (std::size_t i = 0; i < verts.size(); ++i) {
        if (verr[i] < 0) {
            ++out.uncovered;
            if (out.uncovered_vertices.size() < 1000) out.uncovered_vertices.push_back(verts[i]);
            continue;
        }
        out.max_m = std::max(out.max_m, verr[i]);
        if (per_triangle) (*per_triangle)[vtri[i]] = std::max((*per_triangle)[vtri[i]], verr[i]);
    }
    for (std::size_t i = 0; i < tris.size(); ++i) {
        out.max_m = std::max(out.max_m, terr[i]);
        if (per_triangle) (*per_triangle)[tris[i]] = std::max((*per_triangle)[tris[i]], terr[i]);
    }
    return out;
}

}  // namespace umbra::modeling::internal
