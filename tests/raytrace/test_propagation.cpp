// Propagation physics against closed forms and exact solutions: UTD vs the exact wedge and half-plane solutions,
// multi-bounce image positions, Fresnel / polarization, and invariants (reciprocity, energy, continuity).
// Reference implementations: reference.hpp (from the literature, independent of the tracer).
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "raytrace/fixtures.hpp"
#include "raytrace/reference.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/base/mesh.hpp"
#include "umbra/raytrace/edges.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/scene.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "umbra/raytrace/utd.hpp"

using namespace umbra;
using namespace umbra::raytrace;
using namespace umbra::raytrace::fixtures;
using umbra::SurfaceKind;
using umbra::TriangleMesh;
using Complex = std::complex<double>;
using umbra_ref::kPi;


TEST_CASE("UTD transition function against direct integration and its limits", "[raytrace][utd]") {
    // F(X) = 2j√X e^{jX} ∫_{√X}^∞ e^{−jτ²}dτ (K-P 1974 eq. 26); the tail integral by Simpson on the
    // steepest-descent ray τ = √X + t·e^{−jπ/4} (e^{−2√X t e^{−jπ/4} ...} decays).
    for (double X : {1e-4, 0.01, 0.1, 0.5, 1.0, 2.0, 5.0, 20.0, 300.0}) {
        const double x = std::sqrt(X);
        const Complex rot = std::polar(1.0, -kPi / 4);
        auto f = [&](double t) { const Complex tau = x + t * rot; return std::exp(Complex(0, -1) * tau * tau) * rot; };
        const int N = 200000;
        const double tmax = 12.0, h = tmax / N;
        Complex sum = f(0) + f(tmax);
        for (int i = 1; i < N; ++i) sum += (i % 2 ? 4.0 : 2.0) * f(i * h);
        const Complex ref = Complex(0, 2) * x * std::polar(1.0, X) * sum * (h / 3);
        INFO("X = " << X);
        CHECK(std::abs(utd_transition(X) - ref) < 1e-9);
    }
    CHECK(std::abs(utd_transition(1e4) - Complex(1, 0.5e-4)) < 1e-8);
    CHECK(std::abs(fresnel_tail(0) - std::sqrt(kPi) / 2 * std::polar(1.0, -kPi / 4)) < 1e-13);
}

namespace {

/// Runs the tracer around a PEC 90° block corner (edge on the z axis), source at 100 m, receivers at 10 m.
struct WedgeRun {
    std::vector<double> phi_deg;
    std::vector<Complex> traced, exact;
};

WedgeRun wedge_90(double phi_src_deg, Source::Polarization pol) {
    // Block x ∈ [−500, 0], y ∈ [−500, 0], z ∈ [−500, 500]. Face 0 = the face y = 0 (normal +y); φ from −x
    // towards +y, exterior φ ∈ [0°, 270°], face n is x = 0 (normal +x).
    MeshBuilder m;
    m.closed_box({-500, -500, -500}, {0, 0, 500}, 0);
    const RayScene scene(m.mesh, {material_by_name("perfect_electric_conductor")}, m.material);
    const double f = 1.575e9, k = 2 * kPi * f / speed_of_light_m_s, lambda = speed_of_light_m_s / f;
    auto at = [](double r, double phi_deg) {
        const double a = phi_deg * kPi / 180;
        return Vec3{-r * std::cos(a), r * std::sin(a), 0};
    };
    const Source src = point_source(at(100, phi_src_deg), f, pol);
    WedgeRun out;
    std::vector<Vec3> rx;
    for (int d = 5; d <= 265; d += 5) out.phi_deg.push_back(d), rx.push_back(at(10, d));
    TraceOptions opt;
    opt.diffraction = true;
    opt.max_diffraction_distance_m = 50;
    const auto res = trace(scene, src, rx, opt);
    const bool soft = pol == Source::Polarization::vertical;   // E ∥ edge
    for (std::size_t i = 0; i < rx.size(); ++i) {
        out.traced.push_back(total(res[i]));
        auto exact = [&](double phi) {
            return lambda / (4 * kPi) * umbra_ref::exact_wedge(1.5, k, 10, phi, 100, phi_src_deg * kPi / 180, 0, soft);
        };
        Complex e = exact(out.phi_deg[i] * kPi / 180);
        // On a boundary the integral is singular but the total field is continuous: the mean of both sides.
        if (!std::isfinite(std::abs(e)))
            e = 0.5 * (exact(out.phi_deg[i] * kPi / 180 - 1e-5) + exact(out.phi_deg[i] * kPi / 180 + 1e-5));
        out.exact.push_back(e);
    }
    return out;
}

}  // namespace

