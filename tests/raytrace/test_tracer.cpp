// Tracer: LOS, exact first-order reflections vs the image method and two-ray closed forms, polarization,
// determinism. Every reference value is computed here, independently of the tracer.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <thread>
#include <vector>

#include "raytrace/fixtures.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/mesh.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/scene.hpp"
#include "umbra/raytrace/tracer.hpp"

using namespace umbra;
using namespace umbra::raytrace;
using umbra::SurfaceKind;
using umbra::TriangleMesh;
using Complex = std::complex<double>;
using umbra::raytrace::fixtures::MeshBuilder;

namespace {

constexpr double kF = 1.57542e9;  // GPS L1

/// The walls are half-spaces (thickness 0, Fresnel eqs. 31a/31b), whatever the built-in's default thickness.
RayScene make_scene(const MeshBuilder& b, const char* ground = "medium_dry_ground", const char* walls = "concrete") {
    Material w = material_by_name(walls);
    w.thickness_m = 0;
    return RayScene(b.mesh, {material_by_name(ground), w}, b.material);
}

Source plane_wave(double az_deg, double el_deg, Source::Polarization pol = Source::Polarization::vertical) {
    Source s;
    s.kind = Source::Kind::plane_wave;
    const double az = az_deg * pi / 180, el = el_deg * pi / 180;
    s.direction_to_source = {std::cos(el) * std::sin(az), std::cos(el) * std::cos(az), std::sin(el)};
    s.range_m = 20'200'000.0;
    s.frequency_hz = kF;
    s.polarization = pol;
    return s;
}

Source point_source(Vec3 p, Source::Polarization pol = Source::Polarization::vertical) {
    return fixtures::point_source(p, kF, pol);
}

/// Reference Fresnel coefficients, written out here from ITU-R P.2040-3 eqs. 31a/31b (θ from the normal).
Complex ref_gamma_te(Complex eta, double cos_t) {
    const Complex r = std::sqrt(eta - (1 - cos_t * cos_t));
    return (cos_t - r) / (cos_t + r);
}
Complex ref_gamma_tm(Complex eta, double cos_t) {
    const Complex r = std::sqrt(eta - (1 - cos_t * cos_t));
    return (eta * cos_t - r) / (eta * cos_t + r);
}
/// Hand-computed P.2040-3 eq. 9b value η = εr' − j·17.98σ/f for medium dry ground and concrete at 1.57542 GHz.
const Complex kEtaGround{14.33347930097723, -0.8379487069108071};
const Complex kEtaConcrete{5.24, -0.7523825890220421};

double lambda() { return speed_of_light_m_s / kF; }
double k0() { return 2 * pi / lambda(); }

const Path* find_path(const ReceiverResult& r, PathType type, std::uint32_t tri_min = 0, std::uint32_t tri_max = ~0u) {
    for (const Path& p : r.paths)
        if (p.type == type && (type == PathType::los || (p.triangle >= tri_min && p.triangle <= tri_max))) return &p;
    return nullptr;
}

}  // namespace

TEST_CASE("free-space path gain is Friis", "[raytrace][tracer]") {
    // λ = 0.190294 m at 1.57542 GHz; d = 1000 m: 20·log10(λ/(4π·1000)).
    CHECK(free_space_path_gain_db(1000, kF) == Approx(20 * std::log10(0.19029367279836487 / (4 * pi * 1000))));
    CHECK(free_space_path_gain_db(1000, kF) == Approx(-96.3949).margin(1e-3));
}

TEST_CASE("LOS behind, beside and above a wall: plane wave", "[raytrace][tracer][los]") {
    MeshBuilder b;
    b.wall_facing_plus_x(0, -10, 10, 0, 10);
    const RayScene scene = make_scene(b);
    // Satellite towards +x at 30° elevation: a ray from (−5, y, z) reaches x = 0 at height z + 5·tan 30° = z + 2.887.
    const Source src = plane_wave(90, 30);
    const std::vector<Vec3> rx = {{-5, 0, 1.5}, {-5, 20, 1.5}, {-5, 0, 12}, {-5, 0, 7.0}, {-5, 0, 7.2}, {5, 0, 1.5}};
    TraceOptions opt;
    opt.reflections = false;
    const auto r = trace(scene, src, rx, opt);
    CHECK_FALSE(r[0].los);  // 1.5 + 2.887 = 4.4 < 10
    CHECK(r[1].los);        // beside the wall
    CHECK(r[2].los);        // above it
    CHECK_FALSE(r[3].los);  // 9.887 < 10
    CHECK(r[4].los);        // 10.087 > 10
    CHECK(r[5].los);        // in front
    // A lone LOS path of a plane wave gives exactly −FSPL(range).
    CHECK(r[1].path_gain_db == Approx(free_space_path_gain_db(src.range_m, kF)).margin(1e-9));
    CHECK(r[1].power_dbm == Approx(src.eirp_dbm + r[1].path_gain_db));
    CHECK(r[0].paths.empty());
    CHECK(r[0].path_gain_db == -300);
}

