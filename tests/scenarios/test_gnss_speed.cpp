// Speed work on the GNSS study's reflection tracing must not change a single result: the wall-candidate index
// (raytrace/src/internal/steep_index.hpp, built once per satellite direction) against a direct implementation of its
// documented rule, bit for bit, on the small Taunton scene; the same index on 1 and 2 threads; and complete: every
// wall whose plane-wave specular point for a receiver lies on the wall (within the reflection distance) is listed
// for that receiver. The exact fast paths of the tracer and the study against the reference computations they
// replace, bit for bit: the horizontal-distance test against std::hypot (boundary cases included), the field stage's
// hoisted plane-wave polarizations against the per-path functions, and the seeded noise keyed once per receiver and
// epoch against the per-sample deviate (and that deviate, now drawn by the polar method, standard normal).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "../../raytrace/src/internal/field_vector.hpp"
#include "../../raytrace/src/internal/horizontal.hpp"
#include "../../raytrace/src/internal/steep_index.hpp"
#include "umbra/raytrace/field.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/scene.hpp"
#include "umbra/scenarios/gnss_receiver.hpp"
#include "scenarios/small_gnss_scenario.hpp"
#include "umbra/scenarios/scenario.hpp"
#include "umbra/scenarios/study.hpp"

namespace fs = std::filesystem;
using namespace umbra;
using namespace umbra::scenarios;
using umbra::raytrace::internal::SteepIndex;

namespace {

Scenario small_scenario(double spacing_m) { return umbra_test::small_gnss_scenario("gnss_speed", spacing_m); }

/// The index's rule for a plane wave, written out directly: every steep, non-transparent triangle facing the source,
/// swept along its reflected direction in half-cell steps up to the reflection distance, enters each grid cell with
/// receivers inside a step's box whose lowest receiver is not above the beam's top there. Returns per cell the
/// triangles (mesh indices, ascending) and the grid (cell of a receiver: `cell_of`).
struct ReferenceIndex {
    double x0 = 0, y0 = 0, cell = 8;
    int nx = 0, ny = 0;
    std::vector<std::set<std::uint32_t>> lists;

    long cell_of(const Vec3& p) const {
        const long ix = long(std::floor((p.x - x0) / cell)), iy = long(std::floor((p.y - y0) / cell));
        if (ix < 0 || iy < 0 || ix >= nx || iy >= ny) return -1;
        return iy * nx + ix;
    }

