// geo: RINEX 2 GPS navigation (brdc3050.12n, 2012-10-31, see tests/data/shared/gnss-2012/SOURCE.txt), IS-GPS-200
// positions, and the cross-check against SGP4 on the GPS TLEs of 2012-11-01 (TLE_GNSS_20121101.txt); RINEX 3 mixed
// navigation (tests/data/geo/brdm3050_gps_sample.12p: records of brdc3050.12n re-laid out) against RINEX 2.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

#include "umbra/geo/ephemeris.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"
#include "umbra/geo/look_angles.hpp"
#include "umbra/geo/rinex.hpp"
#include "umbra/geo/sgp4.hpp"

using namespace umbra;
using Catch::Matchers::Contains;

namespace {
const std::string k_gnss_dir = std::string(UMBRA_SHARED_DATA_DIR) + "/gnss-2012";
const std::string k_rinex3_path = std::string(UMBRA_TEST_DATA_DIR) + "/geo/brdm3050_gps_sample.12p";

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
        CHECK_THROWS_WITH(geo::parse_rinex_nav("     3.04           N: GNSS NAV DATA    X: UNKNOWN          RINEX "
                                               "VERSION / TYPE\n",
                                               "v3.n"),
                          Contains("v3.n:1") && Contains("satellite system") && Contains("\"X\"") &&
                              Contains("RINEX 3 system letter"));
        CHECK_THROWS_WITH(geo::parse_rinex_nav("     1.00           N                                       RINEX "
                                               "VERSION / TYPE\n",
                                               "v1.n"),
                          Contains("v1.n:1") && Contains("format version") && Contains("2.10-2.12 or 3.00-3.05"));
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
            geo::kepler_satellite_state(e, t, r, v);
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
            const Vec3 broadcast = geo::kepler_satellite_ecef(*e, tg);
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
        const auto a = geo::look_angles(site, geo::kepler_satellite_ecef(*e, tg));
        const auto b = geo::look_angles(site, sgp4.propagate_ecef(geo::utc_from_gps(tg)).position_m);
        const Vec3 da = geo::enu_direction_from_az_el(a.az_deg, a.el_deg);
        const Vec3 db = geo::enu_direction_from_az_el(b.az_deg, b.el_deg);
        const double ang_deg = std::acos(std::min(1.0, dot(da, db))) * 180.0 / umbra::pi;
        INFO("PRN " << prn);
        CHECK(ang_deg < 0.03);
    }
}

// ---- RINEX 3 ------------------------------------------------------------------------------------------------------

namespace {

std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    REQUIRE(in);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// `text` with the first occurrence of `from` replaced by `to` (which must exist: the fixture is known).
std::string replaced(std::string text, const std::string& from, const std::string& to) {
    const auto p = text.find(from);
    REQUIRE(p != std::string::npos);
    return text.replace(p, from.size(), to);
}

/// The lines [first, last] (1-based) of `text` removed.
std::string without_lines(const std::string& text, int first, int last) {
    std::string out;
    std::size_t pos = 0;
    for (int n = 1; pos < text.size(); ++n) {
        const auto end = text.find('\n', pos);
        const std::size_t next = end == std::string::npos ? text.size() : end + 1;
        if (n < first || n > last) out += text.substr(pos, next - pos);
        pos = next;
    }
    return out;
}

/// The v2 record of `prn` with the same epoch of clock as `e3`; nullptr when there is none.
const geo::KeplerEphemeris* same_record(const geo::RinexNav& v2, const geo::KeplerEphemeris& e3) {
    const geo::KeplerEphemeris* found = nullptr;
    for (const auto& e : v2.ephemerides)
        if (e.prn == e3.prn && e.toc.week == e3.toc.week && e.toc.seconds_of_week == e3.toc.seconds_of_week) {
            if (found) FAIL("two RINEX 2 records of G" << e3.prn << " with the same epoch");
            found = &e;
        }
    return found;
}

std::string orbit_line(int fields = 4) {  // a RINEX 3 broadcast orbit line of zeros: 4X,4D19.12
    std::string l = "    ";
    for (int k = 0; k < fields; ++k) l += " 0.000000000000E+00";
    return l + "\n";
}

std::string v3_header(const char* version, char system) {
    std::string h = std::string("     ") + version + "           N: GNSS NAV DATA    " + system +
                    ": MIXED            RINEX VERSION / TYPE\n";
    return h + std::string(60, ' ') + "END OF HEADER       \n";
}

}  // namespace

