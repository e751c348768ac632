// Analytic scene objects for canonical scenes (no DEM): flat ground, boxes, walls, screens, wedges, as triangles.
#pragma once
#include <array>
#include <vector>

#include "umbra/base/mesh.hpp"

namespace umbra::modeling {

// Each function appends triangles to `mesh` (local frame, metres; its own vertices, none shared with earlier
// triangles), outward-facing (counter-clockwise seen from outside), with building = −1 and kind terrain for the
// ground, else wall where the triangle is steeper than 60° (|n_z| < 0.5·|n|) and roof otherwise. Each returns the
// index of the first triangle it added. Preconditions (else InputError): positive sizes, non-degenerate quads.

/// Flat ground z = height over [xmin, xmax] × [ymin, ymax] (two triangles, normal +z, kind terrain).
std::size_t add_flat_ground(TriangleMesh& mesh, double xmin, double ymin, double xmax, double ymax, double height);
/// Closed axis-aligned box [lo, hi] (12 triangles: four walls, top and bottom).
std::size_t add_box(TriangleMesh& mesh, const Vec3& lo, const Vec3& hi);
/// One-sided quad a-b-c-d (planar, convex), facing the side from which a→b→c→d is counter-clockwise.
std::size_t add_wall(TriangleMesh& mesh, const std::array<Vec3, 4>& corners);
/// Zero-thickness two-sided screen: the quad and its reversed twin (their shared border edges are half-planes).
std::size_t add_screen(TriangleMesh& mesh, const std::array<Vec3, 4>& corners);
/// A wedge with a vertical edge at (x, y), z ∈ [z0, z1]: a closed triangular prism whose two faces leave the
/// edge at azimuths face0_deg and face1_deg (counter-clockwise from +x; the solid spans face0 → face1
/// counter-clockwise, interior angle in (0°, 180°)) with length `length_m`.
std::size_t add_wedge(TriangleMesh& mesh, double x, double y, double z0, double z1, double face0_deg,
                      double face1_deg, double length_m);

}  // namespace umbra::modeling
