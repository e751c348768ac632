// Diffraction in series: the pieces of the double-diffraction (D-D) mechanism that a test can call on its own —
// the exact path over two edges and the slope-diffraction coefficients. The candidate generator and the field
// stage's slope term are private (raytrace/src/diffraction_series.cpp).
//
// D-D by the UTD in series (Kouyoumjian & Pathak 1974): the first edge's diffracted wave, astigmatic (caustics at
// the first edge and at its own ρ_e), is the incident wave of the second edge, whose spreading uses that wave's
// curvature in the second edge's plane of incidence (exact for skew edges, and reciprocal: the product of the
// spreadings is symmetric in s₁, s₃). Its distance parameter is L₂ = s₂s₃/(s₂ + s₃)·sin²β₂ (the wave from the
// first edge's caustic): K-P's astigmatic L for parallel edges, and unlike it reciprocal for skew ones
// (path_geometry.hpp GeometryInteraction::astigmatic). Where the second edge
// lies in the first one's transition zone the incident field is not ray-optical; the slope-diffraction term
// (Andersen 1997, "UTD multiple-edge transition zone diffraction", IEEE Trans. AP 45(7):1093–1097; the slope
// coefficient of Veruttipong 1990 / Holm 2000 "A new heuristic UTD diffraction coefficient for nonperfectly
// conducting wedges", IEEE Trans. AP 48(8)) adds
//     u₂ = [D₂·u₁ + (1/(jk sin β₂))·∂D₂/∂φ₂'·∂u₁/∂n]·A₂·e^{−jks₃},   ∂u₁/∂n = (n̂·φ̂₁)/(s₂ sin β₁)·∂u₁/∂φ₁,
// n̂ the direction of increasing φ₂' at the second edge, φ̂₁ the first edge's azimuthal unit vector there.
// Validation (tests/raytrace/test_double_diffraction.cpp, two knife edges against the Fresnel–Kirchhoff double
// integral): within 0.35 dB where one edge dominates and 0.45 dB where both are deep in each other's shadow; in
// each other's transition zone (both edges near grazing) the UTD in series stays approximate — errors up to ~4.7 dB
// with the slope terms (8.2 dB without) at grazing with a short middle spacing.
#pragma once
#include <complex>

#include "umbra/base/vec.hpp"
#include "umbra/raytrace/edges.hpp"
#include "umbra/raytrace/utd.hpp"

namespace umbra::raytrace {

/// ∂D/∂φ and ∂D/∂φ' of the wedge coefficient utd_wedge() (same arguments; the face factors held constant), from
/// the analytic derivative of each cot·F term of K-P 1974 eq. 25 (F'(X) = F·(j + 1/2X) − j), and within 1e-5 rad
/// of a shadow or reflection boundary from the derivative of K-P eq. 27's boundary form (−2jnkL per unit ε).
struct UtdSlope {
    UtdCoefficients d_phi, d_phi_p;   ///< [√m / rad]
};
UtdSlope utd_wedge_slope(double n, double k, double L, double phi, double phi_p, double beta0,
                         const WedgeFaces& faces = {});

/// Exact D-D point pair: Q₁ = e1.a + s1·e1.e, Q₂ = e2.a + s2·e2.e making the path from the source (a point, or a
/// plane wave along −u when `plane`) through Q₁, Q₂ to `target` stationary (Keller's law at both edges), by
/// Newton's method on the path length, which is convex in (s1, s2). True when it converges with both points on
/// their edges (s ∈ [0, length)).
bool double_keller_points(const Edge& e1, const Edge& e2, bool plane, const Vec3& source, const Vec3& u,
                          const Vec3& target, double& s1, double& s2);

/// A necessary condition for double_keller_points() to succeed, in a few hundred flops (no iteration to
/// convergence): at the stationary path Q₁ is the single-edge Keller point of the first edge for the source and the
/// target Q₂, and Q₂ that of the second edge for the source Q₁ and `target` (s = s_s + (s_t − s_s)·r_s/(r_s + r_t)
/// for a point source, s = s_t − r_t·cot β₀ for a plane wave). With Q₂ anywhere on a part of the second edge, the
/// abscissa s_t and the distance r_t of Q₂ to the first edge's line span intervals (exact: linear, and convex with
/// its minimum in closed form), and s is monotone in each, so s₁ lies within the values at the rectangle's corners;
/// that range, clipped to the first edge, bounds Q₁ and so s₂ the same way; three such passes, each edge's part
/// starting as the edge extended by δ = 1 cm (+ 1e-6 of the path's scale: far above the solver's stopping
/// tolerance) at both ends. False when a part becomes empty. Near-degenerate cones (a point within 1 mm of an
/// edge's line, a plane wave within 1e-3 rad of the first edge) are kept (true). Also false for two edges meeting at
/// a corner (a shared end) that is the path length's sharp minimum (0 strictly inside its subdifferential there,
/// by more than 1e-6): the length then has no stationary point, and the solver runs to its iteration limit without
/// converging (on Taunton, most of the pairs of adjacent edges of one building).
bool double_keller_possible(const Edge& e1, const Edge& e2, bool plane, const Vec3& source, const Vec3& u,
                            const Vec3& target);

}  // namespace umbra::raytrace