TEST_CASE("LOS behind, beside and above a wall: point source", "[raytrace][tracer][los]") {
    MeshBuilder b;
    b.wall_facing_plus_x(0, -10, 10, 0, 10);
    const RayScene scene = make_scene(b);
    Source src = point_source({20, 0, 5});
    src.eirp_dbm = 30;
    // Segments from (−10, y, z) cross x = 0 a third of the way to the source: height (2z + 5)/3, at 2y/3.
    const std::vector<Vec3> rx = {{-10, 0, 5}, {-10, 20, 5}, {-10, 0, 25}, {-10, 0, 12}, {-10, 0, 13}};
    TraceOptions opt;
    opt.reflections = false;
    const auto r = trace(scene, src, rx, opt);
    CHECK_FALSE(r[0].los);
    CHECK(r[1].los);        // crosses at y = 13.3
    CHECK(r[2].los);        // crosses at z = 18.3
    CHECK_FALSE(r[3].los);  // 9.67 < 10
    CHECK(r[4].los);        // 10.33 > 10
    const double d = std::sqrt(30.0 * 30 + 20 * 20);
    CHECK(r[1].path_gain_db == Approx(free_space_path_gain_db(d, kF)).margin(1e-9));
    CHECK(r[1].power_dbm == Approx(30 + free_space_path_gain_db(d, kF)).margin(1e-9));
    REQUIRE(r[1].paths.size() == 1);
    CHECK(r[1].paths[0].length_m == Approx(d));
}

TEST_CASE("point source and one wall: image method by hand", "[raytrace][tracer][reflection]") {
    MeshBuilder b;
    b.wall_facing_plus_x(0, -50, 50, 0, 20);
    const RayScene scene = make_scene(b);
    // Source (10, 0, 5), receiver (20, 8, 5): image (−10, 0, 5); the segment image→rx crosses x = 0 at 1/3:
    // specular point (0, 8/3, 5), unfolded length L = |rx − image| = √964. The plane of incidence is horizontal,
    // so a vertical antenna is TE (E ⟂ plane of incidence), a horizontal one TM.
    const Vec3 s{10, 0, 5}, rx{20, 8, 5};
    const double L = std::sqrt(964.0);
    const double d = std::sqrt(164.0);
    const double cos_i = 10.0 / std::sqrt(100.0 + 64.0 / 9.0);
    for (auto pol : {Source::Polarization::vertical, Source::Polarization::horizontal}) {
        const auto r = trace(scene, point_source(s, pol), {rx}, TraceOptions{});
        REQUIRE(r[0].los);
        REQUIRE(r[0].paths.size() == 2);
        const Path* refl = find_path(r[0], PathType::reflection);
        REQUIRE(refl != nullptr);
        CHECK(refl->interaction.x == Approx(0).margin(1e-9));
        CHECK(refl->interaction.y == Approx(8.0 / 3.0).epsilon(1e-12));
        CHECK(refl->interaction.z == Approx(5.0).epsilon(1e-12));
        CHECK(refl->length_m == Approx(L).epsilon(1e-12));
        CHECK(refl->excess_delay_s == Approx((L - d) / speed_of_light_m_s).epsilon(1e-9));
        const Complex gamma = pol == Source::Polarization::vertical ? ref_gamma_te(kEtaConcrete, cos_i)
                                                                    : ref_gamma_tm(kEtaConcrete, cos_i);
        const Complex expected = gamma * lambda() / (4 * pi * L) * std::exp(Complex(0, -k0() * L));
        CHECK(refl->amplitude.real() == Approx(expected.real()).epsilon(1e-9));
        CHECK(refl->amplitude.imag() == Approx(expected.imag()).epsilon(1e-9));
        const Complex los = lambda() / (4 * pi * d) * std::exp(Complex(0, -k0() * d));
        CHECK(r[0].path_gain_db == Approx(10 * std::log10(std::norm(los + expected))).epsilon(1e-9));
    }
    // Behind the wall: no reflection (the wall reflects on its front side only), no LOS.
    const auto behind = trace(scene, point_source(s), {{-20, 8, 5}}, TraceOptions{});
    CHECK(behind[0].paths.empty());
    // A specular point on the quad's diagonal (shared edge) is counted once: source (10,0,10), rx (20,0,10) →
    // specular point (0, 0, 10), which lies on the edge (0,−50,0)–(0,50,20).
    const auto edge = trace(scene, point_source({10, 0, 10}), {{20, 0, 10}}, TraceOptions{});
    int reflections = 0;
    for (const Path& p : edge[0].paths) reflections += p.type == PathType::reflection;
    CHECK(reflections == 1);
    // Beyond the maximum reflection distance the wall is not considered (horizontal distance rx→spec ≈ 20.2 m).
    TraceOptions near;
    near.max_reflection_distance_m = 15;
    const auto far = trace(scene, point_source(s), {rx}, near);
    CHECK(far[0].paths.size() == 1);
}

