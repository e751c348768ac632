// geo: TLE parsing and SGP4/SDP4 against Vallado's verification set (tests/data/sgp4-verification, SOURCE.txt).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"
#include "umbra/geo/look_angles.hpp"
#include "umbra/geo/sgp4.hpp"

using namespace umbra;
using Catch::Matchers::Contains;

namespace {

const std::string k_ver_dir = std::string(UMBRA_TEST_DATA_DIR) + "/sgp4-verification";

struct VerCase {
    geo::Tle tle;
    double start_min, stop_min, step_min;
};

// SGP4-VER.TLE: '#' comments, then line 1 and line 2, line 2 followed by start/stop/step minutes.
std::vector<VerCase> read_verification_cases() {
    std::ifstream in(k_ver_dir + "/SGP4-VER.TLE");
    REQUIRE(in);
    std::vector<VerCase> cases;
    std::string l, l1;
    int n = 0, l1_line = 0;
    while (std::getline(in, l)) {
        ++n;
        if (l.empty() || l[0] == '#') continue;
        if (l[0] == '1') {
            l1 = l;
            l1_line = n;
            continue;
        }
        REQUIRE(l[0] == '2');
        VerCase c;
        c.tle = geo::parse_tle(l1, l.substr(0, 69), "", "SGP4-VER.TLE", l1_line);
        std::istringstream extra(l.substr(69));
        REQUIRE(static_cast<bool>(extra >> c.start_min >> c.stop_min >> c.step_min));
        cases.push_back(c);
    }
    return cases;
}

struct RefPoint {
    double t, r[3], v[3];
};
struct RefCase {
    int satnum;
    std::vector<RefPoint> points;
};

// tcppver.out: "<satnum> xx" then one line per time: tsince x y z vx vy vz [elements, date].
std::vector<RefCase> read_reference() {
    std::ifstream in(k_ver_dir + "/tcppver.out");
    REQUIRE(in);
    std::vector<RefCase> out;
    std::string l;
    while (std::getline(in, l)) {
        if (l.find("xx") != std::string::npos) {
            out.push_back(RefCase{std::atoi(l.c_str()), {}});
            continue;
        }
        std::istringstream s(l);
        RefPoint p;
        if (s >> p.t >> p.r[0] >> p.r[1] >> p.r[2] >> p.v[0] >> p.v[1] >> p.v[2]) out.back().points.push_back(p);
    }
    return out;
}

// Vallado's testcpp loop: t = 0 first, then start..stop by step (the last step clipped to stop), stopping at the
// first error.
std::vector<double> verification_times(const VerCase& c) {
    std::vector<double> ts{0.0};
    double t = c.start_min;
    if (std::fabs(t) > 1.0e-8) t -= c.step_min;
    while (t < c.stop_min) {
        t += c.step_min;
        if (t > c.stop_min) t = c.stop_min;
        ts.push_back(t);
    }
    return ts;
}

}  // namespace

TEST_CASE("TLE fields, implied exponents, alternate formatting and checksums", "[geo][tle]") {
    const std::string l1 = "1 00005U 58002B   00179.78495062  .00000023  00000-0  28098-4 0  4753";
    const std::string l2 = "2 00005  34.2682 348.7242 1859667 331.7664  19.3264 10.82419157413667";
    const auto t = geo::parse_tle(l1, l2, "VANGUARD 1");
    CHECK(t.name == "VANGUARD 1");
    CHECK(t.satnum == 5);
    CHECK(t.intl_designator == "58002B");
    CHECK(t.epoch_year == 2000);
    CHECK(t.epoch_day == Approx(179.78495062));
    CHECK(geo::format_iso8601(t.epoch, 3) == "2000-06-27T18:50:19.734Z");
    CHECK(t.bstar_per_earth_radius == Approx(0.28098e-4));
    CHECK(t.eccentricity == Approx(0.1859667));
    CHECK(t.mean_motion_rev_per_day == Approx(10.82419157));
    CHECK(t.revolution_number == 41366);
    CHECK(t.checksum_ok[0]);
    CHECK(t.checksum_ok[1]);

    SECTION("alternate formatting: '+' signs, zero padding, negative implied exponents") {
        const std::string a1 = "1 00005U 58002B   00179.78495062 +.00000023 +00000+0 -28098-4 0  4753";
        const auto u = geo::parse_tle(a1, l2);
        CHECK(u.bstar_per_earth_radius == Approx(-0.28098e-4));
        CHECK(u.nddot_rev_per_day3 == 0.0);
        CHECK(u.ndot_rev_per_day2 == Approx(0.00000023));
        CHECK(u.checksum_ok[0]);  // '+' counts 0 and '-' counts 1: the edit keeps the sum
        std::string stale = l1;
        stale[68] = '4';  // wrong checksum: recorded ...
        const auto w = geo::parse_tle(stale, l2);
        CHECK_FALSE(w.checksum_ok[0]);
        CHECK(w.checksum_ok[1]);
        geo::TleParseOptions strict;
        strict.reject_bad_checksum = true;  // ... or rejected
        CHECK_THROWS_WITH(geo::parse_tle(stale, l2, "", "x.tle", 7, strict),
                          Contains("x.tle:7") && Contains("checksum"));
    }
    SECTION("malformed fields are named with file and line") {
        std::string bad2 = l2;
        bad2.replace(8, 8, "  34.2x8");
        CHECK_THROWS_WITH(geo::parse_tle(l1, bad2, "", "sats.tle", 10),
                          Contains("sats.tle:11") && Contains("inclination") && Contains("34.2x8"));
        std::string bad1 = l1;
        bad1.replace(53, 8, " 2809Q-4");
        CHECK_THROWS_WITH(geo::parse_tle(bad1, l2, "", "sats.tle", 10), Contains("sats.tle:10") && Contains("B*"));
        CHECK_THROWS_WITH(geo::parse_tle(l1, "2 00006" + l2.substr(7), "", "s.tle", 1),
                          Contains("s.tle:2") && Contains("differs from line 1"));
        CHECK_THROWS_WITH(geo::parse_tle(l1.substr(0, 40), l2, "", "s.tle", 1), Contains("at least 61"));
    }
    SECTION("three-line text with titles and comments") {
        const auto v = geo::parse_tle_text("# comment\nVANGUARD 1\n" + l1 + "\n" + l2 + "\n\n" + l1 + "\r\n" + l2 +
                                               "\r\n",
                                           "mem");
        REQUIRE(v.size() == 2);
        CHECK(v[0].name == "VANGUARD 1");
        CHECK(v[1].name.empty());
        CHECK_THROWS_WITH(geo::parse_tle_text("A\n" + l1 + "\n", "mem"), Contains("mem:3") && Contains("line 2"));
    }
}

