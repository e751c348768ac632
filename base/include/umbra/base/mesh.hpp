// The scene mesh: one indexed triangle soup in double precision, in the scene's local frame, with a surface kind and
// an owner (building) per triangle.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "umbra/base/vec.hpp"

namespace umbra {

/// What a triangle is, for materials and reports.
enum class SurfaceKind : std::uint8_t { terrain = 0, wall = 1, roof = 2 };
const char* to_string(SurfaceKind kind);

/// Indexed triangles. Coordinates are local metres: x east (grid east), y north (grid north), z up, relative to
/// `origin` (the scene CRS coordinates of the local origin), so that float copies for Embree stay precise.
/// Triangles are counter-clockwise seen from outside (normals point into the open air).
struct TriangleMesh {
    std::vector<Vec3> vertices;
    std::vector<std::array<std::uint32_t, 3>> triangles;
    std::vector<SurfaceKind> kind;        ///< per triangle
    std::vector<std::int32_t> building;   ///< per triangle: index into the accepted buildings, −1 for terrain
    Vec3 origin;                          ///< scene-CRS coordinates of local (0,0,0)

    std::size_t triangle_count() const { return triangles.size(); }
    Vec3 normal(std::size_t t) const;     ///< unit normal of triangle t (right-hand rule)
    double area(std::size_t t) const;
};

}  // namespace umbra