TEST_CASE("plane wave over flat ground: two-ray closed form, TM for vertical, TE for horizontal",
          "[raytrace][tracer][reflection][polarization]") {
    MeshBuilder b;
    b.ground(2000);
    const RayScene scene = make_scene(b);
    const double el = 30 * pi / 180, h = 1.5;
    const Vec3 rx{3, -7, h};
    // Two-ray model (e.g. Rappaport eq. 4.50 with the P.2040-3 eq. 31 coefficients): the reflected ray travels
    // 2h·sin(el) farther; |E| = |1 + Γ(θ)·e^{−j·2k·h·sin el}|·λ/(4πR), θ = 90° − el from the normal.
    const Complex g_tm = ref_gamma_tm(kEtaGround, std::sin(el));
    const Complex g_te = ref_gamma_te(kEtaGround, std::sin(el));
    const Complex phase = std::exp(Complex(0, -2 * k0() * h * std::sin(el)));
    const double R = 20'200'000.0;
    const double tm_db = 20 * std::log10(std::abs(1.0 + g_tm * phase) * lambda() / (4 * pi * R));
    const double te_db = 20 * std::log10(std::abs(1.0 + g_te * phase) * lambda() / (4 * pi * R));
    REQUIRE(std::abs(tm_db - te_db) > 1.0);  // the test can tell them apart

    const Source v = plane_wave(40, 30, Source::Polarization::vertical);
    const Source hz = plane_wave(40, 30, Source::Polarization::horizontal);
    const auto rv = trace(scene, v, {rx}, TraceOptions{});
    const auto rh = trace(scene, hz, {rx}, TraceOptions{});
    REQUIRE(rv[0].paths.size() == 2);
    REQUIRE(rh[0].paths.size() == 2);
    CHECK(rv[0].path_gain_db == Approx(tm_db).margin(1e-6));
    CHECK(rh[0].path_gain_db == Approx(te_db).margin(1e-6));

    // Specular point: back along (u_x, u_y, −u_z) from the receiver, h / sin(el) = 3 m.
    const Vec3 u = v.direction_to_source;
    const Path* refl = find_path(rv[0], PathType::reflection);
    REQUIRE(refl != nullptr);
    CHECK(refl->interaction.x == Approx(rx.x + 3 * u.x).epsilon(1e-9));
    CHECK(refl->interaction.y == Approx(rx.y + 3 * u.y).epsilon(1e-9));
    CHECK(refl->interaction.z == Approx(0).margin(1e-9));
    CHECK(refl->excess_delay_s == Approx(2 * h * std::sin(el) / speed_of_light_m_s).epsilon(1e-6));
    const Complex expected = g_tm * lambda() / (4 * pi * R) * phase *
                             std::exp(Complex(0, k0() * dot(u, rx)));  // phase referenced to the origin
    CHECK(refl->amplitude.real() == Approx(expected.real()).epsilon(1e-6));
    CHECK(refl->amplitude.imag() == Approx(expected.imag()).epsilon(1e-6));
}

TEST_CASE("point source over flat ground: image method, TM for vertical, TE for horizontal",
          "[raytrace][tracer][reflection][polarization]") {
    MeshBuilder b;
    b.ground(1000);
    const RayScene scene = make_scene(b);
    // Source (0, 0, 30), receiver (100, 0, 2): image (0, 0, −30); the image→rx segment crosses z = 0 at 30/32:
    // specular point (93.75, 0, 0); L = √(100² + 32²), cos θ_i = 32/L; direct d = √(100² + 28²).
    const Vec3 s{0, 0, 30}, rx{100, 0, 2};
    const double L = std::sqrt(100.0 * 100 + 32 * 32), d = std::sqrt(100.0 * 100 + 28 * 28);
    for (auto pol : {Source::Polarization::vertical, Source::Polarization::horizontal}) {
        const auto r = trace(scene, point_source(s, pol), {rx}, TraceOptions{});
        REQUIRE(r[0].paths.size() == 2);
        const Path* refl = find_path(r[0], PathType::reflection);
        REQUIRE(refl != nullptr);
        CHECK(refl->interaction.x == Approx(93.75).epsilon(1e-12));
        CHECK(refl->interaction.y == Approx(0).margin(1e-9));
        CHECK(refl->interaction.z == Approx(0).margin(1e-9));
        CHECK(refl->length_m == Approx(L).epsilon(1e-12));
        const Complex g = pol == Source::Polarization::vertical ? ref_gamma_tm(kEtaGround, 32 / L)
                                                                : ref_gamma_te(kEtaGround, 32 / L);
        const Complex expected = g * lambda() / (4 * pi * L) * std::exp(Complex(0, -k0() * L));
        CHECK(refl->amplitude.real() == Approx(expected.real()).epsilon(1e-9));
        CHECK(refl->amplitude.imag() == Approx(expected.imag()).epsilon(1e-9));
        const Complex los = lambda() / (4 * pi * d) * std::exp(Complex(0, -k0() * d));
        CHECK(r[0].path_gain_db == Approx(10 * std::log10(std::norm(los + expected))).epsilon(1e-9));
    }
}

