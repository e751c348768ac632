// Diffracting edges and planar faces of a scene mesh.
#pragma once
#include <cstdint>
#include <vector>

#include "umbra/base/vec.hpp"
#include "umbra/base/mesh.hpp"

namespace umbra::raytrace {

/// A straight wedge edge a→b between face 0 and face n. Local edge frame: ê = (b − a)/|b − a|, x̂ = f0 (in face 0,
/// perpendicular to the edge, pointing into the face), ŷ = n0 (face 0's outward normal), ê = x̂ × ŷ; angles φ are
/// measured from face 0 about ê through the exterior, which spans φ ∈ [0, nπ]. Face n lies at φ = nπ.
struct Edge {
    Vec3 a, b;
    Vec3 e;                     ///< unit direction a → b
    Vec3 f0, n0;                ///< face 0: in-face direction away from the edge, outward normal
    Vec3 nn;                    ///< face n: outward normal
    double n = 2;               ///< exterior angle / π, in (1, 2]
    double length = 0;
    std::uint32_t tri0 = 0, trin = 0;   ///< the triangles holding face 0 and face n
};

/// Wedges of the mesh: edges shared by exactly two triangles whose exterior angle is at least 180° + min_turn_deg
/// (convex edges only), including a triangle and its reversed twin (a zero-thickness screen, n = 2). Edges of
/// one triangle only (the mesh border) and non-manifold edges are not wedges. Order: by vertex pair, deterministic.
std::vector<Edge> extract_edges(const TriangleMesh& mesh, double min_turn_deg);

/// Exterior angle φ ∈ [0, 2π) of point p about the edge (edge frame above).
double edge_angle(const Edge& edge, const Vec3& p);

/// Planar faces: triangles grouped when they share an edge and lie in the same plane (normals within 1e-9 rad,
/// distance within 1e-6 m). face_of_triangle[t] indexes faces.
struct PlanarFace {
    Vec3 n;                      ///< unit outward normal
    double d = 0;                ///< plane: n·x = d
    double area = 0;
    std::vector<std::uint32_t> triangles;
    Vec3 lo, hi;                 ///< bounding box
};
struct PlanarFaces {
    std::vector<PlanarFace> faces;
    std::vector<std::uint32_t> face_of_triangle;
};
PlanarFaces planar_faces(const TriangleMesh& mesh);

}  // namespace umbra::raytrace
