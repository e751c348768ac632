// Transmission through walls and roofs (tracer.hpp "Transmission"): the field of T, T-T, R-T paths against free
// space × the single-layer slab's closed-form T (computed here by the characteristic matrix, Born & Wolf §1.6,
// independently of slab.cpp), energy |R|² + |T|² through the tracer's own R and T paths, reciprocity, indoor
// receivers of a closed box (walls and roof), the bound on transmissions, the mechanism off, determinism.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <vector>

#include "raytrace/fixtures.hpp"
#include "raytrace/reference.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/mesh.hpp"
#include "umbra/raytrace/field.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/path_geometry.hpp"
#include "umbra/raytrace/scene.hpp"
#include "umbra/raytrace/tracer.hpp"

using namespace umbra;
using namespace umbra::raytrace;
using namespace umbra::raytrace::fixtures;
using umbra::SurfaceKind;
using Complex = std::complex<double>;
using umbra_ref::kPi;
using Pol = Source::Polarization;

namespace {

constexpr double kF = 3.5e9;

using umbra_ref::slab_t_reference;  // Born & Wolf §1.6 (raytrace/reference.hpp)
using umbra_ref::slab_r_reference;

/// Free-space amplitude λ/(4πd)·e^{−jkd} of a point source.
Complex free_space(double d, double f = kF) {
    const double lambda = speed_of_light_m_s / f;
    return std::polar(lambda / (4 * kPi * d), -2 * kPi / lambda * d);
}

Material slab(const char* base, double thickness_m) {
    Material m = material_by_name(base);
    m.thickness_m = thickness_m;
    return m;
}

Material lossless(double eps, double thickness_m) {
    Material m;
    m.name = "lossless";
    m.a = eps;
    m.f_min_ghz = 0;
    m.f_max_ghz = 1e4;
    m.thickness_m = thickness_m;
    m.source = "test";
    return m;
}

const Path* find(const ReceiverResult& r, const char* type) {
    for (const Path& p : r.paths)
        if (path_type_name(p) == type) return &p;
    return nullptr;
}

std::size_t count_type(const ReceiverResult& r, PathType t) {
    std::size_t n = 0;
    for (const Path& p : r.paths) n += p.type == t;
    return n;
}

TraceOptions transmission_options(int max_t = 2) {
    TraceOptions o;
    o.reflections = false;
    o.max_transmissions = max_t;
    return o;
}

}  // namespace

TEST_CASE("one wall: the transmitted field is free space times the slab's T, TE and TM, across angles",
          "[raytrace][transmission]") {
    // A 40 m × 20 m wall in the plane x = 0 facing −x (material 1: 20 cm concrete), source 10 m in front; receivers
    // 10 m behind at several incidence angles. Vertical polarization is TE w.r.t. the vertical wall, horizontal TM.
    MeshBuilder m;
    m.quad({0, 20, -10}, {0, -20, -10}, {0, -20, 10}, {0, 20, 10}, SurfaceKind::wall, 1);
    const Material concrete = slab("concrete", 0.2);
    const RayScene scene(m.mesh, {material_by_name("concrete"), concrete}, m.material);
    const Vec3 src{-10, 0, 0};
    const Complex eta = concrete.relative_permittivity(kF);
    for (const Pol pol : {Pol::vertical, Pol::horizontal}) {
        for (double theta_deg : {0.0, 20.0, 40.0, 55.0}) {
            const double y = 20 * std::tan(theta_deg * kPi / 180);
            const Vec3 rx{10, y, 0};
            const auto r = trace(scene, point_source(src, kF, pol), {rx}, transmission_options());
            INFO("theta = " << theta_deg << " deg, " << (pol == Pol::vertical ? "vertical (TE)" : "horizontal (TM)"));
            REQUIRE(r[0].paths.size() == 1);
            const Path& p = r[0].paths[0];
            CHECK(p.type == PathType::transmission);
            CHECK(path_type_name(p) == "T");
            REQUIRE(p.interactions.size() == 1);
            CHECK(p.interactions[0].kind == Interaction::Kind::transmission);
            CHECK(p.interactions[0].material == 1);
            CHECK(std::abs(p.interactions[0].point.x) < 1e-3);
            CHECK(std::abs(p.interactions[0].point.y - y / 2) < 1e-3);
            const double d = norm(rx - src);
            CHECK(p.length_m == Approx(d).epsilon(1e-12));
            CHECK(p.excess_delay_s == 0.0);
            const Complex t = slab_t_reference(eta, 0.2, kF, std::cos(theta_deg * kPi / 180), pol == Pol::horizontal);
            const Complex expected = free_space(d) * t;
            CHECK(std::abs(p.amplitude - expected) < 1e-9 * std::abs(expected));
            CHECK(std::abs(p.amplitude_cross) < 1e-12 * std::abs(expected));
            CHECK(r[0].path_gain_db == Approx(20 * std::log10(std::abs(expected))).margin(1e-9));
            CHECK_FALSE(r[0].los);
        }
    }
}

