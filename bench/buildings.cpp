// OSM town benchmark: ~15k buildings read from an .osm file as downloaded (every kind of OSM object in it, not
// pre-filtered), on a 10 m DEM of 2000 x 2000 nodes (4 M cells), built, certified and decimated; time per stage,
// peak memory. Baselines in the same run: the same footprints read from a GeoJSON (the pre-filtered input), and
// the .osm read as umbra read it before (GDAL's stock OSM configuration, every layer, every feature built).
//   build/bench/umbra_bench_buildings [--buildings N] [--keep DIR]
// The town is synthetic (written by this program, deterministic): N rectangular and L-shaped building ways (with
// building:levels on half of them, height on a quarter), one building multipolygon relation with a courtyard per
// 500, and per building also a node POI, a road way and a landuse area (closed way), so that non-building objects
// outnumber buildings as in a real extract. The DEM is synthetic rolling hills at 10 m in UTM 32N.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <random>
#include <string>
#include <vector>

#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include "umbra/geo/footprints.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/certificate.hpp"
#include "umbra/modeling/decimate.hpp"
#include "umbra/modeling/terrain.hpp"

using namespace umbra;
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double peak_rss_mib() {
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    return double(ru.ru_maxrss) / 1024.0;  // Linux: KiB
}

std::string utm32_wkt() {
    OGRSpatialReference srs;
    srs.importFromEPSG(32632);
    char* text = nullptr;
    srs.exportToWkt(&text);
    std::string out = text;
    CPLFree(text);
    return out;
}

