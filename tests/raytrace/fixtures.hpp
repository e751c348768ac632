// Builders shared by the raytrace tests: meshes made of quads (local frame, metres, z up), a point source, and the
// coherent sum of a receiver's paths. They only set up inputs and read outputs; every reference value is computed
// in the tests themselves (or in reference.hpp).
#pragma once
#include <cmath>
#include <complex>
#include <cstdint>
#include <vector>

#include "umbra/base/mesh.hpp"
#include "umbra/base/vec.hpp"
#include "umbra/raytrace/tracer.hpp"

namespace umbra::raytrace::fixtures {

/// A triangle mesh with one material index (into the RayScene's material list) per triangle.
struct MeshBuilder {
    TriangleMesh mesh;
    std::vector<std::uint16_t> material;

    /// Quad a-b-c-d as the triangles a-b-c and a-c-d, counter-clockwise seen from outside (the side the normal
    /// points to). Owner: −1 for terrain, building 0 otherwise.
    void quad(Vec3 a, Vec3 b, Vec3 c, Vec3 d, SurfaceKind kind, std::uint16_t mat) {
        const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
        for (const Vec3& v : {a, b, c, d}) mesh.vertices.push_back(v);
        mesh.triangles.push_back({base, base + 1, base + 2});
        mesh.triangles.push_back({base, base + 2, base + 3});
        for (int i = 0; i < 2; ++i) {
            mesh.kind.push_back(kind);
            mesh.building.push_back(kind == SurfaceKind::terrain ? -1 : 0);
            material.push_back(mat);
        }
    }
    /// Flat ground z = z0 over [−L, L]², normal +z, material 0.
    void ground(double L, double z0 = 0) {
        quad({-L, -L, z0}, {L, -L, z0}, {L, L, z0}, {-L, L, z0}, SurfaceKind::terrain, 0);
    }
    /// Wall in the plane x = x0, y in [y0, y1], z in [z0, z1], facing +x, material 1.
    void wall_facing_plus_x(double x0, double y0, double y1, double z0, double z1) {
        quad({x0, y0, z0}, {x0, y1, z0}, {x0, y1, z1}, {x0, y0, z1}, SurfaceKind::wall, 1);
    }
    /// Building [x0, x1] × [y0, y1] × [0, h] standing on the ground: four walls and the roof (no floor), outward
    /// normals, material 1.
    void box(double x0, double y0, double x1, double y1, double h) {
        quad({x0, y0, 0}, {x1, y0, 0}, {x1, y0, h}, {x0, y0, h}, SurfaceKind::wall, 1);  // −y face
        quad({x1, y0, 0}, {x1, y1, 0}, {x1, y1, h}, {x1, y0, h}, SurfaceKind::wall, 1);  // +x face
        quad({x1, y1, 0}, {x0, y1, 0}, {x0, y1, h}, {x1, y1, h}, SurfaceKind::wall, 1);  // +y face
        quad({x0, y1, 0}, {x0, y0, 0}, {x0, y0, h}, {x0, y1, h}, SurfaceKind::wall, 1);  // −x face
        quad({x0, y0, h}, {x1, y0, h}, {x1, y1, h}, {x0, y1, h}, SurfaceKind::roof, 1);  // roof
    }
    /// Closed box [lo, hi], all six faces (top and bottom as roofs), outward normals.
    void closed_box(Vec3 lo, Vec3 hi, std::uint16_t mat) {
        const double x0 = lo.x, y0 = lo.y, z0 = lo.z, x1 = hi.x, y1 = hi.y, z1 = hi.z;
        quad({x0, y0, z0}, {x1, y0, z0}, {x1, y0, z1}, {x0, y0, z1}, SurfaceKind::wall, mat);  // −y
        quad({x1, y0, z0}, {x1, y1, z0}, {x1, y1, z1}, {x1, y0, z1}, SurfaceKind::wall, mat);  // +x
        quad({x1, y1, z0}, {x0, y1, z0}, {x0, y1, z1}, {x1, y1, z1}, SurfaceKind::wall, mat);  // +y
        quad({x0, y1, z0}, {x0, y0, z0}, {x0, y0, z1}, {x0, y1, z1}, SurfaceKind::wall, mat);  // −x
        quad({x0, y0, z1}, {x1, y0, z1}, {x1, y1, z1}, {x0, y1, z1}, SurfaceKind::roof, mat);  // top
        quad({x0, y1, z0}, {x1, y1, z0}, {x1, y0, z0}, {x0, y0, z0}, SurfaceKind::roof, mat);  // bottom
    }
    /// Two-sided screen: the quad (a wall) and its reversed twin.
    void screen(Vec3 a, Vec3 b, Vec3 c, Vec3 d, std::uint16_t mat) {
        quad(a, b, c, d, SurfaceKind::wall, mat);
        quad(d, c, b, a, SurfaceKind::wall, mat);
    }
};

/// Point source at `position` (local frame), 0 dBm EIRP.
inline Source point_source(Vec3 position, double frequency_hz,
                           Source::Polarization pol = Source::Polarization::vertical) {
    Source s;
    s.kind = Source::Kind::point;
    s.position = position;
    s.frequency_hz = frequency_hz;
    s.polarization = pol;
    return s;
}

/// Coherent sum of the co-polar amplitudes of a receiver's paths.
inline std::complex<double> total(const ReceiverResult& r) {
    std::complex<double> sum = 0;
    for (const Path& p : r.paths) sum += p.amplitude;
    return sum;
}

/// 20·log10|v| [dB].
inline double db(std::complex<double> v) { return 20 * std::log10(std::abs(v)); }

}  // namespace umbra::raytrace::fixtures
