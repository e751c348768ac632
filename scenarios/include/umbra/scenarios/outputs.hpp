// Writers for a coverage study's outputs: coverage.tif, the coverage PNGs and scene.glb. Every file is written
// atomically (umbra/base/files.hpp): a reader never sees a half-written file.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "umbra/base/mesh.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "umbra/scenarios/scenario.hpp"

namespace umbra::scenarios {

/// Codes of the coverage band `path_category`: what reaches the receiver.
enum class PathCategory {
    los = 0,             ///< the direct path (whatever else arrives)
    reflected_only = 1,  ///< no direct path and no diffracted path, one or more reflected paths
    diffracted = 2,      ///< no direct path, one or more paths with an edge diffraction
    no_path = 3,         ///< nothing reaches the receiver
};
/// Category names of `path_category` ("LOS", "reflected only", "diffracted", "no path") and of
/// `strongest_path_type` ("LOS", "R", "RR", "R3+", "D", "RD", "DR", "other"), by code.
const std::vector<std::string>& path_category_names();
const std::vector<std::string>& strongest_path_type_names();

/// Turns the tracer's "no path" into no value, once the coverage bands are filled: every band in dB, dBm or ns
/// becomes NaN (NoData in coverage.tif) where the receiver has no path (`n_paths` = 0), and a dB band also where its
/// kind of path is missing (a value ≤ −300 dB: no reflected path in `reflection_co_db`, …). Appends the band
/// `path_category` (PathCategory from `los`, `n_paths`, `n_diffracted`; NaN where there is no receiver), the band
/// that tells "no path" (3) from "no receiver" (NoData), and names the categories of it and of
/// `strongest_path_type`.
void mark_no_path(geo::RasterGrid& grid);
/// Dataset metadata of coverage.tif: UMBRA_SCENARIO, UMBRA_VERSION, FREQUENCY_HZ, SOURCE, POLARIZATION,
/// RECEIVER_POLARIZATION, EIRP_DBM, RECEIVER_HEIGHT_M, NO_PATH (what NoData means).
std::vector<std::pair<std::string, std::string>> coverage_metadata(const Scenario& scenario);

/// coverage.tif: the grid's bands as a Float32 GeoTIFF (geo::write_geotiff), in the grid's order — for a study run
/// 1 path_gain_db, 2 los, 3 n_paths, 4 power_dbm, then the multipath bands and `path_category` — each with its
/// description and unit, NoData = −9999 where there is no value, the grid's metadata, the scene CRS `crs_wkt` (none
/// when empty) and the grid's georeferencing. LZW with the floating-point predictor, band-interleaved, tiled from
/// 512 × 512 cells on. Returns the files written (the `.aux.xml` side-car with the category names included).
std::vector<std::string> write_coverage_geotiff(const std::string& path, const geo::RasterGrid& grid,
                                                const std::string& crs_wkt);

/// The coverage maps of a run into folder `dir`: coverage.tif (and its .aux.xml), coverage.png (`title`),
/// coverage.qml (the PNG's scale), coverage_category.png (band path_category) and, with output.kmz and a CRS,
/// coverage.kmz. Returns the files written. `grid` has been through mark_no_path. `geotiff` false: no coverage.tif
/// (a distributed run's tiled layout: the ranks wrote its tiles, distributed.hpp).
std::vector<std::string> write_coverage_maps(const std::string& dir, const Scenario& scenario,
                                             const geo::RasterGrid& grid, const std::string& crs_wkt,
                                             const std::string& title, bool geotiff = true);
/// coverage.png: the grid's band "path_gain_db" mapped through a perceptual colour map (viridis), white where a
/// receiver has no path (NaN with a finite `path_category`, or ≤ −300 dB), grey where there is no receiver, a colour
/// bar labelled in dB (with a triangle at an end when values lie beyond it), a title line (UTF-8; ASCII plus
/// ° — – − × · µ are drawn), coordinate ticks of the scene CRS, a grid-north arrow and a scale bar. The map is scaled
/// by an integer factor to about 800 px on its longer side. `min_db == max_db` picks the 2nd–98th percentile of the
/// receivers with a path, widened downwards to at least 20 dB.
void write_coverage_png(const std::string& path, const geo::RasterGrid& grid, const std::string& title,
                        double min_db, double max_db);

/// A coverage band as a PNG laid out as coverage.png: `values` (cols·rows; NaN where no receiver, grey; with a
/// non-empty `no_path_label`, NaN where the grid's `path_category` has a receiver and values ≤ −300 — "no path of
/// this kind" — are drawn white and named so in the legend, and left out of the automatic range), the colour bar
/// labelled `unit`. `min_db == max_db`: the
/// automatic range as for coverage.png.
void write_band_png(const std::string& path, const geo::RasterGrid& grid, const std::vector<float>& values,
                    const std::string& title, const std::string& unit, double min_db, double max_db,
                    const std::string& no_path_label);

/// The colour range of coverage.png: `output.png_range_db`, or the automatic one (the 2nd–98th percentile of the
/// path gains of the receivers that have a path, widened downwards to at least 20 dB). coverage.qml uses it too.
std::pair<double, double> coverage_png_range(const geo::RasterGrid& grid, const OutputConfig& output);
/// One stop of a map's colour scale: a value and its sRGB colour.
struct ColourStop {
    double value;
    std::array<std::uint8_t, 3> rgb;
};
/// The colour scale of every value map over [min, max]: viridis's 11 stops at min + k·(max − min)/10, between which
/// the pictures interpolate linearly in sRGB (as QGIS's interpolated colour ramp does).
std::vector<ColourStop> colour_scale_stops(double min_value, double max_value);
/// Colours of the path_category codes (LOS, reflected only, diffracted, no path).
const std::vector<std::array<std::uint8_t, 3>>& path_category_colours();
/// A categorical band as a picture laid out as coverage.png: each cell in the colour of its code (a reduced block in
/// its most frequent code), a legend with the names and the share of the receivers in each, grey where NaN.
void write_category_png(const std::string& path, const geo::RasterGrid& grid, const std::vector<float>& codes,
                        const std::vector<std::string>& names, const std::vector<std::array<std::uint8_t, 3>>& colours,
                        const std::string& title);

/// coverage.qml: a QGIS layer style for coverage.tif (QGIS loads `NAME.qml` beside `NAME.tif` as its default style):
/// band 1 as single-band pseudocolour, an interpolated colour ramp with exactly colour_scale_stops(min_db, max_db)
/// (the scale of coverage.png), values beyond drawn in the end colours, NoData transparent.
void write_coverage_qml(const std::string& path, double min_db, double max_db);
/// coverage.kmz: the coloured path-gain map (coverage.png's scale, no value transparent) warped to WGS84 and written
/// by GDAL's KML super-overlay driver (a KMZ of PNG tiles with regions) for Google Earth. Throws InputError when the
/// grid has no CRS or GDAL fails.
void write_coverage_kmz(const std::string& path, const geo::RasterGrid& grid, const std::string& crs_wkt,
                        double min_db, double max_db, const std::string& name);

/// One path for paths.geojson: its mechanism ("LOS", "R", "RD", …), vertices from the source to the receiver in
/// the scene CRS, delay, co + cross power and the receiver index.
struct PathFeature {
    std::size_t rx = 0, path = 0;
    std::string type;
    std::vector<Vec3> points;
    double delay_ns = 0, excess_delay_ns = 0, power_db = 0;
};
/// paths.geojson: a FeatureCollection of 3-D LineStrings in the scene CRS (the 2008 GeoJSON `crs` member names it:
/// "urn:ogc:def:crs:EPSG::CODE", or the WKT when it has no EPSG code; RFC 7946 readers that assume WGS84 need a
/// reprojection, GDAL/QGIS read the `crs`), properties rx, path, type, delay_ns, excess_delay_ns, power_db.
std::string format_paths_geojson(const std::vector<PathFeature>& paths, const std::string& crs_wkt);
/// Length of the first segment of a plane-wave path in paths.geojson: the wave comes from the satellite's direction,
/// and the line starts this far before its first point.
inline constexpr double geojson_plane_wave_lead_m = 100.0;
/// The traced paths as PathFeatures in the scene CRS (`origin` added to the local frame): source (a point source's
/// position; for a plane wave the point geojson_plane_wave_lead_m before the first point, against the departure
/// direction), the interaction points, the receiver (`receivers[i]`, local).
std::vector<PathFeature> path_features(const std::vector<raytrace::ReceiverResult>& results,
                                       const std::vector<Vec3>& receivers, const raytrace::Source& source,
                                       const Vec3& origin);

/// One automatic colour range for several bands (so that their maps compare): the 2nd–98th percentile of their
/// pooled values other than NaN and ≤ −300, widened downwards to at least 20 dB.
std::pair<double, double> band_png_range(const std::vector<const std::vector<float>*>& bands);

/// scene.glb: binary glTF 2.0, one mesh, one primitive per surface kind with a coloured material, positions in the
/// local frame as float (glTF's y-up convention: glTF (x, y, z) = local (x, z, −y)).
void write_scene_glb(const std::string& path, const TriangleMesh& mesh);

}  // namespace umbra::scenarios
