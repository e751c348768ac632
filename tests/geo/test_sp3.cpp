// geo: SP3-c/d precise orbits, written from the broadcast-derived content of broadcast_sp3.hpp as SP3-c; the
// Lagrange interpolator's accuracy is checked against the exact broadcast position at off-grid epochs.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <string>

#include "umbra/base/error.hpp"
#include "umbra/geo/rinex.hpp"
#include "umbra/geo/sp3.hpp"
#include "broadcast_sp3.hpp"

using namespace umbra;
using Catch::Matchers::Contains;

namespace {

const std::string k_gnss_dir = std::string(UMBRA_SHARED_DATA_DIR) + "/gnss-2012";

using geo::test::k_day_start_gps_s;

const geo::test::BroadcastSp3& derived() { return geo::test::broadcast_sp3(); }

Vec3 broadcast_at(const geo::KeplerEphemeris& rec, double gps_s) {
    return geo::kepler_satellite_ecef(rec, geo::GpsTime{1712, gps_s - 1712 * 604800.0});
}

}  // namespace

TEST_CASE("SP3-c written from broadcast orbits reads back", "[geo][sp3]") {
    const auto& d = derived();
    REQUIRE(d.sp3.satellites.size() >= 29);
    const std::string text = geo::format_sp3(d.sp3);
    const geo::Sp3 back = geo::parse_sp3(text, "derived.sp3");
    CHECK(back.version == 'c');
    CHECK(back.time_system == "GPS");
    CHECK(back.interval_s == 900.0);
    CHECK(back.coordinate_system == "WGS84");
    CHECK(back.agency == "UMBR");
    REQUIRE(back.satellites == d.sp3.satellites);
    REQUIRE(back.epoch_gps_s.size() == 97);
    for (std::size_t e = 0; e < 97; ++e) CHECK(std::fabs(back.epoch_gps_s[e] - d.sp3.epoch_gps_s[e]) < 1e-6);
    double worst = 0;
    for (std::size_t s = 0; s < back.satellites.size(); ++s)
        for (std::size_t e = 0; e < 97; ++e) worst = std::max(worst, norm(back.position_m[s][e] - d.sp3.position_m[s][e]));
    CHECK(worst < 0.9e-3);  // 1e-6 km resolution: each coordinate within 0.5 mm
    // The header's first epoch and the body agree; the second line carries week 1712, 259200 s.
    CHECK_THAT(text, Contains("#cP2012 10 31  0  0  0.00000000      97 ORBIT WGS84 BCT UMBR"));
    CHECK_THAT(text, Contains("## 1712 259200.00000000   900.00000000 56231 0.0000000000000"));
}

TEST_CASE("SP3 Lagrange interpolation reproduces the broadcast orbit to < 1 cm off the grid", "[geo][sp3][interp]") {
    const auto& d = derived();
    const geo::Sp3 sp3 = geo::parse_sp3(geo::format_sp3(d.sp3), "derived.sp3");  // through the text (mm rounding)
    for (int points : {9, 10, 11}) {
        double worst = 0, worst_edge = 0;
        int n = 0;
        // Off-grid epochs every 7 min 13 s over the whole day (centred windows away from the ends).
        for (double t = k_day_start_gps_s + 1.0; t < k_day_start_gps_s + 86400.0; t += 433.0) {
            const bool edge = t < k_day_start_gps_s + 900.0 * (points / 2) ||
                              t > k_day_start_gps_s + 86400.0 - 900.0 * (points / 2);
            for (std::size_t s = 0; s < sp3.satellites.size(); ++s) {
                const auto p = geo::sp3_position_gps(sp3, s, t, points);
                REQUIRE(p);
                const double err = norm(*p - broadcast_at(*d.record[s], t));
                (edge ? worst_edge : worst) = std::max(edge ? worst_edge : worst, err);
                ++n;
            }
        }
        std::printf("SP3 %2d-point Lagrange vs broadcast: %d samples, max %.3f mm (centred), %.3f mm (at the ends)\n",
                    points, n, worst * 1e3, worst_edge * 1e3);
        // Measured (positions rounded to 1 mm in the text): centred 3.6 / 1.0 / 0.9 mm for 9 / 10 / 11 points;
        // within half a window of the file's ends the window cannot be centred: 86 / 24 / 12 mm there.
        INFO(points << " points");
        CHECK(worst < 0.01);
    }
}