TEST_CASE("two walls: the product of their T; the bound on transmissions per path", "[raytrace][transmission]") {
    // Parallel walls at x = 0 (20 cm concrete) and x = 4 (10 cm brick), a third at x = 8 (concrete 20 cm).
    MeshBuilder m;
    m.quad({0, 30, -10}, {0, -30, -10}, {0, -30, 10}, {0, 30, 10}, SurfaceKind::wall, 1);
    m.quad({4, 30, -10}, {4, -30, -10}, {4, -30, 10}, {4, 30, 10}, SurfaceKind::wall, 2);
    m.quad({8, 30, -10}, {8, -30, -10}, {8, -30, 10}, {8, 30, 10}, SurfaceKind::wall, 1);
    const Material concrete = slab("concrete", 0.2), brick = slab("brick", 0.1);
    const RayScene scene(m.mesh, {material_by_name("concrete"), concrete, brick}, m.material);
    const Vec3 src{-10, 0, 0};
    const Complex eta_c = concrete.relative_permittivity(kF), eta_b = brick.relative_permittivity(kF);
    for (const Pol pol : {Pol::vertical, Pol::horizontal}) {
        const bool tm = pol == Pol::horizontal;
        // Between walls 2 and 3: T-T.
        const Vec3 rx{6, 5, 0};
        const double d = norm(rx - src), c = 16.0 / std::hypot(16.0, 5.0);
        const auto r = trace(scene, point_source(src, kF, pol), {rx}, transmission_options(2));
        REQUIRE(r[0].paths.size() == 1);
        CHECK(path_type_name(r[0].paths[0]) == "TT");
        CHECK(r[0].paths[0].interactions[0].material == 1);   // in order from the source
        CHECK(r[0].paths[0].interactions[1].material == 2);
        const Complex expected =
            free_space(d) * slab_t_reference(eta_c, 0.2, kF, c, tm) * slab_t_reference(eta_b, 0.1, kF, c, tm);
        CHECK(std::abs(r[0].paths[0].amplitude - expected) < 1e-9 * std::abs(expected));
        // Beyond the third wall: three crossings, over a bound of 2, none under a bound of 3.
        const Vec3 far{12, 5, 0};
        const double d3 = norm(far - src), c3 = 22.0 / std::hypot(22.0, 5.0);
        CHECK(trace(scene, point_source(src, kF, pol), {far}, transmission_options(2))[0].paths.empty());
        const auto r3 = trace(scene, point_source(src, kF, pol), {far}, transmission_options(3));
        REQUIRE(r3[0].paths.size() == 1);
        CHECK(path_type_name(r3[0].paths[0]) == "TTT");
        const Complex t_c = slab_t_reference(eta_c, 0.2, kF, c3, tm);
        const Complex e3 = free_space(d3) * t_c * slab_t_reference(eta_b, 0.1, kF, c3, tm) * t_c;
        CHECK(std::abs(r3[0].paths[0].amplitude - e3) < 1e-9 * std::abs(e3));
    }
}

