// Double diffraction (D-D): the slope coefficients against finite differences of the UTD coefficient, the exact
// two-edge path against Keller's law, and two parallel knife edges traced by the UTD in series against the
// Fresnel–Kirchhoff double integral (Vogler 1982's multiple knife-edge attenuation for N = 2, computed here
// independently by quadrature, and itself checked against the closed form at grazing incidence, Millington 1962:
// A = 1/4 + arcsin(ρ)/2π).
#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <complex>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "fixtures.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/raytrace/diffraction_series.hpp"
#include "umbra/raytrace/edges.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/scene.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "umbra/raytrace/utd.hpp"

using namespace umbra;
using namespace umbra::raytrace;
using namespace umbra::raytrace::fixtures;
using Complex = std::complex<double>;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// Fresnel–Kirchhoff (paraxial) field behind two absorbing half-planes, relative to free space: source and receiver
/// on the line y = 0, screen tops at heights h1, h2 above it, spacings d1 (source → screen 1), d2, d3 (screen 2 →
/// receiver), wavenumber k. E/E0 = ∫_{h1}^∞∫_{h2}^∞ e^{−j yᵀMy} dy / ∫_{R²} e^{−j yᵀMy} dy with
/// M = (k/2)[[1/d1 + 1/d2, −1/d2], [−1/d2, 1/d2 + 1/d3]] (the x integrals along the edges factor out and cancel);
/// the full integral is −jπ/√det M. The quarter-plane integral is taken on y = h + e^{−jπ/4}·t, t ∈ [0, ∞)² (Cauchy:
/// the integrand is entire and decays in between), where it decays as e^{−tᵀMt}: composite Gauss–Legendre.
Complex two_screen_fk(double k, double d1, double d2, double d3, double h1, double h2) {
    const double m11 = 0.5 * k * (1 / d1 + 1 / d2), m22 = 0.5 * k * (1 / d2 + 1 / d3), m12 = -0.5 * k / d2;
    const double det = m11 * m22 - m12 * m12;
    const double lmin = 0.5 * (m11 + m22) - std::sqrt(0.25 * (m11 - m22) * (m11 - m22) + m12 * m12);
    const double g1 = m11 * h1 + m12 * h2, g2 = m12 * h1 + m22 * h2;   // M h
    const double gn = std::sqrt(g1 * g1 + g2 * g2);
    // Real part of the exponent ≤ −λ_min|t|² + √2|Mh||t|: cut where it is below −45.
    const double T = (std::sqrt(2.0) * gn + std::sqrt(2 * gn * gn + 4 * 45 * lmin)) / (2 * lmin) + 1;
    const Complex w = std::polar(1.0, -kPi / 4);
    const Complex c0 = Complex(0, -1) * (m11 * h1 * h1 + 2 * m12 * h1 * h2 + m22 * h2 * h2);
    // 8-point Gauss–Legendre on each of P panels.
    static const double x8[8] = {-0.9602898564975363, -0.7966664774136267, -0.5255324099163290, -0.1834346424956498,
                                 0.1834346424956498,  0.5255324099163290,  0.7966664774136267,  0.9602898564975363};
    static const double w8[8] = {0.1012285362903763, 0.2223810344533745, 0.3137066458778873, 0.3626837833783620,
                                 0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763};
    const int P = 80;
    std::vector<double> t, wt;
    for (int p = 0; p < P; ++p)
        for (int i = 0; i < 8; ++i) {
            const double a = T * p / P, b = T * (p + 1) / P;
            t.push_back(0.5 * (a + b) + 0.5 * (b - a) * x8[i]);
            wt.push_back(0.5 * (b - a) * w8[i]);
        }
    Complex sum = 0;
    const Complex lin = Complex(0, -2) * w;
    for (std::size_t i = 0; i < t.size(); ++i)
        for (std::size_t j = 0; j < t.size(); ++j) {
            const double t1 = t[i], t2 = t[j];
            const double q = m11 * t1 * t1 + 2 * m12 * t1 * t2 + m22 * t2 * t2;
            sum += wt[i] * wt[j] * std::exp(c0 + lin * (g1 * t1 + g2 * t2) - q);
        }
    const Complex quarter = Complex(0, -1) * sum;   // dy = e^{−jπ/2} dt
    const Complex full = Complex(0, -kPi) / std::sqrt(det);
    return quarter / full;
}

