// Fixed satellite sources against independent truth: the geostationary look-angle closed form (geocentric latitude,
// own WGS84 formulas), an ECEF point straight above the site, az/el round trips, and bad input naming the option.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "umbra/base/error.hpp"
#include "umbra/geo/fixed_sources.hpp"
#include "umbra/geo/look_angles.hpp"

using namespace umbra;
using namespace umbra::geo;
using Catch::Matchers::Contains;

namespace {

constexpr double d2r = 0.017453292519943295769236907684886;
constexpr double a_wgs84 = 6378137.0, f_wgs84 = 1.0 / 298.257223563;
const double e2 = f_wgs84 * (2.0 - f_wgs84);

/// Own WGS84 geodetic → ECEF (height 0 unless given), independent of GeographicLib.
Vec3 own_ecef(double lat_deg, double lon_deg, double h) {
    const double phi = lat_deg * d2r, lam = lon_deg * d2r;
    const double n = a_wgs84 / std::sqrt(1.0 - e2 * std::sin(phi) * std::sin(phi));
    return {(n + h) * std::cos(phi) * std::cos(lam), (n + h) * std::cos(phi) * std::sin(lam),
            (n * (1.0 - e2) + h) * std::sin(phi)};
}

/// The textbook closed form: elevation of a geostationary satellite above the *geocentric* horizon of a site at
/// geocentric latitude phi_c and radius R, longitude difference dlam, orbit radius r.
double closed_form_el_deg(double phi_c, double dlam, double R, double r) {
    const double c = std::cos(phi_c) * std::cos(dlam);
    return std::atan((c - R / r) / std::sqrt(1.0 - c * c)) / d2r;
}

}  // namespace

TEST_CASE("fixed: geostationary satellite at the site's longitude is due south at the closed-form elevation") {
    // look_angles measures elevation from the ellipsoid-normal (geodetic) horizon; the closed form uses the geocentric
    // one. With dlam = 0 the satellite is in the site's meridian plane, where the two horizons differ by exactly the
    // angle between the normals, phi - phi_c (<= 0.193 deg): el_geodetic = el_closed - (phi - phi_c), tolerance 1e-9 deg.
    // Without that correction the closed form alone matches within 0.2 deg (checked too).
    for (double lat : {0.5, 10.0, 30.0, 51.0153, 60.0, 75.0}) {
        for (double lon : {-120.0, -3.1, 0.0, 19.2, 100.0, 180.0}) {
            const Vec3 s = own_ecef(lat, lon, 0.0);
            const double R = norm(s), phi_c = std::atan2(s.z, std::hypot(s.x, s.y)), phi = lat * d2r;
            const auto eph = fixed_ephemeris({parse_geostationary_source(std::to_string(lon))});
            const Vec3 sat = *eph->position_ecef(0, UtcTime{});
            const LookAngles la = look_angles(GeodeticPoint{lat, lon, 0.0}, sat);
            const double el_closed = closed_form_el_deg(phi_c, 0.0, R, k_geostationary_radius_m);
            INFO("lat " << lat << " lon " << lon);
            CHECK(std::abs(la.az_deg - 180.0) < 1e-9);
            CHECK(std::abs(la.el_deg - (el_closed - (phi - phi_c) / d2r)) < 1e-9);
            CHECK(std::abs(la.el_deg - el_closed) < 0.2);
            // Range: law of cosines in the meridian plane.
            const double r = k_geostationary_radius_m;
            CHECK(std::abs(la.range_m - std::sqrt(R * R + r * r - 2 * R * r * std::cos(phi_c))) < 1e-4);
        }
    }
    // Southern hemisphere: due north.
    const LookAngles south = look_angles(GeodeticPoint{-33.9, 18.4, 0.0}, geostationary_ecef(18.4));
    CHECK(std::abs(south.az_deg - 0.0) < 1e-9);
}

TEST_CASE("fixed: geostationary elevation off the site's meridian matches the closed form (geocentric horizon)") {
    // Elevation above the geocentric horizon computed from the source's ECEF with own vector maths.
    for (double dlon : {-60.0, -20.0, 5.0, 45.0, 75.0}) {
        const double lat = 51.0153, lon = -3.1;
        const Vec3 s = own_ecef(lat, lon, 0.0);
        const double R = norm(s), phi_c = std::atan2(s.z, std::hypot(s.x, s.y));
        const Vec3 d = geostationary_ecef(lon + dlon) - s;
        const double el_gc = std::asin(dot(d, s) / (norm(d) * R)) / d2r;
        INFO("dlon " << dlon);
        CHECK(std::abs(el_gc - closed_form_el_deg(phi_c, dlon * d2r, R, k_geostationary_radius_m)) < 1e-9);
        CHECK(norm(geostationary_ecef(lon + dlon)) == Approx(k_geostationary_radius_m).epsilon(1e-15));
    }
}

