// Slice stacks traced from label volumes (binary masks: staircase outlines, long collinear runs at 0°/45°/90°, the
// same xy on consecutive slices): the NIfTI reader, the marching-squares tracer, closed self-intersection-free
// manifolds on random, analytic and real (brain MRI labels) stacks, invariance under translation, and the fidelity
// of the surfaces against the voxels they were traced from.
#include <catch2/catch.hpp>

#include <chrono>
#include <filesystem>
#include <map>
#include <cmath>
#include <fstream>
#include <random>

#include "modeling/slices_volumes.hpp"
#include "support/errors.hpp"
#include "umbra/base/error.hpp"
#include "umbra/modeling/slices.hpp"
#include "umbra/modeling/slices_volume.hpp"

using namespace umbra;
using namespace umbra::modeling;
using namespace umbra::test;

namespace {

const std::string kBrain = std::string(UMBRA_TEST_DATA_DIR) + "/slices-brain/";

const LabelVolume& brain_labels() {
    static const LabelVolume v = read_nifti_labels(kBrain + "KmeansTest_T1KmeansPrelimSegmentation.nii.gz");
    return v;
}
const LabelVolume& brain_mask() {
    static const LabelVolume v = read_nifti_labels(kBrain + "KmeansTest_T1RawSkullStrip.nii.gz");
    return v;
}

/// The closed-surface contract: closed, manifold, consistently oriented, self-intersection check run and clean,
/// no T-junction and no degenerate triangle.
void check_closed(const ReconstructReport& rep, const std::string& name) {
    INFO(name << ": " << rep.triangles << " triangles, boundary " << rep.mesh.boundary_edges << ", non-manifold e/v "
              << rep.mesh.non_manifold_edges << "/" << rep.mesh.non_manifold_vertices << ", T-junctions "
              << rep.mesh.t_junctions << ", capped groups " << rep.capped_groups
              << (rep.mesh.problems.empty() ? "" : ", first problem: " + rep.mesh.problems[0])
              << (rep.warnings.empty() ? "" : ", first warning: " + rep.warnings[0]));
    CHECK(rep.closed);
    CHECK(rep.manifold);
    CHECK(rep.oriented);
    CHECK(rep.self_intersection_checked);
    CHECK(rep.self_intersection_free);
    CHECK(rep.mesh.t_junctions == 0);
    CHECK(rep.mesh.degenerate_triangles == 0);
}

std::vector<long> genera(const ReconstructReport& r) {
    std::vector<long> g;
    for (const auto& c : r.components) g.push_back(c.genus);
    std::sort(g.begin(), g.end());
    return g;
}

/// A random blob per slice (union of three ellipses near the centre, drifting from slice to slice), 20 × 20 voxels.
LabelVolume random_blobs(unsigned seed, int slices) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> U(0, 1);
    LabelVolume v;
    v.size = {20, 20, slices};
    v.spacing = {1, 1, 1.5};
    v.source = "random blobs " + std::to_string(seed);
    v.labels.assign(static_cast<std::size_t>(400 * slices), 0);
    for (int k = 0; k < slices; ++k)
        for (int e = 0; e < 3; ++e) {
            const double cx = 10 + 4 * (U(rng) - 0.5), cy = 10 + 4 * (U(rng) - 0.5), a = 2 + 5 * U(rng),
                         b = 2 + 5 * U(rng), th = 3 * U(rng);
            for (int j = 0; j < 20; ++j)
                for (int i = 0; i < 20; ++i) {
                    const double x = i - cx, y = j - cy;
                    const double u = (x * std::cos(th) + y * std::sin(th)) / a;
                    const double w = (-x * std::sin(th) + y * std::cos(th)) / b;
                    if (u * u + w * w < 1) v.labels[static_cast<std::size_t>(i + 20 * (j + 20 * k))] = 1;
                }
        }
    return v;
}

struct Traced {
    ContourStack input;
    Reconstruction r;
    StackFidelity f;
};