    ReferenceIndex(const raytrace::RayScene& scene, const Vec3& u, const std::vector<Vec3>& rx, double D) {
        double x_min = rx[0].x, x_max = x_min, y_min = rx[0].y, y_max = y_min;
        for (const Vec3& r : rx) {
            x_min = std::min(x_min, r.x), x_max = std::max(x_max, r.x);
            y_min = std::min(y_min, r.y), y_max = std::max(y_max, r.y);
        }
        cell = std::max(8.0, std::max(x_max - x_min, y_max - y_min) / 2048.0);
        x0 = x_min - 0.5 * cell, y0 = y_min - 0.5 * cell;
        nx = int((x_max - x0) / cell) + 1, ny = int((y_max - y0) / cell) + 1;
        std::vector<float> min_z(std::size_t(nx) * ny, std::numeric_limits<float>::infinity());
        std::vector<bool> has(min_z.size(), false);
        double global_min_z = std::numeric_limits<double>::infinity();
        for (const Vec3& r : rx) {
            const long c = cell_of(r);
            has[std::size_t(c)] = true;
            min_z[std::size_t(c)] = std::min(min_z[std::size_t(c)], float(r.z) - 1e-3f);
            global_min_z = std::min(global_min_z, r.z);
        }
        lists.resize(min_z.size());
        const auto& mesh = scene.mesh();
        const Vec3 k_i = -u;
        for (std::uint32_t t : scene.steep_triangles()) {
            const Vec3 n = scene.triangle_normal(t);
            if (dot(n, n) == 0 || std::abs(n.z) >= 0.5 || scene.transparent(t) || dot(n, u) <= 1e-9) continue;
            const Vec3 k_r = k_i - 2.0 * dot(k_i, n) * n;
            const Vec3 P[3] = {mesh.vertices[mesh.triangles[t][0]], mesh.vertices[mesh.triangles[t][1]],
                               mesh.vertices[mesh.triangles[t][2]]};
            const double z_top = std::max({P[0].z, P[1].z, P[2].z});
            const double hl = std::hypot(k_r.x, k_r.y);
            const double dx = hl > 1e-12 ? k_r.x / hl : 0, dy = hl > 1e-12 ? k_r.y / hl : 0;
            const double slope = hl > 1e-12 ? k_r.z / hl : -1.0;
            const double step = 0.5 * cell, s_end = hl > 1e-12 ? D : 0.0;
            for (double s0 = 0; s0 <= s_end; s0 += step) {
                const double s1 = std::min(s0 + step, s_end);
                const double top = (slope < 0 ? z_top + slope * s0 : z_top + slope * s1) + 1e-3;
                if (slope < 0 && top < global_min_z) break;
                double bx0 = 1e300, by0 = 1e300, bx1 = -1e300, by1 = -1e300;
                for (const Vec3& p : P)
                    for (double sv : {s0, s1}) {
                        bx0 = std::min(bx0, p.x + sv * dx), bx1 = std::max(bx1, p.x + sv * dx);
                        by0 = std::min(by0, p.y + sv * dy), by1 = std::max(by1, p.y + sv * dy);
                    }
                const int ix0 = std::max(0, int(std::floor((bx0 - x0) / cell)));
                const int iy0 = std::max(0, int(std::floor((by0 - y0) / cell)));
                const int ix1 = std::min(nx - 1, int(std::floor((bx1 - x0) / cell)));
                const int iy1 = std::min(ny - 1, int(std::floor((by1 - y0) / cell)));
                for (int iy = iy0; iy <= iy1; ++iy)
                    for (int ix = ix0; ix <= ix1; ++ix) {
                        const std::size_t c = std::size_t(iy) * std::size_t(nx) + std::size_t(ix);
                        if (has[c] && min_z[c] <= top) lists[c].insert(t);
                    }
                if (s0 >= s_end) break;
            }
        }
    }
};

/// The index's candidates for receiver p as mesh triangle indices, in the index's order.
std::vector<std::uint32_t> candidates(const SteepIndex& index, const Vec3& p) {
    const std::uint32_t* end = nullptr;
    const std::uint32_t* it = index.begin(p, end);
    std::vector<std::uint32_t> out;
    for (; it && it != end; ++it) out.push_back(index.triangles()[*it].triangle);
    return out;
}

bool inside(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& p) {  // p on the triangle's plane
    const Vec3 n = cross(b - a, c - a);
    return dot(cross(b - a, p - a), n) >= 0 && dot(cross(c - b, p - b), n) >= 0 && dot(cross(a - c, p - c), n) >= 0;
}

}  // namespace

TEST_CASE("The wall index lists exactly its rule's candidates, on any thread count", "[scenarios][gnss][speed]") {
    const Scenario sc = small_scenario(8.0);
    const auto scene = build_scene(sc);
    const ReceiverSet rs = place_receivers(sc, scene->grid, scene->origin, scene->joined.buildings);
    const std::vector<Vec3>& rx = rs.positions;
    REQUIRE(rx.size() > 500);
    const double D = raytrace::TraceOptions{}.max_reflection_distance_m;
    std::size_t compared = 0, listed = 0, specular = 0;
    for (double el : {5.0, 12.0, 30.0, 60.0})
        for (double az : {20.0, 140.0, 250.0}) {
            raytrace::Source src;
            src.direction_to_source = scene_direction(*scene, az, el);
            const Vec3 u = normalized(src.direction_to_source);
            const SteepIndex one(*scene->ray_scene, src, rx, D, raytrace::RayScene::steep_walls_normal_z, 1);
            const SteepIndex two(*scene->ray_scene, src, rx, D, raytrace::RayScene::steep_walls_normal_z, 2);
            const ReferenceIndex ref(*scene->ray_scene, u, rx, D);
            REQUIRE(one.entries() == two.entries());
            for (const Vec3& p : rx) {
                const std::vector<std::uint32_t> a = candidates(one, p), b = candidates(two, p);
                const auto& r = ref.lists[std::size_t(ref.cell_of(p))];
                REQUIRE(a == b);
                REQUIRE(a == std::vector<std::uint32_t>(r.begin(), r.end()));  // ascending, each once
                ++compared;
                listed += a.size();
                // Complete: a facing wall whose specular point for p is on it, within D, is a candidate.
                const std::set<std::uint32_t> in(a.begin(), a.end());
                for (const auto& w : one.triangles()) {
                    const double h_rx = dot(w.n, p - w.a);
                    if (h_rx <= 0) continue;
                    const Vec3 spec = p - (h_rx / dot(w.n, w.k_r)) * w.k_r;
                    if (std::hypot(spec.x - p.x, spec.y - p.y) > D || !inside(w.a, w.b, w.c, spec)) continue;
                    ++specular;
                    CHECK(in.count(w.triangle) == 1);
                }
            }
        }
    CHECK(compared == 12 * rx.size());
    CHECK(listed > 10 * compared / 12);  // not trivially empty lists
    CHECK(specular > 100);
}

