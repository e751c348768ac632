// Diffraction in series (D-D): candidate search, exact geometry (two Keller points), validation, PathGeometry
// records; and the slope-diffraction term the field stage adds at the second edge (diffraction_series.hpp).
//
// Candidates (tracer.hpp "Multipath"). A D-D path source → E₁ → E₂ → receiver needs the source in E₁'s exterior,
// E₂ in E₁'s and E₁ in E₂'s, the receiver in E₂'s, E₂ within max_diffraction_distance_m of the receiver and E₁
// within it of E₂. Small scenes (no edge index, ≤ 512 edges): every ordered pair passing those exact angle tests.
// Large scenes: E₁ among the edges the source lights (in the exterior, and one of 3 sample points on the edge
// seen), E₂ among the edges of the receiver's cell of the edge index with one of its 3 samples seen from the
// receiver, and (E₁, E₂) among the precomputed partners (within the distance, each in the other's exterior, one of
// 3 sample pairs mutually visible). In both, at most max_double_diffraction_pairs pairs per receiver are made exact:
// those of the shortest estimated path (source → E₁'s midpoint → E₂'s midpoint → receiver; ties by edge index).
// The samples are a bounded search, not a proof: an edge pair seen only between the samples is missed.
// Cost (none of it changes a result): small scenes test the receiver-independent pair conditions once (a pair
// table); large ones cast the visibility rays of the kept candidates' second edges only; and every kept pair goes
// through double_keller_possible() (Keller ranges, and the corner certificates) before Newton's method, which on
// Taunton rejects most of them (most of the solver's time was pairs of adjacent, nearly collinear roof edges, on
// which it ran to its iteration limit).
#include "internal/diffraction_series.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <limits>
#include <tuple>

#include "internal/context.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/base/parallel.hpp"
#include "umbra/raytrace/diffraction_series.hpp"