/// Label slices stand for voxel slabs: prism caps (CapShape::prism) unless `caps` says otherwise.
Traced trace_and_build(const LabelVolume& v, const LabelTraceOptions& o, const std::string& name,
                       bool fidelity = true, CapShape caps = CapShape::prism) {
    Traced t;
    t.input = trace_label_stack(v, o, name);
    ContourStack st = t.input;
    ReconstructOptions ro;
    ro.caps = caps;
    t.r = reconstruct_surface(st, ro);
    if (fidelity) t.f = measure_fidelity(t.r.mesh, t.input, v, o);
    return t;
}

}  // namespace

TEST_CASE("NIfTI-1 reader: the brain volumes of ITK's k-means example", "[modeling][slices][volume][io]") {
    const auto& v = brain_labels();
    CHECK(v.size == std::array<int, 3>{128, 128, 62});
    CHECK(v.spacing == std::array<double, 3>{2, 2, 3});
    // Label histogram counted independently (Python gzip + struct over the same file): 1 is the background.
    std::map<int, std::size_t> count;
    for (auto l : v.labels) ++count[l];
    CHECK(count[1] == 729202);
    CHECK(count[2] == 114711);
    CHECK(count[6] == 47201);
    std::size_t brain = 0;
    for (auto l : brain_mask().labels) brain += l != 0;
    CHECK(brain == 112679 + 15667 + 126);
    // Bad input names the file and the field.
    const std::string dir = std::string(UMBRA_BINARY_DIR) + "/test_slices_volume";
    std::filesystem::create_directories(dir);
    {
        std::ofstream f(dir + "/short.nii", std::ios::binary);
        f << "not a nifti file";
    }
    CHECK_THAT(error_of([&] { read_nifti_labels(dir + "/short.nii"); }),
               Catch::Contains("short.nii") && Catch::Contains("348"));
    {
        std::ifstream in(kBrain + "KmeansTest_T1RawSkullStrip.nii.gz", std::ios::binary);
        std::string gz((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        std::ofstream f(dir + "/cut.nii.gz", std::ios::binary);
        f << gz.substr(0, gz.size() / 2);
    }
    CHECK_THAT(error_of([&] { read_nifti_labels(dir + "/cut.nii.gz"); }), Catch::Contains("cut.nii.gz"));
    CHECK_THAT(error_of([&] { read_nifti_labels(dir + "/missing.nii"); }), Catch::Contains("missing.nii"));
}

TEST_CASE("marching squares on binary masks: areas, saddles, holes, the image border", "[modeling][slices][volume]") {
    // Closed forms: each convex corner of the voxel outline cuts 1/8 voxel, each concave one adds 1/8.
    auto area_of = [](const ContourStack& st) {
        Slice s = st.slices.at(0);
        orient_and_nest(s, "test");
        Rings r;
        for (const auto& c : s.contours) r.push_back(c.points);
        return region_area(r);
    };
    LabelVolume v;
    v.size = {6, 6, 1};
    v.spacing = {2, 3, 1};
    v.source = "test";
    v.labels.assign(36, 0);
    v.labels[2 + 6 * 2] = 1;  // one voxel: a diamond of half its area
    auto st = trace_label_stack(v, {{1}}, "one");
    REQUIRE(st.slices.size() == 1);
    REQUIRE(st.slices[0].contours.size() == 1);
    CHECK(st.slices[0].contours[0].points.size() == 4);
    CHECK(area_of(st) == Approx(0.5 * 6));
    // Two voxels touching at a corner (a saddle): kept apart.
    v.labels[3 + 6 * 3] = 1;
    st = trace_label_stack(v, {{1}}, "saddle");
    CHECK(st.slices[0].contours.size() == 2);
    // A ring of 8 voxels around an empty one: 2 contours, one a hole: the 3×3 block less its 4 corner cuts (8.5
    // voxels), less the hole, the empty voxel's diamond (0.5).
    std::fill(v.labels.begin(), v.labels.end(), 0);
    for (int j = 1; j <= 3; ++j)
        for (int i = 1; i <= 3; ++i)
            if (i != 2 || j != 2) v.labels[i + 6 * j] = 1;
    st = trace_label_stack(v, {{1}}, "ring");
    CHECK(st.slices[0].contours.size() == 2);
    CHECK(area_of(st) == Approx((9 - 0.5 - 0.5) * 6));
    // The whole image: closed along the border (the padding), a square with its four corners cut.
    std::fill(v.labels.begin(), v.labels.end(), 1);
    st = trace_label_stack(v, {{1}}, "full");
    CHECK(st.slices[0].contours.size() == 1);
    CHECK(area_of(st) == Approx((36 - 0.5) * 6));
    CHECK_THAT(error_of([&] { trace_label_stack(v, {{}}, "none"); }), Catch::Contains("no labels"));
    CHECK_THAT(error_of([&] { trace_label_stack(v, {{1}, 0}, "step"); }), Catch::Contains("slice_step = 0"));
}

TEST_CASE("voxel-face outlines: exact voxel areas, saddles cut 1/128 voxel apart", "[modeling][slices][volume]") {
    auto area_of = [](const ContourStack& st) {
        Slice s = st.slices.at(0);
        orient_and_nest(s, "test");  // throws if two contours touch
        Rings r;
        for (const auto& c : s.contours) r.push_back(c.points);
        return region_area(r);
    };
    LabelVolume v;
    v.size = {6, 6, 1};
    v.spacing = {2, 3, 1};
    v.source = "test";
    v.labels.assign(36, 0);
    LabelTraceOptions o{{1}};
    o.outline = LabelOutline::voxel_faces;
    v.labels[2 + 6 * 2] = 1;  // one voxel: its square
    auto st = trace_label_stack(v, o, "one");
    REQUIRE(st.slices.at(0).contours.size() == 1);
    CHECK(area_of(st) == Approx(6).epsilon(1e-12));
    // Two voxels touching at a corner: two contours, each voxel less a corner triangle with legs of 1/8 voxel.
    v.labels[3 + 6 * 3] = 1;
    st = trace_label_stack(v, o, "saddle");
    CHECK(st.slices.at(0).contours.size() == 2);
    CHECK(area_of(st) == Approx(2 * 6 * (1 - 1.0 / 128)).epsilon(1e-12));
    // A ring of 8 voxels around an empty one, an L of 3 voxels and the whole image: exact voxel counts.
    std::fill(v.labels.begin(), v.labels.end(), 0);
    for (int j = 1; j <= 3; ++j)
        for (int i = 1; i <= 3; ++i)
            if (i != 2 || j != 2) v.labels[i + 6 * j] = 1;
    st = trace_label_stack(v, o, "ring");
    CHECK(st.slices.at(0).contours.size() == 2);
    CHECK(area_of(st) == Approx(8 * 6).epsilon(1e-12));
    std::fill(v.labels.begin(), v.labels.end(), 1);
    st = trace_label_stack(v, o, "full");
    CHECK(area_of(st) == Approx(36 * 6).epsilon(1e-12));
    // Random masks: the contours' area is the voxel count less 1/128 voxel per saddle side.
    std::mt19937 rng(7);
    for (int trial = 0; trial < 20; ++trial) {
        LabelVolume r;
        r.size = {15, 12, 1};
        r.spacing = {1, 1, 1};
        r.source = "random";
        r.labels.resize(180);
        std::size_t count = 0, saddles = 0;
        for (auto& l : r.labels) count += (l = static_cast<int>(rng() % 2));
        auto at = [&](int i, int j) { return i >= 0 && j >= 0 && i < 15 && j < 12 && r.labels[i + 15 * j] == 1; };
        for (int j = -1; j < 12; ++j)
            for (int i = -1; i < 15; ++i) {
                const bool a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
                saddles += (a && c && !b && !d) || (b && d && !a && !c);
            }
        const auto rs = trace_label_stack(r, o, "random");
        INFO("trial " << trial);
        CHECK(area_of(rs) == Approx(static_cast<double>(count) - 2.0 * saddles / 128).epsilon(1e-12));
    }
}

TEST_CASE("prism caps hold the slab their contour stands for", "[modeling][slices][volume][caps]") {
    // A 10 × 10 square on three slices 1 apart, and a 2 × 2 island on the middle one only: the square's tiling is
    // exact (identical squares), the end caps hold ½ h each, the island 2 × 0.499 h (kPrismMid). With domes the same
    // stack holds less (printed).
    ContourStack st;
    st.name = "prism";
    st.source = "test";
    auto square = [](double x0, double y0, double s, const std::string& id) {
        return Contour{{{x0, y0}, {x0 + s, y0}, {x0 + s, y0 + s}, {x0, y0 + s}}, id};
    };
    for (int k = 0; k < 3; ++k) {
        Slice s;
        s.z = k;
        s.contours.push_back(square(0, 0, 10, "sq" + std::to_string(k)));
        if (k == 1) s.contours.push_back(square(20, 0, 2, "island"));
        st.slices.push_back(s);
    }
    ReconstructOptions o;
    o.caps = CapShape::prism;
    ContourStack a = st;
    const auto r = reconstruct_surface(a, o);
    check_closed(r.report, "prism caps");
    CHECK(mesh_volume(r.mesh) == Approx(100 * 3 + 4 * 2 * 0.499).epsilon(1e-12));
    const auto& by = r.report.volume_by_source;
    CHECK(by.at("solid_cap").count == 2);
    CHECK(by.at("solid_cap").actual == Approx(4 * 2 * 0.499).epsilon(1e-12));
    CHECK(by.at("solid_cap").expected == Approx(4 * 2 * 0.5).epsilon(1e-12));
    CHECK(by.at("tiled_solids").actual == Approx(200).epsilon(1e-12));
    CHECK(by.at("end").actual == Approx(100).epsilon(1e-12));
    ContourStack b = st;
    const auto d = reconstruct_surface(b, {});
    check_closed(d.report, "dome caps");
    WARN("dome caps: volume " << mesh_volume(d.mesh) << " against the prisms' " << mesh_volume(r.mesh));
    CHECK(mesh_volume(d.mesh) < mesh_volume(r.mesh));
}

TEST_CASE("binary-traced stacks: two slices, one contour each, close into manifolds", "[modeling][slices][volume][staircase]") {
    // The case: one staircase contour per slice, a zero-area triangular hole on a collinear run.
    for (unsigned seed = 0; seed < 150; ++seed) {
        const auto v = random_blobs(seed, 2);
        const auto t = trace_and_build(v, {{1}}, "blob", false);
        INFO("seed " << seed);
        check_closed(t.r.report, "two-slice blob");
        CHECK(t.r.report.capped_groups == 0);
    }
}

TEST_CASE("binary-traced stacks: random five-slice stacks close into manifolds", "[modeling][slices][volume][staircase]") {
    for (unsigned seed = 1000; seed < 1080; ++seed) {
        const auto v = random_blobs(seed, 5);
        const auto t = trace_and_build(v, {{1}}, "blob", false);
        INFO("seed " << seed);
        check_closed(t.r.report, "five-slice blob");
    }
}

TEST_CASE("binary-traced analytic volumes: topology and fidelity", "[modeling][slices][volume][analytic]") {
    const std::map<std::string, std::vector<long>> expected{
        {"two tori", {1, 1}},          {"sphere with cavity", {0, 0}}, {"branching Y", {0}},
        {"split into five", {0}},      {"hole appears and vanishes", {0, 0, 0}},
        {"two organs touching", {0}}};
    for (const auto& name : analytic_volume_names()) {
        const auto v = analytic_volume(name);
        for (int step : {1, 2}) {
            const auto t = trace_and_build(v, {{1, 2}, step}, name);
            const auto& rep = t.r.report;
            const auto& f = t.f;
            WARN(name << " (every " << step << "): " << rep.contours << " contours, " << rep.triangles
                      << " triangles, capped groups " << rep.capped_groups << ", genus per component "
                      << ::Catch::Detail::stringify(genera(rep)) << "; volume vs voxels " << 100 * f.volume_error
                      << " %, vs contours " << 100 * f.contour_volume_error
                      << " %, area median " << 100 * f.area_error_median << " % (max " << 100 * f.area_error_max
                      << " %), Hausdorff " << f.hausdorff << ", mean " << f.mean_distance << " voxel diagonals");
            INFO(name << " every " << step);
            check_closed(rep, name);
            if (step == 1 && rep.capped_groups == 0) CHECK(genera(rep) == expected.at(name));
            // Against the contours' own volume (Σ area × slab): the reconstruction's share of the error. Against
            // the voxels (printed): also marching squares' corner cuts, 1/8 voxel each, a few % on these small
            // shapes (the brain mask below: 0.4 %).
            // Every 2nd slice of these small shapes (8–15 slices): printed only; the mid-height dome caps (an elliptic
            // profile holds 2/3 of the slab they stand for) then weigh a few %.
            if (step == 1) CHECK(std::abs(f.contour_volume_error) < 0.03);
            CHECK(f.area_error_median < 0.02);
            CHECK(f.hausdorff <= 2);
        }
    }
    // The two organs one at a time: each closed, and they touch (their meshes share the plane x = 30).
    const auto v = analytic_volume("two organs touching");
    for (int label : {1, 2}) {
        const auto t = trace_and_build(v, {{label}}, "organ " + std::to_string(label));
        check_closed(t.r.report, "organ");
        CHECK(genera(t.r.report) == std::vector<long>{0});
        WARN("organ " << label << ": volume vs voxels " << 100 * t.f.volume_error << " %, vs contours "
                      << 100 * t.f.contour_volume_error << " %, Hausdorff " << t.f.hausdorff);
        CHECK(t.f.area_error_median < 0.02);
        CHECK(t.f.hausdorff <= 2);
    }
}

TEST_CASE("brain MRI: the brain mask, every slice and every 3rd, is closed with its fidelity",
          "[modeling][slices][volume][real][brain]") {
    for (int step : {1, 3}) {
        const auto t = trace_and_build(brain_mask(), {{4, 5, 6}, step}, "brain mask");
        const auto& rep = t.r.report;
        const auto& f = t.f;
        WARN("brain mask (every " << step << "): " << rep.slices << " slices, " << rep.contours << " contours, "
                                  << rep.contour_vertices << " contour vertices, " << rep.triangles
                                  << " triangles, genus " << ::Catch::Detail::stringify(genera(rep)) << "; volume "
                                  << f.mesh_volume << " vs voxels " << f.voxel_volume << " (" << 100 * f.volume_error
                                  << " %), area median " << 100 * f.area_error_median << " % (max "
                                  << 100 * f.area_error_max << " %), Hausdorff " << f.hausdorff << ", mean "
                                  << f.mean_distance << " voxel diagonals");
        check_closed(rep, "brain mask");
        CHECK(std::abs(f.volume_error) < 0.03);
        CHECK(f.area_error_median < 0.02);
        CHECK(f.hausdorff <= 2);
    }
}

namespace {
/// One k-means label stack: closed, and its fidelity. With the voxel-face outline the contours hold the voxels'
/// area, so the volume is checked against the voxels; with marching squares (corner cuts of 1/8 voxel, several % on
/// these speckled labels) against the contours' own volume.
void check_label(int label, int step, LabelOutline outline) {
    LabelTraceOptions o{{label}, step};
    o.outline = outline;
    const auto t0 = std::chrono::steady_clock::now();
    const auto t = trace_and_build(brain_labels(), o, "label " + std::to_string(label));
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto& rep = t.r.report;
    const auto& f = t.f;
    const bool faces = outline == LabelOutline::voxel_faces;
    WARN("label " << label << " (every " << step << ", " << (faces ? "voxel faces" : "marching squares")
                  << "): " << rep.contours << " contours, " << rep.contour_vertices << " vertices, "
                  << rep.components.size() << " components, " << rep.capped_groups << " groups capped, "
                  << rep.lowered_caps << " caps lowered; volume vs voxels " << 100 * f.volume_error << " %, vs contours "
                  << 100 * f.contour_volume_error << " %, area median " << 100 * f.area_error_median
                  << " %, Hausdorff " << f.hausdorff << ", mean " << f.mean_distance << " voxel diagonals; " << sec
                  << " s with the fidelity");
    check_closed(rep, "label " + std::to_string(label));
    CHECK(std::abs(faces ? f.volume_error : f.contour_volume_error) < 0.03);
    CHECK(f.area_error_median < 0.02);
    CHECK(f.hausdorff <= 2);
}
}  // namespace

TEST_CASE("brain MRI: k-means tissue labels (many contours, islands, nested holes) are closed",
          "[modeling][slices][volume][real][brain][.slow]") {
    for (int label : {2, 3, 4, 5, 6})
        for (int step : {3, 1})
            for (auto outline : {LabelOutline::voxel_faces, LabelOutline::midpoints}) check_label(label, step, outline);
}

TEST_CASE("brain MRI: label 4 every 3rd slice is closed with its volume (the quick real label stack)",
          "[modeling][slices][volume][real][brain]") {
    check_label(4, 3, LabelOutline::voxel_faces);
    check_label(4, 3, LabelOutline::midpoints);
}

TEST_CASE("translation invariance: the same mesh, report and time 1e6 away", "[modeling][slices][volume][frame]") {
    // Marching-squares coordinates are multiples of half a voxel, so x + 1e6 is exact: the local frame must then give
    // the same mesh bit for bit (up to the final addition of the origin), and the same counts.
    struct Case {
        const LabelVolume* v;
        LabelTraceOptions o;
        std::string name;
    };
    const auto tori = analytic_volume("two tori");
    const auto organs = analytic_volume("two organs touching");
    std::vector<Case> cases;
    auto add = [&](const LabelVolume* v, std::vector<std::int32_t> labels, int step, const std::string& name) {
        LabelTraceOptions o;
        o.labels = std::move(labels);
        o.slice_step = step;
        cases.push_back({v, o, name});
    };
    add(&brain_mask(), {4, 5, 6}, 3, "brain mask");
    add(&tori, {1}, 1, "two tori");
    add(&organs, {1, 2}, 1, "two organs");
    for (const auto& c : cases) {
        auto o2 = c.o;
        o2.offset = {1e6, -2e6, 5e5};
        auto t0 = std::chrono::steady_clock::now();
        const auto a = trace_and_build(*c.v, c.o, c.name, false);
        const double ta = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        t0 = std::chrono::steady_clock::now();
        const auto b = trace_and_build(*c.v, o2, c.name, false);
        const double tb = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        INFO(c.name << ": " << ta << " s at the origin, " << tb << " s translated");
        REQUIRE(a.r.mesh.triangles.size() == b.r.mesh.triangles.size());
        CHECK(a.r.mesh.triangles == b.r.mesh.triangles);
        REQUIRE(a.r.mesh.vertices.size() == b.r.mesh.vertices.size());
        double worst = 0;
        for (std::size_t i = 0; i < a.r.mesh.vertices.size(); ++i)
            worst = std::max(worst, norm(b.r.mesh.vertices[i] - o2.offset - a.r.mesh.vertices[i]));
        CHECK(worst < 1e-6);
        check_closed(b.r.report, c.name + " translated");
        CHECK(a.r.report.warnings.size() == b.r.report.warnings.size());
        CHECK(a.r.report.capped_groups == b.r.report.capped_groups);
        CHECK(tb < 2 * ta + 0.5);
    }
}

TEST_CASE("fidelity: a box shifted by one voxel, its distances and where they are attained",
          "[modeling][slices][volume][fidelity]") {
    // A 3 × 3 block of unit voxels on one slice (the voxel boundary: the box [0.5, 3.5]² × [−0.5, 0.5]) against the
    // same box moved +1 along x: every mesh point on its face x = 4.5 is 1 from the voxel face x = 3.5, every
    // voxel-boundary point on x = 0.5 is 1 from the mesh, and nothing is farther (closed forms).
    LabelVolume v;
    v.size = {5, 5, 1};
    v.spacing = {1, 1, 1};
    v.source = "block";
    v.labels.assign(25, 0);
    for (int j = 1; j <= 3; ++j)
        for (int i = 1; i <= 3; ++i) v.labels[static_cast<std::size_t>(i + 5 * j)] = 1;
    LabelTraceOptions o{{1}};
    o.outline = LabelOutline::voxel_faces;
    const auto st = trace_label_stack(v, o, "block");
    TriangleMesh m;
    const double x0 = 1.5, x1 = 4.5, y0 = 0.5, y1 = 3.5, z0 = -0.5, z1 = 0.5;
    for (int k = 0; k < 8; ++k) m.vertices.push_back({k & 1 ? x1 : x0, k & 2 ? y1 : y0, k & 4 ? z1 : z0});
    // Outward faces of the box (vertex k: bit 0 x, bit 1 y, bit 2 z).
    const std::array<std::array<std::uint32_t, 4>, 6> quads{{{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                                             {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}}};
    for (const auto& q : quads) {
        m.triangles.push_back({q[0], q[1], q[2]});
        m.triangles.push_back({q[0], q[2], q[3]});
    }
    const auto f = measure_fidelity(m, st, v, o);
    CHECK(f.mesh_volume == Approx(9));
    CHECK(f.voxel_volume == Approx(9));
    CHECK(f.voxel_diagonal == Approx(std::sqrt(3.0)));
    CHECK(f.mesh_to_voxels * f.voxel_diagonal == Approx(1));
    CHECK(f.voxels_to_mesh * f.voxel_diagonal == Approx(1));
    CHECK(f.hausdorff == Approx(1 / std::sqrt(3.0)));
    CHECK(f.mesh_to_voxels_at.x == Approx(4.5));
    CHECK(f.voxels_to_mesh_at.x == Approx(0.5));
}

TEST_CASE("staircase joint: label 6's capped branching slab closes on the voxels' own faces",
          "[modeling][slices][volume][real][brain][joint]") {
    // Slices 28..33 of k-means label 6 (the branching group of 9 lower / 6 upper contours between slices 30 and 31
    // whose prism lids stood 4.3 voxels from every voxel face, Hausdorff 2.11), traced with voxel faces: the groups
    // the Delaunay tiling cannot make are joined at mid-height, where the voxels of both slices end.
    const auto& full = brain_labels();
    LabelVolume v = full;
    const int k0 = 28, nk = 6;
    v.size[2] = nk;
    const std::size_t plane = static_cast<std::size_t>(full.size[0]) * full.size[1];
    v.labels.assign(full.labels.begin() + static_cast<long>(plane * k0),
                    full.labels.begin() + static_cast<long>(plane * (k0 + nk)));
    LabelTraceOptions o{{6}, 1};
    o.outline = LabelOutline::voxel_faces;
    const auto t = trace_and_build(v, o, "label 6 slices 28-33");
    const auto& rep = t.r.report;
    WARN("label 6, slices 28-33 (voxel faces): " << rep.contours << " contours, " << rep.capped_groups
                                                 << " groups capped, " << rep.staircase_joints
                                                 << " joined at mid-height; volume vs voxels "
                                                 << 100 * t.f.volume_error << " %, Hausdorff " << t.f.hausdorff
                                                 << " (mesh->voxels " << t.f.mesh_to_voxels << "), mean "
                                                 << t.f.mean_distance << " voxel diagonals");
    check_closed(rep, "label 6 slices 28-33");
    REQUIRE(rep.capped_groups > 0);
    // Every group capped instead is joined (its slab's joint is a manifold), and a joint stands on the voxels'
    // faces: no point of the mesh is farther from the voxel boundary than a tiled wall can be.
    CHECK(rep.staircase_joints == rep.capped_groups);
    CHECK(t.f.hausdorff <= 2);
    CHECK(std::abs(t.f.volume_error) < 0.03);
    CHECK(t.f.area_error_median < 0.02);
}