/// Writes the town as OSM XML and the same buildings as GeoJSON (UTM 32N); returns the number of building ways.
int write_town(const fs::path& osm_path, const fs::path& geojson_path, int n, const std::string& wkt) {
    OGRSpatialReference utm, wgs;
    utm.importFromWkt(wkt.c_str());
    wgs.importFromEPSG(4326);
    utm.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    wgs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    OGRCoordinateTransformation* to_wgs = OGRCreateCoordinateTransformation(&utm, &wgs);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0, 1);
    std::FILE* osm = std::fopen(osm_path.c_str(), "w");
    std::FILE* gj = std::fopen(geojson_path.c_str(), "w");
    std::fprintf(osm, "<?xml version='1.0' encoding='UTF-8'?>\n<osm version=\"0.6\" generator=\"umbra_bench_buildings\">\n");
    std::fprintf(gj, "{\"type\":\"FeatureCollection\",\"crs\":{\"type\":\"name\",\"properties\":{\"name\":\"EPSG:32632\"}},\"features\":[\n");
    long node = 1, way = 1, relation = 1;
    // OSM files list every node, then every way, then every relation (the OSM driver reads them in that order).
    std::string ways, relations;
    auto append = [](std::string& to, const char* format, auto... args) {
        char buffer[512];
        std::snprintf(buffer, sizeof buffer, format, args...);
        to += buffer;
    };
    // The town: a 6 km square at the DEM's centre, buildings on a jittered lattice.
    const double x0 = 500000 + 7000, y0 = 5200000 - 13000;
    const int side = int(std::ceil(std::sqrt(double(n))));
    const double pitch = 6000.0 / side;
    auto write_node = [&](double x, double y, const char* tags = nullptr) {
        double lon = x, lat = y;
        to_wgs->Transform(1, &lon, &lat);
        if (tags)
            std::fprintf(osm, "<node id=\"%ld\" lat=\"%.7f\" lon=\"%.7f\" version=\"1\">%s</node>\n", node, lat, lon, tags);
        else
            std::fprintf(osm, "<node id=\"%ld\" lat=\"%.7f\" lon=\"%.7f\" version=\"1\"/>\n", node, lat, lon);
        return node++;
    };
    int buildings = 0;
    bool first_feature = true;
    for (int i = 0; i < side && buildings < n; ++i)
        for (int j = 0; j < side && buildings < n; ++j) {
            const double cx = x0 + (i + 0.5) * pitch + (u(rng) - 0.5) * 0.2 * pitch;
            const double cy = y0 + (j + 0.5) * pitch + (u(rng) - 0.5) * 0.2 * pitch;
            const double w = pitch * (0.12 + 0.1 * u(rng)), h = pitch * (0.1 + 0.1 * u(rng));
            const double a = u(rng) * 3.14159265358979, ca = std::cos(a), sa = std::sin(a);
            auto corner = [&](double px, double py) { return std::pair<double, double>{cx + ca * px - sa * py, cy + sa * px + ca * py}; };
            std::vector<std::pair<double, double>> ring;
            if (buildings % 3 == 0)
                ring = {corner(-w, -h), corner(w, -h), corner(w, 0), corner(0, 0), corner(0, h), corner(-w, h)};
            else
                ring = {corner(-w, -h), corner(w, -h), corner(w, h), corner(-w, h)};
            std::vector<long> ids;
            for (const auto& p : ring) ids.push_back(write_node(p.first, p.second));
            const int levels = 1 + int(u(rng) * 6);
            const bool relation_building = buildings % 500 == 250;
            append(ways, "<way id=\"%ld\" version=\"1\">", way);
            for (long id : ids) append(ways, "<nd ref=\"%ld\"/>", id);
            append(ways, "<nd ref=\"%ld\"/>", ids[0]);
            const long outer_way = way++;
            double height = 10;
            if (!relation_building) {
                append(ways, "<tag k=\"building\" v=\"%s\"/>", buildings % 7 == 0 ? "house" : "yes");
                if (buildings % 4 == 1) {
                    height = 4 + 30 * u(rng);
                    append(ways, "<tag k=\"height\" v=\"%.1f\"/>", height);
                } else if (buildings % 2 == 0) {
                    height = levels * 3.0;
                    append(ways, "<tag k=\"building:levels\" v=\"%d\"/>", levels);
                }
                append(ways, "<tag k=\"addr:housenumber\" v=\"%d\"/><tag k=\"source\" v=\"survey\"/>", buildings);
            }
            ways += "</way>\n";
            if (relation_building) {
                // An inner courtyard: a small square at the centre of the first rectangle's half.
                std::vector<long> inner;
                for (const auto& p : {corner(-0.6 * w, -0.6 * h), corner(-0.2 * w, -0.6 * h), corner(-0.2 * w, -0.2 * h),
                                      corner(-0.6 * w, -0.2 * h)})
                    inner.push_back(write_node(p.first, p.second));
                append(ways, "<way id=\"%ld\" version=\"1\">", way);
                for (long id : inner) append(ways, "<nd ref=\"%ld\"/>", id);
                append(ways, "<nd ref=\"%ld\"/></way>\n", inner[0]);
                append(relations, "<relation id=\"%ld\" version=\"1\"><member type=\"way\" ref=\"%ld\" role=\"outer\"/>"
                                  "<member type=\"way\" ref=\"%ld\" role=\"inner\"/><tag k=\"type\" v=\"multipolygon\"/>"
                                  "<tag k=\"building\" v=\"yes\"/></relation>\n",
                             relation++, outer_way, way);
                ++way;
            }
            // Non-buildings beside it: a POI node with tags, a road (open way), a landuse area (closed way).
            write_node(cx + 0.45 * pitch, cy, "<tag k=\"amenity\" v=\"bench\"/>");
            const long r0 = write_node(cx - 0.5 * pitch, cy + 0.45 * pitch), r1 = write_node(cx + 0.5 * pitch, cy + 0.45 * pitch);
            append(ways, "<way id=\"%ld\" version=\"1\"><nd ref=\"%ld\"/><nd ref=\"%ld\"/><tag k=\"highway\" v=\"residential\"/></way>\n",
                         way++, r0, r1);
            std::vector<long> lu;
            for (const auto& p : {std::pair<double, double>{cx - 0.48 * pitch, cy - 0.48 * pitch},
                                  {cx - 0.3 * pitch, cy - 0.48 * pitch}, {cx - 0.3 * pitch, cy - 0.3 * pitch}})
                lu.push_back(write_node(p.first, p.second));
            append(ways, "<way id=\"%ld\" version=\"1\"><nd ref=\"%ld\"/><nd ref=\"%ld\"/><nd ref=\"%ld\"/><nd ref=\"%ld\"/>"
                              "<tag k=\"landuse\" v=\"grass\"/></way>\n", way++, lu[0], lu[1], lu[2], lu[0]);
            // GeoJSON baseline: the outline (without the courtyard), with its height.
            std::fprintf(gj, "%s{\"type\":\"Feature\",\"properties\":{\"height\":%.3f},\"geometry\":{\"type\":\"Polygon\",\"coordinates\":[[",
                         first_feature ? "" : ",\n", height);
            first_feature = false;
            for (std::size_t k = 0; k <= ring.size(); ++k)
                std::fprintf(gj, "%s[%.3f,%.3f]", k ? "," : "", ring[k % ring.size()].first, ring[k % ring.size()].second);
            std::fprintf(gj, "]]}}");
            ++buildings;
        }
    std::fputs(ways.c_str(), osm);
    std::fputs(relations.c_str(), osm);
    std::fprintf(osm, "</osm>\n");
    std::fprintf(gj, "\n]}\n");
    std::fclose(osm);
    std::fclose(gj);
    OGRCoordinateTransformation::DestroyCT(to_wgs);
    return buildings;
}

}  // namespace