/// Two two-sided PEC screens in the planes x = 0 and x = d2 (tops along y at heights h1, h2, 6 km wide, 3 km deep:
/// their other edges lie beyond the diffraction distance), source at (−d1, 0, 0), receiver at (d2 + d3, 0, 0).
/// Returns the traced E/E0 (co-polar sum over free space) and the paths' type names.
struct TwoScreens {
    Complex traced;
    std::vector<std::string> types;
};
TwoScreens trace_two_screens(double f, double d1, double d2, double d3, double h1, double h2, bool soft, bool slope,
                             bool double_diffraction = true) {
    MeshBuilder m;
    m.screen({0, -3000, -3000}, {0, 3000, -3000}, {0, 3000, h1}, {0, -3000, h1}, 0);
    m.screen({d2, -3000, -3000}, {d2, 3000, -3000}, {d2, 3000, h2}, {d2, -3000, h2}, 0);
    const RayScene scene(m.mesh, {material_by_name("perfect_electric_conductor")}, m.material);
    const Source src = point_source({-d1, 0, 0}, f, soft ? Source::Polarization::horizontal : Source::Polarization::vertical);
    TraceOptions opt;
    opt.diffraction = true;
    opt.double_diffraction = double_diffraction;
    opt.slope_diffraction = slope;
    opt.max_diffraction_distance_m = 1000;
    const Vec3 rx{d2 + d3, 0, 0};
    const auto r = trace(scene, src, {rx}, opt);
    const double k = 2 * kPi * f / speed_of_light_m_s, d = norm(rx - src.position);
    const Complex fs = speed_of_light_m_s / f / (4 * kPi * d) * std::polar(1.0, -k * d);
    TwoScreens out;
    out.traced = total(r[0]) / fs;
    for (const Path& p : r[0].paths) out.types.push_back(path_type_name(p));
    return out;
}

}  // namespace

TEST_CASE("slope diffraction coefficients: analytic derivatives against finite differences of the UTD coefficient",
          "[raytrace][utd][double_diffraction]") {
    const double k = 2 * kPi * 3.5e9 / speed_of_light_m_s;
    double worst = 0;
    WedgeFaces lossy;
    lossy.r0_soft = Complex(-0.6, 0.1), lossy.r0_hard = Complex(0.4, -0.2);
    lossy.rn_soft = Complex(-0.7, 0.05), lossy.rn_hard = Complex(0.3, 0.1);
    for (double n : {2.0, 1.5, 1.8})
        for (double phi_p : {0.3, 1.0, 2.0})
            for (double phi : {0.5, 2.2, 3.9, 4.6})
                for (const WedgeFaces& wf : {WedgeFaces{}, lossy}) {
                    if (phi > n * kPi || phi_p > n * kPi) continue;
                    // Stay 0.05 rad away from every shadow and reflection boundary (the coefficient jumps there).
                    bool near = false;
                    for (double b : {phi - phi_p - kPi, phi_p - phi - kPi, phi + phi_p - kPi, phi + phi_p - (2 * n - 1) * kPi})
                        near |= std::abs(b) < 0.05;
                    if (near) continue;
                    const double L = 37.0, beta0 = 1.2, h = 1e-6;
                    const UtdSlope s = utd_wedge_slope(n, k, L, phi, phi_p, beta0, wf);
                    const UtdCoefficients a = utd_wedge(n, k, L, phi + h, phi_p, beta0, wf),
                                          b = utd_wedge(n, k, L, phi - h, phi_p, beta0, wf);
                    const UtdCoefficients c = utd_wedge(n, k, L, phi, phi_p + h, beta0, wf),
                                          d = utd_wedge(n, k, L, phi, phi_p - h, beta0, wf);
                    const Complex fd[4] = {(a.soft - b.soft) / (2 * h), (a.hard - b.hard) / (2 * h),
                                           (c.soft - d.soft) / (2 * h), (c.hard - d.hard) / (2 * h)};
                    const Complex an[4] = {s.d_phi.soft, s.d_phi.hard, s.d_phi_p.soft, s.d_phi_p.hard};
                    for (int i = 0; i < 4; ++i) {
                        const double err = std::abs(fd[i] - an[i]) / (std::abs(fd[i]) + 1e-3);
                        INFO("n " << n << " phi " << phi << " phi' " << phi_p << " term " << i);
                        CHECK(err < 1e-5);
                        worst = std::max(worst, err);
                    }
                }
    std::printf("slope coefficients: worst relative difference to central differences %.2e\n", worst);
}

