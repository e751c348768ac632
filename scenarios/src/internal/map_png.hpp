// The value-map picture of png.cpp, shared with the GNSS layer maps (gnss_plots.cpp), so that every map umbra draws
// has the same frame: coordinate ticks, scale bar, grid-north arrow, colour bar.
#pragma once
#include <string>
#include <vector>

#include "umbra/geo/raster.hpp"

namespace umbra::scenarios::internal {

/// `values` (cols·rows) of `grid` in viridis over [min, max] (`reverse`: low values bright; min == max: the
/// automatic range of coverage.png), NaN grey ("no receiver"); with a non-empty `no_path_label`, NaN where the grid
/// has a receiver (its `path_category` band is finite) and values ≤ −300 are drawn white and named so, and are left
/// out of the automatic range.
void write_scalar_map(const std::string& path, const geo::RasterGrid& grid, const std::vector<float>& values,
                      const std::string& title, const std::string& unit, double min, double max,
                      const std::string& no_path_label, bool reverse);

}  // namespace umbra::scenarios::internal