TEST_CASE("The wall index of a point source is the same on 1 and 2 threads", "[scenarios][gnss][speed]") {
    const Scenario sc = small_scenario(8.0);
    const auto scene = build_scene(sc);
    const ReceiverSet rs = place_receivers(sc, scene->grid, scene->origin, scene->joined.buildings);
    raytrace::Source src;
    src.kind = raytrace::Source::Kind::point;
    src.position = rs.positions[rs.positions.size() / 2] + Vec3{3.0, -2.0, 18.5};
    const double D = raytrace::TraceOptions{}.max_reflection_distance_m;
    const SteepIndex one(*scene->ray_scene, src, rs.positions, D, raytrace::RayScene::steep_walls_normal_z, 1);
    const SteepIndex two(*scene->ray_scene, src, rs.positions, D, raytrace::RayScene::steep_walls_normal_z, 2);
    REQUIRE(one.entries() == two.entries());
    REQUIRE(one.entries() > 1000);
    for (const Vec3& p : rs.positions) {
        const std::vector<std::uint32_t> a = candidates(one, p);
        REQUIRE(a == candidates(two, p));
        REQUIRE(std::is_sorted(a.begin(), a.end()));
        REQUIRE(std::adjacent_find(a.begin(), a.end()) == a.end());
    }
}

TEST_CASE("The fast horizontal-distance test decides exactly as std::hypot does", "[scenarios][gnss][speed]") {
    using raytrace::internal::horizontally_beyond;
    std::mt19937_64 rng(20261225);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    std::size_t n = 0, boundary = 0;
    for (double d : {0.0, 1e-300, 1e-3, 1.0, 37.5, 500.0, 1e6, 1e200})
        for (int k = 0; k < 20000; ++k) {
            // Points around the circle of radius d, many within a few ulp of it (where the squared test cannot
            // decide), and far inside and outside.
            const double phi = 3.14159265358979 * unit(rng);
            double r = d * (1 + unit(rng) * (k % 3 == 0 ? 1e-15 : k % 3 == 1 ? 1e-9 : 0.5));
            if (k % 7 == 0) r = std::nextafter(d, k % 2 ? 1e308 : 0.0);
            const Vec3 a{1000.0 + r * std::cos(phi), -250.0 + r * std::sin(phi), 3.0}, b{1000.0, -250.0, -7.0};
            const bool ref = std::hypot(a.x - b.x, a.y - b.y) > d;
            REQUIRE(horizontally_beyond(a, b, d) == ref);
            const Vec3 c{r * std::cos(phi), r * std::sin(phi), 0}, o{0, 0, 0};
            REQUIRE(horizontally_beyond(c, o, d) == (std::hypot(c.x, c.y) > d));
            boundary += std::abs(std::hypot(c.x, c.y) / d - 1) < 1e-12;
            n += 2;
        }
    const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
    const Vec3 o{0, 0, 0};
    for (const Vec3& p : {Vec3{3, 4, 0}, Vec3{inf, 0, 0}, Vec3{nan, 1, 0}, Vec3{1e-200, 0, 0}, Vec3{1e300, 1e300, 0},
                          Vec3{0, 0, 5}})
        for (double d : {5.0, 0.0, -1.0, inf, nan, 1e-160, 1e160})
            CHECK(horizontally_beyond(p, o, d) == (std::hypot(p.x, p.y) > d));
    CHECK(n == 320000);
    CHECK(boundary > 10000);  // the hard cases were exercised
}

