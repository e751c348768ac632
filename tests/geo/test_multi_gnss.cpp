// geo: broadcast orbits of GLONASS (ICD edition 5.1 numerical example; brdc3050.12g) and QZSS (brdc3050.12q), the
// continuity of consecutive records, broadcast vs SGP4 on the TLEs of the next day, and the rejection of a healthy
// record whose orbit jumps (see tests/data/shared/gnss-2012/SOURCE.txt for the files).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

#include "umbra/base/error.hpp"
#include "umbra/geo/ephemeris.hpp"
#include "umbra/geo/rinex.hpp"

using namespace umbra;
using Catch::Matchers::Contains;

namespace {
const std::string k_gnss_dir = std::string(UMBRA_SHARED_DATA_DIR) + "/gnss-2012";

std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

double seconds(const geo::GpsTime& t) { return t.week * 604800.0 + t.seconds_of_week; }

// Largest distance, over every pair of consecutive records of one satellite, between the two records' positions
// at the epoch half way between them (where a receiver switches from one to the next).
template <typename Record, typename Position>
double worst_switch_m(const std::vector<Record>& records, int id, Position position, double max_gap_s, int& pairs) {
    std::vector<const Record*> mine;
    for (const auto& r : records)
        if (r.id == id) mine.push_back(&r);
    double worst = 0;
    for (std::size_t k = 0; k + 1 < mine.size(); ++k) {
        const double t0 = seconds(mine[k]->epoch), t1 = seconds(mine[k + 1]->epoch);
        if (!(t1 > t0) || t1 - t0 > max_gap_s) continue;
        const double mid = 0.5 * (t0 + t1);
        const geo::GpsTime t{int(std::floor(mid / 604800.0)), mid - std::floor(mid / 604800.0) * 604800.0};
        worst = std::max(worst, norm(position(*mine[k], t) - position(*mine[k + 1], t)));
        ++pairs;
    }
    return worst;
}

}  // namespace

TEST_CASE("GLONASS: the ICD edition 5.1 numerical example (A.3.1.2, simplified algorithm)", "[geo][glonass]") {
    // ICD: t_b = 11700 s (Moscow time of day), state vector in km, km/s, and the luni-solar accelerations
    // (0, 1.7e-9, -5.41e-9) km/s²; the printed position at t_i = 12300 s is (7523.174853, -10506.962176, 21999.239866)
    // km. That printed result is the motion WITHOUT the luni-solar term: with it, the position moves by exactly
    // ½·a·Δt² per axis (y +0.306 m, z -0.974 m over 600 s), which other implementations also find. Both are checked:
    // the printed numbers with the accelerations set to zero, and the acceleration term as that closed form.
    geo::GlonassEphemeris e;
    e.toc = geo::GpsTime{1700, 11700.0};
    e.position_m = Vec3{7003.008789, -12206.626953, 21280.765625} * 1e3;
    e.velocity_m_s = Vec3{0.7835417, 2.8042530, 1.3525150} * 1e3;
    const Vec3 icd_p = Vec3{7523.174853, -10506.962176, 21999.239866} * 1e3;
    const Vec3 icd_v = Vec3{0.95012609, 2.85568710, 1.04068137} * 1e3;
    const geo::GpsTime ti{1700, 12300.0};
    Vec3 p, v;
    geo::glonass_satellite_state(e, ti, p, v);
    std::printf("GLONASS ICD example without luni-solar term: |dp| = %.4f m, |dv| = %.6f m/s\n", norm(p - icd_p),
                norm(v - icd_v));
    CHECK(norm(p - icd_p) < 0.02);   // RK4 at 60 s steps vs the ICD's integrator: centimetres of 7,500 km
    CHECK(norm(v - icd_v) < 1e-4);   // the ICD prints 0.01 mm/s
    const Vec3 luni_solar = Vec3{0.0, 1.7e-9, -5.41e-9} * 1e3;
    geo::GlonassEphemeris with = e;
    with.acceleration_m_s2 = luni_solar;
    Vec3 pa, va;
    geo::glonass_satellite_state(with, ti, pa, va);
    const Vec3 expected_shift = luni_solar * (0.5 * 600.0 * 600.0);
    std::printf("luni-solar term: shift (%.4f, %.4f, %.4f) m, closed form (%.4f, %.4f, %.4f) m\n", pa.x - p.x,
                pa.y - p.y, pa.z - p.z, expected_shift.x, expected_shift.y, expected_shift.z);
    CHECK(norm((pa - p) - expected_shift) < 0.01);
    CHECK(norm((va - v) - luni_solar * 600.0) < 1e-4);
    // Integrating back returns to t_b.
    geo::GlonassEphemeris back = with;
    back.toc = ti, back.position_m = pa, back.velocity_m_s = va;
    Vec3 p0, v0;
    geo::glonass_satellite_state(back, e.toc, p0, v0);
    CHECK(norm(p0 - e.position_m) < 1e-3);
}

