// Types and steps shared by the translation units of join_buildings (buildings.hpp). Private to the modeling
// module. All coordinates are local (scene CRS minus the terrain mesh's origin), in metres; rings are vertex lists
// without the closing repetition, outer rings counter-clockwise, holes clockwise once validated.
//   building_rings.cpp        footprints validated, cleaned, oriented and clipped to the terrain
//   building_blocks.cpp       touching footprints united into blocks; stepped roofs split into cells
//   building_placement.cpp    vertices moved off the grid's lines; outlines located on the terrain
//   building_terrain_cut.cpp  ground vertices on the outline; terrain triangles kept, cut and re-triangulated
//   building_extrusion.cpp    walls, step walls and roofs
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "umbra/base/geometry2d.hpp"
#include "umbra/modeling/buildings.hpp"

namespace umbra::modeling::internal {

// ---- shared vocabulary

/// Formatting of local points as scene-CRS coordinates in messages: "(x, y)" with 2 decimals.
struct Where {
    Vec3 origin;  ///< the terrain mesh's origin (scene CRS)
    std::string operator()(Vec2 p) const;
};

/// Records a rejected footprint (JoinResult::rejected); `is_input_error` lets join_buildings throw instead when
/// asked to fail on bad buildings.
using Reject = std::function<void(const std::string& id, const std::string& reason, bool is_input_error)>;

/// Bit-for-bit equal plane coordinates.
inline bool same_xy(Vec2 a, Vec2 b) { return a.x == b.x && a.y == b.y; }

// One flat part of a stepped roof, in local coordinates (its vertices on the block's outline are outline vertices).
struct CellDraft {
    std::string id;  // footprint ids of this height inside it
    Rings rings;     // outer CCW, holes CW, as CGAL gave them
    double height_m = 0;
};

// A footprint, then a block of united footprints, on its way into the scene (local coordinates, metres).
struct Candidate {
    std::string id;                // footprint id, or "a+b+c" for a block
    Rings rings;                   // outer CCW, holes CW
    double height_m = 0;           // requested height above ground (a block: its tallest member's)
    double area = 0;               // m², holes subtracted (compute_box)
    Vec2 lo, hi;                   // bounding box of the outer ring (compute_box)
    std::size_t members = 1;       // footprints united into it
    std::vector<CellDraft> cells;  // empty: one flat roof at height_m
};

// ---- rings (building_rings.cpp)

/// Closed segments a–b and c–d share a point (plain floating-point orientation).
bool segments_touch(Vec2 a, Vec2 b, Vec2 c, Vec2 d);

/// The ring without consecutive vertices closer than 1e-6 m and without a closing repetition.
Ring without_repeats(const Ring& ring);

/// Validates and orients rings (outer CCW, holes CW). Returns "" or the reason (without the "building ID: " prefix).
std::string validate_rings(Rings& rings, const Where& where);

/// Bounding box of the outer ring and the area (m², holes subtracted) of `c`.
void compute_box(Candidate& c);

/// The two candidates lie within `tol` metres of each other (edges closer than tol, or one inside the other).
bool candidates_touch(const Candidate& a, const Candidate& b, double tol);

/// Step 1: footprints in local coordinates, cleaned, validated and oriented; the others rejected.
std::vector<Candidate> validate_footprints(const std::vector<geo::Footprint>& footprints, const Vec3& origin,
                                           const Where& where, const Reject& reject);

/// Step 1b: footprints leaving the window [lo, hi] (local) clipped to it; see the definition for the rules.
void clip_to_terrain(std::vector<Candidate>& cands, Vec2 lo, Vec2 hi, const Where& where, const Reject& reject,
                     std::vector<std::string>& clipped);

// ---- blocks and roof cells (building_blocks.cpp)

/// Removes what rounding leaves of cell rings (repeats, spikes, rings without area); see the definition.
void clean_cells(Candidate& b);

/// "" when the cells of `b` tile it (no crossing cell edges, areas adding up to the block's), else why not.
std::string cells_consistent(const Candidate& b, const Where& where);

/// Step 2: groups of touching/overlapping footprints united into blocks (overlaps, stepped roofs that fall back to
/// flat ones and merges recorded in `result`).
std::vector<Candidate> unite_touching(std::vector<Candidate>& cands, const JoinOptions& options, const Where& where,
                                      const Reject& reject, std::size_t& merged_groups, JoinResult& result);

// ---- placement (building_placement.cpp)

// The grid as seen from local coordinates: node (c, r) at (x0 + c·dx, y0 − r·dy).
struct GridFrame {
    double x0, y0, dx, dy;
    int cols, rows;
    double u(double x) const { return (x - x0) / dx; }
    double w(double y) const { return (y0 - y) / dy; }
    Vec2 node(int c, int r) const { return {x0 + c * dx, y0 - r * dy}; }
};

// Terrain point location through the block structure of facet_grid.
struct Locator {
    const TerrainMesh& terrain;
    GridFrame g;
    bool inside_triangle(std::size_t t, Vec2 p) const {
        const auto& tri = terrain.mesh.triangles[t];
        const auto& V = terrain.mesh.vertices;
        const Vec2 a{V[tri[0]].x, V[tri[0]].y}, b{V[tri[1]].x, V[tri[1]].y}, c{V[tri[2]].x, V[tri[2]].y};
        return orient(a, b, p) >= 0 && orient(b, c, p) >= 0 && orient(c, a, p) >= 0;
    }
    bool in_extent(Vec2 p) const {
        const double u = g.u(p.x), w = g.w(p.y);
        return u >= 0 && w >= 0 && u <= g.cols - 1 && w <= g.rows - 1;
    }
    // Triangle index containing p, or −1.
    std::int64_t locate(Vec2 p) const {
        const int c0 = int(std::floor(g.u(p.x))), r0 = int(std::floor(g.w(p.y)));
        static const int order[9][2] = {{0, 0}, {-1, 0}, {1, 0}, {0, -1}, {0, 1}, {-1, -1}, {1, -1}, {-1, 1}, {1, 1}};
        for (const auto& d : order) {
            const int c = c0 + d[0], r = r0 + d[1];
            if (c < 0 || r < 0 || c >= g.cols - 1 || r >= g.rows - 1) continue;
            const std::size_t cell = std::size_t(r) * std::size_t(g.cols - 1) + std::size_t(c);
            for (int k = 0; k < 2; ++k) {
                const std::int64_t t = terrain.cell_triangles[2 * cell + k];
                if (t >= 0 && inside_triangle(std::size_t(t), p)) return t;
            }
        }
        return -1;
    }
    double height_in(std::size_t t, Vec2 p) const {
        const auto& tri = terrain.mesh.triangles[t];
        const auto& V = terrain.mesh.vertices;
        const Vec2 a{V[tri[0]].x, V[tri[0]].y}, b{V[tri[1]].x, V[tri[1]].y}, c{V[tri[2]].x, V[tri[2]].y};
        const double det = orient(a, b, c);
        const double l1 = orient(c, a, p) / det, l2 = orient(a, b, p) / det, l0 = 1 - l1 - l2;
        return l0 * V[tri[0]].z + l1 * V[tri[1]].z + l2 * V[tri[2]].z;
    }
};

/// Key of the undirected mesh edge a–b: (min << 32) | max.
inline std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) {
    return (std::uint64_t(std::min(a, b)) << 32) | std::max(a, b);
}

