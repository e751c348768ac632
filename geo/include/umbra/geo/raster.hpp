// North-up rasters: elevation grids read from any GDAL raster, and Float32 result grids written as GeoTIFF.
// GDAL stays behind the interface.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace umbra::geo {

/// A north-up elevation grid. Values are at grid *nodes*; GDAL's pixel-is-area convention puts node (col,row) at the
/// centre of pixel (col,row):  x = origin_x + (col + 0.5)·cell_dx,  y = origin_y − (row + 0.5)·cell_dy.
/// Row 0 is the northernmost row. Heights in metres; `valid` is 0 where the source had NoData (or NaN).
struct ElevationGrid {
    int cols = 0, rows = 0;
    double origin_x = 0, origin_y = 0;  ///< top-left corner of the top-left pixel, CRS units (metres)
    double cell_dx = 1, cell_dy = 1;    ///< pixel size, both > 0, CRS units (metres)
    std::vector<double> height_m;       ///< rows·cols values, row-major from the north
    std::vector<std::uint8_t> valid;    ///< rows·cols flags
    std::string crs_wkt;                ///< empty for a grid without CRS (local metres)
    std::string source;                 ///< file it came from (for messages)
    std::string reprojection;           ///< "" or what the reader did ("reprojected from 'WGS 84' to EPSG:32632 …")

    std::size_t index(int col, int row) const { return std::size_t(row) * std::size_t(cols) + std::size_t(col); }
    double node_x(int col) const { return origin_x + (col + 0.5) * cell_dx; }
    double node_y(int row) const { return origin_y - (row + 0.5) * cell_dy; }
    bool is_valid(int col, int row) const { return valid[index(col, row)] != 0; }
    std::size_t void_count() const;
};

/// Limits of read_elevation_grid, so that no input reaches the float (Embree) scene frame or memory unchecked:
/// heights: |h| <= 1e5 m (the Mariana Trench is -11 km, Everest 8.8 km; the margin keeps surfaces of other bodies
/// and datum offsets); the grid origin within 1e8 m of its CRS's origin (no Earth CRS goes beyond ~4e7 m); cells of
/// [1e-3, 1e5] m; an extent of at most 1e6 m per axis (float resolution there is 6 cm); and the memory budget
/// (base/memory_budget.hpp, --max-memory) at 9 bytes a node (a double height and a validity flag).
constexpr double k_max_abs_height_m = 1e5;
constexpr double k_max_abs_origin_m = 1e8;
constexpr double k_min_cell_m = 1e-3;
constexpr double k_max_cell_m = 1e5;
constexpr double k_max_extent_m = 1e6;
constexpr double k_grid_bytes_per_node = 9;

/// Reads a single-band elevation raster (GeoTIFF, ESRI ASCII, anything GDAL opens).
/// A geographic (lat/lon) raster is warped in memory to the UTM zone of its centre (bilinear; NoData stays NoData;
/// `reprojection` says so), so cells are metres, possibly non-square.
/// Throws InputError naming the file when it cannot be opened, has no band, a non-north-up geotransform, or no valid
/// node at all; when the path is not a regular file (a FIFO, a device, a directory) or beyond 16 GiB; and when the
/// grid breaks a limit above (the message names the cell (col, row) and value of an out-of-range height, or the
/// memory the grid would need). NoData and non-finite values become invalid nodes.
ElevationGrid read_elevation_grid(const std::string& path);

/// One named layer of a RasterGrid: Float32 values, row-major from the north, NaN (or any non-finite value) where
/// there is no value.
struct RasterBand {
    std::string name;            ///< band description in the GeoTIFF ("path_gain_db")
    std::string unit;            ///< GDAL unit type ("dB", "dBm", "ns"); "" for none (counts, flags, codes)
    std::vector<float> values;   ///< cols·rows values
};

/// A north-up grid of square cells carrying named bands: the one raster type for results. Cell (col, row) is
/// centred at x = origin_x + (col + 0.5)·spacing_m, y = origin_y − (row + 0.5)·spacing_m (pixel-is-area, as GDAL);
/// row 0 is the northernmost row. Coordinates are in the scene CRS (metres).
struct RasterGrid {
    int cols = 0, rows = 0;
    double origin_x = 0, origin_y = 0;  ///< top-left corner of the top-left cell
    double spacing_m = 1;               ///< cell side, > 0
    std::vector<RasterBand> bands;      ///< written in this order (bands 1, 2, …)

    std::size_t cell_count() const { return std::size_t(cols) * std::size_t(rows); }
    double cell_x(int col) const { return origin_x + (col + 0.5) * spacing_m; }
    double cell_y(int row) const { return origin_y - (row + 0.5) * spacing_m; }

    /// The same cells without any band.
    RasterGrid cells_only() const { return {cols, rows, origin_x, origin_y, spacing_m, {}}; }
    /// Appends a band of cols·rows NaN and returns it (the reference lasts until the next band is added).
    RasterBand& add_band(const std::string& name, const std::string& unit);
    /// The band called `name`, or nullptr.
    const RasterBand* find_band(const std::string& name) const;
    /// The band called `name`; a missing band is a bug of the caller (InternalError).
    const RasterBand& band(const std::string& name) const;
};

/// How write_geotiff lays out the file (GDAL GTiff creation options). Every file is LZW-compressed.
struct GeoTiffLayout {
    bool float_predictor = false;   ///< PREDICTOR=3: floating-point horizontal differencing, LZW then compresses better
    bool band_interleaved = false;  ///< INTERLEAVE=BAND (one band after the other); false: GDAL's PIXEL interleaving
    bool bigtiff_if_safer = false;  ///< BIGTIFF=IF_SAFER: BigTIFF when the file might exceed 4 GiB
    int tiled_from_cells = 0;       ///< 256×256 tiles when cols and rows are both ≥ this; 0: strips whatever the size
};

/// Writes `grid` as a Float32 GeoTIFF at `path`, atomically (umbra/base/files.hpp): one band per grid band, in order,
/// each with its description, its unit type when it has one, and NoData = −9999 where the value is not finite; the
/// geotransform of the cell corners, raster type pixel-is-area, and the CRS `crs_wkt` (none when empty).
/// Throws InputError naming `path` for a WKT that cannot be parsed or a GDAL failure (the previous file stays);
/// InternalError for a grid without cells, without bands, with a spacing ≤ 0 or a band of the wrong size.
void write_geotiff(const std::string& path, const RasterGrid& grid, const std::string& crs_wkt,
                   const GeoTiffLayout& layout = {});

/// The NoData value of write_geotiff's files.
inline constexpr float geotiff_no_data = -9999.0f;

}  // namespace umbra::geo
