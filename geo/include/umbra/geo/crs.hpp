// Coordinate reference systems given as WKT (PROJ through OGR): names, meridian convergence, and points between a
// projected CRS and WGS84 geodetic coordinates in both directions.
#pragma once
#include <string>

#include "umbra/base/vec.hpp"
#include "umbra/geo/frames.hpp"

namespace umbra::geo {

/// Human-readable name of a CRS given as WKT ("OSGB36 / British National Grid (EPSG:27700)"); "" for an empty WKT,
/// "unparsable CRS" for one OGR cannot read.
std::string crs_name(const std::string& wkt);

/// Meridian convergence at (x, y) of a projected CRS: the angle, in degrees, from grid north to true north measured
/// clockwise, i.e. azimuth_grid = azimuth_true − convergence. 0 for a grid without CRS.
double grid_convergence_deg(const std::string& crs_wkt, double x, double y);

/// WGS84 geodetic coordinates of the point (x, y) of the CRS `crs_wkt` (x east, y north in the CRS's units).
/// `height_m` is passed through unchanged: no geoid or datum height model is applied. Throws InputError when the
/// WKT cannot be parsed or PROJ cannot transform the point.
GeodeticPoint geodetic_from_projected(const std::string& crs_wkt, double x, double y, double height_m);

/// The inverse: (x, y) in the CRS `crs_wkt` of a WGS84 point (its height is ignored). Throws InputError when the WKT
/// cannot be parsed or PROJ cannot transform the point.
Vec2 projected_from_geodetic(const std::string& crs_wkt, const GeodeticPoint& p);

}  // namespace umbra::geo