TEST_CASE("UTD on a PEC 90-degree wedge against the exact (Macdonald / Biot-Tolstoy) solution", "[raytrace][utd][wedge]") {
    for (double src : {60.0, 120.0}) {
        const double bounds[2] = {src < 90 ? 180 - src : 360 - src, src < 90 ? 180 + src : 180 - src};
        for (auto pol : {Source::Polarization::vertical, Source::Polarization::horizontal}) {
            const WedgeRun r = wedge_90(src, pol);
            double max_far = 0, max_near = 0;
            for (std::size_t i = 0; i < r.phi_deg.size(); ++i) {
                const double err = std::abs(db(r.traced[i]) - db(r.exact[i]));
                const double dist = std::min(std::abs(r.phi_deg[i] - bounds[0]), std::abs(r.phi_deg[i] - bounds[1]));
                (dist >= 10 ? max_far : max_near) = std::max(dist >= 10 ? max_far : max_near, err);
                INFO("source " << src << "°, " << (pol == Source::Polarization::vertical ? "soft" : "hard")
                               << ", φ = " << r.phi_deg[i] << "°: traced " << db(r.traced[i]) << " dB, exact "
                               << db(r.exact[i]) << " dB");
                if (dist >= 10) CHECK(err < 0.05);
                else CHECK(err < 0.05);
            }
            std::printf("wedge_90 source %.0f deg %s: max |UTD - exact| = %.4f dB (>= 10 deg from boundaries), %.4f dB near\n",
                        src, pol == Source::Polarization::vertical ? "soft" : "hard", max_far, max_near);
        }
    }
}

namespace {

/// Knife edge: a two-sided PEC screen in the plane x = 0 with its top edge (along y) at z = h; transmitter at
/// (−1000, 0, 0), receiver at (200, 0, 0). Returns E/E_free-space for the traced and exact fields.
struct KnifeEdge {
    Complex traced, exact;
};
KnifeEdge knife_edge(double h, bool soft, double rx_z = 0) {
    MeshBuilder m;
    m.screen({0, -3000, -3000}, {0, 3000, -3000}, {0, 3000, h}, {0, -3000, h}, 0);
    const RayScene scene(m.mesh, {material_by_name("perfect_electric_conductor")}, m.material);
    const double f = 1.575e9, k = 2 * kPi * f / speed_of_light_m_s;
    // E ∥ edge (y) is soft: for rays along ±x that is the horizontal polarization h(k) = z × k.
    const Source src = point_source({-1000, 0, 0}, f, soft ? Source::Polarization::horizontal : Source::Polarization::vertical);
    TraceOptions opt;
    opt.diffraction = true;
    opt.max_diffraction_distance_m = 1000;
    const Vec3 rx{200, 0, rx_z};
    const auto r = trace(scene, src, {rx}, opt);
    const double d = norm(rx - src.position);
    const Complex fs = speed_of_light_m_s / f / (4 * kPi * d) * std::polar(1.0, -k * d);
    KnifeEdge out;
    out.traced = total(r[0]) / fs;
    // Half-plane (n = 2): face 0 is the source side (normal −x), φ from −z towards −x.
    auto angle = [&](double x, double z) { double a = std::atan2(-x, -(z - h)); return a < 0 ? a + 2 * kPi : a; };
    auto exact = [&](double dphi) {
        return umbra_ref::exact_wedge(2.0, k, std::hypot(200, rx_z - h), angle(200, rx_z) + dphi,
                                      std::hypot(1000, h), angle(-1000, 0), 0, soft) *
               (d * std::polar(1.0, k * d));
    };
    out.exact = exact(0);
    if (!std::isfinite(std::abs(out.exact))) out.exact = 0.5 * (exact(-1e-6) + exact(1e-6));
    return out;
}

}  // namespace

TEST_CASE("knife edge: UTD against the exact half-plane solution, P.526 J(v) between soft and hard",
          "[raytrace][utd][knife_edge]") {
    const double lambda = speed_of_light_m_s / 1.575e9;
    double max_err = 0, max_err_sb = 0;
    std::printf("knife edge (1000 m / 200 m, 1.575 GHz): h [m], v, loss soft / hard exact, UTD soft / hard, J(v) [dB]\n");
    for (int hi = -5; hi <= 20; ++hi) {
        const double h = hi;
        const KnifeEdge s = knife_edge(h, true), hd = knife_edge(h, false);
        const double v = h * std::sqrt(2 / lambda * (1.0 / 1000 + 1.0 / 200));
        const double ls = -db(s.exact), lh = -db(hd.exact), J = umbra_ref::p526_j(v);
        const double es = std::abs(db(s.traced) - db(s.exact)), eh = std::abs(db(hd.traced) - db(hd.exact));
        std::printf("  %5.1f %6.3f  %8.4f %8.4f  %8.4f %8.4f  %8.4f\n", h, v, ls, lh, -db(s.traced), -db(hd.traced), J);
        INFO("h = " << h);
        if (hi != 0) {
            CHECK(es < 0.05);
            CHECK(eh < 0.05);
            max_err = std::max({max_err, es, eh});
        } else {
            CHECK(es < 0.1);
            CHECK(eh < 0.1);
            max_err_sb = std::max(es, eh);
        }
        // J(v) approximates the Fresnel-Kirchhoff loss: within 1.5 dB of the exact soft/hard pair, and for v > 1 it
        // lies within the pair widened by 0.6 dB.
        CHECK(std::abs(J - 0.5 * (ls + lh)) < 1.5);
    }
    std::printf("knife edge: max |UTD - exact| = %.4f dB off the shadow boundary, %.4f dB on it\n", max_err, max_err_sb);
}

TEST_CASE("total field is continuous across the shadow boundary of a knife edge", "[raytrace][utd][continuity]") {
    // Receiver heights stepping 2 mm through the incident shadow boundary (z = 1.2·h_edge·... with the edge at
    // h = 1 m the boundary at the receiver is z = 1.2 m): adjacent values differ by a smooth amount only.
    for (bool soft : {true, false}) {
        double prev = 0, max_step = 0;
        for (int i = -20; i <= 20; ++i) {
            const double z = 1.2 + 0.002 * i;
            const double g = db(knife_edge(1.0, soft, z).traced);
            if (i > -20) max_step = std::max(max_step, std::abs(g - prev));
            prev = g;
        }
        std::printf("knife edge %s: largest change between receivers 2 mm apart across the shadow boundary %.5f dB\n",
                    soft ? "soft" : "hard", max_step);
        CHECK(max_step < 0.01);
    }
}