TEST_CASE("SGP4/SDP4 reproduces Vallado's verification output (tcppver.out)", "[geo][sgp4][verification]") {
    const auto cases = read_verification_cases();
    const auto refs = read_reference();
    REQUIRE(cases.size() == 33);
    REQUIRE(refs.size() == 33);

    double max_near_r = 0, max_deep_r = 0, max_v = 0;
    for (std::size_t k = 0; k < cases.size(); ++k) {
        const VerCase& c = cases[k];
        const RefCase& ref = refs[k];
        INFO("satellite " << c.tle.satnum);
        REQUIRE(ref.satnum == c.tle.satnum);
        const geo::Sgp4 sgp4(c.tle);
        if (sgp4.init_error() != geo::Sgp4Error::none) {
            // testcpp writes the t = 0 line even when initialisation fails, with the vectors left over from the
            // previous satellite (33334: its line repeats 33333's last state). Nothing else follows.
            std::printf("  sat %5d %s  initialisation fails with error %d (%s); reference: 1 stale line\n",
                        c.tle.satnum, sgp4.deep_space() ? "SDP4" : "SGP4", static_cast<int>(sgp4.init_error()),
                        geo::sgp4_error_text(sgp4.init_error()));
            REQUIRE(k > 0);
            REQUIRE(ref.points.size() == 1);
            const RefPoint& prev = refs[k - 1].points.back();
            for (int j = 0; j < 3; ++j) CHECK(ref.points[0].r[j] == prev.r[j]);
            continue;
        }

        const auto times = verification_times(c);
        std::size_t n_ok = 0;
        geo::Sgp4Error stop_error = geo::Sgp4Error::none;
        double stop_time = 0, case_max_r = 0, case_max_v = 0;
        for (std::size_t i = 0; i < times.size(); ++i) {
            const auto s = sgp4.propagate_minutes(times[i]);
            if (s.error != geo::Sgp4Error::none && i > 0) {  // t = 0 is always written by testcpp
                stop_error = s.error;
                stop_time = times[i];
                break;
            }
            REQUIRE(n_ok < ref.points.size());
            const RefPoint& p = ref.points[n_ok];
            REQUIRE(p.t == Approx(times[i]).margin(1e-6));
            const double dr = std::hypot(std::hypot(s.position_km.x - p.r[0], s.position_km.y - p.r[1]),
                                         s.position_km.z - p.r[2]);
            const double dv = std::hypot(std::hypot(s.velocity_km_s.x - p.v[0], s.velocity_km_s.y - p.v[1]),
                                         s.velocity_km_s.z - p.v[2]);
            case_max_r = std::max(case_max_r, dr);
            case_max_v = std::max(case_max_v, dv);
            ++n_ok;
        }
        // Same number of states as the reference: the cases that end in an error end at the same time.
        CHECK(n_ok == ref.points.size());
        std::printf("  sat %5d %s  %4zu states  max |dr| = %.2e km  max |dv| = %.2e km/s%s%s", c.tle.satnum,
                    sgp4.deep_space() ? "SDP4" : "SGP4", n_ok, case_max_r, case_max_v,
                    stop_error != geo::Sgp4Error::none ? "  stops at t = " : "", "");
        if (stop_error != geo::Sgp4Error::none)
            std::printf("%.4f min with error %d (%s)", stop_time, static_cast<int>(stop_error),
                        geo::sgp4_error_text(stop_error));
        std::printf("\n");
        (sgp4.deep_space() ? max_deep_r : max_near_r) = std::max(sgp4.deep_space() ? max_deep_r : max_near_r,
                                                                 case_max_r);
        max_v = std::max(max_v, case_max_v);

        // tcppver.out prints 1e-8 km and 1e-9 km/s, so ~9e-9 km (three rounded components) is agreement to the
        // last digit. Measured: ≤ 8.1e-9 km in every case except the second 20413 run (t = 1.844e6 min,
        // 3.5 years after epoch: 1.2e-7 km), ≤ 8.6e-10 km/s. The bounds sit just above these maxima.
        CHECK(case_max_r < 2e-7);
        CHECK(case_max_v < 2e-9);
    }
    std::printf("SGP4 verification: max |dr| near-Earth %.2e km, deep-space %.2e km, max |dv| %.2e km/s\n",
                max_near_r, max_deep_r, max_v);
}

