// Terrain faceting (thesis Algorithm 5) and the piecewise-linear height query.
#include <catch2/catch.hpp>

#include <random>

#include "modeling/fixtures.hpp"
#include "umbra/base/error.hpp"
#include "umbra/geo/crs.hpp"
#include "umbra/modeling/mesh_checks.hpp"
#include "umbra/modeling/terrain.hpp"

using namespace umbra;
using namespace umbra::modeling;
using umbra::test::make_grid;
using umbra::test::origin_of;

namespace {
double ramp(double x, double y) { return 10 + 0.5 * x - 0.25 * y; }
}  // namespace

TEST_CASE("5x5 grid with one interior void node: hand-counted facets", "[modeling][terrain]") {
    // Node (2,2) is a corner of 4 blocks: each keeps 3 nodes -> 1 triangle; the other 12 blocks give 2 each.
    const auto grid = make_grid(5, 5, 1.0, 1.0, ramp, {{2, 2}});
    const TerrainMesh t = facet_grid(grid, origin_of(grid));
    CHECK(t.cells == 16);
    CHECK(t.full_cells == 12);
    CHECK(t.partial_cells == 4);
    CHECK(t.void_nodes == 1);
    CHECK(t.mesh.triangle_count() == 28);
    CHECK(t.mesh.vertices.size() == 24);
    CHECK(t.node_vertex[grid.index(2, 2)] == -1);
    const MeshReport r = check_mesh(t.mesh);
    CHECK(r.ok());
    CHECK(r.boundary_loops == 2);        // outer border + void rim
    CHECK(r.boundary_edges == 16 + 4);   // 16 border edges, 4 rim diagonals
    CHECK(r.euler_characteristic == 0);  // a disk with one hole
    CHECK(r.unreferenced_vertices == 0);
    for (std::size_t i = 0; i < t.mesh.triangle_count(); ++i) {
        CHECK(t.mesh.normal(i).z > 0);  // CCW seen from above
        CHECK(t.mesh.kind[i] == SurfaceKind::terrain);
        CHECK(t.mesh.building[i] == -1);
    }
    // No spike, no zero: every vertex keeps the height of its node.
    for (const auto& v : t.mesh.vertices) CHECK(v.z == Approx(ramp(v.x, v.y)).margin(1e-12));
    // Over the void (inside the rim diamond) there is no surface; on the rim there is.
    CHECK_FALSE(terrain_height_at(grid, origin_of(grid), 2.0, -2.0).has_value());
    CHECK(*terrain_height_at(grid, origin_of(grid), 1.5, -1.5) == Approx(ramp(1.5, -1.5)));
}

TEST_CASE("4x4 grid with one interior void node: the rim pinches the border, repaired", "[modeling][terrain]") {
    // Node (1,1) is next to the border: its rim diamond touches the outer border at nodes (0,1) and (1,0), where the
    // triangles of Algorithm 5 meet in a single vertex. facet_grid duplicates each such vertex per fan: the corner
    // triangle at (0,0) becomes its own component, and check_mesh sees two clean loops, no non-manifold vertex.
    const auto grid = make_grid(4, 4, 1.0, 1.0, ramp, {{1, 1}});
    const TerrainMesh t = facet_grid(grid, origin_of(grid));
    CHECK(t.full_cells == 5);
    CHECK(t.partial_cells == 4);
    CHECK(t.mesh.triangle_count() == 14);
    CHECK(t.pinch_vertices == 2);
    CHECK(t.mesh.vertices.size() == 15 + 2);
    const MeshReport r = check_mesh(t.mesh);
    CHECK(r.boundary_edges == 12 + 4);
    CHECK(r.euler_characteristic == 2);  // two disks: the corner triangle and the rest
    CHECK(r.non_manifold_vertices == 0);
    CHECK(r.boundary_loops == 2);
    CHECK(r.ok());
}

