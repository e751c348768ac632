// buildings.geojson: the fate of every footprint (buildings_report.hpp).
#include "umbra/modeling/buildings_report.hpp"

#include <nlohmann/json.hpp>

#include <unordered_map>

#include "umbra/base/files.hpp"

namespace umbra::modeling {

std::vector<FootprintStatus> footprint_statuses(const std::vector<geo::Footprint>& footprints,
                                                const std::vector<geo::SkippedFootprint>& skipped,
                                                const JoinResult& joined) {
    std::unordered_map<std::string, std::size_t> index;
    for (std::size_t i = 0; i < footprints.size(); ++i) index.emplace(footprints[i].id, i);
    std::vector<FootprintStatus> out(footprints.size());
    for (std::size_t i = 0; i < footprints.size(); ++i) out[i].id = footprints[i].id;
    for (const PlacedBuilding& b : joined.buildings) {
        std::vector<std::size_t> members;
        if (auto it = index.find(b.id); it != index.end()) {
            members.push_back(it->second);
        } else {
            std::size_t start = 0;
            while (start <= b.id.size()) {
                const std::size_t plus = std::min(b.id.find('+', start), b.id.size());
                if (auto m = index.find(b.id.substr(start, plus - start)); m != index.end()) members.push_back(m->second);
                start = plus + 1;
            }
        }
        for (std::size_t m : members) {
            out[m].status = members.size() > 1 ? "merged" : "used";
            out[m].block = b.id;
        }
    }
    for (const RejectedBuilding& r : joined.rejected) {
        auto it = index.find(r.id);
        if (it == index.end()) continue;
        out[it->second].status = "rejected";
        out[it->second].block.clear();
        out[it->second].reason = r.reason;
    }
    // A footprint in no block and not named in a rejection: its block was dropped as a whole (the reason is the
    // block's rejection, under the block's id).
    for (auto& s : out)
        if (s.status.empty()) s.status = "rejected", s.reason = "not in the scene (its block was rejected)";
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
            properties["source"] = fp.source;
        } else {
            properties["height_m"] = nullptr;
            properties["height_source"] = nullptr;
            properties["source"] = nullptr;
        }
        features.push_back({{"type", "Feature"}, {"properties", std::move(properties)}, {"geometry", std::move(geometry)}});
    }
    json collection = {{"type", "FeatureCollection"},
                       {"name", "buildings"},
                       {"crs", {{"type", "name"}, {"properties", {{"name", crs_name}}}}},
                       {"features", std::move(features)}};
    write_text_atomically(path, collection.dump(1) + "\n");
}

}  // namespace umbra::modeling