TEST_CASE("slope diffraction coefficient near a shadow boundary: the boundary form joins the analytic one",
          "[raytrace][utd][double_diffraction]") {
    // On either side of the ISB φ − φ' = π the derivative is continuous (only sgn ε jumps in the value); the
    // boundary form used within 1e-5 rad must agree with the analytic derivative just outside it.
    const double k = 2 * kPi * 3.5e9 / speed_of_light_m_s, n = 2, phi_p = 1.0, L = 50;
    const UtdSlope in = utd_wedge_slope(n, k, L, phi_p + kPi + 0.5e-5, phi_p, 1.3);
    for (double eps : {2e-5, 1e-4}) {
        const UtdSlope out = utd_wedge_slope(n, k, L, phi_p + kPi + eps, phi_p, 1.3);
        INFO("eps " << eps);
        CHECK(std::abs(out.d_phi.soft - in.d_phi.soft) / std::abs(in.d_phi.soft) < 0.02);
        CHECK(std::abs(out.d_phi_p.hard - in.d_phi_p.hard) / std::abs(in.d_phi_p.hard) < 0.02);
    }
}

TEST_CASE("double Keller points: the exact D-D path obeys Keller's law at both edges", "[raytrace][double_diffraction]") {
    // Two skew edges; the stationary path makes equal angles with each edge on both sides (cos β in = cos β out).
    Edge e1, e2;
    e1.a = {0, -20, 10}, e1.b = {3, 25, 12};
    e2.a = {40, -15, 8}, e2.b = {35, 30, 14};
    for (Edge* e : {&e1, &e2}) e->length = norm(e->b - e->a), e->e = (e->b - e->a) / e->length;
    const Vec3 S{-50, 5, 2}, R{90, -3, 1.5};
    for (bool plane : {false, true}) {
        const Vec3 u = normalized(Vec3{-1, 0.2, 0.3});
        double s1 = 0, s2 = 0;
        REQUIRE(double_keller_points(e1, e2, plane, S, u, R, s1, s2));
        const Vec3 Q1 = e1.a + s1 * e1.e, Q2 = e2.a + s2 * e2.e;
        const Vec3 k1 = plane ? -u : normalized(Q1 - S), k2 = normalized(Q2 - Q1), k3 = normalized(R - Q2);
        CHECK(std::abs(dot(k1, e1.e) - dot(k2, e1.e)) < 1e-10);
        CHECK(std::abs(dot(k2, e2.e) - dot(k3, e2.e)) < 1e-10);
    }
    // Parallel edges, point source: the unfolded path is straight (equal heights → equal angles, closed form).
    Edge p1 = e1, p2 = e2;
    p1.a = {0, -50, 10}, p1.b = {0, 50, 10};
    p2.a = {30, -50, 10}, p2.b = {30, 50, 10};
    for (Edge* e : {&p1, &p2}) e->length = norm(e->b - e->a), e->e = (e->b - e->a) / e->length;
    double s1 = 0, s2 = 0;
    REQUIRE(double_keller_points(p1, p2, false, {-40, 0, 0}, {}, {70, 40, 0}, s1, s2));
    // Unfolded distance along y is split in proportion to the perpendicular legs (|S−Q1|⊥ = |R−Q2|⊥ = √(40²+10²)):
    // y(Q1) = 40·ρ/(2ρ + 30), y(Q2) = 40·(ρ + 30)/(2ρ + 30).
    const double rho = std::hypot(40.0, 10.0);
    CHECK(std::abs((p1.a.y + s1) - 40 * rho / (2 * rho + 30)) < 1e-9);
    CHECK(std::abs((p2.a.y + s2) - 40 * (rho + 30) / (2 * rho + 30)) < 1e-9);
    // Edges too short to hold the stationary points: no path.
    Edge q1 = p1;
    q1.a = {0, 20, 10}, q1.b = {0, 50, 10};
    q1.length = 30, q1.e = {0, 1, 0};
    CHECK_FALSE(double_keller_points(q1, p2, false, {-40, 0, 0}, {}, {70, 0, 0}, s1, s2));
}

