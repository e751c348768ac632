// Greedy-insertion TIN (Garland & Heckbert 1995): the baseline the decimation is compared with in bench/scene.
// CGAL Delaunay triangulation in grid index space (exact coordinates), one candidate (worst node) per face in a heap.
#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <algorithm>
#include <cmath>
#include <queue>
#include <sstream>

#include "umbra/base/error.hpp"
#include "umbra/modeling/decimate.hpp"

namespace umbra::modeling {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<std::uint32_t, K>;
using Fb = CGAL::Triangulation_face_base_with_info_2<std::uint64_t, K>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using Dt = CGAL::Delaunay_triangulation_2<K, Tds>;

struct Entry {
    double err;
    std::uint32_t node;
    Dt::Vertex_handle v[3];
    bool operator<(const Entry& o) const { return err < o.err; }
};

}  // namespace

TriangleMesh greedy_insertion_tin(const geo::ElevationGrid& g, const Vec3& origin, double max_err) {
    if (g.void_count() != 0)
        throw InputError(g.source, "greedy-insertion TIN needs a grid without NoData (" + std::to_string(g.void_count()) +
                                       " NoData nodes)");
    if (!(max_err > 0)) throw InputError(g.source, "greedy-insertion TIN: max_vertical_error_m must be > 0");
    Dt dt;
    auto h = [&](std::uint32_t n) { return g.height_m[n]; };
    auto insert = [&](int c, int r, Dt::Face_handle hint) {
        Dt::Vertex_handle v = dt.insert(K::Point_2(c, r), hint);
        v->info() = std::uint32_t(g.index(c, r));
        return v;
    };
    insert(0, 0, {});
    insert(g.cols - 1, 0, {});
    insert(g.cols - 1, g.rows - 1, {});
    insert(0, g.rows - 1, {});
    std::priority_queue<Entry> heap;
    auto scan = [&](Dt::Face_handle f) {
        if (dt.is_infinite(f)) return;
        double px[3], py[3], pz[3];
        for (int k = 0; k < 3; ++k) {
            px[k] = f->vertex(k)->point().x(), py[k] = f->vertex(k)->point().y(), pz[k] = h(f->vertex(k)->info());
        }
        const double det = (px[1] - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (py[1] - py[0]);
        if (det == 0) return;
        const int c0 = int(std::min({px[0], px[1], px[2]})), c1 = int(std::max({px[0], px[1], px[2]}));
        const int r0 = int(std::min({py[0], py[1], py[2]})), r1 = int(std::max({py[0], py[1], py[2]}));
        double worst = -1;
        std::uint32_t at = 0;
        for (int r = r0; r <= r1; ++r)
            for (int c = c0; c <= c1; ++c) {
                const double l1 = ((c - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (r - py[0])) / det;
                const double l2 = ((px[1] - px[0]) * (r - py[0]) - (c - px[0]) * (py[1] - py[0])) / det;
                if (l1 < -1e-12 || l2 < -1e-12 || l1 + l2 > 1 + 1e-12) continue;
                const std::uint32_t n = std::uint32_t(g.index(c, r));
                const double z = pz[0] + l1 * (pz[1] - pz[0]) + l2 * (pz[2] - pz[0]);
                const double e = std::abs(z - h(n));
                if (e > worst) worst = e, at = n;
            }
        if (worst > max_err) heap.push(Entry{worst, at, {f->vertex(0), f->vertex(1), f->vertex(2)}});
    };
    for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) scan(f);
    while (!heap.empty()) {
        const Entry e = heap.top();
        heap.pop();
        Dt::Face_handle f;
        if (!dt.is_face(e.v[0], e.v[1], e.v[2], f)) continue;  // stale: the face was split since
        const int c = int(e.node % std::uint32_t(g.cols)), r = int(e.node / std::uint32_t(g.cols));
        Dt::Vertex_handle v = insert(c, r, f);
        // Delaunay insertion re-triangulates exactly the star of the new vertex.
        Dt::Face_circulator fc = dt.incident_faces(v), done = fc;
        do {
            scan(fc);
        } while (++fc != done);
    }
    TriangleMesh out;
    out.origin = origin;
    std::vector<std::int64_t> remap(g.height_m.size(), -1);
    for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
        std::array<std::uint32_t, 3> t{};
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t n = f->vertex(k)->info();
            if (remap[n] < 0) {
                remap[n] = std::int64_t(out.vertices.size());
                const int c = int(n % std::uint32_t(g.cols)), r = int(n / std::uint32_t(g.cols));
                out.vertices.push_back(Vec3{g.node_x(c) - origin.x, g.node_y(r) - origin.y, g.height_m[n]});
            }
            t[k] = std::uint32_t(remap[n]);
        }
        std::swap(t[1], t[2]);  // CCW in (col, row) is clockwise seen from above (rows run south)
        out.triangles.push_back(t);
    }
    out.kind.assign(out.triangles.size(), SurfaceKind::terrain);
    out.building.assign(out.triangles.size(), -1);
    return out;
}

}  // namespace umbra::modeling