TEST_CASE("Unusable element sets report an error code instead of failing", "[geo][sgp4]") {
    const std::string l1 = "1 00005U 58002B   00179.78495062  .00000023  00000-0  28098-4 0  4753";
    const std::string l2 = "2 00005  34.2682 348.7242 1859667 331.7664  19.3264  0.00000000413667";
    const geo::Sgp4 s(geo::parse_tle(l1, l2));
    CHECK(s.init_error() == geo::Sgp4Error::mean_motion);
    CHECK(s.propagate_minutes(10.0).error == geo::Sgp4Error::mean_motion);
    CHECK(std::string(geo::sgp4_error_text(geo::Sgp4Error::decayed)).find("decayed") != std::string::npos);
}

TEST_CASE("AFSPC operation mode stays close to the improved mode", "[geo][sgp4]") {
    // The modes differ only in the epoch sidereal time (deep-space resonance phase) and a node wrap, so
    // positions differ little; this guards the switch itself.
    double max_dr = 0;
    int max_sat = 0;
    for (const auto& c : read_verification_cases()) {
        const geo::Sgp4 i_mode(c.tle, geo::GravityModel::wgs72, geo::Sgp4OpsMode::improved);
        const geo::Sgp4 a_mode(c.tle, geo::GravityModel::wgs72, geo::Sgp4OpsMode::afspc);
        if (i_mode.init_error() != geo::Sgp4Error::none) continue;
        for (double t : verification_times(c)) {
            const auto a = a_mode.propagate_minutes(t), b = i_mode.propagate_minutes(t);
            if (a.error != geo::Sgp4Error::none || b.error != geo::Sgp4Error::none) break;
            if (norm(a.position_km - b.position_km) > max_dr) {
                max_dr = norm(a.position_km - b.position_km);
                max_sat = c.tle.satnum;
            }
        }
    }
    std::printf("AFSPC vs improved mode on the verification set: max |dr| = %.3e km (satellite %d)\n", max_dr,
                max_sat);
    CHECK(max_dr > 0.0);
    // Measured 0.96 km, for 23599 (7° inclination, Lyddane branch): the AFSPC node wrap shifts the mean
    // longitude by 2π·cos(i) — the behaviour that mode exists to reproduce.
    CHECK(max_dr < 1.5);
}

TEST_CASE("TEME to Earth-fixed rotation and look angles", "[geo][sgp4][look]") {
    // A rotation by GMST about z: at gmst = 90° the TEME x axis becomes −y.
    Vec3 r, v;
    geo::ecef_from_teme({7000, 0, 0}, {0, 7.5, 0}, umbra::pi / 2, r, v);
    CHECK(r.x == Approx(0).margin(1e-9));
    CHECK(r.y == Approx(-7000));
    CHECK(v.x == Approx(7.5 - 7.29211514670698e-5 * 7000));  // inertial minus ω × r

    // Straight overhead: el 90, range = height difference along the ellipsoid normal.
    const geo::GeodeticPoint site{51.0, -3.1, 50.0};
    const Vec3 above = geo::ecef_from_geodetic({51.0, -3.1, 20'200'000.0});
    const auto la = geo::look_angles(site, above);
    CHECK(la.el_deg == Approx(90.0).margin(1e-7));
    CHECK(la.range_m == Approx(20'200'000.0 - 50.0).margin(1e-3));
    // Due east on the horizon plane: az 90, el ~0 minus the drop of the horizon (flat ENU, so exactly 0).
    const geo::EnuFrame enu(site);
    const auto east = geo::look_angles(enu, enu.ecef_from_enu({1000.0, 0.0, 0.0}));
    CHECK(east.az_deg == Approx(90.0).margin(1e-9));
    CHECK(east.el_deg == Approx(0.0).margin(1e-9));
    CHECK(east.range_m == Approx(1000.0).margin(1e-6));
    // North-west at 45° elevation.
    const auto nw = geo::look_angles(enu, enu.ecef_from_enu({-100.0, 100.0, std::sqrt(2.0) * 100.0}));
    CHECK(nw.az_deg == Approx(315.0).margin(1e-9));
    CHECK(nw.el_deg == Approx(45.0).margin(1e-9));
}
