// geo: RINEX 2 GPS navigation (brdc3050.12n, 2012-10-31, see tests/data/gnss-2012/SOURCE.txt), IS-GPS-200
// positions, and the cross-check against SGP4 on the GPS TLEs of 2012-11-01 (TLE_GNSS_20121101.txt).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "umbra/geo/error.hpp"
#include "umbra/geo/look_angles.hpp"
#include "umbra/geo/rinex.hpp"
#include "umbra/geo/sgp4.hpp"

using namespace umbra;
using Catch::Matchers::Contains;

namespace {
const std::string k_gnss_dir = std::string(UMBRA_TEST_DATA_DIR) + "/gnss-2012";

geo::RinexNav brdc() {
    static const geo::RinexNav nav = geo::read_rinex_nav(k_gnss_dir + "/brdc3050.12n");
    return nav;
}

const char* k_header =
    "     2              NAVIGATION DATA                         RINEX VERSION / TYPE\n"
    "    16                                                      LEAP SECONDS        \n"
    "                                                            END OF HEADER       \n";
// The first record of brdc3050.12n (PRN 1).
const char* k_record =
    " 1 12 10 31  0  0  0.0 0.280183739960D-03 0.170530256582D-11 0.000000000000D+00\n"
    "    0.160000000000D+02-0.343750000000D+02 0.477555606394D-08-0.712852183121D+00\n"
    "   -0.175461173058D-05 0.135910103563D-02 0.710599124432D-05 0.515370994186D+04\n"
    "    0.259200000000D+06 0.204890966415D-07 0.229351786584D+01 0.149011611938D-07\n"
    "    0.960012929923D+00 0.242218750000D+03 0.504015801138D+00-0.808212236712D-08\n"
    "   -0.432160858377D-09 0.000000000000D+00 0.171200000000D+04 0.000000000000D+00\n"
    "    0.200000000000D+01 0.000000000000D+00 0.838190317154D-08 0.160000000000D+02\n"
    "    0.252000000000D+06 0.400000000000D+01\n";
}  // namespace

TEST_CASE("RINEX 2 navigation header and records", "[geo][rinex]") {
    const auto nav = brdc();
    CHECK(nav.header.version == 2.0);
    REQUIRE(nav.header.has_leap_seconds);
    CHECK(nav.header.leap_seconds == 16);  // GPS − UTC in 2012 ...
    CHECK(nav.header.leap_seconds == geo::gps_minus_utc_s(geo::parse_iso8601("2012-10-31T00:00:00Z")));  // = table
    CHECK(nav.header.ion_alpha[0] == Approx(0.1676e-07));
    CHECK(nav.header.ion_beta[3] == Approx(0.3277e+06));
    CHECK(nav.header.utc_ref_week == 688);
    CHECK(nav.ephemerides.size() == 423);  // records whose epoch line reads " n 12 ..."

    const auto& e = nav.ephemerides.front();
    CHECK(e.prn == 1);
    CHECK(e.toc.week == 1712);
    CHECK(e.toc.seconds_of_week == 259200.0);
    CHECK(e.af0_s == Approx(0.280183739960e-03));
    CHECK(e.sqrt_a_sqrt_m == Approx(0.515370994186e+04));
    CHECK(e.toe_sow == 259200.0);
    CHECK(e.toe_week == 1712);
    CHECK(e.fit_interval_h == 4.0);
    CHECK(e.source_line == 9);

    SECTION("a short last orbit line (blank spare fields) is read as zeros") {
        const auto one = geo::parse_rinex_nav(std::string(k_header) + k_record, "mem.n");
        REQUIRE(one.ephemerides.size() == 1);
        CHECK(one.ephemerides[0].fit_interval_h == 4.0);
    }
    SECTION("named broken inputs") {
        std::string rec = k_record;
        rec.replace(rec.find("0.515370994186D+04"), 18, "0.5153709941X6D+04");
        CHECK_THROWS_WITH(geo::parse_rinex_nav(std::string(k_header) + rec, "bad.n"),
                          Contains("bad.n:6") && Contains("sqrt(A)") && Contains("not a number"));
        CHECK_THROWS_WITH(geo::parse_rinex_nav(std::string(k_header) + std::string(k_record).substr(0, 300), "cut.n"),
                          Contains("cut.n:4") && Contains("truncated"));
        CHECK_THROWS_WITH(geo::parse_rinex_nav("     3.04           N: GNSS NAV DATA    E: GALILEO          RINEX "
                                               "VERSION / TYPE\n",
                                               "v3.n"),
                          Contains("v3.n:1") && Contains("RINEX 2"));
        CHECK_THROWS_WITH(geo::parse_rinex_nav(std::string(k_header).substr(0, 162), "nohdr.n"),
                          Contains("END OF HEADER"));
        CHECK_THROWS_WITH(geo::read_rinex_nav(k_gnss_dir + "/missing.12n"), Contains("cannot open"));
    }
}

