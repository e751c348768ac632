// ITU-R P.2040-3 materials and Fresnel reflection coefficients.
#pragma once
#include <complex>
#include <string>
#include <vector>

namespace umbra::raytrace {

/// Soil parameters of the ITU-R P.527-6 §5.2 model (semi-empirical, after Dobson et al. 1985 / Peplinski et al.
/// 1995): the complex permittivity of a sand/clay/silt mixture holding water, valid to 1000 GHz.
struct SoilComposition {
    double sand_percent = 40;         ///< [0, 100]
    double clay_percent = 20;         ///< [0, 100]; silt = 100 − sand − clay
    double water_content = 0.15;      ///< volumetric water content m_v, (0, 1)
    double temperature_c = 20;        ///< [-20, 50] °C (free water above freezing: keep it > 0)
    double specific_gravity = 2.65;   ///< ρ_s of the dry solids, g/cm³, (1, 5]
};

/// A material: εr' = a·f^b, σ = c·f^d (f in GHz, σ in S/m; ITU-R P.2040-3 eqs. 28, 29), valid in
/// [f_min, f_max] GHz — Table 3's rows, or a custom material (ε′ and σ directly: a = ε′, c = σ, b = d = 0) — or
/// the P.527-6 soil model (`soil` set). A perfect conductor is a material with `perfect_conductor` set (valid at
/// every frequency). Names follow the Recommendation in snake_case. Glass and ceiling board have a second frequency
/// range in Table 3 (220–450 GHz); those are the separate materials "glass_thz" and "ceiling_board_thz".
struct Material {
    std::string name;     ///< as in the Recommendation, snake_case: "concrete", "medium_dry_ground", …
    double a = 1, b = 0, c = 0, d = 0;
    double f_min_ghz = 0, f_max_ghz = 0;
    bool perfect_conductor = false;
    /// Slab thickness [m]; 0 = a half-space (eqs. 31a/31b: metal, grounds); building materials have a default.
    /// With a thickness, reflection_coefficients() gives the single-layer slab's R (slab.hpp).
    double thickness_m = 0;
    /// Scattering coefficient S in [0, 1] (Degli-Esposti 2007: the specular part is reduced by √(1 − S²)). Parsed,
    /// validated and stored for the diffuse-scattering mechanism, which does not exist yet: nothing reads it today.
    double scattering_coefficient = 0;
    /// Set: the permittivity comes from ITU-R P.527-6 §5.2 with these parameters (a, b, c, d unused).
    bool p527_soil = false;
    SoilComposition soil;
    /// Where the numbers come from, for messages ("ITU-R P.2040-3 Table 3", "scenario material", …).
    std::string source = "ITU-R P.2040-3 Table 3";

    /// Complex relative permittivity η = εr' − j·σ/(ε0·ω)  (P.2040-3 eq. 9b, with 17.98·σ/f for f in GHz;
    /// time dependence e^{+jωt}). Throws InputError naming the material, the frequency and the valid range when f
    /// is outside it. For a perfect conductor it returns 1 − j·∞ (use `reflection_coefficients`).
    std::complex<double> relative_permittivity(double frequency_hz) const;
    /// εr' = a·f_GHz^b and σ = c·f_GHz^d [S/m] (P.2040-3 eqs. 28, 29), or Re η and −Im η·f_GHz/17.98 of the soil
    /// model; same range check as above.
    double real_permittivity(double frequency_hz) const;
    double conductivity_s_per_m(double frequency_hz) const;
    /// Throws the InputError described above when `frequency_hz` is outside [f_min, f_max].
    void check_frequency(double frequency_hz) const;
    /// True when the material is free space at every frequency (η ≡ 1: "vacuum", or a custom ε′ = 1, σ = 0): such a
    /// surface neither reflects, blocks nor diffracts (RayScene leaves it out of Embree; the tracer skips it).
    bool transparent() const;
};

/// ITU-R P.527-6 §5.2 complex relative permittivity of soil (eqs. 57–71: bulk density from the texture, the
/// effective conductivity, free water from the pure-water double-Debye model of §5.1.1, then the refractive mixing
/// with α = 0.65), e^{+jωt}: η = ε′ − jε″. `frequency_hz` > 0; no range check here (the Material does it).
std::complex<double> p527_soil_permittivity(const SoilComposition& soil, double frequency_hz);
/// ITU-R P.527-6 §5.1.1 pure water (double Debye, eqs. 6–13) at `temperature_c`, η = ε′ − jε″.
std::complex<double> p527_pure_water_permittivity(double temperature_c, double frequency_hz);

/// Looks a material up by name; throws InputError listing the known names when there is none.
const Material& material_by_name(const std::string& name);
/// All known material names, in table order: P.2040-3 Table 3, the P.527-6 grounds ("*_ground_p527", valid
/// 1–1000 GHz), "perfect_electric_conductor" last.
std::vector<std::string> material_names();

/// Fresnel reflection coefficients of a smooth half-space (P.2040-3 eqs. 31a/31b), for the field components
/// perpendicular (TE, "s") and parallel (TM, "p") to the plane of incidence:
///   Γ_TE = (cosθ − √(η − sin²θ)) / (cosθ + √(η − sin²θ))          (31a)
///   Γ_TM = (η·cosθ − √(η − sin²θ)) / (η·cosθ + √(η − sin²θ))      (31b)
/// Sign convention (that of eq. 31b): with k_i, k_r the incident and reflected unit propagation vectors and n the
/// surface normal on the incident side, the TE reference vector is e_s = k_i × n / |k_i × n| for both waves and the
/// TM reference vectors are e_p = e_s × k (e_p,i = e_s × k_i, e_p,r = e_s × k_r). Then
///   E_r = Γ_TE (E_i·e_s) e_s + Γ_TM (E_i·e_p,i) e_p,r.
/// Consequences: at normal incidence Γ_TE = (1 − √η)/(1 + √η) and Γ_TM = −Γ_TE (both describe the same physical
/// reflection, the TM reference vector flips); at grazing incidence both → −1; a perfect conductor gives
/// Γ_TE = −1, Γ_TM = +1 (the limit η → ∞). √ is the principal root (Re ≥ 0).
struct FresnelCoefficients {
    std::complex<double> te, tm;
};
/// `cos_incidence`: cosine of the angle between the incoming ray and the surface normal, in [0, 1]
/// (clamped). For η = 1 (vacuum) both coefficients are 0.
FresnelCoefficients fresnel_reflection(std::complex<double> relative_permittivity, double cos_incidence);
/// Same for a material at a frequency, handling the perfect conductor (Γ_TE = −1, Γ_TM = +1). A material with a
/// thickness reflects as a single-layer slab (slab.hpp, P.2040-3 multiple internal reflections), a transparent one
/// not at all (0). Throws the InputError of `Material::relative_permittivity` outside the material's range.
FresnelCoefficients reflection_coefficients(const Material& material, double frequency_hz, double cos_incidence);

}  // namespace umbra::raytrace
