// geo: UTC instants, ISO 8601, GPS time and the leap second table, Julian dates, GMST.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"
#include "umbra/geo/time.hpp"

using namespace umbra;
using Catch::Matchers::Contains;

TEST_CASE("ISO 8601 round trip and errors", "[geo][time]") {
    const auto t = geo::parse_iso8601("2012-10-31T12:00:00Z");
    CHECK(geo::format_iso8601(t) == "2012-10-31T12:00:00Z");
    CHECK(t.julian_date() == Approx(2456232.0).margin(1e-9));
    CHECK(geo::format_iso8601(geo::parse_iso8601("2000-02-29 23:59:59.125"), 3) == "2000-02-29T23:59:59.125Z");
    // Rounding carries into the next day rather than printing ":60".
    CHECK(geo::format_iso8601(geo::parse_iso8601("2012-12-31T23:59:59.9996Z"), 3) == "2013-01-01T00:00:00.000Z");
    CHECK_THROWS_WITH(geo::parse_iso8601("2012-13-01T00:00:00Z"), Contains("month") && Contains("[1, 12]"));
    CHECK_THROWS_WITH(geo::parse_iso8601("2011-02-29T00:00:00Z"), Contains("day = 29"));
    CHECK_THROWS_WITH(geo::parse_iso8601("2012-06-30T23:59:60Z"), Contains("leap"));
    CHECK_THROWS_WITH(geo::parse_iso8601("2012-10-31T12:00:00+02:00"), Contains("only UTC"));
    CHECK_THROWS_WITH(geo::parse_iso8601("2012-10-31"), Contains("expected"));
}

TEST_CASE("Julian dates and calendar arithmetic", "[geo][time]") {
    // J2000.0 = JD 2451545.0 = 2000-01-01T12:00 (as a UTC label).
    const auto j2000 = geo::UtcTime::from_calendar(2000, 1, 1, 12);
    CHECK(j2000.julian_date() == 2451545.0);
    CHECK(geo::UtcTime::from_julian_date(2451545.0) == j2000);
    // Vallado (2013) example 3-4: 1996-10-26 14:20:00 UT = JD 2450383.09722222.
    CHECK(geo::UtcTime::from_calendar(1996, 10, 26, 14, 20).julian_date() == Approx(2450383.09722222).margin(1e-8));
    const auto t = geo::parse_iso8601("2012-10-31T23:00:00Z").plus_seconds(7200.5);
    CHECK(geo::format_iso8601(t, 1) == "2012-11-01T01:00:00.5Z");
    CHECK(t.seconds_since(geo::parse_iso8601("2012-10-31T23:00:00Z")) == Approx(7200.5).margin(1e-9));
    const auto back = t.plus_seconds(-1.0e6);
    CHECK(t.seconds_since(back) == Approx(1.0e6).margin(1e-8));
}

TEST_CASE("GPS time and the leap second table", "[geo][time][gps]") {
    CHECK(geo::gps_minus_utc_s(geo::parse_iso8601("1980-01-06T00:00:00Z")) == 0);
    CHECK(geo::gps_minus_utc_s(geo::parse_iso8601("2012-06-30T23:59:59Z")) == 15);
    CHECK(geo::gps_minus_utc_s(geo::parse_iso8601("2012-10-31T00:00:00Z")) == 16);
    CHECK(geo::gps_minus_utc_s(geo::parse_iso8601("2016-12-31T23:59:59Z")) == 17);
    CHECK(geo::gps_minus_utc_s(geo::parse_iso8601("2017-01-01T00:00:00Z")) == 18);
    CHECK(geo::gps_minus_utc_s(geo::parse_iso8601("2026-01-01T00:00:00Z")) == 18);
    CHECK_THROWS_WITH(geo::gps_minus_utc_s(geo::parse_iso8601("1979-12-31T00:00:00Z")), Contains("1980-01-06"));

    // brdc3050.12n: 2012-10-31 00:00 GPS is week 1712, second 259200 (toe of its first records).
    const auto g = geo::gps_from_utc(geo::parse_iso8601("2012-10-30T23:59:44Z"));
    CHECK(g.week == 1712);
    CHECK(g.seconds_of_week == Approx(259200.0).margin(1e-9));
    CHECK(geo::format_iso8601(geo::utc_from_gps({1712, 259200.0})) == "2012-10-30T23:59:44Z");
    // Round trips on both sides of the 2017 leap second.
    for (const char* iso : {"2016-12-31T23:59:59Z", "2017-01-01T00:00:00Z", "2017-01-01T00:00:01Z"}) {
        const auto u = geo::parse_iso8601(iso);
        CHECK(geo::format_iso8601(geo::utc_from_gps(geo::gps_from_utc(u))) == iso);
    }
    // Elapsed GPS seconds across the leap second count it.
    const double d = geo::gps_seconds(geo::gps_from_utc(geo::parse_iso8601("2017-01-01T00:00:00Z"))) -
                     geo::gps_seconds(geo::gps_from_utc(geo::parse_iso8601("2016-12-31T23:59:59Z")));
    CHECK(d == Approx(2.0));
}

TEST_CASE("GMST (IAU-82) against Vallado's examples", "[geo][time][gmst]") {
    // Vallado (2013) example 3-5: 1992-08-20 12:14 UT1 → GMST 152.578787886°.
    const auto t = geo::UtcTime::from_calendar(1992, 8, 20, 12, 14);
    CHECK(geo::gmst_rad(t) * 180.0 / umbra::pi == Approx(152.578787886).margin(1e-8));
    CHECK(geo::gmst_rad(t.julian_date()) == Approx(geo::gmst_rad(t)).margin(1e-9));
    // At J2000.0 GMST = 67310.54841 s = 280.46061837°.
    CHECK(geo::gmst_rad(2451545.0) * 180.0 / umbra::pi == Approx(280.46061837).margin(1e-8));
}
