// The built-in building materials' default thicknesses (materials.cpp, scenarios/README.md "Default thicknesses"):
// every building material of ITU-R P.2040-3 Table 3 is a single-layer slab of a documented typical thickness, so
// that it transmits (trace.max_transmissions) and reflects as a slab; metal and the grounds stay half-spaces.
// Checked against published figures (3GPP TR 38.901 Table 7.4.3-1 penetration losses), an independent
// characteristic-matrix T, and a building of built-in materials whose indoor receivers are all reached; the
// building-entry loss is printed beside the ITU-R P.2109-1 median for reference.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <string>

#include "raytrace/reference.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/slab.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "umbra/scenarios/adapters.hpp"
#include "umbra/scenarios/scenario.hpp"
#include "umbra/scenarios/scene_build.hpp"

namespace fs = std::filesystem;
using namespace umbra;
using namespace umbra::raytrace;
using Complex = std::complex<double>;

namespace {

constexpr double kPi = 3.14159265358979323846;

using umbra_ref::slab_t_reference;  // Born & Wolf §1.6 (raytrace/reference.hpp)

/// ITU-R P.2109-1 building entry loss not exceeded with probability p = 0.5 (the median, F⁻¹(0.5) = 0), horizontal
/// incidence (θ = 0), eqs. 1–6 with Table 1's coefficients: traditional (`thermally_efficient` false) or thermally
/// efficient buildings; f in GHz.
double p2109_median_db(double f_ghz, bool thermally_efficient) {
    const double lf = std::log10(f_ghz);
    const double r = thermally_efficient ? 28.19 : 12.64, s = thermally_efficient ? -3.00 : 3.72,
                 t = thermally_efficient ? 8.48 : 0.96, w = thermally_efficient ? 27.8 : 9.1,
                 x = thermally_efficient ? -2.9 : -3.0;
    const double a = r + s * lf + t * lf * lf;   // μ1 = L_h + L_e (θ = 0), A(0.5) = μ1
    const double b = w + x * lf;                 // μ2, B(0.5) = μ2
    const double c = -3.0;
    return 10 * std::log10(std::pow(10.0, 0.1 * a) + std::pow(10.0, 0.1 * b) + std::pow(10.0, 0.1 * c));
}

}  // namespace

TEST_CASE("built-in building materials are slabs of their default thickness; metal and grounds are half-spaces",
          "[raytrace][transmission][materials]") {
    // The documented defaults (scenarios/README.md "Default thicknesses").
    const std::pair<const char*, double> slabs[] = {
        {"concrete", 0.2},   {"brick", 0.1025},   {"plasterboard", 0.0125}, {"wood", 0.04},       {"glass", 0.006},
        {"glass_thz", 0.006}, {"ceiling_board", 0.015}, {"ceiling_board_thz", 0.015}, {"chipboard", 0.018},
        {"plywood", 0.018},  {"marble", 0.02},     {"floorboard", 0.022}};
    for (const auto& [name, d] : slabs) {
        INFO(name);
        const Material& m = material_by_name(name);
        CHECK(m.thickness_m == d);
        CHECK(material_transmits(m));
    }
    for (const char* name : {"metal", "perfect_electric_conductor", "vacuum", "very_dry_ground", "medium_dry_ground",
                             "wet_ground", "medium_dry_ground_p527"}) {
        INFO(name);
        CHECK(material_by_name(name).thickness_m == 0);
        CHECK_FALSE(material_transmits(material_by_name(name)));
    }
    // A slab's reflection is the slab's R, not the half-space's (P.2040-3 §2.2.1.4): brick, 102.5 mm, 3.5 GHz.
    const Material& brick = material_by_name("brick");
    Material half = brick;
    half.thickness_m = 0;
    const FresnelCoefficients r = reflection_coefficients(brick, 3.5e9, 0.8);
    const SlabCoefficients k = slab_coefficients(brick.relative_permittivity(3.5e9), 0.1025, 3.5e9, 0.8);
    CHECK(r.te == k.r_te);
    CHECK(r.tm == k.r_tm);
    CHECK(std::abs(r.te - reflection_coefficients(half, 3.5e9, 0.8).te) > 1e-2);   // a thin, weakly lossy wall
    // The transmitted field against the independent characteristic matrix, TE and TM, several angles and bands.
    for (const char* name : {"concrete", "brick", "glass", "wood", "plasterboard"})
        for (double f : {1.5e9, 3.5e9, 28e9})
            for (double c : {1.0, 0.7, 0.3}) {
                const Material& m = material_by_name(name);
                if (f / 1e9 > m.f_max_ghz) continue;
                const SlabCoefficients s = slab_coefficients(m, f, c);
                const Complex eta = m.relative_permittivity(f);
                INFO(name << " " << f << " Hz, cos " << c);
                CHECK(std::abs(s.t_te - slab_t_reference(eta, m.thickness_m, f, c, false)) < 1e-9);
                CHECK(std::abs(s.t_tm - slab_t_reference(eta, m.thickness_m, f, c, true)) < 1e-9);
            }
}

