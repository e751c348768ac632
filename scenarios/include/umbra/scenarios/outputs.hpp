// Writers for the study's outputs. Every file is written atomically: to "NAME.tmp-XXXX" beside it, then renamed.
#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "umbra/base/mesh.hpp"

namespace umbra::scenarios {

/// A north-up raster of receiver results. Cell (col,row) is centred at
/// x = origin_x + (col + 0.5)·spacing, y = origin_y − (row + 0.5)·spacing (scene CRS).
struct CoverageGrid {
    int cols = 0, rows = 0;
    double origin_x = 0, origin_y = 0, spacing_m = 1;
    std::vector<float> path_gain_db;   ///< NaN where there is no receiver
    std::vector<float> los;            ///< 1 / 0, NaN where no receiver
    std::vector<float> n_paths;        ///< NaN where no receiver
    std::vector<float> power_dbm;      ///< NaN where no receiver
    /// Further bands (5, 6, …) in order, each cols·rows values, NaN where no receiver.
    struct Band {
        std::string name, unit;
        std::vector<float> values;
    };
    std::vector<Band> extra;
};

/// Writes `path` and `contents` atomically (temp file + rename). Throws InputError naming the path on failure.
void write_file_atomically(const std::string& path, const std::string& contents);

/// coverage.tif: Float32 GeoTIFF, bands 1 path_gain_db, 2 los, 3 n_paths, 4 power_dbm, then `extra` (each with a band
/// description), NoData = −9999 where no receiver, the scene CRS and the grid's georeferencing.
void write_coverage_geotiff(const std::string& path, const CoverageGrid& grid, const std::string& crs_wkt);

/// coverage.png: path gain mapped through a perceptual colour map (viridis), NoData grey, a colour bar labelled in dB
/// (with a triangle at an end when values lie beyond it), a title line (UTF-8; ASCII plus ° — – − × · µ are drawn)
/// and a scale bar. The map is scaled by an integer factor to about 800 px on its longer side.
/// `min_db == max_db` picks the 2nd–98th percentile range, widened downwards to at least 20 dB.
void write_coverage_png(const std::string& path, const CoverageGrid& grid, const std::string& title,
                        double min_db, double max_db);

/// A coverage band as a PNG laid out as coverage.png: `values` (cols·rows; NaN where no receiver, grey; with a
/// non-empty `no_path_label`, values ≤ −300 — the tracer's "no path of this kind" — are drawn white and named so
/// in the legend, and left out of the automatic range), the colour bar labelled `unit`. `min_db == max_db`: the
/// automatic range as for coverage.png.
void write_band_png(const std::string& path, const CoverageGrid& grid, const std::vector<float>& values,
                    const std::string& title, const std::string& unit, double min_db, double max_db,
                    const std::string& no_path_label);

/// One automatic colour range for several bands (so that their maps compare): the 2nd–98th percentile of their
/// pooled values other than NaN and ≤ −300, widened downwards to at least 20 dB.
std::pair<double, double> band_png_range(const std::vector<const std::vector<float>*>& bands);

/// scene.glb: binary glTF 2.0, one mesh, one primitive per surface kind with a coloured material, positions in the
/// local frame as float (glTF's y-up convention: glTF (x, y, z) = local (x, z, −y)).
void write_scene_glb(const std::string& path, const TriangleMesh& mesh);

}  // namespace umbra::scenarios