namespace umbra::raytrace {

namespace {

using Complex = std::complex<double>;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::size_t kPairTableEdges = 2048;   // small scenes: a pair table up to this many edges (4 MiB)

/// d/dβ of cot((π + sβ)/2n)·F(kL·a^s(β)) (utd.cpp's term of K-P 1974 eq. 25, sign s = ±1).
Complex cot_f_slope(double n, double kL, double beta, int sign) {
    const double N = std::round((beta + sign * pi) / (2 * pi * n));
    const double eps = sign > 0 ? pi + beta - 2 * pi * n * N : pi - beta + 2 * pi * n * N;
    if (std::abs(eps) < 1e-5) {
        // K-P eq. 27: cot·F ≈ n[√(2πkL)·sgn ε − 2kLε·e^{jπ/4}]·e^{jπ/4}, so d/dε = −2jnkL, dε/dβ = s.
        return Complex(0, -2 * n * kL * sign);
    }
    const double x = (pi + sign * beta) / (2 * n);
    const double sx = std::sin(x);
    const double cot = std::cos(x) / sx;
    const double u = (2 * pi * n * N - beta) / 2;
    const double a = 2 * std::cos(u) * std::cos(u);
    const double X = kL * a;
    const Complex F = utd_transition(X);
    // F'(X) = F·(j + 1/(2X)) − j (from F = 2j√X·e^{jX}·∫_{√X}^∞ e^{−jτ²}dτ); a'(β) = sin(2πnN − β).
    const Complex Fp = X > 0 ? F * Complex(0.5 / X, 1.0) - Complex(0, 1) : Complex(0);
    return -(sign / (2 * n)) / (sx * sx) * F + cot * Fp * kL * std::sin(2 * pi * n * N - beta);
}

double edge_phi(const Edge& e, const Vec3& p) { return edge_angle(e, p); }

Vec3 bisector_of(const Edge& e) {
    const double a = 0.5 * e.n * pi;
    return std::cos(a) * e.f0 + std::sin(a) * e.n0;
}

}  // namespace

UtdSlope utd_wedge_slope(double n, double k, double L, double phi, double phi_p, double beta0,
                         const WedgeFaces& faces) {
    const double kL = k * L;
    const Complex pre = -std::polar(1.0, -pi / 4) / (2 * n * std::sqrt(2 * pi * k) * std::sin(beta0));
    const double bm = phi - phi_p, bp = phi + phi_p;
    const Complex t1 = cot_f_slope(n, kL, bm, +1), t2 = cot_f_slope(n, kL, bm, -1);
    const Complex t3 = cot_f_slope(n, kL, bp, +1), t4 = cot_f_slope(n, kL, bp, -1);
    // ∂(φ − φ')/∂φ = 1, ∂(φ − φ')/∂φ' = −1; ∂(φ + φ')/∂φ = ∂(φ + φ')/∂φ' = 1.
    UtdSlope s;
    s.d_phi.soft = pre * (t1 + t2 + faces.rn_soft * t3 + faces.r0_soft * t4);
    s.d_phi.hard = pre * (t1 + t2 + faces.rn_hard * t3 + faces.r0_hard * t4);
    s.d_phi_p.soft = pre * (-t1 - t2 + faces.rn_soft * t3 + faces.r0_soft * t4);
    s.d_phi_p.hard = pre * (-t1 - t2 + faces.rn_hard * t3 + faces.r0_hard * t4);
    return s;
}

bool double_keller_points(const Edge& e1, const Edge& e2, bool plane, const Vec3& source, const Vec3& u,
                          const Vec3& target, double& s1, double& s2) {
    // L(s1, s2) = |Q₁ − S| (plane wave: −u·Q₁) + |Q₂ − Q₁| + |R − Q₂|: a sum of norms of affine maps, convex.
    struct Eval {
        double L, g1, g2, h11, h22, h12;
        bool ok;
    };
    auto eval = [&](double a, double b) {
        Eval r{};
        const Vec3 Q1 = e1.a + a * e1.e, Q2 = e2.a + b * e2.e;
        const Vec3 d1 = Q2 - Q1, d2 = target - Q2;
        const double l1 = norm(d1), l2 = norm(d2);
        r.ok = l1 > 1e-12 && l2 > 1e-12;
        if (!r.ok) return r;
        const double c11 = dot(e1.e, d1) / l1, c21 = dot(e2.e, d1) / l1, c22 = dot(e2.e, d2) / l2;
        double L0 = 0, g0 = 0, h0 = 0;
        if (plane) {
            L0 = -dot(u, Q1);
            g0 = -dot(u, e1.e);
        } else {
            const Vec3 d0 = Q1 - source;
            const double l0 = norm(d0);
            if (!(l0 > 1e-12)) return r.ok = false, r;
            const double c0 = dot(e1.e, d0) / l0;
            L0 = l0, g0 = c0, h0 = (1 - c0 * c0) / l0;
        }
        r.L = L0 + l1 + l2;
        r.g1 = g0 - c11;
        r.g2 = c21 - c22;
        r.h11 = h0 + (1 - c11 * c11) / l1;
        r.h22 = (1 - c21 * c21) / l1 + (1 - c22 * c22) / l2;
        r.h12 = -(dot(e1.e, e2.e) - c11 * c21) / l1;
        return r;
    };
    double a = 0.5 * e1.length, b = 0.5 * e2.length;
    const double scale = 1 + e1.length + e2.length + norm(target - e2.a) + (plane ? 0.0 : norm(source - e1.a));
    Eval cur = eval(a, b);
    if (!cur.ok) return false;
    for (int it = 0; it < 100; ++it) {
        if (std::abs(cur.g1) < 1e-13 && std::abs(cur.g2) < 1e-13) break;
        const double det = cur.h11 * cur.h22 - cur.h12 * cur.h12;
        double da, db;
        if (det > 1e-300 && cur.h11 > 0) {
            da = -(cur.h22 * cur.g1 - cur.h12 * cur.g2) / det;
            db = -(cur.h11 * cur.g2 - cur.h12 * cur.g1) / det;
        } else {
            da = -cur.g1 * scale, db = -cur.g2 * scale;   // degenerate curvature: a gradient step
        }
        // Backtracking (Armijo) on the convex length.
        const double slope = cur.g1 * da + cur.g2 * db;
        double t = 1;
        Eval next{};
        for (; t > 1e-12; t *= 0.5) {
            next = eval(a + t * da, b + t * db);
            if (next.ok && next.L <= cur.L + 1e-4 * t * slope + 1e-15 * std::abs(cur.L)) break;
        }
        if (!(t > 1e-12) || !next.ok) return false;
        a += t * da, b += t * db;
        cur = next;
        if (std::abs(a) > 1e3 * scale || std::abs(b) > 1e3 * scale) return false;   // the minimum is at infinity
        if (std::abs(t * da) + std::abs(t * db) < 1e-13 * scale) break;
    }
    if (!(std::abs(cur.g1) < 1e-9 && std::abs(cur.g2) < 1e-9)) return false;
    if (!(a >= 0 && a < e1.length && b >= 0 && b < e2.length)) return false;
    s1 = a, s2 = b;
    return true;
}

namespace {

struct Range {
    double lo, hi;
};

/// Over the points p0 + t·(p1 − p0), t ∈ [0, 1]: the abscissa along the line a + s·ê (linear in t: the ends) and
/// the distance to that line (convex in t: the larger end, and the minimum in closed form).
void abscissa_and_distance(const Vec3& a, const Vec3& e, const Vec3& p0, const Vec3& p1, Range& st, Range& rt) {
    const Vec3 d0 = p0 - a, d1 = p1 - a;
    const double l0 = dot(d0, e), l1 = dot(d1, e);
    st = {std::min(l0, l1), std::max(l0, l1)};
    const Vec3 q0 = d0 - l0 * e, q1 = d1 - l1 * e, w = q1 - q0;
    const double r0 = norm(q0), r1 = norm(q1), ww = dot(w, w);
    double r_min = std::min(r0, r1);
    if (ww > 0) r_min = std::min(r_min, norm(q0 + std::clamp(-dot(q0, w) / ww, 0.0, 1.0) * w));
    rt = {r_min, std::max(r0, r1)};
}

/// The range of f over the rectangle x × y, f monotone in each argument: its four corners.
template <class F>
Range corners(const F& f, const Range& x, const Range& y) {
    Range r{kInf, -kInf};
    for (double a : {x.lo, x.hi})
        for (double b : {y.lo, y.hi}) {
            const double v = f(a, b);
            r.lo = std::min(r.lo, v), r.hi = std::max(r.hi, v);
        }
    return r;
}

}  // namespace

bool double_keller_possible(const Edge& e1, const Edge& e2, bool plane, const Vec3& source, const Vec3& u,
                            const Vec3& target) {
    const double scale = 1 + e1.length + e2.length + norm(target - e2.a) + (plane ? 0.0 : norm(source - e1.a));
    const double delta = 1e-2 + 1e-6 * scale;   // the solver's s within δ of the exact stationary point
    const double eps = 1e-9 * scale;              // rounding of the ranges
    // Constants of E₁'s source (plane wave: cot β₀; point: abscissa and distance) and of E₂'s target.
    double cot = 0, ss1 = 0, rs1 = 0;
    if (plane) {
        const double cb = -dot(u, e1.e), sb = std::sqrt(std::max(0.0, 1 - cb * cb));
        if (sb < 1e-3) return true;
        cot = cb / sb;
    } else {
        const Vec3 d = source - e1.a;
        ss1 = dot(d, e1.e), rs1 = norm(d - ss1 * e1.e);
    }
    const Vec3 dt = target - e2.a;
    const double st2 = dot(dt, e2.e), rt2 = norm(dt - st2 * e2.e);
    // Edges meeting at a corner P (a shared end): L is not differentiable at Q₁ = Q₂ = P, and P is its minimum
    // when 0 is in its subdifferential there: some |w| ≤ 1 with ê₁·w = ê₁·k₁ and ê₂·w = ê₂·k₃ (k₁ the incident
    // direction at P, k₃ = P → target), i.e. z = (ê₁·k₁, ê₂·k₃) inside the ellipse zᵀG⁻¹z ≤ 1, G = [[1, c], [c, 1]],
    // c = ê₁·ê₂ (the image of the unit ball). Strictly inside, P is a sharp minimum (|∇L| ≥ (1 − √q)·√(1 − |c|) > 0
    // everywhere else, L convex): no stationary point, the solver cannot converge.
    auto same = [](const Vec3& p, const Vec3& q) { return p.x == q.x && p.y == q.y && p.z == q.z; };
    const bool at_a = same(e1.a, e2.a) || same(e1.a, e2.b);
    if (at_a || same(e1.b, e2.a) || same(e1.b, e2.b)) {
        const Vec3 P = at_a ? e1.a : e1.b;
        // Unit vectors u₁ = Q₁ → P and u₂ = P → Q₂ along the edges: Q₂ − Q₁ = d₁u₁ + d₂u₂ with d₁, d₂ ≥ 0 for
        // points on the edges, so for c_u = u₁·u₂ > 0 the middle leg k₂ makes u₁·k₂ ≥ c_u and u₂·k₂ ≥ c_u, and
        // Keller's law at a solution (|g| < 1e-9) needs u₁·k₁ ≥ c_u − 1e-9 and u₂·k₃ ≥ c_u − 1e-9. Both are
        // monotone along their edge (the angle to a fixed point), so their largest values are at the ends. This
        // rejects nearly collinear consecutive edges (a roof outline's small turns), where the solver otherwise
        // runs to its limit chasing Q₁ = Q₂ along the near-coincident lines.
        const Vec3 u1 = at_a ? -1.0 * e1.e : e1.e;
        const Vec3 u2 = same(P, e2.a) ? e2.e : -1.0 * e2.e;
        const double cu = dot(u1, u2);
        if (cu > 0) {
            auto k_in = [&](const Vec3& q) { return plane ? -u : normalized(q - source); };
            const double m1 = std::max(dot(u1, k_in(e1.a)), dot(u1, k_in(e1.b)));
            const double m3 = std::max(dot(u2, normalized(target - e2.a)), dot(u2, normalized(target - e2.b)));
            if (m1 < cu - 1e-7 || m3 < cu - 1e-7) return false;
        }
        const Vec3 to_target = target - P, from_source = P - source;
        if (norm(to_target) > 1e-6 && (plane || norm(from_source) > 1e-6)) {
            const Vec3 k1 = plane ? -u : normalized(from_source), k3 = normalized(to_target);
            const double a = dot(e1.e, k1), b = dot(e2.e, k3), cc = dot(e1.e, e2.e);
            if (1 - std::abs(cc) > 1e-6) {
                const double q = (a * a - 2 * cc * a * b + b * b) / (1 - cc * cc);
                if ((1 - std::sqrt(std::max(0.0, q))) * std::sqrt(1 - std::abs(cc)) > 1e-6) return false;
            }
        }
    }
    // Where the stationary point can be on each edge, narrowed in turn (each pass keeps it inside).
    Range s1{-delta, e1.length + delta}, s2{-delta, e2.length + delta};
    for (int pass = 0; pass < 3; ++pass) {
        // s₁ = Keller point of E₁ for the source and a target Q₂ on that part of E₂.
        Range st, rt;
        abscissa_and_distance(e1.a, e1.e, e2.a + s2.lo * e2.e, e2.a + s2.hi * e2.e, st, rt);
        Range k1;
        if (plane) {
            k1 = corners([&](double a, double r) { return a - r * cot; }, st, rt);
        } else {
            if (rs1 + rt.lo < 1e-3) return true;
            k1 = corners([&](double a, double r) { return ss1 + (a - ss1) * rs1 / (rs1 + r); }, st, rt);
        }
        s1 = {std::max(s1.lo, k1.lo - eps), std::min(s1.hi, k1.hi + eps)};
        if (s1.lo > s1.hi) return false;
        // s₂ = Keller point of E₂ for a point source Q₁ on that part of E₁ and the target.
        Range ss, rs;
        abscissa_and_distance(e2.a, e2.e, e1.a + s1.lo * e1.e, e1.a + s1.hi * e1.e, ss, rs);
        if (rs.lo + rt2 < 1e-3) return true;
        const Range k2 = corners([&](double a, double r) { return a + (st2 - a) * r / (r + rt2); }, ss, rs);
        s2 = {std::max(s2.lo, k2.lo - eps), std::min(s2.hi, k2.hi + eps)};
        if (s2.lo > s2.hi) return false;
    }
    return true;
}

namespace internal {

namespace {

/// Is p in the open exterior of edge e (φ ∈ (0, nπ))?
bool in_exterior(const Edge& e, const Vec3& p, double tol = 1e-9) {
    const double phi = edge_phi(e, p);
    return phi > tol && phi < e.n * pi - tol;
}

/// The source's direction as a point for edge_angle (plane wave: one metre towards the source).
Vec3 source_point(const Context& c, const Edge& e) { return c.plane ? e.a + c.u : c.source.position; }

Vec3 midpoint(const Edge& e) { return e.a + (0.5 * e.length) * e.e; }

/// Lower bound of the distance between two segments: between midpoints less both half lengths.
double distance_lower_bound(const Edge& a, const Edge& b) {
    return norm(midpoint(a) - midpoint(b)) - 0.5 * a.length - 0.5 * b.length;
}

/// The wedge of one diffraction record as the field stage evaluates it (field.cpp diffract): distance parameter,
/// β₀, Luebbers' face factors, the edge-fixed unit vectors and the spreading-phase factor of the diffracted leg.
struct WedgeOfRecord {
    double L = 0, beta0 = 0, sb = 0;
    WedgeFaces faces;
    Vec3 ph_i, be_i, ph_d, be_d;
    Complex spread;
};

WedgeOfRecord wedge_of(const GeometryInteraction& d, const std::vector<Material>& materials, double frequency_hz,
                       double k) {
    WedgeOfRecord w;
    const double cb = std::clamp(dot(d.k_in, d.edge_dir), -1.0, 1.0);
    w.beta0 = std::acos(cb);
    w.sb = std::sin(w.beta0);
    const double s = d.s_out_m, sp = d.s_in_m, sb2 = w.sb * w.sb;
    w.L = d.astigmatic ? s * sb2 / (1 + s * d.curvature_1)
          : std::isinf(sp) ? s * sb2
                           : s * sp * sb2 / (s + sp);
    // Luebbers' factors on the faces the incident and the diffracted rays see (field.cpp).
    const bool mirrored = d.phi_p > d.phi;
    const double a0 = mirrored ? d.phi : d.phi_p, an = mirrored ? d.wedge_n * pi - d.phi_p : d.wedge_n * pi - d.phi;
    const FresnelCoefficients g0 =
        reflection_coefficients(materials[d.material], frequency_hz, std::abs(std::sin(a0)) * w.sb);
    const FresnelCoefficients gn =
        reflection_coefficients(materials[d.material_n], frequency_hz, std::abs(std::sin(an)) * w.sb);
    w.faces.r0_soft = g0.te, w.faces.r0_hard = g0.tm, w.faces.rn_soft = gn.te, w.faces.rn_hard = gn.tm;
    w.ph_i = -normalized(cross(d.edge_dir, d.k_in));
    w.be_i = cross(d.k_in, w.ph_i);
    w.ph_d = normalized(cross(d.edge_dir, d.k_out));
    w.be_d = cross(d.k_out, w.ph_d);
    const double A = d.astigmatic ? 1.0 / std::sqrt(s * (1 + s * d.curvature_e))
                     : std::isinf(sp) ? 1.0 / std::sqrt(s)
                                      : std::sqrt(sp / (s * (s + sp)));
    w.spread = A * std::polar(1.0, -k * s);
    return w;
}

/// Exactly on a shadow boundary of either edge (within 1e-9 rad) the UTD term jumps by the field of the path that
/// skips that edge (a single diffraction at the other edge): moves φ by 1e-7 rad to the lit side when that path was
/// found, to the shadow side otherwise (as multipath.cpp settle_boundaries does with the LOS path).
double settle(double phi, double phi_p, bool counterpart) {
    const double tol = 1e-9, nudge = 1e-7;
    if (std::abs(phi - phi_p - pi) < tol) return counterpart ? phi - nudge : phi + nudge;   // lit: φ − φ' < π
    if (std::abs(phi_p - phi - pi) < tol) return counterpart ? phi + nudge : phi - nudge;
    return phi;
}

/// Small scenes: can (E₁, E₂) = (i1, i2) be a D-D pair for some receiver? E₁ lit, the two within D (lower bound),
/// each in the other's exterior (one of 3 samples). Receiver-independent.
bool pair_may_diffract(const Context& c, const DoubleDiffractionIndex& ix, std::uint32_t i1, std::uint32_t i2) {
    if (i1 == i2 || !ix.lit[i1]) return false;
    const Edge& e1 = c.edges[i1];
    const Edge& e2 = c.edges[i2];
    if (distance_lower_bound(e1, e2) > c.options.max_diffraction_distance_m) return false;
    bool facing12 = false, facing21 = false;
    for (int s = 0; s < 3; ++s) {
        facing12 |= in_exterior(e1, ix.samples[3 * i2 + std::size_t(s)], 0);
        facing21 |= in_exterior(e2, ix.samples[3 * i1 + std::size_t(s)], 0);
    }
    return facing12 && facing21;
}

struct Candidate {
    double estimate;
    std::uint32_t e1, e2;
    std::uint32_t sec = 0;   // indexed search: the second edge's place in the receiver's list
};

/// One D-D path over (i1, i2), if it exists.
void try_double(const Context& c, std::uint32_t i1, std::uint32_t i2, const Vec3& rx,
                const std::vector<char>& has_single, std::vector<PathGeometry>& out) {
    const Edge& e1 = c.edges[i1];
    const Edge& e2 = c.edges[i2];
    double s1, s2;
    // The cheap necessary test first (most candidates fail it), then the exact solver.
    if (!double_keller_possible(e1, e2, c.plane, c.source.position, c.u, rx)) return;
    if (!double_keller_points(e1, e2, c.plane, c.source.position, c.u, rx, s1, s2)) return;
    const Vec3 Q1 = e1.a + s1 * e1.e, Q2 = e2.a + s2 * e2.e;
    const double D = c.options.max_diffraction_distance_m;
    const double l2 = norm(Q2 - Q1), l3 = norm(rx - Q2);
    if (l2 > D || l3 > D) return;
    const Vec3 k1 = c.plane ? c.k_i : normalized(Q1 - c.source.position);
    const Vec3 k2 = (Q2 - Q1) / l2, k3 = (rx - Q2) / l3;
    // β₀ away from 0 and π at both edges (Keller cone defined).
    if (norm(cross(e1.e, k1)) < 1e-9 || norm(cross(e2.e, k2)) < 1e-9) return;
    const double phi1_p = edge_phi(e1, Q1 - k1), phi2_p = edge_phi(e2, Q2 - k2);
    double phi1 = edge_phi(e1, Q2), phi2 = edge_phi(e2, rx);
    if (!(phi1_p > 1e-9 && phi1_p < e1.n * pi - 1e-9) || !(phi2_p > 1e-9 && phi2_p < e2.n * pi - 1e-9)) return;
    if (!(phi1 >= 0 && phi1 <= e1.n * pi) || !(phi2 >= 0 && phi2 <= e2.n * pi)) return;
    // Legs, each end 1 mm off its edge along the exterior bisector.
    const Vec3 Q1o = Q1 + 1e-3 * bisector_of(e1), Q2o = Q2 + 1e-3 * bisector_of(e2);
    if (!segment_free(c, Q2o, rx) || !segment_free(c, Q1o, Q2o) || !source_leg_free(c, Q1o)) return;
    phi1 = settle(phi1, phi1_p, has_single[i2]);
    phi2 = settle(phi2, phi2_p, has_single[i1]);
    PathGeometry& p = out.emplace_back();
    p.type = PathType::diffraction;
    const double len1 = c.plane ? c.source.range_m - dot(c.u, Q1) : norm(Q1 - c.source.position);
    GeometryInteraction& d1 = add_edge_interaction(p, c, i1, Q1, k1, k2, phi1, phi1_p);
    d1.length_before_m = len1;
    d1.s_in_m = c.plane ? kInf : len1;
    d1.s_out_m = l2;
    GeometryInteraction& d2 = add_edge_interaction(p, c, i2, Q2, k2, k3, phi2, phi2_p);
    d2.length_before_m = len1 + l2;
    d2.s_out_m = l3;
    // The wave leaving E₁ has its caustics at E₁ (principal direction φ̂₁, radius s₂) and at ρ_e of E₁ behind Q₁
    // (direction β̂₁, radius s₂ + s₁; a plane wave: ∞). Its curvature in E₂'s edge-fixed plane of incidence (the
    // direction β̂₂' = ŝ₂ × φ̂₂') by Euler's formula: 1/ρ_e = (β̂₂'·φ̂₁)²/s₂ + (β̂₂'·β̂₁)²/(s₁ + s₂). The distance
    // parameter takes the caustic at E₁ (curvature_1 = 1/s₂).
    const Vec3 ph1 = normalized(cross(e1.e, k2)), be1 = cross(k2, ph1);
    const Vec3 ph2i = -normalized(cross(e2.e, k2)), be2i = cross(k2, ph2i);
    const double k_phi = 1 / l2, k_beta = c.plane ? 0.0 : 1 / (len1 + l2);
    d2.astigmatic = true;
    d2.curvature_1 = k_phi;
    d2.curvature_e = dot(be2i, ph1) * dot(be2i, ph1) * k_phi + dot(be2i, be1) * dot(be2i, be1) * k_beta;
    d2.s_in_m = d2.curvature_e > 0 ? 1 / d2.curvature_e : kInf;   // reported only: the curvatures decide
    d2.slope = c.options.slope_diffraction;
    p.length_m = len1 + l2 + l3;
    p.direct_length_m = direct_length(c, rx);
    p.departure = k1;
    p.arrival = k3;
}

}  // namespace

void build_double_diffraction(Context& c) {
    const auto t0 = std::chrono::steady_clock::now();
    auto ix = std::make_shared<DoubleDiffractionIndex>();
    const std::size_t E = c.edges.size();
    ix->indexed = c.edge_index != nullptr;
    ix->lit.assign(E, 0);
    ix->samples.resize(3 * E);
    parallel_for(E, 64, c.options.threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i != end; ++i) {
            const Edge& e = c.edges[i];
            const Vec3 off = 1e-3 * bisector_of(e);
            const double t[3] = {0.1, 0.5, 0.9};
            for (int k = 0; k < 3; ++k) ix->samples[3 * i + std::size_t(k)] = e.a + (t[k] * e.length) * e.e + off;
            bool lit = in_exterior(e, source_point(c, e));
            if (lit && ix->indexed) {
                lit = false;
                for (int k = 0; k < 3 && !lit; ++k) lit = source_leg_free(c, ix->samples[3 * i + std::size_t(k)]);
            }
            ix->lit[i] = lit ? 1 : 0;
        }
    });
    if (!ix->indexed && E <= kPairTableEdges) {
        // Small scenes: the receiver-independent pair tests once, not per receiver.
        ix->pair_ok.assign(E * E, 0);
        parallel_for(E, 8, c.options.threads, [&](std::size_t begin, std::size_t end) {
            for (std::size_t i2 = begin; i2 != end; ++i2)
                for (std::size_t i1 = 0; i1 < E; ++i1)
                    ix->pair_ok[i2 * E + i1] = pair_may_diffract(c, *ix, std::uint32_t(i1), std::uint32_t(i2)) ? 1 : 0;
        });
    }
    if (ix->indexed) {
        // Partners: for each second edge, the lit first edges within D, each in the other's exterior (one sample),
        // one of the 3 sample pairs mutually visible. Midpoints bucketed on a grid of cell D.
        const double D = c.options.max_diffraction_distance_m;
        double half_max = 0, xa = kInf, ya = kInf, xb = -kInf, yb = -kInf;
        for (const Edge& e : c.edges) {
            const Vec3 m = midpoint(e);
            half_max = std::max(half_max, 0.5 * e.length);
            xa = std::min(xa, m.x), xb = std::max(xb, m.x), ya = std::min(ya, m.y), yb = std::max(yb, m.y);
        }
        const double cell = std::max(D, 1.0);
        const int nx = E ? int((xb - xa) / cell) + 1 : 1, ny = E ? int((yb - ya) / cell) + 1 : 1;
        std::vector<std::uint32_t> offs(std::size_t(nx) * std::size_t(ny) + 1, 0), ids(E);
        auto cell_of = [&](const Vec3& m) {
            const int i = std::clamp(int((m.x - xa) / cell), 0, nx - 1), j = std::clamp(int((m.y - ya) / cell), 0, ny - 1);
            return std::size_t(j) * std::size_t(nx) + std::size_t(i);
        };
        for (std::size_t i = 0; i < E; ++i) ++offs[cell_of(midpoint(c.edges[i])) + 1];
        for (std::size_t k = 1; k < offs.size(); ++k) offs[k] += offs[k - 1];
        {
            std::vector<std::uint32_t> fill(offs.begin(), offs.end() - 1);
            for (std::size_t i = 0; i < E; ++i) ids[fill[cell_of(midpoint(c.edges[i]))]++] = std::uint32_t(i);
        }
        std::vector<std::vector<std::uint32_t>> lists(E);
        auto head = [&](std::uint32_t i1) {
            const Vec3 m1 = midpoint(c.edges[i1]);
            return c.plane ? -dot(c.u, m1) : norm(m1 - c.source.position);
        };
        parallel_for(E, 16, c.options.threads, [&](std::size_t begin, std::size_t end) {
            for (std::size_t i2 = begin; i2 != end; ++i2) {
                const Edge& e2 = c.edges[i2];
                const Vec3 m2 = midpoint(e2);
                const double reach = D + 0.5 * e2.length + half_max;
                const int r = int(std::ceil(reach / cell));
                const int ci = std::clamp(int((m2.x - xa) / cell), 0, nx - 1), cj = std::clamp(int((m2.y - ya) / cell), 0, ny - 1);
                auto& L = lists[i2];
                for (int j = std::max(0, cj - r); j <= std::min(ny - 1, cj + r); ++j)
                    for (int i = std::max(0, ci - r); i <= std::min(nx - 1, ci + r); ++i) {
                        const std::size_t b = std::size_t(j) * std::size_t(nx) + std::size_t(i);
                        for (std::uint32_t k = offs[b]; k < offs[b + 1]; ++k) {
                            const std::uint32_t i1 = ids[k];
                            if (i1 == i2 || !ix->lit[i1]) continue;
                            const Edge& e1 = c.edges[i1];
                            if (distance_lower_bound(e1, e2) > D) continue;
                            bool facing12 = false, facing21 = false;
                            for (int s = 0; s < 3; ++s) {
                                facing12 |= in_exterior(e1, ix->samples[3 * i2 + std::size_t(s)], 0);
                                facing21 |= in_exterior(e2, ix->samples[3 * i1 + std::size_t(s)], 0);
                            }
                            if (!facing12 || !facing21) continue;
                            bool seen = false;
                            for (int s = 0; s < 3 && !seen; ++s)
                                seen = segment_free(c, ix->samples[3 * i1 + std::size_t(s)], ix->samples[3 * i2 + std::size_t(s)]);
                            for (int s = 0; s < 3 && !seen; ++s)
                                seen = segment_free(c, ix->samples[3 * i1 + std::size_t(s)], ix->samples[3 * i2 + std::size_t(2 - s)]);
                            if (seen) L.push_back(i1);
                        }
                    }
                // In ascending order of the receiver-independent part of the estimate (ties by index).
                std::vector<std::pair<double, std::uint32_t>> keyed;
                keyed.reserve(L.size());
                for (std::uint32_t i1 : L) keyed.push_back({head(i1) + norm(m2 - midpoint(c.edges[i1])), i1});
                std::sort(keyed.begin(), keyed.end());
                for (std::size_t k = 0; k < L.size(); ++k) L[k] = keyed[k].second;
            }
        });
        ix->offsets.assign(E + 1, 0);
        for (std::size_t i = 0; i < E; ++i) ix->offsets[i + 1] = ix->offsets[i] + std::uint32_t(lists[i].size());
        ix->partners.reserve(ix->offsets[E]);
        for (const auto& L : lists) ix->partners.insert(ix->partners.end(), L.begin(), L.end());
        ix->partner_key.resize(ix->partners.size());
        for (std::size_t i2 = 0; i2 < E; ++i2)
            for (std::uint32_t k = ix->offsets[i2]; k < ix->offsets[i2 + 1]; ++k)
                ix->partner_key[k] = head(ix->partners[k]) + norm(midpoint(c.edges[i2]) - midpoint(c.edges[ix->partners[k]]));
    }
    c.double_diffraction = ix;
    if (std::getenv("UMBRA_TRACE_STATS"))
        std::fprintf(stderr, "[trace] D-D candidates: %zu lit edges, %zu pairs (%.2f s)\n",
                     std::size_t(std::count(ix->lit.begin(), ix->lit.end(), 1)), ix->partners.size(),
                     std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

void double_diffraction_paths(const Context& c, const Vec3& rx, std::vector<PathGeometry>& out) {
    if (!c.double_diffraction) return;
    const DoubleDiffractionIndex& ix = *c.double_diffraction;
    const std::size_t E = c.edges.size();
    const double D = c.options.max_diffraction_distance_m;
    // Edges with a single diffraction to this receiver: the counterparts of the D-D shadow boundaries.
    std::vector<char> has_single(E, 0);
    for (const PathGeometry& g : out)
        if (g.count == 1 && g.interactions[0].kind == Interaction::Kind::diffraction) has_single[g.interactions[0].edge] = 1;
    std::vector<Candidate> cand;
    const std::size_t cap = std::size_t(std::max(1, c.options.max_double_diffraction_pairs));
    auto shorter = [](const Candidate& a, const Candidate& b) {
        return std::tie(a.estimate, a.e1, a.e2) < std::tie(b.estimate, b.e1, b.e2);
    };
    auto head_of = [&](std::uint32_t i1) {
        const Vec3 m1 = midpoint(c.edges[i1]);
        return c.plane ? -dot(c.u, m1) : norm(m1 - c.source.position);
    };
    // Second edges by the exact exterior test and the distance to the receiver.
    auto second_ok = [&](std::uint32_t i2) {
        const Edge& e2 = c.edges[i2];
        if (!in_exterior(e2, rx, 0)) return false;
        const double t = std::clamp(dot(rx - e2.a, e2.e), 0.0, e2.length);
        return norm(rx - (e2.a + t * e2.e)) <= D;
    };
    if (!ix.indexed) {
        // Small scenes: every ordered pair through the exact angle tests.
        for (std::uint32_t i2 = 0; i2 < E; ++i2) {
            if (!second_ok(i2)) continue;
            const Edge& e2 = c.edges[i2];
            const Vec3 m2 = midpoint(e2);
            const double tail = norm(rx - m2);
            for (std::uint32_t i1 = 0; i1 < E; ++i1) {
                const Edge& e1 = c.edges[i1];
                if (!ix.pair_ok.empty()) {
                    if (!ix.pair_ok[std::size_t(i2) * E + i1]) continue;
                } else if (!pair_may_diffract(c, ix, i1, i2)) {
                    continue;
                }
                cand.push_back({head_of(i1) + norm(m2 - midpoint(e1)) + tail, i1, i2, 0});
            }
        }
        if (cand.size() > cap) {
            std::nth_element(cand.begin(), cand.begin() + std::ptrdiff_t(cap), cand.end(), shorter);
            cand.resize(cap);
        }
    } else {
        // Large scenes: second edges in ascending order of the shortest estimate over their partners; the cap's
        // shortest candidates are kept in a heap, and a second edge whose shortest estimate cannot enter it is not
        // looked at (no visibility rays): the same set as sorting all candidates, for far fewer rays.
        struct Second {
            double best;
            std::uint32_t i2;
        };
        std::vector<Second> seconds;
        const auto [b, e] = edges_near(c, rx);
        for (const std::uint32_t* it = b; it != e; ++it) {
            const std::uint32_t i2 = *it;
            if (ix.offsets[i2] == ix.offsets[i2 + 1] || !second_ok(i2)) continue;
            // Partners in ascending key order: the first one has the shortest estimate.
            seconds.push_back({ix.partner_key[ix.offsets[i2]] + norm(rx - midpoint(c.edges[i2])), i2});
        }
        std::sort(seconds.begin(), seconds.end(),
                  [](const Second& x, const Second& y) { return std::tie(x.best, x.i2) < std::tie(y.best, y.i2); });
        // The cap's shortest candidates among the second edges the receiver sees (one of 3 samples): selected
        // first as if every second edge were seen, then the second edges of the kept candidates checked (rays); an
        // unseen one is dropped and the selection redone, until every kept candidate's second edge is seen. That
        // is the set the eager search (a visibility check of every second edge it looks at) finds, for the rays of
        // the kept edges only.
        std::vector<std::uint8_t> state(seconds.size(), 0);   // 0 unknown, 1 seen, 2 unseen
        for (;;) {
            cand.clear();
            for (std::size_t j = 0; j < seconds.size(); ++j) {
                const Second& sec = seconds[j];
                if (cand.size() >= cap && !(sec.best <= cand.front().estimate)) break;   // heap front: the worst kept
                if (state[j] == 2) continue;
                const std::uint32_t i2 = sec.i2;
                const double tail = norm(rx - midpoint(c.edges[i2]));
                for (std::uint32_t k = ix.offsets[i2]; k < ix.offsets[i2 + 1]; ++k) {
                    const std::uint32_t i1 = ix.partners[k];
                    const Candidate cd{ix.partner_key[k] + tail, i1, i2, std::uint32_t(j)};
                    // Ascending keys: once a candidate cannot enter the full heap, no later one of this edge can.
                    if (cand.size() >= cap && cand.front().estimate < cd.estimate) break;
                    if (cand.size() < cap) {
                        cand.push_back(cd);
                        std::push_heap(cand.begin(), cand.end(), shorter);
                    } else if (shorter(cd, cand.front())) {
                        std::pop_heap(cand.begin(), cand.end(), shorter);
                        cand.back() = cd;
                        std::push_heap(cand.begin(), cand.end(), shorter);
                    }
                }
            }
            bool all_seen = true;
            for (const Candidate& cd : cand) {
                std::uint8_t& st = state[cd.sec];
                if (st == 0) {
                    bool seen = false;
                    for (int s = 0; s < 3 && !seen; ++s) seen = segment_free(c, rx, ix.samples[3 * cd.e2 + std::size_t(s)]);
                    st = seen ? 1 : 2;
                }
                all_seen &= st == 1;
            }
            if (all_seen) break;
        }
    }
    // The kept candidates (the cap's shortest estimates, ties by edge index: deterministic) in (E₂, E₁) order.
    std::sort(cand.begin(), cand.end(), [](const Candidate& a, const Candidate& b) {
        return std::tie(a.e2, a.e1) < std::tie(b.e2, b.e1);
    });
    for (const Candidate& k : cand) try_double(c, k.e1, k.e2, rx, has_single, out);
}

Field slope_diffraction(const GeometryInteraction& first, const GeometryInteraction& second,
                        const std::vector<Material>& materials, double frequency_hz, double k, const Field& e_first) {
    const WedgeOfRecord w1 = wedge_of(first, materials, frequency_hz, k);
    const WedgeOfRecord w2 = wedge_of(second, materials, frequency_hz, k);
    // ∂E₁/∂φ₁ at the second edge: the first edge's dyadic with ∂D/∂φ (edge-fixed vectors held fixed).
    const UtdSlope d1 = utd_wedge_slope(first.wedge_n, k, w1.L, first.phi, first.phi_p, w1.beta0, w1.faces);
    const Field de1 = (scaled(w1.be_d, -d1.d_phi.soft * dot(e_first, w1.be_i)) +
                       scaled(w1.ph_d, -d1.d_phi.hard * dot(e_first, w1.ph_i))) *
                      w1.spread;
    // ∂/∂n along n̂ = φ̂₂' (the direction of increasing φ₂'): ∂φ₁/∂n = (n̂·φ̂₁)/(s₂ sin β₁).
    const double dphi_dn = dot(w2.ph_i, w1.ph_d) / (first.s_out_m * w1.sb);
    const Field den = de1 * dphi_dn;
    const UtdSlope d2 = utd_wedge_slope(second.wedge_n, k, w2.L, second.phi, second.phi_p, w2.beta0, w2.faces);
    // Oblique incidence: d = (1/(jk·sin β₀'))·∂D/∂φ' (|∂ŝ'/∂φ'| = sin β₀'); with the 1/sin β₁ above the term is
    // symmetric in the two edges (reciprocal).
    const Complex inv_jk = Complex(0, -1.0 / (k * w2.sb));
    return (scaled(w2.be_d, -d2.d_phi_p.soft * dot(den, w2.be_i)) + scaled(w2.ph_d, -d2.d_phi_p.hard * dot(den, w2.ph_i))) *
           (w2.spread * inv_jk);
}

}  // namespace internal
}  // namespace umbra::raytrace