TEST_CASE("default concrete and glass: normal-incidence loss within 1 dB of 3GPP TR 38.901 Table 7.4.3-1, 2-6 GHz",
          "[raytrace][transmission][materials]") {
    // 38.901 Table 7.4.3-1 (O2I penetration loss of materials): concrete 5 + 4 f, standard glass 2 + 0.2 f [dB].
    for (double f_ghz : {2.0, 3.5, 6.0}) {
        const double concrete = -20 * std::log10(std::abs(slab_coefficients(material_by_name("concrete"), f_ghz * 1e9, 1.0).t_te));
        const double glass = -20 * std::log10(std::abs(slab_coefficients(material_by_name("glass"), f_ghz * 1e9, 1.0).t_te));
        const double brick = -20 * std::log10(std::abs(slab_coefficients(material_by_name("brick"), f_ghz * 1e9, 1.0).t_te));
        std::printf("default slabs at %.1f GHz, normal incidence: concrete 20 cm %.2f dB (38.901: %.2f), glass 6 mm %.2f dB "
                    "(38.901: %.2f), brick 102.5 mm %.2f dB\n", f_ghz, concrete, 5 + 4 * f_ghz, glass, 2 + 0.2 * f_ghz, brick);
        CHECK(std::abs(concrete - (5 + 4 * f_ghz)) < 1.0);
        CHECK(std::abs(glass - (2 + 0.2 * f_ghz)) < 1.0);
    }
}

