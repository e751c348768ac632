// Diffuse scattering, the model and the field stage on their own (no Embree): the directive lobe's normalisation
// F_α (S4) against numerical quadrature of its defining integral; the energy balance of a patch (the scattered
// power over the hemisphere = S² × the power it intercepts) for the Lambertian and the directive lobes; the
// Lambertian cos θ_s shape; one patch against the radar equation (S6, with the near-field bound S8); the
// micro-facet polarization (S7) against a PEC mirror; the √(1 − S²) specular reduction (S5); reciprocity. Every reference is computed here from the equations of Degli-Esposti et al. 2007.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

#include "raytrace/fixtures.hpp"
#include "raytrace/reference.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/raytrace/field.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/path_geometry.hpp"
#include "umbra/raytrace/scattering.hpp"

using namespace umbra;
using namespace umbra::raytrace;
using Complex = std::complex<double>;
using umbra_ref::kPi;

namespace {

constexpr auto point = fixtures::point_source;  // tests/raytrace/fixtures.hpp

Vec3 from_angles(double theta, double phi) {
    return {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
}

/// A scattering record source → patch at `patch` (normal n, area A) → receiver.
PathGeometry scatter_record(const Vec3& tx, const Vec3& patch, const Vec3& rx, const Vec3& n, double area,
                            ScatteringModel model) {
    PathGeometry g;
    g.type = PathType::scattering;
    GeometryInteraction& s = g.add(Interaction::Kind::scattering);
    s.point = patch;
    s.material = 0;
    s.normal = n;
    s.k_in = normalized(patch - tx);
    s.k_out = normalized(rx - patch);
    s.length_before_m = norm(patch - tx);
    s.s_out_m = norm(rx - patch);
    s.scatter_area_m2 = area;
    s.scatter_model = model;
    g.departure = s.k_in;
    g.arrival = s.k_out;
    g.length_m = s.length_before_m + s.s_out_m;
    g.direct_length_m = norm(rx - tx);
    return g;
}

double field_power(const Path& p) { return std::norm(p.field[0]) + std::norm(p.field[1]) + std::norm(p.field[2]); }

Material rough(const char* base, double s) {
    Material m = material_by_name(base);
    m.scattering_coefficient = s;
    return m;
}

}  // namespace

TEST_CASE("scattering: F_alpha (S4) is the hemisphere integral of the directive lobe", "[raytrace][scattering][model]") {
    // Midpoint quadrature over the front hemisphere (θ_s, φ_s), independent of the closed form.
    const int nt = 400, np = 800;
    double worst = 0;
    for (double theta_i_deg : {0.0, 15.0, 40.0, 65.0, 85.0}) {
        const double ti = theta_i_deg * kPi / 180;
        const Vec3 k_r{std::sin(ti), 0, std::cos(ti)};   // specular direction of k_i = (sin, 0, −cos)
        for (int alpha : {0, 1, 2, 3, 4, 7, 10, 16}) {
            double sum = 0;
            for (int a = 0; a < nt; ++a) {
                const double th = (a + 0.5) * (kPi / 2) / nt;
                double ring = 0;
                for (int b = 0; b < np; ++b) ring += std::pow(0.5 * (1 + dot(k_r, from_angles(th, (b + 0.5) * 2 * kPi / np))), alpha);
                sum += ring * std::sin(th);
            }
            sum *= (kPi / 2 / nt) * (2 * kPi / np);
            const double closed = directive_normalization(alpha, std::cos(ti));
            INFO("theta_i " << theta_i_deg << " alpha " << alpha);
            CHECK(closed == Approx(sum).epsilon(2e-5));
            worst = std::max(worst, std::abs(closed / sum - 1));
        }
    }
    // α = 0: the hemisphere's solid angle; α = 1: π + π cos θ_i / 2 (∫ cos ψ dΩ = π cos θ_r).
    CHECK(directive_normalization(0, 0.3) == Approx(2 * kPi).epsilon(1e-15));
    CHECK(directive_normalization(1, 0.3) == Approx(kPi + kPi * 0.3 / 2).epsilon(1e-15));
    std::printf("F_alpha (S4) vs quadrature: worst relative difference %.2e\n", worst);
}

TEST_CASE("scattering: energy balance of a patch, Lambertian and directive, through the field stage",
          "[raytrace][scattering][energy]") {
    // Σ over the hemisphere of |E_s|² r_s² dΩ must equal S² · |E_i|² · dS cos θ_i, |E_i| = λ/(4π r_i): the patch
    // re-radiates the fraction S² of the power it intercepts (Degli-Esposti 2007 §II).
    // Far field (A ≪ r²): the near-field bound (S8) changes the result by A/(π r²) < 1e-6 at these distances.
    const double f = 3.5e9, lambda = speed_of_light_m_s / f, S = 0.6, A = 2.0, r_i = 2000, r_s = 1000;
    const std::vector<Material> mats{rough("concrete", S)};
    const Vec3 n{0, 0, 1}, patch{0, 0, 0};
    const int nt = 180, np = 360;
    for (auto model : {ScatteringModel{ScatteringModel::Pattern::lambertian, 4},
                       ScatteringModel{ScatteringModel::Pattern::directive, 3},
                       ScatteringModel{ScatteringModel::Pattern::directive, 8}}) {
        for (double theta_i_deg : {10.0, 50.0, 80.0}) {
            for (auto pol : {Source::Polarization::vertical, Source::Polarization::rhcp}) {
                const double ti = theta_i_deg * kPi / 180;
                const Vec3 tx = r_i * Vec3{-std::sin(ti), 0, std::cos(ti)};
                const FieldStage field(point(tx, f, pol), mats);
                double sum = 0;
                for (int a = 0; a < nt; ++a) {
                    const double th = (a + 0.5) * (kPi / 2) / nt;
                    double ring = 0;
                    for (int b = 0; b < np; ++b) {
                        const Vec3 rx = r_s * from_angles(th, (b + 0.5) * 2 * kPi / np);
                        ring += field_power(field.evaluate(scatter_record(tx, patch, rx, n, A, model))) * r_s * r_s;
                    }
                    sum += ring * std::sin(th);
                }
                sum *= (kPi / 2 / nt) * (2 * kPi / np);
                const double e_i2 = std::pow(lambda / (4 * kPi * r_i), 2);
                const double expected = S * S * e_i2 * A * std::cos(ti);
                INFO((model.pattern == ScatteringModel::Pattern::lambertian ? "lambertian" : "directive")
                     << " alpha " << model.alpha_r << " theta_i " << theta_i_deg);
                CHECK(sum == Approx(expected).epsilon(1e-4));
            }
        }
    }
}

TEST_CASE("scattering: the Lambertian lobe is cos theta_s whatever the incidence", "[raytrace][scattering][lambertian]") {
    const double f = 2.4e9, S = 0.4, A = 1.5, r_s = 30;
    const std::vector<Material> mats{rough("brick", S)};
    const ScatteringModel lambert{ScatteringModel::Pattern::lambertian, 4};
    const Vec3 n = normalized(Vec3{1, 0, 0.2}), patch{5, -3, 2};
    // A frame (t1, t2, n) of the tilted surface.
    const Vec3 t1 = normalized(cross(n, Vec3{0, 0, 1})), t2 = cross(n, t1);
    auto dir = [&](double th, double ph) {
        return std::sin(th) * std::cos(ph) * t1 + std::sin(th) * std::sin(ph) * t2 + std::cos(th) * n;
    };
    for (double theta_i_deg : {0.0, 35.0, 75.0}) {
        const Vec3 tx = patch + 60.0 * dir(theta_i_deg * kPi / 180, 0.7);
        const FieldStage field(point(tx, f, Source::Polarization::vertical), mats);
        const double p0 = field_power(field.evaluate(scatter_record(tx, patch, patch + r_s * n, n, A, lambert)));
        for (double th_deg : {10.0, 30.0, 60.0, 85.0})
            for (double ph : {0.0, 1.0, 2.5, 4.0}) {
                const double th = th_deg * kPi / 180;
                const double p = field_power(field.evaluate(scatter_record(tx, patch, patch + r_s * dir(th, ph), n, A, lambert)));
                INFO("theta_i " << theta_i_deg << " theta_s " << th_deg << " phi " << ph);
                CHECK(p / p0 == Approx(std::cos(th)).epsilon(1e-12));
            }
        // Behind the surface: nothing.
        CHECK(field_power(field.evaluate(scatter_record(tx, patch, patch - r_s * dir(0.4, 1), n, A, lambert))) == 0);
    }
}

TEST_CASE("scattering: radar-equation form (S6) of one patch, and the micro-facet polarization (S7)",
          "[raytrace][scattering][polarization]") {
    const double f = 1.8e9, lambda = speed_of_light_m_s / f, S = 0.5, A = 3;
    const std::vector<Material> mats{rough("concrete", S), material_by_name("perfect_electric_conductor")};
    const Vec3 n{0, 0, 1}, patch{0, 0, 0};
    const Vec3 tx{-40, 10, 30};
    for (auto model : {ScatteringModel{ScatteringModel::Pattern::lambertian, 4},
                       ScatteringModel{ScatteringModel::Pattern::directive, 5}}) {
        for (const Vec3 rx : {Vec3{50, 20, 12}, Vec3{-10, -35, 40}, Vec3{40, -10, 30}}) {
            for (auto pol : {Source::Polarization::vertical, Source::Polarization::horizontal, Source::Polarization::lhcp}) {
                const FieldStage field(point(tx, f, pol), mats);
                const Path p = field.evaluate(scatter_record(tx, patch, rx, n, A, model));
                // P_r/P_t = G_t G_r λ² σ / ((4π)³ r_i² r_s²), σ = 4π S² dS cos θ_i f(k_i, k_s).
                const double r_i = norm(tx), r_s = norm(rx);
                const Vec3 k_i = -tx / r_i, k_s = rx / r_s;
                const double cos_i = -k_i.z, cos_s = k_s.z;
                double lobe;
                if (model.pattern == ScatteringModel::Pattern::lambertian) {
                    lobe = cos_s / kPi;
                } else {
                    const Vec3 k_r{k_i.x, k_i.y, -k_i.z};
                    lobe = std::pow(0.5 * (1 + dot(k_r, k_s)), model.alpha_r) / directive_normalization(model.alpha_r, cos_i);
                }
                const double sigma = 4 * kPi * S * S * A * cos_i * lobe;
                // With the near-field bound (S8) on both legs: r² → r² + A/π.
                const double radar = lambda * lambda * sigma /
                                     (std::pow(4 * kPi, 3) * (r_i * r_i + A / kPi) * (r_s * r_s + A / kPi));
                CHECK(std::norm(p.amplitude) + std::norm(p.amplitude_cross) == Approx(radar).epsilon(1e-12));
                // Transverse to the arrival, and the phase of the path length.
                const Complex ek = p.field[0] * k_s.x + p.field[1] * k_s.y + p.field[2] * k_s.z;
                CHECK(std::abs(ek) < 1e-12 * std::sqrt(field_power(p)));
                CHECK(p.excess_delay_s == Approx((r_i + r_s - norm(rx - tx)) / speed_of_light_m_s).epsilon(1e-12));
            }
        }
    }
    // At the specular direction the micro-facet is the surface: the scattered field's polarization is that of a PEC
    // mirror (Γ_TE = −1, Γ_TM = +1; P.2040-3 reference vectors) — the same unit vector, up to the amplitude.
    const Vec3 rx{60, -15, 45};   // specular point of tx → rx on z = 0
    const Vec3 spec = tx + (tx.z / (tx.z + rx.z)) * (Vec3{rx.x, rx.y, -rx.z} - tx);
    for (auto pol : {Source::Polarization::vertical, Source::Polarization::slant, Source::Polarization::rhcp}) {
        const FieldStage field(point(tx, f, pol), mats);
        const ScatteringModel lambert{ScatteringModel::Pattern::lambertian, 4};
        const Path ps = field.evaluate(scatter_record(tx, spec, rx, n, A, lambert));
        PathGeometry r;
        r.type = PathType::reflection;
        GeometryInteraction& i = r.add(Interaction::Kind::reflection);
        i.point = spec, i.material = 1, i.normal = n;
        i.k_in = normalized(spec - tx), i.k_out = normalized(rx - spec);
        r.departure = i.k_in, r.arrival = i.k_out;
        r.length_m = norm(spec - tx) + norm(rx - spec), r.direct_length_m = norm(rx - tx);
        const Path pr = field.evaluate(r);
        // E_s = c · E_r for one complex c: |⟨E_r, E_s⟩| = |E_r||E_s| (Cauchy–Schwarz with equality).
        Complex inner = 0;
        for (int k = 0; k < 3; ++k) inner += std::conj(pr.field[std::size_t(k)]) * ps.field[std::size_t(k)];
        CHECK(std::abs(inner) == Approx(std::sqrt(field_power(pr) * field_power(ps))).epsilon(1e-12));
        // Same phase too: both carry e^{−jk(r_i + r_s)} over the same length, a real positive ratio.
        CHECK(std::abs(std::arg(inner)) < 1e-9);
    }
}

TEST_CASE("scattering: the specular reflection is reduced by sqrt(1 - S^2) (S5), only where S > 0",
          "[raytrace][scattering][specular]") {
    const double f = 2.4e9;
    const Vec3 tx{0, 0, 25}, rx{80, 0, 1.5}, spec{80 * 25 / 26.5, 0, 0};
    for (double S : {0.0, 0.2, 0.5, 0.9, 1.0}) {
        const std::vector<Material> mats{material_by_name("medium_dry_ground"), rough("medium_dry_ground", S)};
        for (auto pol : {Source::Polarization::vertical, Source::Polarization::horizontal, Source::Polarization::rhcp}) {
            const FieldStage field(point(tx, f, pol), mats);
            Path smooth, rough_path;
            for (std::uint16_t m : {std::uint16_t(0), std::uint16_t(1)}) {
                PathGeometry r;
                r.type = PathType::reflection;
                GeometryInteraction& i = r.add(Interaction::Kind::reflection);
                i.point = spec, i.material = m, i.normal = {0, 0, 1};
                i.k_in = normalized(spec - tx), i.k_out = normalized(rx - spec);
                r.departure = i.k_in, r.arrival = i.k_out;
                r.length_m = norm(spec - tx) + norm(rx - spec), r.direct_length_m = norm(rx - tx);
                (m == 0 ? smooth : rough_path) = field.evaluate(r);
            }
            INFO("S = " << S);
            if (S == 0) {
                CHECK(rough_path.amplitude == smooth.amplitude);   // bit for bit
                CHECK(rough_path.amplitude_cross == smooth.amplitude_cross);
            } else {
                CHECK(std::abs(rough_path.amplitude - std::sqrt(1 - S * S) * smooth.amplitude) <=
                      1e-15 * std::abs(smooth.amplitude));
            }
        }
    }
}

TEST_CASE("scattering: reciprocity of a scattering record (Lambertian exact, directive by F(theta_s)/F(theta_i))",
          "[raytrace][scattering][reciprocity]") {
    const double f = 3.5e9, S = 0.7, A = 2.5;
    const std::vector<Material> mats{rough("brick", S)};
    const Vec3 n = normalized(Vec3{0.2, -1, 0.1}), patch{3, 4, 5};
    const Vec3 a{-30, -60, 20}, b{45, -20, 2};
    for (auto pol : {Source::Polarization::vertical, Source::Polarization::slant, Source::Polarization::rhcp}) {
        for (auto model : {ScatteringModel{ScatteringModel::Pattern::lambertian, 4},
                           ScatteringModel{ScatteringModel::Pattern::directive, 6}}) {
            const Path ab = FieldStage(point(a, f, pol), mats).evaluate(scatter_record(a, patch, b, n, A, model));
            const Path ba = FieldStage(point(b, f, pol), mats).evaluate(scatter_record(b, patch, a, n, A, model));
            double ratio = 1;   // power forward / backward
            if (model.pattern == ScatteringModel::Pattern::directive) {
                // (S1) with (S3): forward cos θ_a / F(θ_a), backward cos θ_b / F(θ_b); the lobe itself is symmetric
                // (k_r·k_s is the same both ways). The ER model's per-incidence normalisation is not reciprocal.
                const double cos_a = dot(normalized(a - patch), n), cos_b = dot(normalized(b - patch), n);
                ratio = (cos_a / cos_b) * directive_normalization(model.alpha_r, cos_b) /
                        directive_normalization(model.alpha_r, cos_a);
            } else if (pol == Source::Polarization::vertical) {
                // v(−k) = v(k): the same antenna both ways; T is symmetric, so the amplitude (and phase) agree.
                CHECK(std::abs(ab.amplitude - ba.amplitude) < 1e-12 * std::abs(ab.amplitude));
            }
            // Slant and circular Jones vectors are defined per ray (h(−k) = −h(k)): the powers agree, co and cross.
            const double total_ab = std::norm(ab.amplitude) + std::norm(ab.amplitude_cross);
            const double total_ba = std::norm(ba.amplitude) + std::norm(ba.amplitude_cross);
            INFO("pol " << int(pol) << " alpha " << model.alpha_r);
            CHECK(total_ab / total_ba == Approx(ratio).epsilon(1e-12));
            CHECK(std::abs(std::norm(ab.amplitude) - ratio * std::norm(ba.amplitude)) < 1e-12 * total_ab);
            CHECK(std::abs(std::norm(ab.amplitude_cross) - ratio * std::norm(ba.amplitude_cross)) < 1e-12 * total_ab);
        }
    }
}

TEST_CASE("scattering: accumulation adds scattered paths in power, reported apart", "[raytrace][scattering][accumulate]") {
    Source s = point({0, 0, 10}, 2.4e9, Source::Polarization::vertical);
    ReceiverResult r;
    Path los, sc1, sc2;
    los.type = PathType::los, los.amplitude = Complex(3e-4, 1e-4), los.length_m = 100;
    sc1.type = PathType::scattering, sc1.amplitude = Complex(0, 2e-5), sc1.amplitude_cross = 1e-6, sc1.length_m = 120;
    sc2.type = PathType::scattering, sc2.amplitude = Complex(-2e-5, 0), sc2.length_m = 130;
    r.paths = {los, sc1, sc2};
    accumulate(s, true, r);
    const double diffuse = std::norm(sc1.amplitude) + std::norm(sc2.amplitude);
    CHECK(r.path_gain_db == Approx(10 * std::log10(std::norm(los.amplitude) + diffuse)).margin(1e-12));
    CHECK(r.diffuse_path_gain_db == Approx(10 * std::log10(diffuse)).margin(1e-12));
    CHECK(r.diffuse_cross_path_gain_db == Approx(10 * std::log10(1e-12)).margin(1e-9));
    // Coherently the two scattered amplitudes (equal size, 90° apart) would give the same here; make them opposite:
    r.paths = {los, sc1, sc1};
    r.paths[2].amplitude = -sc1.amplitude;
    accumulate(s, true, r);
    CHECK(r.diffuse_path_gain_db == Approx(10 * std::log10(2 * std::norm(sc1.amplitude))).margin(1e-12));
    CHECK(r.n_paths == 3);
}
