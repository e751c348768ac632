// Building footprints from vector GIS files (Shapefile, GeoJSON, OSM through a VRT, any OGR source), with their
// heights resolved from attributes and their rings reprojected to the scene CRS.
#pragma once
#include <string>
#include <vector>

#include "umbra/base/vec.hpp"

namespace umbra::geo {

/// A polygon ring as read: vertices without the closing repetition.
using Ring = std::vector<Vec2>;

/// One building footprint as read from a vector file, already in the target CRS.
struct Footprint {
    std::string id;              ///< feature id as the file gives it (an id attribute if configured, else the FID)
    std::vector<Ring> rings;     ///< rings[0] = outer shell, then holes; orientation as in the file
    double height_m = 0;         ///< extrusion height above ground, metres (> 0): where the flat roof is
    std::string height_source;   ///< "attribute height", "attribute building:height", "building:levels x 3 m",
                                 ///< "building:levels x 3 m + roof:height", "default"
    std::string problem;         ///< non-empty when the feature is unusable: why (the building is then reported)
    std::string source;          ///< the file it was read from (the location of messages about this building)
};

/// The tallest footprint height accepted, metres: the scenario's buildings.default_height_m range (0, 1000]; the
/// tallest building (Burj Khalifa) is 828 m. A taller resolved height makes the footprint's `problem` say so.
constexpr double k_max_building_height_m = 1000.0;

/// Where a footprint's height comes from, first match wins (the same for Shapefile, GeoJSON, OSM through a VRT, any
/// OGR source):
///   1. `height_attribute` (total height, ground to the top of the roof, metres);
///   2. `building_height_attribute` (the same meaning: OSM's building:height);
///   3. `levels_attribute` × `storey_height_m`, plus `roof_height_attribute` when present (OSM Simple 3D Buildings:
///      levels count the storeys below the roof; roof:height is the roof's own height on top of them);
///   4. `default_height_m`.
/// Roofs are flat, at the resulting height: with 1./2. the roof's own height is part of the total (roof:height is
/// then not added, the walls are not lowered either). Values are numbers, optionally with a unit "m" or "ft"/"'"
/// (feet); a level count has no unit. An attribute that is missing or null falls through to the next rule; one that
/// is present but not a number, NaN, ≤ 0 (heights, and levels + roof), or < 0 (levels, roof:height), or a resolved
/// height above k_max_building_height_m makes the footprint unusable: `problem` names the attribute and value (the
/// building is reported by id and skipped, or stops the run with on_bad_building = "fail"). Attributes of a lower rule are not checked once a higher rule applies.
/// Field names are matched case-insensitively; a name that is absent is also tried cut to a Shapefile's 10
/// characters and with ':' written as '_' ("building_l", "roof_heigh").
struct FootprintReadOptions {
    std::string height_attribute = "height";                    ///< total height, metres
    std::string building_height_attribute = "building:height";  ///< total height, metres (OSM); "" to ignore
    std::string levels_attribute = "building:levels";           ///< number of storeys below the roof
    std::string roof_height_attribute = "roof:height";          ///< roof's own height, metres; "" to ignore
    double storey_height_m = 3.0;                               ///< metres per level
    double default_height_m = 10.0;                             ///< used when no attribute gives a height
    std::string id_attribute;                                   ///< empty: use the OGR FID
    std::string target_crs_wkt;                                 ///< reproject to this CRS; empty: keep the file's coordinates
};

/// Reads polygon footprints (Shapefile, GeoJSON, any OGR vector source; every layer). The path must be a regular
/// file of at most 4 GiB (a FIFO, a device or a directory is refused before opening).
/// Throws InputError for a file that cannot be opened, a file without CRS when a target CRS is set (and vice versa),
/// or a CRS transform that fails. Per-feature problems (unclosed ring, too few vertices, non-polygon geometry,
/// negative height) do not throw: the footprint is returned with `problem` set, so the caller reports and skips it.
std::vector<Footprint> read_footprints(const std::string& path, const FootprintReadOptions& options);

}  // namespace umbra::geo
