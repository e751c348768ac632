// Antenna patterns against their closed forms, the orientation convention, the transmit / receive vectors
// (matched reception, cross-polar partner, LHCP rejection of the patch), and the CSV / MSI readers (round trips and
// broken files).
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <filesystem>
#include <fstream>
#include <string>

#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/memory_budget.hpp"
#include "umbra/raytrace/antenna.hpp"

using namespace umbra;
using namespace umbra::raytrace;
using Complex = std::complex<double>;
namespace fs = std::filesystem;
using P = Source::Polarization;

namespace {

fs::path scratch(const std::string& name) {
    const fs::path dir = fs::path(UMBRA_BINARY_DIR) / "test_antenna" / name;
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

void write(const fs::path& p, const std::string& text) {
    std::ofstream out(p);
    out << text;
}

Vec3 direction(double theta_deg, double phi_deg) {
    const double t = theta_deg * rad_per_deg, p = phi_deg * rad_per_deg;
    return {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
}

/// Local-frame unit vector towards azimuth (clockwise from north) and elevation, degrees.
Vec3 az_el(double az_deg, double el_deg) {
    const double a = az_deg * rad_per_deg, e = el_deg * rad_per_deg;
    return {std::sin(a) * std::cos(e), std::cos(a) * std::cos(e), std::sin(e)};
}

Complex hdot(const CVec3& a, const CVec3& b) {   // a^H b
    return std::conj(a[0]) * b[0] + std::conj(a[1]) * b[1] + std::conj(a[2]) * b[2];
}
double norm2(const CVec3& a) { return std::real(hdot(a, a)); }

/// Unit RHCP / LHCP vectors of a wave travelling along k (tracer.hpp: (1, ∓j)/√2 in (h(k), v(k))).
CVec3 circular(const Vec3& k, bool right) {
    const Vec3 h = horizontal_polarization(k), v = vertical_polarization(k);
    const Complex s = right ? Complex(0, -1) : Complex(0, 1);
    const double r = std::sqrt(0.5);
    return {r * (h.x + s * v.x), r * (h.y + s * v.y), r * (h.z + s * v.z)};
}

/// ∫ G dΩ by the midpoint rule on a (θ, φ) grid.
double sphere_integral(const AntennaPattern& p, int n_theta, int n_phi) {
    double sum = 0;
    const double dt = pi / n_theta, dp = two_pi / n_phi;
    for (int i = 0; i < n_theta; ++i) {
        const double t = (i + 0.5) * dt;
        for (int j = 0; j < n_phi; ++j) sum += gain_of(p.field(t, (j + 0.5) * dp - pi)) * std::sin(t) * dt * dp;
    }
    return sum;
}

/// Cin(x) = ∫₀ˣ (1 − cos t)/t dt by its power series Σ (−1)^{k+1} x^{2k} / (2k·(2k)!) (Abramowitz & Stegun 5.2.16).
double cin_series(double x) {
    double sum = 0, term = 1;   // term = x^{2k}/(2k)!
    for (int k = 1; k < 60; ++k) {
        term *= x * x / ((2.0 * k - 1) * (2.0 * k));
        sum += (k % 2 ? 1 : -1) * term / (2.0 * k);
    }
    return sum;
}

}  // namespace

TEST_CASE("dipoles: closed forms, directivity, 4 pi over the sphere", "[raytrace][antenna][dipole]") {
    const auto s = short_dipole_pattern();
    const auto h = half_wave_dipole_pattern();
    for (double t : {1.0, 20.0, 45.0, 90.0, 133.0, 179.0})
        for (double p : {-170.0, 0.0, 77.0}) {
            const double th = t * rad_per_deg;
            CHECK(gain_of(s->field(th, p * rad_per_deg)) == Approx(1.5 * std::pow(std::sin(th), 2)).epsilon(1e-14));
            const double f = std::cos(pi / 2 * std::cos(th)) / std::sin(th);
            CHECK(gain_of(h->field(th, p * rad_per_deg)) == Approx(half_wave_dipole_directivity() * f * f).epsilon(1e-14));
            CHECK(std::abs(s->field(th, 0).phi) == 0.0);
        }
    // D = 4/Cin(2π) (Balanis eq. 4-91), Cin from its series: 1.6409 = 2.15 dBi.
    CHECK(half_wave_dipole_directivity() == Approx(4 / cin_series(two_pi)).epsilon(1e-12));
    CHECK(10 * std::log10(half_wave_dipole_directivity()) == Approx(2.15).margin(0.005));
    CHECK(sphere_integral(*s, 400, 8) == Approx(4 * pi).epsilon(1e-5));
    CHECK(sphere_integral(*h, 400, 8) == Approx(4 * pi).epsilon(1e-5));
}

TEST_CASE("TR 38.901 element: Table 7.3-1 and the polarization models of 7.3.2", "[raytrace][antenna][tr38901]") {
    // Closed-form anchors: 8 dBi at boresight, −3 dB at half the 65° beamwidth in either cut, 30 dB floors.
    CHECK(tr38901_gain_dbi(90, 0) == Approx(8));
    CHECK(tr38901_gain_dbi(90, 32.5) == Approx(5));
    CHECK(tr38901_gain_dbi(90, -32.5) == Approx(5));
    CHECK(tr38901_gain_dbi(90 + 32.5, 0) == Approx(5));
    CHECK(tr38901_gain_dbi(90 - 32.5, 32.5) == Approx(2));
    CHECK(tr38901_gain_dbi(90, 180) == Approx(-22));
    CHECK(tr38901_gain_dbi(0, 0) == Approx(8 - 12 * std::pow(90.0 / 65, 2)));   // the zenith: below SLA_V
    CHECK(tr38901_gain_dbi(180, 90) == Approx(-22));        // A_max caps the sum
    CHECK(tr38901_gain_dbi(90, 360 + 32.5) == Approx(5));   // φ wraps
    const auto m2 = tr38901_pattern(0, 2);
    for (double t : {10.0, 60.0, 90.0, 120.0, 170.0})
        for (double p : {-150.0, -30.0, 0.0, 45.0, 179.0}) {
            const double a = std::pow(10.0, (8 - std::min(-(-std::min(12 * std::pow((t - 90) / 65, 2), 30.0) -
                                                            std::min(12 * std::pow(p / 65, 2), 30.0)), 30.0)) / 10);
            const FarField f = m2->field(t * rad_per_deg, p * rad_per_deg);
            CHECK(gain_of(f) == Approx(a).epsilon(1e-12));
            CHECK(std::abs(f.phi) == 0.0);
            for (double zeta : {45.0, -45.0, 30.0}) {
                const double z = zeta * rad_per_deg;
                const FarField f2 = tr38901_pattern(zeta, 2)->field(t * rad_per_deg, p * rad_per_deg);
                CHECK(f2.theta.real() == Approx(std::sqrt(a) * std::cos(z)).epsilon(1e-12));
                CHECK(f2.phi.real() == Approx(std::sqrt(a) * std::sin(z)).epsilon(1e-12));
                // Model 1, eq. (7.3-3): ψ from the slant and the direction; the gain is the element's.
                const double th = t * rad_per_deg, ph = p * rad_per_deg;
                const double n = std::sqrt(1 - std::pow(std::cos(z) * std::cos(th) - std::sin(z) * std::sin(ph) * std::sin(th), 2));
                const double cpsi = (std::cos(z) * std::sin(th) + std::sin(z) * std::sin(ph) * std::cos(th)) / n;
                const double spsi = std::sin(z) * std::cos(ph) / n;
                const FarField f1 = tr38901_pattern(zeta, 1)->field(th, ph);
                CHECK(f1.theta.real() == Approx(std::sqrt(a) * cpsi).epsilon(1e-12).margin(1e-14));
                CHECK(f1.phi.real() == Approx(std::sqrt(a) * spsi).epsilon(1e-12).margin(1e-14));
                CHECK(gain_of(f1) == Approx(a).epsilon(1e-12));
            }
        }
    CHECK_THROWS_WITH(tr38901_pattern(0, 3), Catch::Contains("polarization model 3 is not 1 or 2"));
}

TEST_CASE("orientation: azimuth clockwise from north, downtilt, roll", "[raytrace][antenna][orientation]") {
    // The 38.901 element's maximum follows the boresight: azimuth 0 → north, 90 → east, tilt 10 → 10° down.
    for (double az : {0.0, 90.0, 200.0}) {
        const Antenna a(tr38901_pattern(), {az, 0, 0});
        CHECK(10 * std::log10(a.gain(az_el(az, 0))) == Approx(8).epsilon(1e-12));
        CHECK(10 * std::log10(a.gain(az_el(az + 32.5, 0))) == Approx(5).epsilon(1e-12));
        CHECK(10 * std::log10(a.gain(az_el(az - 32.5, 0))) == Approx(5).epsilon(1e-12));
        const Vec3 x = a.axis(0), b = az_el(az, 0);
        CHECK(norm(x - b) < 1e-15);
    }
    const Antenna tilted(tr38901_pattern(), {0, 10, 0});
    CHECK(10 * std::log10(tilted.gain(az_el(0, -10))) == Approx(8).epsilon(1e-12));
    CHECK(10 * std::log10(tilted.gain(az_el(0, -10 + 32.5))) == Approx(5).epsilon(1e-12));
    CHECK(10 * std::log10(tilted.gain(az_el(0, 0))) == Approx(8 - 12 * std::pow(10.0 / 65, 2)).epsilon(1e-12));
    // A vertical dipole radiates along v(k) (up to sign), a rolled one (roll 90°, boresight east: axis along −y)
    // horizontally, with its null north and south.
    const Antenna vertical(short_dipole_pattern(), {90, 0, 0});
    const Antenna horizontal(short_dipole_pattern(), {90, 0, 90});
    CHECK(norm(horizontal.axis(2) - Vec3{0, -1, 0}) < 1e-15);
    for (double az : {30.0, 90.0, 250.0}) {
        const Vec3 k = az_el(az, 20);
        const CVec3 f = vertical.transmit_vector(k);
        const Vec3 v = vertical_polarization(k);
        CHECK(std::abs(std::abs(f[0] * v.x + f[1] * v.y + f[2] * v.z) - std::sqrt(1.5) * std::cos(20 * rad_per_deg)) <
              1e-14);
        CHECK(norm2(f) == Approx(1.5 * std::pow(std::cos(20 * rad_per_deg), 2)).epsilon(1e-14));
    }
    const CVec3 east = horizontal.transmit_vector({1, 0, 0});
    const Vec3 h = horizontal_polarization({1, 0, 0});
    CHECK(std::abs(std::abs(east[0] * h.x + east[1] * h.y + east[2] * h.z) - std::sqrt(1.5)) < 1e-14);
    CHECK(horizontal.gain({0, 1, 0}) < 1e-30);
    // GNSS patch, boresight up: the maximum is at the zenith; tilted 20° towards the east, it is 20° off the zenith.
    const Antenna patch(gnss_patch_pattern(), {});
    const Antenna leaning(gnss_patch_pattern(), {90, 20, 0});
    const double g_zenith = std::pow(10.0, 0.5) * (1 + std::pow(10.0, -gnss_patch_xpd_db(90) / 10));
    CHECK(patch.gain({0, 0, 1}) == Approx(g_zenith).epsilon(1e-12));
    CHECK(leaning.gain(az_el(90, 70)) == Approx(g_zenith).epsilon(1e-12));
}

TEST_CASE("isotropic antennas are the tracer's polarization vectors, bit for bit", "[raytrace][antenna][isotropic]") {
    for (P p : {P::vertical, P::horizontal, P::slant, P::rhcp, P::lhcp}) {
        const Antenna a = Antenna::isotropic(p);
        for (const Vec3& k : {Vec3{1, 0, 0}, normalized(Vec3{0.3, -0.4, 0.8}), Vec3{0, 0, -1}}) {
            CHECK(a.transmit_vector(k) == polarization_vector(p, k));
            CHECK(a.receive_vector(k) == polarization_vector(p, k));
            CHECK(a.receive_cross_vector(k) == orthogonal_polarization_vector(p, k));
        }
        const Jones j = jones_of(p);
        const CVec3 x = polarization_vector(p, {1, 0, 0});
        CHECK(j.h == x[1]);
        CHECK(j.v == x[2]);
    }
}

TEST_CASE("receive vectors: matched, conjugate of the pattern, cross-polar partner", "[raytrace][antenna][receive]") {
    const Antenna a(tr38901_pattern(45, 1), {30, 5, 10});
    const Antenna b(gnss_patch_pattern(), {0, 15, -20});
    for (const Antenna* ant : {&a, &b})
        for (const Vec3& k : {normalized(Vec3{0.3, -0.4, 0.8}), normalized(Vec3{-1, 0.2, -0.1}), Vec3{0, 0, -1}}) {
            const CVec3 j = ant->receive_vector(k), jx = ant->receive_cross_vector(k);
            const CVec3 f = ant->transmit_vector(-k);
            for (int i = 0; i < 3; ++i) CHECK(std::abs(j[i] - std::conj(f[i])) == 0.0);
            CHECK(norm2(j) == Approx(ant->gain(-k)).epsilon(1e-12));
            CHECK(norm2(jx) == Approx(norm2(j)).epsilon(1e-12));
            CHECK(std::abs(hdot(jx, j)) < 1e-12 * norm2(j));
            // Transverse to the ray: both live in the (h, v) plane of k.
            CHECK(std::abs(j[0] * k.x + j[1] * k.y + j[2] * k.z) < 1e-12 * std::sqrt(norm2(j)));
            // |co|² + |cross|² = G |E|² for any transverse wave.
            const CVec3 e = circular(k, true);
            CHECK(std::norm(hdot(j, e)) + std::norm(hdot(jx, e)) == Approx(ant->gain(-k)).epsilon(1e-12));
        }
}

TEST_CASE("GNSS patch: RHCP gain curve, axial ratio, LHCP rejected by the XPD", "[raytrace][antenna][gnss_patch]") {
    const Antenna patch(gnss_patch_pattern(), {});
    CHECK(gnss_patch_rhcp_gain_dbi(90) == Approx(5));
    CHECK(gnss_patch_rhcp_gain_dbi(0) == Approx(-5));
    CHECK(gnss_patch_rhcp_gain_dbi(-90) == Approx(-25));
    CHECK(gnss_patch_axial_ratio_db(90) == Approx(0.5));
    CHECK(gnss_patch_axial_ratio_db(0) == Approx(6));
    for (double el : {89.0, 60.0, 30.0, 10.0, 0.5, -20.0, -60.0}) {
        for (double az : {0.0, 123.0, 271.0}) {
            const Vec3 d = az_el(az, el);       // towards the satellite (or the reflection point)
            const Vec3 k = -d;                  // the wave's propagation direction
            const CVec3 j = patch.receive_vector(k);
            const double g_r = std::pow(10.0, gnss_patch_rhcp_gain_dbi(el) / 10);
            const double r = std::pow(10.0, gnss_patch_axial_ratio_db(el) / 20);
            const double xpd = std::pow((r + 1) / (r - 1), 2);
            // A unit RHCP wave from d is received with G_R, a unit LHCP one with G_R/XPD.
            const double co_r = std::norm(hdot(j, circular(k, true)));
            const double co_l = std::norm(hdot(j, circular(k, false)));
            CHECK(co_r == Approx(g_r).epsilon(1e-12));
            CHECK(co_l == Approx(g_r / xpd).epsilon(1e-10));
            CHECK(10 * std::log10(co_r / co_l) == Approx(gnss_patch_xpd_db(el)).epsilon(1e-10));
            // Transmitting, the patch radiates RHCP along d with G_R.
            CHECK(std::norm(hdot(circular(d, true), patch.transmit_vector(d))) == Approx(g_r).epsilon(1e-12));
        }
    }
    // Continuous through the zenith: the field a hair off the zenith is the same whatever the azimuth.
    const CVec3 z1 = patch.transmit_vector(direction(1e-9, 0)), z2 = patch.transmit_vector(direction(1e-9, 137));
    for (int i = 0; i < 3; ++i) CHECK(std::abs(z1[i] - z2[i]) < 1e-8);
}

TEST_CASE("CSV patterns: round trip, bilinear interpolation, gain + phase form", "[raytrace][antenna][csv]") {
    const fs::path dir = scratch("csv");
    const auto patch = gnss_patch_pattern();
    write_pattern_csv((dir / "patch.csv").string(), *patch, 5, 10);
    const PatternGrid g = read_pattern_csv((dir / "patch.csv").string());
    REQUIRE(g.n_theta == 37);
    REQUIRE(g.n_phi == 36);
    const auto tab = grid_pattern(g);
    for (int i = 0; i <= 36; i += 3)
        for (int j = 0; j < 36; j += 5) {
            const double t = 5 * i * rad_per_deg, p = 10 * j * rad_per_deg;
            const FarField a = patch->field(t, p), b = tab->field(t, p);
            CHECK(std::abs(a.theta - b.theta) < 1e-14);   // 17 digits: the nodes read back (to rounding of θ/Δθ)
            CHECK(std::abs(a.phi - b.phi) < 1e-14);
        }
    // Between the nodes: bilinear on the components; φ = −5° is 355°, between 350° and 0°.
    const double t0 = 40 * rad_per_deg, t1 = 45 * rad_per_deg, p0 = 350 * rad_per_deg, p1 = 0;
    const FarField a = patch->field(t0, p0), b = patch->field(t0, p1), c = patch->field(t1, p0), d = patch->field(t1, p1);
    const FarField m = tab->field(42 * rad_per_deg, -5 * rad_per_deg);
    const double t = 0.4, u = 0.5;
    const Complex want = (1 - t) * ((1 - u) * a.theta + u * b.theta) + t * ((1 - u) * c.theta + u * d.theta);
    CHECK(std::abs(m.theta - want) < 1e-14);
    // Gain + phase: |F_θ|² = 3 dBi at phase 90°, no φ component.
    write(dir / "gain.csv",
          "# a 2 x 2 grid\ntheta_deg, phi_deg, gain_theta_dbi, phase_theta_deg, gain_phi_dbi, phase_phi_deg\n"
          "0,0,3,90,-inf,0\n0,180,3,90,-inf,0\n180,0,3,90,-inf,0\n180,180,3,90,-inf,0\n");
    const PatternGrid gg = read_pattern_csv((dir / "gain.csv").string());
    const FarField f = grid_pattern(gg)->field(1.0, 2.0);
    CHECK(std::norm(f.theta) == Approx(std::pow(10.0, 0.3)).epsilon(1e-12));
    CHECK(std::arg(f.theta) == Approx(pi / 2).epsilon(1e-12));
    CHECK(std::abs(f.phi) == 0.0);
}

TEST_CASE("CSV patterns: broken files name the file, line, value and what was expected", "[raytrace][antenna][csv]") {
    const fs::path dir = scratch("csv_broken");
    const std::string head = "theta_deg,phi_deg,e_theta_re,e_theta_im,e_phi_re,e_phi_im\n";
    const std::string good_rows = "0,0,1,0,0,0\n0,180,1,0,0,0\n180,0,1,0,0,0\n180,180,1,0,0,0\n";
    struct Case {
        const char* name;
        std::string text;
        std::string message;
    };
    const Case cases[] = {
        {"header", "theta,phi,a,b,c,d\n" + good_rows, "bad.csv:1: header \"theta,phi,a,b,c,d\" is not"},
        {"fields", head + "0,0,1,0,0\n", "bad.csv:2: 5 fields; expected 6"},
        {"number", head + "0,0,1,x,0,0\n", "bad.csv:2: e_theta_im = \"x\" is not a finite number"},
        {"theta", head + "190,0,1,0,0,0\n", "bad.csv:2: theta_deg = 190 is not in [0, 180]"},
        {"phi", head + "0,360,1,0,0,0\n", "bad.csv:2: phi_deg = 360 is not in [0, 360)"},
        {"repeat", head + good_rows + "0,0,1,0,0,0\n", "bad.csv:6: (theta_deg, phi_deg) = (0, 0) repeats line 2"},
        {"missing", head + "0,0,1,0,0,0\n0,180,1,0,0,0\n180,0,1,0,0,0\n",
         "bad.csv: the grid misses (theta_deg, phi_deg) = (180, 180)"},
        {"uneven", head + "0,0,1,0,0,0\n10,0,1,0,0,0\n180,0,1,0,0,0\n", "theta_deg values are not evenly spaced"},
        {"no_pole", head + "10,0,1,0,0,0\n180,0,1,0,0,0\n", "expected an even grid from 0 to 180"},
        {"empty", "# nothing\n", "bad.csv: no header line"},
    };
    for (const Case& c : cases) {
        INFO(c.name);
        const fs::path p = dir / "bad.csv";
        write(p, c.text);
        CHECK_THROWS_WITH(read_pattern_csv(p.string()), Catch::Contains(c.message));
    }
    CHECK_THROWS_AS(read_pattern_csv((dir / "absent.csv").string()), InputError);
}

TEST_CASE("pattern files are sized against --max-memory before they are read", "[raytrace][antenna][memory]") {
    // The text first (before any line is read): a 5 x 10 degree grid file under a 16 KiB budget. Then the grid: a
    // file of 1,001 rows whose axes span 2 x 1,000 nodes (80,000 bytes of grid) passes the text's estimate under a
    // 40,000-byte budget and is refused at the grid, before its allocation. Under the default both read as far as
    // their content allows.
    const fs::path dir = scratch("csv_memory");
    auto error_of = [&](const std::string& path, std::uint64_t limit) {
        umbra::set_memory_limit(limit);
        std::string e;
        try {
            read_pattern_csv(path);
        } catch (const InputError& x) {
            e = x.what();
        }
        umbra::set_memory_limit(0);
        return e;
    };
    const std::string patch = (dir / "patch.csv").string();
    write_pattern_csv(patch, *gnss_patch_pattern(), 5, 10);
    CHECK_THAT(error_of(patch, 16384), Catch::Contains(patch + ": reading the antenna pattern (CSV)") &&
                                           Catch::Contains("the limit is 16384 bytes (--max-memory)"));
    CHECK(error_of(patch, 0).empty());
    std::string text = "theta_deg,phi_deg,e_theta_re,e_theta_im,e_phi_re,e_phi_im\n180,0,1,0,0,0\n";
    for (int j = 0; j < 1000; ++j) text += "0," + std::to_string(j * 0.36).substr(0, 6) + ",1,0,0,0\n";
    const std::string sparse = (dir / "sparse.csv").string();
    write(sparse, text);
    REQUIRE(0.75 * double(fs::file_size(sparse)) < 40000);
    CHECK_THAT(error_of(sparse, 40000), Catch::Contains(sparse + ": the pattern grid of 2 x 1000 nodes would need"));
    CHECK_THAT(error_of(sparse, 0), Catch::Contains("the grid misses (theta_deg, phi_deg) = (180, 0.35"));
}

TEST_CASE("MSI patterns: round trip, dBd, the two cuts reproduced, one value at the poles", "[raytrace][antenna][msi]") {
    const fs::path dir = scratch("msi");
    MsiPattern m;
    m.name = "sector 65";
    m.frequency_mhz = 3500;
    m.gain_dbi = 17.5;
    m.polarization_text = "+45";
    // Cuts of the 38.901 element (horizontal clockwise, vertical 0 = front horizon, 90 = down), 0 dB at boresight.
    for (int a = 0; a < 360; ++a) {
        m.horizontal.push_back({double(a), 8 - tr38901_gain_dbi(90, -a)});
        // 0..90: below the front horizon (θ′ = 90 + a); 90..270: the back (θ′ = 270 − a, φ′ = 180); 270..360: above
        // the front horizon (θ′ = a − 270).
        const double att = a <= 90 ? 8 - tr38901_gain_dbi(90 + a, 0)
                           : a < 270 ? 8 - tr38901_gain_dbi(270 - a, 180) : 8 - tr38901_gain_dbi(a - 270, 0);
        m.vertical.push_back({double(a), att});
    }
    write_msi((dir / "sector.msi").string(), m);
    const MsiPattern r = read_msi((dir / "sector.msi").string());
    CHECK(r.name == "sector 65");
    CHECK(r.frequency_mhz == 3500);
    CHECK(r.gain_dbi == 17.5);
    CHECK(r.horizontal == m.horizontal);
    CHECK(r.vertical == m.vertical);
    P pol = P::vertical;
    REQUIRE(msi_polarization(r.polarization_text, pol));
    CHECK(pol == P::slant);
    const auto pat = msi_pattern(r, pol);
    // Horizontal cut at e = 0 (the cuts agree at 0° and 180°), vertical cut at φ′ = 0 and 180°, between samples linear.
    for (double phi : {-150.0, -40.5, 0.0, 12.25, 90.0, 180.0}) {
        const double h = msi_attenuation_db(r, 0, phi);
        CHECK(h == Approx(8 - tr38901_gain_dbi(90, phi)).margin(0.05));
        CHECK(gain_of(pat->field(pi / 2, phi * rad_per_deg)) == Approx(std::pow(10.0, (17.5 - h) / 10)).epsilon(1e-12));
    }
    for (int a = 0; a < 360; a += 7) {
        const double e = a <= 180 ? -double(a) : 360.0 - a;
        if (a > 90 && a < 270) continue;   // the back half: checked at φ′ = 180°
        CHECK(msi_attenuation_db(r, e, 0) == Approx(r.vertical[std::size_t(a)].second).margin(1e-12));
    }
    CHECK(msi_attenuation_db(r, 30, 180) == Approx(r.vertical[210].second).margin(1e-12));
    CHECK(msi_attenuation_db(r, 90, 0) == Approx(msi_attenuation_db(r, 90, 77)).margin(1e-12));
    CHECK(msi_attenuation_db(r, -90, 33) == Approx(r.vertical[90].second).margin(1e-12));
    // Polarization: +45 is the tracer's slant, (h + v)/√2 of a ray leaving the antenna.
    const Antenna ant(pat, {90, 0, 0});
    const CVec3 f = ant.transmit_vector({1, 0, 0});
    const CVec3 s = polarization_vector(P::slant, {1, 0, 0});
    CHECK(std::abs(hdot(s, f)) == Approx(std::sqrt(ant.gain({1, 0, 0}))).epsilon(1e-12));
    // GAIN without a unit is dBd.
    write(dir / "dbd.msi", "NAME x\nGAIN 10\nHORIZONTAL 2\n0 0\n180 20\nVERTICAL 2\n0 0\n180 20\n");
    CHECK(read_msi((dir / "dbd.msi").string()).gain_dbi == Approx(12.15));
}

TEST_CASE("MSI patterns: broken files name the file, line, value and what was expected", "[raytrace][antenna][msi]") {
    const fs::path dir = scratch("msi_broken");
    struct Case {
        const char* name;
        std::string text;
        std::string message;
    };
    const std::string cuts = "HORIZONTAL 2\n0 0\n180 20\nVERTICAL 2\n0 0\n180 20\n";
    const Case cases[] = {
        {"no_gain", "NAME a\n" + cuts, "bad.msi: no GAIN line"},
        {"gain_unit", "NAME a\nGAIN 10 dB\n" + cuts, "bad.msi:2: GAIN \"10 dB\": expected a number, then dBd or dBi"},
        {"short", "NAME a\nGAIN 1 dBi\nHORIZONTAL 3\n0 0\n180 20\n", "HORIZONTAL 3\n0 0\n180 20\n"},
        {"order", "NAME a\nGAIN 1 dBi\nHORIZONTAL 2\n10 0\n5 20\n", "bad.msi:5: HORIZONTAL angle 5 does not follow 10"},
        {"value", "NAME a\nGAIN 1 dBi\nHORIZONTAL 2\n0 zero\n", "bad.msi:4: HORIZONTAL sample \"0 zero\" is not"},
        {"angle", "NAME a\nGAIN 1 dBi\nHORIZONTAL 1\n360 0\n", "bad.msi:4: HORIZONTAL angle 360 is not in [0, 360)"},
        {"count", "NAME a\nGAIN 1 dBi\nHORIZONTAL many\n", "bad.msi:3: HORIZONTAL \"many\": expected the number"},
        {"no_vertical", "NAME a\nGAIN 1 dBi\nHORIZONTAL 1\n0 0\n", "bad.msi: no VERTICAL section"},
        {"twice", "NAME a\nGAIN 1 dBi\n" + cuts + "HORIZONTAL 1\n0 0\n", "bad.msi:9: HORIZONTAL appears twice"},
        {"frequency", "NAME a\nFREQUENCY -3\nGAIN 1\n" + cuts, "bad.msi:2: FREQUENCY \"-3\": expected a frequency > 0"},
    };
    for (const Case& c : cases) {
        INFO(c.name);
        const fs::path p = dir / "bad.msi";
        write(p, c.text);
        if (std::string(c.name) == "short")
            CHECK_THROWS_WITH(read_msi(p.string()), Catch::Contains("bad.msi:5: HORIZONTAL ends 1 samples short"));
        else
            CHECK_THROWS_WITH(read_msi(p.string()), Catch::Contains(c.message));
    }
    Source::Polarization pol;
    CHECK_FALSE(msi_polarization("dual", pol));
    CHECK_FALSE(msi_polarization("", pol));
}