TEST_CASE("SP3 interpolation: grid epochs, time scales, span and gaps", "[geo][sp3]") {
    const auto& d = derived();
    const geo::Sp3 sp3 = geo::parse_sp3(geo::format_sp3(d.sp3), "derived.sp3");
    SECTION("on grid epochs the interpolant returns the tabulated value") {
        const auto p = geo::sp3_position_gps(sp3, 3, k_day_start_gps_s + 900.0 * 40);
        REQUIRE(p);
        CHECK(norm(*p - sp3.position_m[3][40]) < 1e-6);
    }
    SECTION("UtcTime queries are GPS − 16 s") {
        const double t = k_day_start_gps_s + 12345.0;
        const auto a = geo::sp3_position_gps(sp3, 0, t);
        const auto b = geo::sp3_position(sp3, 0, geo::utc_from_gps(geo::GpsTime{1712, t - 1712 * 604800.0}));
        REQUIRE(a);
        REQUIRE(b);
        CHECK(norm(*a - *b) < 1e-6);
    }
    SECTION("outside the tabulated span there is no position") {
        CHECK_FALSE(geo::sp3_position_gps(sp3, 0, k_day_start_gps_s - 1.0));
        CHECK_FALSE(geo::sp3_position_gps(sp3, 0, k_day_start_gps_s + 86400.0 + 1.0));
        CHECK(geo::sp3_position_gps(sp3, 0, k_day_start_gps_s + 86400.0));
    }
    SECTION("a gap shifts the window; a long gap gives no position") {
        geo::Sp3 g = sp3;
        g.valid[0][48] = 0;  // one missing epoch at noon
        const double t_near = k_day_start_gps_s + 900.0 * 44 + 100.0;  // 4 intervals before the gap
        const auto p = geo::sp3_position_gps(g, 0, t_near, 9);
        REQUIRE(p);
        CHECK(norm(*p - broadcast_at(*d.record[0], t_near)) < 0.05);  // an off-centre window: still a few cm at most
        CHECK_FALSE(geo::sp3_position_gps(g, 0, k_day_start_gps_s + 900.0 * 48 - 100.0));  // the gap itself
        CHECK(geo::sp3_position_gps(g, 1, k_day_start_gps_s + 900.0 * 48 - 100.0));          // other satellites
    }
}

