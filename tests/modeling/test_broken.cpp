// Named broken inputs (tests/data/broken/, see README.txt there): each gives a clear message naming the building or
// the file, a repaired or skipped building reported by id, never a crash and never a silent hole in the scene.
#include <catch2/catch.hpp>

#include "umbra/base/error.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/certificate.hpp"
#include "umbra/modeling/terrain.hpp"

using namespace umbra;
using namespace umbra::modeling;

namespace {

const std::string dir = std::string(UMBRA_TEST_DATA_DIR) + "/broken/";

struct Outcome {
    JoinResult joined;
    std::vector<geo::Footprint> read;
    SceneCertificate cert;
    std::string reason_of(const std::string& id) const {
        for (const auto& r : joined.rejected)
            if (r.id == id) return r.reason;
        return "";
    }
    bool placed(const std::string& id) const {
        for (const auto& b : joined.buildings)
            if (b.id == id) return true;
        return false;
    }
};

Outcome run(const std::string& footprints) {
    const geo::ElevationGrid grid = geo::read_elevation_grid(dir + "dem_ok.asc");
    Outcome o;
    geo::FootprintReadOptions fo;
    fo.id_attribute = "id";
    fo.target_crs_wkt = grid.crs_wkt;
    o.read = geo::read_footprints(dir + footprints, fo);
    const Vec3 origin{grid.origin_x + 40, grid.origin_y - 40, 0};
    const TerrainMesh t = facet_grid(grid, origin);
    o.joined = join_buildings(t, grid, o.read, JoinOptions{}, false);
    o.cert = certify_scene(o.joined.mesh, o.joined.buildings, &grid, &o.joined.mesh);
    // Whatever was wrong, the scene that comes out is certified and the good building is in it.
    CHECK(o.cert.ok());
    CHECK(o.cert.mesh.boundary_loops == 1);
    CHECK(o.placed("ok"));
    return o;
}

}  // namespace

