// ITU-R P.2040-3 materials (Table 3, eqs. 9b, 28, 29) and Fresnel coefficients (eqs. 31a/31b).
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <string>

#include "umbra/base/error.hpp"
#include "umbra/raytrace/materials.hpp"

using namespace umbra;
using namespace umbra::raytrace;
using Catch::Matchers::Contains;

namespace {
constexpr double kPi = 3.14159265358979323846;
}

TEST_CASE("concrete and medium dry ground follow P.2040-3 eqs. 28, 29, 9b", "[raytrace][materials]") {
    // Hand-computed: εr' = a·f^b, σ = c·f^d, ε'' = 17.98·σ/f (f in GHz).
    const Material& concrete = material_by_name("concrete");
    const Material& ground = material_by_name("medium_dry_ground");

    CHECK(concrete.real_permittivity(1e9) == Approx(5.24));
    CHECK(concrete.conductivity_s_per_m(1e9) == Approx(0.0462));
    CHECK(concrete.relative_permittivity(1e9).imag() == Approx(-0.830676));
    CHECK(concrete.real_permittivity(1.57542e9) == Approx(5.24));
    CHECK(concrete.conductivity_s_per_m(1.57542e9) == Approx(0.0659242813).epsilon(1e-8));
    CHECK(concrete.relative_permittivity(1.57542e9).imag() == Approx(-0.7523825890).epsilon(1e-8));

    CHECK(ground.real_permittivity(1e9) == Approx(15.0));
    CHECK(ground.conductivity_s_per_m(1e9) == Approx(0.035));
    CHECK(ground.relative_permittivity(1e9).imag() == Approx(-0.6293));
    CHECK(ground.relative_permittivity(1.57542e9).real() == Approx(14.3334793010).epsilon(1e-8));
    CHECK(ground.conductivity_s_per_m(1.57542e9) == Approx(0.0734216436).epsilon(1e-8));
    CHECK(ground.relative_permittivity(1.57542e9).imag() == Approx(-0.8379487069).epsilon(1e-8));
}

TEST_CASE("Table 3 covers the Recommendation's materials", "[raytrace][materials]") {
    for (const char* name : {"vacuum", "concrete", "brick", "plasterboard", "wood", "glass", "glass_thz",
                             "ceiling_board", "ceiling_board_thz", "chipboard", "plywood", "marble", "floorboard",
                             "metal", "very_dry_ground", "medium_dry_ground", "wet_ground",
                             "perfect_electric_conductor"})
        CHECK_NOTHROW(material_by_name(name));
    CHECK(material_by_name("brick").d == Approx(0.16));
    CHECK(material_by_name("wet_ground").b == Approx(-0.4));
    CHECK(material_by_name("glass_thz").f_min_ghz == Approx(220));
    CHECK(material_by_name("marble").a == Approx(7.074));
    CHECK_THROWS_WITH(material_by_name("konkrete"), Contains("konkrete") && Contains("concrete"));
}

TEST_CASE("out-of-range frequency names material, frequency and range", "[raytrace][materials]") {
    const Material& ground = material_by_name("medium_dry_ground");
    CHECK_NOTHROW(ground.relative_permittivity(1.57542e9));  // GPS L1 is inside 1–10 GHz
    try {
        ground.relative_permittivity(12e9);
        FAIL("no exception");
    } catch (const InputError& e) {
        const std::string what = e.what();
        CHECK_THAT(what, Contains("medium_dry_ground"));
        CHECK_THAT(what, Contains("12 GHz"));
        CHECK_THAT(what, Contains("[1, 10] GHz"));
    }
    CHECK_THROWS_AS(material_by_name("concrete").relative_permittivity(0.5e9), InputError);
    CHECK_THROWS_WITH(material_by_name("glass").relative_permittivity(300e9), Contains("glass_thz"));
    CHECK_NOTHROW(material_by_name("glass_thz").relative_permittivity(300e9));
}

TEST_CASE("Fresnel coefficients: normal incidence, Brewster, grazing, conductor", "[raytrace][materials][fresnel]") {
    const std::complex<double> eta = material_by_name("medium_dry_ground").relative_permittivity(1.57542e9);
    SECTION("normal incidence: Γ_TE = (1 − √η)/(1 + √η), Γ_TM = −Γ_TE (eq. 31b reference vectors)") {
        const std::complex<double> expected = (1.0 - std::sqrt(eta)) / (1.0 + std::sqrt(eta));
        const FresnelCoefficients g = fresnel_reflection(eta, 1.0);
        CHECK(g.te.real() == Approx(expected.real()).epsilon(1e-12));
        CHECK(g.te.imag() == Approx(expected.imag()).epsilon(1e-12));
        CHECK(g.tm.real() == Approx(-expected.real()).epsilon(1e-12));
        CHECK(g.tm.imag() == Approx(-expected.imag()).epsilon(1e-12));
        CHECK(std::abs(g.te) == Approx(0.5825546).epsilon(1e-6));  // |−0.58247 + 0.00965j|
    }
    SECTION("Brewster angle of a lossless dielectric: Γ_TM = 0, tan θ_B = √εr") {
        const double er = 4.0;
        const double theta_b = std::atan(std::sqrt(er));
        const FresnelCoefficients g = fresnel_reflection({er, 0.0}, std::cos(theta_b));
        CHECK(std::abs(g.tm) < 1e-12);
        CHECK(std::abs(g.te) > 0.5);
        // Off Brewster, TM is not zero.
        CHECK(std::abs(fresnel_reflection({er, 0.0}, std::cos(theta_b - 0.2)).tm) > 0.05);
    }
    SECTION("grazing incidence → −1 for both") {
        const FresnelCoefficients g = fresnel_reflection(eta, 1e-9);
        CHECK(g.te.real() == Approx(-1.0).margin(1e-6));
        CHECK(g.tm.real() == Approx(-1.0).margin(1e-6));
        CHECK(std::abs(g.tm.imag()) < 1e-6);
    }
    SECTION("perfect conductor: |Γ| = 1, Γ_TE = −1, Γ_TM = +1 at every angle") {
        const Material& pec = material_by_name("perfect_electric_conductor");
        for (double c : {0.0, 0.3, 0.7, 1.0}) {
            const FresnelCoefficients g = reflection_coefficients(pec, 1.57542e9, c);
            CHECK(std::abs(g.te) == Approx(1.0));
            CHECK(std::abs(g.tm) == Approx(1.0));
            CHECK(g.te.real() == Approx(-1.0));
            CHECK(g.tm.real() == Approx(1.0));
        }
        // Metal (σ = 10⁷ S/m) is nearly a perfect conductor.
        const FresnelCoefficients m = reflection_coefficients(material_by_name("metal"), 1.57542e9, 0.5);
        CHECK(std::abs(m.te) == Approx(1.0).epsilon(1e-3));
        CHECK(std::abs(m.tm) == Approx(1.0).epsilon(1e-3));
    }
    SECTION("a lossless dielectric at 45°, by hand (Snell + eqs. 31a/31b)") {
        // εr = 2.25 (n = 1.5), θ = 45°: √(η − sin²θ) = √1.75.
        const double c = std::sqrt(0.5), r = std::sqrt(1.75);
        const FresnelCoefficients g = fresnel_reflection({2.25, 0.0}, c);
        CHECK(g.te.real() == Approx((c - r) / (c + r)));
        CHECK(g.tm.real() == Approx((2.25 * c - r) / (2.25 * c + r)));
        CHECK(g.te.real() == Approx(-0.303337).epsilon(1e-5));
    }
    (void)kPi;
}
