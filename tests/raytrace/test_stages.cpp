// The field and accumulation stages on their own (no Embree, no RayScene): PathGeometry records written by hand for
// a LOS path, a ground reflection and a knife-edge diffraction, against Friis, the two-ray closed form with the
// Fresnel coefficients of ITU-R P.2040-3 and the exact half-plane solution (reference.hpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <vector>

#include "raytrace/fixtures.hpp"
#include "raytrace/reference.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/raytrace/field.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/path_geometry.hpp"

using namespace umbra;
using namespace umbra::raytrace;
using Complex = std::complex<double>;
using umbra_ref::kPi;

namespace {

constexpr auto point = fixtures::point_source;  // tests/raytrace/fixtures.hpp

PathGeometry los_geometry(const Vec3& tx, const Vec3& rx) {
    PathGeometry g;
    g.type = PathType::los;
    g.length_m = g.direct_length_m = norm(rx - tx);
    g.departure = g.arrival = normalized(rx - tx);
    return g;
}

double db20(Complex v) { return 20 * std::log10(std::abs(v)); }

}  // namespace

TEST_CASE("field stage: a LOS record gives Friis, co-polar only", "[raytrace][stages][field]") {
    const std::vector<Material> none;
    for (auto pol : {Source::Polarization::vertical, Source::Polarization::horizontal, Source::Polarization::rhcp}) {
        const double f = 2.4e9, lambda = speed_of_light_m_s / f, k = 2 * kPi / lambda;
        const Vec3 tx{3, -4, 25}, rx{120, 80, 1.5};
        const FieldStage field(point(tx, f, pol), none);
        const Path p = field.evaluate(los_geometry(tx, rx));
        const double d = norm(rx - tx);
        const Complex friis = lambda / (4 * kPi * d) * std::polar(1.0, -k * d);   // Friis, isotropic, e^{−jkd}
        CHECK(std::abs(p.amplitude - friis) < 1e-12 * std::abs(friis));
        CHECK(std::abs(p.amplitude_cross) < 1e-15 * std::abs(friis));
        CHECK(p.excess_delay_s == 0);
        CHECK(p.interactions.empty());
        // |E|² = |co|² + |cross|² (the receive pair is orthonormal).
        const double e2 = std::norm(p.field[0]) + std::norm(p.field[1]) + std::norm(p.field[2]);
        CHECK(e2 == Approx(std::norm(p.amplitude) + std::norm(p.amplitude_cross)).epsilon(1e-12));
    }
    // Plane wave: spreading at range_m, phase referenced to the origin (L = range − u·rx).
    Source s;
    s.direction_to_source = normalized(Vec3{1, 2, 3});
    s.range_m = 2.0e7;
    const FieldStage field(s, none);
    const Vec3 rx{40, -30, 2};
    PathGeometry g;
    g.length_m = g.direct_length_m = s.range_m - dot(s.direction_to_source, rx);
    g.departure = g.arrival = -s.direction_to_source;
    const Path p = field.evaluate(g);
    const double lambda = speed_of_light_m_s / s.frequency_hz;
    const Complex ref = lambda / (4 * kPi * s.range_m) * std::polar(1.0, 2 * kPi / lambda * dot(s.direction_to_source, rx));
    // L ≈ 2e7 m holds ~4e-9 m (2e7·2^-52): the phase is exact to k·4e-9 ≈ 1.3e-7 rad.
    CHECK(std::abs(p.amplitude - ref) < 1e-6 * std::abs(ref));
    CHECK(std::abs(p.amplitude) == Approx(lambda / (4 * kPi * s.range_m)).epsilon(1e-12));
}