TEST_CASE("two voids touching diagonally: the shared corner is split per fan", "[modeling][terrain]") {
    // The rim diamonds of voids (2,2) and (4,2) touch at node (3,2), those of (2,2) and (2,4) at node (2,3): there
    // the triangles above and below the node meet only in the vertex.
    const auto grid = make_grid(7, 7, 1.0, 1.0, ramp, {{2, 2}, {4, 2}, {2, 4}});
    const TerrainMesh t = facet_grid(grid, origin_of(grid));
    const MeshReport r = check_mesh(t.mesh);
    CHECK(t.pinch_vertices == 2);
    CHECK(r.non_manifold_vertices == 0);
    CHECK(r.ok());
    // Split at the touching points, the three rims become one hole boundary that runs around all three voids.
    CHECK(r.boundary_loops == 2);
    CHECK(r.euler_characteristic == 0);
}

TEST_CASE("mosaic of tiles sharing a column and abutting: no crack, no duplicated vertex", "[modeling][terrain]") {
    const auto whole = make_grid(9, 7, 2.0, 3.0, ramp, {{4, 3}});
    auto tile = [&](int c0, int c1, int r0, int r1) {  // node ranges inclusive
        geo::ElevationGrid g;
        g.cols = c1 - c0 + 1, g.rows = r1 - r0 + 1, g.cell_dx = whole.cell_dx, g.cell_dy = whole.cell_dy;
        g.origin_x = whole.origin_x + c0 * whole.cell_dx, g.origin_y = whole.origin_y - r0 * whole.cell_dy;
        for (int r = r0; r <= r1; ++r)
            for (int c = c0; c <= c1; ++c) {
                g.height_m.push_back(whole.height_m[whole.index(c, r)]);
                g.valid.push_back(whole.valid[whole.index(c, r)]);
            }
        g.source = "tile " + std::to_string(c0) + "," + std::to_string(r0);
        return g;
    };
    // West and east tiles share column 4; the south tile abuts row 3 (starts at row 4).
    const auto m = geo::mosaic_grids({tile(0, 4, 0, 3), tile(4, 8, 0, 3), tile(0, 8, 4, 6)});
    REQUIRE(m.cols == 9);
    REQUIRE(m.rows == 7);
    CHECK(m.origin_x == whole.origin_x);
    CHECK(m.valid == whole.valid);
    for (std::size_t i = 0; i < m.valid.size(); ++i)
        if (m.valid[i]) CHECK(m.height_m[i] == whole.height_m[i]);
    const TerrainMesh a = facet_grid(m, origin_of(m)), b = facet_grid(whole, origin_of(whole));
    CHECK(a.mesh.triangle_count() == b.mesh.triangle_count());
    CHECK(a.mesh.vertices.size() == b.mesh.vertices.size());
    const MeshReport r = check_mesh(a.mesh);
    CHECK(r.ok());
    CHECK(r.boundary_loops == 2);  // outer border + the void: no seam
    auto shifted = tile(4, 8, 0, 3);
    shifted.origin_x += 0.5;
    CHECK_THROWS_WITH(geo::mosaic_grids({tile(0, 4, 0, 3), shifted}), Catch::Contains("fraction of a cell"));
    auto wrong = tile(4, 8, 0, 3);
    wrong.height_m[0] += 1;
    CHECK_THROWS_WITH(geo::mosaic_grids({tile(0, 4, 0, 3), wrong}), Catch::Contains("on the seam"));
}

