// Candidate search for reflections off steep triangles (walls): a 2-D uniform grid over the receivers in which
// each steep triangle is entered into every cell its reflected beam can reach. Conservative: the tracer makes each
// candidate exact (image method) and drops those without a specular point.
#pragma once
#include <cstdint>
#include <vector>

#include "umbra/base/vec.hpp"
#include "umbra/raytrace/scene.hpp"
#include "umbra/raytrace/tracer.hpp"

namespace umbra::raytrace::internal {

/// A steep triangle with what the exact test needs, in double.
struct SteepTriangle {
    std::uint32_t triangle;
    Vec3 a, b, c;
    Vec3 n;          ///< unit outward normal
    Vec3 k_r;        ///< plane wave: reflected propagation direction; point source: image of the source
};

class SteepIndex {
public:
    /// Builds the index for one source and receiver set. `steep_normal_z`: triangles with |n_z| below it are steep.
    /// Runs on up to thread_count(threads) workers (umbra/base/parallel.hpp); the result does not depend on the
    /// thread count.
    SteepIndex(const RayScene& scene, const Source& source, const std::vector<Vec3>& receivers,
               double max_distance_m, double steep_normal_z, int threads);

    /// Candidates (indices into triangles()) for a receiver at `p`, sorted.
    const std::uint32_t* begin(const Vec3& p, const std::uint32_t*& end) const;
    const std::vector<SteepTriangle>& triangles() const { return m_triangles; }
    std::size_t entries() const { return m_ids.size(); }

private:
    std::int64_t cell_of(double x, double y) const;
    std::vector<SteepTriangle> m_triangles;
    double m_x0 = 0, m_y0 = 0, m_cell = 8;
    int m_nx = 0, m_ny = 0;
    std::vector<std::uint64_t> m_offsets;   ///< CSR over cells
    std::vector<std::uint32_t> m_ids;
};

}  // namespace umbra::raytrace::internal
