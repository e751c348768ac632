// ITU-R P.2040-3 Table 3 materials, complex permittivity (eq. 9b) and Fresnel coefficients (eqs. 31a/31b).
#include "umbra/raytrace/materials.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "umbra/base/error.hpp"

namespace umbra::raytrace {
namespace {

// ITU-R P.2040-3 Table 3 ("Material properties"): a, b, c, d, frequency range [GHz].
// Glass and ceiling board have two rows in the table; the 220–450 GHz rows are named *_thz.
const std::vector<Material>& table() {
    static const std::vector<Material> materials = [] {
        std::vector<Material> m = {
            {"vacuum", 1.0, 0.0, 0.0, 0.0, 0.001, 100.0, false},
            {"concrete", 5.24, 0.0, 0.0462, 0.7822, 1.0, 100.0, false},
            {"brick", 3.91, 0.0, 0.0238, 0.16, 1.0, 40.0, false},
            {"plasterboard", 2.73, 0.0, 0.0085, 0.9395, 1.0, 100.0, false},
            {"wood", 1.99, 0.0, 0.0047, 1.0718, 0.001, 100.0, false},
            {"glass", 6.31, 0.0, 0.0036, 1.3394, 0.1, 100.0, false},
            {"glass_thz", 5.79, 0.0, 0.0004, 1.658, 220.0, 450.0, false},
            {"ceiling_board", 1.48, 0.0, 0.0011, 1.0750, 1.0, 100.0, false},
            {"ceiling_board_thz", 1.52, 0.0, 0.0029, 1.029, 220.0, 450.0, false},
            {"chipboard", 2.58, 0.0, 0.0217, 0.7800, 1.0, 100.0, false},
            {"plywood", 2.71, 0.0, 0.33, 0.0, 1.0, 40.0, false},
            {"marble", 7.074, 0.0, 0.0055, 0.9262, 1.0, 60.0, false},
            {"floorboard", 3.66, 0.0, 0.0044, 1.3515, 50.0, 100.0, false},
            {"metal", 1.0, 0.0, 1.0e7, 0.0, 1.0, 100.0, false},
            {"very_dry_ground", 3.0, 0.0, 0.00015, 2.52, 1.0, 10.0, false},
            {"medium_dry_ground", 15.0, -0.1, 0.035, 1.63, 1.0, 10.0, false},
            {"wet_ground", 30.0, -0.4, 0.15, 1.30, 1.0, 10.0, false},
            {"perfect_electric_conductor", 1.0, 0.0, 0.0, 0.0, 0.0, std::numeric_limits<double>::infinity(), true},
        };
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

}  // namespace

void Material::check_frequency(double frequency_hz) const {
    if (perfect_conductor) return;
    const double f_ghz = frequency_hz / 1e9;
    if (!(f_ghz >= f_min_ghz && f_ghz <= f_max_ghz)) {
        std::string message = "frequency " + format_number(f_ghz) + " GHz is outside the valid range [" +
                              format_number(f_min_ghz) + ", " + format_number(f_max_ghz) + "] GHz of material `" +
                              name + "` (ITU-R P.2040-3 Table 3)";
        if (name == "glass" || name == "ceiling_board")
            message += "; `" + name + "_thz` covers the table's 220–450 GHz row";
        throw InputError("material " + name, message);
    }
}

double Material::real_permittivity(double frequency_hz) const {
    check_frequency(frequency_hz);
    if (perfect_conductor) return 1.0;
    return a * std::pow(frequency_hz / 1e9, b);  // P.2040-3 eq. 28
}

double Material::conductivity_s_per_m(double frequency_hz) const {
    check_frequency(frequency_hz);
    if (perfect_conductor) return std::numeric_limits<double>::infinity();
    return c * std::pow(frequency_hz / 1e9, d);  // P.2040-3 eq. 29
}

std::complex<double> Material::relative_permittivity(double frequency_hz) const {
    check_frequency(frequency_hz);
    if (perfect_conductor) return {1.0, -std::numeric_limits<double>::infinity()};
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
    return fresnel_reflection(material.relative_permittivity(frequency_hz), cos_incidence);
}

}  // namespace umbra::raytrace
