// ITU-R P.2040-3 single-layer slab (slab.hpp): R and T against an independent transfer-matrix (characteristic
// matrix, Born & Wolf §1.6; P.2040-3 Attachment 1's ABCD formulation) computation, the thickness resonances,
// energy conservation, and the limits (no slab, half-space, perfect conductor, vacuum).
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>

#include "raytrace/reference.hpp"
#include "umbra/base/error.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/slab.hpp"

using namespace umbra;
using namespace umbra::raytrace;
using Complex = std::complex<double>;

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kC = 299792458.0;

/// Reflection and transmission of one layer by its characteristic matrix, e^{+jωt}:
///   M = [[cos β, j sin β / p], [j p sin β, cos β]],  β = k0 d √(η − sin²θ),
///   p = √(η − sin²θ) (TE) or √(η − sin²θ)/η (TM), p0 = cos θ in air on both sides;
///   r = ((m11 + m12 p0) p0 − (m21 + m22 p0)) / ((m11 + m12 p0) p0 + (m21 + m22 p0)), t = 2 p0 / (same denominator)
/// (r_TM is the coefficient of P.2040-3 eq. 31b's convention: H-field / e_p = e_s × k). t is the field at the exit
/// face over the incident field at the entry face; the slab's T is referred to the unobstructed wave, t·e^{+jk0 d cosθ}.
using umbra_ref::slab_reference;  // the matrix above, written once for the propagation tests (raytrace/reference.hpp)
}  // namespace

TEST_CASE("slab R and T agree with the characteristic-matrix method across angles and thicknesses",
          "[raytrace][slab]") {
    const double f = 5.0e9;
    const Material& concrete = material_by_name("concrete");
    for (const Complex eta : {Complex(4.0, 0.0), concrete.relative_permittivity(f), Complex(6.31, -0.4)}) {
        for (double d : {0.005, 0.02, 0.1, 0.25, 0.6}) {
            for (double theta_deg : {0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 85.0, 89.0}) {
                const double c = std::cos(theta_deg * kPi / 180);
                const SlabCoefficients s = slab_coefficients(eta, d, f, c);
                const umbra_ref::SlabReference te = slab_reference(eta, d, f, c, false);
                const umbra_ref::SlabReference tm = slab_reference(eta, d, f, c, true);
                INFO("eta = " << eta << ", d = " << d << " m, theta = " << theta_deg << " deg");
                CHECK(std::abs(s.r_te - te.r) < 1e-12);
                CHECK(std::abs(s.t_te - te.t) < 1e-12);
                CHECK(std::abs(s.r_tm - tm.r) < 1e-12);
                CHECK(std::abs(s.t_tm - tm.t) < 1e-12);
            }
        }
    }
}

TEST_CASE("lossless slab: |R|^2 + |T|^2 = 1 and R = 0 at the thickness resonances", "[raytrace][slab]") {
    const double f = 3.5e9, lambda = kC / f;
    const Complex eta(5.24, 0.0);
    for (double theta_deg : {0.0, 20.0, 40.0, 60.0, 80.0}) {
        const double c = std::cos(theta_deg * kPi / 180);
        const double s2 = 1 - c * c;
        for (double d : {0.01, 0.037, 0.1, 0.2, 0.33}) {
            const SlabCoefficients s = slab_coefficients(eta, d, f, c);
            CHECK(std::norm(s.r_te) + std::norm(s.t_te) == Approx(1.0).epsilon(1e-12));
            CHECK(std::norm(s.r_tm) + std::norm(s.t_tm) == Approx(1.0).epsilon(1e-12));
        }
        // d = m·λ / (2√(η − sin²θ)): the slab is a whole number of half waves thick along its normal.
        for (int m = 1; m <= 3; ++m) {
            const double d = m * lambda / (2 * std::sqrt(eta.real() - s2));
            const SlabCoefficients s = slab_coefficients(eta, d, f, c);
            INFO("m = " << m << ", theta = " << theta_deg);
            CHECK(std::abs(s.r_te) < 1e-12);
            CHECK(std::abs(s.r_tm) < 1e-12);
            CHECK(std::abs(s.t_te) == Approx(1.0).epsilon(1e-12));
            // Half-wave slab: T = (1 − Γ²) e^{−j(mπ − q0)} / (1 − Γ²) = (−1)^m e^{+jq0}.
            const Complex expected = std::pow(-1.0, m) * std::exp(Complex(0, 2 * kPi / lambda * d * c));
            CHECK(std::abs(s.t_te - expected) < 1e-12);
            CHECK(std::abs(s.t_tm - expected) < 1e-12);
            // A quarter wave further is the anti-resonance: |R| is largest, |R| = |2Γ/(1 + Γ²)| (TE).
            const double d4 = (m - 0.5) * lambda / (2 * std::sqrt(eta.real() - s2));
            const SlabCoefficients q = slab_coefficients(eta, d4, f, c);
            const Complex g = fresnel_reflection(eta, c).te;
            CHECK(std::abs(q.r_te) == Approx(std::abs(2.0 * g / (1.0 + g * g))).epsilon(1e-12));
        }
    }
}