TEST_CASE("Broadcast orbits: semi-major axis 26,560 ± 200 km, speed ≈ 3.87 km/s", "[geo][rinex][gps]") {
    // GPS: a = 26,560 km (12 sidereal-hour orbits), e < 0.03, so the instantaneous radius is a(1 ± e) — up to
    // ±500 km on this day — and the inertial speed follows vis-viva around 3.874 km/s.
    const auto nav = brdc();
    double r_min = 1e300, r_max = 0, v_min = 1e300, v_max = 0, a_min = 1e300, a_max = 0;
    for (const auto& e : nav.ephemerides) {
        const double a = e.sqrt_a_sqrt_m * e.sqrt_a_sqrt_m;
        a_min = std::min(a_min, a);
        a_max = std::max(a_max, a);
        // PRN 24 (GPS BIIF-3, launched 2012-10-04) was still drifting to its slot, a = 26,798 km, flagged
        // unhealthy (63) like PRN 27: the nominal-orbit check applies to healthy satellites.
        if (e.sv_health == 0) CHECK(std::fabs(a - 26'560e3) < 200e3);
        for (double dt : {-7200.0, 0.0, 7200.0}) {
            geo::GpsTime t = e.toe();
            t.seconds_of_week += dt;
            Vec3 r, v;
            geo::gps_satellite_state(e, t, r, v);
            // Inertial speed: add back the rotation of the Earth-fixed frame (ω × r).
            const Vec3 v_inertial = v + cross(Vec3{0, 0, geo::k_gps_earth_rate_rad_s}, r);
            const double rn = norm(r), vn = norm(v_inertial);
            r_min = std::min(r_min, rn);
            r_max = std::max(r_max, rn);
            v_min = std::min(v_min, vn);
            v_max = std::max(v_max, vn);
            INFO("PRN " << e.prn << " line " << e.source_line << " dt " << dt);
            // Harmonic corrections (Crs, Crc ≲ 400 m) move r off the Kepler ellipse by under 1 km.
            CHECK(rn > a * (1.0 - e.e) - 1e3);
            CHECK(rn < a * (1.0 + e.e) + 1e3);
            CHECK(std::fabs(vn - 3.874e3) < 0.1e3);
            const double vis_viva = std::sqrt(geo::k_gps_mu_m3_s2 * (2.0 / rn - 1.0 / a));
            CHECK(std::fabs(vn - vis_viva) < 1.0);  // m/s
        }
    }
    std::printf("broadcast orbits: a %.1f .. %.1f km, radius %.1f .. %.1f km, inertial speed %.4f .. %.4f km/s\n",
                a_min / 1e3, a_max / 1e3, r_min / 1e3, r_max / 1e3, v_min / 1e3, v_max / 1e3);
}

TEST_CASE("Ephemeris selection picks the nearest toe within ±2 h", "[geo][rinex]") {
    const auto nav = brdc();
    const geo::GpsTime t{1712, 259200.0 + 3000.0};  // 2012-10-31 00:50 GPS
    const auto* e = geo::select_ephemeris(nav, 1, t);
    REQUIRE(e);
    CHECK(e->toe_sow == 259200.0);
    const auto* later = geo::select_ephemeris(nav, 1, geo::GpsTime{1712, 259200.0 + 4000.0});
    REQUIRE(later);
    CHECK(later->toe_sow == 259200.0 + 7200.0);
    CHECK(geo::select_ephemeris(nav, 1, geo::GpsTime{1712, 259200.0 - 7201.0}) == nullptr);  // before the file
    CHECK(geo::select_ephemeris(nav, 60, t) == nullptr);                                      // no such PRN
}

TEST_CASE("SGP4 on the GPS TLEs agrees with the broadcast ephemerides", "[geo][rinex][sgp4][crosscheck]") {
    const auto nav = brdc();
    const auto tles = geo::read_tle_file(k_gnss_dir + "/TLE_GNSS_20121101.txt");
    // Names Gnn are PRN nn (prn_name.txt: "G01  GPS BIIF-2  # PRN 01").
    std::map<int, geo::Sgp4> by_prn;
    for (const auto& t : tles)
        if (t.name.size() == 3 && t.name[0] == 'G') by_prn.emplace(std::stoi(t.name.substr(1)), geo::Sgp4(t));
    REQUIRE(by_prn.size() == 32);

    // Every 15 min over the file's day, 2012-10-31T00:00 to 2012-11-01T00:00 GPS time, wherever a healthy
    // broadcast ephemeris is valid.
    double max_diff = 0, sum_diff = 0;
    int n = 0, max_prn = 0;
    std::map<int, double> per_prn;
    for (double s = 259200.0; s <= 259200.0 + 86400.0; s += 900.0) {
        const geo::GpsTime tg{1712, s};
        const geo::UtcTime tu = geo::utc_from_gps(tg);  // SGP4 runs on UTC: 16 s earlier
        for (const auto& [prn, sgp4] : by_prn) {
            const auto* e = geo::select_ephemeris(nav, prn, tg);
            if (!e) continue;
            const Vec3 broadcast = geo::gps_satellite_ecef(*e, tg);
            const auto st = sgp4.propagate_ecef(tu);
            REQUIRE(st.error == geo::Sgp4Error::none);
            const double d = norm(st.position_m - broadcast);
            per_prn[prn] = std::max(per_prn[prn], d);
            sum_diff += d;
            ++n;
            if (d > max_diff) {
                max_diff = d;
                max_prn = prn;
            }
        }
    }
    REQUIRE(n > 32 * 80);
    std::printf("SGP4 vs broadcast: %d comparisons, mean %.2f km, max %.2f km (PRN %02d)\n", n, sum_diff / n / 1e3,
                max_diff / 1e3, max_prn);
    for (const auto& [prn, d] : per_prn) std::printf("  G%02d max %.2f km\n", prn, d / 1e3);
    // TLE (SGP4 mean elements) accuracy for GPS orbits is a few km; the pseudo-Earth-fixed frame adds up to
    // ~0.5 km (UT1 − UTC ≈ 0.28 s in 2012 is ignored). Measured on 2907 comparisons (30 healthy PRNs, 97
    // epochs): mean 4.1 km, max 14.86 km (PRN 15); per PRN 1.9–14.9 km. The bound sits just above the maximum.
    CHECK(max_diff < 16e3);

    // Direction agreement seen from a site (what the tracer uses): well below 0.1°.
    const geo::EnuFrame site({51.0, -3.1, 50.0});
    const geo::GpsTime tg{1712, 259200.0 + 43200.0};
    for (const auto& [prn, sgp4] : by_prn) {
        const auto* e = geo::select_ephemeris(nav, prn, tg);
        if (!e) continue;
        const auto a = geo::look_angles(site, geo::gps_satellite_ecef(*e, tg));
        const auto b = geo::look_angles(site, sgp4.propagate_ecef(geo::utc_from_gps(tg)).position_m);
        const Vec3 da = geo::enu_direction_from_az_el(a.az_deg, a.el_deg);
        const Vec3 db = geo::enu_direction_from_az_el(b.az_deg, b.el_deg);
        const double ang_deg = std::acos(std::min(1.0, dot(da, db))) * 180.0 / M_PI;
        INFO("PRN " << prn);
        CHECK(ang_deg < 0.03);
    }
}
