// The ray-tracing scene: the mesh in Embree (float, local frame), a material per triangle. Embree stays inside.
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include "umbra/geo/vec.hpp"
#include "umbra/modeling/mesh.hpp"
#include "umbra/raytrace/materials.hpp"

namespace umbra::raytrace {

struct Hit {
    bool hit = false;
    double distance = 0;       ///< along the (unit) direction, metres
    std::uint32_t triangle = 0;
};

/// Owns an Embree device and scene built from a TriangleMesh. Queries are thread-safe.
class RayScene {
public:
    /// `material_of_triangle[t]` indexes `materials`. Throws InternalError when Embree fails.
    RayScene(const modeling::TriangleMesh& mesh, std::vector<Material> materials,
             std::vector<std::uint16_t> material_of_triangle);
    ~RayScene();
    RayScene(const RayScene&) = delete;
    RayScene& operator=(const RayScene&) = delete;

    /// First hit along origin + t·direction for t in (t_min, t_max). `direction` must be a unit vector.
    Hit intersect(const Vec3& origin, const Vec3& direction, double t_min, double t_max) const;
    /// True when something blocks origin + t·direction for t in (t_min, t_max).
    bool occluded(const Vec3& origin, const Vec3& direction, double t_min, double t_max) const;
    /// Occlusion of up to 16 rays at once (Embree packets); `blocked[i]` is set for each valid ray.
    void occluded16(const Vec3* origins, const Vec3* directions, const double* t_max, int count, bool* blocked) const;

    const modeling::TriangleMesh& mesh() const { return m_mesh; }
    const Material& material_of(std::uint32_t triangle) const { return m_materials[m_material_of_triangle[triangle]]; }
    const std::vector<Material>& materials() const { return m_materials; }

private:
    struct Impl;
    std::unique_ptr<Impl> m_impl;
    const modeling::TriangleMesh& m_mesh;
    std::vector<Material> m_materials;
    std::vector<std::uint16_t> m_material_of_triangle;
};

}  // namespace umbra::raytrace
