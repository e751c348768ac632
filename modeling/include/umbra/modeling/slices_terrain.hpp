// Terrain from iso-altitude contours (thesis §4.2.2.1, without the human operator): contour closing along the map
// rectangle (Algorithm 4, automated), the slice reconstruction between levels, and scoring against a grid.
#pragma once
#include <string>
#include <vector>

#include "umbra/geo/contours.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/base/mesh.hpp"
#include "umbra/modeling/slices.hpp"

namespace umbra::modeling {

/// One iso-line (geo's contour line, metres): an open polyline ending on the map rectangle, or a closed ring (no
/// closing repetition); a ring traced around a single grid node comes as one point (closed: a spot height).
using IsoLine = geo::ContourLine;

struct MapRect {
    double x0 = 0, y0 = 0, x1 = 0, y1 = 0;  ///< metres; x0 < x1, y0 < y1
};

struct ContourTerrainOptions {
    MapRect rect;                  ///< the map rectangle; all zero: the bounding box of the lines
    double border_tolerance_m = 1e-6;  ///< an end closer than this to the rectangle lies on it
    /// Reconstruct the stack of closed regions as a closed solid too (`ContourTerrain::report`); the surface does
    /// not depend on it.
    bool closed_solid = true;
};

/// The tiling of the terrain surface between levels (see terrain_from_contours).
struct TerrainTilingReport {
    std::size_t faces = 0;           ///< connected parts of the bands (between the lines and the rectangle)
    std::size_t cap_faces = 0;       ///< of them bounded by one level only: summits, depressions, the lowest part
    std::size_t steiner_points = 0;  ///< skeleton points: in flat triangles and at the midpoints of their chords
    std::size_t spot_heights = 0;    ///< one-point lines (rings around a single grid node) used as vertices
    std::size_t flat_triangles = 0;  ///< left with three vertices at one height (expected 0)
};

/// Where the time of terrain_from_contours went (CPU seconds of the calling thread).
struct ContourTerrainTimings {
    double repair_s = 0, join_s = 0, border_s = 0, closing_s = 0, tiling_s = 0, closed_solid_s = 0;
};

struct ContourTerrain {
    /// The terrain surface over the whole map rectangle, z up: a height field (one lifted planar triangulation),
    /// each slab between consecutive levels tiled over its band (see terrain_from_contours).
    TriangleMesh surface;
    TerrainTilingReport tiling;
    MapRect rect;                  ///< the map rectangle used
    ContourStack stack;            ///< the closed regions "above h" per level, plus a base slice
    ReconstructReport report;      ///< of the slice reconstruction of the stack as a closed solid (3-D BG tiling)
    std::vector<std::string> closing_notes;  ///< per level: the side chosen and the evidence; ambiguous cases
    std::size_t ambiguous_levels = 0;
    /// The border the lines are closed along, counter-clockwise: the map rectangle's four corners, or, when lines end
    /// inside the rectangle (at a NoData border of the DEM they were traced from), the data's own border (see
    /// terrain_from_contours). The surface covers exactly this polygon.
    std::vector<Vec2> border;
    bool data_border = false;             ///< the border is the data's own, not the rectangle
    std::size_t repaired_lines = 0;       ///< lines that crossed or touched themselves (coordinate rounding), repaired
    std::size_t dangling_ends = 0;        ///< open ends off the border: joined to a partner of their level, or left
    ContourTerrainTimings timings;
};

/// Closes the open lines of every level along the rectangle so that the enclosed region is the area above that
/// level. Rule (documented, no operator): the border between consecutive line ends alternates above/below; the
/// parity is the one under which more vertices of higher levels fall inside and of lower levels outside; a tie
/// picks the smaller region and is reported. A closed ring is a summit unless the nearest enclosing ring of
/// another level is higher (a depression). The surface: the slab between consecutive levels h < h' is tiled over
/// its band region(h) \ region(h') by the lifted constrained Delaunay triangulation of the band's lines; flat
/// triangles (three vertices on one level) get Steiner points on the band's skeleton (inside, and at the midpoints
/// of their chords) at the height interpolated from their distances to the band's two levels (Thibault & Gold
/// 2000), on the side of the level the closed regions say; spot heights are vertices; caps (a band part bounded by
/// one level: summit, depression, the lowest part of the map) continue the slope of the neighbouring levels,
/// bounded by half an interval. The stack is also reconstructed as a closed solid (`report`). Notes on crossing
/// lines (holes left in the surface) go to closing_notes.
/// Contour files as tools write them:
///  - Lines that end inside the rectangle (gdal_contour stops at NoData) are closed along the data's own border: the
///    constrained Delaunay triangulation of the line vertices is carved from its convex hull inwards (a chi-shape,
///    Duckham et al. 2008, "Efficient generation of simple polygons for characterizing the shape of a set of points
///    in the plane", Pattern Recognition 41(10)), never across a line edge, keeping the region a disk; an edge
///    between two line ends stays unless the opposite vertex lies in its diametral circle (an end further along a
///    bay), any other edge goes when longer than 4 median line-edge lengths. The region's boundary passes through
///    the line ends and is the border (`border`, `data_border`). An end the carving does not reach (an inner NoData
///    hole, a notch of the border) is joined to one of the 8 nearest such ends of its level, shortest joins first
///    over all levels, by a segment that crosses no line, the border or another join; an end left over is closed
///    at its nearest border point and stays a free end in the surface, whose face is then bounded by more than two
///    levels: a point there takes its height between its nearest level and the nearer of that level's neighbours
///    in the face. Ends off the border are counted (`dangling_ends`).
///  - Lines that cross or touch themselves (coordinate rounding) are cut at the meeting point: a loop of some area
///    (a ring pinched at a saddle) becomes a ring of its own, a sliver (a rounding bow-tie) goes; they are counted
///    in `repaired_lines`; a sliver's vertices stay as spot heights.
/// Everything is computed in a local frame (the input minus a whole-metre origin at the centre of the data, snapped
/// to 2^-10 m), so results and time do not depend on where the coordinates lie: a translated map gives the same
/// triangles; outputs are in the input's coordinates (moved by at most half a millimetre by the snapping).
/// Throws InputError for fewer than 2 levels or lines of different levels that cross.
ContourTerrain terrain_from_contours(const std::vector<IsoLine>& lines, const ContourTerrainOptions& options = {});

struct HeightScore {
    std::size_t nodes = 0, missed = 0;  ///< grid nodes scored / outside the surface
    double rms_m = 0, max_m = 0, mean_m = 0;
    std::vector<double> error_m;        ///< per grid node (row-major), surface − grid; NaN where not scored
};

/// RMS and max of `a.error_m` over the nodes where both `a` and `b` have a value (compares methods fairly).
HeightScore common_nodes(const HeightScore& a, const HeightScore& b);

/// Vertical error of a terrain mesh (top-most surface over each node) against the valid nodes of `grid`, whose node
/// coordinates are taken as they are (no origin shift).
HeightScore score_against_grid(const TriangleMesh& surface, const geo::ElevationGrid& grid);

/// The lines of contour-line files read through OGR (geo::read_contour_lines: GeoJSON, Shapefile, ...), e.g.
/// iso_lines_from(geo::read_contour_lines(path, "elev")).
std::vector<IsoLine> iso_lines_from(const geo::ContourLines& lines);

/// Samples the top-most surface at the nodes (cell centres) of a grid whose outer nodes lie on `rect`'s sides, with
/// spacing `cell_m` rounded so that whole cells span the rectangle from node to node (the pixels reach half a cell
/// beyond it, so that a terrain faceted on the nodes covers the whole rectangle); nodes the surface does not cover
/// are invalid. No CRS is set.
/// Throws InputError for cell_m <= 0, an empty rectangle or more than 1e8 nodes.
geo::ElevationGrid grid_from_surface(const TriangleMesh& surface, const MapRect& rect, double cell_m);

/// The usual GIS baseline: a constrained Delaunay TIN of the contour vertices (z = level), contour edges forced.
TriangleMesh contour_tin(const std::vector<IsoLine>& lines);

}  // namespace umbra::modeling