TEST_CASE("RINEX 3.04 mixed navigation: the GPS records give the RINEX 2 orbits", "[geo][rinex][rinex3]") {
    const auto v2 = brdc();
    const auto v3 = geo::read_rinex_nav(k_rinex3_path);

    // Header: IONOSPHERIC CORR GPSA/GPSB, TIME SYSTEM CORR GPUT and LEAP SECONDS hold brdc3050.12n's values.
    CHECK(v3.header.version == Approx(3.04));
    CHECK(v3.header.satellite_system == 'M');
    REQUIRE(v3.header.has_leap_seconds);
    CHECK(v3.header.leap_seconds == v2.header.leap_seconds);
    for (int k = 0; k < 4; ++k) {
        CHECK(v3.header.ion_alpha[k] == Approx(v2.header.ion_alpha[k]));
        CHECK(v3.header.ion_beta[k] == Approx(v2.header.ion_beta[k]));
    }
    CHECK(v3.header.utc_a0_s == Approx(v2.header.utc_a0_s));
    CHECK(v3.header.utc_a1_s_s == Approx(v2.header.utc_a1_s_s));
    CHECK(v3.header.utc_ref_sow == v2.header.utc_ref_sow);
    CHECK(v3.header.utc_ref_week == 1712);  // continuous week; brdc3050.12n writes it modulo 1024: 688
    CHECK(v2.header.utc_ref_week + 1024 == v3.header.utc_ref_week);

    // Seven GPS records, the GLONASS record (3 orbit lines in 3.04) and the Galileo record (7) between them; the
    // records after each are read from the right lines.
    REQUIRE(v3.ephemerides.size() == 8);
    REQUIRE(v3.glonass.size() == 1);
    CHECK(v3.glonass[0].source_line == 34);
    CHECK(v3.skipped_systems.empty());
    CHECK(v3.skipped_records.empty());
    const int expected_lines[8] = {10, 18, 26, 38, 46, 54, 62, 70};  // R01 at 34-37, E11 at 54-61
    const int expected_prns[8] = {1, 1, 3, 5, 5, 11, 7, 8};
    for (std::size_t k = 0; k < 8; ++k) {
        CHECK(v3.ephemerides[k].source_line == expected_lines[k]);
        CHECK(v3.ephemerides[k].prn == expected_prns[k]);
        CHECK(v3.ephemerides[k].system == (k == 5 ? 'E' : 'G'));
    }

    // Every field equals the RINEX 2 one (the same decimal text, so the same double), and the positions from the
    // two files agree to 1 mm over the ±2 h validity window.
    double worst_m = 0;
    int compared = 0;
    for (const auto& e3 : v3.ephemerides) {
        if (e3.system != 'G') continue;
        const auto* e2 = same_record(v2, e3);
        INFO("G" << e3.prn << " toc " << e3.toc.seconds_of_week << " (RINEX 3 line " << e3.source_line << ")");
        REQUIRE(e2);
        CHECK(e3.af0_s == e2->af0_s);
        CHECK(e3.af1_s_s == e2->af1_s_s);
        CHECK(e3.iode == e2->iode);
        CHECK(e3.crs_m == e2->crs_m);
        CHECK(e3.delta_n_rad_s == e2->delta_n_rad_s);
        CHECK(e3.m0_rad == e2->m0_rad);
        CHECK(e3.cuc_rad == e2->cuc_rad);
        CHECK(e3.e == e2->e);
        CHECK(e3.cus_rad == e2->cus_rad);
        CHECK(e3.sqrt_a_sqrt_m == e2->sqrt_a_sqrt_m);
        CHECK(e3.toe_sow == e2->toe_sow);
        CHECK(e3.cic_rad == e2->cic_rad);
        CHECK(e3.omega0_rad == e2->omega0_rad);
        CHECK(e3.cis_rad == e2->cis_rad);
        CHECK(e3.i0_rad == e2->i0_rad);
        CHECK(e3.crc_m == e2->crc_m);
        CHECK(e3.omega_rad == e2->omega_rad);
        CHECK(e3.omega_dot_rad_s == e2->omega_dot_rad_s);
        CHECK(e3.idot_rad_s == e2->idot_rad_s);
        CHECK(e3.toe_week == e2->toe_week);
        CHECK(e3.sv_health == e2->sv_health);
        CHECK(e3.tgd_s == e2->tgd_s);
        CHECK(e3.iodc == e2->iodc);
        CHECK(e3.transmission_sow == e2->transmission_sow);
        CHECK(e3.fit_interval_h == e2->fit_interval_h);
        for (double dt : {-7200.0, -3600.0, -900.0, 0.0, 1800.0, 3600.0, 7200.0}) {
            geo::GpsTime t = e3.toe();
            t.seconds_of_week += dt;
            const Vec3 p3 = geo::kepler_satellite_ecef(e3, t), p2 = geo::kepler_satellite_ecef(*e2, t);
            CHECK(norm(p3) > 20'000e3);  // a GPS orbit, not zeros
            const double d = norm(p3 - p2);
            worst_m = std::max(worst_m, d);
            CHECK(d < 1e-3);
            ++compared;
        }
    }
    CHECK(compared == 49);
    std::printf("RINEX 3 vs RINEX 2: %d positions of 7 records, largest difference %.3g m\n", compared, worst_m);
}

TEST_CASE("RINEX 3 through the ephemeris loader used by umbra sky --rinex and GNSS studies", "[geo][rinex][rinex3]") {
    // load_rinex_nav reads either version from the header; on the epochs below both files' nearest healthy record
    // is the same one, so the positions agree.
    const auto e2 = geo::load_rinex_nav(k_gnss_dir + "/brdc3050.12n");
    const auto e3 = geo::load_rinex_nav(k_rinex3_path);
    CHECK(e3->kind() == "RINEX navigation");
    // Every system's satellites, by system then number (R01 and E11 are synthetic records: read, not checked).
    CHECK(e3->names() == std::vector<std::string>{"G01", "G03", "G05", "G07", "G08", "R01", "E11"});
    CHECK(e3->problems().empty());
    auto index_of = [](const geo::Ephemeris& e, const std::string& id) {
        for (std::size_t i = 0; i < e.size(); ++i)
            if (e.satellites()[i].id() == id) return i;
        FAIL("no " << id);
        return std::size_t(0);
    };
    const std::pair<const char*, const char*> cases[] = {
        {"G01", "2012-10-31T00:20:00Z"}, {"G01", "2012-10-31T02:30:00Z"}, {"G03", "2012-10-31T00:40:00Z"},
        {"G05", "2012-10-31T02:10:00Z"}, {"G05", "2012-10-31T12:45:00Z"}, {"G07", "2012-10-31T11:30:00Z"},
        {"G08", "2012-10-31T12:50:00Z"},
    };
    for (const auto& [id, when] : cases) {
        INFO(id << " at " << when);
        const geo::UtcTime t = geo::parse_iso8601(when);
        const auto p2 = e2->position_ecef(index_of(*e2, id), t);
        const auto p3 = e3->position_ecef(index_of(*e3, id), t);
        REQUIRE(p2);
        REQUIRE(p3);
        CHECK(norm(*p3 - *p2) < 1e-3);
    }
    // The v3 sample has no G03 record near noon: no position rather than a stale one.
    std::string why;
    CHECK_FALSE(e3->position_ecef(index_of(*e3, "G03"), geo::parse_iso8601("2012-10-31T12:00:00Z"), &why));
    CHECK_THAT(why, Contains("within ±2 h"));
}

TEST_CASE("RINEX 3 navigation: other systems' line counts, named broken inputs", "[geo][rinex][rinex3]") {
    const std::string text = slurp(k_rinex3_path);
    const std::string gps_record = [&] {  // the G01 00:00 record, lines 10-17
        std::string r;
        std::size_t pos = text.find("G01 2012 10 31 00 00 00");
        for (int n = 0; n < 8; ++n) {
            const auto end = text.find('\n', pos);
            r += text.substr(pos, end + 1 - pos);
            pos = end + 1;
        }
        return r;
    }();

    SECTION("SBAS (3 orbit lines) and IRNSS (7) records are skipped by their line counts") {
        std::string body = "S20 2012 10 31 00 01 04 0.000000000000E+00 0.000000000000E+00 0.000000000000E+00\n";
        body += orbit_line() + orbit_line() + orbit_line();
        for (const char* sat : {"I02"}) {
            body += std::string(sat) + " 2012 10 31 00 00 00 0.000000000000E+00 0.000000000000E+00 "
                                       "0.000000000000E+00\n";
            for (int k = 0; k < 6; ++k) body += orbit_line();
            body += orbit_line(2);
        }
        const auto nav = geo::parse_rinex_nav(v3_header("3.04", 'M') + body + gps_record, "systems.rnx");
        REQUIRE(nav.ephemerides.size() == 1);
        CHECK(nav.ephemerides[0].source_line == 3 + 4 + 8);
        CHECK(nav.skipped_systems == std::map<char, int>{{'I', 1}, {'S', 1}});
    }
    SECTION("GLONASS has a fourth orbit line from RINEX 3.05 on") {
        // R03 of brdc3050.12g at 00:15 (km, km/s, km/s²) in the RINEX 3 layout, plus the 3.05 status line.
        const std::string glonass = "R03 2012 10 31 00 15 00-1.236097887158E-04 0.000000000000E+00 "
                                    "1.077000000000E+04\n"
                                    "    -2.380982128906E+04 2.289457321167E-01-3.725290298462E-09 0.000000000000E+00\n"
                                    "    -8.908935546875E+03 2.536134719849E-01 9.313225746155E-10 5.000000000000E+00\n"
                                    "     2.209434082031E+03 3.556049346924E+00-1.862645149231E-09 0.000000000000E+00\n" +
                                    orbit_line();
        const auto nav = geo::parse_rinex_nav(v3_header("3.05", 'M') + glonass + gps_record, "v305.rnx");
        REQUIRE(nav.ephemerides.size() == 1);
        CHECK(nav.ephemerides[0].source_line == 8);
        REQUIRE(nav.glonass.size() == 1);
        CHECK(nav.glonass[0].frequency_channel == 5);
        CHECK(nav.glonass[0].position_m.x == Approx(-2.380982128906e7));
        CHECK(nav.skipped_systems.empty());
        // The same record in a file that says 3.04 is one line too long: its fourth orbit line is not a record.
        CHECK_THROWS_WITH(geo::parse_rinex_nav(v3_header("3.04", 'M') + glonass + gps_record, "v304.rnx"),
                          Contains("v304.rnx:7") && Contains("field `satellite` (columns 1-3)") &&
                              Contains("satellite id"));
    }
    SECTION("a GPS-only RINEX 3 file ('G')") {
        const auto nav = geo::parse_rinex_nav(v3_header("3.02", 'G') + gps_record, "gps.rnx");
        REQUIRE(nav.ephemerides.size() == 1);
        CHECK(nav.header.satellite_system == 'G');
        CHECK(nav.ephemerides[0].toe_sow == 259200.0);
        CHECK(nav.skipped_systems.empty());
    }
    SECTION("header errors name line 1, the field, its text and what is expected") {
        CHECK_THROWS_WITH(geo::parse_rinex_nav(replaced(text, "     3.04", "     3.07"), "v307.rnx"),
                          Contains("v307.rnx:1") && Contains("format version") && Contains("\"     3.07\"") &&
                              Contains("2.10-2.12 or 3.00-3.05"));
        CHECK_THROWS_WITH(geo::parse_rinex_nav(replaced(text, "     3.04", "     4.01"), "v4.rnx"),
                          Contains("v4.rnx:1") && Contains("RINEX 4") && Contains("not supported"));
        CHECK_THROWS_WITH(geo::parse_rinex_nav(replaced(text, "N: GNSS NAV DATA", "O: OBSERVATION  "), "obs.rnx"),
                          Contains("obs.rnx:1") && Contains("file type") && Contains("\"O\"") &&
                              Contains("not 'N'"));
        // A file that says GLONASS holds GPS records: the first one is refused, naming the file's system.
        CHECK_THROWS_WITH(geo::parse_rinex_nav(replaced(text, "M: MIXED  ", "R: GLONASS"), "glo.rnx"),
                          Contains("glo.rnx:10") && Contains("\"G01\"") && Contains("file's system 'R'"));
        CHECK_THROWS_WITH(geo::parse_rinex_nav(replaced(text, "GPSA   1.6760E-08", "GPSA   1.67X0E-08"), "ion.rnx"),
                          Contains("ion.rnx:5") && Contains("GPSA[0]") && Contains("not a number"));
    }
    SECTION("record errors name the line, the field and its text") {
        // Malformed sqrt(A) in the G05 12:00 record (epoch line 46, sqrt(A) on line 48).
        const std::string bad_sqrt_a = replaced(text, "5.153786291120E+03", "5.15378629X120E+03");
        CHECK_THROWS_WITH(geo::parse_rinex_nav(bad_sqrt_a, "bad.rnx"),
                          Contains("bad.rnx:48") && Contains("sqrt(A)") && Contains("columns 62-80") &&
                              Contains("\" 5.15378629X120E+03\"") && Contains("not a number"));
        // ... skipped with skip_bad_records: parsing resumes at the Galileo record.
        geo::RinexParseOptions skip;
        skip.skip_bad_records = true;
        const auto nav = geo::parse_rinex_nav(bad_sqrt_a, "bad.rnx", skip);
        CHECK(nav.ephemerides.size() == 7);  // 6 GPS + E11
        CHECK(nav.glonass.size() == 1);
        REQUIRE(nav.skipped_records.size() == 1);
        CHECK_THAT(nav.skipped_records[0], Contains("bad.rnx:48"));
        CHECK(nav.skipped_systems.empty());

        CHECK_THROWS_WITH(geo::parse_rinex_nav(replaced(text, "G07 2012 10 31 12", "G07 2012 13 31 12"), "month.rnx"),
                          Contains("month.rnx:62") && Contains("epoch of clock"));
        CHECK_THROWS_WITH(geo::parse_rinex_nav(replaced(text, "G07 2012", "X07 2012"), "id.rnx"),
                          Contains("id.rnx:62") && Contains("\"X07\"") && Contains("satellite id"));
        CHECK_THROWS_WITH(geo::parse_rinex_nav(replaced(text, "G07 2012", "G7  2012"), "id2.rnx"),
                          Contains("id2.rnx:62") && Contains("\"G7 \""));
    }
    SECTION("truncated records") {
        // The last GPS record (line 70) cut after its third orbit line.
        const std::string cut = without_lines(text, 74, 77);
        CHECK_THROWS_WITH(geo::parse_rinex_nav(cut, "cut.rnx"),
                          Contains("cut.rnx:70") &&
                              Contains("truncated GPS ephemeris record \"G08 2012 10 31 12 00 00\"") &&
                              Contains("4 lines where 8 are needed"));
        // The GLONASS record (lines 34-37) missing its last orbit line: the next record's epoch line stands there.
        CHECK_THROWS_WITH(geo::parse_rinex_nav(without_lines(text, 37, 37), "glo-cut.rnx"),
                          Contains("glo-cut.rnx:37") && Contains("truncated GLONASS record R01 (line 34)") &&
                              Contains("\"G05 2012 10 31 02 00 00\"") && Contains("orbit line 3 of 3"));
        // The Galileo record (lines 54-61) missing one orbit line: a skip by count is checked, not trusted.
        CHECK_THROWS_WITH(geo::parse_rinex_nav(without_lines(text, 58, 58), "gal-cut.rnx"),
                          Contains("gal-cut.rnx:61") && Contains("truncated Galileo record E11 (line 54)") &&
                              Contains("orbit line 7 of 7"));
        // A GPS record with an orbit line missing: the next record's epoch line is not an orbit line.
        CHECK_THROWS_WITH(geo::parse_rinex_nav(without_lines(text, 12, 12), "gps-cut.rnx"),
                          Contains("gps-cut.rnx:17") && Contains("truncated GPS record G01 (line 10)") &&
                              Contains("\"G01 2012 10 31 02 00 00\"") && Contains("orbit line 7 of 7"));
    }
}
