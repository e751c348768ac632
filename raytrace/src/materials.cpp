// ITU-R P.2040-3 Table 3 materials, complex permittivity (eq. 9b) and Fresnel coefficients (eqs. 31a/31b);
// ITU-R P.527-6 §5 soil and water for grounds above P.2040's 10 GHz.
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/slab.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "umbra/base/error.hpp"

namespace umbra::raytrace {
namespace {

/// One row of ITU-R P.2040-3 Table 3: εr' = a·f^b, σ = c·f^d over [f_min, f_max] GHz.
Material itu(const char* name, double a, double b, double c, double d, double f_min_ghz, double f_max_ghz,
             double thickness_m = 0) {
    Material m;
    m.name = name;
    m.a = a, m.b = b, m.c = c, m.d = d;
    m.f_min_ghz = f_min_ghz, m.f_max_ghz = f_max_ghz;
    m.thickness_m = thickness_m;
    return m;
}

// ITU-R P.2040-3 Table 3 ("Material properties"): a, b, c, d, frequency range [GHz]; then the default thickness [m]
// of the building materials, which makes each a single-layer slab (P.2040-3 §2.2.1.4: its R for reflections, its T
// for transmission). Table 3 gives no thickness; these are typical construction dimensions (scenarios/README.md
// "Default thicknesses" names the source of each): concrete 200 mm (a load-bearing wall / floor slab; its slab loss
// at normal incidence, 19.0 dB at 3.5 GHz, is within 1 dB of 3GPP TR 38.901 Table 7.4.3-1's "concrete" 5 + 4·f_GHz from
// 2 to 6 GHz; 6 mm glass likewise of its "standard glass" 2 + 0.2·f_GHz),
// brick 102.5 mm (one leaf of the standard 215 × 102.5 × 65 mm brick, BS EN 771-1 / BS 4729), plasterboard 12.5 mm
// (the standard board, BS EN 520), wood 40 mm (a solid timber door leaf / panel), glass 6 mm (a float-glass window
// pane, BS EN 572-2 nominal series), ceiling board 15 mm (a mineral-fibre tile), chipboard and plywood 18 mm (the
// common sheet, BS EN 312 / BS EN 636), marble 20 mm (a cladding slab), floorboard 22 mm. Metal stays a half-space
// (a sheet of σ = 10⁷ S/m transmits nothing at these frequencies), and so do the grounds.
// Glass and ceiling board have two rows in the table; the 220–450 GHz rows are named *_thz.
const std::vector<Material>& table() {
    static const std::vector<Material> materials = [] {
        std::vector<Material> m = {
            itu("vacuum", 1.0, 0.0, 0.0, 0.0, 0.001, 100.0),
            itu("concrete", 5.24, 0.0, 0.0462, 0.7822, 1.0, 100.0, 0.2),
            itu("brick", 3.91, 0.0, 0.0238, 0.16, 1.0, 40.0, 0.1025),
            itu("plasterboard", 2.73, 0.0, 0.0085, 0.9395, 1.0, 100.0, 0.0125),
            itu("wood", 1.99, 0.0, 0.0047, 1.0718, 0.001, 100.0, 0.04),
            itu("glass", 6.31, 0.0, 0.0036, 1.3394, 0.1, 100.0, 0.006),
            itu("glass_thz", 5.79, 0.0, 0.0004, 1.658, 220.0, 450.0, 0.006),
            itu("ceiling_board", 1.48, 0.0, 0.0011, 1.0750, 1.0, 100.0, 0.015),
            itu("ceiling_board_thz", 1.52, 0.0, 0.0029, 1.029, 220.0, 450.0, 0.015),
            itu("chipboard", 2.58, 0.0, 0.0217, 0.7800, 1.0, 100.0, 0.018),
            itu("plywood", 2.71, 0.0, 0.33, 0.0, 1.0, 40.0, 0.018),
            itu("marble", 7.074, 0.0, 0.0055, 0.9262, 1.0, 60.0, 0.02),
            itu("floorboard", 3.66, 0.0, 0.0044, 1.3515, 50.0, 100.0, 0.022),
            itu("metal", 1.0, 0.0, 1.0e7, 0.0, 1.0, 100.0),
            itu("very_dry_ground", 3.0, 0.0, 0.00015, 2.52, 1.0, 10.0),
            itu("medium_dry_ground", 15.0, -0.1, 0.035, 1.63, 1.0, 10.0),
            itu("wet_ground", 30.0, -0.4, 0.15, 1.30, 1.0, 10.0),
        };
        // Grounds above 10 GHz: ITU-R P.527-6 §5.2 soil, a loam (40 % sand, 20 % clay, 40 % silt, ρs = 2.65 g/cm³)
        // at 20 °C, dry / medium / wet by its volumetric water content (0.05, 0.15, 0.30), valid 1–1000 GHz.
        for (const auto& [name, water] : {std::pair<const char*, double>{"very_dry_ground_p527", 0.05},
                                          {"medium_dry_ground_p527", 0.15},
                                          {"wet_ground_p527", 0.30}}) {
            Material g;
            g.name = name;
            g.f_min_ghz = 1.0;
            g.f_max_ghz = 1000.0;
            g.p527_soil = true;
            g.source = "ITU-R P.527-6 §5.2 soil model";
            g.soil.water_content = water;
            m.push_back(g);
        }
        Material pec = itu("perfect_electric_conductor", 1.0, 0.0, 0.0, 0.0, 0.0, std::numeric_limits<double>::infinity());
        pec.perfect_conductor = true;
        m.push_back(pec);
        return m;
    }();
    return materials;
}

std::string format_number(double v) {
    std::ostringstream os;
    os.precision(10);
    os << v;
    return os.str();
}

/// Throws the InputError naming material, frequency and range when `frequency_hz` is outside [f_min, f_max].
void check_range_only(const Material& m, double frequency_hz) {
    const std::string& name = m.name;
    const double f_min_ghz = m.f_min_ghz, f_max_ghz = m.f_max_ghz;
    const std::string& source = m.source;
    const double f_ghz = frequency_hz / 1e9;
    if (!(f_ghz >= f_min_ghz && f_ghz <= f_max_ghz)) {
        std::string message = "frequency " + format_number(f_ghz) + " GHz is outside the valid range [" +
                              format_number(f_min_ghz) + ", " + format_number(f_max_ghz) + "] GHz of material `" +
                              name + "` (" + source + ")";
        if (name == "glass" || name == "ceiling_board")
            message += "; `" + name + "_thz` covers the table's 220–450 GHz row";
        throw InputError("material " + name, message);
    }
}

}  // namespace

void Material::check_frequency(double frequency_hz) const {
    if (perfect_conductor) return;
    if (p527_soil) {
        check_range_only(*this, frequency_hz);
        try {
            (void)p527_soil_permittivity(soil, frequency_hz);
        } catch (const InputError& e) {
            throw InputError("material " + name, "material `" + name + "`: " + e.message());
        }
        return;
    }
    check_range_only(*this, frequency_hz);
}


double Material::real_permittivity(double frequency_hz) const {
    check_frequency(frequency_hz);
    if (perfect_conductor) return 1.0;
    if (p527_soil) return p527_soil_permittivity(soil, frequency_hz).real();
    return a * std::pow(frequency_hz / 1e9, b);  // P.2040-3 eq. 28
}

double Material::conductivity_s_per_m(double frequency_hz) const {
    check_frequency(frequency_hz);
    if (perfect_conductor) return std::numeric_limits<double>::infinity();
    if (p527_soil) return -p527_soil_permittivity(soil, frequency_hz).imag() * (frequency_hz / 1e9) / 17.98;
    return c * std::pow(frequency_hz / 1e9, d);  // P.2040-3 eq. 29
}

bool Material::transparent() const { return !perfect_conductor && !p527_soil && a == 1.0 && b == 0.0 && c == 0.0; }

std::complex<double> Material::relative_permittivity(double frequency_hz) const {
    check_frequency(frequency_hz);
    if (perfect_conductor) return {1.0, -std::numeric_limits<double>::infinity()};
    if (p527_soil) return p527_soil_permittivity(soil, frequency_hz);
    const double f_ghz = frequency_hz / 1e9;
    const double eps_real = a * std::pow(f_ghz, b);
    const double sigma = c * std::pow(f_ghz, d);
    // P.2040-3 eq. 9b: η = εr' − j·ε'', ε'' = σ/(ε0·ω) = 17.98·σ/f_GHz.
    return {eps_real, -17.98 * sigma / f_ghz};
}

const Material& material_by_name(const std::string& name) {
    for (const Material& m : table())
        if (m.name == name) return m;
    std::string known;
    for (const Material& m : table()) known += (known.empty() ? "" : ", ") + m.name;
    throw InputError("material", "unknown material `" + name + "`; known materials: " + known);
}

std::vector<std::string> material_names() {
    std::vector<std::string> names;
    for (const Material& m : table()) names.push_back(m.name);
    return names;
}

FresnelCoefficients fresnel_reflection(std::complex<double> eta, double cos_incidence) {
    const double c = std::clamp(cos_incidence, 0.0, 1.0);
    if (eta == std::complex<double>(1.0, 0.0)) return {{0.0, 0.0}, {0.0, 0.0}};
    const double sin2 = 1.0 - c * c;
    const std::complex<double> root = std::sqrt(eta - sin2);  // principal branch, Re ≥ 0
    // P.2040-3 eqs. 31a, 31b.
    const std::complex<double> te_den = c + root;
    const std::complex<double> tm_den = eta * c + root;
    FresnelCoefficients r;
    r.te = std::abs(te_den) > 0 ? (c - root) / te_den : std::complex<double>(-1.0, 0.0);
    r.tm = std::abs(tm_den) > 0 ? (eta * c - root) / tm_den : std::complex<double>(-1.0, 0.0);
    return r;
}

FresnelCoefficients reflection_coefficients(const Material& material, double frequency_hz, double cos_incidence) {
    if (material.perfect_conductor) return {{-1.0, 0.0}, {1.0, 0.0}};
    if (material.thickness_m > 0) {
        // A wall of finite thickness: the single-layer slab's R (multiple internal reflections, slab.hpp).
        const SlabCoefficients k = slab_coefficients(material, frequency_hz, cos_incidence);
        return {k.r_te, k.r_tm};
    }
    return fresnel_reflection(material.relative_permittivity(frequency_hz), cos_incidence);
}

std::complex<double> p527_pure_water_permittivity(double temperature_c, double frequency_hz) {
    const double f = frequency_hz / 1e9;
    // P.527-6 §5.1.1: double Debye relaxation of pure water.
    const double theta = 300.0 / (temperature_c + 273.15) - 1.0;         // eq. 11
    const double eps_s = 77.66 + 103.3 * theta;                           // eq. 8
    const double eps_1 = 0.0671 * eps_s;                                  // eq. 9
    const double eps_inf = 3.52 - 7.52 * theta;                           // eq. 10
    const double f1 = 20.20 - 146.4 * theta + 316.0 * theta * theta;     // eq. 12 [GHz]
    const double f2 = 39.8 * f1;                                          // eq. 13 [GHz]
    const double d1 = 1.0 + (f / f1) * (f / f1), d2 = 1.0 + (f / f2) * (f / f2);
    const double re = (eps_s - eps_1) / d1 + (eps_1 - eps_inf) / d2 + eps_inf;          // eq. 6
    const double im = (f / f1) * (eps_s - eps_1) / d1 + (f / f2) * (eps_1 - eps_inf) / d2;  // eq. 7
    return {re, -im};                                                     // eq. 5: η = ε′ − jε″
}

std::complex<double> p527_soil_permittivity(const SoilComposition& soil, double frequency_hz) {
    const double f = frequency_hz / 1e9;
    const double sand = soil.sand_percent, clay = soil.clay_percent;
    const double silt = std::max(0.0, 100.0 - sand - clay);
    // Bulk density from the texture (eq. 57). A constituent under 1 % is left out and the others rescaled to
    // 100 % (P.527-6 §5.2, the note under eq. 57).
    double p[3] = {sand, clay, silt};
    double kept = 0;
    for (double& x : p) kept += x < 1.0 ? (x = 0.0) : x;
    const double k_ln[3] = {0.078886, 0.038753, 0.032732};
    double rho_b = 1.07256;
    for (int i = 0; i < 3; ++i)
        if (p[i] > 0) rho_b += k_ln[i] * std::log(p[i] * 100.0 / kept);
    const double rho_s = soil.specific_gravity, mv = soil.water_content;
    // Effective conductivity, complex (eqs. 65–68), and free water in the soil (eqs. 69, 70).
    const double s1 = 0.0467 + 0.2204 * rho_b - 0.004111 * sand - 0.006614 * clay;
    const double s2 = -1.645 + 1.939 * rho_b - 0.0225622 * sand + 0.01594 * clay;
    const double g = 1.0 + (f / 1.35) * (f / 1.35);
    const double sigma_re = (f / 1.35) * (s1 - s2) / g;
    const double sigma_im = s2 + (s1 - s2) / g;
    const std::complex<double> pw = p527_pure_water_permittivity(soil.temperature_c, frequency_hz);
    const double w = 18.0 * (rho_s - rho_b) / (f * rho_s * mv);
    const double fw_re = pw.real() + w * sigma_re;
    const double fw_im = -pw.imag() + w * sigma_im;
    if (!(fw_re > 0 && fw_im > 0) || !std::isfinite(w))
        throw InputError("ITU-R P.527-6 soil model",
                         "free water in the soil comes out with ε′ = " + format_number(fw_re) + ", ε″ = " +
                             format_number(fw_im) + " (eqs. 69, 70) at " + format_number(f) + " GHz for water content " +
                             format_number(mv) + ": outside the model's domain; give a larger soil_water_content");
    // Refractive mixing (eqs. 58–64), α = 0.65.
    const double alpha = 0.65;
    const double beta_re = 1.2748 - 0.00519 * sand - 0.00152 * clay;
    const double beta_im = 1.33797 - 0.00603 * sand - 0.00166 * clay;
    const double eps_sm = std::pow(1.01 + 0.44 * rho_s, 2) - 0.062;
    const double re = std::pow(1.0 + (rho_b / rho_s) * (std::pow(eps_sm, alpha) - 1.0) +
                                   std::pow(mv, beta_re) * std::pow(fw_re, alpha) - mv,
                               1.0 / alpha);
    const double im = std::pow(std::pow(mv, beta_im) * std::pow(fw_im, alpha), 1.0 / alpha);
    return {re, -im};
}

}  // namespace umbra::raytrace