TEST_CASE("GLONASS RINEX 2 (brdc3050.12g): records, continuity, SGP4", "[geo][glonass]") {
    const geo::RinexNav nav = geo::read_rinex_nav(k_gnss_dir + "/brdc3050.12g");
    CHECK(nav.header.satellite_system == 'R');
    REQUIRE(nav.glonass.size() > 500);
    CHECK(nav.ephemerides.empty());
    const auto& first = nav.glonass.front();  // R03 at 2012-10-31 00:15:00 UTC (file line 6)
    CHECK(first.slot == 3);
    CHECK(first.source_line == 6);
    CHECK(first.frequency_channel == 5);
    CHECK(first.position_m.x == Approx(-2.380982128906e7));
    CHECK(first.acceleration_m_s2.y == Approx(9.313225746155e-10 * 1e3));
    // UTC 00:15:00 on 2012-10-31 is GPS week 1712, Wednesday 00:15:16 (16 leap seconds).
    CHECK(first.toc.week == 1712);
    CHECK(first.toc.seconds_of_week == Approx(3 * 86400.0 + 15 * 60 + 16));

    struct Rec {
        int id;
        geo::GpsTime epoch;
        const geo::GlonassEphemeris* e;
    };
    std::vector<Rec> recs;
    for (const auto& g : nav.glonass)
        if (g.health == 0) recs.push_back({g.slot, g.toc, &g});
    double worst = 0;
    int pairs = 0;
    for (int slot = 1; slot <= 24; ++slot)
        worst = std::max(worst, worst_switch_m(recs, slot,
                                               [](const Rec& r, const geo::GpsTime& t) {
                                                   return geo::glonass_satellite_ecef(*r.e, t);
                                               },
                                               1800.0, pairs));
    std::printf("GLONASS consecutive records at the switch epoch: %d pairs, max %.2f m\n", pairs, worst);
    CHECK(pairs > 400);
    CHECK(worst < 20.0);

    // Broadcast vs SGP4 on the TLEs of the next day's catalogue, for every GLONASS satellite in both, over the day.
    const auto brdc = geo::load_rinex_nav(k_gnss_dir + "/brdc3050.12g");
    const auto tle = geo::load_tle(k_gnss_dir + "/TLE_GNSS_20121101.txt");
    double worst_km = 0;
    int compared = 0;
    // The TLE file names two satellites "R17" (lines 105 and 192; one is another satellite, 830 km away): each
    // broadcast satellite is compared with the nearest TLE of its id.
    for (std::size_t i = 0; i < brdc->size(); ++i) {
        const std::string id = brdc->satellites()[i].id();
        double best_km = 1e300;
        for (std::size_t j = 0; j < tle->size(); ++j) {
            if (tle->satellites()[j].id() != id) continue;
            double sat_km = 0;
            for (int h = 1; h < 24; h += 2) {
                const geo::UtcTime t = geo::UtcTime::from_calendar(2012, 10, 31, h, 0, 0.0);
                const auto a = brdc->position_ecef(i, t), b = tle->position_ecef(j, t);
                if (!a || !b) continue;
                sat_km = std::max(sat_km, norm(*a - *b) / 1e3);
                ++compared;
            }
            best_km = std::min(best_km, sat_km);
        }
        if (best_km < 1e300) worst_km = std::max(worst_km, best_km);
    }
    std::printf("GLONASS broadcast vs SGP4: %d comparisons, max %.2f km\n", compared, worst_km);
    CHECK(compared > 100);
    CHECK(worst_km < 15.0);  // SGP4 on a TLE of the next day: kilometres (GPS: 15 km in test_rinex)
}

