// Fixed satellite sources behind the Ephemeris interface: a constant ECEF position, a geostationary satellite by
// longitude, and a fixed azimuth/elevation seen from a site. Positions do not depend on time.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "umbra/geo/ephemeris.hpp"
#include "umbra/geo/frames.hpp"
#include "umbra/base/vec.hpp"

namespace umbra::geo {

/// Geostationary orbit radius from the Earth's centre [m] (μ = 3.986004418e14 m³/s², sidereal day 86164.0905 s).
constexpr double k_geostationary_radius_m = 42164172.0;
/// Nominal range of a fixed azimuth/elevation source when none is given [m] (a GNSS-like distance; only the
/// direction matters for line of sight from the site).
constexpr double k_azel_default_range_m = 20200e3;

struct FixedSatellite {
    std::string name;
    Vec3 ecef;  ///< WGS84 ECEF, metres
};

/// ECEF of a geostationary satellite at `lon_deg` (east positive, [-180, 180]): on the equator at
/// k_geostationary_radius_m. Throws InputError (location `what`) for a longitude outside [-180, 180] or not finite.
Vec3 geostationary_ecef(double lon_deg, const std::string& what = "geostationary longitude");
/// ECEF of the point at `range_m` from `site` (WGS84, ellipsoidal height) in the direction az/el (az [0, 360],
/// el [-90, 90], range > 0). Throws InputError (location `what`) otherwise.
Vec3 ecef_from_azel(const GeodeticPoint& site, double az_deg, double el_deg, double range_m,
                    const std::string& what = "azimuth/elevation");

/// Parses the comma-separated numbers of an option value ("51.06,-3.11,60"): between `min_count` and `max_count`
/// finite numbers. Throws InputError naming `option`, the value (`quoted` when given: the whole text the numbers
/// were cut from) and the expected `form` for an empty item, a non-number, a trailing comma or a wrong count.
std::vector<double> parse_numbers(const std::string& text, const std::string& option, const std::string& form,
                                  std::size_t min_count, std::size_t max_count, const std::string& quoted = "");

/// Parses "X,Y,Z[:NAME]" (ECEF metres). Default name "ECEF-<n>" (n = `ordinal`). Throws InputError naming `option`,
/// the value and the expected form for a malformed text (three finite numbers needed).
FixedSatellite parse_ecef_source(const std::string& text, const std::string& option = "--ecef", int ordinal = 1);
/// Parses "LON[:NAME]" (degrees east, [-180, 180]). Default name "GEO 19.2E" / "GEO 75.0W".
FixedSatellite parse_geostationary_source(const std::string& text, const std::string& option = "--geo");
/// Parses "AZ,EL[,RANGE][:NAME]" seen from `site` (RANGE default k_azel_default_range_m). Default name "AZEL-<n>".
FixedSatellite parse_azel_source(const std::string& text, const GeodeticPoint& site,
                                 const std::string& option = "--azel", int ordinal = 1);

/// An Ephemeris (kind "fixed") whose satellites stay at the given ECEF positions at every instant. System '?',
/// PRN 0; selection by name. Throws InputError when `satellites` is empty or two share a name.
std::unique_ptr<Ephemeris> fixed_ephemeris(std::vector<FixedSatellite> satellites,
                                           const std::string& source = "fixed sources");

}  // namespace umbra::geo