int run(int argc, char** argv) {
    int n = 15000;
    fs::path dir = fs::temp_directory_path() / "umbra_bench_buildings";
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--buildings") && i + 1 < argc) n = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--keep") && i + 1 < argc) dir = argv[++i];
    }
    fs::create_directories(dir);
    const std::string wkt = utm32_wkt();
    const fs::path osm = dir / "town.osm", gj = dir / "town.geojson";
    auto t0 = Clock::now();
    const int written = write_town(osm, gj, n, wkt);
    std::printf("town: %d buildings, %.1f MB of OSM XML (written in %.2f s)\n", written,
                double(fs::file_size(osm)) / 1e6, since(t0));

    // DEM: 2000 x 2000 nodes at 10 m (20 km square), rolling hills.
    geo::ElevationGrid g;
    g.cols = g.rows = 2000;
    g.cell_dx = g.cell_dy = 10.0;
    g.origin_x = 500000, g.origin_y = 5200000;
    g.crs_wkt = wkt;
    g.source = "synthetic DEM";
    g.height_m.resize(std::size_t(g.cols) * g.rows);
    g.valid.assign(g.height_m.size(), 1);
    for (int r = 0; r < g.rows; ++r)
        for (int q = 0; q < g.cols; ++q)
            g.height_m[g.index(q, r)] = 400 + 60 * std::sin(q * 0.004) * std::cos(r * 0.003) + 8 * std::sin(q * 0.03 + r * 0.02);

    geo::FootprintReadOptions fo;
    fo.target_crs_wkt = wkt;
    t0 = Clock::now();
    const auto baseline = geo::read_footprints(gj.string(), fo);
    const double read_geojson_s = since(t0);
    // Before: GDAL's stock configuration, every layer's features built (interleaved reading, as GDAL requires
    // when all layers are read) — the points, lines and non-building areas umbra then rejected one by one.
    t0 = Clock::now();
    std::size_t stock_features = 0, stock_areas = 0;
    {
        std::unique_ptr<GDALDataset> ds(GDALDataset::Open(osm.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY));
        if (!ds) throw std::runtime_error("GDAL cannot open " + osm.string());
        OGRLayer* layer = nullptr;
        while (OGRFeature* f = ds->GetNextFeature(&layer, nullptr, nullptr, nullptr)) {
            ++stock_features;
            stock_areas += std::string(layer->GetName()) == "multipolygons";
            OGRFeature::DestroyFeature(f);
        }
    }
    const double read_stock_s = since(t0);
    t0 = Clock::now();
    geo::FootprintReadReport report;
    const auto fps = geo::read_footprints(osm.string(), fo, &report);
    const double read_osm_s = since(t0);
    const Vec3 origin{std::round(g.origin_x + 0.5 * g.cols * g.cell_dx), std::round(g.origin_y - 0.5 * g.rows * g.cell_dy), 0};
    t0 = Clock::now();
    const modeling::TerrainMesh terrain = modeling::facet_grid(g, origin);
    const double facet_s = since(t0);
    t0 = Clock::now();
    const modeling::JoinResult joined = modeling::join_buildings(terrain, g, fps, modeling::JoinOptions{}, false);
    const double join_s = since(t0);
    t0 = Clock::now();
    const modeling::SceneCertificate raw = modeling::certify_scene(joined.mesh, joined.buildings, &g, nullptr, 2.0);
    const double certify_s = since(t0);
    modeling::DecimateOptions dopt;
    t0 = Clock::now();
    const modeling::DecimateResult d = modeling::decimate(joined.mesh, dopt, &g);
    const double decimate_s = since(t0);
    const double build_certify_s = read_osm_s + facet_s + join_s + certify_s;
    std::printf("read: %zu footprints from OSM (%zu areas not buildings, %zu layers skipped) in %.2f s; baseline "
                "GeoJSON of the same %zu outlines %.2f s (ratio %.2f)\n",
                fps.size(), report.not_buildings, report.layers_skipped.size(), read_osm_s, baseline.size(),
                read_geojson_s, read_osm_s / std::max(read_geojson_s, 1e-9));
    std::printf("before: GDAL's stock OSM configuration, all layers: %zu features (%zu areas, buildings or not) in "
                "%.2f s (ratio umbra/stock %.2f)\n",
                stock_features, stock_areas, read_stock_s, read_osm_s / std::max(read_stock_s, 1e-9));
    std::printf("facet %.2f s, join %.2f s (%zu blocks, %zu merged groups, %zu rejected), certify %.2f s (ok=%d)\n",
                facet_s, join_s, joined.buildings.size(), joined.merged_groups, joined.rejected.size(), certify_s,
                int(raw.ok()));
    std::printf("decimate %.2f s: %zu -> %zu triangles, max vertical error %.3f m\n", decimate_s, d.triangles_before,
                d.triangles_after, d.max_vertical_error_m);
    std::printf("RESULT buildings=%zu scene_build_certify_s=%.2f (target < 30) decimate_s=%.2f (target < 15) "
                "peak_rss_mib=%.0f\n",
                fps.size(), build_certify_s, decimate_s, peak_rss_mib());
    return 0;
}

int main(int argc, char** argv) {
    try {
        return run(argc, argv);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        return 1;
    }
}