TEST_CASE("energy: |R|² + |T|² = 1 through a lossless wall, < 1 through a lossy one (the tracer's own R and T paths)",
          "[raytrace][transmission][energy]") {
    // The reflected path to the mirror image of a receiver behind the wall has the same unfolded length and
    // incidence angle as the transmitted path: |A_R|² + |A_T|² = |A_free(L)|² exactly for a lossless slab.
    MeshBuilder m;
    m.quad({0, 40, -20}, {0, -40, -20}, {0, -40, 20}, {0, 40, 20}, SurfaceKind::wall, 1);
    const Vec3 src{-10, 0, 0};
    for (const bool loss : {false, true}) {
        const Material wall = loss ? slab("concrete", 0.15) : lossless(4.0, 0.05);
        const RayScene scene(m.mesh, {material_by_name("concrete"), wall}, m.material);
        TraceOptions o;
        o.max_transmissions = 1;
        for (const Pol pol : {Pol::vertical, Pol::horizontal}) {
            for (double y : {2.0, 6.0, 15.0, 30.0}) {
                const Vec3 behind{10, y, 0}, front{-10, y, 0};
                const auto r = trace(scene, point_source(src, kF, pol), {behind, front}, o);
                const Path* t = find(r[0], "T");
                const Path* refl = find(r[1], "R");
                REQUIRE(t != nullptr);
                REQUIRE(refl != nullptr);
                const double L = std::hypot(20.0, y);
                CHECK(refl->length_m == Approx(L).epsilon(1e-12));
                const double sum = (std::norm(t->amplitude) + std::norm(refl->amplitude)) / std::norm(free_space(L));
                INFO((loss ? "lossy" : "lossless") << ", y = " << y << ", " << (pol == Pol::vertical ? "TE" : "TM"));
                if (loss) CHECK(sum < 1 - 1e-3);
                else CHECK(sum == Approx(1.0).margin(1e-12));
                // And R alone is the slab's closed-form R.
                const Complex eta = wall.relative_permittivity(kF);
                const Complex rr = slab_r_reference(eta, wall.thickness_m, kF, 20.0 / L, pol == Pol::horizontal);
                CHECK(std::abs(refl->amplitude) == Approx(std::abs(free_space(L) * rr)).epsilon(1e-9));
            }
        }
    }
}

TEST_CASE("indoor receiver of a closed box: a path through the wall or the roof", "[raytrace][transmission][indoor]") {
    // A building on the ground (walls and roof, no floor), 20 cm concrete; the receiver inside.
    MeshBuilder m;
    m.ground(300);
    m.box(-10, -10, 10, 10, 8);
    const Material walls = slab("concrete", 0.2);
    const RayScene scene(m.mesh, {material_by_name("medium_dry_ground"), walls}, m.material);
    const Vec3 rx{0, 2, 1.5};
    const Complex eta = walls.relative_permittivity(kF);
    SECTION("a transmitter outside: T through the +x wall (reflections and diffraction on)") {
        const Vec3 src{40, 2, 1.5};
        TraceOptions o;
        o.max_transmissions = 2;
        o.diffraction = true;
        const auto r = trace(scene, point_source(src, kF, Pol::vertical), {rx}, o);
        const Path* t = find(r[0], "T");
        REQUIRE(t != nullptr);
        CHECK(m.mesh.kind[t->interactions[0].triangle] == SurfaceKind::wall);
        CHECK(t->interactions[0].point.x == Approx(10).margin(1e-3));
        const Complex expected = free_space(40.0) * slab_t_reference(eta, 0.2, kF, 1.0, false);
        CHECK(std::abs(t->amplitude - expected) < 1e-9 * std::abs(expected));
        // Without transmission the receiver has nothing at all.
        o.max_transmissions = 0;
        CHECK(trace(scene, point_source(src, kF, Pol::vertical), {rx}, o)[0].paths.empty());
    }
    SECTION("a satellite at 70 degrees elevation: T through the roof") {
        Source s;
        s.kind = Source::Kind::plane_wave;
        const double el = 70 * kPi / 180;
        s.direction_to_source = {0, std::cos(el), std::sin(el)};
        s.range_m = 20'200'000.0;
        s.frequency_hz = kF;
        s.polarization = Pol::horizontal;   // h ⟂ the plane of incidence (y-z): TE at the roof
        const auto r = trace(scene, s, {rx}, transmission_options());
        REQUIRE(r[0].paths.size() == 1);
        const Path& p = r[0].paths[0];
        CHECK(path_type_name(p) == "T");
        CHECK(m.mesh.kind[p.interactions[0].triangle] == SurfaceKind::roof);
        CHECK(p.interactions[0].point.z == Approx(8).margin(1e-3));
        // Plane wave: amplitude λ/(4π·range) × T (the phase is referenced to the origin: e^{−jk(L − range)}).
        const double lambda = speed_of_light_m_s / kF;
        const Complex t = slab_t_reference(eta, 0.2, kF, std::sin(el), false);
        const Complex expected = lambda / (4 * kPi * s.range_m) *
                                 std::polar(1.0, 2 * kPi / lambda * dot(normalized(s.direction_to_source), rx)) * t;
        CHECK(std::abs(p.amplitude - expected) < 1e-6 * std::abs(expected));
    }
}