TEST_CASE("plane wave over tilted ground: the fixed-point search finds the exact specular point",
          "[raytrace][tracer][reflection]") {
    // A plane tilted 10° about the x axis: z = y·tan 10°, normal (0, −sin 10°, cos 10°).
    MeshBuilder b;
    const double t = std::tan(10 * pi / 180), L = 500;
    b.quad({-L, -L, -L * t}, {L, -L, -L * t}, {L, L, L * t}, {-L, L, L * t}, SurfaceKind::terrain, 0);
    const RayScene scene = make_scene(b);
    for (double az : {200.0, 180.0}) {
        const Source src = plane_wave(az, 35);
        const Vec3 rx{4, 6, 6 * t + 2.0};
        const auto r = trace(scene, src, {rx}, TraceOptions{});
        const Path* refl = find_path(r[0], PathType::reflection);
        REQUIRE(refl != nullptr);
        const double s10 = std::sin(10 * pi / 180), c10 = std::cos(10 * pi / 180);
        const Vec3 n{0, -s10, c10};
        const Vec3 ki = -1.0 * src.direction_to_source;
        const Vec3 kr = ki - 2 * dot(ki, n) * n;
        const double dist = dot(n, rx) / dot(n, kr);  // the plane passes through the origin
        const Vec3 spec = rx - dist * kr;
        CHECK(refl->interaction.x == Approx(spec.x).margin(1e-9));
        CHECK(refl->interaction.y == Approx(spec.y).epsilon(1e-9));
        CHECK(refl->interaction.z == Approx(spec.z).epsilon(1e-9));
        if (az == 180.0) {
            // Source due south: the plane of incidence (y-z) contains z, so "vertical" is exactly TM.
            const Complex g = ref_gamma_tm(kEtaGround, -dot(ki, n));
            const double L = src.range_m - dot(src.direction_to_source, spec) + norm(rx - spec);
            const Complex expected =
                g * lambda() / (4 * pi * src.range_m) * std::exp(Complex(0, -k0() * (L - src.range_m)));
            CHECK(refl->amplitude.real() == Approx(expected.real()).epsilon(1e-6));
            CHECK(refl->amplitude.imag() == Approx(expected.imag()).epsilon(1e-6));
        }
    }
}

TEST_CASE("plane wave: ground and wall reflections, blocked legs", "[raytrace][tracer][reflection]") {
    MeshBuilder b;
    b.ground(1000);
    b.wall_facing_plus_x(0, -40, 40, 0, 20);
    const RayScene scene = make_scene(b);
    const Source src = plane_wave(70, 30);  // from east-north-east, in front of the wall
    const Vec3 u = src.direction_to_source;
    const Vec3 rx{10, 0, 1.5};
    const auto r = trace(scene, src, {rx}, TraceOptions{});
    REQUIRE(r[0].los);
    CHECK(r[0].paths.size() == 3);
    const Path* wall = find_path(r[0], PathType::reflection, 2, 3);
    REQUIRE(wall != nullptr);
    // Back along −k_r = (−u_x, u_y, u_z) from the receiver to x = 0.
    const double t = 10 / u.x;
    const Vec3 spec{0, rx.y + t * u.y, rx.z + t * u.z};
    CHECK(wall->interaction.x == Approx(0).margin(1e-9));
    CHECK(wall->interaction.y == Approx(spec.y).epsilon(1e-9));
    CHECK(wall->interaction.z == Approx(spec.z).epsilon(1e-9));
    CHECK(wall->length_m == Approx(src.range_m - dot(u, spec) + norm(rx - spec)).epsilon(1e-12));
    CHECK(std::abs(wall->amplitude) <= lambda() / (4 * pi * src.range_m));
    const Path* ground = find_path(r[0], PathType::reflection, 0, 1);
    REQUIRE(ground != nullptr);
    CHECK(ground->interaction.z == Approx(0).margin(1e-9));

    // A receiver higher than any ray reflected by the wall top reaching it: no wall path
    // (specular height would be 30 + t·u_z > 20).
    const auto high = trace(scene, src, {{10, 0, 30}}, TraceOptions{});
    CHECK(find_path(high[0], PathType::reflection, 2, 3) == nullptr);

    // A box between the wall and the receiver blocks the receiver leg of the wall reflection.
    MeshBuilder b2 = b;
    b2.box(3, 1, 5, 4, 10);
    const RayScene scene2 = make_scene(b2);
    const auto blocked = trace(scene2, src, {rx}, TraceOptions{});
    CHECK(find_path(blocked[0], PathType::reflection, 2, 3) == nullptr);
    CHECK(find_path(blocked[0], PathType::los) != nullptr);
}