TEST_CASE("QZSS RINEX 2.12 (brdc3050.12q): records, continuity, SGP4", "[geo][qzss]") {
    const geo::RinexNav nav = geo::read_rinex_nav(k_gnss_dir + "/brdc3050.12q");
    CHECK(nav.header.satellite_system == 'J');
    REQUIRE(!nav.ephemerides.empty());
    for (const auto& e : nav.ephemerides) {
        CHECK(e.system == 'J');
        CHECK(e.prn == 1);
    }
    CHECK(nav.ephemerides.front().sqrt_a_sqrt_m == Approx(6.493972862244e3));  // IGSO: a = 42,170 km
    struct Rec {
        int id;
        geo::GpsTime epoch;
        const geo::KeplerEphemeris* e;
    };
    // QZS-1 was flagged unhealthy (SV health 1) throughout 2012, its experimental phase: its orbit is good, its
    // signal was not for navigation. Every record is used here, and the loader needs allow_unhealthy.
    std::vector<Rec> recs;
    for (const auto& e : nav.ephemerides) {
        CHECK(e.sv_health == 1);
        recs.push_back({e.prn, e.toe(), &e});
    }
    int pairs = 0;
    const double worst = worst_switch_m(recs, 1,
                                        [](const Rec& r, const geo::GpsTime& t) {
                                            return geo::kepler_satellite_ecef(*r.e, t);
                                        },
                                        4 * 3600.0, pairs);
    std::printf("QZSS consecutive records at the switch epoch: %d pairs, max %.2f m\n", pairs, worst);
    CHECK(pairs > 5);
    CHECK(worst < 10.0);
    CHECK_THROWS_WITH(geo::load_rinex_nav(k_gnss_dir + "/brdc3050.12q"),
                      Contains("96 QZSS record(s) read") && Contains("first unhealthy: J01 has SV health 1"));
    const auto brdc = geo::load_rinex_nav(k_gnss_dir + "/brdc3050.12q", true);
    const auto tle = geo::load_tle(k_gnss_dir + "/TLE_GNSS_20121101.txt");
    REQUIRE(brdc->names() == std::vector<std::string>{"J01"});
    std::size_t j = tle->size();
    for (std::size_t k = 0; k < tle->size(); ++k)
        if (tle->satellites()[k].id() == "J01") j = k;
    REQUIRE(j < tle->size());
    double worst_km = 0;
    for (int h = 1; h < 24; h += 2) {
        const geo::UtcTime t = geo::UtcTime::from_calendar(2012, 10, 31, h, 0, 0.0);
        const auto a = brdc->position_ecef(0, t), b = tle->position_ecef(j, t);
        REQUIRE(a);
        REQUIRE(b);
        worst_km = std::max(worst_km, norm(*a - *b) / 1e3);
        CHECK(norm(*a) / 1e3 == Approx(42164).margin(42164 * 0.08));  // IGSO: a = 42,164 km, e = 0.075
    }
    std::printf("QZSS broadcast vs SGP4: max %.2f km\n", worst_km);
    CHECK(worst_km < 30.0);
}

TEST_CASE("a healthy record whose orbit jumps far from its neighbours is rejected with a warning", "[geo][rinex]") {
    // brdc3050.12n with the mean anomaly of one mid-day G05 record moved by 0.1 rad (~2,600 km along the orbit).
    std::string text = slurp(k_gnss_dir + "/brdc3050.12n");
    const geo::RinexNav clean = geo::parse_rinex_nav(text, "clean.12n");
    std::vector<const geo::KeplerEphemeris*> g05;
    for (const auto& e : clean.ephemerides)
        if (e.prn == 5) g05.push_back(&e);
    REQUIRE(g05.size() >= 5);
    const geo::KeplerEphemeris& victim = *g05[g05.size() / 2];
    // The record's third line (its epoch line + 1) holds M0 in the 4th field (columns 61-79).
    std::size_t pos = 0;
    for (int line = 1; line < victim.source_line + 1; ++line) pos = text.find('\n', pos) + 1;
    const std::string m0_text = text.substr(pos + 60, 19);
    char shifted[32];
    std::snprintf(shifted, sizeof shifted, "%19.12E", victim.m0_rad + 0.1);
    text.replace(pos + 60, 19, shifted);
    INFO("M0 " << m0_text << " -> " << shifted);
    const auto eph = geo::rinex_ephemeris_from_text(text, "jump.12n");
    bool reported = false;
    for (const auto& p : eph->problems())
        if (p.find("jump.12n:" + std::to_string(victim.source_line) + ": G05 record is") != std::string::npos &&
            p.find("rejected although flagged healthy") != std::string::npos)
            reported = true;
    CHECK(reported);
    // At the record's own epoch, the position comes from a neighbour, within metres of the clean file's.
    const auto ok = geo::rinex_ephemeris_from_text(slurp(k_gnss_dir + "/brdc3050.12n"), "clean.12n");
    std::size_t i = 0;
    while (eph->satellites()[i].id() != "G05") ++i;
    const geo::UtcTime t = geo::utc_from_gps(victim.toe());
    const auto a = eph->position_ecef(i, t), b = ok->position_ecef(i, t);
    REQUIRE(a);
    REQUIRE(b);
    CHECK(norm(*a - *b) < 50.0);
    // The clean file has no such record.
    for (const auto& p : ok->problems()) CHECK(p.find("rejected although flagged healthy") == std::string::npos);
}
