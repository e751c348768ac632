// The scene certificate: vertical errors at DEM nodes, the Hausdorff distance to the source by branch and bound (the
// distance attained and a proven upper bound), triangle-triangle crossings, slivers, terrain under buildings; JSON for
// summary.json.
#include "umbra/base/constants.hpp"
#include "umbra/modeling/certificate.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <iomanip>
#include <limits>
#include <numeric>
#include <sstream>

#include <nlohmann/json.hpp>

#include "internal/json_text.hpp"
#include "internal/locate.hpp"
#include "internal/surface_error.hpp"
#include "umbra/base/geometry2d.hpp"
#include "umbra/base/geometry3d.hpp"
#include "umbra/base/parallel.hpp"

namespace umbra::modeling {
namespace {

struct Box {
    Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    void add(const Vec3& p) {
        lo = Vec3{std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
        hi = Vec3{std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
    }
    double dist2(const Vec3& p) const {
        const double dx = std::max({lo.x - p.x, 0.0, p.x - hi.x}), dy = std::max({lo.y - p.y, 0.0, p.y - hi.y}),
                     dz = std::max({lo.z - p.z, 0.0, p.z - hi.z});
        return dx * dx + dy * dy + dz * dz;
    }
};

constexpr std::uint32_t no_triangle = ~0u;

// Dense uniform grid of triangle references (CSR), cell size `cell_edges` × the mean edge length, at most ~16M cells;
// the triangles' boxes are kept for pruning.
class TriangleGrid {
public:
    explicit TriangleGrid(const TriangleMesh& m, double cell_edges = 2) : M(m), boxes(m.triangles.size()) {
        double total = 0;
        std::size_t n = 0;
        for (std::size_t t = 0; t < m.triangles.size(); ++t)
            for (int k = 0; k < 3; ++k) {
                boxes[t].add(m.vertices[m.triangles[t][k]]);
                total += norm(m.vertices[m.triangles[t][(k + 1) % 3]] - m.vertices[m.triangles[t][k]]);
                ++n;
            }
        for (const auto& b : boxes) m_box.add(b.lo), m_box.add(b.hi);
        if (n == 0) return;
        h = std::max(1e-3, cell_edges * total / double(n));
        const Vec3 ext = m_box.hi - m_box.lo;
        for (;;) {
            nx = int(ext.x / h) + 1, ny = int(ext.y / h) + 1, nz = int(ext.z / h) + 1;
            if (double(nx) * ny * nz <= 16e6) break;
            h *= 1.5;
        }
        std::vector<std::uint32_t> count(std::size_t(nx) * ny * nz + 1, 0);
        for (int pass = 0; pass < 2; ++pass) {
            for (std::size_t t = 0; t < m.triangles.size(); ++t) {
                const Box& b = boxes[t];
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

    double dist2(const Vec3& p, std::uint32_t t) const {
        const auto& tri = M.triangles[t];
        return point_triangle_distance2(p, M.vertices[tri[0]], M.vertices[tri[1]], M.vertices[tri[2]]);
    }

    // Squared distance from p to the mesh, and in `tri` the nearest triangle (the smallest index among equally near
    // ones, so the answer does not depend on `guess`). `guess`: any triangle (or no_triangle); its distance bounds
    // the search to the cells within it, so a guess from a neighbouring query makes the search local.
    double nearest2(const Vec3& p, std::uint32_t guess, std::uint32_t& tri) const {
        tri = no_triangle;
        if (items.empty()) return std::numeric_limits<double>::infinity();
        double best2 = std::numeric_limits<double>::infinity();
        auto scan = [&](std::size_t c) {
            for (std::uint32_t q = start[c]; q < start[c + 1]; ++q) {
                const std::uint32_t t = items[q];
                if (boxes[t].dist2(p) > best2) continue;
                const double d2 = dist2(p, t);
                if (d2 < best2 || (d2 == best2 && t < tri)) best2 = d2, tri = t;
            }
        };
        if (guess != no_triangle) best2 = dist2(p, guess), tri = guess;
        // A far guess (or none): the triangles of p's own cell give a nearer one, so the range below stays small.
        if (!(best2 <= h * h)) scan(cell(ix(p.x), iy(p.y), iz(p.z)));
        if (tri != no_triangle) {
            const double r = std::sqrt(best2);
            const int i0 = ix(p.x - r), i1 = ix(p.x + r), j0 = iy(p.y - r), j1 = iy(p.y + r), k0 = iz(p.z - r),
                      k1 = iz(p.z + r);
            if (double(i1 - i0 + 1) * (j1 - j0 + 1) * (k1 - k0 + 1) <= 512) {
                // Every triangle within r of p has a cell in this range (its box meets the box of radius r).
                for (int k = k0; k <= k1; ++k)
                    for (int j = j0; j <= j1; ++j)
                        for (int i = i0; i <= i1; ++i)
                            if (cell_box(i, j, k).dist2(p) <= best2) scan(cell(i, j, k));
                return best2;
            }
        }
        // Shells of cells around p until no nearer triangle can exist.
        const int ci = ix(p.x), cj = iy(p.y), ck = iz(p.z);
        const int rmax = std::max({nx, ny, nz});
        for (int r = 0; r <= rmax; ++r) {
            for (int k = std::max(0, ck - r); k <= std::min(nz - 1, ck + r); ++k)
                for (int j = std::max(0, cj - r); j <= std::min(ny - 1, cj + r); ++j)
                    for (int i = std::max(0, ci - r); i <= std::min(nx - 1, ci + r); ++i) {
                        if (std::max({std::abs(i - ci), std::abs(j - cj), std::abs(k - ck)}) != r) continue;
                        if (cell_box(i, j, k).dist2(p) <= best2) scan(cell(i, j, k));
                    }
            // Cells more than r away (per axis) lie at least r·h from p, inside the grid or outside it.
            if (best2 <= double(r) * h * double(r) * h) break;
        }
        return best2;
    }

    template <class F>
    void for_cell(std::size_t c, F&& f) const {
        for (std::uint32_t q = start[c]; q < start[c + 1]; ++q) f(items[q]);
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
    // The region a cell stands for: the last cell of each axis also holds everything beyond it (clamping).
    Box cell_box(int i, int j, int k) const {
        // Widened by a hair so that rounding in ix/iy/iz never puts a triangle outside its cell's box.
        const double eps = 1e-7 * h;
        Box b;
        b.lo = Vec3{i == 0 ? -1e300 : m_box.lo.x + i * h, j == 0 ? -1e300 : m_box.lo.y + j * h,
                    k == 0 ? -1e300 : m_box.lo.z + k * h};
        b.hi = Vec3{i == nx - 1 ? 1e300 : m_box.lo.x + (i + 1) * h, j == ny - 1 ? 1e300 : m_box.lo.y + (j + 1) * h,
                    k == nz - 1 ? 1e300 : m_box.lo.z + (k + 1) * h};
        b.lo = b.lo - Vec3{eps, eps, eps}, b.hi = b.hi + Vec3{eps, eps, eps};
        return b;
    }
    double h = 1;
    int nx = 1, ny = 1, nz = 1;

private:
    const TriangleMesh& M;
    Box m_box;

public:
    std::vector<Box> boxes;

private:
    std::vector<std::uint32_t> start, items, fill;
};

// Triangles with an angle below `angle_deg` (< 60°). The smallest angle is opposite the shortest edge, and
// sin(angle) = 2·area / (product of the two other edges); below 90° the sine orders angles, so no trigonometry per
// triangle. Zero-area triangles (and repeated vertices) have a zero angle.
std::size_t count_slivers(const TriangleMesh& m, double angle_deg) {
    const double sin_limit = std::sin(angle_deg * umbra::pi / 180.0);
    std::size_t n = 0;
    for (const auto& t : m.triangles) {
        const Vec3 a = m.vertices[t[0]], b = m.vertices[t[1]], c = m.vertices[t[2]];
        const Vec3 e0 = b - a, e1 = c - b, e2 = a - c;
        const double l0 = norm(e0), l1 = norm(e1), l2 = norm(e2);
        const double twice_area = norm(cross(e0, e2));
        const double others = l0 <= l1 && l0 <= l2 ? l1 * l2 : (l1 <= l2 ? l0 * l2 : l0 * l1);
        if (!(others > 0) || twice_area < sin_limit * others) ++n;
    }
    return n;
}

// Segment pq strictly crosses triangle abc (more than eps from its plane at both ends, and from its edges);
// `n`: the unit normal cross(b − a, c − a) / |·| of a triangle of non-zero area.
bool segment_crosses(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& n) {
    constexpr double eps = 1e-9;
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


}  // namespace

std::size_t count_self_intersections_impl(const TriangleMesh& m, std::vector<std::string>* examples,
                                          std::vector<std::pair<std::uint32_t, std::uint32_t>>* pairs,
                                          const std::vector<std::uint8_t>* only_with = nullptr);

VerticalErrorStats vertical_error_at_nodes(const TriangleMesh& scene, const geo::ElevationGrid& g,
                                           const TriangleMesh* reference) {
    VerticalErrorStats s;
    internal::TerrainLocator loc(scene);
    std::optional<internal::TerrainLocator> ref;
    if (reference) ref.emplace(*reference);
    struct Tally {
        std::size_t points = 0, uncovered = 0;
        double max = 0, sum = 0, sum2 = 0;
    };
    auto measure = [&](Tally& a, double x_crs, double y_crs, double height_m) {
        const double x = x_crs - scene.origin.x, y = y_crs - scene.origin.y;
        std::uint32_t t;
        double z;
        if (ref && !ref->locate(x, y, t, z)) return;
        const bool found = loc.locate(x, y, t, z);
        if (!ref && !found) return;
        ++a.points;
        if (!found) {
            ++a.uncovered;
            return;
        }
        const double e = std::abs(z - height_m);
        a.max = std::max(a.max, e), a.sum += e, a.sum2 += e * e;
    };
    Tally nodes;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c)
            if (g.is_valid(c, r)) measure(nodes, g.node_x(c), g.node_y(r), g.height_m[g.index(c, r)]);
    s.nodes = nodes.points, s.uncovered = nodes.uncovered, s.max_m = nodes.max;
    if (const std::size_t n = nodes.points - nodes.uncovered)
        s.mean_m = nodes.sum / double(n), s.rms_m = std::sqrt(nodes.sum2 / double(n));
    // A resampled grid is also checked against the input's own pixels: what the resampling itself costs, reported
    // beside the node figures (the decimation bound is about the nodes and the surface; the resampling is the
    // user's documented choice).
    if (g.source_pixels.size() > 0) {
        Tally px;
        for (std::size_t i = 0; i < g.source_pixels.size(); ++i)
            measure(px, g.source_pixels.x[i], g.source_pixels.y[i], g.source_pixels.height_m[i]);
        VerticalErrorStats::InputPixels ip;
        ip.points = px.points, ip.uncovered = px.uncovered, ip.max_m = px.max;
        if (const std::size_t n = px.points - px.uncovered)
            ip.mean_m = px.sum / double(n), ip.rms_m = std::sqrt(px.sum2 / double(n));
        s.input_pixels = ip;
    }
    if (reference) {
        const internal::SurfaceError e = internal::surface_vertical_error(scene, *reference, 0);
        s.surface_checked = true;
        s.surface_max_m = e.max_m;
        s.surface_uncovered = e.uncovered;
    }
    return s;
}

namespace {

struct Corner {
    Vec3 p;
    double d;         // distance to the other mesh
    std::uint32_t s;  // its nearest triangle there
};

// Projected bound of a (sub)triangle T = P0 P1 P2 against the other mesh: in T's plane frame (u, v in the plane,
// w along its normal n), the triangles S of the other mesh facing the same way (n_S · n >= 1/2) near T are
// projected onto the plane and clipped with T. Over each piece T ∩ proj(S) the point of S above or below a point p
// of T is on the other surface at distance |w_S|, linear on the piece, so its maximum is at a vertex of the piece.
// When the pieces cover T (their areas add up to T's: pieces of a surface that is a graph over the plane do not
// overlap), the largest |w_S| at the piece vertices bounds sup over T of d(p, other). It follows the other surface
// across its edges, where the one-triangle bound cannot (coplanar retriangulations: roofs, walls, flat terrain).
// +inf when T is (near) degenerate, not covered by triangles within `reach` of it, or the bound exceeds `reach`.
double projected_bound(const Corner* c, const TriangleMesh& to, const TriangleGrid& grid, double reach,
                       std::vector<std::uint32_t>& stamp, std::uint32_t& query) {
    const Vec3 &p0 = c[0].p, &p1 = c[1].p, &p2 = c[2].p;
    const Vec3 cr = cross(p1 - p0, p2 - p0);
    const double l01 = norm(p1 - p0), twice_area = norm(cr);
    const double longest = std::max({l01, norm(p2 - p1), norm(p0 - p2)});
    const double inf = std::numeric_limits<double>::infinity();
    if (!(twice_area > 1e-9 * longest * longest)) return inf;
    const Vec3 n = cr / twice_area, e1 = (p1 - p0) / l01, e2 = cross(n, e1);
    const double tu[3] = {0, l01, dot(p2 - p0, e1)}, tv[3] = {0, 0, dot(p2 - p0, e2)};  // counter-clockwise
    const double tu_lo = std::min(0.0, tu[2]), tu_hi = std::max(l01, tu[2]);
    Box box;
    for (int k = 0; k < 3; ++k) box.add(c[k].p);
    const Vec3 r{reach, reach, reach};
    const Vec3 lo = box.lo - r, hi = box.hi + r;
    if (++query == 0) std::fill(stamp.begin(), stamp.end(), 0), query = 1;
    double covered = 0, worst = -1;
    auto piece = [&](std::uint32_t s) -> bool {
                    if (worst > reach || stamp[s] == query) return false;
                    stamp[s] = query;
                    const Box& sb = grid.boxes[s];
                    if (sb.hi.x < lo.x || sb.lo.x > hi.x || sb.hi.y < lo.y || sb.lo.y > hi.y || sb.hi.z < lo.z ||
                        sb.lo.z > hi.z)
                        return false;
                    const auto& tri = to.triangles[s];
                    const Vec3 q[3] = {to.vertices[tri[0]] - p0, to.vertices[tri[1]] - p0, to.vertices[tri[2]] - p0};
                    const Vec3 ns = cross(q[1] - q[0], q[2] - q[0]);
                    const double ls = norm(ns);
                    if (!(ls > 0) || dot(ns, n) < 0.5 * ls) return false;
                    double su[3], sv[3], sw[3];
                    for (int k = 0; k < 3; ++k) su[k] = dot(q[k], e1), sv[k] = dot(q[k], e2), sw[k] = dot(q[k], n);
                    if (std::max({su[0], su[1], su[2]}) < tu_lo || std::min({su[0], su[1], su[2]}) > tu_hi ||
                        std::max({sv[0], sv[1], sv[2]}) < 0 || std::min({sv[0], sv[1], sv[2]}) > tv[2])
                        return false;  // the projections' boxes are apart
                    // Wholly beyond reach along n: never needed (a witness farther than reach makes no useful bound,
                    // and the pieces nearer cover T or the bound fails).
                    if (std::min({sw[0], sw[1], sw[2]}) > reach || std::max({sw[0], sw[1], sw[2]}) < -reach) return false;
                    const double det = (su[1] - su[0]) * (sv[2] - sv[0]) - (su[2] - su[0]) * (sv[1] - sv[0]);
                    if (!(det > 0)) return false;
                    auto left_of = [](double au, double av, double bu, double bv, double pu_, double pv_) {
                        return (bu - au) * (pv_ - av) - (bv - av) * (pu_ - au);
                    };
                    // proj(S) inside T (a small triangle under a large one): the piece is proj(S).
                    bool s_in_t = true;
                    for (int k = 0; k < 3 && s_in_t; ++k)
                        for (int e = 0; e < 3 && s_in_t; ++e)
                            s_in_t = left_of(tu[e], tv[e], tu[(e + 1) % 3], tv[(e + 1) % 3], su[k], sv[k]) >= 0;
                    if (s_in_t) {
                        covered += 0.5 * det;
                        worst = std::max({worst, std::abs(sw[0]), std::abs(sw[1]), std::abs(sw[2])});
                        return det > 0;
                    }
                    // Sutherland–Hodgman: T clipped by the three edges of proj(S) (counter-clockwise: inside is on
                    // the left). T inside proj(S) comes out unchanged.
                    double pu[9], pv[9], qu[9], qv[9];
                    int m = 3;
                    for (int k = 0; k < 3; ++k) pu[k] = tu[k], pv[k] = tv[k];
                    for (int e = 0; e < 3 && m > 0; ++e) {
                        const double eu = su[(e + 1) % 3] - su[e], ev = sv[(e + 1) % 3] - sv[e];
                        int out_n = 0;
                        for (int k = 0; k < m; ++k) {
                            const int k1n = (k + 1) % m;
                            const double s0 = eu * (pv[k] - sv[e]) - ev * (pu[k] - su[e]);
                            const double s1 = eu * (pv[k1n] - sv[e]) - ev * (pu[k1n] - su[e]);
                            if (s0 >= 0) qu[out_n] = pu[k], qv[out_n] = pv[k], ++out_n;
                            if ((s0 >= 0) != (s1 >= 0)) {
                                const double t = s0 / (s0 - s1);
                                qu[out_n] = pu[k] + t * (pu[k1n] - pu[k]), qv[out_n] = pv[k] + t * (pv[k1n] - pv[k]);
                                ++out_n;
                            }
                        }
                        m = out_n;
                        for (int k = 0; k < m; ++k) pu[k] = qu[k], pv[k] = qv[k];
                    }
                    if (m < 3) return false;
                    double a = 0;
                    for (int k = 0; k < m; ++k) a += pu[k] * pv[(k + 1) % m] - pu[(k + 1) % m] * pv[k];
                    if (!(a > 0)) return false;
                    covered += 0.5 * a;
                    for (int k = 0; k < m; ++k) {
                        const double l1 = ((pu[k] - su[0]) * (sv[2] - sv[0]) - (su[2] - su[0]) * (pv[k] - sv[0])) / det;
                        const double l2 = ((su[1] - su[0]) * (pv[k] - sv[0]) - (pu[k] - su[0]) * (sv[1] - sv[0])) / det;
                        const double w = std::abs(sw[0] + l1 * (sw[1] - sw[0]) + l2 * (sw[2] - sw[0]));
                        worst = std::max(worst, w);
                    }
                    return true;
                };
    const double area_t = 0.5 * twice_area;
    auto covers = [&] { return worst >= 0 && worst <= reach && std::abs(covered - area_t) <= 1e-9 * area_t; };
    // First the corners' nearest triangles alone (enough where T straddles one edge of the other surface), then
    // every triangle in reach. (A walk across the other surface's edges from them measured slower than the grid.)
    for (int k = 0; k < 3; ++k)
        if (c[k].s != no_triangle) piece(c[k].s);
    if (covers()) return worst * (1 + 1e-12) + 1e-12 * longest;
    const int i0 = grid.ix(lo.x), i1 = grid.ix(hi.x), j0 = grid.iy(lo.y), j1 = grid.iy(hi.y), k0 = grid.iz(lo.z),
              k1 = grid.iz(hi.z);
    for (int kk = k0; kk <= k1 && worst <= reach; ++kk)
        for (int jj = j0; jj <= j1; ++jj)
            for (int ii = i0; ii <= i1; ++ii) grid.for_cell(grid.cell(ii, jj, kk), piece);
    // Beyond `reach` the bound is of no use to the caller (it splits T anyway): the search stopped there.
    if (!covers()) return inf;
    return worst * (1 + 1e-12) + 1e-12 * longest;  // rounding in the frame, the clip and the interpolation
}

// One side of the Hausdorff distance, sup over p in `from` of d(p, `to`), by branch and bound on the triangles of
// `from` (as in Guthe, Borodin & Klein 2005, "Fast and accurate Hausdorff distance calculation between meshes"):
// - lower bound L: the largest distance at any point evaluated (exact point-to-mesh distances, so L is attained);
// - upper bounds of a (sub)triangle T with corners P_i, the least of: (1) for any triangle S of `to`, d(·, S) is
//   convex (the distance to a convex set), so sup over T of d(p, to) <= max_i d(P_i, S), S tried among the
//   corners' nearest triangles; (2) d(·, to) is 1-Lipschitz and every point of T lies within (longest edge)/√3 of a
//   corner, so sup <= max_i d(P_i) + longest/√3; (3) the projected bound above.
// A (sub)triangle whose bound exceeds L + tolerance is split in four at its edge midpoints. Level by level over all
// triangles: first every bound of the level (evaluating the distance at the centroids of whole triangles whose
// cheap bounds fail, which raises L), then the decisions against that L.
struct Node {
    Corner c[3];
    int depth;
};

struct OneSide {
    double max_m = 0, upper_m = 0, rms_m = 0;
    std::size_t evaluations = 0, leaves = 0;
    bool budget_exhausted = false;
};

OneSide hausdorff_one_side(const TriangleMesh& from, const TriangleMesh& to, double tolerance_m) {
    OneSide out;
    if (from.triangles.empty()) return out;
    if (to.triangles.empty()) {
        out.max_m = out.upper_m = out.rms_m = std::numeric_limits<double>::infinity();
        return out;
    }
    const TriangleGrid grid(to);
    std::vector<std::uint32_t> stamp(to.triangles.size(), 0);
    std::uint32_t query = 0;
    // 1. Every referenced vertex, in index order (neighbouring indexes are neighbouring points in a faceted grid, so
    //    the previous vertex's nearest triangle is a close guess).
    const std::size_t nv = from.vertices.size();
    std::vector<std::uint8_t> used(nv, 0);
    for (const auto& t : from.triangles)
        for (auto v : t) used[v] = 1;
    std::vector<double> vd(nv, 0);
    std::vector<std::uint32_t> vs(nv, no_triangle);
    std::uint32_t guess = no_triangle;
    double lower = 0;
    for (std::size_t v = 0; v < nv; ++v) {
        if (!used[v]) continue;
        vd[v] = std::sqrt(grid.nearest2(from.vertices[v], guess, vs[v]));
        guess = vs[v];
        lower = std::max(lower, vd[v]);
        ++out.evaluations;
    }
    // 2. Branch and bound, level by level.
    std::vector<Node> level, next;
    level.reserve(from.triangles.size());
    for (std::uint32_t t = 0; t < from.triangles.size(); ++t) {
        const auto& tri = from.triangles[t];
        Node n;
        for (int k = 0; k < 3; ++k) n.c[k] = Corner{from.vertices[tri[k]], vd[tri[k]], vs[tri[k]]};
        n.depth = 0;
        level.push_back(n);
    }
    // Work cap, far beyond what a scene needs; past it the remaining nodes are kept as leaves with their (valid,
    // looser) bounds and the result says so.
    const std::size_t budget = 64 * from.triangles.size() + 1000000;
    std::size_t nodes = level.size();
    double sum2_area = 0, area = 0, upper = lower;
    auto evaluate = [&](const Vec3& p, std::uint32_t g) {
        Corner c{p, 0, no_triangle};
        c.d = std::sqrt(grid.nearest2(p, g, c.s));
        ++out.evaluations;
        return c;
    };
    std::vector<double> bounds;
    while (!level.empty()) {
        // 2a. Bounds (the projected one only where the cheap ones fail).
        bounds.resize(level.size());
        for (std::size_t k = 0; k < level.size(); ++k) {
            const Node& n = level[k];
            const Corner* c = n.c;
            const double dmax = std::max({c[0].d, c[1].d, c[2].d});
            double bound = std::numeric_limits<double>::infinity();
            if (c[0].s == c[1].s && c[1].s == c[2].s) bound = dmax;
            else
                for (int j = 0; j < 3; ++j) {
                    double m = c[j].d;
                    for (int i = 0; i < 3 && m < bound; ++i)
                        if (i != j) m = std::max(m, c[i].s == c[j].s ? c[i].d : std::sqrt(grid.dist2(c[i].p, c[j].s)));
                    bound = std::min(bound, m);
                }
            const double longest2 = std::max({dot(c[1].p - c[0].p, c[1].p - c[0].p),
                                              dot(c[2].p - c[1].p, c[2].p - c[1].p),
                                              dot(c[0].p - c[2].p, c[0].p - c[2].p)});
            bound = std::min(bound, dmax + std::sqrt(longest2 / 3));
            bounds[k] = bound;
        }
        // 2b. Where they fail on a whole triangle: the distance at its centroid, for L (at the vertices alone L can
        //     be far too small: a decimated scene's vertices lie on its source).
        //     One in 8 of them is enough to lift L near its final value.
        for (std::size_t k = 0, failing = 0; k < level.size(); ++k)
            if (level[k].depth == 0 && bounds[k] > lower + tolerance_m && failing++ % 8 == 0) {
                const Corner* c = level[k].c;
                lower = std::max(lower, evaluate((c[0].p + c[1].p + c[2].p) / 3.0, c[0].s).d);
            }
        // 2c. Where the bound is not yet tight: bound (1) once more with S = the centroid's nearest triangle. The
        //     corners of a triangle that lies in one triangle of `to` (a mesh against itself, a decimated roof
        //     against its source) may each name a different neighbour as nearest (ties at shared vertices), while
        //     the interior point names the one that holds them all, giving the exact 0 the corners cannot. Then the
        //     projected bound where it still fails.
        for (std::size_t k = 0; k < level.size(); ++k) {
            const Node& n = level[k];
            const Corner* c = n.c;
            double bound = bounds[k];
            if (bound > lower) {
                const Corner m = evaluate((c[0].p + c[1].p + c[2].p) / 3.0, c[0].s);
                lower = std::max(lower, m.d);
                double through_centroid = m.d;
                for (int i = 0; i < 3 && through_centroid < bound && m.s != no_triangle; ++i)
                    through_centroid = std::max(through_centroid, std::sqrt(grid.dist2(c[i].p, m.s)));
                if (m.s != no_triangle) bound = std::min(bound, through_centroid);
            }
            if (bound > lower + tolerance_m) {
                bound = std::min(bound, projected_bound(c, to, grid, lower + tolerance_m, stamp, query));
            }
            bounds[k] = bound;
        }
        // 2d. Decisions.
        next.clear();
        const double cut = lower + tolerance_m;
        for (std::size_t k = 0; k < level.size(); ++k) {
            const Node& n = level[k];
            const Corner* c = n.c;
            const double bound = bounds[k];
            const bool refine = bound > cut && n.depth < 40 && (c[0].p.x != c[1].p.x || c[0].p.y != c[1].p.y ||
                                                                 c[0].p.z != c[1].p.z || c[1].p.x != c[2].p.x ||
                                                                 c[1].p.y != c[2].p.y || c[1].p.z != c[2].p.z);
            if (refine && nodes + 4 <= budget) {
                const Corner m01 = evaluate((c[0].p + c[1].p) * 0.5, c[0].s);
                const Corner m12 = evaluate((c[1].p + c[2].p) * 0.5, c[1].s);
                const Corner m20 = evaluate((c[2].p + c[0].p) * 0.5, c[2].s);
                lower = std::max({lower, m01.d, m12.d, m20.d});
                next.push_back(Node{{c[0], m01, m20}, n.depth + 1});
                next.push_back(Node{{m01, c[1], m12}, n.depth + 1});
                next.push_back(Node{{m20, m12, c[2]}, n.depth + 1});
                next.push_back(Node{{m01, m12, m20}, n.depth + 1});
                nodes += 4;
                continue;
            }
            if (refine) out.budget_exhausted = true;
            // A leaf: its bound, and its share of the mean square distance (corner rule, area-weighted).
            upper = std::max(upper, bound);
            const double a = 0.5 * norm(cross(c[1].p - c[0].p, c[2].p - c[0].p));
            sum2_area += a * (c[0].d * c[0].d + c[1].d * c[1].d + c[2].d * c[2].d) / 3;
            area += a;
            ++out.leaves;
        }
        level.swap(next);
    }
    out.max_m = lower;
    out.upper_m = std::max(upper, lower);
    out.rms_m = area > 0 ? std::sqrt(sum2_area / area) : 0;
    return out;
}

}  // namespace

HausdorffStats hausdorff_distance(const TriangleMesh& a, const TriangleMesh& b, double tolerance_m) {
    HausdorffStats h;
    h.tolerance_m = tolerance_m;
    // The two sides are independent: they run concurrently.
    OneSide ab, ba;
    parallel_invoke([&] { ab = hausdorff_one_side(a, b, tolerance_m); },
                    [&] { ba = hausdorff_one_side(b, a, tolerance_m); });
    h.a_to_b_m = ab.max_m, h.a_to_b_upper_m = ab.upper_m, h.a_to_b_rms_m = ab.rms_m;
    h.b_to_a_m = ba.max_m, h.b_to_a_upper_m = ba.upper_m, h.b_to_a_rms_m = ba.rms_m;
    h.samples_a = ab.evaluations, h.samples_b = ba.evaluations;
    h.leaves_a = ab.leaves, h.leaves_b = ba.leaves;
    h.within_tolerance = !ab.budget_exhausted && !ba.budget_exhausted;
    h.symmetric_m = std::max(h.a_to_b_m, h.b_to_a_m);
    h.symmetric_upper_m = std::max(h.a_to_b_upper_m, h.b_to_a_upper_m);
    return h;
}

}  // namespace umbra::modeling

namespace umbra::modeling::internal {
std::vector<std::pair<std::uint32_t, std::uint32_t>> crossing_triangle_pairs(const TriangleMesh& mesh,
                                                                             const std::vector<std::uint8_t>* only_with) {
    std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
    count_self_intersections_impl(mesh, nullptr, &pairs, only_with);
    return pairs;
}
}  // namespace umbra::modeling::internal

namespace umbra::modeling {

std::size_t count_self_intersections(const TriangleMesh& m, std::vector<std::string>* examples) {
    return count_self_intersections_impl(m, examples, nullptr);
}

std::size_t count_self_intersections_impl(const TriangleMesh& m, std::vector<std::string>* examples,
                                          std::vector<std::pair<std::uint32_t, std::uint32_t>>* pairs,
                                          const std::vector<std::uint8_t>* only_with) {
    const TriangleGrid grid(m);
    const std::size_t nt = m.triangles.size();
    std::size_t count = 0;
    const std::vector<Box>& boxes = grid.boxes;
    // Unit normals once per triangle, as segment_crosses computes them (same arithmetic, same decisions).
    std::vector<Vec3> unit(nt);
    std::vector<std::uint8_t> flat(nt, 0);
    for (std::size_t t = 0; t < nt; ++t) {
        const auto& tri = m.triangles[t];
        const Vec3& a = m.vertices[tri[0]];
        const Vec3 n = cross(m.vertices[tri[1]] - a, m.vertices[tri[2]] - a);
        const double len = norm(n);
        if (len > 0) unit[t] = n / len;
        else flat[t] = 1;
    }
    // Some vertex of triangle x more than eps above the plane of y and some more than eps below: without that no
    // edge of x can cross y (segment_crosses needs its ends on opposite sides), whichever edges are tested.
    auto straddles = [&](std::uint32_t x, std::uint32_t y) {
        if (flat[y]) return false;
        constexpr double eps = 1e-9;
        const Vec3& n = unit[y];
        const Vec3& a = m.vertices[m.triangles[y][0]];
        bool above = false, below = false;
        for (auto v : m.triangles[x]) {
            const double d = dot(n, m.vertices[v] - a);
            above = above || d > eps, below = below || d < -eps;
        }
        return above && below;
    };
    auto same = [&](std::uint32_t u, std::uint32_t v) { const Vec3 &a = m.vertices[u], &b = m.vertices[v];
        return u == v || (a.x == b.x && a.y == b.y && a.z == b.z);
    };
    std::vector<std::array<int, 3>> first_cell(nt);
    for (std::size_t t = 0; t < nt; ++t)
        first_cell[t] = {grid.ix(boxes[t].lo.x), grid.iy(boxes[t].lo.y), grid.iz(boxes[t].lo.z)};
    auto test_pair = [&](std::uint32_t p, std::uint32_t q, const std::array<int, 3>& c) {
        const Box &A = boxes[p], &B = boxes[q];
        const Vec3 lo{std::max(A.lo.x, B.lo.x), std::max(A.lo.y, B.lo.y), std::max(A.lo.z, B.lo.z)};
        if (lo.x > std::min(A.hi.x, B.hi.x) || lo.y > std::min(A.hi.y, B.hi.y) || lo.z > std::min(A.hi.z, B.hi.z))
            return false;
        // Test each pair once, in the cell of the low corner of the boxes' overlap (ix, iy, iz are monotonic: the
        // cell of a max is the max of the cells).
        if (std::max(first_cell[p][0], first_cell[q][0]) != c[0] || std::max(first_cell[p][1], first_cell[q][1]) != c[1] ||
            std::max(first_cell[p][2], first_cell[q][2]) != c[2])
            return false;
        const bool a_through_b = straddles(p, q), b_through_a = straddles(q, p);
        if (!a_through_b && !b_through_a) return false;
        const auto &ta = m.triangles[p], &tb = m.triangles[q];
        int shared = 0, sa = -1, sb = -1;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j)
                if (same(ta[i], tb[j])) ++shared, sa = i, sb = j;
        if (shared >= 2) return false;
        const Vec3 a0 = m.vertices[ta[0]], a1 = m.vertices[ta[1]], a2 = m.vertices[ta[2]];
        const Vec3 b0 = m.vertices[tb[0]], b1 = m.vertices[tb[1]], b2 = m.vertices[tb[2]];
        const Vec3 va[3] = {a0, a1, a2}, vb[3] = {b0, b1, b2};
        bool hit = false;
        for (int e = 0; e < 3 && !hit; ++e) {
            // With a shared vertex only the edges away from it can cross strictly.
            if (a_through_b && !(shared == 1 && (e == sa || (e + 1) % 3 == sa)))
                hit = segment_crosses(va[e], va[(e + 1) % 3], b0, b1, b2, unit[q]);
            if (!hit && b_through_a && !(shared == 1 && (e == sb || (e + 1) % 3 == sb)))
                hit = segment_crosses(vb[e], vb[(e + 1) % 3], a0, a1, a2, unit[p]);
        }
        return hit;
    };
    grid.for_each_cell([&](const std::uint32_t* begin, const std::uint32_t* end, std::size_t c) {
        // only_with: pairs with at least one flagged triangle (a cell without one has none).
        if (only_with && std::none_of(begin, end, [&](std::uint32_t t) { return (*only_with)[t] != 0; })) return;
        const std::array<int, 3> cijk{int(c % std::size_t(grid.nx)), int(c / std::size_t(grid.nx) % std::size_t(grid.ny)),
                                      int(c / (std::size_t(grid.nx) * std::size_t(grid.ny)))};
        for (const std::uint32_t* p = begin; p != end; ++p)
            for (const std::uint32_t* q = p + 1; q != end; ++q) {
                if (only_with && !(*only_with)[*p] && !(*only_with)[*q]) continue;
                if (!test_pair(*p, *q, cijk)) continue;
                if (pairs) pairs->emplace_back(*p, *q);
                if (examples && examples->size() < 10)
                    examples->push_back("triangles " + std::to_string(*p) + " " + at(m.vertices[m.triangles[*p][0]]) +
                                        " and " + std::to_string(*q) + " " + at(m.vertices[m.triangles[*q][0]]) +
                                        " cross");
                ++count;
            }
    });
    return count;
}

bool SceneCertificate::ok(double max_vertical_error_m) const {
    bool good = mesh.ok() && bounded && self_intersections == 0 && faces_under_buildings == 0;
    if (source_boundary_loops) good = good && mesh.boundary_loops == *source_boundary_loops;
    if (source_euler_characteristic) good = good && mesh.euler_characteristic == *source_euler_characteristic;
    if (vertical) {
        good = good && vertical->uncovered == 0 && vertical->surface_uncovered == 0;
        if (max_vertical_error_m > 0) good = good && vertical->max_m <= max_vertical_error_m * (1 + 1e-9);
        if (max_vertical_error_m > 0 && vertical->surface_checked)
            good = good && vertical->surface_max_m <= max_vertical_error_m * (1 + 1e-9);
    }
    return good;
}

std::string SceneCertificate::to_json(int indent) const {
    nlohmann::ordered_json j = {
        {"ok", ok()},
        {"bounded", bounded},
        {"closed", closed},
        {"triangles", mesh.triangles},
        {"vertices", mesh.vertices},
        {"edges", mesh.edges},
        {"border_loops", mesh.boundary_loops},
        {"boundary_edges", mesh.boundary_edges},
        {"non_manifold_edges", mesh.non_manifold_edges},
        {"non_manifold_vertices", mesh.non_manifold_vertices},
        {"t_junctions", mesh.t_junctions},
        {"inconsistently_oriented_edges", mesh.inconsistent_edges},
        {"orientation_consistent", mesh.inconsistent_edges == 0},
        {"degenerate_triangles", mesh.degenerate_triangles},
        {"min_angle_deg", mesh.min_angle_deg},
        {"sliver_angle_deg", sliver_angle_deg},
        {"sliver_triangles", sliver_triangles},
        {"self_intersections", self_intersections},
        {"euler_characteristic", mesh.euler_characteristic},
        {"faces_under_buildings", faces_under_buildings},
    };
    if (vertical)
        j["vertical_error_m"] = {{"nodes", vertical->nodes},
                                 {"uncovered", vertical->uncovered},
                                 {"max", vertical->max_m},
                                 {"rms", vertical->rms_m},
                                 {"mean", vertical->mean_m}};
    if (vertical && vertical->input_pixels)
        j["vertical_error_m"]["input_pixels"] = {{"points", vertical->input_pixels->points},
                                                 {"uncovered", vertical->input_pixels->uncovered},
                                                 {"max", vertical->input_pixels->max_m},
                                                 {"rms", vertical->input_pixels->rms_m},
                                                 {"mean", vertical->input_pixels->mean_m}};
    if (vertical && vertical->surface_checked) {
        j["vertical_error_m"]["surface_max"] = vertical->surface_max_m;
        j["vertical_error_m"]["surface_uncovered"] = vertical->surface_uncovered;
    }
    if (hausdorff)
        j["hausdorff_m"] = {{"scene_to_source", hausdorff->a_to_b_m},
                            {"source_to_scene", hausdorff->b_to_a_m},
                            {"symmetric", hausdorff->symmetric_m},
                            {"scene_to_source_rms", hausdorff->a_to_b_rms_m},
                            {"source_to_scene_rms", hausdorff->b_to_a_rms_m},
                            {"scene_to_source_upper", hausdorff->a_to_b_upper_m},
                            {"source_to_scene_upper", hausdorff->b_to_a_upper_m},
                            {"symmetric_upper", hausdorff->symmetric_upper_m},
                            {"method", "branch and bound, exact point distances, not sampled"},
                            {"tolerance", hausdorff->tolerance_m},
                            {"within_tolerance", hausdorff->within_tolerance},
                            {"evaluations_scene", hausdorff->samples_a},
                            {"evaluations_source", hausdorff->samples_b}};
    if (source_boundary_loops && source_euler_characteristic)
        j["source_topology"] = {{"border_loops", *source_boundary_loops},
                                {"euler_characteristic", *source_euler_characteristic},
                                {"kept", mesh.boundary_loops == *source_boundary_loops &&
                                             mesh.euler_characteristic == *source_euler_characteristic}};
    j["problems"] = problems;
    // Lengths and angles with 9 significant digits (a micrometre on lengths up to a kilometre).
    return internal::json_text(j, 9, indent);
}

namespace {

// Everything but the Hausdorff distance: crossings beside the mesh checks, slivers and vertical errors, then terrain
// under buildings.
void check_scene(SceneCertificate& c, const TriangleMesh& scene, const std::vector<PlacedBuilding>& buildings,
                 const geo::ElevationGrid* dem, const TriangleMesh* source) {
    std::vector<std::string> crossing_examples;
    MeshReport source_report;
    parallel_invoke([&] {
                        c.self_intersections = count_self_intersections(scene, &crossing_examples);
                        if (source) source_report = check_mesh(*source);
                    },
                    [&] {
                        c.mesh = check_mesh(scene);
                        c.problems = c.mesh.problems;
                        c.bounded = !scene.triangles.empty();
                        for (const auto& v : scene.vertices)
                            c.bounded = c.bounded && std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
                        c.closed = c.mesh.boundary_edges == 0;
                        c.sliver_triangles = count_slivers(scene, c.sliver_angle_deg);
                        if (dem) c.vertical = vertical_error_at_nodes(scene, *dem, source);
                    });
    if (source) {
        c.source_boundary_loops = source_report.boundary_loops;
        c.source_euler_characteristic = source_report.euler_characteristic;
        if (c.mesh.boundary_loops != source_report.boundary_loops ||
            c.mesh.euler_characteristic != source_report.euler_characteristic)
            c.problems.insert(c.problems.begin(),
                              std::to_string(c.mesh.boundary_loops) + " border loops and Euler characteristic " +
                                  std::to_string(c.mesh.euler_characteristic) + ", the source has " +
                                  std::to_string(source_report.boundary_loops) + " and " +
                                  std::to_string(source_report.euler_characteristic) +
                                  " (a hole opened or borders joined)");
    }
    for (const auto& e : crossing_examples)  // as many as fit in the first ten problems
        if (c.problems.size() < 10) c.problems.push_back(e);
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
                if (point_in_polygon(buildings[bi].rings, p)) {
                    if (c.faces_under_buildings++ == 0)
                        c.problems.push_back("terrain triangle " + std::to_string(t) + " under building " + buildings[bi].id);
                    break;
                }
            }
        }
    }
}

}  // namespace

SceneCertificate certify_scene(const TriangleMesh& scene, const std::vector<PlacedBuilding>& buildings,
                               const geo::ElevationGrid* dem, const TriangleMesh* source,
                               double hausdorff_tolerance_m) {
    SceneCertificate c;
    // The independent checks run concurrently, each writing only its own fields, and the problems are appended in a
    // fixed order (mesh checks, crossings, terrain under buildings), so the certificate does not depend on the
    // number of cores: the Hausdorff distance (its two sides concurrent again) beside the rest; in the rest, the
    // crossings beside the mesh checks, then the footprint test.
    parallel_invoke([&] {
        if (source) c.hausdorff = hausdorff_distance(scene, *source, std::min(hausdorff_tolerance_m, 1e-2));
    }, [&] { check_scene(c, scene, buildings, dem, source); });
    return c;
}

}  // namespace umbra::modeling
