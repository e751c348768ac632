// Canonical-scene primitives: analytic quads and solids appended to a mesh as triangles.
#include "umbra/modeling/primitives.hpp"

#include <cmath>
#include <string>

#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"

namespace umbra::modeling {
namespace {

std::uint32_t add_vertex(TriangleMesh& m, const Vec3& p) {
    m.vertices.push_back(p);
    return std::uint32_t(m.vertices.size() - 1);
}

void add_triangle(TriangleMesh& m, std::uint32_t a, std::uint32_t b, std::uint32_t c, SurfaceKind kind) {
    m.triangles.push_back({a, b, c});
    if (kind != SurfaceKind::terrain) {
        const Vec3 n = cross(m.vertices[b] - m.vertices[a], m.vertices[c] - m.vertices[a]);
        const double l = norm(n);
        kind = l > 0 && std::abs(n.z / l) < 0.5 ? SurfaceKind::wall : SurfaceKind::roof;
    }
    m.kind.push_back(kind);
    m.building.push_back(-1);
}

void quad(TriangleMesh& m, const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, SurfaceKind kind) {
    const std::uint32_t i = add_vertex(m, a), j = add_vertex(m, b), k = add_vertex(m, c), l = add_vertex(m, d);
    add_triangle(m, i, j, k, kind);
    add_triangle(m, i, k, l, kind);
}

void check_quad(const std::array<Vec3, 4>& q, const char* what) {
    const Vec3 n = cross(q[1] - q[0], q[2] - q[0]);
    if (!(norm(n) > 0)) throw InputError(what, "the corners are collinear or repeated");
    const Vec3 u = normalized(n);
    if (std::abs(dot(u, q[3] - q[0])) > 1e-6 * (1 + norm(q[3] - q[0])))
        throw InputError(what, "the four corners are not in one plane");
}

}  // namespace

std::size_t add_flat_ground(TriangleMesh& m, double xmin, double ymin, double xmax, double ymax, double h) {
    if (!(xmin < xmax && ymin < ymax)) throw InputError("flat ground", "extent is empty");
    const std::size_t first = m.triangles.size();
    quad(m, {xmin, ymin, h}, {xmax, ymin, h}, {xmax, ymax, h}, {xmin, ymax, h}, SurfaceKind::terrain);
    return first;
}

std::size_t add_box(TriangleMesh& m, const Vec3& lo, const Vec3& hi) {
    if (!(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z)) throw InputError("box", "min must be below max on every axis");
    const std::size_t first = m.triangles.size();
    const double x0 = lo.x, y0 = lo.y, z0 = lo.z, x1 = hi.x, y1 = hi.y, z1 = hi.z;
    const SurfaceKind w = SurfaceKind::wall;
    quad(m, {x0, y0, z0}, {x1, y0, z0}, {x1, y0, z1}, {x0, y0, z1}, w);  // −y
    quad(m, {x1, y0, z0}, {x1, y1, z0}, {x1, y1, z1}, {x1, y0, z1}, w);  // +x
    quad(m, {x1, y1, z0}, {x0, y1, z0}, {x0, y1, z1}, {x1, y1, z1}, w);  // +y
    quad(m, {x0, y1, z0}, {x0, y0, z0}, {x0, y0, z1}, {x0, y1, z1}, w);  // −x
    quad(m, {x0, y0, z1}, {x1, y0, z1}, {x1, y1, z1}, {x0, y1, z1}, w);  // top
    quad(m, {x0, y1, z0}, {x1, y1, z0}, {x1, y0, z0}, {x0, y0, z0}, w);  // bottom
    return first;
}

std::size_t add_wall(TriangleMesh& m, const std::array<Vec3, 4>& q) {
    check_quad(q, "wall");
    const std::size_t first = m.triangles.size();
    quad(m, q[0], q[1], q[2], q[3], SurfaceKind::wall);
    return first;
}

std::size_t add_screen(TriangleMesh& m, const std::array<Vec3, 4>& q) {
    check_quad(q, "screen");
    const std::size_t first = m.triangles.size();
    quad(m, q[0], q[1], q[2], q[3], SurfaceKind::wall);
    quad(m, q[3], q[2], q[1], q[0], SurfaceKind::wall);
    return first;
}

std::size_t add_wedge(TriangleMesh& m, double x, double y, double z0, double z1, double a0_deg, double a1_deg,
                      double length) {
    double span = std::fmod(a1_deg - a0_deg + 720.0, 360.0);
    if (!(span > 0 && span < 180)) throw InputError("wedge", "interior angle " + std::to_string(span) + "° is not in (0, 180)");
    if (!(z0 < z1) || !(length > 0)) throw InputError("wedge", "needs z0 < z1 and length > 0");
    const double a0 = a0_deg * pi / 180, a1 = a1_deg * pi / 180;
    const Vec3 e0{x, y, z0}, e1{x, y, z1};
    const Vec3 p0{x + length * std::cos(a0), y + length * std::sin(a0), z0}, p1{x + length * std::cos(a1), y + length * std::sin(a1), z0};
    const Vec3 q0{p0.x, p0.y, z1}, q1{p1.x, p1.y, z1};
    const std::size_t first = m.triangles.size();
    const SurfaceKind w = SurfaceKind::wall;
    // Solid = triangle (edge, p0, p1) counter-clockwise seen from above, extruded.
    quad(m, e0, p0, q0, e1, w);   // face 0 (from the edge along a0), outward = clockwise side of a0
    quad(m, e0, e1, q1, p1, w);   // face 1 (along a1), outward = counter-clockwise side of a1
    quad(m, p0, p1, q1, q0, w);   // back face, away from the edge
    {
        const std::uint32_t i = add_vertex(m, e1), j = add_vertex(m, q0), k = add_vertex(m, q1);
        add_triangle(m, i, j, k, w);   // top (normal +z)
        const std::uint32_t a = add_vertex(m, e0), b = add_vertex(m, p1), c = add_vertex(m, p0);
        add_triangle(m, a, b, c, w);   // bottom (normal −z)
    }
    return first;
}

}  // namespace umbra::modeling