TEST_CASE("multi-bounce in a PEC street canyon: image positions, energy", "[raytrace][multibounce]") {
    // Walls y = −10 (facing +y) and y = +10 (facing −y), x ∈ [−500, 500], z ∈ [−50, 50].
    MeshBuilder m;
    // As written, both quads face away from the street: (b − a) × (c − a) of the first is (1000, 0, 0) × (1000, 0, 100)
    // = (0, −1e5, 0). The flip below turns them inwards.
    m.quad({-500, -10, -50}, {500, -10, -50}, {500, -10, 50}, {-500, -10, 50}, SurfaceKind::wall, 0);
    m.quad({500, 10, -50}, {-500, 10, -50}, {-500, 10, 50}, {500, 10, 50}, SurfaceKind::wall, 0);
    const Vec3 n0 = normalized(cross(m.mesh.vertices[1] - m.mesh.vertices[0], m.mesh.vertices[2] - m.mesh.vertices[0]));
    if (n0.y < 0) {
        // Flip both walls so that they face the street.
        for (auto& t : m.mesh.triangles) std::swap(t[1], t[2]);
    }
    const RayScene scene(m.mesh, {material_by_name("perfect_electric_conductor")}, m.material);
    const double f = 2.4e9, lambda = speed_of_light_m_s / f;
    const Vec3 S{0, -5, 5}, R{50, 3, 5};
    TraceOptions opt;
    opt.max_reflection_order = 3;
    const auto res = trace(scene, point_source(S, f, Source::Polarization::vertical), {R}, opt);
    // Hand-derived images: across y = +10: y → 20 − y; across y = −10: y → −20 − y.
    struct Expect { const char* seq; double image_y; };
    const Expect expect[] = {{"+", 25}, {"-", -15}, {"+-", -45}, {"-+", 35}, {"+-+", 65}, {"-+-", -55}};
    int found = 0;
    for (const Expect& e : expect) {
        const double L = std::hypot(R.x - S.x, R.y - e.image_y);   // same z
        const int order = int(std::strlen(e.seq));
        bool ok = false;
        for (const Path& p : res[0].paths) {
            if (int(p.interactions.size()) != order || std::abs(p.length_m - L) > 1e-9) continue;
            // Sequence of walls from the interaction points.
            bool seq_ok = true;
            for (int j = 0; j < order; ++j) seq_ok &= (p.interactions[j].point.y > 0) == (e.seq[j] == '+');
            if (!seq_ok) continue;
            ok = true;
            // PEC, E ∥ walls (TE, Γ = −1 per bounce): amplitude (−1)^N·λ/(4πL)·e^{−jkL}, all power reflected.
            const Complex ref = std::pow(-1.0, order) * lambda / (4 * kPi * L) * std::polar(1.0, -2 * kPi / lambda * L);
            CHECK(std::abs(p.amplitude - ref) < 1e-9 * std::abs(ref));
            CHECK(std::norm(p.amplitude) + std::norm(p.amplitude_cross) == Approx(std::pow(lambda / (4 * kPi * L), 2)).epsilon(1e-12));
        }
        INFO("sequence " << e.seq);
        CHECK(ok);
        found += ok;
    }
    CHECK(res[0].paths.size() == 7);   // LOS + 2 + 2 + 2
}

TEST_CASE("multi-bounce, plane wave: law of reflection and phase reference at each point", "[raytrace][multibounce]") {
    MeshBuilder m;
    // A 10 m wide canyon, walls 60 m high; satellite at azimuth 30°, elevation 75°; receiver 2 m from the wall
    // y = +5. Rise per crossing C = 10/cos30°·tan75° = 43.1 m; first back-leg rises a = 34.5 m (to y = −5) or
    // b = 8.6 m (to y = +5): R at z = 36.0, RR at 53.2, RRR at 79.1 m (> 60: none); LOS blocked by the near wall.
    m.quad({500, -5, 0}, {-500, -5, 0}, {-500, -5, 60}, {500, -5, 60}, SurfaceKind::wall, 0);
    m.quad({-500, 5, 0}, {500, 5, 0}, {500, 5, 60}, {-500, 5, 60}, SurfaceKind::wall, 0);
    const Vec3 n0 = normalized(cross(m.mesh.vertices[1] - m.mesh.vertices[0], m.mesh.vertices[2] - m.mesh.vertices[0]));
    if (n0.y < 0)
        for (auto& t : m.mesh.triangles) std::swap(t[1], t[2]);
    const RayScene scene(m.mesh, {material_by_name("concrete")}, m.material);
    Source src;
    src.kind = Source::Kind::plane_wave;
    const double az = 30 * kPi / 180, el = 75 * kPi / 180;
    src.direction_to_source = {std::cos(el) * std::sin(az), std::cos(el) * std::cos(az), std::sin(el)};
    src.frequency_hz = 1.57542e9;
    TraceOptions opt;
    opt.max_reflection_order = 3;
    const Vec3 R{0, 3, 1.5};
    const auto res = trace(scene, src, {R}, opt);
    const Vec3 u = normalized(src.direction_to_source);
    int by_order[4] = {0, 0, 0, 0};
    for (const Path& p : res[0].paths) {
        const int N = int(p.interactions.size());
        ++by_order[N];
        if (N == 0) continue;
        std::vector<Vec3> pts;
        for (const auto& i : p.interactions) pts.push_back(i.point);
        pts.push_back(R);
        double L = src.range_m - dot(u, pts[0]);
        Vec3 k_in = -u;
        for (int j = 0; j < N; ++j) {
            const Vec3 k_out = normalized(pts[j + 1] - pts[j]);
            const Vec3 n{0, pts[j].y > 0 ? -1.0 : 1.0, 0};
            CHECK(std::abs(std::abs(pts[j].y) - 5) < 1e-9);
            CHECK(norm(k_out - (k_in - 2 * dot(k_in, n) * n)) < 1e-9);   // mirror law
            L += norm(pts[j + 1] - pts[j]);
            k_in = k_out;
        }
        CHECK(p.length_m == Approx(L).epsilon(1e-14));
    }
    CHECK(by_order[0] == 0);
    CHECK(by_order[1] == 1);
    CHECK(by_order[2] == 1);
    CHECK(by_order[3] == 0);
    for (const Path& p : res[0].paths) {
        const double z_expect = p.interactions.size() == 1 ? 1.5 + 8 / std::cos(az) * std::tan(el)
                                                           : 1.5 + 12 / std::cos(az) * std::tan(el);
        CHECK(p.interactions.front().point.z == Approx(z_expect).epsilon(1e-12));
    }
}