TEST_CASE("geographic DEM (Luxembourg, WGS84) is reprojected to UTM 32N", "[modeling][terrain][luxembourg]") {
    const geo::ElevationGrid grid = geo::read_elevation_grid(std::string(UMBRA_SHARED_DATA_DIR) + "/luxembourg/elev.tif");
    CHECK_THAT(grid.reprojection, Catch::Contains("EPSG:32632"));
    CHECK(geo::crs_name(grid.crs_wkt).find("UTM zone 32N") != std::string::npos);
    CHECK(grid.cell_dx > 500);  // 30 arc-seconds: ~610 m east-west, ~930 m north-south
    CHECK(grid.cell_dx < 1000);
    const Vec3 origin{grid.origin_x + 0.5 * grid.cols * grid.cell_dx, grid.origin_y - 0.5 * grid.rows * grid.cell_dy, 0};
    const TerrainMesh t = facet_grid(grid, origin);
    const MeshReport r = check_mesh(t.mesh);
    CHECK(r.ok());
    CHECK(r.non_manifold_vertices == 0);
    for (const auto& v : t.mesh.vertices) {
        CHECK(v.z > 100);
        CHECK(v.z < 600);
    }
}

TEST_CASE("void at a grid corner clips the border", "[modeling][terrain]") {
    const auto grid = make_grid(3, 3, 1.0, 1.0, ramp, {{0, 0}});
    const TerrainMesh t = facet_grid(grid, origin_of(grid));
    CHECK(t.mesh.triangle_count() == 7);
    CHECK(t.mesh.vertices.size() == 8);
    const MeshReport r = check_mesh(t.mesh);
    CHECK(r.ok());
    CHECK(r.boundary_loops == 1);
    CHECK(r.euler_characteristic == 1);
    // Inside the clipped corner there is no surface.
    CHECK_FALSE(terrain_height_at(grid, origin_of(grid), 0.2, -0.2).has_value());
    CHECK(terrain_height_at(grid, origin_of(grid), 0.8, -0.8).has_value());
}

TEST_CASE("a void node isolated by other voids leaves no unreferenced vertex", "[modeling][terrain]") {
    // Column 1 entirely void: blocks on either side have only 2 valid nodes each -> no triangles there.
    const auto grid = make_grid(4, 3, 1.0, 1.0, ramp, {{1, 0}, {1, 1}, {1, 2}});
    const TerrainMesh t = facet_grid(grid, origin_of(grid));
    CHECK(t.mesh.triangle_count() == 4);  // only the blocks between columns 2 and 3
    CHECK(t.mesh.vertices.size() == 6);
    CHECK(t.node_vertex[grid.index(0, 0)] == -1);
    CHECK(check_mesh(t.mesh).unreferenced_vertices == 0);
}

TEST_CASE("non-square cells: heights by hand", "[modeling][terrain]") {
    // Block (0,0): NW=10, SW=13, SE=16, NE=12; dx = 2, dy = 3. Local node (c, r) at (2c, -3r).
    auto grid = make_grid(3, 2, 2.0, 3.0, [](double, double) { return 0.0; });
    grid.height_m[grid.index(0, 0)] = 10;
    grid.height_m[grid.index(0, 1)] = 13;
    grid.height_m[grid.index(1, 1)] = 16;
    grid.height_m[grid.index(1, 0)] = 12;
    const Vec3 o = origin_of(grid);
    const TerrainMesh t = facet_grid(grid, o);
    CHECK(t.mesh.triangle_count() == 4);
    CHECK(test::kind_area(t.mesh, SurfaceKind::terrain, true) == Approx(2 * 2.0 * 3.0));
    // NE side of the NW-SE diagonal: (u, w) = (0.5, 1/3) -> 0.5*NW + 1/3*SE + 1/6*NE.
    CHECK(*terrain_height_at(grid, o, 1.0, -1.0) == Approx(0.5 * 10 + 16.0 / 3 + 12.0 / 6));
    // SW side: (u, w) = (0.25, 0.75) -> 0.25*NW + 0.5*SW + 0.25*SE = 13.
    CHECK(*terrain_height_at(grid, o, 0.5, -2.25) == Approx(13.0));
    CHECK(*terrain_height_at(grid, o, 2.0, 0.0) == Approx(12.0));  // a node
    CHECK(*terrain_height_at(grid, o, 1.0, -1.5) == Approx(13.0));  // on the diagonal: (NW+SE)/2
    CHECK_FALSE(terrain_height_at(grid, o, -0.01, -1.0).has_value());
    CHECK_FALSE(terrain_height_at(grid, o, 1.0, 0.01).has_value());
    CHECK_FALSE(terrain_height_at(grid, o, 4.01, -1.0).has_value());
}