TEST_CASE("fixed: an ECEF point straight above the site is at elevation 90") {
    for (double lat : {-80.0, -12.5, 0.0, 51.0153, 89.0}) {
        const double lon = 37.0, h = 120.0;
        const Vec3 up{std::cos(lat * d2r) * std::cos(lon * d2r), std::cos(lat * d2r) * std::sin(lon * d2r),
                      std::sin(lat * d2r)};
        const Vec3 p = own_ecef(lat, lon, h) + up * 20200e3;
        char spec[128];
        std::snprintf(spec, sizeof spec, "%.6f,%.6f,%.6f:ZENITH", p.x, p.y, p.z);
        const auto eph = fixed_ephemeris({parse_ecef_source(spec)});
        REQUIRE(eph->names() == std::vector<std::string>{"ZENITH"});
        CHECK(eph->kind() == "fixed");
        const LookAngles la = look_angles(GeodeticPoint{lat, lon, h}, *eph->position_ecef(0, UtcTime{}));
        INFO("lat " << lat);
        CHECK(la.el_deg > 90.0 - 1e-6);
        CHECK(std::abs(la.range_m - 20200e3) < 1e-3);
    }
}

TEST_CASE("fixed: az/el sources round-trip through look_angles; names and selection") {
    const GeodeticPoint site{51.0153, -3.1, 40.0};
    for (double az : {0.0, 45.0, 123.4, 270.0, 359.9})
        for (double el : {-10.0, 0.0, 5.0, 37.5, 80.0}) {
            const auto s = parse_azel_source(std::to_string(az) + "," + std::to_string(el), site);
            const LookAngles la = look_angles(site, s.ecef);
            CHECK(std::abs(la.az_deg - az) < 1e-7);
            CHECK(std::abs(la.el_deg - el) < 1e-7);
            CHECK(std::abs(la.range_m - k_azel_default_range_m) < 1e-3);
        }
    const auto s = parse_azel_source("200,30,1000:LOW", site, "--azel", 2);
    CHECK(s.name == "LOW");
    CHECK(std::abs(look_angles(site, s.ecef).range_m - 1000.0) < 1e-6);
    CHECK(parse_azel_source("10,20", site, "--azel", 3).name == "AZEL-3");
    CHECK(parse_ecef_source("1,2,3", "--ecef", 2).name == "ECEF-2");
    CHECK(parse_geostationary_source("19.2").name == "GEO 19.2E");
    CHECK(parse_geostationary_source("-75").name == "GEO 75.0W");
    const auto eph = fixed_ephemeris({parse_geostationary_source("19.2:ASTRA"), parse_geostationary_source("-75")});
    CHECK(select_satellites(*eph, {"astra"}) == std::vector<std::size_t>{0});
    CHECK_THROWS_AS(fixed_ephemeris({parse_geostationary_source("1:A"), parse_geostationary_source("2:A")}), InputError);
    CHECK_THROWS_AS(fixed_ephemeris({}), InputError);
}

TEST_CASE("fixed: bad input names the option, the value and the expected form") {
    auto message = [](auto&& f) {
        try {
            f();
        } catch (const InputError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    const GeodeticPoint site{51.0, -3.0, 0.0};
    const std::string geo200 = message([] { parse_geostationary_source("200"); });
    CHECK_THAT(geo200, Contains("--geo") && Contains("200") && Contains("[-180, 180]"));
    CHECK_THAT(message([] { parse_geostationary_source("abc"); }), Contains("--geo") && Contains("\"abc\""));
    CHECK_THAT(message([] { parse_geostationary_source("10:"); }), Contains("empty name"));
    CHECK_THAT(message([] { parse_ecef_source("1,2"); }), Contains("--ecef") && Contains("\"1,2\"") && Contains("X,Y,Z"));
    CHECK_THAT(message([] { parse_ecef_source("1,2,3,4"); }), Contains("--ecef") && Contains("expected"));
    CHECK_THAT(message([] { parse_ecef_source("1,,3"); }), Contains("--ecef") && Contains("is not a number"));
    CHECK_THAT(message([] { parse_ecef_source("1,2,3,"); }), Contains("--ecef"));
    CHECK_THAT(message([] { parse_ecef_source("1,2,nan"); }), Contains("--ecef"));
    CHECK_THAT(message([&] { parse_azel_source("10,95", site); }), Contains("--azel") && Contains("10,95"));
    CHECK_THAT(message([&] { parse_azel_source("-1,10", site); }), Contains("--azel"));
    CHECK_THAT(message([&] { parse_azel_source("10,10,0", site); }), Contains("--azel"));
    CHECK_THAT(message([&] { parse_azel_source("10", site); }), Contains("--azel") && Contains("AZ,EL"));
    CHECK_THAT(message([] { geostationary_ecef(181.0); }), Contains("181"));
}
