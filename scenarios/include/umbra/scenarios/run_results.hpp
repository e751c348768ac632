// A study's results in memory, for callers that script studies (the Python bindings): what the output files are
// written from, kept when RunOptions::results is set.
#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "umbra/base/vec.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/raytrace/tracer.hpp"

namespace umbra::scenarios {

struct RunResults {
    Vec3 origin;                       ///< local frame origin in the scene CRS (local = CRS − origin)
    std::string crs_wkt;               ///< the scene CRS (empty: local metres)
    std::vector<Vec3> positions;       ///< receivers, local frame, in receivers.csv order
    std::vector<std::string> names;    ///< "" for grid receivers
    std::vector<std::int64_t> cell;    ///< cell of each receiver in `coverage`, −1 for named points
    /// The receiver grid's georeferencing; a coverage study's bands as coverage.tif has them (NaN: no receiver).
    /// A GNSS study leaves the bands empty (its per-receiver figures are in `figures`).
    geo::RasterGrid coverage;
    // Coverage study (run_study):
    raytrace::Source source;           ///< as traced (local frame)
    std::vector<raytrace::ReceiverResult> receivers;   ///< per receiver, with its paths
    std::vector<std::string> material_names;           ///< RayScene::materials() names, by index
    std::vector<std::size_t> cir_receivers;            ///< the receivers cir.csv lists (or would list)
    // GNSS study (run_gnss_study): per receiver, in gnss.tif's band order (availability_pct, mean_los, ...).
    std::vector<std::pair<std::string, std::vector<double>>> figures;
};

/// Free-space path gain [dB] at the receiver's distance from the source (plane wave: at the range), matched
/// antennas: receivers.csv rel_free_space_db = path_gain_db − this.
double free_space_gain_db(const raytrace::Source& source, const Vec3& receiver_local);

/// Azimuth (clockwise from grid north, [0, 360)) and elevation of a unit direction of travel k, degrees (paths.csv
/// departure angles; arrival angles are those of −arrival).
struct AzimuthElevation {
    double az_deg = 0, el_deg = 0;
};
AzimuthElevation direction_az_el(const Vec3& k);

}  // namespace umbra::scenarios