TEST_CASE("wall reflection: Fresnel TE/TM to 1e-6 and circular handedness", "[raytrace][fresnel][polarization]") {
    // Concrete wall in the plane x = 0 facing +x; a plane wave in the horizontal plane at incidence θ from the
    // normal: vertical polarization is TE (E ⟂ plane of incidence), horizontal is TM.
    MeshBuilder m;
    m.quad({0, -3000, -3000}, {0, 3000, -3000}, {0, 3000, 3000}, {0, -3000, 3000}, SurfaceKind::wall, 0);
    const Vec3 nn = normalized(cross(m.mesh.vertices[1] - m.mesh.vertices[0], m.mesh.vertices[2] - m.mesh.vertices[0]));
    REQUIRE(nn.x > 0.99);
    Material half_space = material_by_name("concrete");
    half_space.thickness_m = 0;   // a half-space: Fresnel eqs. 31a/31b (the built-in's default is a 20 cm slab)
    const RayScene scene(m.mesh, {half_space}, m.material);
    const double f = 2.4e9;
    const Complex eta = umbra_ref::eta_p2040(5.24, 0, 0.0462, 0.7822, 2.4);
    double max_err = 0, max_circ = 0;
    for (int deg = 0; deg <= 89; ++deg) {
        const double th = deg * kPi / 180;
        Source src;
        src.kind = Source::Kind::plane_wave;
        src.direction_to_source = {std::cos(th), std::sin(th), 0};
        src.frequency_hz = f;
        const double scale = speed_of_light_m_s / f / (4 * kPi * src.range_m);
        const Vec3 R{1.0, 0, 0};
        auto refl = [&](Source::Polarization tx, Source::Polarization rx) {
            src.polarization = tx;
            src.receiver_polarization = rx;
            const auto r = trace(scene, src, {R}, TraceOptions{});
            for (const Path& p : r[0].paths)
                if (p.type == PathType::reflection) {
                    const double k = 2 * kPi * f / speed_of_light_m_s;
                    const Complex phase = std::polar(1.0, -k * (p.length_m - src.range_m));
                    return std::make_pair(p.amplitude / (scale * phase), p.amplitude_cross / (scale * phase));
                }
            return std::make_pair(Complex(NAN), Complex(NAN));
        };
        const Complex te = umbra_ref::gamma_te(eta, std::cos(th)), tm = umbra_ref::gamma_tm(eta, std::cos(th));
        const auto v = refl(Source::Polarization::vertical, Source::Polarization::vertical);
        const auto h = refl(Source::Polarization::horizontal, Source::Polarization::horizontal);
        INFO("θ = " << deg << "°");
        CHECK(std::abs(v.first - te) < 1e-6);
        CHECK(std::abs(h.first - tm) < 1e-6);
        CHECK(std::abs(v.second) < 1e-9);
        max_err = std::max({max_err, std::abs(v.first - te), std::abs(h.first - tm)});
        // RHCP → RHCP (co) and RHCP → LHCP (cross): (Γ_TM ± Γ_TE)/2 in the (h, v) Jones basis.
        const auto c = refl(Source::Polarization::rhcp, Source::Polarization::rhcp);
        const double co_ref = std::norm(tm + te) / 4, cross_ref = std::norm(tm - te) / 4;
        CHECK(std::abs(std::norm(c.first) - co_ref) < 1e-6);
        CHECK(std::abs(std::norm(c.second) - cross_ref) < 1e-6);
        max_circ = std::max({max_circ, std::abs(std::norm(c.first) - co_ref), std::abs(std::norm(c.second) - cross_ref)});
        if (deg % 15 == 0)
            std::printf("wall reflection θ = %2d°: |Γ_TE| = %.6f |Γ_TM| = %.6f, RHCP→RHCP %.4f, RHCP→LHCP %.4f\n", deg,
                        std::abs(te), std::abs(tm), std::norm(c.first), std::norm(c.second));
    }
    std::printf("wall reflection: max |Γ traced − Γ P.2040 eq. 31| = %.3g, circular fractions %.3g\n", max_err, max_circ);
    // A perfect conductor reflects all power, flipping the handedness at every angle of incidence in this plane.
    const RayScene pec(m.mesh, {material_by_name("perfect_electric_conductor")}, m.material);
    Source src;
    src.kind = Source::Kind::plane_wave;
    src.direction_to_source = {std::cos(0.3), std::sin(0.3), 0};
    src.frequency_hz = f;
    src.polarization = Source::Polarization::rhcp;
    const auto r = trace(pec, src, {{1, 0, 0}}, TraceOptions{});
    const double scale = speed_of_light_m_s / f / (4 * kPi * src.range_m);
    for (const Path& p : r[0].paths)
        if (p.type == PathType::reflection) {
            CHECK(std::norm(p.amplitude) < 1e-20);
            CHECK(std::norm(p.amplitude_cross) == Approx(scale * scale).epsilon(1e-12));
        }
}

