// The coverage in the programs people already use: a QGIS style for coverage.tif (coverage.qml), the coloured map
// for Google Earth (coverage.kmz, GDAL's KML super-overlay driver) and the paths as GeoJSON (paths.geojson).
#include <cpl_string.h>
#include <gdal_priv.h>
#include <gdalwarper.h>
#include <ogr_spatialref.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <cstdio>
#include <memory>
#include <sstream>

#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"
#include "umbra/geo/gdal.hpp"
#include "umbra/scenarios/outputs.hpp"

namespace umbra::scenarios {
namespace {

namespace fs = std::filesystem;

std::string hex_colour(const std::array<std::uint8_t, 3>& c) {
    char b[8];
    std::snprintf(b, sizeof b, "#%02x%02x%02x", c[0], c[1], c[2]);
    return b;
}

std::string rgba(const std::array<std::uint8_t, 3>& c) {
    return std::to_string(c[0]) + "," + std::to_string(c[1]) + "," + std::to_string(c[2]) + ",255";
}

std::string number(double v, int precision = 10) {
    std::ostringstream o;
    o.precision(precision);
    o << v;
    return o.str();
}

}  // namespace

void write_coverage_qml(const std::string& path, double min_db, double max_db) {
    UMBRA_CHECK(std::isfinite(min_db) && std::isfinite(max_db) && min_db < max_db, "qml range must be min < max");
    const std::vector<ColourStop> stops = colour_scale_stops(min_db, max_db);
    // The gradient ramp (QGIS's "[source]" ramp, positions 0..1) and the shader items (values) carry the same stops;
    // QGIS draws from the items. clip="0": values beyond the range take the end colours, as in coverage.png.
    std::string ramp_stops;
    for (std::size_t i = 1; i + 1 < stops.size(); ++i)
        ramp_stops += (ramp_stops.empty() ? "" : ":") + number(double(i) / double(stops.size() - 1)) + ";" +
                      rgba(stops[i].rgb);
    std::ostringstream x;
    x << "<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>\n"
      << "<!-- umbra: style of coverage.tif, band 1 path_gain_db [dB], the colour scale of coverage.png -->\n"
      << "<qgis version=\"3.28.0\" styleCategories=\"AllStyleCategories\">\n"
      << "  <pipe>\n"
      << "    <rasterrenderer type=\"singlebandpseudocolor\" band=\"1\" opacity=\"1\" alphaBand=\"-1\" nodataColor=\"\""
      << " classificationMin=\"" << number(min_db) << "\" classificationMax=\"" << number(max_db) << "\">\n"
      << "      <rastershader>\n"
      << "        <colorrampshader colorRampType=\"INTERPOLATED\" classificationMode=\"2\" clip=\"0\""
      << " minimumValue=\"" << number(min_db) << "\" maximumValue=\"" << number(max_db) << "\">\n"
      << "          <colorramp type=\"gradient\" name=\"[source]\">\n"
      << "            <Option type=\"Map\">\n"
      << "              <Option type=\"QString\" name=\"color1\" value=\"" << rgba(stops.front().rgb) << "\"/>\n"
      << "              <Option type=\"QString\" name=\"color2\" value=\"" << rgba(stops.back().rgb) << "\"/>\n"
      << "              <Option type=\"QString\" name=\"discrete\" value=\"0\"/>\n"
      << "              <Option type=\"QString\" name=\"rampType\" value=\"gradient\"/>\n"
      << "              <Option type=\"QString\" name=\"stops\" value=\"" << ramp_stops << "\"/>\n"
      << "            </Option>\n"
      << "          </colorramp>\n";
    for (const ColourStop& s : stops)
        x << "          <item alpha=\"255\" value=\"" << number(s.value) << "\" label=\"" << number(s.value, 4)
          << " dB\" color=\"" << hex_colour(s.rgb) << "\"/>\n";
    x << "        </colorrampshader>\n"
      << "      </rastershader>\n"
      << "    </rasterrenderer>\n"
      << "    <brightnesscontrast brightness=\"0\" contrast=\"0\" gamma=\"1\"/>\n"
      << "    <huesaturation saturation=\"0\" grayscaleMode=\"0\" colorizeOn=\"0\"/>\n"
      << "    <rasterresampler maxOversampling=\"2\"/>\n"
      << "  </pipe>\n"
      << "  <blendMode>0</blendMode>\n"
      << "</qgis>\n";
    write_text_atomically(path, x.str());
}

void write_coverage_kmz(const std::string& path, const geo::RasterGrid& grid, const std::string& crs_wkt,
                        double min_db, double max_db, const std::string& name) {
    if (crs_wkt.empty()) throw InputError(path, "coverage.kmz needs a scene CRS (the DEM has none)");
    UMBRA_CHECK(min_db < max_db, "kmz range must be min < max");
    geo::ensure_gdal_registered();
    const geo::GdalErrorScope errors;
    GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
    GDALDriver* kml = GetGDALDriverManager()->GetDriverByName("KMLSUPEROVERLAY");
    if (!mem || !kml) throw InputError(path, "GDAL has no MEM or KMLSUPEROVERLAY driver");
    const std::vector<float>& gain = grid.band("path_gain_db").values;
    const geo::RasterBand* cat = grid.find_band("path_category");
    // RGBA: the colour scale of coverage.png; a receiver without a path white, no receiver transparent.
    std::vector<std::uint8_t> rgba(grid.cell_count() * 4, 0);
    const std::vector<ColourStop> stops = colour_scale_stops(min_db, max_db);
    for (std::size_t i = 0; i < gain.size(); ++i) {
        std::uint8_t* p = &rgba[i * 4];
        if (std::isfinite(gain[i])) {
            const double t = std::clamp((gain[i] - min_db) / (max_db - min_db), 0.0, 1.0) * 10.0;
            const std::size_t k = std::min<std::size_t>(9, std::size_t(t));
            for (int c = 0; c < 3; ++c)
                p[c] = std::uint8_t(std::lround(stops[k].rgb[c] + (t - double(k)) * (stops[k + 1].rgb[c] - stops[k].rgb[c])));
            p[3] = 255;
        } else if (cat && std::isfinite(cat->values[i])) {
            p[0] = p[1] = p[2] = 248, p[3] = 255;
        }
    }
    std::unique_ptr<GDALDataset> src(mem->Create("", grid.cols, grid.rows, 4, GDT_Byte, nullptr));
    if (!src) throw InputError(path, "cannot create the coloured map: " + errors.last_message());
    double gt[6] = {grid.origin_x, grid.spacing_m, 0.0, grid.origin_y, 0.0, -grid.spacing_m};
    src->SetGeoTransform(gt);
    src->SetProjection(crs_wkt.c_str());
    const GDALColorInterp interp[4] = {GCI_RedBand, GCI_GreenBand, GCI_BlueBand, GCI_AlphaBand};
    for (int b = 0; b < 4; ++b) {
        GDALRasterBand* band = src->GetRasterBand(b + 1);
        band->SetColorInterpretation(interp[b]);
        if (band->RasterIO(GF_Write, 0, 0, grid.cols, grid.rows, rgba.data() + b, grid.cols, grid.rows, GDT_Byte, 4,
                           std::size_t(grid.cols) * 4, nullptr) != CE_None)
            throw InputError(path, "cannot fill the coloured map: " + errors.last_message());
    }
    OGRSpatialReference wgs84;
    wgs84.SetWellKnownGeogCS("WGS84");
    char* wgs84_wkt = nullptr;
    wgs84.exportToWkt(&wgs84_wkt);
    const std::string target_wkt = wgs84_wkt ? wgs84_wkt : "";
    CPLFree(wgs84_wkt);
    // Nearest neighbour keeps the map's colours and its transparent border exact.
    GDALDatasetH warped = GDALAutoCreateWarpedVRT(src.get(), crs_wkt.c_str(), target_wkt.c_str(), GRA_NearestNeighbour,
                                                  0.0, nullptr);
    if (!warped) throw InputError(path, "cannot warp the map to WGS84: " + errors.last_message());
    write_file_atomically(path, [&](const std::string& temp) {
        // The driver writes a KMZ when the name ends in .kmz, and GDAL's zip paths end at the first ".kmz" of a
        // name: the temporary's name without dots, with .kmz once at the end.
        const fs::path t(temp);
        std::string stem = t.filename().string();
        std::replace(stem.begin(), stem.end(), '.', '_');
        const std::string kmz = (t.parent_path() / (stem + ".kmz")).string();
        CPLStringList options;
        options.SetNameValue("FORMAT", "PNG");
        options.SetNameValue("NAME", name.c_str());
        GDALDataset* out = kml->CreateCopy(kmz.c_str(), GDALDataset::FromHandle(warped), FALSE, options.List(),
                                           nullptr, nullptr);
        const bool ok = out != nullptr && !errors.failed();
        if (out) GDALClose(out);
        if (!ok || std::rename(kmz.c_str(), temp.c_str()) != 0) {
            std::remove(kmz.c_str());
            throw InputError(path, "cannot write the KML super-overlay: " + errors.last_message());
        }
    });
    GDALClose(warped);
}

std::vector<PathFeature> path_features(const std::vector<raytrace::ReceiverResult>& results,
                                       const std::vector<Vec3>& receivers, const raytrace::Source& source,
                                       const Vec3& origin) {
    UMBRA_CHECK(results.size() == receivers.size(), "one result per receiver");
    std::vector<PathFeature> features;
    for (std::size_t i = 0; i < results.size(); ++i)
        for (std::size_t k = 0; k < results[i].paths.size(); ++k) {
            const raytrace::Path& p = results[i].paths[k];
            PathFeature f;
            f.rx = i, f.path = k, f.type = raytrace::path_type_name(p);
            f.delay_ns = p.length_m / speed_of_light_m_s * 1e9;
            f.excess_delay_ns = p.excess_delay_s * 1e9;
            f.power_db = power_db(std::norm(p.amplitude) + std::norm(p.amplitude_cross));
            const Vec3 first = p.interactions.empty() ? receivers[i] : p.interactions.front().point;
            f.points.push_back(source.kind == raytrace::Source::Kind::point
                                   ? source.position
                                   : first - p.departure * geojson_plane_wave_lead_m);
            for (const auto& it : p.interactions) f.points.push_back(it.point);
            f.points.push_back(receivers[i]);
            for (Vec3& v : f.points) v = v + origin;
            features.push_back(std::move(f));
        }
    return features;
}

std::string format_paths_geojson(const std::vector<PathFeature>& paths, const std::string& crs_wkt) {
    std::string crs_name;
    if (!crs_wkt.empty()) {
        OGRSpatialReference srs;
        if (srs.importFromWkt(crs_wkt.c_str()) == OGRERR_NONE) {
            srs.AutoIdentifyEPSG();
            const char* auth = srs.GetAuthorityName(nullptr);
            const char* code = srs.GetAuthorityCode(nullptr);
            if (auth && code) crs_name = std::string("urn:ogc:def:crs:") + auth + "::" + code;
        }
        if (crs_name.empty()) crs_name = crs_wkt;
    }
    const auto escape = [](const std::string& s) {
        std::string o;
        for (char c : s) {
            if (c == '"' || c == '\\') o += '\\', o += c;
            else if (static_cast<unsigned char>(c) < 0x20) o += ' ';
            else o += c;
        }
        return o;
    };
    std::string out = "{\"type\":\"FeatureCollection\",\"name\":\"paths\",";
    if (!crs_name.empty()) out += "\"crs\":{\"type\":\"name\",\"properties\":{\"name\":\"" + escape(crs_name) + "\"}},";
    out += "\"features\":[\n";
    char b[256];
    for (std::size_t i = 0; i < paths.size(); ++i) {
        const PathFeature& p = paths[i];
        out += "{\"type\":\"Feature\",\"properties\":{";
        std::snprintf(b, sizeof b, "\"rx\":%zu,\"path\":%zu,\"type\":\"%s\",\"delay_ns\":%.4f,\"excess_delay_ns\":%.4f,"
                      "\"power_db\":%.3f},\"geometry\":{\"type\":\"LineString\",\"coordinates\":[",
                      p.rx, p.path, escape(p.type).c_str(), p.delay_ns, p.excess_delay_ns, p.power_db);
        out += b;
        for (std::size_t k = 0; k < p.points.size(); ++k) {
            std::snprintf(b, sizeof b, "%s[%.3f,%.3f,%.3f]", k ? "," : "", p.points[k].x, p.points[k].y, p.points[k].z);
            out += b;
        }
        out += i + 1 < paths.size() ? "]}},\n" : "]}}\n";
    }
    out += "]}\n";
    return out;
}

}  // namespace umbra::scenarios