TEST_CASE("plane wave: an obstacle on the source leg removes the ground reflection", "[raytrace][tracer][reflection]") {
    // Satellite due east at 30°; receiver (0, 0, 1.5); ground specular point (1.5/tan 30°, 0, 0) = (2.598, 0, 0).
    // A 3 m wall at x = 6: the LOS ray passes it at z = 1.5 + 6·tan 30° = 4.96 (free), the source leg from the
    // specular point at z = (6 − 2.598)·tan 30° = 1.96 (blocked).
    MeshBuilder b;
    b.ground(500);
    const Source src = plane_wave(90, 30);
    const Vec3 rx{0, 0, 1.5};
    {
        const RayScene scene = make_scene(b);
        const auto r = trace(scene, src, {rx}, TraceOptions{});
        CHECK(r[0].paths.size() == 2);
    }
    b.wall_facing_plus_x(6, -20, 20, 0, 3);
    const RayScene scene = make_scene(b);
    const auto r = trace(scene, src, {rx}, TraceOptions{});
    CHECK(r[0].los);
    CHECK(find_path(r[0], PathType::reflection, 0, 1) == nullptr);
    CHECK(r[0].path_gain_db == Approx(free_space_path_gain_db(src.range_m, kF)).margin(1e-9));
}

TEST_CASE("progress is reported from the calling thread", "[raytrace][tracer]") {
    MeshBuilder b;
    b.ground(500);
    const RayScene scene = make_scene(b);
    std::vector<Vec3> rx(20000, Vec3{1, 2, 1.5});
    const auto caller = std::this_thread::get_id();
    bool same_thread = true;
    std::size_t last_done = 0, last_total = 0;
    TraceOptions opt;
    opt.threads = 2;
    trace(scene, plane_wave(10, 40), rx, opt, [&](std::size_t done, std::size_t total) {
        same_thread = same_thread && std::this_thread::get_id() == caller;
        CHECK(done >= last_done);
        last_done = done;
        last_total = total;
    });
    CHECK(same_thread);
    CHECK(last_done == rx.size());
    CHECK(last_total == rx.size());
}