TEST_CASE("field + accumulation stages: two-ray over medium dry ground against the closed form",
          "[raytrace][stages][field][two_ray]") {
    const std::vector<Material> mats{material_by_name("medium_dry_ground")};
    const double f = 2.4e9, lambda = speed_of_light_m_s / f, k = 2 * kPi / lambda;
    // P.2040-3 Table 3, medium dry ground: a = 15, b = −0.1, c = 0.035, d = 1.63.
    const Complex eta = umbra_ref::eta_p2040(15, -0.1, 0.035, 1.63, f / 1e9);
    for (auto pol : {Source::Polarization::vertical, Source::Polarization::horizontal}) {
        for (double d : {20.0, 75.0, 300.0, 1500.0}) {
            const double h1 = 25, h2 = 1.5;
            const Vec3 tx{0, 0, h1}, rx{d, 0, h2}, spec{d * h1 / (h1 + h2), 0, 0};
            const FieldStage field(point(tx, f, pol), mats);
            PathGeometry r;
            r.type = PathType::reflection;
            GeometryInteraction& i = r.add(Interaction::Kind::reflection);
            i.point = spec;
            i.material = 0;
            i.normal = {0, 0, 1};
            i.k_in = normalized(spec - tx);
            i.k_out = normalized(rx - spec);
            r.departure = i.k_in;
            r.arrival = i.k_out;
            r.length_m = norm(spec - tx) + norm(rx - spec);
            r.direct_length_m = norm(rx - tx);
            ReceiverResult res;
            res.paths.push_back(field.evaluate(los_geometry(tx, rx)));
            res.paths.push_back(field.evaluate(r));
            accumulate(field.source(), true, res);

            const double d1 = norm(rx - tx), d2 = std::hypot(d, h1 + h2), cos_t = (h1 + h2) / d2;
            // Over flat ground v(k) reflects with Γ_TM, h(k) with Γ_TE (P.2040-3 eqs. 31a/31b).
            const Complex gamma = pol == Source::Polarization::vertical ? umbra_ref::gamma_tm(eta, cos_t)
                                                                       : umbra_ref::gamma_te(eta, cos_t);
            const Complex e_los = lambda / (4 * kPi * d1) * std::polar(1.0, -k * d1);
            const Complex e_ref = gamma * lambda / (4 * kPi * d2) * std::polar(1.0, -k * d2);
            INFO((pol == Source::Polarization::vertical ? "V" : "H") << " d = " << d);
            CHECK(std::abs(res.paths[1].amplitude - e_ref) < 1e-9 * std::abs(e_ref));
            CHECK(std::abs(res.paths[1].amplitude_cross) < 1e-12 * std::abs(e_ref));
            CHECK(res.paths[1].excess_delay_s == Approx((d2 - d1) / speed_of_light_m_s).epsilon(1e-9));
            CHECK(res.n_paths == 2);
            CHECK(res.path_gain_db == Approx(db20(e_los + e_ref)).margin(1e-9));
            CHECK(res.power_dbm == Approx(db20(e_los + e_ref)).margin(1e-9));   // EIRP 0 dBm
            CHECK(res.strongest_path == (std::abs(e_ref) > std::abs(e_los) ? 1 : 0));
            // Two taps: σ_τ = √(w1·w2)/(w1 + w2)·Δτ.
            const double w1 = std::norm(e_los), w2 = std::norm(e_ref);
            const double sigma = std::sqrt(w1 * w2) / (w1 + w2) * (d2 - d1) / speed_of_light_m_s;
            CHECK(res.rms_delay_spread_s == Approx(sigma).epsilon(1e-6));
        }
    }
}

