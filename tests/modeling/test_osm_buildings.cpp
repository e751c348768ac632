// OSM buildings as downloaded, joined to a terrain: every tagged building's roof stands at its tagged height above
// the ground in the built mesh; the per-footprint report (buildings.geojson) says what became of each footprint.
#include <catch2/catch.hpp>

#include "support/epsg_wkt.hpp"

#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "fixtures.hpp"
#include "umbra/modeling/buildings_report.hpp"

using namespace umbra;
using umbra::test::wkt_of_epsg;

namespace {

bool inside(const std::vector<Vec2>& ring, Vec2 p) {
    bool in = false;
    for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++)
        if ((ring[i].y > p.y) != (ring[j].y > p.y) &&
            p.x < (ring[j].x - ring[i].x) * (p.y - ring[i].y) / (ring[j].y - ring[i].y) + ring[i].x)
            in = !in;
    return in;
}

/// z of the mesh's roof triangles of building `b` over local (x, y), or NaN where none covers it.
double roof_z_in_mesh(const TriangleMesh& mesh, int b, Vec2 p) {
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
        if (mesh.kind[t] != SurfaceKind::roof || mesh.building[t] != b) continue;
        const Vec3& a = mesh.vertices[mesh.triangles[t][0]];
        const Vec3& c = mesh.vertices[mesh.triangles[t][1]];
        const Vec3& d = mesh.vertices[mesh.triangles[t][2]];
        const double det = (c.x - a.x) * (d.y - a.y) - (d.x - a.x) * (c.y - a.y);
        if (det == 0) continue;
        const double u = ((p.x - a.x) * (d.y - a.y) - (d.x - a.x) * (p.y - a.y)) / det;
        const double v = ((c.x - a.x) * (p.y - a.y) - (p.x - a.x) * (c.y - a.y)) / det;
        if (u < -1e-9 || v < -1e-9 || u + v > 1 + 1e-9) continue;
        return a.z + u * (c.z - a.z) + v * (d.z - a.z);
    }
    return std::nan("");
}

}  // namespace

TEST_CASE("OSM samples: every tagged building's roof stands at its tagged height", "[buildings][osm]") {
    const std::string dir = std::string(UMBRA_SHARED_DATA_DIR) + "/osm-samples/";
    struct Sample {
        const char* file;
        int epsg;
        std::size_t tagged_min;  // buildings with building:levels (SOURCE.txt; of Swabia's, one has no area, one crosses itself)
    };
    for (const Sample& sample : {Sample{"planet_10.068_48.135_10.071_48.137.osm", 32632, 8},
                                 Sample{"West-Oakland.osm.bz2", 32610, 2}}) {
        INFO(sample.file);
        geo::FootprintReadOptions fo;
        fo.target_crs_wkt = wkt_of_epsg(sample.epsg);
        geo::FootprintReadReport report;
        const auto fps = geo::read_footprints(dir + sample.file, fo, &report);
        // A flat terrain at 412.5 m under all of them, 2 m cells, 40 m margin.
        double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
        for (const auto& fp : fps)
            for (const auto& p : fp.rings.at(0))
                x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
        const double ground = 412.5, cell = 2.0;
        test::GridScene s;
        s.grid = test::make_grid(int((x1 - x0 + 80) / cell), int((y1 - y0 + 80) / cell), cell, cell,
                                 [&](double, double) { return ground; });
        s.grid.origin_x = std::floor(x0) - 40, s.grid.origin_y = std::ceil(y1) + 40;
        s.grid.crs_wkt = fo.target_crs_wkt;
        s.origin = test::origin_of(s.grid);
        s.terrain = modeling::facet_grid(s.grid, s.origin);
        const modeling::JoinResult joined = test::join(s, fps, {}, false);
        const auto statuses = modeling::footprint_statuses(fps, report.skipped, joined);
        REQUIRE(statuses.size() == fps.size() + report.skipped.size());
        std::map<std::string, int> block_index;
        for (std::size_t b = 0; b < joined.buildings.size(); ++b) block_index[joined.buildings[b].id] = int(b);
        std::size_t checked = 0;
        for (std::size_t i = 0; i < fps.size(); ++i) {
            const auto& fp = fps[i];
            if (fp.height_source.rfind("building:levels", 0) != 0 && fp.height_source.rfind("attribute", 0) != 0) continue;
            INFO(fp.id << " " << fp.height_source << " " << statuses[i].status << " " << statuses[i].reason);
            if (statuses[i].status == "rejected") {
                // Only a defect of the outline itself may keep a tagged building out (way 275490781 of the Swabian
                // extract crosses itself), never its height.
                CHECK_THAT(statuses[i].reason, Catch::Contains("ring"));
                continue;
            }
            REQUIRE((statuses[i].status == "used" || statuses[i].status == "merged"));
            bool overlapped = false;
            for (const auto& o : joined.overlaps) overlapped = overlapped || o.find(fp.id) != std::string::npos;
            if (overlapped) continue;
            // An interior point of the footprint (local): the centroid of a triangle fan that lies inside.
            std::vector<Vec2> local;
            for (const auto& p : fp.rings[0]) local.push_back({p.x - s.origin.x, p.y - s.origin.y});
            Vec2 probe{std::nan(""), 0};
            for (std::size_t k = 1; k + 1 < local.size() && std::isnan(probe.x); ++k) {
                const Vec2 c{(local[0].x + local[k].x + local[k + 1].x) / 3, (local[0].y + local[k].y + local[k + 1].y) / 3};
                if (inside(local, c)) probe = c;
            }
            REQUIRE(!std::isnan(probe.x));
            const double z = roof_z_in_mesh(joined.mesh, block_index.at(statuses[i].block), probe);
            CHECK(z == Approx(ground + fp.height_m).margin(1e-6));
            ++checked;
        }
        CHECK(checked >= sample.tagged_min);
    }
}

