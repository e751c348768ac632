// buildings.geojson: the fate of every footprint (buildings_report.hpp).
#include "umbra/modeling/buildings_report.hpp"

#include <nlohmann/json.hpp>

#include <unordered_map>

#include "umbra/base/files.hpp"

namespace umbra::modeling {

std::vector<FootprintStatus> footprint_statuses(const std::vector<geo::Footprint>& footprints,
                                                const std::vector<geo::SkippedFootprint>& skipped,
                                                const JoinResult& joined) {
    // Ids may repeat (an id attribute that is not unique): each maps to all its footprints.
    std::unordered_map<std::string, std::vector<std::size_t>> index;
    for (std::size_t i = 0; i < footprints.size(); ++i) index[footprints[i].id].push_back(i);
    std::vector<FootprintStatus> out(footprints.size());
    for (std::size_t i = 0; i < footprints.size(); ++i) out[i].id = footprints[i].id;
    // A rejection names a footprint, or a block of several ("a+b"): each member takes the block's reason.
    auto members_of = [&](const std::string& id) {
        if (auto it = index.find(id); it != index.end()) return it->second;
        std::vector<std::size_t> members;
        std::size_t start = 0;
        while (start <= id.size()) {
            const std::size_t plus = std::min(id.find('+', start), id.size());
            if (auto m = index.find(id.substr(start, plus - start)); m != index.end())
                members.insert(members.end(), m->second.begin(), m->second.end());
            start = plus + 1;
        }
        return members;
    };
    for (const PlacedBuilding& b : joined.buildings) {
        const std::vector<std::size_t> members = members_of(b.id);
        for (std::size_t m : members) {
            out[m].status = members.size() > 1 ? "merged" : "used";
            out[m].block = b.id;
        }
    }
    for (const RejectedBuilding& r : joined.rejected) {
        const std::vector<std::size_t> members = members_of(r.id);
        for (std::size_t m : members) {
            out[m].status = "rejected";
            out[m].block = members.size() > 1 ? r.id : std::string();
            out[m].reason = r.reason;
        }
    }
    // Never expected: a footprint that no block and no rejection names (reported rather than left without status).
    for (auto& s : out)
        if (s.status.empty()) s.status = "rejected", s.reason = "not in the scene (no block or rejection names it)";
    for (const auto& s : skipped) out.push_back({s.id, "skipped", "", s.reason});
    return out;
}

void write_buildings_geojson(const std::string& path, const std::vector<geo::Footprint>& footprints,
                             const std::vector<geo::SkippedFootprint>& skipped, const JoinResult& joined,
                             const std::string& crs_name) {
    using json = nlohmann::ordered_json;
    const std::vector<FootprintStatus> statuses = footprint_statuses(footprints, skipped, joined);
    json features = json::array();
    for (std::size_t i = 0; i < statuses.size(); ++i) {
        const FootprintStatus& s = statuses[i];
        json geometry = nullptr;
        json properties = {{"id", s.id}, {"status", s.status}, {"block", s.block.empty() ? json(nullptr) : json(s.block)},
                           {"reason", s.reason.empty() ? json(nullptr) : json(s.reason)}};
        if (i < footprints.size()) {
            const geo::Footprint& fp = footprints[i];
            bool usable = !fp.rings.empty();
            for (const auto& r : fp.rings) usable = usable && r.size() >= 3;
            if (usable) {
                json rings = json::array();
                for (const auto& r : fp.rings) {
                    json ring = json::array();
                    for (const Vec2& p : r) ring.push_back({p.x, p.y});
                    ring.push_back({r.front().x, r.front().y});
                    rings.push_back(std::move(ring));
                }
                geometry = {{"type", "Polygon"}, {"coordinates", std::move(rings)}};
            }
            properties["height_m"] = fp.problem.empty() ? json(fp.height_m) : json(nullptr);
            properties["height_source"] = fp.height_source.empty() ? json(nullptr) : json(fp.height_source);
        } else {
            properties["height_m"] = nullptr;
            properties["height_source"] = nullptr;
        }
        features.push_back({{"type", "Feature"}, {"properties", std::move(properties)}, {"geometry", std::move(geometry)}});
    }
    // "Name (EPSG:N)" is given as the OGC URN that GIS readers (GDAL) recognise.
    std::string crs = crs_name;
    const std::size_t epsg = crs_name.rfind("(EPSG:");
    if (epsg != std::string::npos && crs_name.back() == ')')
        crs = "urn:ogc:def:crs:EPSG::" + crs_name.substr(epsg + 6, crs_name.size() - epsg - 7);
    json collection = {{"type", "FeatureCollection"},
                       {"name", "buildings"},
                       {"crs", {{"type", "name"}, {"properties", {{"name", crs}}}}},
                       {"features", std::move(features)}};
    write_text_atomically(path, collection.dump(1) + "\n");
}

}  // namespace umbra::modeling