TEST_CASE("two-ray over flat ground: field ratio to 1e-4", "[raytrace][two_ray]") {
    for (const char* ground : {"medium_dry_ground", "perfect_electric_conductor"}) {
        MeshBuilder m;
        m.quad({-20000, -20000, 0}, {20000, -20000, 0}, {20000, 20000, 0}, {-20000, 20000, 0}, SurfaceKind::terrain, 0);
        const RayScene scene(m.mesh, {material_by_name(ground)}, m.material);
        const double f = 2.4e9, k = 2 * kPi * f / speed_of_light_m_s, ht = 30, hr = 1.5;
        const Complex eta = std::string(ground) == "perfect_electric_conductor" ? Complex(0) :
                            umbra_ref::eta_p2040(15, -0.1, 0.035, 1.63, 2.4);
        std::vector<Vec3> rx;
        for (int i = 0; i < 20; ++i) rx.push_back({10 * std::pow(1000.0, i / 19.0), 0, hr});
        double max_err = 0;
        for (auto pol : {Source::Polarization::vertical, Source::Polarization::horizontal}) {
            const auto res = trace(scene, point_source({0, 0, ht}, f, pol), rx, TraceOptions{});
            for (std::size_t i = 0; i < rx.size(); ++i) {
                const double d = rx[i].x, d1 = std::hypot(d, ht - hr), d2 = std::hypot(d, ht + hr);
                const double cos_t = (ht + hr) / d2;   // incidence from the normal
                Complex g;
                if (eta == Complex(0)) g = pol == Source::Polarization::vertical ? 1.0 : -1.0;
                else g = pol == Source::Polarization::vertical ? umbra_ref::gamma_tm(eta, cos_t) : umbra_ref::gamma_te(eta, cos_t);
                // E/E_LOS = 1 + Γ·(d1/d2)·e^{−jk(d2 − d1)}; over flat ground v(k) reflects with Γ_TM, h with Γ_TE.
                const Complex ref = 1.0 + g * (d1 / d2) * std::polar(1.0, -k * (d2 - d1));
                const Complex los = speed_of_light_m_s / f / (4 * kPi * d1) * std::polar(1.0, -k * d1);
                const Complex got = total(res[i]) / los;
                max_err = std::max(max_err, std::abs(got - ref));
                INFO(ground << " d = " << d);
                CHECK(std::abs(got - ref) < 1e-4);
            }
        }
        std::printf("two-ray %s: max |E/E_LOS traced − closed form| = %.3g\n", ground, max_err);
    }
}

TEST_CASE("reciprocity: swapping transmitter and receiver keeps the path gain", "[raytrace][reciprocity]") {
    MeshBuilder m;
    m.quad({-300, -300, 0}, {300, -300, 0}, {300, 300, 0}, {-300, 300, 0}, SurfaceKind::terrain, 0);
    m.closed_box({-20, 10, 0}, {20, 30, 15}, 1);
    m.closed_box({-20, -30, 0}, {20, -12, 12}, 1);
    for (const char* walls : {"concrete", "perfect_electric_conductor"}) {
        const RayScene scene(m.mesh, {material_by_name("medium_dry_ground"), material_by_name(walls)}, m.material);
        TraceOptions opt;
        opt.max_reflection_order = 3;
        opt.diffraction = true;   // lossy walls too: Luebbers' factors on the lit / leaving faces are reciprocal
        const Vec3 A{-60, 0, 2}, B{70, 4, 6};
        const auto ab = trace(scene, point_source(A, 2.4e9, Source::Polarization::vertical), {B}, opt);
        const auto ba = trace(scene, point_source(B, 2.4e9, Source::Polarization::vertical), {A}, opt);
        INFO(walls);
        CHECK(ab[0].paths.size() == ba[0].paths.size());
        CHECK(ab[0].path_gain_db == Approx(ba[0].path_gain_db).margin(1e-9));
        std::size_t n_diffracted = 0;
        for (const Path& p : ab[0].paths) n_diffracted += p.type == PathType::diffraction;
        CHECK(n_diffracted > 0);   // the check covers diffraction
        std::printf("reciprocity (%s walls%s): %zu paths (%zu diffracted), %.9f dB vs %.9f dB\n", walls,
                    opt.diffraction ? ", with diffraction" : "", ab[0].paths.size(), n_diffracted, ab[0].path_gain_db,
                    ba[0].path_gain_db);
    }
}