TEST_CASE("buildings.geojson: every footprint with its status, block and height source", "[buildings][report]") {
    test::GridScene s = test::grid_scene(40, 40, 1.0, 1.0, [](double, double) { return 5.0; });
    const std::string crs_wkt = wkt_of_epsg(27700);
    std::vector<geo::Footprint> fps = {
        test::footprint("a", {test::rect(5, -15, 10, -10)}, 8, s.origin),
        test::footprint("b", {test::rect(10, -15, 14, -10)}, 12, s.origin),   // touches a: one block
        test::footprint("c", {test::rect(20.2, -25.3, 26.1, -20.4)}, 6, s.origin),
        test::footprint("d", {test::rect(30, -15, 60, -10)}, 6, s.origin),   // leaves the terrain: rejected
        test::footprint("e", {test::rect(30, -30, 36, -25)}, 6, s.origin),
        test::footprint("f", {test::rect(36, -30, 50, -25)}, 9, s.origin)};  // block e+f leaves it: both rejected
    fps[0].height_source = "attribute height";
    modeling::JoinOptions options;
    options.clip_to_terrain = false;
    const modeling::JoinResult joined = test::join(s, fps, options, false);
    const std::vector<geo::SkippedFootprint> skipped = {{"way/7", "floats above the ground (min_height = 6)"}};
    const auto statuses = modeling::footprint_statuses(fps, skipped, joined);
    REQUIRE(statuses.size() == 7);
    CHECK(statuses[0].status == "merged");
    CHECK(statuses[0].block == "a+b");
    CHECK(statuses[1].status == "merged");
    CHECK(statuses[2].status == "used");
    CHECK(statuses[2].block == "c");
    CHECK(statuses[3].status == "rejected");
    CHECK(!statuses[3].reason.empty());
    CHECK(statuses[4].status == "rejected");
    CHECK(statuses[4].block == "e+f");
    CHECK(statuses[5].status == "rejected");
    CHECK_THAT(statuses[5].reason, Catch::Contains("outside the terrain"));
    CHECK(statuses[6].status == "skipped");
    const auto path = std::filesystem::path(UMBRA_BINARY_DIR) / "test_buildings_report.geojson";
    modeling::write_buildings_geojson(path.string(), fps, skipped, joined, "OSGB36 / British National Grid (EPSG:27700)");
    std::ifstream in(path);
    const auto j = nlohmann::json::parse(in);
    REQUIRE(j["features"].size() == 7);
    CHECK(j["crs"]["properties"]["name"] == "urn:ogc:def:crs:EPSG::27700");
    const auto& a = j["features"][0];
    CHECK(a["properties"]["id"] == "a");
    CHECK(a["properties"]["height_m"] == 8);
    CHECK(a["properties"]["height_source"] == "attribute height");
    CHECK(a["properties"]["block"] == "a+b");
    CHECK(a["geometry"]["type"] == "Polygon");
    CHECK(a["geometry"]["coordinates"][0].size() == 5);  // closed ring
    CHECK(a["geometry"]["coordinates"][0][0][0] == Approx(5 + s.origin.x));
    CHECK(j["features"][6]["geometry"].is_null());
    CHECK(j["features"][6]["properties"]["status"] == "skipped");
}

TEST_CASE("Liechtenstein as downloaded: at least 99 % of its 3,722 buildings stand in the scene", "[buildings][osm]") {
    const std::string dir = std::string(UMBRA_SHARED_DATA_DIR) + "/osm-liechtenstein-2013/";
    for (const char* file : {"liechtenstein-2013-08-03.osm.pbf", "liechtenstein-2013-08-03.osm.bz2"}) {
        INFO(file);
        geo::FootprintReadOptions fo;
        fo.target_crs_wkt = wkt_of_epsg(32632);
        geo::FootprintReadReport report;
        const auto fps = geo::read_footprints(dir + file, fo, &report);
        double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
        for (const auto& fp : fps)
            for (const auto& r : fp.rings)
                for (const auto& p : r)
                    x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
        // A gently sloping terrain under the whole country, 20 m cells, 100 m margin.
        const double cell = 20.0;
        test::GridScene s;
        s.grid = test::make_grid(int((x1 - x0 + 200) / cell), int((y1 - y0 + 200) / cell), cell, cell,
                                 [](double x, double y) { return 450 + 0.01 * x - 0.005 * y; });
        s.grid.origin_x = std::floor(x0) - 100, s.grid.origin_y = std::ceil(y1) + 100;
        s.grid.crs_wkt = fo.target_crs_wkt;
        s.origin = test::origin_of(s.grid);
        s.terrain = modeling::facet_grid(s.grid, s.origin);
        const modeling::JoinResult joined = test::join(s, fps, {}, false);
        std::size_t in_scene = 0;
        std::set<std::string> buildings_in_scene;
        for (const auto& st : modeling::footprint_statuses(fps, report.skipped, joined))
            if (st.status == "used" || st.status == "merged") buildings_in_scene.insert(st.id.substr(0, st.id.find('.')));
        in_scene = buildings_in_scene.size();
        INFO(in_scene << " buildings in the scene, " << joined.rejected.size() << " rejected"
                      << (joined.rejected.empty() ? std::string() : ", first: " + joined.rejected.front().reason));
        CHECK(double(in_scene) >= 0.99 * 3722);
        CHECK(report.not_buildings > 0);
    }
}
