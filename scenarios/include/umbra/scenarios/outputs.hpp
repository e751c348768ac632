// Writers for a coverage study's outputs: coverage.tif, the coverage PNGs and scene.glb. Every file is written
// atomically (umbra/base/files.hpp): a reader never sees a half-written file.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "umbra/base/mesh.hpp"
#include "umbra/geo/raster.hpp"

namespace umbra::scenarios {

/// coverage.tif: the grid's bands as a Float32 GeoTIFF (geo::write_geotiff), in the grid's order — for a study run
/// 1 path_gain_db, 2 los, 3 n_paths, 4 power_dbm, then the multipath bands — each with its description and unit,
/// NoData = −9999 where there is no receiver, the scene CRS `crs_wkt` (none when empty) and the grid's
/// georeferencing. LZW with the floating-point predictor, band-interleaved, tiled from 512 × 512 cells on.
void write_coverage_geotiff(const std::string& path, const geo::RasterGrid& grid, const std::string& crs_wkt);

/// coverage.png: the grid's band "path_gain_db" mapped through a perceptual colour map (viridis), NoData grey, a
/// colour bar labelled in dB (with a triangle at an end when values lie beyond it), a title line (UTF-8; ASCII plus
/// ° — – − × · µ are drawn) and a scale bar. The map is scaled by an integer factor to about 800 px on its longer side.
/// `min_db == max_db` picks the 2nd–98th percentile range, widened downwards to at least 20 dB.
void write_coverage_png(const std::string& path, const geo::RasterGrid& grid, const std::string& title,
                        double min_db, double max_db);

/// A coverage band as a PNG laid out as coverage.png: `values` (cols·rows; NaN where no receiver, grey; with a
/// non-empty `no_path_label`, values ≤ −300 — the tracer's "no path of this kind" — are drawn white and named so
/// in the legend, and left out of the automatic range), the colour bar labelled `unit`. `min_db == max_db`: the
/// automatic range as for coverage.png.
void write_band_png(const std::string& path, const geo::RasterGrid& grid, const std::vector<float>& values,
                    const std::string& title, const std::string& unit, double min_db, double max_db,
                    const std::string& no_path_label);

/// One automatic colour range for several bands (so that their maps compare): the 2nd–98th percentile of their
/// pooled values other than NaN and ≤ −300, widened downwards to at least 20 dB.
std::pair<double, double> band_png_range(const std::vector<const std::vector<float>*>& bands);

/// scene.glb: binary glTF 2.0, one mesh, one primitive per surface kind with a coloured material, positions in the
/// local frame as float (glTF's y-up convention: glTF (x, y, z) = local (x, z, −y)).
void write_scene_glb(const std::string& path, const TriangleMesh& mesh);

}  // namespace umbra::scenarios