TEST_CASE("wall reflections agree with a brute-force search over all walls", "[raytrace][tracer][reflection]") {
    // The tracer's wall index only prunes: every wall reflection found by trying every wall triangle (image method,
    // both legs checked with plain rays) must be found, and nothing else.
    MeshBuilder b;
    b.ground(400);
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) b.box(-80 + 45 * i, -80 + 45 * j, -62 + 45 * i, -66 + 45 * j, 5 + 4 * ((i + 2 * j) % 3));
    const RayScene scene = make_scene(b);
    std::vector<Vec3> rx;
    for (int i = 0; i < 45; ++i)
        for (int j = 0; j < 45; ++j) rx.push_back({-95 + 4.3 * i, -95 + 4.3 * j, 1.5 + (i % 3)});
    TraceOptions opt;
    opt.max_reflection_distance_m = 120;
    for (const Source& src : {plane_wave(200, 20), point_source({12, -7, 25})}) {
        const bool plane = src.kind == Source::Kind::plane_wave;
        const auto r = trace(scene, src, rx, opt);
        std::size_t total = 0, mismatches = 0;
        for (std::size_t i = 0; i < rx.size(); ++i) {
            std::vector<Vec3> found;
            for (std::uint32_t t = 0; t < b.mesh.triangles.size(); ++t) {
                if (b.mesh.kind[t] != SurfaceKind::wall) continue;
                const auto& tri = b.mesh.triangles[t];
                const Vec3 A = b.mesh.vertices[tri[0]], B = b.mesh.vertices[tri[1]], C = b.mesh.vertices[tri[2]];
                const Vec3 n = normalized(cross(B - A, C - A));
                const double h_rx = dot(n, rx[i] - A);
                if (h_rx <= 0) continue;
                Vec3 spec;
                if (plane) {
                    const Vec3 u = src.direction_to_source;
                    if (dot(n, u) <= 0) continue;
                    const Vec3 kr = -1.0 * u + 2 * dot(u, n) * n;
                    spec = rx[i] - (h_rx / dot(n, kr)) * kr;
                } else {
                    const double h_s = dot(n, src.position - A);
                    if (h_s <= 0) continue;
                    const Vec3 image = src.position - 2 * h_s * n;
                    spec = image + (h_s / (h_s + h_rx)) * (rx[i] - image);
                }
                if (std::hypot(spec.x - rx[i].x, spec.y - rx[i].y) > opt.max_reflection_distance_m) continue;
                const Vec3 N = cross(B - A, C - A);
                const double nn = dot(N, N);
                if (dot(cross(C - B, spec - B), N) / nn < 0 || dot(cross(A - C, spec - C), N) / nn < 0 ||
                    dot(cross(B - A, spec - A), N) / nn < 0)
                    continue;
                bool dup = false;
                for (const Vec3& f : found) dup = dup || norm(f - spec) < 1e-6;
                if (dup) continue;
                const Vec3 off = spec + 0.01 * n;
                const Vec3 to_rx = rx[i] - off;
                if (scene.occluded(off, normalized(to_rx), 0, norm(to_rx) - 0.01)) continue;
                const Vec3 to_src = plane ? src.direction_to_source : normalized(src.position - off);
                const double len = plane ? 1e9 : norm(src.position - off) - 0.01;
                if (scene.occluded(off, to_src, 0, len)) continue;
                found.push_back(spec);
            }
            std::size_t traced = 0;
            for (const Path& p : r[i].paths) traced += p.type == PathType::reflection && b.mesh.kind[p.triangle] == SurfaceKind::wall;
            total += found.size();
            mismatches += traced != found.size();
        }
        INFO((plane ? "plane wave" : "point source") << ": " << total << " wall reflections, " << mismatches
                                                     << " receivers differ");
        CHECK(total > 100);
        CHECK(mismatches <= rx.size() / 500);  // leg checks at grazing angles may differ by an offset
    }
}

TEST_CASE("bad input is reported", "[raytrace][tracer]") {
    MeshBuilder b;
    b.ground(100);
    const RayScene scene = make_scene(b);
    Source s = plane_wave(0, 45);
    s.frequency_hz = 20e9;  // medium_dry_ground is defined for 1–10 GHz
    CHECK_THROWS_AS(trace(scene, s, {{0, 0, 1}}, TraceOptions{}), InputError);
    s.frequency_hz = kF;
    s.direction_to_source = {0, 0, 0};
    CHECK_THROWS_AS(trace(scene, s, {{0, 0, 1}}, TraceOptions{}), InputError);
    CHECK_THROWS_AS(RayScene(b.mesh, {material_by_name("concrete")}, std::vector<std::uint16_t>{0}), InputError);
}

TEST_CASE("results do not depend on the thread count", "[raytrace][tracer][determinism]") {
    MeshBuilder b;
    b.ground(400);
    for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) b.box(-150 + 50 * i, -150 + 50 * j, -130 + 50 * i, -125 + 50 * j, 6 + 3 * ((i + j) % 4));
    const RayScene scene = make_scene(b);
    std::vector<Vec3> rx;
    for (int i = 0; i < 60; ++i)
        for (int j = 0; j < 60; ++j) rx.push_back({-170 + 5.7 * i, -170 + 5.7 * j, 1.5});
    for (const Source& src : {plane_wave(130, 25), point_source({5, 7, 30})}) {
        TraceOptions one, two;
        one.threads = 1;
        two.threads = 2;
        std::size_t calls = 0;
        const auto a = trace(scene, src, rx, one, [&](std::size_t, std::size_t) { ++calls; });
        const auto c = trace(scene, src, rx, two);
        CHECK(calls >= 1);
        REQUIRE(a.size() == c.size());
        std::size_t walls = 0, mismatches = 0;
        for (std::size_t i = 0; i < a.size(); ++i) {
            if (a[i].los != c[i].los || a[i].paths.size() != c[i].paths.size() ||
                a[i].path_gain_db != c[i].path_gain_db) {
                ++mismatches;
                continue;
            }
            for (std::size_t k = 0; k < a[i].paths.size(); ++k) {
                if (a[i].paths[k].amplitude != c[i].paths[k].amplitude) ++mismatches;
                walls += a[i].paths[k].type == PathType::reflection && a[i].paths[k].triangle >= 2;
            }
        }
        CHECK(mismatches == 0);
        CHECK(walls > 0);  // the scene exercises the wall search
    }
}

