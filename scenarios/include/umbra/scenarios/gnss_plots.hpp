// Pictures of GNSS results: the sky plot (polar azimuth/elevation, obstruction mask, satellite tracks), map PNGs of
// study layers with a colour bar in their own unit, and time-series plots. Written atomically as PNG (GDAL).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "umbra/geo/raster.hpp"

namespace umbra::scenarios {

/// Directions blocked as seen from a point: cells of `az_cells` × `el_cells` over azimuth [0, 360) (true, clockwise
/// from north) and elevation [0, 90]; blocked[el_index · az_cells + az_index] = 1 when the ray through the cell's
/// centre hits the scene.
struct SkyMask {
    int az_cells = 0, el_cells = 0;
    std::vector<std::uint8_t> blocked;
};

/// One satellite's track; `state` per point: 0 unknown (no scene), 1 line of sight, 2 not in line of sight.
struct SkyTrack {
    std::string label;
    struct Point {
        double az_deg, el_deg;
        int state;
    };
    std::vector<Point> points;
};

/// Polar sky plot: zenith at the centre, the horizon on the outer circle, north up, east right; the mask in grey,
/// tracks as dots (green LOS, red NLOS, blue unknown) with the label at the track's highest point. Points below the
/// horizon are not drawn.
void write_sky_plot_png(const std::string& path, const std::string& title, const SkyMask* mask,
                        const std::vector<SkyTrack>& tracks);

/// Map of one band of `layer` (`values`: cols·rows, row-major from the north) in viridis over [min, max] (reversed
/// when `reverse`: low values bright), NaN grey, a colour bar labelled in `unit`, a title and a scale bar. Throws
/// InputError on write failure or min ≥ max.
void write_map_png(const std::string& path, const geo::RasterGrid& layer, const std::vector<float>& values,
                   const std::string& title, const std::string& unit, double min, double max, bool reverse = false);

/// One panel of a time-series plot: named series over the common x values (NaN = gap), lines or dots.
struct SeriesPanel {
    std::string y_label;
    struct Series {
        std::string name;
        std::vector<double> y;
    };
    std::vector<Series> series;
    bool dots = false;  ///< draw dots instead of lines (many series: e.g. per satellite)
};

/// Stacked panels sharing the x axis (`x_label`, e.g. "hours since 2012-10-31T00:00:00Z"); a legend per panel
/// when it has at most 8 series.
void write_time_series_png(const std::string& path, const std::string& title, const std::string& x_label,
                           const std::vector<double>& x, const std::vector<SeriesPanel>& panels);

}  // namespace umbra::scenarios