TEST_CASE("broken footprints are skipped or repaired and reported by id", "[modeling][broken]") {
    SECTION("bowtie.geojson: self-intersecting outer ring") {
        CHECK_THAT(run("bowtie.geojson").reason_of("bowtie"), Catch::StartsWith("building bowtie: self-intersecting outer ring near ("));
    }
    SECTION("unclosed_ring.geojson: skipped (GDAL's reader or ours reports the open ring)") {
        const Outcome o = run("unclosed_ring.geojson");
        CHECK_FALSE(o.placed("unclosed"));
        CHECK_THAT(o.reason_of("unclosed"), Catch::StartsWith("building unclosed: "));
    }
    SECTION("duplicate_vertices.geojson: the repeated vertex is dropped, the building kept") {
        const Outcome o = run("duplicate_vertices.geojson");
        CHECK(o.placed("dup"));
        CHECK(o.joined.rejected.empty());
    }
    SECTION("zero_area.geojson") {
        CHECK_THAT(run("zero_area.geojson").reason_of("flat"), Catch::StartsWith("building flat: outer ring has zero area near ("));
    }
    SECTION("hole_outside_shell.geojson") {
        CHECK_THAT(run("hole_outside_shell.geojson").reason_of("hole"), Catch::StartsWith("building hole: hole 1 outside its shell near ("));
    }
    SECTION("overlapping.geojson: united into one block a+b, stepped; the overlap is the taller b's and reported") {
        const Outcome o = run("overlapping.geojson");
        CHECK(o.placed("a+b"));
        CHECK(o.joined.merged_groups == 1);
        REQUIRE(o.joined.overlaps.size() == 1);
        CHECK_THAT(o.joined.overlaps[0], Catch::StartsWith("buildings a and b overlap (29.16 m2) near (") &&
                                             Catch::EndsWith("the overlap takes b's roof (12 m)"));
        CHECK(o.joined.flat_roofed.empty());
        for (const auto& b : o.joined.buildings)
            if (b.id == "a+b") {
                REQUIRE(b.cells.size() == 2);
                CHECK(b.cells[0].roof_z - b.cells[1].roof_z == Approx(b.cells[0].height_m - b.cells[1].height_m));
            }
    }
    SECTION("bad_heights.geojson: each bad height attribute skips its building, named; fail mode stops at it") {
        const Outcome o = run("bad_heights.geojson");
        CHECK_THAT(o.reason_of("lev_text"), Catch::Equals("building lev_text: attribute 'building:levels' = 'three' is not a number"));
        CHECK_THAT(o.reason_of("h_nan"), Catch::StartsWith("building h_nan: attribute 'height' = 'NaN' is not a number"));
        CHECK_THAT(o.reason_of("roof_neg"), Catch::Contains("attribute 'roof:height' = -1.5 m; a roof height >= 0 is expected"));
        CHECK_THAT(o.reason_of("bh_neg"), Catch::Contains("attribute 'building:height' = -4 m; a height > 0 is expected"));
        CHECK(o.joined.rejected.size() == 4);
        CHECK(o.placed("lev_roof"));
        for (const auto& f : o.read)
            if (f.id == "lev_roof") CHECK(f.height_m == 2 * 3.0 + 2.5);
        const geo::ElevationGrid grid = geo::read_elevation_grid(dir + "dem_ok.asc");
        const TerrainMesh t = facet_grid(grid, Vec3{grid.origin_x + 40, grid.origin_y - 40, 0});
        CHECK_THROWS_WITH(join_buildings(t, grid, o.read, JoinOptions{}, true),
                          Catch::Contains("building lev_text: attribute 'building:levels' = 'three'"));
    }
    SECTION("geo_too_tall.geojson: heights above 1000 m skip their building; fail mode names the footprint file") {
        const Outcome o = run("geo_too_tall.geojson");
        CHECK_THAT(o.reason_of("tall"), Catch::Contains("height 1e+30 m (from attribute height) is above 1000 m"));
        CHECK_THAT(o.reason_of("tall_levels"), Catch::Contains("height 3000 m (from building:levels x 3 m)"));
        CHECK(o.joined.rejected.size() == 2);
        const geo::ElevationGrid grid = geo::read_elevation_grid(dir + "dem_ok.asc");
        const TerrainMesh t = facet_grid(grid, Vec3{grid.origin_x + 40, grid.origin_y - 40, 0});
        CHECK_THROWS_WITH(join_buildings(t, grid, o.read, JoinOptions{}, true),
                          Catch::StartsWith(dir + "geo_too_tall.geojson: building tall: height 1e+30 m"));
    }
    SECTION("negative_height.geojson") {
        CHECK_THAT(run("negative_height.geojson").reason_of("neg"),
                   Catch::Contains("attribute 'height' = -5 m; a height > 0 is expected"));
    }
    SECTION("mixed_crs.geojson: a feature in degrees in a British National Grid file lands outside the terrain") {
        CHECK_THAT(run("mixed_crs.geojson").reason_of("lonlat"), Catch::Contains("outside the terrain"));
    }
}

TEST_CASE("broken rasters and files give clear input errors", "[modeling][broken]") {
    CHECK_THROWS_WITH(geo::read_elevation_grid(dir + "dem_all_nodata.asc"),
                      Catch::Contains("every node is NoData; the grid has no terrain"));
    // NaN nodes are voids: Algorithm 5 leaves a hole there, reported as a border loop per void (never a spike).
    const geo::ElevationGrid nan = geo::read_elevation_grid(dir + "dem_nan.asc");
    CHECK(nan.void_count() == 3);
    const TerrainMesh t = facet_grid(nan, Vec3{nan.origin_x, nan.origin_y, 0});
    const SceneCertificate c = certify_scene(t.mesh, {}, &nan);
    CHECK(c.ok());
    CHECK(c.mesh.boundary_loops == 4);
    for (const auto& v : t.mesh.vertices) CHECK(std::isfinite(v.z));
    geo::FootprintReadOptions fo;
    fo.target_crs_wkt = geo::read_elevation_grid(dir + "dem_ok.asc").crs_wkt;
    CHECK_THROWS_WITH(geo::read_footprints(dir + "no_prj.shp", fo), Catch::Contains("has no CRS (missing .prj?)"));
}
