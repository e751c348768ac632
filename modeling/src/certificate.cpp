// The scene certificate: vertical errors at DEM nodes, sampled Hausdorff distance, triangle-triangle crossings,
// slivers, terrain under buildings; JSON for summary.json.
#include "umbra/modeling/certificate.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "internal/locate.hpp"

namespace umbra::modeling {
namespace {

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection §5.1.5).
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = dot(ab, ap), d2 = dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return a;
    const Vec3 bp = p - b;
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
    const Vec3 cp = p - c;
    const double d5 = dot(ab, cp), d6 = dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    const double denom = 1 / (va + vb + vc);
    return a + ab * (vb * denom) + ac * (vc * denom);
}

struct Box {
    Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    void add(const Vec3& p) {
        lo = Vec3{std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
        hi = Vec3{std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
    }
};

// Dense uniform grid of triangle references (CSR), cell size about twice the mean edge length, at most ~16M cells.
class TriangleGrid {
public:
    explicit TriangleGrid(const TriangleMesh& m) : M(m) {
        double total = 0;
        std::size_t n = 0;
        for (std::size_t t = 0; t < m.triangles.size(); ++t)
            for (int k = 0; k < 3; ++k) {
                m_box.add(m.vertices[m.triangles[t][k]]);
                total += norm(m.vertices[m.triangles[t][(k + 1) % 3]] - m.vertices[m.triangles[t][k]]);
                ++n;
            }
        if (n == 0) return;
        h = std::max(1e-3, 2 * total / double(n));
        const Vec3 ext = m_box.hi - m_box.lo;
        for (;;) {
            nx = int(ext.x / h) + 1, ny = int(ext.y / h) + 1, nz = int(ext.z / h) + 1;
            if (double(nx) * ny * nz <= 16e6) break;
            h *= 1.5;
        }
        std::vector<std::uint32_t> count(std::size_t(nx) * ny * nz + 1, 0);
        for (int pass = 0; pass < 2; ++pass) {
            for (std::size_t t = 0; t < m.triangles.size(); ++t) {
                Box b;
                for (auto v : m.triangles[t]) b.add(m.vertices[v]);
                const int i0 = ix(b.lo.x), i1 = ix(b.hi.x), j0 = iy(b.lo.y), j1 = iy(b.hi.y), k0 = iz(b.lo.z),
                          k1 = iz(b.hi.z);
                for (int k = k0; k <= k1; ++k)
                    for (int j = j0; j <= j1; ++j)
                        for (int i = i0; i <= i1; ++i) {
                            const std::size_t c = cell(i, j, k);
                            if (pass == 0) ++count[c + 1];
                            else items[fill[c]++] = std::uint32_t(t);
                        }
            }
            if (pass == 0) {
                for (std::size_t c = 1; c < count.size(); ++c) count[c] += count[c - 1];
                start = count;
                fill.assign(count.begin(), count.end() - 1);
                items.resize(count.back());
            }
        }
        fill.clear();
        fill.shrink_to_fit();
    }

    // Distance from p to the nearest triangle (shells of cells until no nearer triangle can exist).
    double nearest(const Vec3& p) const {
        if (items.empty()) return std::numeric_limits<double>::infinity();
        const int ci = ix(p.x), cj = iy(p.y), ck = iz(p.z);
        double best2 = std::numeric_limits<double>::infinity();
        const int rmax = std::max({nx, ny, nz});
        for (int r = 0; r <= rmax; ++r) {
            for (int k = std::max(0, ck - r); k <= std::min(nz - 1, ck + r); ++k)
                for (int j = std::max(0, cj - r); j <= std::min(ny - 1, cj + r); ++j)
                    for (int i = std::max(0, ci - r); i <= std::min(nx - 1, ci + r); ++i) {
                        if (std::max({std::abs(i - ci), std::abs(j - cj), std::abs(k - ck)}) != r) continue;
                        const std::size_t c = cell(i, j, k);
                        for (std::uint32_t q = start[c]; q < start[c + 1]; ++q) {
                            const auto& t = M.triangles[items[q]];
                            const Vec3 d = p - closest_on_triangle(p, M.vertices[t[0]], M.vertices[t[1]], M.vertices[t[2]]);
                            best2 = std::min(best2, dot(d, d));
                        }
                    }
            // Cells more than r away (per axis) lie at least r·h from p, inside the grid or outside it.
            if (std::sqrt(best2) <= r * h) break;
        }
        return std::sqrt(best2);
    }

    template <class F>
    void for_each_cell(F&& f) const {
        for (std::size_t c = 0; c + 1 < start.size(); ++c)
            if (start[c + 1] > start[c]) f(&items[start[c]], &items[start[c + 1]], c);
    }
    int ix(double x) const { return std::clamp(int((x - m_box.lo.x) / h), 0, nx - 1); }
    int iy(double y) const { return std::clamp(int((y - m_box.lo.y) / h), 0, ny - 1); }
    int iz(double z) const { return std::clamp(int((z - m_box.lo.z) / h), 0, nz - 1); }
    std::size_t cell(int i, int j, int k) const { return (std::size_t(k) * ny + j) * nx + i; }
    double h = 1;
    int nx = 1, ny = 1, nz = 1;

private:
    const TriangleMesh& M;
    Box m_box;
    std::vector<std::uint32_t> start, items, fill;
};

// Samples of a surface: vertices, edge midpoints, and a barycentric lattice of spacing ≤ `spacing` per triangle.
template <class F>
void for_each_sample(const TriangleMesh& m, double spacing, F&& f) {
    for (const auto& v : m.vertices) f(v);
    for (const auto& t : m.triangles) {
        const Vec3 a = m.vertices[t[0]], b = m.vertices[t[1]], c = m.vertices[t[2]];
        const double longest = std::max({norm(b - a), norm(c - b), norm(a - c)});
        const int n = std::max(2, std::min(64, int(std::ceil(longest / spacing))));
        for (int i = 0; i <= n; ++i)
            for (int j = 0; i + j <= n; ++j) {
                const int k = n - i - j;
                if ((i == n) || (j == n) || (k == n)) continue;  // the vertices, done above
                f(a * (double(i) / n) + b * (double(j) / n) + c * (double(k) / n));
            }
    }
}

double min_angle_deg(const Vec3& a, const Vec3& b, const Vec3& c) {
    auto angle = [](const Vec3& p, const Vec3& q, const Vec3& r) {
        const Vec3 u = q - p, v = r - p;
        return std::atan2(norm(cross(u, v)), dot(u, v)) * 180.0 / M_PI;
    };
    return std::min({angle(a, b, c), angle(b, c, a), angle(c, a, b)});
}

// Segment pq strictly crosses triangle abc (more than eps from its plane at both ends, and from its edges).
bool segment_crosses(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b, const Vec3& c) {
    constexpr double eps = 1e-9;
    Vec3 n = cross(b - a, c - a);
    const double len = norm(n);
    if (!(len > 0)) return false;
    n = n / len;
    const double dp = dot(n, p - a), dq = dot(n, q - a);
    if (!((dp > eps && dq < -eps) || (dp < -eps && dq > eps))) return false;
    const Vec3 x = p + (q - p) * (dp / (dp - dq));
    const Vec3 e[3] = {b - a, c - b, a - c}, o[3] = {a, b, c};
    for (int k = 0; k < 3; ++k) {
        const double el = norm(e[k]);
        if (!(dot(cross(e[k], x - o[k]), n) > eps * el)) return false;
    }
    return true;
}

std::string at(const Vec3& p) {
    std::ostringstream os;
    os << std::fixed << std::setprecision(3) << "(" << p.x << ", " << p.y << ", " << p.z << ")";
    return os.str();
}

bool in_ring(const Vec2& p, const std::vector<Vec2>& r) {
    bool inside = false;
    for (std::size_t i = 0, j = r.size() - 1; i < r.size(); j = i++)
        if ((r[i].y > p.y) != (r[j].y > p.y) && p.x < r[j].x + (p.y - r[j].y) * (r[i].x - r[j].x) / (r[i].y - r[j].y))
            inside = !inside;
    return inside;
}

std::string num(double v) {
    if (!std::isfinite(v)) return "null";
    std::ostringstream os;
    os << std::setprecision(9) << v;
    return os.str();
}

}  // namespace

std::size_t count_self_intersections_impl(const TriangleMesh& m, std::vector<std::string>* examples,
                                          std::vector<std::pair<std::uint32_t, std::uint32_t>>* pairs);

VerticalErrorStats vertical_error_at_nodes(const TriangleMesh& scene, const geo::ElevationGrid& g,
                                           const TriangleMesh* reference) {
    VerticalErrorStats s;
    internal::TerrainLocator loc(scene);
    std::optional<internal::TerrainLocator> ref;
    if (reference) ref.emplace(*reference);
    double sum2 = 0, sum = 0;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            if (!g.is_valid(c, r)) continue;
            const double x = g.node_x(c) - scene.origin.x, y = g.node_y(r) - scene.origin.y;
            std::uint32_t t;
            double z;
            if (ref && !ref->locate(x, y, t, z)) continue;
            const bool found = loc.locate(x, y, t, z);
            if (!ref && !found) continue;
            ++s.nodes;
            if (!found) {
                ++s.uncovered;
                continue;
            }
            const double e = std::abs(z - g.height_m[g.index(c, r)]);
            s.max_m = std::max(s.max_m, e), sum += e, sum2 += e * e;
        }
    const std::size_t n = s.nodes - s.uncovered;
    if (n) s.mean_m = sum / double(n), s.rms_m = std::sqrt(sum2 / double(n));
    return s;
}

