// Slice-contour reconstruction: readers and their errors, orientation and nesting, mapping groups on the
// thesis's Figure 8 example, and closed surfaces of analytic solids checked against the solids themselves.
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "umbra/base/constants.hpp"
#include "modeling/test_slices_fixtures.hpp"
#include "umbra/base/error.hpp"
#include "umbra/modeling/slices.hpp"
#include "support/errors.hpp"

using namespace umbra;
using namespace umbra::modeling;
using namespace umbra::test;

namespace {

const std::string kData = std::string(UMBRA_TEST_DATA_DIR) + "/slices/";

Contour circle(const std::string& id, double cx, double cy, double r, int n = 48) {
    Contour c;
    c.id = id;
    for (int k = 0; k < n; ++k) {
        const double a = 2 * umbra::pi * (k + 0.25) / n;
        c.points.push_back({cx + r * std::cos(a), cy + r * std::sin(a)});
    }
    return c;
}

using umbra::test::error_of;

/// Thesis Figure 8: slice i A(B(D(L),E(K)),C(F,G)), H(I(J(M))); slice i+1 1(2(3(4))), 5(6(11),7(10),8(9)).
/// Geometry chosen so that D's solid also overlaps 5's solid (6 is narrower than B): the overlap relation chains
/// A, D, E, 5 and 11 into one candidate group, which depuration (Algorithm 1) must split.
ContourStack figure8() {
    ContourStack s;
    s.name = "figure8";
    s.source = "test";
    Slice lo{0.0, {circle("A", 0, 0, 12), circle("B", -5, 0, 4.5), circle("D", -7, 0, 2.2), circle("L", -7, 0, 0.8),
                   circle("E", -2.8, 0, 1.5), circle("K", -2.8, 0, 0.6), circle("C", 5, 0, 4),
                   circle("F", 3.5, 0, 1.2), circle("G", 6.5, 0, 1.2), circle("H", 0, 20, 6), circle("I", 0, 20, 4.5),
                   circle("J", 0, 20, 3), circle("M", 0, 20, 1.5)}};
    Slice up{1.0, {circle("1", 0, 20.3, 6), circle("2", 0, 20.3, 4.5), circle("3", 0, 20.3, 3),
                   circle("4", 0, 20.3, 1.5), circle("5", 0, 0, 12), circle("6", -5, 0, 4.0),
                   circle("11", -5, 0, 3.5), circle("7", 3.5, 0, 1.6), circle("10", 3.5, 0, 1.0),
                   circle("8", 6.7, 0, 1.5), circle("9", 6.7, 0, 1.0)}};
    s.slices = {lo, up};
    return s;
}

/// Groups as sorted strings "lower|upper:kind" with contour ids.
std::set<std::string> names(const std::vector<MappingGroup>& gs, const Slice& lo, const Slice& up) {
    std::set<std::string> out;
    for (const auto& g : gs) {
        std::set<std::string> l, u;
        for (int c : g.lower) l.insert(lo.contours[c].id);
        for (int c : g.upper) u.insert(up.contours[c].id);
        std::string s;
        for (const auto& x : l) s += x + ",";
        s += "|";
        for (const auto& x : u) s += x + ",";
        out.insert(s + ":" + to_string(g.kind));
    }
    return out;
}

struct Checked {
    Reconstruction r;
    double spacing = 0;
};

Checked reconstruct_checked(ContourStack st, const ReconstructOptions& o = {}) {
    Checked c;
    c.spacing = st.slices.size() > 1 ? st.slices[1].z - st.slices[0].z : 1;
    c.r = reconstruct_surface(st, o);
    const auto& rep = c.r.report;
    INFO(st.name << ": " << rep.triangles << " triangles, boundary " << rep.mesh.boundary_edges << ", non-manifold e/v "
                 << rep.mesh.non_manifold_edges << "/" << rep.mesh.non_manifold_vertices << ", inconsistent "
                 << rep.mesh.inconsistent_edges << ", degenerate " << rep.mesh.degenerate_triangles
                 << ", repaired tets " << rep.repaired_tetrahedra
                 << (rep.mesh.problems.empty() ? "" : ", first problem: " + rep.mesh.problems[0]));
    CHECK(rep.closed);
    CHECK(rep.manifold);
    CHECK(rep.oriented);
    CHECK(rep.mesh.degenerate_triangles == 0);
    CHECK(rep.mesh.t_junctions == 0);
    return c;
}

std::vector<long> genera(const ReconstructReport& r) {
    std::vector<long> g;
    for (const auto& c : r.components) g.push_back(c.genus);
    std::sort(g.begin(), g.end());
    return g;
}

double max_reslice_error(const Reconstruction& r, const ContourStack& st, double spacing) {
    double worst = 0;
    for (const auto& s : st.slices) worst = std::max(worst, reslice_error(r.mesh, s, 1e-6 * spacing));
    return worst;
}

/// Reconstructs `st` (reconstruct_checked) and checks it against the solid {f < 0} it was cut from: the genera of its
/// components, the Hausdorff distance mesh -> surface under `bound` slice spacings, and the mesh cut just above each
/// input slice within 1 % (symmetric difference) of the slice's region.
Checked check_solid(const ContourStack& st, const Implicit& f, const std::vector<long>& genus, double bound) {
    auto c = reconstruct_checked(st);
    INFO(st.name);
    CHECK(genera(c.r.report) == genus);
    const double d = mesh_to_surface(c.r.mesh, f);
    WARN(st.name << ": Hausdorff mesh->surface " << d / c.spacing << " h");
    CHECK(d < bound * c.spacing);
    CHECK(max_reslice_error(c.r, st, c.spacing) < 0.01);
    return c;
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------------
TEST_CASE("contour files: umbra text round trip, JSON, DICOM RT-structure dump", "[modeling][slices][io]") {
    ContourStack s;
    s.name = "two";
    s.slices = {{0.0, {circle("a", 0, 0, 1, 5)}}, {2.5, {circle("b", 0, 0, 1, 6), circle("c", 5, 0, 1, 7)}}};
    const auto back = parse_contour_stacks(format_contour_stacks({s}), "mem");
    REQUIRE(back.size() == 1);
    CHECK(back[0].name == "two");
    REQUIRE(back[0].slices.size() == 2);
    CHECK(back[0].slices[1].z == 2.5);
    CHECK(back[0].slices[1].contours[1].id == "c");
    CHECK(back[0].slices[1].contours[1].points.size() == 7);
    CHECK(back[0].slices[1].contours[1].points[3].x == s.slices[1].contours[1].points[3].x);

    const auto j = parse_contour_stacks(
        R"({"format":"umbra-contours","version":1,"stacks":[{"name":"j","slices":[{"z":1,"contours":[{"id":"t",)"
        R"("points":[[0,0],[1,0],[0,1],[0,0]]}]}]}]})",
        "mem.json");
    REQUIRE(j.size() == 1);
    CHECK(j[0].slices[0].contours[0].points.size() == 3);  // closing repetition dropped

    const auto p = read_contour_stacks(kData + "prostate_rtstruct_contours.txt");
    REQUIRE(p.size() == 4);
    std::map<std::string, std::size_t> slices;
    std::size_t biggest = 0;
    for (const auto& st : p) {
        slices[st.name] = st.slices.size();
        for (const auto& sl : st.slices)
            for (const auto& c : sl.contours) biggest = std::max(biggest, c.points.size());
    }
    CHECK(slices["Rectum"] == 8);
    CHECK(slices["Prostate"] == 8);
    CHECK(slices["Prostate_irm"] == 10);
    CHECK(slices["Urethra"] == 8);
    CHECK(biggest >= 3000);  // the z = -35 rectum contour (3329 points, some repeated)
}

TEST_CASE("contour files: bad input names file, line, slice and contour", "[modeling][slices][errors]") {
    auto bow = read_contour_stacks(kData + "bad_bowtie.txt");
    const auto e1 = error_of([&] { reconstruct_surface(bow[0]); });
    CHECK_THAT(e1, Catch::Contains("bad_bowtie.txt") && Catch::Contains("stack 'bowtie'") &&
                       Catch::Contains("slice z = 1") && Catch::Contains("contour 'bow' self-intersects"));
    auto cross = read_contour_stacks(kData + "bad_crossing.txt");
    const auto e2 = error_of([&] { orient_and_nest(cross[0].slices[0], "x"); });
    CHECK_THAT(e2, Catch::Contains("slice z = 2.5") && Catch::Contains("contours 'left' and 'right' cross"));
    const auto e3 = error_of([&] { read_contour_stacks(kData + "bad_number.txt"); });
    CHECK_THAT(e3, Catch::Contains("bad_number.txt:6") && Catch::Contains("'0x' is not a finite number"));
    const auto e4 = error_of([&] { parse_contour_stacks("umbra-contours 1\nslice 0\ncontour a 2\n0 0\n1 1\n", "m"); });
    CHECK_THAT(e4, Catch::Contains("m:3") && Catch::Contains("2 distinct vertices; expected at least 3"));
    const auto e5 = error_of([] { read_contour_stacks(kData + "missing.txt"); });
    CHECK_THAT(e5, Catch::Contains("cannot open"));
    // A version out of int's range is an error, not a conversion (UBSan: fuzz corpus repro_version_1e30.json).
    const auto e6 = error_of([] { parse_contour_stacks(R"({"format": "umbra-contours", "version": 1e30, "stacks": []})", "v"); });
    CHECK_THAT(e6, Catch::Contains("version = 1e+30; expected 1"));
}

TEST_CASE("orientation and inclusion forest (Figure 8)", "[modeling][slices][forest]") {
    auto s = figure8();
    for (auto& c : s.slices[0].contours) std::reverse(c.points.begin(), c.points.end());  // all CW on input
    const auto f = orient_and_nest(s.slices[0], "fig8");
    std::map<std::string, int> depth;
    std::map<std::string, std::string> parent;
    for (std::size_t i = 0; i < f.nodes.size(); ++i) {
        const auto& n = f.nodes[i];
        const auto& id = s.slices[0].contours[i].id;
        depth[id] = n.depth;
        parent[id] = n.parent < 0 ? "" : s.slices[0].contours[n.parent].id;
        CHECK((modeling::signed_area(s.slices[0].contours[i].points) > 0) == n.solid);
        CHECK(n.solid == (n.depth % 2 == 0));
    }
    CHECK(depth == std::map<std::string, int>{{"A", 0}, {"B", 1}, {"C", 1}, {"D", 2}, {"E", 2}, {"F", 2}, {"G", 2},
                                              {"H", 0}, {"I", 1}, {"J", 2}, {"K", 3}, {"L", 3}, {"M", 3}});
    CHECK(parent["L"] == "D");
    CHECK(parent["K"] == "E");
    CHECK(parent["F"] == "C");
    CHECK(parent["M"] == "J");
    CHECK(f.roots.size() == 2);
}

TEST_CASE("region intersection area vs the two-circle lens formula", "[modeling][slices][overlap]") {
    const double r1 = 1.0, r2 = 0.7, d = 0.9;
    const int n = 2000;
    Rings a{circle("a", 0, 0, r1, n).points}, b{circle("b", d, 0, r2, n).points};
    const double lens = r1 * r1 * std::acos((d * d + r1 * r1 - r2 * r2) / (2 * d * r1)) +
                        r2 * r2 * std::acos((d * d + r2 * r2 - r1 * r1) / (2 * d * r2)) -
                        0.5 * std::sqrt((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2));
    CHECK(region_intersection_area(a, b) == Approx(lens).epsilon(1e-4));
    CHECK(region_intersection_area(b, a) == Approx(lens).epsilon(1e-4));
    // Identical regions (every boundary piece shared) and a region with a hole.
    CHECK(region_intersection_area(a, a) == Approx(region_area(a)).epsilon(1e-12));
    auto hole = circle("h", 0, 0, 0.5, n).points;
    std::reverse(hole.begin(), hole.end());
    Rings annulus{a[0], hole};
    CHECK(region_intersection_area(annulus, a) == Approx(umbra::pi * (1 - 0.25)).epsilon(1e-4));
    Rings far{circle("f", 5, 0, 1).points};
    CHECK(region_intersection_area(a, far) == 0);
}

TEST_CASE("mapping groups: Figure 8 -> Figure 9 -> Figure 11", "[modeling][slices][mapping]") {
    auto s = figure8();
    const auto f0 = orient_and_nest(s.slices[0], "fig8");
    const auto f1 = orient_and_nest(s.slices[1], "fig8");
    const auto m = map_slices(s.slices[0], f0, s.slices[1], f1, 0.1);
    const auto& lo = s.slices[0];
    const auto& up = s.slices[1];
    // Figure 9: the 2-D overlap relation; D's solid touches 5's, so A, D, E, 5, 11 chain into one group.
    CHECK(names(m.candidates, lo, up) ==
          std::set<std::string>{"A,D,E,|11,5,:solids", "B,|6,:holes", "C,|7,8,:holes", "F,|10,:solids",
                                "G,|9,:solids", "H,|1,:solids", "I,|2,:holes", "J,|3,:solids", "M,|4,:holes",
                                "L,|:hole_cap", "K,|:hole_cap"});
    // Figure 11: depuration lets the deeper D claim 11 and drops D-5.
    CHECK(names(m.depurated, lo, up) ==
          std::set<std::string>{"A,|5,:solids", "D,E,|11,:solids", "B,|6,:holes", "C,|7,8,:holes", "F,|10,:solids",
                                "G,|9,:solids", "H,|1,:solids", "I,|2,:holes", "J,|3,:solids", "M,|4,:holes",
                                "L,|:hole_cap", "K,|:hole_cap"});
    // Algorithm 2: L and K lie under the solid 11 -> caps; every hole-hole group has mapped parents.
    CHECK(names(m.groups, lo, up) == names(m.depurated, lo, up));
    CHECK(m.discarded_hole_groups == 0);
    CHECK(m.one_handles == 0);

    // The two slices reconstruct to closed manifolds: A/5 with B/6 and C/7,8 walls, the D+E -> 11 branching.
    auto r = reconstruct_checked(s);
    CHECK(r.r.report.groups.at("hole_cap") == 2);
}

TEST_CASE("mapping groups: hole validity (Algorithm 2) and 1-handles", "[modeling][slices][mapping]") {
    // A hole whose parent maps, under a slice where the region above the hole is outside (a C-shape): 1-handle.
    ContourStack s;
    s.source = "test";
    s.name = "cup";
    Contour c_shape;
    c_shape.id = "C";
    for (int k = 0; k <= 40; ++k) {  // outer arc 30°..330°, inner arc back
        const double a = (30 + 300.0 * k / 40) * umbra::pi / 180;
        c_shape.points.push_back({3 * std::cos(a), 3 * std::sin(a)});
    }
    for (int k = 40; k >= 0; --k) {
        const double a = (30 + 300.0 * k / 40) * umbra::pi / 180;
        c_shape.points.push_back({1.8 * std::cos(a), 1.8 * std::sin(a)});
    }
    s.slices = {{0.0, {circle("O", 0, 0, 3), circle("h", 0, 0, 1)}}, {1.0, {c_shape}}};
    const auto f0 = orient_and_nest(s.slices[0], "t");
    const auto f1 = orient_and_nest(s.slices[1], "t");
    const auto m = map_slices(s.slices[0], f0, s.slices[1], f1, 0.1);
    CHECK(m.one_handles == 1);
    REQUIRE(m.groups.size() == 1);
    CHECK(m.groups[0].lower.size() == 2);  // the hole joined its parent's tiling
    // Covered hole -> cap.
    ContourStack t = s;
    t.slices[1] = {1.0, {circle("P", 0, 0, 3)}};
    const auto g1 = orient_and_nest(t.slices[1], "t");
    const auto m2 = map_slices(t.slices[0], f0, t.slices[1], g1, 0.1);
    CHECK(m2.one_handles == 0);
    CHECK(names(m2.groups, t.slices[0], t.slices[1]) == std::set<std::string>{"O,|P,:solids", "h,|:hole_cap"});
    reconstruct_checked(s);
    reconstruct_checked(t);
}

// ---------------------------------------------------------------------------------------------------------------
// Analytic solids. Hausdorff bound: 0.5 of the slice spacing h where a contour ends between slices (where it ends
// is unknown within the interval; the mid-height cap bounds the error by h/2), 0.3 h otherwise.

TEST_CASE("sphere and ellipsoid: genus 0, Hausdorff, re-slicing", "[modeling][slices][analytic]") {
    const int n = 16;
    const double h = 2.0 / n;
    auto sphere = [](double x, double y, double z) { return sphere_sdf(x, y, z, 0, 0, 0, 1); };
    auto st = stack_implicit("sphere", sphere, -1, 1, n, 1.2, 96);
    auto c = reconstruct_checked(st);
    CHECK(genera(c.r.report) == std::vector<long>{0});
    const double d1 = mesh_to_surface(c.r.mesh, sphere);
    std::vector<Vec3> samples;
    for (int i = 0; i < 40; ++i)
        for (int j = 0; j < 20; ++j) {
            const double th = umbra::pi * (j + 0.5) / 20, ph = 2 * umbra::pi * i / 40;
            samples.push_back({std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)});
        }
    const double d2 = surface_to_mesh(c.r.mesh, samples);
    WARN("sphere: Hausdorff mesh->surface " << d1 / h << " h, surface->mesh " << d2 / h << " h, volume "
                                            << volume(c.r.mesh) << " (4/3 pi = " << 4 * umbra::pi / 3 << ")");
    CHECK(std::max(d1, d2) < 0.3 * h);
    CHECK(volume(c.r.mesh) == Approx(4 * umbra::pi / 3).epsilon(0.03));
    const double e = max_reslice_error(c.r, st, h);
    WARN("sphere: worst re-slicing symmetric difference " << e * 100 << " %");
    CHECK(e < 0.01);

    auto ell = [](double x, double y, double z) {
        const double a = 1.5, b = 1.0, cc = 0.8;
        const double k0 = std::sqrt(x * x / (a * a) + y * y / (b * b) + z * z / (cc * cc));
        const double k1 = std::sqrt(x * x / (a * a * a * a) + y * y / (b * b * b * b) + z * z / (cc * cc * cc * cc));
        return k0 * (k0 - 1) / k1;  // Quilez's ellipsoid distance bound
    };
    check_solid(stack_implicit("ellipsoid", ell, -0.8, 0.8, n, 1.7, 96), ell, {0}, 0.3);
}

TEST_CASE("torus about z (annuli) and on its side (branching): genus 1", "[modeling][slices][analytic]") {
    auto tz = [](double x, double y, double z) { return torus_sdf(x, y, z, 0, 0, 0, 1.0, 0.45); };
    check_solid(stack_implicit("torus about z", tz, -0.45, 0.45, 10, 1.6, 96), tz, {1}, 0.3);

    // On its side: slices show one disk, then two disks (branching), then one again.
    auto tx = [](double x, double y, double z) { return torus_sdf(x, z, y, 0, 0, 0, 1.0, 0.4); };
    check_solid(stack_implicit("torus on its side", tx, -1.4, 1.4, 20, 1.6, 96), tx, {1}, 0.3);
}

TEST_CASE("two spheres that merge, a hollow sphere, a double torus", "[modeling][slices][analytic]") {
    auto merge = [](double x, double y, double z) {
        return std::min({sphere_sdf(x, y, z, 0, 0, -0.6, 1.0), sphere_sdf(x, y, z, -0.8, 0, 0.6, 0.6),
                         sphere_sdf(x, y, z, 0.8, 0, 0.6, 0.6)});
    };
    // Hausdorff bound 0.65 h: the branching slab, where the saddle lies somewhere inside it.
    const auto cm = check_solid(stack_implicit("merging spheres", merge, -1.6, 1.2, 20, 1.6, 96), merge, {0}, 0.65);
    CHECK(cm.r.report.groups.at("solids") > 0);

    auto hollow = [](double x, double y, double z) {
        const double r = std::sqrt(x * x + y * y + z * z);
        return std::max(r - 1.0, 0.55 - r);
    };
    // Two shells, each of genus 0.
    const auto ch = check_solid(stack_implicit("hollow sphere", hollow, -1, 1, 16, 1.2, 96), hollow, {0, 0}, 0.5);
    CHECK(ch.r.report.groups.at("hole_cap") == 2);  // the void's floor and ceiling
    CHECK(volume(ch.r.mesh) == Approx(4 * umbra::pi / 3 * (1 - 0.55 * 0.55 * 0.55)).epsilon(0.05));

    auto dtorus = [](double x, double y, double z) {
        return std::min(torus_sdf(x, y, z, -0.9, 0, 0, 0.7, 0.3), torus_sdf(x, y, z, 0.9, 0, 0, 0.7, 0.3));
    };
    // Hausdorff bound 0.4 h: thin annuli capped at the top and bottom.
    check_solid(stack_implicit("double torus", dtorus, -0.3, 0.3, 8, 2.0, 128), dtorus, {2}, 0.4);
}

TEST_CASE("naive whole-slice tiling bridges unrelated regions; mapping groups do not", "[modeling][slices][baseline]") {
    // Two columns; the right one ends after the first slice. Naive BG ties its disk to the left column.
    ContourStack s;
    s.source = "test";
    s.name = "bridge";
    s.slices = {{0.0, {circle("left", -3, 0, 1), circle("right", 3, 0, 1)}},
                {1.0, {circle("left1", -3, 0, 1)}},
                {2.0, {circle("left2", -3, 0, 1)}}};
    auto umbra_r = reconstruct_checked(s);
    ReconstructOptions naive;
    naive.mapping_groups = false;
    ContourStack s2 = s;
    auto naive_r = reconstruct_surface(s2, naive);
    const double lu = longest_edge(umbra_r.r.mesh), ln = longest_edge(naive_r.mesh);
    const double au = surface_area(umbra_r.r.mesh), an = surface_area(naive_r.mesh);
    WARN("bridge: longest edge umbra " << lu << " vs naive " << ln << "; area umbra " << au << " vs naive " << an);
    CHECK(lu < 2.5);   // nothing longer than the disk diameter plus a slice
    CHECK(ln > 4.0);   // the bridge spans the 6-unit gap
    CHECK(an > 1.1 * au);
    CHECK(umbra_r.r.report.components.size() == 2);
}

TEST_CASE("prostate RT structure set: prostate, prostate (MRI), urethra reconstruct to closed manifolds",
          "[modeling][slices][real]") {
    auto stacks = read_contour_stacks(kData + "prostate_rtstruct_contours.txt");
    for (auto& st : stacks) {
        if (st.name == "Rectum") continue;  // see the hidden test below
        auto c = reconstruct_checked(st);
        const auto& r = c.r.report;
        WARN(st.name << ": " << r.slices << " slices, " << r.contour_vertices << " contour vertices (+"
                     << r.added_vertices << "), " << r.triangles << " triangles, components " << r.components.size()
                     << ", genus " << (r.components.empty() ? -9 : r.components[0].genus)
                     << ", self-intersection-free " << r.self_intersection_free);
        CHECK(r.components.size() == 1);
        CHECK(genera(r) == std::vector<long>{0});
        CHECK(r.self_intersection_checked);
        CHECK(r.self_intersection_free);  // the prostate's -15..-10 slab: a pinch copy moved into its own cone
        CHECK(max_reslice_error(c.r, st, 5.0) < 0.01);
    }
}

// The rectum's z = -35 contour: 3329 vertices 0.02 mm apart (runs of nearly collinear points given to 4 decimals)
// tracing a 14-corner polygon, between two 16-vertex contours 5 mm away. Without the Douglas-Peucker step the
// tiling left 6 boundary edges, 2 T-junctions and 2 detached pieces from pinch copies.
TEST_CASE("prostate RT structure set: the rectum reconstructs to a closed manifold",
          "[modeling][slices][real][rectum]") {
    auto stacks = read_contour_stacks(kData + "prostate_rtstruct_contours.txt");
    bool seen = false;
    for (auto& st : stacks) {
        if (st.name != "Rectum") continue;
        seen = true;
        auto c = reconstruct_checked(st);
        const auto& r = c.r.report;
        WARN("Rectum: " << r.contour_vertices << " contour vertices, " << r.simplified_vertices
                        << " dropped by simplification at " << r.simplify_tolerance_max << " mm, " << r.triangles
                        << " triangles, components " << r.components.size() << ", self-intersection-free "
                        << r.self_intersection_free << ", re-slicing " << 100 * max_reslice_error(c.r, st, 5.0)
                        << " %");
        CHECK(r.simplified_vertices > 3000);
        CHECK(r.simplify_tolerance_max == Approx(0.01));
        CHECK(r.components.size() == 1);
        CHECK(genera(r) == std::vector<long>{0});
        CHECK(r.self_intersection_checked);
        CHECK(r.self_intersection_free);
        CHECK(max_reslice_error(c.r, st, 5.0) < 0.01);  // against the unsimplified input contours
    }
    CHECK(seen);
}

TEST_CASE("Douglas-Peucker ring simplification", "[modeling][slices][simplify]") {
    // A square sampled densely along its sides with sub-tolerance jitter: back to its 4 corners.
    std::vector<Vec2> ring;
    const Vec2 corners[4] = {{0, 0}, {10, 0}, {10, 10}, {0, 10}};
    for (int k = 0; k < 4; ++k)
        for (int i = 0; i < 100; ++i) {
            const double t = i / 100.0, j = (i % 2 ? 1e-4 : -1e-4) * (i > 0);
            const Vec2 a = corners[k], b = corners[(k + 1) % 4];
            ring.push_back({a.x + t * (b.x - a.x) + j * (b.y - a.y) / 10,
                            a.y + t * (b.y - a.y) - j * (b.x - a.x) / 10});
        }
    const auto s = simplify_ring(ring, 1e-3);
    CHECK(s.size() == 4);
    CHECK(std::abs(modeling::signed_area(s) - 100) < 1e-9);
    CHECK(simplify_ring(ring, 0).size() == ring.size());
    // A circle whose sagitta exceeds the tolerance keeps every vertex.
    std::vector<Vec2> circle;
    for (int k = 0; k < 48; ++k) circle.push_back({std::cos(2 * umbra::pi * k / 48), std::sin(2 * umbra::pi * k / 48)});
    CHECK(simplify_ring(circle, 1e-3).size() == 48);
}