TEST_CASE("two-screen Fresnel-Kirchhoff reference: grazing incidence against the closed form 1/4 + asin(rho)/2pi",
          "[raytrace][double_diffraction][reference]") {
    const double k = 2 * kPi * 3.5e9 / speed_of_light_m_s;
    for (auto d : {std::array<double, 3>{200, 200, 200}, std::array<double, 3>{300, 100, 500}}) {
        const double a = 1 / d[0], b = 1 / d[1], c = 1 / d[2];
        const double rho = b / std::sqrt((a + b) * (b + c));
        const double closed = 0.25 + std::asin(rho) / (2 * kPi);
        const Complex v = two_screen_fk(k, d[0], d[1], d[2], 0, 0);
        std::printf("two-screen reference at grazing (%g, %g, %g m): %.8f%+.8fj, closed form %.8f\n", d[0], d[1], d[2],
                    v.real(), v.imag(), closed);
        CHECK(std::abs(v - closed) < 1e-8);
    }
}

TEST_CASE("two knife edges: UTD double diffraction with slope terms against the Fresnel-Kirchhoff double integral",
          "[raytrace][double_diffraction][knife_edge]") {
    // PEC screens (soft and hard) against the absorbing-screen (Kirchhoff) reference: at these small angles
    // (< 3°) the two differ by the face terms only. The worst case of the UTD in series is grazing incidence,
    // where the second edge sits on the first one's shadow boundary and the receiver on the second's.
    const double f = 3.5e9, k = 2 * kPi * f / speed_of_light_m_s;
    struct Case {
        double d1, d2, d3, h1, h2;
    };
    std::vector<Case> cases;
    for (double h1 : {0.05, 0.5, 2.0, 5.0, 10.0})
        for (double h2 : {0.05, 0.5, 2.0, 5.0, 10.0}) cases.push_back({200, 200, 200, h1, h2});
    for (double h1 : {0.05, 1.0, 4.0})
        for (double h2 : {0.05, 1.0, 4.0}) cases.push_back({300, 100, 500, h1, h2});
    std::printf("two knife edges (3.5 GHz, PEC): d1, d2, d3, h1, h2 [m], nu1', nu2' (each edge over the line of its "
                "neighbours), loss Vogler, UTD soft, hard (slope), soft, hard (no slope) [dB]\n");
    const double lambda = 2 * kPi / k;
    double worst_one = 0, worst_both = 0, worst_both_no_slope = 0, worst_deep = 0;
    for (const Case& cs : cases) {
        const double ref = -20 * std::log10(std::abs(two_screen_fk(k, cs.d1, cs.d2, cs.d3, cs.h1, cs.h2)));
        // Each edge's height over the line joining its neighbours (the source and the other edge, the other edge and
        // the receiver), as ν: both > 0 means each edge obstructs the other's path — the second edge then sits in
        // the first one's transition zone, where the UTD in series is approximate.
        const double n1 = (cs.h1 - cs.h2 * cs.d1 / (cs.d1 + cs.d2)) * std::sqrt(2 / lambda * (1 / cs.d1 + 1 / cs.d2));
        const double n2 = (cs.h2 - cs.h1 * cs.d3 / (cs.d2 + cs.d3)) * std::sqrt(2 / lambda * (1 / cs.d2 + 1 / cs.d3));
        double loss[4];
        int i = 0;
        bool dd = false;
        for (bool slope : {true, false})
            for (bool soft : {true, false}) {
                const TwoScreens t = trace_two_screens(f, cs.d1, cs.d2, cs.d3, cs.h1, cs.h2, soft, slope);
                for (const auto& s : t.types) dd |= s == "DD";
                loss[i++] = -db(t.traced);
            }
        std::printf("  %4.0f %4.0f %4.0f  %5.2f %5.2f  %6.2f %6.2f  %8.3f  %8.3f %8.3f  %8.3f %8.3f\n", cs.d1, cs.d2, cs.d3,
                    cs.h1, cs.h2, n1, n2, ref, loss[0], loss[1], loss[2], loss[3]);
        INFO("h1 = " << cs.h1 << ", h2 = " << cs.h2 << ": Vogler " << ref << " dB, UTD " << loss[0] << " / " << loss[1]);
        CHECK(dd);
        const double err = std::max(std::abs(loss[0] - ref), std::abs(loss[1] - ref));
        const double err_no_slope = std::max(std::abs(loss[2] - ref), std::abs(loss[3] - ref));
        if (n1 > 0 && n2 > 0) {
            if (std::min(n1, n2) > 1.5) {
                worst_deep = std::max(worst_deep, err);   // both deep in each other's shadow: ray-optical again
            } else {
                worst_both = std::max(worst_both, err);
                worst_both_no_slope = std::max(worst_both_no_slope, err_no_slope);
                CHECK(err < err_no_slope);   // the slope terms reduce the transition-zone error
            }
        } else {
            worst_one = std::max(worst_one, err);   // one edge dominant (the other below its neighbours' line)
        }
    }
    std::printf("two knife edges: max |UTD - Vogler| with one edge dominant %.3f dB; both edges obstructing, in each "
                "other's transition zone (min nu' <= 1.5): %.3f dB with the slope terms, %.3f dB without; both deep "
                "(nu' > 1.5): %.3f dB\n", worst_one, worst_both, worst_both_no_slope, worst_deep);
    CHECK(worst_one < 0.5);
    CHECK(worst_deep < 1.0);
    CHECK(worst_both < 5.0);               // the UTD in series is approximate there (see the table)
    CHECK(worst_both_no_slope > 8.0);      // the plain product fails there
}

