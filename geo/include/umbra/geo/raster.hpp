// North-up rasters: elevation grids read from any GDAL raster, and Float32 result grids written as GeoTIFF.
// GDAL stays behind the interface.
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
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
    std::string reprojection;           ///< "" or what the reader did ("resampled from 'WGS 84' … to EPSG:32632 …")
    /// The input's own pixels, when the nodes above are not them (a geographic raster resampled to metres): every
    /// valid source pixel's centre projected exactly into this grid's CRS, with its height. Empty when the nodes are
    /// the input's pixels. The certificate measures the terrain against these, not against the resampled nodes.
    struct Samples {
        std::vector<double> x, y, height_m;
        std::size_t size() const { return x.size(); }
    } source_pixels;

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

/// How read_elevation_grid turns a geographic (longitude/latitude) raster into metres.
enum class Resampling { bilinear, nearest };

/// Options of read_elevation_grid (the scenario's [terrain] keys crs, resample, resample_cell_m).
struct ElevationReadOptions {
    /// CRS of a raster that carries none (anything OGR's SetFromUserInput reads: "EPSG:4326", WKT, PROJ strings), or
    /// "local" for a grid that really is in local metres without CRS. "" = none given: a raster without CRS whose
    /// coordinates look like degrees (every x in [-180, 360], every y in [-90, 90], pixels < 0.05) is refused.
    /// A raster that has a CRS and a different one given here is refused too (no silent override).
    std::string assign_crs;
    /// Geographic rasters only: bilinear (a node has a height only when all four source pixels around it have one)
    /// or nearest (the pixel the node falls in). NoData is never filled. Unset: bilinear. Set (like resample_cell_m)
    /// for a raster already in metres, it is refused: nothing would be resampled.
    std::optional<Resampling> resampling;
    /// Geographic rasters only: the metric cell of the resampled grid; 0 = the source pixel's smaller side in metres
    /// at the raster's centre (keeps about the source resolution).
    double resample_cell_m = 0;
};

/// Reads a single-band elevation raster (GeoTIFF, ESRI ASCII, a GDAL VRT, anything GDAL opens; GDAL virtual paths
/// such as "/vsigzip/dem.asc.gz" or "/vsizip/tiles.zip/dem.tif" too).
/// A geographic (lat/lon) raster is resampled to the UTM zone of its centre (ElevationReadOptions: bilinear or
/// nearest, at about the source resolution unless a cell is given; NoData stays NoData and is never filled; every
/// node is placed by an exact inverse projection); `reprojection` says what was done and `source_pixels` keeps the
/// input's own pixels so that the result can be checked against them.
/// Throws InputError naming the file when it cannot be opened, has no band, a non-north-up geotransform, or no valid
/// node at all; when the path is not a regular file (a FIFO, a device, a directory) or beyond 16 GiB; when it has no
/// CRS and looks geographic (see assign_crs); and when the grid breaks a limit above (the message names the cell
/// (col, row) and value of an out-of-range height, or the memory the grid would need). NoData and non-finite values
/// become invalid nodes.
ElevationGrid read_elevation_grid(const std::string& path, const ElevationReadOptions& options = {});

/// Several rasters as one grid: each is read as by read_elevation_grid (before any resampling), the tiles are merged
/// by mosaic_grids in their own CRS and lattice, and the mosaic is resampled once if it is geographic, so that seams
/// stay exact. One path is the same as read_elevation_grid. Throws InputError as read_elevation_grid and mosaic_grids.
ElevationGrid read_elevation_tiles(const std::vector<std::string>& paths, const ElevationReadOptions& options = {});

/// Merges north-up tiles of one CRS and cell size whose node lattices line up (tiles may share a row or column of
/// nodes, or abut) into one grid covering their bounding box: nodes no tile covers are NoData; a node given by several
/// tiles takes the first valid value (shared seams agree to 1e-6 m, else InputError names the two tiles). Faceting the
/// mosaic gives one surface: no crack and no duplicated vertex along a seam.
/// Throws InputError for an empty list, different cell sizes or CRS, or lattices offset by a fraction of a cell.
ElevationGrid mosaic_grids(const std::vector<ElevationGrid>& tiles);

/// One named layer of a RasterGrid: Float32 values, row-major from the north, NaN (or any non-finite value) where
/// there is no value.
struct RasterBand {
    std::string name;            ///< band description in the GeoTIFF ("path_gain_db")
    std::string unit;            ///< GDAL unit type ("dB", "dBm", "ns"); "" for none (counts, flags, codes)
    std::vector<float> values;   ///< cols·rows values
    /// Names of the integer codes 0, 1, … of a categorical band (GDAL category names, kept in the GeoTIFF's
    /// `.aux.xml` side-car); empty for a band of measurements.
    std::vector<std::string> categories = {};
};

/// A north-up grid of square cells carrying named bands: the one raster type for results. Cell (col, row) is
/// centred at x = origin_x + (col + 0.5)·spacing_m, y = origin_y − (row + 0.5)·spacing_m (pixel-is-area, as GDAL);
/// row 0 is the northernmost row. Coordinates are in the scene CRS (metres).
struct RasterGrid {
    int cols = 0, rows = 0;
    double origin_x = 0, origin_y = 0;  ///< top-left corner of the top-left cell
    double spacing_m = 1;               ///< cell side, > 0
    std::vector<RasterBand> bands;      ///< written in this order (bands 1, 2, …)
    /// Dataset metadata (GDAL's default domain: KEY=value), written in this order: what the grid is of (frequency,
    /// source, software version …).
    std::vector<std::pair<std::string, std::string>> metadata = {};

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
    bool tiled = false;             ///< 256×256 tiles whatever the size (TILED=YES)
};

/// Writes `grid` as a Float32 GeoTIFF at `path`, atomically (umbra/base/files.hpp): one band per grid band, in order,
/// each with its description, its unit type when it has one, and NoData = −9999 where the value is not finite; the
/// grid's metadata items; PHOTOMETRIC=MINISBLACK with band 1 grey and the others undefined (so that GIS programs do
/// not read bands 1–3 as red, green, blue); the geotransform of the cell corners, raster type pixel-is-area, and the
/// CRS `crs_wkt` (none when empty). The category names of categorical bands go into `PATH.aux.xml` (GDAL's PAM
/// side-car, which GDAL and QGIS read with the file; GeoTIFF has no tag for them), written only when a band has them.
/// Returns the files written (`path`, and the side-car when written).
/// Throws InputError naming `path` for a WKT that cannot be parsed or a GDAL failure (the previous file stays);
/// InternalError for a grid without cells, without bands, with a spacing ≤ 0 or a band of the wrong size.
std::vector<std::string> write_geotiff(const std::string& path, const RasterGrid& grid, const std::string& crs_wkt,
                   const GeoTiffLayout& layout = {});

/// The NoData value of write_geotiff's files.
inline constexpr float geotiff_no_data = -9999.0f;

}  // namespace umbra::geo