TEST_CASE("every stage is deterministic: chains, D, R-D, D-R on 1 and 2 threads, both candidate searches",
          "[raytrace][tracer][determinism][stages]") {
    MeshBuilder b;
    b.ground(300);
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) b.box(-90 + 50 * i, -90 + 50 * j, -70 + 50 * i, -62 + 50 * j, 6 + 3 * ((i + j) % 3));
    const RayScene scene = make_scene(b);
    std::vector<Vec3> rx;
    for (int i = 0; i < 24; ++i)
        for (int j = 0; j < 24; ++j) rx.push_back({-100 + 8.3 * i, -100 + 8.3 * j, 1.5});
    for (const Source& src : {plane_wave(130, 25, Source::Polarization::rhcp), point_source({5, 7, 30})}) {
        for (auto search : {TraceOptions::CandidateSearch::exhaustive, TraceOptions::CandidateSearch::indexed}) {
            TraceOptions one;
            one.max_reflection_order = 2;
            one.diffraction = true;
            one.candidate_search = search;
            one.threads = 1;
            TraceOptions two = one;
            two.threads = 2;
            const auto a = trace(scene, src, rx, one);
            const auto c = trace(scene, src, rx, two);
            REQUIRE(a.size() == c.size());
            std::size_t mismatches = 0, kinds[4] = {};   // RR, D, RD, DR
            for (std::size_t i = 0; i < a.size(); ++i) {
                if (a[i].paths.size() != c[i].paths.size() || a[i].path_gain_db != c[i].path_gain_db ||
                    a[i].cross_path_gain_db != c[i].cross_path_gain_db ||
                    a[i].rms_delay_spread_s != c[i].rms_delay_spread_s || a[i].strongest_path != c[i].strongest_path) {
                    ++mismatches;
                    continue;
                }
                for (std::size_t k = 0; k < a[i].paths.size(); ++k) {
                    const Path &p = a[i].paths[k], &q = c[i].paths[k];
                    mismatches += p.amplitude != q.amplitude || p.amplitude_cross != q.amplitude_cross ||
                                  p.length_m != q.length_m || path_type_name(p) != path_type_name(q);
                    const std::string t = path_type_name(p);
                    kinds[0] += t == "RR", kinds[1] += t == "D", kinds[2] += t == "RD", kinds[3] += t == "DR";
                }
            }
            CHECK(mismatches == 0);
            for (std::size_t n : kinds) CHECK(n > 0);   // every mechanism took part
        }
    }
}

TEST_CASE("R-D and D-R never reflect on the wedge's own face at the edge", "[raytrace][tracer][diffraction]") {
    // The city turned by 17° about z and tilted by 3° about x, as a real scene's faces lie: no plane is axis-aligned,
    // so n·Q − d of an edge point on its own face is rounding noise of either sign, not an exact 0. A reflection
    // there sits on the edge itself (a zero-length leg) and counts the diffraction twice: the UTD coefficient
    // already holds that face's reflection.
    MeshBuilder b;
    b.ground(300);
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) b.box(-90 + 50 * i, -90 + 50 * j, -70 + 50 * i, -62 + 50 * j, 6 + 3 * ((i + j) % 3));
    const double az = 17 * pi / 180, tilt = 3 * pi / 180;
    auto turn = [&](Vec3 p) {
        p = {std::cos(az) * p.x - std::sin(az) * p.y, std::sin(az) * p.x + std::cos(az) * p.y, p.z};
        return Vec3{p.x, std::cos(tilt) * p.y - std::sin(tilt) * p.z, std::sin(tilt) * p.y + std::cos(tilt) * p.z};
    };
    for (Vec3& v : b.mesh.vertices) v = turn(v);
    const RayScene scene = make_scene(b);
    std::vector<Vec3> rx;
    for (int i = 0; i < 24; ++i)
        for (int j = 0; j < 24; ++j) rx.push_back(turn({-100 + 8.3 * i, -100 + 8.3 * j, 1.5}));
    for (const Source& src : {plane_wave(130, 25), point_source(turn({5, 7, 30}))}) {
        TraceOptions o;
        o.diffraction = true;
        const auto results = trace(scene, src, rx, o);
        std::size_t mixed = 0, on_edge = 0;
        for (const ReceiverResult& r : results)
            for (const Path& p : r.paths) {
                const std::string t = path_type_name(p);
                if (t != "RD" && t != "DR") continue;
                ++mixed;
                on_edge += norm(p.interactions.at(0).point - p.interactions.at(1).point) < 1e-3;
            }
        CHECK(mixed > 0);  // the scene exercises R-D / D-R
        CHECK(on_edge == 0);
    }
}

