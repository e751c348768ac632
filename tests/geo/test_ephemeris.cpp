// geo: the common satellite-source interface over TLE (SGP4), RINEX 2 navigation and SP3; selection by system, id
// and name; bad records skipped and reported while the rest loads.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

#include "umbra/geo/ephemeris.hpp"
#include "umbra/base/error.hpp"
#include "umbra/geo/rinex.hpp"
#include "umbra/geo/sp3.hpp"
#include "broadcast_sp3.hpp"

using namespace umbra;
using Catch::Matchers::Contains;

namespace {
const std::string k_gnss_dir = std::string(UMBRA_SHARED_DATA_DIR) + "/gnss-2012";
}  // namespace

TEST_CASE("RINEX source: healthy GPS satellites, unhealthy ones reported", "[geo][ephemeris]") {
    const auto eph = geo::load_rinex_nav(k_gnss_dir + "/brdc3050.12n");
    CHECK(eph->kind() == "RINEX navigation");
    // PRN 24 and 27 are unhealthy (63) in every record of the day: left out and reported.
    CHECK(eph->size() == 30);
    REQUIRE(eph->problems().size() == 2);
    CHECK_THAT(eph->problems()[0], Contains("G24") && Contains("unhealthy"));
    CHECK_THAT(eph->problems()[1], Contains("G27"));
    CHECK(eph->satellites()[0].name == "G01");
    CHECK(eph->satellites()[0].system == 'G');
    CHECK(eph->satellites()[0].prn == 1);
    const auto all = geo::load_rinex_nav(k_gnss_dir + "/brdc3050.12n", true);
    CHECK(all->size() == 32);

    // Same numbers as the RINEX code directly.
    const auto nav = geo::read_rinex_nav(k_gnss_dir + "/brdc3050.12n");
    const geo::GpsTime g{1712, 259200.0 + 3600.0 * 7.3};
    const geo::UtcTime t = geo::utc_from_gps(g);
    const auto p = eph->position_ecef(4, t);
    REQUIRE(p);
    const Vec3 q = geo::kepler_satellite_ecef(*geo::select_ephemeris(nav, eph->satellites()[4].prn, g), g);
    CHECK(norm(*p - q) < 1e-6);
    std::string why;
    CHECK_FALSE(eph->position_ecef(0, geo::parse_iso8601("2012-11-03T00:00:00Z"), &why));
    CHECK_THAT(why, Contains("within ±2 h"));
}

TEST_CASE("TLE source: names, systems and PRNs of a multi-GNSS catalogue", "[geo][ephemeris][tle]") {
    const auto tle12 = geo::load_tle(k_gnss_dir + "/TLE_GNSS_20121101.txt");
    CHECK(tle12->kind() == "TLE (SGP4)");
    CHECK(tle12->problems().empty());
    CHECK(tle12->satellites()[0].name == "G32");
    CHECK(tle12->satellites()[0].id() == "G32");
    CHECK(geo::select_satellites(*tle12, {"GPS"}).size() == 32);

    // 142 satellites, first token = system + PRN (tests/data/shared/gnss-2012/SOURCE.txt): 31 G, 24 R, 24 E, 44 C, 3 J,
    // 7 I, 9 SBAS ("127 GSAT 8").
    const auto tle20 = geo::load_tle(k_gnss_dir + "/TLE_GNSS_20201201_extracted.txt");
    CHECK(tle20->size() == 142);
    std::map<char, int> by_system;
    for (const auto& s : tle20->satellites()) by_system[s.system] += 1;
    CHECK(by_system['G'] == 31);
    CHECK(by_system['R'] == 24);
    CHECK(by_system['E'] == 24);
    CHECK(by_system['C'] == 44);
    CHECK(by_system['J'] == 3);
    CHECK(by_system['I'] == 7);
    CHECK(by_system['S'] == 9);
    CHECK(by_system['?'] == 0);
    CHECK(geo::select_satellites(*tle20, {"Galileo"}).size() == 24);
    CHECK(geo::select_satellites(*tle20, {"E", "J"}).size() == 27);
    const auto g13 = geo::select_satellites(*tle20, {"g13"});
    REQUIRE(g13.size() == 1);
    CHECK(tle20->satellites()[g13[0]].name == "G13 NAVSTAR 43 (USA 132)");
    CHECK(geo::select_satellites(*tle20, {"G13 NAVSTAR 43 (USA 132)"}) == g13);
    CHECK(geo::select_satellites(*tle20, {"GPS", "G13"}).size() == 31);  // each once
    CHECK(geo::select_satellites(*tle20, {}).size() == 142);
    CHECK_THROWS_WITH(geo::select_satellites(*tle20, {"G99"}), Contains("\"G99\"") && Contains("matches no"));
    CHECK(geo::system_from_text("beidou") == 'C');
    CHECK(geo::system_from_text("X") == '\0');
    CHECK(std::string(geo::system_name('R')) == "GLONASS");

    // CelesTrak-style names.
    const std::string cel = "GPS BIIF-1  (PRN 25)\n"
                            "1 36585U 10022A   12305.49066362 -.00000063  00000-0  00000+0 0  3969\n"
                            "2 36585  55.4616 292.8744 0024163  37.7716 322.4433  2.00568112 18015\n";
    const auto c = geo::tle_ephemeris_from_text(cel, "cel.txt");
    REQUIRE(c->size() == 1);
    CHECK(c->satellites()[0].system == 'G');
    CHECK(c->satellites()[0].prn == 25);
}