TEST_CASE("SP3 time systems and SP3-d satellite lists", "[geo][sp3]") {
    const char* body =
        "*  2012 10 31  0  0  0.00000000\n"
        "PG01 -11044.805800 -10475.672350  21929.418200    189.163300\n"
        "PG02  15000.000000  10000.000000  15000.000000 999999.999999\n"
        "*  2012 10 31  0 15  0.00000000\n"
        "PG01 -11000.000000 -10400.000000  22000.000000    189.163300\n"
        "PG02      0.000000      0.000000      0.000000 999999.999999\n"
        "EOF\n";
    auto file = [&](const std::string& version, const std::string& system) {
        return "#" + version + "P2012 10 31  0  0  0.00000000       2 ORBIT IGS08 FIT  IGS\n"
               "## 1712 259200.00000000   900.00000000 56231 0.0000000000000\n"
               "+    2   G01G02  0  0  0  0  0  0  0  0  0  0  0  0  0  0  0\n"
               "++         2  2  0  0  0  0  0  0  0  0  0  0  0  0  0  0  0\n"
               "%c G  cc " + system + " ccc cccc cccc cccc cccc ccccc ccccc ccccc ccccc\n"
               "/* comment\n" + std::string(body);
    };
    const geo::Sp3 gps = geo::parse_sp3(file("c", "GPS"), "gps.sp3");
    REQUIRE(gps.satellites.size() == 2);
    CHECK(gps.valid[1][0] == 1);
    CHECK(gps.valid[1][1] == 0);  // zeros: no position
    CHECK(gps.position_m[0][0].x == Approx(-11044805.8));
    const geo::Sp3 utc = geo::parse_sp3(file("d", "UTC"), "utc.sp3");
    CHECK(utc.version == 'd');
    CHECK(utc.epoch_gps_s[0] - gps.epoch_gps_s[0] == 16.0);  // a UTC label is 16 s later in GPS time (2012)
    const geo::Sp3 bdt = geo::parse_sp3(file("c", "BDT"), "bdt.sp3");
    CHECK(bdt.epoch_gps_s[0] - gps.epoch_gps_s[0] == 14.0);
    const geo::Sp3 glo = geo::parse_sp3(file("c", "GLO"), "glo.sp3");
    CHECK(glo.epoch_gps_s[0] - gps.epoch_gps_s[0] == Approx(16.0 - 3 * 3600.0));

    SECTION("named broken inputs: file, line, field and text") {
        auto broken = [&](const std::string& from, const std::string& to) {
            std::string t = file("c", "GPS");
            const auto p = t.find(from);
            REQUIRE(p != std::string::npos);
            t.replace(p, from.size(), to);
            return t;
        };
        CHECK_THROWS_AS(geo::parse_sp3(broken("-10475.672350", "-10475.6X2350"), "x.sp3"), InputError);
        CHECK_THROWS_WITH(geo::parse_sp3(broken("-10475.672350", "-10475.6X2350"), "x.sp3"),
                          Contains("x.sp3:8") && Contains("y [km]") && Contains("-10475.6X2350") &&
                              Contains("not a number"));
        CHECK_THROWS_WITH(geo::parse_sp3(broken("PG02  15000", "PG07  15000"), "sat.sp3"),
                          Contains("sat.sp3:9") && Contains("G07") && Contains("not in the header"));
        CHECK_THROWS_WITH(geo::parse_sp3(broken("2012 10 31  0 15", "2012 10 31  0  0"), "order.sp3"),
                          Contains("order.sp3:10") && Contains("does not increase"));
        CHECK_THROWS_WITH(geo::parse_sp3(broken("2012 10 31  0 15", "2012 10 32  0 15"), "day.sp3"),
                          Contains("day.sp3:10") && Contains("day = 32"));
        CHECK_THROWS_WITH(geo::parse_sp3(broken(" GPS ccc", " XYZ ccc"), "ts.sp3"),
                          Contains("ts.sp3:5") && Contains("time system") && Contains("XYZ"));
        CHECK_THROWS_WITH(geo::parse_sp3(broken("#cP", "#aP"), "a.sp3"), Contains("a.sp3:1") && Contains("SP3-a/b"));
        CHECK_THROWS_WITH(geo::parse_sp3(broken("       2 ORBIT", "       3 ORBIT"), "cut.sp3"),
                          Contains("cut.sp3:1") && Contains("declares 3 epochs") && Contains("has 2"));
        CHECK_THROWS_WITH(geo::parse_sp3(broken("+    2   G01G02", "+    3   G01G02"), "n.sp3"),
                          Contains("n.sp3:3") && Contains("declares 3 satellites but lists 2"));
        CHECK_THROWS_WITH(geo::parse_sp3(broken("EOF\n", "EOF\nPG01 1 2 3\n"), "eof.sp3"),
                          Contains("eof.sp3:14") && Contains("after the \"EOF\""));
        CHECK_THROWS_WITH(geo::parse_sp3("", "empty.sp3"), Contains("empty.sp3") && Contains("not an SP3"));
        CHECK_THROWS_WITH(geo::read_sp3(k_gnss_dir + "/missing.sp3"), Contains("cannot open"));
    }
}
