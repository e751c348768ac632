// ITU-R P.2040-3 materials and Fresnel reflection coefficients.
#pragma once
#include <complex>
#include <string>
#include <vector>

namespace umbra::raytrace {

/// A material of ITU-R P.2040-3 Table 3: εr' = a·f^b, σ = c·f^d (f in GHz, σ in S/m), valid in [f_min, f_max] GHz.
/// A perfect conductor is a material with `perfect_conductor` set.
struct Material {
    std::string name;     ///< as in the Recommendation, snake_case: "concrete", "medium_dry_ground", …
    double a = 1, b = 0, c = 0, d = 0;
    double f_min_ghz = 0, f_max_ghz = 0;
    bool perfect_conductor = false;

    /// Complex relative permittivity η = εr' − j·σ/(ε0·ω)  (P.2040-3 eq. 9b, with 17.98·σ/f for f in GHz).
    /// Throws InputError naming the material, the frequency and the valid range when f is outside it.
    std::complex<double> relative_permittivity(double frequency_hz) const;
};

/// Looks a material up by name; throws InputError listing the known names when there is none.
const Material& material_by_name(const std::string& name);
/// All known material names, in table order.
std::vector<std::string> material_names();

/// Fresnel reflection coefficients of a smooth half-space (P.2040-3 eqs. 31a/31b), for the field components
/// perpendicular (TE, "s") and parallel (TM, "p") to the plane of incidence.
struct FresnelCoefficients {
    std::complex<double> te, tm;
};
/// `cos_incidence`: cosine of the angle between the incoming ray and the surface normal, in [0, 1].
FresnelCoefficients fresnel_reflection(std::complex<double> relative_permittivity, double cos_incidence);

}  // namespace umbra::raytrace