TEST_CASE("A bad record is skipped and reported; the rest loads", "[geo][ephemeris][bad-input]") {
    SECTION("TLE: bad checksum and bad field") {
        const std::string good = "G26\n"
                                 "1 22014U 92039A   12306.37087390 -.00000046  00000-0  10000-3 0  5510\n"
                                 "2 22014  56.2365 293.2228 0206081  69.0979 293.0930  2.00565595142373\n";
        const std::string bad_sum = "G27\n"
                                    "1 22108U 92058A   12306.47856067 -.00000074  00000-0  10000-3 0  4758\n"
                                    "2 22108  55.5093  52.6010 0202640 287.5219  70.3187  2.00563826148720\n";
        const std::string bad_field = "G28\n"
                                      "1 22108U 92058A   12306.47856067 -.00000074  00000-0  10000-3 0  4757\n"
                                      "2 22108  55.50X3  52.6010 0202640 287.5219  70.3187  2.00563826148720\n";
        const auto e = geo::tle_ephemeris_from_text(good + bad_sum + bad_field, "mixed.tle");
        REQUIRE(e->size() == 1);
        CHECK(e->satellites()[0].name == "G26");
        REQUIRE(e->problems().size() == 2);
        CHECK_THAT(e->problems()[0], Contains("mixed.tle:5") && Contains("checksum") && Contains("G27"));
        CHECK_THAT(e->problems()[1], Contains("mixed.tle:9") && Contains("inclination") && Contains("G28"));
        CHECK_THROWS_WITH(geo::tle_ephemeris_from_text(bad_sum, "only-bad.tle"),
                          Contains("only-bad.tle") && Contains("no usable"));
        CHECK_THROWS_WITH(geo::load_tle(k_gnss_dir + "/missing.tle"), Contains("cannot open"));
    }
    SECTION("RINEX: one broken record among good ones") {
        std::ifstream in(k_gnss_dir + "/brdc3050.12n");
        std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        const auto p = text.find("0.515370994186D+04");  // sqrt(A) of the first record (line 11)
        REQUIRE(p != std::string::npos);
        text.replace(p, 18, "0.5153709941X6D+04");
        const auto e = geo::rinex_ephemeris_from_text(text, "brdc-broken.12n");
        REQUIRE(e->problems().size() == 3);  // the broken record, then PRN 24 and 27 unhealthy
        CHECK_THAT(e->problems()[0], Contains("brdc-broken.12n:11") && Contains("sqrt(A)") && Contains("skipped"));
        CHECK(e->size() == 30);  // PRN 1 has other records
        // strict parsing still stops at the first bad record
        CHECK_THROWS_WITH(geo::parse_rinex_nav(text, "strict.12n"), Contains("strict.12n:11"));
    }
}

TEST_CASE("SP3 source agrees with the RINEX source it was derived from", "[geo][ephemeris][sp3]") {
    // SP3 from the noon records at 15-min steps (broadcast_sp3.hpp); between 11:00 and 13:00 the RINEX source uses
    // the same records, so the two sources agree to the interpolation error.
    const geo::test::BroadcastSp3& d = geo::test::broadcast_sp3();
    const geo::RinexNav& nav = d.nav;
    const geo::Sp3& sp3 = d.sp3;
    const std::vector<const geo::KeplerEphemeris*>& used = d.record;
    const geo::GpsTime noon = geo::test::k_noon;
    const auto s = geo::sp3_ephemeris_from_text(geo::format_sp3(sp3), "derived.sp3");
    const auto r = geo::load_rinex_nav(k_gnss_dir + "/brdc3050.12n");
    CHECK(s->kind() == "SP3");
    CHECK(s->names() == r->names());
    double worst = 0;
    int n = 0;
    for (double dt = -3500; dt < 3500; dt += 317) {
        const geo::GpsTime g{1712, noon.seconds_of_week + dt};
        const geo::UtcTime t = geo::utc_from_gps(g);
        for (std::size_t i = 0; i < s->size(); ++i) {
            // Where another record (a new upload) is nearer, the broadcast orbit jumps by up to metres: skip.
            if (geo::select_ephemeris(nav, used[i]->prn, g) != used[i]) continue;
            ++n;
            const auto a = s->position_ecef(i, t), b = r->position_ecef(i, t);
            REQUIRE(a);
            REQUIRE(b);
            worst = std::max(worst, norm(*a - *b));
        }
    }
    CHECK(n > 400);
    CHECK(worst < 0.01);
    std::string why;
    CHECK_FALSE(s->position_ecef(0, geo::parse_iso8601("2012-11-02T00:00:00Z"), &why));
    CHECK_THAT(why, Contains("outside the SP3 span"));
    CHECK_THROWS_WITH(geo::sp3_ephemeris_from_text(geo::format_sp3(sp3), "x.sp3", 30), Contains("not in [2, 20]"));
}