// One footprint-edge × mesh-edge crossing.
struct Crossing {
    std::uint64_t edge;
    double t;  // along the mesh edge, from its lower to its higher vertex index
    double s;  // along the footprint edge
    Vec3 p;
};

// Everything the commit step needs for one building, computed without touching the shared mesh.
struct Placement {
    std::vector<std::vector<std::int64_t>> vertex_triangle;           // per ring, per vertex: containing triangle
    std::vector<std::vector<std::vector<Crossing>>> crossings;        // per ring, per edge: sorted by s
    std::vector<std::vector<std::vector<std::int64_t>>> piece_tri;    // per ring, per edge: triangle of each piece
};

/// Steps 3 and 4: vertices moved off the grid's lines, blocks that then touch dropped, outlines located on the
/// terrain. `placed[i]` goes with `placements[i]`.
void nudge_and_place(std::vector<Candidate>& blocks, const Locator& loc, const JoinOptions& options,
                     const Where& where, const Reject& reject, std::size_t& nudged_vertices,
                     std::vector<Candidate>& placed, std::vector<Placement>& placements,
                     std::vector<std::string>& flat_roofed);

// ---- terrain cut (building_terrain_cut.cpp) and extrusion (building_extrusion.cpp)

// A terrain triangle crossed by outlines: what its re-triangulation must respect.
struct CutTriangle {
    std::vector<std::array<std::uint32_t, 2>> segments;  // footprint pieces inside it (global vertex ids)
    std::vector<std::uint32_t> points;                   // footprint vertices inside it
    std::vector<std::int32_t> buildings;                 // candidates whose outline passes through it
};

// Steps 5–7: the scene under construction — one vertex list shared by terrain, walls and roofs, the crossings owned
// by their mesh edge, the terrain triangles cut by outlines, and the output triangles.
struct SceneBuilder {
    const TerrainMesh& terrain;
    const Locator& loc;
    const Where& where;
    JoinResult& result;
    std::vector<Vec3> vertices;
    std::unordered_map<std::uint64_t, std::vector<std::pair<double, std::uint32_t>>> edge_splits;  // sorted by t
    std::unordered_map<std::uint32_t, CutTriangle> cut;

    void add_tri(std::uint32_t a, std::uint32_t b, std::uint32_t c, SurfaceKind kind, std::int32_t owner) {
        result.mesh.triangles.push_back({a, b, c});
        result.mesh.kind.push_back(kind);
        result.mesh.building.push_back(owner);
    }

    /// Step 5: ground vertices of building `bi`, one per footprint vertex and one per crossing; returns the ordered
    /// ground vertices of each ring.
    std::vector<std::vector<std::uint32_t>> commit_ground(std::int32_t bi, const Candidate& b, const Placement& pl);
    /// Step 6a: uncut terrain triangles, kept unless under a building.
    void keep_uncut_terrain(const std::vector<Candidate>& placed);
    /// Step 6b: cut terrain triangles, re-triangulated; sub-triangles under a building dropped.
    void retriangulate_cut(const std::vector<Candidate>& placed);
    /// Step 6c: walls, step walls and roofs of one building (`stepped_cells` empty: one flat roof). False with `why`
    /// when a stepped roof cannot be built consistently (nothing added then); a flat roof never refuses.
    bool add_walls_and_roofs(const Candidate& b, const std::vector<std::vector<std::uint32_t>>& ground,
                             const std::vector<CellDraft>& stepped_cells, const JoinOptions& options, std::string& why);
    /// Step 7: the output vertex list compacted (terrain vertices under buildings are no longer referenced).
    void compact();
};

}  // namespace umbra::modeling::internal
