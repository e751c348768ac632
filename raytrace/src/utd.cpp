// UTD wedge coefficient (Kouyoumjian & Pathak 1974; Luebbers 1984) and the Fresnel integrals it needs.
#include "umbra/raytrace/utd.hpp"

#include <cmath>

#include "umbra/base/constants.hpp"

namespace umbra::raytrace {
namespace {

using Complex = std::complex<double>;

/// Standard Fresnel integrals C(x), S(x) = ∫_0^x cos/sin(πt²/2) dt and their complements, by the power series
/// (x ≤ 1.5) or the continued fraction of the complementary error function (Numerical Recipes §6.9).
/// Returns the complement (1/2 − C) − j(1/2 − S) for x ≥ 0, accurate to ~1e-14 without cancellation.
Complex fresnel_complement(double x) {
    if (x <= 1.5) {
        // Series: C = Σ (−1)^k (π/2)^{2k} x^{4k+1} / ((2k)!(4k+1)), S = Σ (−1)^k (π/2)^{2k+1} x^{4k+3}/((2k+1)!(4k+3)).
        double sum_c = 0, sum_s = 0, term = x;  // term = (π x²/2)^m x / m!
        const double f = 0.5 * pi * x * x;
        for (int m = 0; m < 60; ++m) {
            const double contrib = term / (2 * m + 1);
            const int r = m % 4;  // m even → C (sign (−1)^{m/2}); m odd → S (sign (−1)^{(m−1)/2})
            if (r == 0) sum_c += contrib;
            else if (r == 1) sum_s += contrib;
            else if (r == 2) sum_c -= contrib;
            else sum_s -= contrib;
            term *= f / (m + 1);
            if (std::abs(term) < 1e-18) break;
        }
        return {0.5 - sum_c, -(0.5 - sum_s)};
    }
    // Continued fraction (modified Lentz) for erfc: C + jS = (1+j)/2 · (1 − e^{jπx²/2}·h·(1 − j)x ...).
    const double pix2 = pi * x * x;
    Complex b(1.0, -pix2), cc(1e300, 0), d = 1.0 / b, h = d;
    int n = -1;
    for (int k = 2; k <= 200; ++k) {
        n += 2;
        const double a = -double(n) * double(n + 1);
        b += 4.0;
        d = 1.0 / (a * d + b);
        cc = b + a / cc;
        const Complex del = cc * d;
        h *= del;
        if (std::abs(del.real() - 1.0) + std::abs(del.imag()) < 1e-16) break;
    }
    h *= Complex(x, -x);
    // C + jS = (1+j)/2 · (1 − e^{jπx²/2}·h)  ⇒  (1/2 + j/2) − (C + jS) = (1+j)/2 · e^{jπx²/2}·h.
    const Complex rest = Complex(0.5, 0.5) * std::polar(1.0, 0.5 * pix2) * h;
    // Complement: (1/2 − C) − j(1/2 − S) = conj((1/2 − C) + j(1/2 − S)).
    return std::conj(rest);
}

/// cot((π ± β)/2n)·F(kL·a^±(β)), with the boundary limit n·[√(2πkL)·sgn ε − 2kLε·e^{jπ/4}]·e^{jπ/4}
/// (K-P 1974 eq. 27) when ε, the distance to the boundary, is tiny (taken on the lit side, ε → 0⁺).
Complex cot_f(double n, double kL, double beta, int sign) {
    // N^± nearest integer to (β ± π)/(2πn); ε = π ± β − 2πnN^± (sign +), π − β + 2πnN^− (sign −).
    const double N = std::round((beta + sign * pi) / (2 * pi * n));
    const double eps = sign > 0 ? pi + beta - 2 * pi * n * N : pi - beta + 2 * pi * n * N;
    if (std::abs(eps) < 1e-10) {
        // ε > 0 is the lit side of every boundary (GO present); the tracer settles which side applies.
        const double sg = 1.0;
        const Complex e = std::polar(1.0, pi / 4);
        return n * (std::sqrt(2 * pi * kL) * sg - 2 * kL * eps * e) * e;
    }
    const double c = std::cos((2 * pi * n * N - beta) / 2);
    const double a = 2 * c * c;
    return (1.0 / std::tan((pi + sign * beta) / (2 * n))) * utd_transition(kL * a);
}

}  // namespace

Complex fresnel_tail(double x) {
    // ∫_x^∞ e^{−jτ²} dτ = √(π/2)·[(1/2 − C(x')) − j(1/2 − S(x'))], x' = x·√(2/π).
    return std::sqrt(pi / 2) * fresnel_complement(x * std::sqrt(2 / pi));
}

Complex utd_transition(double x) {
    if (!(x > 0)) return 0.0;
    if (x > 1e8) return Complex(1.0, 0.5 / x);   // asymptotic 1 + j/(2X)
    const double r = std::sqrt(x);
    return Complex(0, 2) * r * std::polar(1.0, x) * fresnel_tail(r);
}

UtdCoefficients utd_wedge(double n, double k, double L, double phi, double phi_p, double beta0,
                          const WedgeFaces& faces) {
    const double kL = k * L;
    const double sb = std::sin(beta0);
    const Complex pre = -std::polar(1.0, -pi / 4) / (2 * n * std::sqrt(2 * pi * k) * sb);
    const double bm = phi - phi_p, bp = phi + phi_p;
    const Complex t1 = cot_f(n, kL, bm, +1), t2 = cot_f(n, kL, bm, -1);
    const Complex t3 = cot_f(n, kL, bp, +1), t4 = cot_f(n, kL, bp, -1);
    // Luebbers 1984: R_0 multiplies the face-0 reflection-boundary term (φ + φ' = π, t4), R_n the face-n one (t3).
    UtdCoefficients d;
    d.soft = pre * (t1 + t2 + faces.rn_soft * t3 + faces.r0_soft * t4);
    d.hard = pre * (t1 + t2 + faces.rn_hard * t3 + faces.r0_hard * t4);
    return d;
}

}  // namespace umbra::raytrace