TEST_CASE("lossy wedge: its mirror image diffracts alike, and swapping the ends keeps the gain",
          "[raytrace][utd][reciprocity][luebbers]") {
    // The 90° block corner of wedge_90 in concrete, and its mirror image in y = 0 (the edge frame of the mesh then
    // has the other handedness: face 0 and face n swap). Source at 100 m, φ' = 60°; receiver at 10 m, φ = 265° (and
    // others): the same physical problem, so the same path gain; and swapping source and receiver keeps it.
    const double f = 1.575e9;
    auto at = [](double r, double phi_deg, double mirror) {
        const double a = phi_deg * kPi / 180;
        return Vec3{-r * std::cos(a), mirror * r * std::sin(a), 0};
    };
    double worst_mirror = 0, worst_swap = 0;
    for (auto pol : {Source::Polarization::vertical, Source::Polarization::horizontal}) {
        for (double phi : {265.0, 200.0, 150.0, 30.0}) {
            double gain[2][2];   // [mirror][swapped]
            for (int mi = 0; mi < 2; ++mi) {
                const double mirror = mi ? -1.0 : 1.0;
                MeshBuilder m;
                if (mi) m.closed_box({-500, 0, -500}, {0, 500, 500}, 0);
                else m.closed_box({-500, -500, -500}, {0, 0, 500}, 0);
                const RayScene scene(m.mesh, {material_by_name("concrete")}, m.material);
                TraceOptions opt;
                opt.diffraction = true;
                opt.max_diffraction_distance_m = 200;
                const Vec3 a = at(100, 60, mirror), b = at(10, phi, mirror);
                const auto ab = trace(scene, point_source(a, f, pol), {b}, opt);
                const auto ba = trace(scene, point_source(b, f, pol), {a}, opt);
                std::size_t nd = 0;
                for (const Path& p : ab[0].paths) nd += p.type == PathType::diffraction;
                REQUIRE(nd == 1);
                gain[mi][0] = ab[0].path_gain_db;
                gain[mi][1] = ba[0].path_gain_db;
            }
            INFO((pol == Source::Polarization::vertical ? "soft" : "hard") << ", φ = " << phi << "°: " << gain[0][0]
                 << " / mirror " << gain[1][0] << " dB; swapped " << gain[0][1] << " / " << gain[1][1] << " dB");
            CHECK(std::abs(gain[0][0] - gain[1][0]) <= 1e-6);
            CHECK(std::abs(gain[0][0] - gain[0][1]) <= 1e-6);
            CHECK(std::abs(gain[1][0] - gain[1][1]) <= 1e-6);
            worst_mirror = std::max(worst_mirror, std::abs(gain[0][0] - gain[1][0]));
            worst_swap = std::max({worst_swap, std::abs(gain[0][0] - gain[0][1]), std::abs(gain[1][0] - gain[1][1])});
            if (phi == 265.0)
                std::printf("concrete wedge, %s, phi = 265 deg: %.9f dB, mirror image %.9f dB, ends swapped %.9f dB\n",
                            pol == Source::Polarization::vertical ? "soft" : "hard", gain[0][0], gain[1][0], gain[0][1]);
        }
    }
    std::printf("concrete wedge: largest difference mirror %.3g dB, swapped ends %.3g dB\n", worst_mirror, worst_swap);
}

TEST_CASE("coverage-only mode (keep_paths = false) gives the same gains", "[raytrace][coverage]") {
    MeshBuilder m;
    m.quad({-300, -300, 0}, {300, -300, 0}, {300, 300, 0}, {-300, 300, 0}, SurfaceKind::terrain, 0);
    m.closed_box({-20, 10, 0}, {20, 30, 15}, 1);
    const RayScene scene(m.mesh, {material_by_name("medium_dry_ground"), material_by_name("concrete")}, m.material);
    std::vector<Vec3> rx;
    for (int i = 0; i < 40; ++i) rx.push_back({-100.0 + 5 * i, 40.0 - 2 * i, 1.5});
    for (bool plane : {true, false}) {
        Source src = point_source({0, -50, 10}, 2.4e9, Source::Polarization::rhcp);
        if (plane) src.kind = Source::Kind::plane_wave, src.direction_to_source = normalized(Vec3{0.2, 0.5, 0.6});
        src.receiver_polarization = Source::Polarization::slant;
        for (bool refl : {false, true}) {
            TraceOptions a;
            a.reflections = refl;
            a.diffraction = refl;
            TraceOptions b = a;
            b.keep_paths = false;
            const auto ra = trace(scene, src, rx, a), rb = trace(scene, src, rx, b);
            for (std::size_t i = 0; i < rx.size(); ++i) {
                CHECK(rb[i].paths.empty());
                CHECK(ra[i].n_paths == rb[i].n_paths);
                CHECK(ra[i].los == rb[i].los);
                CHECK(ra[i].path_gain_db == Approx(rb[i].path_gain_db).margin(1e-9));
                CHECK(ra[i].cross_path_gain_db == Approx(rb[i].cross_path_gain_db).margin(1e-9));
            }
            // The flat-array API: the same values as trace(), bitwise, whatever the thread count; storage reused.
            Coverage cov;
            for (int threads : {1, 2}) {
                TraceOptions c = b;
                c.threads = threads;
                trace_coverage(scene, src, rx, c, cov);
                REQUIRE(cov.los.size() == rx.size());
                REQUIRE(cov.path_gain_db.size() == rx.size());
                REQUIRE(cov.cross_path_gain_db.size() == rx.size());
                for (std::size_t i = 0; i < rx.size(); ++i) {
                    CHECK(bool(cov.los[i]) == rb[i].los);
                    CHECK(cov.path_gain_db[i] == rb[i].path_gain_db);
                    CHECK(cov.cross_path_gain_db[i] == rb[i].cross_path_gain_db);
                }
            }
        }
    }
}