TEST_CASE("A plane wave's LOS path: the field stage's hoisted polarizations give the per-path bits",
          "[scenarios][gnss][speed]") {
    // Reference: the field launched along k_i by transmit_polarization, spread, and received by receive_polarization
    // (the definitions the field stage applies to every path), computed here per path.
    const std::vector<raytrace::Material> materials = {raytrace::material_by_name("medium_dry_ground")};
    for (auto pol : {raytrace::Source::Polarization::rhcp, raytrace::Source::Polarization::vertical,
                     raytrace::Source::Polarization::slant})
        for (const Vec3& dir : {Vec3{0.3, -0.2, 0.9}, Vec3{-0.7, 0.1, 0.08}, Vec3{0, 0, 1}}) {
            raytrace::Source src;
            src.direction_to_source = dir;
            src.range_m = 2.1e7;
            src.frequency_hz = 1575.42e6;
            src.polarization = pol;
            const raytrace::FieldStage stage(src, materials);
            raytrace::PathGeometry g;
            g.type = raytrace::PathType::los;
            g.length_m = g.direct_length_m = 2.1e7 - 12.5;
            g.departure = g.arrival = -normalized(dir);
            const raytrace::Path p = stage.evaluate(g);
            const auto e = raytrace::internal::field_of(raytrace::transmit_polarization(src, g.departure));
            const auto spread = stage.spreading_phase(g.length_m);
            const raytrace::internal::Field e_rx = e * spread;
            const raytrace::ReceivePolarization rp = raytrace::receive_polarization(src, g.arrival);
            const std::complex<double> co = raytrace::internal::received(rp.co, e_rx),
                                       cross = raytrace::internal::received(rp.cross, e_rx);
            CHECK(std::memcmp(&p.amplitude, &co, sizeof co) == 0);
            CHECK(std::memcmp(&p.amplitude_cross, &cross, sizeof cross) == 0);
            CHECK(std::abs(p.amplitude) > 0);
        }
}

TEST_CASE("The seeded noise keyed once per receiver and epoch is the per-sample deviate, bit for bit",
          "[scenarios][gnss][speed]") {
    std::mt19937_64 rng(7);
    std::size_t n = 0;
    for (int k = 0; k < 100000; ++k) {
        const std::uint64_t seed = k % 5 == 0 ? 0 : rng(), a = rng() % 200000, b = rng() % 288, c = rng() % 200;
        const double ref = seeded_normal(seed, a, b, c), fast = seeded_normal_of(seeded_key(seed, a, b), c);
        REQUIRE(std::memcmp(&ref, &fast, sizeof ref) == 0);
        REQUIRE(std::isfinite(ref));
        ++n;
    }
    CHECK(n == 100000);
    CHECK(seeded_normal(1, 2, 3, 4) != seeded_normal(1, 2, 3, 5));
    // Standard normal (the polar method): moments 0, 1, 0, 3 and the two-sided tails P(|x| > 1, 2, 3) =
    // 31.73 %, 4.55 %, 0.27 %, each within 5 standard errors over 400 000 draws keyed as the study keys them.
    const int m = 400000;
    double s1 = 0, s2 = 0, s3 = 0, s4 = 0;
    int t1 = 0, t2 = 0, t3 = 0;
    for (int j = 0; j < m; ++j) {
        const double x = seeded_normal_of(seeded_key(11, std::uint64_t(j / 40), 5), std::uint64_t(j % 40));
        s1 += x, s2 += x * x, s3 += x * x * x, s4 += x * x * x * x;
        t1 += std::fabs(x) > 1, t2 += std::fabs(x) > 2, t3 += std::fabs(x) > 3;
    }
    const double rm = std::sqrt(double(m));
    CHECK(std::fabs(s1 / m) < 5 / rm);
    CHECK(std::fabs(s2 / m - 1) < 5 * std::sqrt(2.0) / rm);
    CHECK(std::fabs(s3 / m) < 5 * std::sqrt(15.0) / rm);
    CHECK(std::fabs(s4 / m - 3) < 5 * std::sqrt(96.0) / rm);
    for (const auto& [count, p] : {std::pair{t1, 0.3173105}, std::pair{t2, 0.0455003}, std::pair{t3, 0.0026998}})
        CHECK(std::fabs(count / double(m) - p) < 5 * std::sqrt(p * (1 - p)) / rm);
}
