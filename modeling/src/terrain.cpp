// Thesis Algorithm 5: faceting an elevation grid into a piecewise-linear terrain surface.
#include "umbra/modeling/terrain.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "umbra/base/error.hpp"
#include "umbra/base/union_find.hpp"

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

// Repairs the pinch vertices of Algorithm 5 (a void rim touching the border, two voids touching diagonally): the
// corners of each vertex are grouped into fans (joined across edges shared by two triangles); every fan after the
// first gets its own copy of the vertex, so the surface is a 2-manifold with boundary (the two rims then meet in two
// coincident vertices, which no edge joins). Returns the number of vertices added.
std::size_t split_pinch_vertices(TriangleMesh& mesh) {
    const std::size_t nt = mesh.triangles.size();
    UnionFind corners(3 * nt);
    struct He {
        std::uint64_t key;
        std::uint32_t corner;
        bool operator<(const He& o) const { return key < o.key || (key == o.key && corner < o.corner); }
    };
    std::vector<He> he;
    he.reserve(3 * nt);
    for (std::size_t t = 0; t < nt; ++t)
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t a = mesh.triangles[t][k], b = mesh.triangles[t][(k + 1) % 3];
            he.push_back({(std::uint64_t(std::min(a, b)) << 32) | std::max(a, b), std::uint32_t(3 * t + k)});
        }
    std::sort(he.begin(), he.end());
    auto corner_of = [&](std::uint32_t t, std::uint32_t v) {
        const auto& tri = mesh.triangles[t];
        return 3 * t + (tri[0] == v ? 0u : (tri[1] == v ? 1u : 2u));
    };
    for (std::size_t i = 0; i + 1 < he.size(); ++i) {
        if (he[i].key != he[i + 1].key) continue;
        const std::uint32_t lo = std::uint32_t(he[i].key >> 32), hi = std::uint32_t(he[i].key);
        const std::uint32_t t1 = he[i].corner / 3, t2 = he[i + 1].corner / 3;
        corners.unite(corner_of(t1, lo), corner_of(t2, lo));
        corners.unite(corner_of(t1, hi), corner_of(t2, hi));
    }
    std::vector<std::uint32_t> first_root(mesh.vertices.size(), ~0u);
    std::vector<std::pair<std::uint32_t, std::uint32_t>> extra;  // (root, new vertex), few
    std::size_t added = 0;
    for (std::size_t t = 0; t < nt; ++t)
        for (int k = 0; k < 3; ++k) {
            std::uint32_t& v = mesh.triangles[t][k];
            const std::uint32_t root = std::uint32_t(corners.find(3 * t + k));
            if (first_root[v] == ~0u) first_root[v] = root;
            if (first_root[v] == root) continue;
            auto it = std::find_if(extra.begin(), extra.end(), [&](const auto& e) { return e.first == root; });
            if (it == extra.end()) {
                extra.emplace_back(root, std::uint32_t(mesh.vertices.size()));
                mesh.vertices.push_back(mesh.vertices[v]);
                ++added;
                it = extra.end() - 1;
            }
            v = it->second;
        }
    return added;
}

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
    out.pinch_vertices = split_pinch_vertices(out.mesh);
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
