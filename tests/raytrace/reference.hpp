// Closed-form and exact reference solutions for the propagation tests, written from the literature independently
// of the tracer (no umbra code is used here).
#pragma once
#include <cmath>
#include <complex>

namespace umbra_ref {

using Complex = std::complex<double>;
constexpr double kPi = 3.14159265358979323846;

/// Fresnel reflection coefficients of ITU-R P.2040-3 eqs. 31a (TE) / 31b (TM), θ from the normal.
inline Complex gamma_te(Complex eta, double cos_t) {
    const Complex r = std::sqrt(eta - (1 - cos_t * cos_t));
    return (cos_t - r) / (cos_t + r);
}
inline Complex gamma_tm(Complex eta, double cos_t) {
    const Complex r = std::sqrt(eta - (1 - cos_t * cos_t));
    return (eta * cos_t - r) / (eta * cos_t + r);
}
/// One layer (η, thickness d) in air by its characteristic matrix (Born & Wolf §1.6), e^{+jωt}, TE or TM, θ from the
/// normal: the reflection coefficient R = (a − b)/(a + b) and the transmission coefficient T = 2cosθ/(a + b), T
/// referred to the unobstructed wave (the field at the exit face over the incident one at the entry, times
/// e^{+jk0 d cosθ}).
struct SlabReference {
    Complex r, t;
};
inline SlabReference slab_reference(Complex eta, double d, double f, double cos_t, bool tm) {
    constexpr double c0 = 299792458.0;
    const double k0 = 2 * kPi * f / c0;
    const Complex root = std::sqrt(eta - (1 - cos_t * cos_t));
    const Complex beta = k0 * d * root;
    const Complex p = tm ? root / eta : root;
    const Complex j(0, 1);
    const Complex m11 = std::cos(beta), m12 = j * std::sin(beta) / p, m21 = j * p * std::sin(beta), m22 = std::cos(beta);
    const Complex a = (m11 + m12 * cos_t) * cos_t, b = m21 + m22 * cos_t;
    return {(a - b) / (a + b), 2 * cos_t / (a + b) * std::exp(j * k0 * d * cos_t)};
}
inline Complex slab_t_reference(Complex eta, double d, double f, double cos_t, bool tm) {
    return slab_reference(eta, d, f, cos_t, tm).t;
}
inline Complex slab_r_reference(Complex eta, double d, double f, double cos_t, bool tm) {
    return slab_reference(eta, d, f, cos_t, tm).r;
}

/// P.2040-3 eq. 9b with Table 3 (a, b, c, d), f in GHz.
inline Complex eta_p2040(double a, double b, double c, double d, double f_ghz) {
    return {a * std::pow(f_ghz, b), -17.98 * c * std::pow(f_ghz, d) / f_ghz};
}

/// Exact scalar field of a unit point source (free field e^{−jkR}/R) near a wedge of exterior angle nπ with
/// Dirichlet ("soft") or Neumann ("hard") faces: geometrical-optics terms (direct and the images in both faces,
/// where they exist) plus the exact edge-diffraction integral of Biot & Tolstoy (1957) / Macdonald (1915) in the
/// frequency domain (Svensson, Fred & Vanderkooy 1999, eqs. 3–5):
///   u_d = −(ν/2π) ∫_0^∞ β(η) e^{−jkR(η)}/R(η) dη,  ν = 1/n,  R(η)² = ρ² + ρ'² + Δz² + 2ρρ'·cosh η,
///   β(η) = Σ ± sin(νθ)/(cosh νη − cos νθ),  θ ∈ {π ± (φ − φ'), π ± (φ + φ')}, image terms negative if soft.
/// Evaluated on the steepest-descent path: with R = R₀ + s², s = σ·e^{−jπ/4}, the integrand decays as e^{−kσ²}
/// (no pole is crossed: β's poles lie on the imaginary s axis). Valid away from the shadow and reflection
/// boundaries (there the integrand has a near-pole at σ ≈ 0; GO and u_d each jump by half the GO field).
inline Complex exact_wedge(double n, double k, double rho, double phi, double rho_p, double phi_p, double dz,
                           bool soft) {
    const double nu = 1.0 / n;
    auto geo = [&](double angle_diff_ok, double R) { return angle_diff_ok ? std::polar(1.0 / R, -k * R) : Complex(0); };
    auto dist = [&](double phi_src) {
        const double dx = rho * std::cos(phi) - rho_p * std::cos(phi_src);
        const double dy = rho * std::sin(phi) - rho_p * std::sin(phi_src);
        return std::sqrt(dx * dx + dy * dy + dz * dz);
    };
    const double img = soft ? -1.0 : 1.0;
    Complex u = geo(std::abs(phi - phi_p) < kPi, dist(phi_p));
    u += img * geo(phi + phi_p < kPi, dist(-phi_p));
    u += img * geo(phi + phi_p > (2 * n - 1) * kPi, dist(2 * n * kPi - phi_p));
    const double th[4] = {kPi + phi - phi_p, kPi - phi + phi_p, kPi + phi + phi_p, kPi - phi - phi_p};
    const double sg[4] = {1, 1, img, img};
    const double R0 = std::sqrt((rho + rho_p) * (rho + rho_p) + dz * dz);
    const double rr = rho * rho_p;
    const Complex rot = std::polar(1.0, -kPi / 4);
    auto integrand = [&](double sigma) {
        const Complex s = sigma * rot;
        const Complex q = std::sqrt((2 * R0 + s * s) / (4 * rr));
        const Complex w = s * q;
        const Complex eta = 2.0 * std::asinh(w);
        const Complex ch = std::cosh(nu * eta);
        Complex beta = 0;
        for (int i = 0; i < 4; ++i) beta += sg[i] * std::sin(nu * th[i]) / (ch - std::cos(nu * th[i]));
        return beta * std::exp(Complex(0, -k) * (R0 + s * s)) / (rr * q * std::sqrt(1.0 + w * w)) * rot;
    };
    // Composite Simpson on σ ∈ [0, √(60/k)] (e^{−60} at the end).
    const double smax = std::sqrt(60.0 / k);
    const int N = 40000;
    const double h = smax / N;
    Complex sum = integrand(0) + integrand(smax);
    for (int i = 1; i < N; ++i) sum += (i % 2 ? 4.0 : 2.0) * integrand(i * h);
    const Complex integral = sum * (h / 3);
    return u - (nu / (2 * kPi)) * integral;
}

/// ITU-R P.526-15 eq. 31: knife-edge diffraction loss J(v) [dB] for v > −0.78 (0 otherwise), with
/// v = h·√(2/λ·(1/d1 + 1/d2)) (eq. 26).
inline double p526_j(double v) {
    if (v <= -0.78) return 0.0;
    return 6.9 + 20 * std::log10(std::sqrt((v - 0.1) * (v - 0.1) + 1) + v - 0.1);
}

/// ITU-R P.681-11 §4.1.1 street-canyon (masking) geometry: a receiver at height h_m in a street of width w between
/// buildings of height h_b, at distance d from one side, sees the sky over the far side above the masking
/// elevation θ = atan((h_b − h_m)/d_perp), d_perp the horizontal distance to the masking wall along the azimuth.
inline double masking_elevation_deg(double h_b, double h_m, double d_perp) {
    return std::atan2(h_b - h_m, d_perp) * 180.0 / kPi;
}

}  // namespace umbra_ref
