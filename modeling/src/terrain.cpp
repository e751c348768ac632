// Thesis Algorithm 5: faceting an elevation grid into a piecewise-linear terrain surface.
#include "umbra/modeling/terrain.hpp"

#include <cmath>
#include <sstream>

#include "umbra/geo/error.hpp"

namespace umbra::modeling {
namespace {

void check_grid(const geo::ElevationGrid& grid) {
    const std::string where = grid.source.empty() ? std::string("elevation grid") : grid.source;
    std::ostringstream os;
    if (grid.cols < 2 || grid.rows < 2) {
        os << "grid of " << grid.cols << "x" << grid.rows << " nodes is too small (needs at least 2x2)";
        throw InputError(where, os.str());
    }
    if (!(grid.cell_dx > 0) || !(grid.cell_dy > 0)) {
        os << "cell size " << grid.cell_dx << " x " << grid.cell_dy << " m must be > 0";
        throw InputError(where, os.str());
    }
    const std::size_t n = std::size_t(grid.cols) * std::size_t(grid.rows);
    if (grid.height_m.size() != n || grid.valid.size() != n) {
        os << "grid of " << grid.cols << "x" << grid.rows << " nodes has " << grid.height_m.size() << " heights and "
           << grid.valid.size() << " validity flags (expected " << n << ")";
        throw InputError(where, os.str());
    }
}

// The corners of block (c, r) in counter-clockwise order seen from above: NW, SW, SE, NE (row 0 is north).
struct Block {
    int col[4], row[4];
};
Block block_corners(int c, int r) { return Block{{c, c, c + 1, c + 1}, {r, r + 1, r + 1, r}}; }

}  // namespace

TerrainMesh facet_grid(const geo::ElevationGrid& grid, const Vec3& origin) {
    check_grid(grid);
    TerrainMesh out;
    out.mesh.origin = origin;
    const std::size_t n_nodes = std::size_t(grid.cols) * std::size_t(grid.rows);
    out.node_vertex.assign(n_nodes, -1);
    for (std::size_t i = 0; i < n_nodes; ++i) out.void_nodes += grid.valid[i] ? 0 : 1;
    const int bc = grid.cols - 1, br = grid.rows - 1;
    out.cells = std::size_t(bc) * std::size_t(br);
    out.cell_triangles.assign(2 * out.cells, -1);
    out.mesh.triangles.reserve(2 * out.cells);

    auto vertex_of = [&](int col, int row) -> std::uint32_t {
        std::int64_t& v = out.node_vertex[grid.index(col, row)];
        if (v < 0) {
            v = std::int64_t(out.mesh.vertices.size());
            out.mesh.vertices.push_back(
                Vec3{grid.node_x(col) - origin.x, grid.node_y(row) - origin.y, grid.height_m[grid.index(col, row)]});
        }
        return std::uint32_t(v);
    };

    for (int r = 0; r < br; ++r) {
        for (int c = 0; c < bc; ++c) {
            const Block b = block_corners(c, r);
            int valid_count = 0;
            bool valid[4];
            for (int k = 0; k < 4; ++k) {
                valid[k] = grid.is_valid(b.col[k], b.row[k]);
                valid_count += valid[k] ? 1 : 0;
            }
            const std::size_t cell = std::size_t(r) * std::size_t(bc) + std::size_t(c);
            if (valid_count == 4) {
                // Fixed NW–SE diagonal: (NW, SW, SE) and (NW, SE, NE), both CCW.
                std::uint32_t v[4];
                for (int k = 0; k < 4; ++k) v[k] = vertex_of(b.col[k], b.row[k]);
                out.cell_triangles[2 * cell] = std::int64_t(out.mesh.triangles.size());
                out.mesh.triangles.push_back({v[0], v[1], v[2]});
                out.cell_triangles[2 * cell + 1] = std::int64_t(out.mesh.triangles.size());
                out.mesh.triangles.push_back({v[0], v[2], v[3]});
                ++out.full_cells;
            } else if (valid_count == 3) {
                // The three valid corners, kept in the block's CCW order.
                std::array<std::uint32_t, 3> t{};
                int j = 0;
                for (int k = 0; k < 4; ++k)
                    if (valid[k]) t[j++] = vertex_of(b.col[k], b.row[k]);
                out.cell_triangles[2 * cell] = std::int64_t(out.mesh.triangles.size());
                out.mesh.triangles.push_back(t);
                ++out.partial_cells;
            }
        }
    }
    if (out.mesh.triangles.empty()) {
        std::ostringstream os;
        os << "grid of " << grid.cols << "x" << grid.rows << " nodes with " << out.void_nodes
           << " NoData nodes yields no terrain triangle (no 2x2 block has 3 valid nodes)";
        throw InputError(grid.source.empty() ? std::string("elevation grid") : grid.source, os.str());
    }
    out.mesh.kind.assign(out.mesh.triangles.size(), SurfaceKind::terrain);
    out.mesh.building.assign(out.mesh.triangles.size(), -1);
    return out;
}

std::optional<double> terrain_height_at(const geo::ElevationGrid& grid, const Vec3& origin, double x, double y) {
    if (grid.cols < 2 || grid.rows < 2) return std::nullopt;
    // Continuous node-index coordinates (u along columns, w along rows): affine in (x, y), so barycentric
    // coordinates computed here are those of the local metric triangle.
    const double u = (x + origin.x - grid.origin_x) / grid.cell_dx - 0.5;
    const double w = (grid.origin_y - (y + origin.y)) / grid.cell_dy - 0.5;
    const double eps = 1e-9;
    if (!(u >= -eps && u <= grid.cols - 1 + eps && w >= -eps && w <= grid.rows - 1 + eps)) return std::nullopt;
    const int c0 = int(std::floor(u)), r0 = int(std::floor(w));
    // A point on a block border belongs to both blocks; look at the neighbours too so a void on one side does not hide
    // the valid triangle on the other.
    static const int order[9][2] = {{0, 0}, {-1, 0}, {1, 0}, {0, -1}, {0, 1}, {-1, -1}, {1, -1}, {-1, 1}, {1, 1}};
    for (const auto& d : order) {
        const int c = c0 + d[0], r = r0 + d[1];
        if (c < 0 || r < 0 || c >= grid.cols - 1 || r >= grid.rows - 1) continue;
        const Block b = block_corners(c, r);
        bool valid[4];
        int valid_count = 0;
        for (int k = 0; k < 4; ++k) {
            valid[k] = grid.is_valid(b.col[k], b.row[k]);
            valid_count += valid[k] ? 1 : 0;
        }
        int tris[2][3];
        int n_tris = 0;
        if (valid_count == 4) {
            tris[0][0] = 0, tris[0][1] = 1, tris[0][2] = 2;
            tris[1][0] = 0, tris[1][1] = 2, tris[1][2] = 3;
            n_tris = 2;
        } else if (valid_count == 3) {
            int j = 0;
            for (int k = 0; k < 4; ++k)
                if (valid[k]) tris[0][j++] = k;
            n_tris = 1;
        }
        for (int t = 0; t < n_tris; ++t) {
            double pu[3], pw[3], h[3];
            for (int k = 0; k < 3; ++k) {
                const int q = tris[t][k];
                pu[k] = b.col[q];
                pw[k] = b.row[q];
                h[k] = grid.height_m[grid.index(b.col[q], b.row[q])];
            }
            const double det = (pu[1] - pu[0]) * (pw[2] - pw[0]) - (pu[2] - pu[0]) * (pw[1] - pw[0]);
            const double l1 = ((u - pu[0]) * (pw[2] - pw[0]) - (pu[2] - pu[0]) * (w - pw[0])) / det;
            const double l2 = ((pu[1] - pu[0]) * (w - pw[0]) - (u - pu[0]) * (pw[1] - pw[0])) / det;
            const double l0 = 1 - l1 - l2;
            if (l0 >= -eps && l1 >= -eps && l2 >= -eps) return l0 * h[0] + l1 * h[1] + l2 * h[2];
        }
    }
    return std::nullopt;
}

}  // namespace umbra::modeling