HausdorffStats hausdorff_distance(const TriangleMesh& a, const TriangleMesh& b, double spacing_m) {
    HausdorffStats h;
    auto one_side = [&](const TriangleMesh& from, const TriangleMesh& to, double& max_d, double& rms, std::size_t& n) {
        const TriangleGrid grid(to);
        double sum2 = 0;
        for_each_sample(from, spacing_m, [&](const Vec3& p) {
            const double d = grid.nearest(p);
            max_d = std::max(max_d, d), sum2 += d * d, ++n;
        });
        rms = n ? std::sqrt(sum2 / double(n)) : 0;
    };
    one_side(a, b, h.a_to_b_m, h.a_to_b_rms_m, h.samples_a);
    one_side(b, a, h.b_to_a_m, h.b_to_a_rms_m, h.samples_b);
    h.symmetric_m = std::max(h.a_to_b_m, h.b_to_a_m);
    return h;
}

}  // namespace umbra::modeling

namespace umbra::modeling::internal {
std::vector<std::pair<std::uint32_t, std::uint32_t>> crossing_triangle_pairs(const TriangleMesh& mesh) {
    std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
    count_self_intersections_impl(mesh, nullptr, &pairs);
    return pairs;
}
}  // namespace umbra::modeling::internal

namespace umbra::modeling {

std::size_t count_self_intersections(const TriangleMesh& m, std::vector<std::string>* examples) {
    return count_self_intersections_impl(m, examples, nullptr);
}

std::size_t count_self_intersections_impl(const TriangleMesh& m, std::vector<std::string>* examples,
                                          std::vector<std::pair<std::uint32_t, std::uint32_t>>* pairs) {
    const TriangleGrid grid(m);
    std::size_t count = 0;
    std::vector<Box> boxes(m.triangles.size());
    for (std::size_t t = 0; t < m.triangles.size(); ++t)
        for (auto v : m.triangles[t]) boxes[t].add(m.vertices[v]);
    auto same = [&](std::uint32_t u, std::uint32_t v) { const Vec3 &a = m.vertices[u], &b = m.vertices[v];
        return u == v || (a.x == b.x && a.y == b.y && a.z == b.z);
    };
    grid.for_each_cell([&](const std::uint32_t* begin, const std::uint32_t* end, std::size_t c) {
        for (const std::uint32_t* p = begin; p != end; ++p)
            for (const std::uint32_t* q = p + 1; q != end; ++q) {
                const Box &A = boxes[*p], &B = boxes[*q];
                const Vec3 lo{std::max(A.lo.x, B.lo.x), std::max(A.lo.y, B.lo.y), std::max(A.lo.z, B.lo.z)};
                if (lo.x > std::min(A.hi.x, B.hi.x) || lo.y > std::min(A.hi.y, B.hi.y) || lo.z > std::min(A.hi.z, B.hi.z))
                    continue;
                if (grid.cell(grid.ix(lo.x), grid.iy(lo.y), grid.iz(lo.z)) != c) continue;  // test each pair once
                const auto &ta = m.triangles[*p], &tb = m.triangles[*q];
                int shared = 0, sa = -1, sb = -1;
                for (int i = 0; i < 3; ++i)
                    for (int j = 0; j < 3; ++j)
                        if (same(ta[i], tb[j])) ++shared, sa = i, sb = j;
                if (shared >= 2) continue;
                const Vec3 a0 = m.vertices[ta[0]], a1 = m.vertices[ta[1]], a2 = m.vertices[ta[2]];
                const Vec3 b0 = m.vertices[tb[0]], b1 = m.vertices[tb[1]], b2 = m.vertices[tb[2]];
                const Vec3 va[3] = {a0, a1, a2}, vb[3] = {b0, b1, b2};
                bool hit = false;
                for (int e = 0; e < 3 && !hit; ++e) {
                    // With a shared vertex only the edges away from it can cross strictly.
                    if (shared == 1 && (e == sa || (e + 1) % 3 == sa)) {
                    } else {
                        hit = segment_crosses(va[e], va[(e + 1) % 3], b0, b1, b2);
                    }
                    if (!hit && !(shared == 1 && (e == sb || (e + 1) % 3 == sb)))
                        hit = segment_crosses(vb[e], vb[(e + 1) % 3], a0, a1, a2);
                }
                if (hit) {
                    if (pairs) pairs->emplace_back(*p, *q);
                    if (examples && examples->size() < 10)
                        examples->push_back("triangles " + std::to_string(*p) + " " + at(a0) + " and " +
                                            std::to_string(*q) + " " + at(b0) + " cross");
                    ++count;
                }
            }
    });
    return count;
}

bool SceneCertificate::ok(double max_vertical_error_m) const {
    bool good = mesh.ok() && bounded && self_intersections == 0 && faces_under_buildings == 0;
    if (vertical) {
        good = good && vertical->uncovered == 0;
        if (max_vertical_error_m > 0) good = good && vertical->max_m <= max_vertical_error_m * (1 + 1e-9);
    }
    return good;
}

std::string SceneCertificate::to_json(int indent) const {
    const std::string pad(std::size_t(indent), ' '), in = pad + "  ";
    std::ostringstream j;
    j << "{\n"
      << in << "\"ok\": " << (ok() ? "true" : "false") << ",\n"
      << in << "\"bounded\": " << (bounded ? "true" : "false") << ",\n"
      << in << "\"closed\": " << (closed ? "true" : "false") << ",\n"
      << in << "\"triangles\": " << mesh.triangles << ",\n"
      << in << "\"vertices\": " << mesh.vertices << ",\n"
      << in << "\"edges\": " << mesh.edges << ",\n"
      << in << "\"border_loops\": " << mesh.boundary_loops << ",\n"
      << in << "\"boundary_edges\": " << mesh.boundary_edges << ",\n"
      << in << "\"non_manifold_edges\": " << mesh.non_manifold_edges << ",\n"
      << in << "\"non_manifold_vertices\": " << mesh.non_manifold_vertices << ",\n"
      << in << "\"t_junctions\": " << mesh.t_junctions << ",\n"
      << in << "\"inconsistently_oriented_edges\": " << mesh.inconsistent_edges << ",\n"
      << in << "\"orientation_consistent\": " << (mesh.inconsistent_edges == 0 ? "true" : "false") << ",\n"
      << in << "\"degenerate_triangles\": " << mesh.degenerate_triangles << ",\n"
      << in << "\"min_angle_deg\": " << num(mesh.min_angle_deg) << ",\n"
      << in << "\"sliver_angle_deg\": " << num(sliver_angle_deg) << ",\n"
      << in << "\"sliver_triangles\": " << sliver_triangles << ",\n"
      << in << "\"self_intersections\": " << self_intersections << ",\n"
      << in << "\"euler_characteristic\": " << mesh.euler_characteristic << ",\n"
      << in << "\"faces_under_buildings\": " << faces_under_buildings;
    if (vertical)
        j << ",\n"
          << in << "\"vertical_error_m\": {\"nodes\": " << vertical->nodes << ", \"uncovered\": " << vertical->uncovered
          << ", \"max\": " << num(vertical->max_m) << ", \"rms\": " << num(vertical->rms_m)
          << ", \"mean\": " << num(vertical->mean_m) << "}";
    if (hausdorff)
        j << ",\n"
          << in << "\"hausdorff_m\": {\"scene_to_source\": " << num(hausdorff->a_to_b_m)
          << ", \"source_to_scene\": " << num(hausdorff->b_to_a_m) << ", \"symmetric\": " << num(hausdorff->symmetric_m)
          << ", \"scene_to_source_rms\": " << num(hausdorff->a_to_b_rms_m)
          << ", \"source_to_scene_rms\": " << num(hausdorff->b_to_a_rms_m) << ", \"samples_scene\": "
          << hausdorff->samples_a << ", \"samples_source\": " << hausdorff->samples_b << "}";
    j << ",\n" << in << "\"problems\": [";
    for (std::size_t i = 0; i < problems.size(); ++i) {
        std::string s;
        for (char ch : problems[i]) s += (ch == '"' || ch == '\\') ? std::string("\\") + ch : std::string(1, ch);
        j << (i ? ", " : "") << "\"" << s << "\"";
    }
    j << "]\n" << pad << "}";
    return j.str();
}

SceneCertificate certify_scene(const TriangleMesh& scene, const std::vector<PlacedBuilding>& buildings,
                               const geo::ElevationGrid* dem, const TriangleMesh* source, double spacing_m) {
    SceneCertificate c;
    c.mesh = check_mesh(scene);
    c.problems = c.mesh.problems;
    c.bounded = !scene.triangles.empty();
    for (const auto& v : scene.vertices) c.bounded = c.bounded && std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
    c.closed = c.mesh.boundary_edges == 0;
    for (const auto& t : scene.triangles)
        if (min_angle_deg(scene.vertices[t[0]], scene.vertices[t[1]], scene.vertices[t[2]]) < c.sliver_angle_deg)
            ++c.sliver_triangles;
    c.self_intersections = count_self_intersections(scene, &c.problems);
    // Terrain under buildings: centroid of each terrain triangle against the footprints (bucketed by box).
    if (!buildings.empty()) {
        // Bucket buildings by their boxes on a coarse grid, then test each terrain centroid.
        double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
        for (const auto& b : buildings)
            for (const auto& q : b.rings[0]) x0 = std::min(x0, q.x), y0 = std::min(y0, q.y), x1 = std::max(x1, q.x), y1 = std::max(y1, q.y);
        const int n = 256;
        const double cw = std::max((x1 - x0) / n, 1e-6) * (1 + 1e-9), ch = std::max((y1 - y0) / n, 1e-6) * (1 + 1e-9);
        std::vector<std::vector<std::uint32_t>> bucket(std::size_t(n) * n);
        for (std::uint32_t bi = 0; bi < buildings.size(); ++bi) {
            double bx0 = 1e300, by0 = 1e300, bx1 = -1e300, by1 = -1e300;
            for (const auto& q : buildings[bi].rings[0])
                bx0 = std::min(bx0, q.x), by0 = std::min(by0, q.y), bx1 = std::max(bx1, q.x), by1 = std::max(by1, q.y);
            for (int j = int((by0 - y0) / ch); j <= std::min(n - 1, int((by1 - y0) / ch)); ++j)
                for (int i = int((bx0 - x0) / cw); i <= std::min(n - 1, int((bx1 - x0) / cw)); ++i)
                    bucket[std::size_t(j) * n + i].push_back(bi);
        }
        for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
            if (scene.kind[t] != SurfaceKind::terrain) continue;
            const auto& tri = scene.triangles[t];
            const Vec2 p{(scene.vertices[tri[0]].x + scene.vertices[tri[1]].x + scene.vertices[tri[2]].x) / 3,
                         (scene.vertices[tri[0]].y + scene.vertices[tri[1]].y + scene.vertices[tri[2]].y) / 3};
            if (p.x < x0 || p.x > x1 || p.y < y0 || p.y > y1) continue;
            const int i = std::min(n - 1, int((p.x - x0) / cw)), j = std::min(n - 1, int((p.y - y0) / ch));
            for (auto bi : bucket[std::size_t(j) * n + i]) {
                const auto& rings = buildings[bi].rings;
                bool inside = in_ring(p, rings[0]);
                for (std::size_t h = 1; h < rings.size() && inside; ++h) inside = !in_ring(p, rings[h]);
                if (inside) {
                    if (c.faces_under_buildings++ == 0)
                        c.problems.push_back("terrain triangle " + std::to_string(t) + " under building " + buildings[bi].id);
                    break;
                }
            }
        }
    }
    if (dem) c.vertical = vertical_error_at_nodes(scene, *dem, source);
    if (source) c.hausdorff = hausdorff_distance(scene, *source, spacing_m);
    return c;
}

}  // namespace umbra::modeling
