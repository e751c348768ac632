// Exact vertical distance between two piecewise-linear terrains (see internal/surface_error.hpp).
#include "internal/surface_error.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include "umbra/base/error.hpp"

#include "umbra/base/parallel.hpp"

namespace umbra::modeling::internal {

SegmentError segment_vertical_error(const TerrainLocator& raw, const Vec3& A, const Vec3& B, double stop_above) {
    SegmentError w;
    const TriangleMesh& m = raw.mesh();
    const double dx = B.x - A.x, dy = B.y - A.y;
    bool stop = false;
    // A triangle listed in several buckets along the segment is evaluated once: a second evaluation gives the same
    // errors, never larger than the one kept (strictly larger replaces), so skipping it changes nothing. Per thread,
    // a small direct-mapped table of (call, triangle) keys: a collision only costs an evaluation again.
    thread_local std::array<std::uint64_t, 1024> seen{};
    thread_local std::uint64_t call = 0;
    if ((++call & 0xffffffffu) == 0) seen.fill(0), ++call;  // 2^32 calls: a key could repeat, so start afresh
    const std::uint64_t tag = (call & 0xffffffffu) << 32;
    raw.for_each_on_segment(A.x, A.y, B.x, B.y, [&](std::uint32_t t) {
        if (stop) return;
        std::uint64_t& slot = seen[(t * 2654435761u) >> 22];
        if (slot == (tag | t)) return;
        slot = tag | t;
        const auto& tri = m.triangles[t];
        const Vec3* p[3] = {&m.vertices[tri[0]], &m.vertices[tri[1]], &m.vertices[tri[2]]};
        const double det = (p[1]->x - p[0]->x) * (p[2]->y - p[0]->y) - (p[2]->x - p[0]->x) * (p[1]->y - p[0]->y);
        if (!(std::abs(det) > 0)) return;
        const double s = det > 0 ? 1.0 : -1.0;
        // Most triangles listed near the segment do not meet it. The same clipping with a tolerance no smaller than
        // 1e-9·hypot(ex, ey) (1e-9·(|ex| + |ey|)·(1 + 1e-7)) first: IEEE rounding is monotonic, so each entry bound
        // it gives is ≤ the exact one and each exit bound ≥, and when even these leave nothing the exact clipping
        // below leaves nothing either. So the triangles skipped here are the ones it would skip, without a hypot.
        {
            double lo = 0, hi = 1;
            for (int k = 0; k < 3; ++k) {
                const Vec3 &u = *p[k], &v = *p[(k + 1) % 3];
                const double ex = v.x - u.x, ey = v.y - u.y;
                const double g0 = s * (ex * (A.y - u.y) - ey * (A.x - u.x)) +
                                  1e-9 * ((std::abs(ex) + std::abs(ey)) * (1 + 1e-7));
                const double g1 = s * (ex * dy - ey * dx);
                if (g1 == 0) {
                    if (g0 < 0) return;
                    continue;
                }
                const double tk = -g0 / g1;
                if (g1 > 0) lo = std::max(lo, tk);
                else hi = std::min(hi, tk);
            }
            if (lo > hi) return;
        }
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
    SurfaceErrorState state;
    return surface_vertical_error(scene, raw, threads, state, nullptr, per_triangle);
}

SurfaceError surface_vertical_error(const TriangleMesh& scene, const TriangleMesh& raw, int threads,
                                    SurfaceErrorState& state, const SceneChange* change,
                                    std::vector<double>* per_triangle, const TerrainLocator* raw_locator,
                                    const std::vector<double>* known_edge_error) {
    SurfaceError out;
    const bool reuse = change && state.valid;
    // The scene's locator only where some raw vertex needs locating again (all of them without reuse).
    std::optional<TerrainLocator> in_scene;
    std::optional<TerrainLocator> own_raw;
    if (!raw_locator) own_raw.emplace(raw);
    const TerrainLocator& in_raw = raw_locator ? *raw_locator : *own_raw;
    if (!reuse || state.verts.empty()) {
        std::vector<std::uint8_t> terrain_vertex(raw.vertices.size(), 0);
        for (std::size_t t = 0; t < raw.triangles.size(); ++t)
            if (raw.kind[t] == SurfaceKind::terrain)
                for (auto v : raw.triangles[t]) terrain_vertex[v] = 1;
        state.verts.clear();
        for (std::uint32_t v = 0; v < raw.vertices.size(); ++v)
            if (terrain_vertex[v]) state.verts.push_back(v);
    }
    const std::vector<std::uint32_t>& verts = state.verts;
    // Raw vertices: the scene's height over each (both frames are local to their origins).
    const Vec3 shift = raw.origin - scene.origin;
    std::vector<double>& verr = state.verr;
    std::vector<std::uint32_t>& vtri = state.vtri;
    std::vector<std::uint8_t> redo;
    if (reuse) {
        redo.assign(verts.size(), 0);
        bool any = false;
        for (std::size_t i = 0; i < verts.size(); ++i) {
            const Vec3 p = raw.vertices[verts[i]] + shift;
            if (change->near_change(p.x, p.y)) {
                redo[i] = 1, any = true;
            } else if (verr[i] >= 0) {
                // Located before in a triangle away from the change: it kept its place, and is still the first.
                vtri[i] = change->new_of_old[vtri[i]];
                UMBRA_CHECK(vtri[i] != ~0u, "surface error: a raw vertex away from the change was over a changed triangle");
            }
        }
        if (any) in_scene.emplace(scene);
    } else {
        verr.assign(verts.size(), -1);
        vtri.assign(verts.size(), 0);
        in_scene.emplace(scene);
    }
    parallel_for(verts.size(), 4096, threads, [&](std::size_t i0, std::size_t i1) {
        for (std::size_t i = i0; i < i1; ++i) {
            if (reuse && !redo[i]) continue;
            const Vec3 p = raw.vertices[verts[i]] + shift;
            double z;
            verr[i] = in_scene->locate(p.x, p.y, vtri[i], z) ? std::abs(z - p.z) : -1;
        }
    });
    // Scene edges: walked over the raw triangles (crossings, and raw vertices on them); a triangle that kept its
    // place keeps its value.
    std::vector<double> terr(scene.triangles.size(), 0);
    if (reuse)
        for (std::size_t t = 0; t < change->new_of_old.size(); ++t)
            if (change->new_of_old[t] != ~0u) terr[change->new_of_old[t]] = state.terr[t];
    std::vector<std::uint32_t> tris;
    for (std::uint32_t t = 0; t < scene.triangles.size(); ++t)
        if (scene.kind[t] == SurfaceKind::terrain && (!reuse || change->fresh[t])) {
            if (known_edge_error && !std::isnan((*known_edge_error)[t])) terr[t] = (*known_edge_error)[t];
            else tris.push_back(t);
        }
    parallel_for(tris.size(), 256, threads, [&](std::size_t i0, std::size_t i1) {
        for (std::size_t i = i0; i < i1; ++i) {
            const auto& tri = scene.triangles[tris[i]];
            double e_max = 0;
            for (int k = 0; k < 3; ++k) {
                const SegmentError e = segment_vertical_error(in_raw, scene.vertices[tri[k]] - shift,
                                                              scene.vertices[tri[(k + 1) % 3]] - shift);
                e_max = std::max(e_max, e.err);
            }
            terr[tris[i]] = e_max;
        }
    });
    state.terr = std::move(terr);
    state.valid = true;
    if (per_triangle) per_triangle->assign(scene.triangles.size(), 0.0);
    out.raw_vertices = verts.size();
    std::size_t terrain_triangles = 0;
    for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) terrain_triangles += scene.kind[t] == SurfaceKind::terrain;
    out.scene_edges = 3 * terrain_triangles;
    for (std::size_t i = 0; i < verts.size(); ++i) {
        if (verr[i] < 0) {
            ++out.uncovered;
            if (out.uncovered_vertices.size() < 1000) out.uncovered_vertices.push_back(verts[i]);
            continue;
        }
        out.max_m = std::max(out.max_m, verr[i]);
        if (per_triangle) (*per_triangle)[vtri[i]] = std::max((*per_triangle)[vtri[i]], verr[i]);
    }
    // Terrain triangles in index order (others are 0 and change nothing).
    for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
        if (scene.kind[t] != SurfaceKind::terrain) continue;
        out.max_m = std::max(out.max_m, state.terr[t]);
        if (per_triangle) (*per_triangle)[t] = std::max((*per_triangle)[t], state.terr[t]);
    }
    return out;
}

}  // namespace umbra::modeling::internal