TEST_CASE("LOS-only coverage: flags and Friis gains, blocked receivers at -300 dB", "[raytrace][coverage]") {
    MeshBuilder m;
    m.closed_box({-10, -10, 0}, {10, 10, 20}, 0);
    const RayScene scene(m.mesh, {material_by_name("concrete")}, m.material);
    // 37 receivers (not a multiple of 16: a partial packet), on a line through the box's shadow.
    std::vector<Vec3> rx;
    for (int i = 0; i < 37; ++i) rx.push_back({-40.3 + 2.5 * i, -20.0, 1.5});
    TraceOptions o;
    o.reflections = false;
    o.keep_paths = false;
    Coverage cov;
    Source plane;
    plane.direction_to_source = normalized(Vec3{0, 1, 1});   // from the north at 45°: the box shades y = −30 … −10
    trace_coverage(scene, plane, rx, o, cov);
    const double fs = free_space_path_gain_db(plane.range_m, plane.frequency_hz);
    std::size_t blocked = 0;
    for (std::size_t i = 0; i < rx.size(); ++i) {
        const bool shade = std::abs(rx[i].x) < 10;   // the ray enters the box's south face at z = 11.5 m < 20 m
        CHECK(bool(cov.los[i]) == !shade);
        if (shade) CHECK(cov.path_gain_db[i] == -300.0);
        else CHECK(cov.path_gain_db[i] == Approx(fs).margin(1e-9));
        CHECK(cov.cross_path_gain_db[i] == -300.0);   // vertical to vertical: no cross-polar LOS
        blocked += shade;
    }
    CHECK(blocked == 8);
    // A point source north of the box, 5 m high: blocked where the ray crosses the box (it leaves the north face
    // at x/2: |x| < 20 m), Friis elsewhere.
    const Source pt = point_source({0, 40, 5}, 2.4e9, Source::Polarization::vertical);
    trace_coverage(scene, pt, rx, o, cov);
    const auto ref = trace(scene, pt, rx, o);
    for (std::size_t i = 0; i < rx.size(); ++i) {
        CHECK(bool(cov.los[i]) == ref[i].los);
        CHECK(cov.path_gain_db[i] == ref[i].path_gain_db);
        if (cov.los[i]) CHECK(cov.path_gain_db[i] == Approx(free_space_path_gain_db(norm(rx[i] - pt.position), 2.4e9)).margin(1e-9));
        else CHECK(cov.path_gain_db[i] == -300.0);
        CHECK(bool(cov.los[i]) == (std::abs(rx[i].x) >= 20));
    }
}

namespace {

/// The unit vector from a to b.
Vec3 unit(const Vec3& a, const Vec3& b) { return normalized(b - a); }

}  // namespace