namespace {

/// Two concrete screens, no ground: one in the plane x = 0 (y ∈ [−30, 30], z ∈ [−20, 8]) and one turned 25° about z
/// around (15, 0) (z ∈ [−20, 10]): parallel and skew edge pairs.
const RayScene& screens_scene() {
    static const MeshBuilder m = [] {   // the scene references its mesh: both live for the whole run
        MeshBuilder b;
        b.screen({0, -30, -20}, {0, 30, -20}, {0, 30, 8}, {0, -30, 8}, 1);
        const double c = std::cos(25 * kPi / 180), s = std::sin(25 * kPi / 180);
        auto p = [&](double t, double z) { return Vec3{15 - 30 * t * s, 30 * t * c, z}; };
        b.screen(p(-1, -20), p(1, -20), p(1, 10), p(-1, 10), 1);
        return b;
    }();
    static const RayScene scene(m.mesh, {material_by_name("medium_dry_ground"), material_by_name("concrete")}, m.material);
    return scene;
}

Complex sum_of(const ReceiverResult& r, const std::string& type) {
    Complex s = 0;
    for (const Path& p : r.paths)
        if (path_type_name(p) == type) s += p.amplitude;
    return s;
}

}  // namespace

TEST_CASE("D-D over concrete screens, one of them skew: reciprocity, indexed candidates against every pair",
          "[raytrace][double_diffraction][reciprocity]") {
    const RayScene& scene = screens_scene();
    const double f = 3.5e9;
    const Vec3 a{-20, 3, 1.5}, b{35, -4, 1.5};
    TraceOptions opt;
    opt.reflections = false;
    opt.diffraction = true;
    opt.double_diffraction = true;
    opt.max_double_diffraction_pairs = 1000;
    const auto ab = trace(scene, point_source(a, f, Source::Polarization::vertical), {b}, opt);
    const auto ba = trace(scene, point_source(b, f, Source::Polarization::vertical), {a}, opt);
    std::size_t n_dd = 0;
    for (const Path& p : ab[0].paths) n_dd += path_type_name(p) == "DD";
    const double g_ab = db(sum_of(ab[0], "DD")), g_ba = db(sum_of(ba[0], "DD"));
    std::printf("two concrete screens (one skew): %zu D-D paths, D-D gain %.9f dB one way, %.9f dB back; total %.9f / "
                "%.9f dB\n", n_dd, g_ab, g_ba, ab[0].path_gain_db, ba[0].path_gain_db);
    CHECK(n_dd >= 3);   // over the tops, around either side
    CHECK(std::abs(g_ab - g_ba) < 1e-6);
    CHECK(std::abs(ab[0].path_gain_db - ba[0].path_gain_db) < 1e-6);
    // (Vertical at both ends: the same antenna seen from either side; a slant one would turn into its −45° partner.)
    // The indexed search (large scenes) finds the same paths here.
    TraceOptions idx = opt;
    idx.candidate_search = TraceOptions::CandidateSearch::indexed;
    const auto ai = trace(scene, point_source(a, f, Source::Polarization::vertical), {b}, idx);
    std::size_t n_dd_indexed = 0;
    for (const Path& p : ai[0].paths) n_dd_indexed += path_type_name(p) == "DD";
    CHECK(n_dd_indexed == n_dd);
    CHECK(std::abs(db(sum_of(ai[0], "DD")) - g_ab) < 1e-9);
    // Off: no D-D path, and every other path unchanged bit for bit.
    TraceOptions off = opt;
    off.double_diffraction = false;
    const auto o = trace(scene, point_source(a, f, Source::Polarization::vertical), {b}, off);
    std::size_t k = 0;
    for (const Path& p : ab[0].paths) {
        if (path_type_name(p) == "DD") continue;
        REQUIRE(k < o[0].paths.size());
        CHECK(p.amplitude == o[0].paths[k].amplitude);
        ++k;
    }
    CHECK(k == o[0].paths.size());
}