TEST_CASE("R-T and T-R: a reflection whose leg crosses a wall", "[raytrace][transmission][reflection]") {
    // A reflecting wall at x = 20 facing −x (half-space concrete) and a thin transmitting screen at x = 5 (12.5 mm
    // plasterboard); the source at x = 0, the receiver behind the screen at x = 10: the wall reflection's receiver
    // leg is free, its source leg crosses the screen (T-R); with the ends swapped, R-T.
    MeshBuilder m;
    m.quad({20, 50, -20}, {20, -50, -20}, {20, -50, 20}, {20, 50, 20}, SurfaceKind::wall, 0);   // reflector
    m.screen({5, -50, -20}, {5, 50, -20}, {5, 50, 20}, {5, -50, 20}, 1);                       // glass-like slab
    const Material screen = slab("plasterboard", 0.0125);
    const RayScene scene(m.mesh, {slab("concrete", 0.0), screen}, m.material);
    const Vec3 A{0, 0, 0}, B{10, 8, 0};
    TraceOptions o;
    o.max_transmissions = 2;
    const auto ab = trace(scene, point_source(A, kF, Pol::vertical), {B}, o);
    const auto ba = trace(scene, point_source(B, kF, Pol::vertical), {A}, o);
    const Path* tr = find(ab[0], "TR");
    const Path* rt = find(ba[0], "RT");
    REQUIRE(tr != nullptr);
    REQUIRE(rt != nullptr);
    REQUIRE(find(ab[0], "T") != nullptr);   // and the direct ray through the screen
    // Closed form: image of A in x = 20 is (40, 0, 0); the unfolded path (40,0,0) → B; the screen is crossed on the
    // source leg A → specular point, at the angle of that leg to the x axis.
    const Vec3 image{40, 0, 0};
    const double L = norm(B - image);
    const Vec3 spec = image + (20.0 / 30.0) * (B - image);   // where image → B meets x = 20
    CHECK(tr->interactions[1].point.x == Approx(spec.x).margin(1e-6));
    CHECK(tr->interactions[1].point.y == Approx(spec.y).margin(1e-6));
    const double cos_wall = 30.0 / L;                          // at the reflector
    const double cos_screen = std::abs(spec.x - A.x) / norm(spec - A);
    const Complex eta_w = material_by_name("concrete").relative_permittivity(kF);
    const Complex eta_s = screen.relative_permittivity(kF);
    const Complex expected = free_space(L) * umbra_ref::gamma_te(eta_w, cos_wall) *
                             slab_t_reference(eta_s, 0.0125, kF, cos_screen, false);
    CHECK(tr->length_m == Approx(L).epsilon(1e-12));
    CHECK(std::abs(tr->amplitude - expected) < 1e-9 * std::abs(expected));
    // Reciprocity of the whole receiver.
    CHECK(ab[0].paths.size() == ba[0].paths.size());
    CHECK(std::abs(rt->amplitude - tr->amplitude) < 1e-12 * std::abs(expected));
    CHECK(ab[0].path_gain_db == Approx(ba[0].path_gain_db).margin(1e-9));
    // transmission_with_reflection off: only the straight T.
    o.transmission_with_reflection = false;
    const auto plain = trace(scene, point_source(A, kF, Pol::vertical), {B}, o);
    CHECK(find(plain[0], "TR") == nullptr);
    CHECK(find(plain[0], "T") != nullptr);
}