// Hidden (run on demand: `test_raytrace [.benchmark]`): a Taunton-sized synthetic study, ~2M triangles
// (900×900-node terrain + ~42k box buildings) and 810k receivers, to time the tracer. Not a correctness test.
TEST_CASE("benchmark: 900x900 terrain with buildings, 810k receivers", "[.benchmark][raytrace]") {
    const int N = 900;
    const double step = 5.0, x0 = -0.5 * step * (N - 1);
    auto terrain_z = [](double x, double y) {
        return 20 * std::sin(x / 300) * std::cos(y / 400) + 3 * std::sin(x / 70 + y / 90);
    };
    MeshBuilder b;
    TriangleMesh& m = b.mesh;
    for (int j = 0; j < N; ++j)
        for (int i = 0; i < N; ++i) {
            const double x = x0 + i * step, y = x0 + j * step;
            m.vertices.push_back({x, y, terrain_z(x, y)});
        }
    for (int j = 0; j + 1 < N; ++j)
        for (int i = 0; i + 1 < N; ++i) {
            const std::uint32_t a = j * N + i, bb = a + 1, c = a + N + 1, d = a + N;
            m.triangles.push_back({a, bb, c});
            m.triangles.push_back({a, c, d});
            for (int k = 0; k < 2; ++k) {
                m.kind.push_back(SurfaceKind::terrain);
                m.building.push_back(-1);
                b.material.push_back(0);
            }
        }
    int boxes = 0;
    for (double by = x0 + 20; by < -x0 - 30; by += 22)
        for (double bx = x0 + 20; bx < -x0 - 30; bx += 22) {
            const double w = 10 + 5 * std::abs(std::sin(bx * 0.37 + by * 0.11));
            const double h = 6 + 14 * std::abs(std::sin(bx * 0.13 - by * 0.29));
            double zmin = 1e9;
            for (double px : {bx, bx + w})
                for (double py : {by, by + w}) zmin = std::min(zmin, terrain_z(px, py));
            const double z0 = zmin - 1.0, z1 = zmin + h;
            const Vec3 p00{bx, by, z0}, p10{bx + w, by, z0}, p11{bx + w, by + w, z0}, p01{bx, by + w, z0};
            const Vec3 q00{bx, by, z1}, q10{bx + w, by, z1}, q11{bx + w, by + w, z1}, q01{bx, by + w, z1};
            b.quad(p00, p10, q10, q00, SurfaceKind::wall, 1);
            b.quad(p10, p11, q11, q10, SurfaceKind::wall, 1);
            b.quad(p11, p01, q01, q11, SurfaceKind::wall, 1);
            b.quad(p01, p00, q00, q01, SurfaceKind::wall, 1);
            b.quad(q00, q10, q11, q01, SurfaceKind::roof, 1);
            ++boxes;
        }
    std::vector<Vec3> rx;
    for (int j = 0; j < N; ++j)
        for (int i = 0; i < N; ++i) {
            const double x = x0 + (i + 0.5) * step * (N - 1) / N, y = x0 + (j + 0.5) * step * (N - 1) / N;
            rx.push_back({x, y, terrain_z(x, y) + 1.5});
        }
    using Clock = std::chrono::steady_clock;
    const auto t0 = Clock::now();
    const RayScene scene = make_scene(b);
    const auto t1 = Clock::now();
    WARN("triangles " << m.triangles.size() << ", boxes " << boxes << ", receivers " << rx.size()
                      << ", scene build " << std::chrono::duration<double>(t1 - t0).count() << " s");
    for (double el : {60.0, 30.0, 15.0}) {
        TraceOptions opt;
        const auto t2 = Clock::now();
        const auto r = trace(scene, plane_wave(135, el), rx, opt);
        const auto t3 = Clock::now();
        std::size_t los = 0, ground = 0, walls = 0;
        for (const auto& res : r) {
            los += res.los;
            for (const Path& p : res.paths)
                if (p.type == PathType::reflection) (m.kind[p.triangle] == SurfaceKind::wall ? walls : ground)++;
        }
        WARN("el " << el << ": trace " << std::chrono::duration<double>(t3 - t2).count() << " s; LOS " << los
                   << ", gentle reflections " << ground << ", wall reflections " << walls);
    }
    const auto t4 = Clock::now();
    const auto r = trace(scene, point_source({3, 4, 60}), rx, TraceOptions{});
    std::size_t walls = 0;
    for (const auto& res : r)
        for (const Path& p : res.paths) walls += p.type == PathType::reflection && m.kind[p.triangle] == SurfaceKind::wall;
    WARN("point source 60 m up: trace " << std::chrono::duration<double>(Clock::now() - t4).count()
                                        << " s; wall reflections " << walls);
}