TEST_CASE("D-D fast path: the necessary Keller-range test never rejects a pair the exact solver accepts",
          "[raytrace][double_diffraction]") {
    // The tracer runs double_keller_possible() before the exact solver (diffraction_series.cpp try_double): a pair it
    // rejects must be one double_keller_points() rejects too, or D-D paths would be lost. Random skew edges, point
    // sources and plane waves, against the reference solver; and the test must reject a real share of the failing
    // pairs (it is a filter, not a pass-through).
    std::mt19937_64 rng(20261225);
    std::uniform_real_distribution<double> pos(-60, 60), len(0.5, 40), hgt(0, 25);
    auto random_edge = [&] {
        Edge e;
        e.a = {pos(rng), pos(rng), hgt(rng)};
        const Vec3 d = normalized(Vec3{pos(rng), pos(rng), 0.3 * pos(rng)});
        e.length = len(rng);
        e.b = e.a + e.length * d;
        e.e = d;
        return e;
    };
    int accepted = 0, failed = 0, rejected_fast = 0, wrong = 0;
    for (int trial = 0; trial < 20000; ++trial) {
        const Edge e1 = random_edge(), e2 = random_edge();
        const bool plane = trial % 3 == 0;
        const Vec3 S{pos(rng) - 100, pos(rng), hgt(rng)}, R{pos(rng) + 100, pos(rng), 1.5};
        const Vec3 u = normalized(Vec3{-1, 0.4 * pos(rng) / 60, 0.3});
        double s1 = 0, s2 = 0;
        const bool exact = double_keller_points(e1, e2, plane, S, u, R, s1, s2);
        const bool fast = double_keller_possible(e1, e2, plane, S, u, R);
        if (exact) ++accepted, wrong += !fast;
        else ++failed, rejected_fast += !fast;
    }
    INFO("accepted " << accepted << ", failed " << failed << ", of those rejected by the fast test " << rejected_fast);
    CHECK(wrong == 0);
    CHECK(accepted > 200);
    CHECK(rejected_fast > failed / 2);
    // The closed-form case above: edges too short to hold the stationary points are rejected without solving.
    Edge p1, p2;
    p1.a = {0, 20, 10}, p1.b = {0, 50, 10};
    p2.a = {30, -50, 10}, p2.b = {30, 50, 10};
    for (Edge* e : {&p1, &p2}) e->length = norm(e->b - e->a), e->e = (e->b - e->a) / e->length;
    CHECK_FALSE(double_keller_possible(p1, p2, false, {-40, 0, 0}, {}, {70, 0, 0}));
    p1.a = {0, -50, 10};
    p1.length = 100;
    CHECK(double_keller_possible(p1, p2, false, {-40, 0, 0}, {}, {70, 40, 0}));
    // Edges meeting at a corner (a roof edge and a wall's vertical edge, and random pairs sharing an end): the same
    // rule, and the sharp-corner case, where no stationary path exists, is rejected.
    int corner_accepted = 0, corner_rejected = 0, corner_wrong = 0;
    for (int trial = 0; trial < 20000; ++trial) {
        Edge a = random_edge(), b = random_edge();
        if (trial % 2) b.a = a.b;
        else b.a = a.a;
        if (trial % 4 == 1) {   // nearly collinear consecutive edges (a roof outline's small turn)
            const double turn = 1e-4 * double(trial % 100);
            b.e = normalized(a.e + turn * normalized(cross(a.e, Vec3{0, 0, 1})));
        }
        b.b = b.a + b.length * b.e;
        const bool plane = trial % 3 == 0;
        const Vec3 S{pos(rng) - 100, pos(rng), hgt(rng)}, R{pos(rng) + 100, pos(rng), 1.5};
        const Vec3 u = normalized(Vec3{-1, 0.4 * pos(rng) / 60, 0.3});
        double s1 = 0, s2 = 0;
        const bool exact = double_keller_points(a, b, plane, S, u, R, s1, s2);
        const bool fast = double_keller_possible(a, b, plane, S, u, R);
        corner_accepted += exact, corner_wrong += exact && !fast, corner_rejected += !fast;
    }
    INFO("corner pairs: accepted " << corner_accepted << ", rejected by the fast test " << corner_rejected);
    CHECK(corner_wrong == 0);
    CHECK(corner_accepted > 50);
    CHECK(corner_rejected > 10000);
    // A corner seen from both sides at a right angle: roof edge along x from the corner, wall edge down z; source and
    // target on the far side so that the corner is the sharp minimum (z = (ê₁·k₁, ê₂·k₃) = (0.6, 0) inside the unit disc).
    Edge roof, wall;
    roof.a = {0, 0, 10}, roof.b = {20, 0, 10}, roof.length = 20, roof.e = {1, 0, 0};
    wall.a = {0, 0, 10}, wall.b = {0, 0, 0}, wall.length = 10, wall.e = {0, 0, -1};
    const Vec3 S{-60, -80, 10}, R{0, 50, 10};
    double s1 = 0, s2 = 0;
    CHECK_FALSE(double_keller_points(roof, wall, false, S, {}, R, s1, s2));
    CHECK_FALSE(double_keller_possible(roof, wall, false, S, {}, R));
    // Two roof edges in line but for a 0.5° turn, source and target off to the sides: no stationary path (the
    // middle leg runs within 0.5° of both edges, the incident ray does not), rejected without solving.
    Edge r1, r2;
    r1.a = {0, 0, 10}, r1.b = {5, 0, 10}, r1.length = 5, r1.e = {1, 0, 0};
    r2.a = r1.b, r2.e = normalized(Vec3{1, std::tan(0.5 * kPi / 180), 0}), r2.length = 5, r2.b = r2.a + 5.0 * r2.e;
    const Vec3 S2{2, -80, 30}, R2{8, 60, 1.5};
    CHECK_FALSE(double_keller_points(r1, r2, false, S2, {}, R2, s1, s2));
    CHECK_FALSE(double_keller_possible(r1, r2, false, S2, {}, R2));
}