TEST_CASE("reciprocity with transmission on: buildings of thick walls, every mechanism",
          "[raytrace][transmission][reciprocity]") {
    MeshBuilder m;
    m.quad({-300, -300, 0}, {300, -300, 0}, {300, 300, 0}, {-300, 300, 0}, SurfaceKind::terrain, 0);
    m.closed_box({-20, 10, 0}, {20, 30, 15}, 1);
    m.closed_box({-20, -30, 0}, {20, -12, 12}, 1);
    const RayScene scene(m.mesh, {material_by_name("medium_dry_ground"), slab("concrete", 0.2)}, m.material);
    TraceOptions opt;
    opt.max_reflection_order = 2;
    opt.diffraction = true;
    opt.max_transmissions = 2;
    // The diffraction distance limit is not symmetric in the ends (D-R: edge → face → receiver; R-D: edge → receiver):
    // large enough to take in every edge of this scene, so that both directions consider the same paths.
    opt.max_diffraction_distance_m = 1000;
    // Linear polarizations: the tracer's isotropic slant / circular antennas are defined w.r.t. each ray, so the
    // same name at the other end is not the same physical antenna for a ray turned around (h(−k) = −h(k)).
    // In the street between the blocks (R-T / T-R off their walls), one end inside a block (T), through a block (TT).
    std::size_t transmitted = 0;
    for (const auto& ends : {std::pair<Vec3, Vec3>{{-60, 0, 2}, {70, 4, 6}}, std::pair<Vec3, Vec3>{{-60, 0, 2}, {0, 20, 5}},
                             std::pair<Vec3, Vec3>{{-60, 20, 2}, {70, 18, 6}}, std::pair<Vec3, Vec3>{{-40, -20, 3}, {0, 25, 1.5}}}) {
        const Vec3 A = ends.first, B = ends.second;
        for (const Pol pol : {Pol::vertical, Pol::horizontal}) {
            const auto ab = trace(scene, point_source(A, kF, pol), {B}, opt);
            const auto ba = trace(scene, point_source(B, kF, pol), {A}, opt);
            INFO("A = (" << A.x << ", " << A.y << ", " << A.z << "), B = (" << B.x << ", " << B.y << ", " << B.z << ")");
            transmitted += count_type(ab[0], PathType::transmission);
            CHECK(count_type(ab[0], PathType::transmission) == count_type(ba[0], PathType::transmission));
            CHECK(ab[0].paths.size() == ba[0].paths.size());
            CHECK(ab[0].path_gain_db == Approx(ba[0].path_gain_db).margin(1e-9));
            std::printf("reciprocity with transmission (%s): %zu paths (%zu transmitted), %.9f dB vs %.9f dB\n",
                        pol == Pol::vertical ? "vertical" : "horizontal", ab[0].paths.size(),
                        count_type(ab[0], PathType::transmission), ab[0].path_gain_db, ba[0].path_gain_db);
        }
    }
    CHECK(transmitted > 0);
}

TEST_CASE("transmission off: no material with a thickness, or max_transmissions = 0, changes nothing",
          "[raytrace][transmission]") {
    MeshBuilder m;
    m.ground(300);
    m.box(-10, -10, 10, 10, 8);
    m.box(30, -10, 45, 10, 12);
    std::vector<Vec3> rx;
    for (int i = 0; i < 40; ++i) rx.push_back({-60.0 + 3.0 * i, 1.0 + 0.5 * i, 1.5});
    const Source src = point_source({80, 3, 10}, kF, Pol::vertical);
    TraceOptions base;
    base.max_reflection_order = 2;
    base.diffraction = true;
    TraceOptions on = base;
    on.max_transmissions = 2;
    const RayScene half_space(m.mesh, {material_by_name("medium_dry_ground"), slab("concrete", 0.0)}, m.material);
    CHECK_FALSE(transmission_active(half_space, on));
    const auto a = trace(half_space, src, rx, base), b = trace(half_space, src, rx, on);
    const RayScene thick(m.mesh, {material_by_name("medium_dry_ground"), slab("concrete", 0.2)}, m.material);
    CHECK(transmission_active(thick, on));
    CHECK_FALSE(transmission_active(thick, base));
    std::size_t transmitted = 0;
    const auto c = trace(thick, src, rx, on);
    for (std::size_t i = 0; i < rx.size(); ++i) {
        REQUIRE(a[i].paths.size() == b[i].paths.size());
        for (std::size_t k = 0; k < a[i].paths.size(); ++k) CHECK(a[i].paths[k].amplitude == b[i].paths[k].amplitude);
        CHECK(a[i].path_gain_db == b[i].path_gain_db);
        transmitted += count_type(c[i], PathType::transmission);
        // The other mechanisms' paths are those of the half-space scene but for the slab's R (a thick wall reflects
        // with the slab's R): as many LOS paths.
        CHECK(count_type(c[i], PathType::los) == count_type(a[i], PathType::los));
    }
    CHECK(transmitted > 0);
    // Coverage: the lean LOS-only path is left when transmission runs (a transmitted receiver has a gain).
    TraceOptions los_only = on;
    los_only.reflections = false;
    los_only.diffraction = false;
    Coverage cov;
    trace_coverage(thick, src, rx, los_only, cov);
    const auto full = trace(thick, src, rx, los_only);
    for (std::size_t i = 0; i < rx.size(); ++i) CHECK(cov.path_gain_db[i] == full[i].path_gain_db);
    // Out of range.
    on.max_transmissions = 7;
    CHECK_THROWS_AS(trace(thick, src, rx, on), InputError);
}