TEST_CASE("lossy slab: |R|^2 + |T|^2 < 1, T decays with thickness, a thick slab reflects like its half-space",
          "[raytrace][slab]") {
    const double f = 28e9;
    const Material& concrete = material_by_name("concrete");
    const Complex eta = concrete.relative_permittivity(f);
    for (double theta_deg : {0.0, 30.0, 60.0, 85.0}) {
        const double c = std::cos(theta_deg * kPi / 180);
        for (double d : {0.001, 0.01, 0.05, 0.1, 0.2}) {
            const SlabCoefficients s = slab_coefficients(eta, d, f, c);
            CHECK(std::norm(s.r_te) + std::norm(s.t_te) < 1.0);
            CHECK(std::norm(s.r_tm) + std::norm(s.t_tm) < 1.0);
        }
        // At successive resonances (Re q = mπ) the loss alone sets |T|: it falls with every half wave added.
        const double re_root = std::sqrt(eta - (1 - c * c)).real();
        double last_t = 2;
        for (int m = 1; m <= 6; ++m) {
            const SlabCoefficients s = slab_coefficients(eta, m * (kC / f) / (2 * re_root), f, c);
            CHECK(std::abs(s.t_te) < last_t);
            last_t = std::abs(s.t_te);
        }
        // Beyond many decay lengths the internal echoes vanish: R → Γ of the half-space (eq. 31a/31b).
        const SlabCoefficients thick = slab_coefficients(eta, 2.0, f, c);
        const FresnelCoefficients g = fresnel_reflection(eta, c);
        CHECK(std::abs(thick.r_te - g.te) < 1e-12);
        CHECK(std::abs(thick.r_tm - g.tm) < 1e-12);
        CHECK(std::abs(thick.t_te) < 1e-12);
    }
}

TEST_CASE("slab limits: no thickness, half-space material, perfect conductor, vacuum, bad input", "[raytrace][slab]") {
    const Complex eta(5.24, -0.3);
    const SlabCoefficients none = slab_coefficients(eta, 0.0, 1e9, 0.7);
    CHECK(std::abs(none.r_te) == 0.0);
    CHECK(std::abs(none.t_tm - 1.0) < 1e-15);

    Material concrete = material_by_name("concrete");
    concrete.thickness_m = 0;  // no thickness: a half-space
    const SlabCoefficients half = slab_coefficients(concrete, 2e9, 0.6);
    const FresnelCoefficients g = reflection_coefficients(concrete, 2e9, 0.6);
    CHECK(half.r_te == g.te);
    CHECK(half.r_tm == g.tm);
    CHECK(half.t_te == 0.0);

    Material wall = concrete;  // with a thickness, reflection_coefficients is the slab's R
    wall.thickness_m = 0.2;
    const SlabCoefficients ws = slab_coefficients(wall.relative_permittivity(2e9), 0.2, 2e9, 0.6);
    const FresnelCoefficients wr = reflection_coefficients(wall, 2e9, 0.6);
    CHECK(wr.te == ws.r_te);
    CHECK(wr.tm == ws.r_tm);
    CHECK(std::abs(wr.te - g.te) > 1e-3);  // the internal echo matters at 20 cm of concrete, 2 GHz

    const SlabCoefficients pec = slab_coefficients(material_by_name("perfect_electric_conductor"), 2e9, 0.3);
    CHECK(pec.r_te == -1.0);
    CHECK(pec.r_tm == 1.0);
    CHECK(pec.t_te == 0.0);
    Material vacuum_wall = material_by_name("vacuum");
    vacuum_wall.thickness_m = 0.3;
    const SlabCoefficients v = slab_coefficients(vacuum_wall, 2e9, 0.3);
    CHECK(v.r_te == 0.0);
    CHECK(v.t_te == 1.0);

    CHECK_THROWS_AS(slab_coefficients(eta, -0.1, 1e9, 0.5), InputError);
    CHECK_THROWS_AS(slab_coefficients(eta, 0.1, 0.0, 0.5), InputError);
}