TEST_CASE("a building of built-in materials: every indoor receiver has a path; entry loss against ITU-R P.2109",
          "[raytrace][transmission][indoor]") {
    // A 20 × 12 × 8 m building, walls and roof of built-in brick, on flat ground, a 3.5 GHz transmitter 25 m up, 60 m off its
    // long side; receivers on a 2 m grid inside at 1.5 m. Built-in materials, no custom thickness.
    const fs::path dir = fs::path(UMBRA_BINARY_DIR) / "test_transmission_defaults";
    fs::create_directories(dir);
    const std::string text =
        "version = 1\n[terrain]\nkind = \"flat\"\nextent = [-150, -150, 150, 150]\n"
        "[materials]\nwalls = \"brick\"\nroofs = \"concrete\"\n"
        "[[objects]]\nkind = \"box\"\nmaterial = \"brick\"\nmin = [-10, -6, 0]\nmax = [10, 6, 8]\n"
        "[source]\nkind = \"transmitter\"\nposition = [0, -66]\nheight_above_ground_m = 25\nfrequency_hz = 3.5e9\n"
        "[receivers]\ngrid = false\n[[receivers.point]]\nname = \"p\"\nx = 0\ny = -100\n";
    const scenarios::Scenario sc = scenarios::parse_scenario_text(text, (dir / "b.toml").string());
    CHECK(sc.trace.max_transmissions == 2);   // a transmitter's default
    const auto scene = scenarios::build_scene(sc);
    std::vector<Vec3> rx;
    for (double x = -9; x <= 9; x += 2)
        for (double y = -5; y <= 5; y += 2) rx.push_back(Vec3{x - scene->origin.x, y - scene->origin.y, 1.5});
    const raytrace::Source src = scenarios::source_for(sc, *scene);
    raytrace::TraceOptions o = scenarios::trace_options(sc.trace);
    o.reflections = true;
    o.diffraction = true;
    const auto res = raytrace::trace(*scene->ray_scene, src, rx, o);
    // The same receivers with the building gone: the free-space (plus ground) reference of the entry loss.
    const double lambda = speed_of_light_m_s / 3.5e9;
    double sum_loss = 0, max_loss = 0;
    std::size_t reached = 0;
    for (std::size_t i = 0; i < rx.size(); ++i) {
        INFO("receiver " << i);
        CHECK_FALSE(res[i].los);
        CHECK_FALSE(res[i].paths.empty());
        reached += !res[i].paths.empty();
        const double d = norm(src.position - rx[i]);
        const double loss = 20 * std::log10(lambda / (4 * kPi * d)) - res[i].path_gain_db;
        sum_loss += loss;
        max_loss = std::max(max_loss, loss);
    }
    CHECK(reached == rx.size());
    // The single wall crossing at normal incidence, by the independent matrix: the floor of the entry loss.
    const Material& brick = material_by_name("brick");
    const double wall_db = -20 * std::log10(std::abs(slab_t_reference(brick.relative_permittivity(3.5e9), 0.1025, 3.5e9, 1.0, false)));
    std::printf("building of built-in materials (brick 102.5 mm walls, 3.5 GHz): %zu of %zu indoor receivers reached; "
                "entry loss against free space mean %.2f dB, max %.2f dB; one brick leaf at normal incidence %.2f dB; "
                "ITU-R P.2109-1 median (horizontal) traditional %.2f dB, thermally efficient %.2f dB\n",
                reached, rx.size(), sum_loss / double(rx.size()), max_loss, wall_db, p2109_median_db(3.5, false),
                p2109_median_db(3.5, true));
    // Sanity: P.2109's median at 3.5 GHz (eqs. 1–6 by hand: 15.72 dB traditional).
    CHECK(std::abs(p2109_median_db(3.5, false) - 15.72) < 0.01);
}

TEST_CASE("default thickness per material: kept by `base`, overridden by thickness_m, none for other models",
          "[raytrace][transmission][materials][scenario]") {
    const fs::path dir = fs::path(UMBRA_BINARY_DIR) / "test_transmission_defaults";
    fs::create_directories(dir);
    const std::string text =
        "version = 1\n[terrain]\nkind = \"flat\"\nextent = [-50, -50, 50, 50]\n"
        "[[materials.custom]]\nname = \"brick_copy\"\nbase = \"brick\"\n"
        "[[materials.custom]]\nname = \"brick_cavity\"\nbase = \"brick\"\nthickness_m = 0.25\n"
        "[[materials.custom]]\nname = \"concrete_half_space\"\nitu_a = 5.24\nitu_b = 0\nitu_c = 0.0462\n"
        "itu_d = 0.7822\nfrequency_range_ghz = [1, 100]\n"
        "[source]\nkind = \"transmitter\"\nposition = [0, 0]\nfrequency_hz = 3.5e9\n";
    const scenarios::Scenario sc = scenarios::parse_scenario_text(text, (dir / "m.toml").string());
    CHECK(scenarios::scenario_material(sc.materials, "brick").thickness_m == 0.1025);
    CHECK(scenarios::scenario_material(sc.materials, "brick_copy").thickness_m == 0.1025);
    CHECK(scenarios::scenario_material(sc.materials, "brick_cavity").thickness_m == 0.25);
    const Material hs = scenarios::scenario_material(sc.materials, "concrete_half_space");
    CHECK(hs.thickness_m == 0);
    CHECK_FALSE(material_transmits(hs));
    // The half-space reflects by Fresnel's eqs. 31a/31b, the built-in concrete as its 20 cm slab.
    const Complex eta = material_by_name("concrete").relative_permittivity(3.5e9);
    CHECK(reflection_coefficients(hs, 3.5e9, 0.6).te == fresnel_reflection(eta, 0.6).te);
    CHECK(reflection_coefficients(material_by_name("concrete"), 3.5e9, 0.6).te ==
          slab_coefficients(eta, 0.2, 3.5e9, 0.6).r_te);
}
