// The double-diffraction (D-D) candidate stage and the field stage's slope term (diffraction_series.cpp).
// Private to umbra_raytrace.
#pragma once
#include <cstdint>
#include <vector>

#include "internal/field_vector.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/path_geometry.hpp"

namespace umbra::raytrace::internal {

struct Context;

/// Candidate structures of D-D (tracer.hpp "Multipath"): per edge whether the source lights it and sample points;
/// in large scenes (an edge index) per second edge the first edges that may reach it.
struct DoubleDiffractionIndex {
    std::vector<char> lit;                      ///< per edge: the source is in its exterior (and, indexed, sees it)
    std::vector<Vec3> samples;                  ///< per edge: 3 points 1 mm off the edge (t = 0.1, 0.5, 0.9)
    bool indexed = false;
    /// Not indexed, up to 2048 edges: pair_ok[i2·E + i1], the receiver-independent tests of (E₁, E₂) = (i1, i2).
    std::vector<std::uint8_t> pair_ok;
    /// Indexed: CSR, second edge → first edges, in ascending order of `partner_key` (the estimated length source →
    /// first edge's midpoint → second edge's midpoint; ties by index).
    std::vector<std::uint32_t> offsets, partners;
    std::vector<double> partner_key;
};

/// Builds c.double_diffraction (after build_multipath: needs the edges and, in large scenes, the edge index).
void build_double_diffraction(Context& c);

/// Candidate stage, D-D: appends the receiver's source → edge → edge → receiver geometries. `out` holds its
/// geometries so far (single diffractions included): they decide the side of a shadow boundary.
void double_diffraction_paths(const Context& c, const Vec3& rx, std::vector<PathGeometry>& out);

/// The slope-diffraction term of a D-D path at its second edge: (1/jk)·∂D₂/∂φ₂'·∂E₁/∂n·A₂·e^{−jks₂} with ∂E₁/∂n
/// from the first edge's ∂D₁/∂φ₁ applied to `e_first`, the field incident on the first edge
/// (umbra/raytrace/diffraction_series.hpp).
Field slope_diffraction(const GeometryInteraction& first, const GeometryInteraction& second,
                        const std::vector<Material>& materials, double frequency_hz, double k, const Field& e_first);

}  // namespace umbra::raytrace::internal
