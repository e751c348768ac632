// Per-footprint report of a scene's buildings: what became of every footprint read (used, merged into a block,
// rejected, skipped) with its height and where the height came from, as GeoJSON.
#pragma once
#include <string>
#include <vector>

#include "umbra/geo/footprints.hpp"
#include "umbra/modeling/buildings.hpp"

namespace umbra::modeling {

/// One footprint's fate.
struct FootprintStatus {
    std::string id;
    std::string status;  ///< "used" (a block of its own), "merged" (member of a block of several), "rejected", "skipped"
    std::string block;   ///< id of its block ("a+b+c") when used or merged, else ""
    std::string reason;  ///< why it was rejected or skipped, else ""
};

/// The status of every footprint: each of `footprints` (in order), then each of `skipped` (read but not used: OSM
/// outlines replaced by parts, floating parts). A block's id is its members' ids joined by '+' (join_buildings), so
/// a footprint is found in a block by its id, or by the block id's '+'-separated members.
std::vector<FootprintStatus> footprint_statuses(const std::vector<geo::Footprint>& footprints,
                                                const std::vector<geo::SkippedFootprint>& skipped,
                                                const JoinResult& joined);

/// Writes `path` (atomically): a GeoJSON FeatureCollection with one Feature per footprint_statuses entry. Geometry:
/// the footprint's polygon as read, in the scene CRS (named in the collection's "crs" member, the GeoJSON 2008 form;
/// not WGS84), null for a skipped feature or one without rings. Properties: id, status, block, reason, height_m,
/// height_source (the attribute the height came from, "default", ...). (The file read is summary.json's; no path
/// is written here, so the file is the same wherever the inputs lie.)
void write_buildings_geojson(const std::string& path, const std::vector<geo::Footprint>& footprints,
                             const std::vector<geo::SkippedFootprint>& skipped, const JoinResult& joined,
                             const std::string& crs_name);

}  // namespace umbra::modeling