TEST_CASE("transmission is deterministic across thread counts", "[raytrace][transmission][determinism]") {
    MeshBuilder m;
    m.ground(300);
    for (int i = 0; i < 5; ++i) m.box(-50 + 22.0 * i, -8, -38 + 22.0 * i, 8, 6 + 2 * i);
    const RayScene scene(m.mesh, {material_by_name("medium_dry_ground"), slab("brick", 0.25)}, m.material);
    std::vector<Vec3> rx;
    for (int y = -20; y <= 20; y += 2)
        for (int x = -60; x <= 60; x += 2) rx.push_back({x + 0.3, y + 0.1, 1.5});
    TraceOptions o;
    o.max_transmissions = 2;
    o.diffraction = true;
    o.threads = 1;
    const Source src = point_source({0, 40, 12}, kF, Pol::slant);
    const auto one = trace(scene, src, rx, o);
    o.threads = 2;
    const auto two = trace(scene, src, rx, o);
    std::size_t transmitted = 0;
    for (std::size_t i = 0; i < rx.size(); ++i) {
        REQUIRE(one[i].paths.size() == two[i].paths.size());
        for (std::size_t k = 0; k < one[i].paths.size(); ++k) CHECK(one[i].paths[k].amplitude == two[i].paths[k].amplitude);
        CHECK(one[i].path_gain_db == two[i].path_gain_db);
        transmitted += count_type(one[i], PathType::transmission);
    }
    CHECK(transmitted > 0);
}

TEST_CASE("field stage: a hand-made transmission record is free space times T", "[raytrace][transmission][stages]") {
    // No Embree: the record alone. A ray along +x through a wall whose normal is tilted 30° in the x-y plane.
    const std::vector<Material> materials{slab("concrete", 0.2)};
    for (const Pol pol : {Pol::vertical, Pol::horizontal}) {
        Source s = point_source({0, 0, 0}, kF, pol);
        const FieldStage stage(s, materials);
        PathGeometry g;
        g.type = PathType::transmission;
        GeometryInteraction& t = g.add(Interaction::Kind::transmission);
        t.point = {5, 0, 0};
        t.k_in = t.k_out = {1, 0, 0};
        t.normal = {-std::cos(kPi / 6), std::sin(kPi / 6), 0};
        t.material = 0;
        g.departure = g.arrival = {1, 0, 0};
        g.length_m = g.direct_length_m = 12;
        const Path p = stage.evaluate(g);
        const Complex eta = materials[0].relative_permittivity(kF);
        const Complex expected = free_space(12) * slab_t_reference(eta, 0.2, kF, std::cos(kPi / 6), pol == Pol::horizontal);
        CHECK(std::abs(p.amplitude - expected) < 1e-12 * std::abs(expected));
        CHECK(p.type == PathType::transmission);
        REQUIRE(p.interactions.size() == 1);
        CHECK(p.interactions[0].kind == Interaction::Kind::transmission);
    }
}