TEST_CASE("R-D and D-R: the large-scene candidate index finds the exhaustive search's paths", "[raytrace][utd][rd_dr]") {
    // Ground + two concrete blocks; receivers at several heights around them. The same scene traced with every
    // (edge, face) pair tried for every receiver and with the candidate index (forced) must give the same D, R-D and
    // D-R paths, in the same order, with the same field (1e-9 relative); and each R-D / D-R path obeys the laws that
    // define it, checked here by hand: the reflection point on its face with the law of reflection, the diffraction
    // point on its edge on the Keller cone (angle to the edge kept).
    MeshBuilder m;
    m.quad({-200, -200, 0}, {200, -200, 0}, {200, 200, 0}, {-200, 200, 0}, SurfaceKind::terrain, 0);
    m.closed_box({-20, 10, 0}, {15, 30, 16}, 1);
    m.closed_box({-5, -40, 0}, {25, -22, 11}, 1);
    const RayScene scene(m.mesh, {material_by_name("medium_dry_ground"), material_by_name("concrete")}, m.material);
    const std::vector<Edge> edges = extract_edges(m.mesh, 20);
    std::vector<Vec3> rx;
    for (int j = 0; j < 24; ++j)
        for (int i = 0; i < 24; ++i) {
            const Vec3 p{-70.0 + 6.1 * i, -75.0 + 6.3 * j, 1.5 + 0.37 * ((i * 7 + j * 3) % 13)};
            const bool in_a = p.x > -20 && p.x < 15 && p.y > 10 && p.y < 30, in_b = p.x > -5 && p.x < 25 && p.y > -40 && p.y < -22;
            if (!in_a && !in_b) rx.push_back(p);
        }
    std::vector<Source> sources;
    for (const Vec3 dir : {Vec3{0.3, -0.5, 0.6}, Vec3{-0.7, 0.2, 0.35}, Vec3{0.1, 0.9, 0.8}}) {
        Source s;
        s.kind = Source::Kind::plane_wave;
        s.direction_to_source = normalized(dir);
        s.frequency_hz = 1575.42e6;
        s.polarization = Source::Polarization::rhcp;
        sources.push_back(s);
    }
    sources.push_back(point_source({-60, -10, 25}, 2.4e9, Source::Polarization::vertical));
    sources.push_back(point_source({45, 55, 6}, 2.4e9, Source::Polarization::lhcp));
    std::size_t n_rd = 0, n_dr = 0, n_d = 0;
    for (const Source& src : sources) {
        const std::size_t rd_before = n_rd, dr_before = n_dr;
        TraceOptions all;
        all.diffraction = true;
        all.max_diffraction_distance_m = 60;
        all.max_reflection_distance_m = 80;
        all.candidate_search = TraceOptions::CandidateSearch::exhaustive;
        TraceOptions indexed = all;
        indexed.candidate_search = TraceOptions::CandidateSearch::indexed;
        indexed.threads = 2;
        const auto ra = trace(scene, src, rx, all), rb = trace(scene, src, rx, indexed);
        for (std::size_t i = 0; i < rx.size(); ++i) {
            std::vector<const Path*> da, dbb;
            for (const Path& p : ra[i].paths)
                if (p.type == PathType::diffraction) da.push_back(&p);
            for (const Path& p : rb[i].paths)
                if (p.type == PathType::diffraction) dbb.push_back(&p);
            INFO("receiver " << i << " at " << rx[i].x << ", " << rx[i].y << ", " << rx[i].z);
            REQUIRE(da.size() == dbb.size());
            for (std::size_t k = 0; k < da.size(); ++k) {
                const Path &a = *da[k], &b = *dbb[k];
                REQUIRE(path_type_name(a) == path_type_name(b));
                REQUIRE(a.interactions.size() == b.interactions.size());
                for (std::size_t q = 0; q < a.interactions.size(); ++q) {
                    CHECK(a.interactions[q].edge == b.interactions[q].edge);
                    CHECK(a.interactions[q].triangle == b.interactions[q].triangle);
                }
                const double scale = std::abs(a.amplitude) + std::abs(a.amplitude_cross);
                CHECK(std::abs(a.amplitude - b.amplitude) <= 1e-9 * scale);
                CHECK(std::abs(a.amplitude_cross - b.amplitude_cross) <= 1e-9 * scale);
                // The hand-derived geometry.
                const std::string t = path_type_name(a);
                n_d += t == "D", n_rd += t == "RD", n_dr += t == "DR";
                if (t != "RD" && t != "DR") continue;
                const bool rd = t == "RD";
                const Interaction& refl = a.interactions[rd ? 0 : 1];
                const Interaction& dif = a.interactions[rd ? 1 : 0];
                const Edge& e = edges[dif.edge];
                const Vec3 P = refl.point, Q = dif.point;
                // Q on the edge segment.
                const double s = dot(Q - e.a, e.e);
                CHECK(s >= -1e-9);
                CHECK(s <= e.length + 1e-9);
                CHECK(norm(Q - (e.a + s * e.e)) < 1e-9);
                // P on its triangle's plane; law of reflection there.
                const auto& tr = m.mesh.triangles[refl.triangle];
                const Vec3 n = normalized(cross(m.mesh.vertices[tr[1]] - m.mesh.vertices[tr[0]],
                                                m.mesh.vertices[tr[2]] - m.mesh.vertices[tr[0]]));
                CHECK(std::abs(dot(n, P - m.mesh.vertices[tr[0]])) < 1e-9);
                const bool plane = src.kind == Source::Kind::plane_wave;
                const Vec3 k_src = plane ? -normalized(src.direction_to_source) : Vec3{};
                const Vec3 k_in = rd ? (plane ? k_src : unit(src.position, P)) : unit(Q, P);
                const Vec3 k_out = rd ? unit(P, Q) : unit(P, rx[i]);
                CHECK(norm(k_out - (k_in - 2 * dot(k_in, n) * n)) < 1e-9);
                // Keller cone at Q: the incident and diffracted rays make the same angle with the edge.
                const Vec3 s_in = rd ? unit(P, Q) : (plane ? k_src : unit(src.position, Q));
                const Vec3 s_out = rd ? unit(Q, rx[i]) : unit(Q, P);
                CHECK(std::abs(dot(s_in, e.e) - dot(s_out, e.e)) < 1e-9);
                // Path length: the legs.
                const double legs = rd ? norm(Q - P) + norm(rx[i] - Q) : norm(P - Q) + norm(rx[i] - P);
                const double first = rd ? (plane ? src.range_m - dot(normalized(src.direction_to_source), P) : norm(P - src.position))
                                        : (plane ? src.range_m - dot(normalized(src.direction_to_source), Q) : norm(Q - src.position));
                CHECK(a.length_m == Approx(first + legs).epsilon(1e-12));
            }
        }
        // Every source, plane wave and point, exercises both kinds.
        CHECK(n_rd > rd_before);
        CHECK(n_dr > dr_before);
        // Determinism of the index whatever the thread count.
        indexed.threads = 1;
        const auto r1 = trace(scene, src, rx, indexed);
        for (std::size_t i = 0; i < rx.size(); ++i) CHECK(r1[i].path_gain_db == rb[i].path_gain_db);
    }
    std::printf("R-D / D-R index vs exhaustive: %zu receivers x %zu sources, D %zu, RD %zu, DR %zu paths (identical)\n",
                rx.size(), sources.size(), n_d, n_rd, n_dr);
    CHECK(n_rd > 50);
    CHECK(n_dr > 50);
}