TEST_CASE("terrain_height_at is the faceted surface (random points, voids)", "[modeling][terrain]") {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> h(0, 30);
    auto grid = make_grid(12, 9, 1.5, 2.5, [&](double, double) { return h(rng); }, {{3, 3}, {4, 3}, {8, 6}, {0, 8}});
    const Vec3 o = origin_of(grid);
    const TerrainMesh t = facet_grid(grid, o);
    const MeshReport r = check_mesh(t.mesh);
    CHECK(r.ok());
    CHECK(r.boundary_loops == 3);  // outer border (clipped at a corner) + two interior voids
    std::uniform_real_distribution<double> ux(-0.5, 11 * 1.5 + 0.5), uy(-8 * 2.5 - 0.5, 0.5);
    int hits = 0;
    for (int i = 0; i < 3000; ++i) {
        const double x = ux(rng), y = uy(rng);
        // Brute force over the mesh triangles.
        std::optional<double> expected;
        for (std::size_t k = 0; k < t.mesh.triangle_count() && !expected; ++k) {
            const auto& tri = t.mesh.triangles[k];
            const Vec3 a = t.mesh.vertices[tri[0]], b = t.mesh.vertices[tri[1]], c = t.mesh.vertices[tri[2]];
            const double det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
            const double l1 = ((x - a.x) * (c.y - a.y) - (c.x - a.x) * (y - a.y)) / det;
            const double l2 = ((b.x - a.x) * (y - a.y) - (x - a.x) * (b.y - a.y)) / det;
            if (l1 >= 0 && l2 >= 0 && l1 + l2 <= 1) expected = a.z + l1 * (b.z - a.z) + l2 * (c.z - a.z);
        }
        const auto got = terrain_height_at(grid, o, x, y);
        REQUIRE(got.has_value() == expected.has_value());
        if (got) {
            ++hits;
            CHECK(*got == Approx(*expected).margin(1e-9));
        }
    }
    CHECK(hits > 2000);
}

TEST_CASE("a grid without any facet is an input error", "[modeling][terrain]") {
    auto grid = make_grid(3, 3, 1.0, 1.0, ramp, {{1, 1}, {0, 0}, {2, 0}, {0, 2}, {2, 2}});  // 2 valid per block
    CHECK_THROWS_AS(facet_grid(grid, origin_of(grid)), InputError);
    auto tiny = make_grid(1, 5, 1.0, 1.0, ramp);
    CHECK_THROWS_AS(facet_grid(tiny, origin_of(tiny)), InputError);
}

TEST_CASE("Luxembourg DEM: Algorithm 5 along a ragged NoData border", "[modeling][terrain][luxembourg]") {
    const geo::ElevationGrid grid =
        geo::read_elevation_grid(std::string(UMBRA_TEST_DATA_DIR) + "/modeling/lux_elev_utm32.tif");
    const Vec3 origin{grid.origin_x + 0.5 * grid.cols * grid.cell_dx, grid.origin_y - 0.5 * grid.rows * grid.cell_dy, 0};
    const TerrainMesh t = facet_grid(grid, origin);
    CHECK(t.void_nodes > 0.3 * grid.cols * grid.rows);  // the valid area is an irregular polygon
    CHECK(t.partial_cells > 100);                          // the border is cut diagonally, not in steps only
    CHECK(t.mesh.triangle_count() == 2 * t.full_cells + t.partial_cells);
    const MeshReport r = check_mesh(t.mesh);
    CHECK(r.ok());
    CHECK(r.boundary_loops == 1);
    CHECK(r.euler_characteristic == 1);
    for (const auto& v : t.mesh.vertices) {
        CHECK(v.z > 100);  // no NoData value (-32768) or zero leaked into a vertex
        CHECK(v.z < 600);
    }
}