TEST_CASE("field stage: a knife-edge record against the exact half-plane solution", "[raytrace][stages][field][knife_edge]") {
    // PEC half-plane x = 0, z < h, edge along +y. Edge frame (edges.hpp): face 0 on the source side, f0 = −z (into
    // the face), n0 = −x (its outward normal), ê = f0 × n0 = +y; φ from f0 towards n0.
    const std::vector<Material> mats{material_by_name("perfect_electric_conductor")};
    const double f = 1.575e9, lambda = speed_of_light_m_s / f, k = 2 * kPi / lambda;
    const Vec3 tx{-1000, 0, 0}, rx{200, 0, 0};
    auto angle = [](const Vec3& d) { const double a = std::atan2(-d.x, -d.z); return a < 0 ? a + 2 * kPi : a; };
    for (double h : {-5.0, 3.0, 10.0, 20.0}) {
        for (bool soft : {true, false}) {
            // E ∥ edge (y) is soft: for rays along ±x that is the horizontal polarization h(k) = z × k.
            const FieldStage field(point(tx, f, soft ? Source::Polarization::horizontal : Source::Polarization::vertical),
                                   mats);
            const Vec3 Q{0, 0, h};
            PathGeometry g;
            g.type = PathType::diffraction;
            GeometryInteraction& e = g.add(Interaction::Kind::diffraction);
            e.point = Q;
            e.edge_dir = {0, 1, 0};
            e.wedge_n = 2;
            e.k_in = normalized(Q - tx);
            e.k_out = normalized(rx - Q);
            e.phi_p = angle(tx - Q);
            e.phi = angle(rx - Q);
            e.length_before_m = e.s_in_m = norm(Q - tx);
            e.s_out_m = norm(rx - Q);
            g.departure = e.k_in;
            g.arrival = e.k_out;
            g.length_m = e.length_before_m + e.s_out_m;
            g.direct_length_m = norm(rx - tx);
            const Path p = field.evaluate(g);
            const double d = norm(rx - tx);
            const Complex fs = lambda / (4 * kPi * d) * std::polar(1.0, -k * d);
            // Total field / free space: the diffracted record plus the LOS record when the receiver is lit.
            Complex traced = p.amplitude;
            const bool lit = h < 0;
            if (lit) traced += field.evaluate(los_geometry(tx, rx)).amplitude;
            const Complex exact = umbra_ref::exact_wedge(2.0, k, norm(rx - Q), e.phi, norm(tx - Q), e.phi_p, 0, soft) *
                                  (d * std::polar(1.0, k * d));
            INFO("h = " << h << (soft ? " soft" : " hard") << ": stage " << db20(traced / fs) << " dB, exact "
                        << db20(exact) << " dB");
            CHECK(std::abs(db20(traced / fs) - db20(exact)) < 0.05);
            CHECK(std::abs(std::arg(traced / fs / exact)) < 0.01);
            CHECK(p.excess_delay_s == Approx((g.length_m - d) / speed_of_light_m_s).epsilon(1e-12));
            REQUIRE(p.interactions.size() == 1);
            CHECK(p.interactions[0].kind == Interaction::Kind::diffraction);
        }
    }
}

TEST_CASE("accumulation stage: no path, and coverage without the path list", "[raytrace][stages][accumulate]") {
    ReceiverResult none;
    accumulate(Source{}, true, none);
    CHECK(none.n_paths == 0);
    CHECK(none.path_gain_db == no_path_db);
    CHECK(none.power_dbm == no_path_db);
    CHECK(none.strongest_path == -1);
    // A lone LOS path: the LOS-only closed form gives what the field + accumulation stages give.
    const std::vector<Material> noneM;
    for (auto pol : {Source::Polarization::vertical, Source::Polarization::slant, Source::Polarization::lhcp}) {
        Source s = point({0, 0, 30}, 3.5e9, pol);
        s.eirp_dbm = 43;
        s.receiver_polarization = Source::Polarization::rhcp;
        const FieldStage field(s, noneM);
        const Vec3 rx{250, 10, 1.5};
        ReceiverResult a, b;
        a.paths.push_back(field.evaluate(los_geometry(s.position, rx)));
        accumulate(s, false, a);
        CHECK(a.paths.empty());
        CHECK(a.strongest_path == -1);
        double co = 0, cross = 0;
        los_polarization_match_db(s, co, cross);
        accumulate_los_only(s, free_space_path_gain_db(norm(rx - s.position), s.frequency_hz), co, cross, b);
        CHECK(a.n_paths == 1);
        CHECK(b.n_paths == 1);
        CHECK(a.path_gain_db == Approx(b.path_gain_db).margin(1e-9));
        CHECK(a.cross_path_gain_db == Approx(b.cross_path_gain_db).margin(1e-9));
        CHECK(a.power_dbm == Approx(b.power_dbm).margin(1e-9));
        // RHCP receiver: a linear wave loses 3 dB, LHCP is fully cross-polar.
        const double fs = free_space_path_gain_db(norm(rx - s.position), s.frequency_hz);
        if (pol != Source::Polarization::lhcp) CHECK(a.path_gain_db == Approx(fs - 10 * std::log10(2.0)).margin(1e-9));
        else CHECK(a.cross_path_gain_db == Approx(fs).margin(1e-9));
    }
}
