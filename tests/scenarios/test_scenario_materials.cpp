// Materials and sources of a scenario: [[materials.custom]] (each model, its errors), per-building materials from a
// footprint attribute, materials.terrain without terrain, and a satellite's slant range from its orbit through the
// Earth-centred geometry (law of cosines), checked against the closed form.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "umbra/base/error.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "umbra/scenarios/adapters.hpp"
#include "umbra/scenarios/scenario.hpp"
#include "umbra/scenarios/scene_build.hpp"
#include "support/errors.hpp"

using namespace umbra::scenarios;
using Catch::Contains;
using umbra::test::error_of;
namespace fs = std::filesystem;

namespace {

const std::string kInline = std::string(UMBRA_TEST_DATA_DIR) + "/scenarios/inline.toml";
constexpr double kPi = 3.14159265358979323846;

/// A flat scene (no CRS), one receiver point, the source and extra sections as given.
std::string flat(const std::string& source, const std::string& extra = "", const std::string& terrain = "flat") {
    return "version = 1\n[terrain]\nkind = \"" + terrain + "\"\nextent = [-100, -100, 100, 100]\n[source]\n" + source +
           "\n[receivers]\ngrid = false\n[[receivers.point]]\nx = 0\ny = 0\n" + extra;
}

}  // namespace

TEST_CASE("[[materials.custom]]: constant, P.2040 power law, P.527 soil and base models", "[scenarios][materials]") {
    const Scenario s = parse_scenario_text(
        flat("frequency_hz = 28e9",
             "[materials]\nwalls = \"my_wall\"\nroofs = \"concrete_20cm\"\nterrain = \"sandy\"\n"
             "[[materials.custom]]\nname = \"my_wall\"\npermittivity = 4.5\nconductivity_s_per_m = 0.02\n"
             "scattering_coefficient = 0.4\n"
             "[[materials.custom]]\nname = \"lab\"\nitu_a = 3\nitu_b = 0.1\nitu_c = 0.01\nitu_d = 1.2\n"
             "frequency_range_ghz = [20, 40]\n"
             "[[materials.custom]]\nname = \"sandy\"\nsoil_sand_percent = 70\nsoil_clay_percent = 10\n"
             "soil_water_content = 0.1\n"
             "[[materials.custom]]\nname = \"concrete_20cm\"\nbase = \"concrete\"\nthickness_m = 0.2\n"),
        kInline);
    REQUIRE(s.materials.custom.size() == 4);
    CHECK(s.materials.walls == "my_wall");
    const double f = 28e9, f_ghz = 28;
    const auto wall = scenario_material(s.materials, "my_wall");
    CHECK(wall.relative_permittivity(f) == std::complex<double>(4.5, -17.98 * 0.02 / f_ghz));  // eq. 9b
    CHECK(wall.scattering_coefficient == 0.4);
    CHECK(wall.thickness_m == 0);
    const auto lab = scenario_material(s.materials, "lab");
    CHECK(lab.real_permittivity(f) == Approx(3 * std::pow(f_ghz, 0.1)));   // eq. 28
    CHECK(lab.conductivity_s_per_m(f) == Approx(0.01 * std::pow(f_ghz, 1.2)));  // eq. 29
    const auto sandy = scenario_material(s.materials, "sandy");
    umbra::raytrace::SoilComposition soil;
    soil.sand_percent = 70, soil.clay_percent = 10, soil.water_content = 0.1;
    CHECK(sandy.relative_permittivity(f) == umbra::raytrace::p527_soil_permittivity(soil, f));
    const auto c20 = scenario_material(s.materials, "concrete_20cm");
    CHECK(c20.thickness_m == 0.2);
    CHECK(c20.relative_permittivity(f) == umbra::raytrace::material_by_name("concrete").relative_permittivity(f));
    // The slab reflects differently from the half-space of the same concrete.
    const auto r_slab = umbra::raytrace::reflection_coefficients(c20, 3e9, 0.8);
    umbra::raytrace::Material half = umbra::raytrace::material_by_name("concrete");
    half.thickness_m = 0;   // the built-in is a 20 cm slab by default; its half-space
    const auto r_half = umbra::raytrace::reflection_coefficients(half, 3e9, 0.8);
    CHECK(std::abs(r_slab.te - r_half.te) > 1e-3);
    // An object may name a custom material; the scene carries it.
    const Scenario o = parse_scenario_text(
        flat("kind = \"transmitter\"\nposition = [-50, 0]\nfrequency_hz = 28e9",
             "[materials]\nterrain = \"medium_dry_ground_p527\"\n"
             "[[materials.custom]]\nname = \"glassy\"\npermittivity = 6\nconductivity_s_per_m = 0.1\n"
             "[[objects]]\nkind = \"box\"\nmaterial = \"glassy\"\nmin = [-5, -5, 0]\nmax = [5, 5, 10]\n"),
        kInline);
    const auto scene = build_scene(o);
    bool found = false;
    for (const auto& m : scene->ray_scene->materials()) found |= m.name == "glassy" && m.a == 6;
    CHECK(found);
    // The exports speak P.2040 names: a custom of its own numbers has none (an InputError, not a crash of the
    // Sionna export); a `base` exports as its base, a P.527 ground as its P.2040 class.
    CHECK_THAT(error_of([&] { export_materials(o, *scene); }), Contains("`glassy`") && Contains("base"));
    const Scenario b = parse_scenario_text(
        flat("kind = \"transmitter\"\nposition = [-50, 0]\nfrequency_hz = 28e9",
             "[materials]\nterrain = \"medium_dry_ground_p527\"\n"
             "[[materials.custom]]\nname = \"thick\"\nbase = \"concrete\"\nthickness_m = 0.3\n"
             "[[objects]]\nkind = \"box\"\nmaterial = \"thick\"\nmin = [-5, -5, 0]\nmax = [5, 5, 10]\n"),
        kInline);
    const auto b_scene = build_scene(b);
    const auto exported = export_materials(b, *b_scene);
    const std::set<std::string> names(exported.names.begin(), exported.names.end());
    CHECK(names.count("medium_dry_ground") == 1);
    CHECK(names.count("concrete") == 1);
    CHECK(names.count("thick") == 0);
    CHECK(names.count("medium_dry_ground_p527") == 0);
}

TEST_CASE("[[materials.custom]] errors name the material, the key and the range", "[scenarios][materials]") {
    auto err = [](const std::string& extra, const std::string& source = "frequency_hz = 28e9") {
        return error_of([&] { parse_scenario_text(flat(source, extra), kInline); });
    };
    CHECK_THAT(err("[[materials.custom]]\nname = \"x\"\npermittivity = 3\nitu_a = 3\nfrequency_range_ghz = [1, 2]\n"),
               Contains("needs exactly one model"));
    CHECK_THAT(err("[[materials.custom]]\nname = \"x\"\nthickness_m = 0.1\n"), Contains("needs exactly one model"));
    CHECK_THAT(err("[[materials.custom]]\nname = \"x\"\nitu_a = 3\n"), Contains("frequency_range_ghz"));
    CHECK_THAT(err("[[materials.custom]]\nname = \"concrete\"\npermittivity = 3\n"), Contains("already a material"));
    CHECK_THAT(err("[[materials.custom]]\nname = \"x\"\npermittivity = 3\nscattering_coefficient = 1.5\n"),
               Contains("materials.custom[0].scattering_coefficient = 1.5 is not in [0, 1]"));
    CHECK_THAT(err("[[materials.custom]]\nname = \"x\"\npermittivity = 3\nthickness_m = 0\n"),
               Contains("materials.custom[0].thickness_m = 0 is not in (0, 100]"));
    CHECK_THAT(err("[[materials.custom]]\nname = \"x\"\nsoil_sand_percent = 80\nsoil_clay_percent = 30\n"),
               Contains("over 100"));
    CHECK_THAT(err("[[materials.custom]]\nname = \"x\"\nbase = \"brick\"\nfrequency_range_ghz = [1, 60]\n"),
               Contains("beyond the model's valid range [1, 40]"));
    CHECK_THAT(err("[[materials.custom]]\nname = \"x\"\npermittivity = 3\ncolour = 1\n"),
               Contains("unknown key 'materials.custom[0].colour'"));
    // Outside its frequency range: the material, the frequency and the range, at the line that names it.
    const std::string e = err("[materials]\nwalls = \"lab\"\nterrain = \"wet_ground_p527\"\n[[materials.custom]]\nname = \"lab\"\nitu_a = 3\n"
                              "frequency_range_ghz = [1, 10]\n");
    CHECK_THAT(e, Contains("materials.walls = \"lab\"") && Contains("lab") && Contains("28 GHz") &&
                      Contains("[1, 10] GHz") && Contains("[[materials.custom]]"));
}

TEST_CASE("materials.terrain is not checked without terrain; with terrain it is", "[scenarios][materials]") {
    // 28 GHz is beyond P.2040's grounds (1–10 GHz): the default ground material does not cover it.
    const std::string objects = "[[objects]]\nkind = \"box\"\nmin = [-5, -5, 0]\nmax = [5, 5, 10]\n";
    const std::string source = "kind = \"transmitter\"\nposition = [-50, 0]\nfrequency_hz = 28e9";
    const Scenario none = parse_scenario_text(flat(source, objects, "none"), kInline);
    CHECK(none.materials.terrain == "medium_dry_ground");
    const auto scene = build_scene(none);
    const auto src = source_for(none, *scene);
    std::vector<umbra::Vec3> rx = {{50, 0, 15}};  // sees the transmitter over the box
    const auto r = umbra::raytrace::trace(*scene->ray_scene, src, rx, trace_options(none.trace));
    CHECK(r[0].n_paths >= 1);
    CHECK_THAT(error_of([&] { parse_scenario_text(flat(source, objects, "flat"), kInline); }),
               Contains("materials.terrain = \"medium_dry_ground\"") && Contains("28 GHz") && Contains("[1, 10]"));
    // A ground above 10 GHz: ITU-R P.527-6.
    CHECK_NOTHROW(parse_scenario_text(flat(source, objects + "[materials]\nterrain = \"wet_ground_p527\"\n"), kInline));
}

TEST_CASE("a satellite's slant range comes from its orbit: the law of cosines, not a fixed 20,200 km",
          "[scenarios][source][orbit]") {
    auto range_of = [](const std::string& source) {
        const Scenario s = parse_scenario_text(flat(source), kInline);
        const auto scene = build_scene(s);
        return source_for(s, *scene).range_m;
    };
    // Closed form, written out here: receiver at R from the Earth's centre, satellite at R + h, elevation e:
    // (R + h)² = R² + d² − 2Rd·cos(90° + e)  ⇒  d = −R sin e + √(R² sin² e + 2Rh + h²).
    auto closed_form = [](double e_deg, double h, double R) {
        const double se = std::sin(e_deg * kPi / 180);
        return -R * se + std::sqrt(R * R * se * se + 2 * R * h + h * h);
    };
    const double R = 6'371'008.8;  // no CRS: the mean Earth radius
    const double d5 = range_of("elevation_deg = 5");
    CHECK(d5 == Approx(closed_form(5, 20'200e3, R)).epsilon(1e-12));
    // The fixed default of earlier versions (20,200 km) was 1.93 dB too strong at 5° elevation.
    CHECK(20 * std::log10(d5 / 20'200e3) == Approx(1.937).margin(0.005));
    // Zenith: the altitude itself; GEO and LEO classes; an altitude; the fixed override.
    CHECK(range_of("elevation_deg = 90") == Approx(20'200e3).epsilon(1e-12));
    CHECK(range_of("elevation_deg = 90\norbit = \"geo\"") == Approx(35'786e3).epsilon(1e-12));
    CHECK(range_of("elevation_deg = 30\norbit = \"leo\"") == Approx(closed_form(30, 550e3, R)).epsilon(1e-12));
    CHECK(range_of("elevation_deg = 30\norbit_altitude_m = 1.2e6") == Approx(closed_form(30, 1.2e6, R)).epsilon(1e-12));
    CHECK(range_of("elevation_deg = 5\nrange_m = 2.5e7") == 2.5e7);
    // Geostationary seen from the equator at 0° longitude offset: the textbook 35,786 km at zenith, and from a site
    // on the horizon-limited edge the chord √((R + h)² − R²) at 0° elevation.
    CHECK(closed_form(0, 35'786e3, R) == Approx(std::sqrt(std::pow(R + 35'786e3, 2) - R * R)).epsilon(1e-12));
    CHECK(satellite_slant_range_m(0.0, 35'786e3, R) == Approx(std::sqrt(std::pow(R + 35'786e3, 2) - R * R)).epsilon(1e-12));
    // WGS-84: equatorial and polar radii at 0° and 90°.
    CHECK(wgs84_geocentric_radius_m(0) == Approx(6'378'137.0).epsilon(1e-12));
    CHECK(wgs84_geocentric_radius_m(90) == Approx(6'356'752.314245).epsilon(1e-12));
    // Exclusive keys, and keys of the wrong source kind.
    CHECK_THAT(error_of([&] { range_of("orbit = \"leo\"\nrange_m = 1e6"); }), Contains("overrides the orbit"));
    CHECK_THAT(error_of([&] { range_of("orbit = \"leo\"\norbit_altitude_m = 1e6"); }), Contains("exclusive"));
    CHECK_THAT(error_of([&] { range_of("orbit = \"heo\""); }), Contains("source.orbit = \"heo\" is not one of"));
    CHECK_THAT(error_of([&] { range_of("kind = \"transmitter\"\nposition = [0, 0]\norbit = \"leo\""); }),
               Contains("source.orbit applies only to source.kind = \"satellite\""));
}

TEST_CASE("per-building materials from a footprint attribute; an unknown value is reported by building",
          "[scenarios][materials][buildings]") {
    const fs::path dir = fs::temp_directory_path() / "umbra_test_building_materials";
    fs::create_directories(dir);
    const fs::path fp = dir / "buildings.geojson";
    {
        std::ofstream out(fp);
        // British National Grid, as the terrain below (tests/data/taunton_small: x 321900–322100, y 129700–129900).
        auto square = [](const char* id, const char* mat, double x, double y) {
            const std::string m = mat ? std::string(", \"mat\": \"") + mat + "\"" : "";
            auto p = [&](double dx, double dy) {
                return "[" + std::to_string(x + dx) + ", " + std::to_string(y + dy) + "]";
            };
            return std::string("{\"type\": \"Feature\", \"properties\": {\"id\": \"") + id + "\", \"height\": 8" + m +
                   "}, \"geometry\": {\"type\": \"Polygon\", \"coordinates\": [[" + p(0, 0) + ", " + p(10, 0) + ", " +
                   p(10, 10) + ", " + p(0, 10) + ", " + p(0, 0) + "]]}}";
        };
        out << "{\"type\": \"FeatureCollection\", \"crs\": {\"type\": \"name\", \"properties\": {\"name\": "
               "\"urn:ogc:def:crs:EPSG::27700\"}}, \"features\": ["
            << square("b_brick", "brick", 321950, 129770) << ",\n" << square("b_glass", "glass", 321980, 129770) << ",\n"
            << square("b_odd", "straw", 321950, 129810) << ",\n" << square("b_none", nullptr, 321980, 129810) << "]}";
    }
    const std::string text = "version = 1\n[terrain]\ndem = \"" + std::string(UMBRA_TEST_DATA_DIR) +
                             "/taunton_small/dtm.tif\"\n[source]\nelevation_deg = 45\n"
                             "[receivers]\ngrid = false\n[[receivers.point]]\nx = 322000\ny = 129850\n"
                             "[buildings]\nfootprints = \"" + fp.string() + "\"\nid_attribute = \"id\"\n"
                             "material_attribute = \"mat\"\n"
                             "materials = { brick = \"brick\", glass = \"glass_20mm\" }\n"
                             "[[materials.custom]]\nname = \"glass_20mm\"\nbase = \"glass\"\nthickness_m = 0.02\n";
    const Scenario s = parse_scenario_text(text, (dir / "b.toml").string());
    std::vector<std::string> notes;
    StageHooks hooks;
    hooks.note = [&](const std::string& n) { notes.push_back(n); };
    const auto scene = build_scene(s, hooks);
    const auto& mesh = scene->joined.mesh;
    REQUIRE(scene->joined.buildings.size() == 4);
    std::map<std::string, std::set<std::string>> materials_of;  // building id → materials of its walls and roof
    for (std::uint32_t t = 0; t < mesh.triangle_count(); ++t)
        if (mesh.building[t] >= 0)
            materials_of[scene->joined.buildings[std::size_t(mesh.building[t])].id].insert(
                scene->ray_scene->material_of(t).name);
    CHECK(materials_of["b_brick"] == std::set<std::string>{"brick"});
    CHECK(materials_of["b_glass"] == std::set<std::string>{"glass_20mm"});
    CHECK(materials_of["b_odd"] == std::set<std::string>{"concrete"});
    CHECK(materials_of["b_none"] == std::set<std::string>{"concrete"});
    int reported = 0;
    for (const auto& n : notes) {
        if (n.find("building b_odd: mat = \"straw\" is not in buildings.materials") != std::string::npos) ++reported;
        CHECK(n.find("b_none") == std::string::npos);
    }
    CHECK(reported == 1);
    // Errors: a table without the attribute key; a material that does not exist; one not valid at the frequency.
    auto err = [&](const std::string& b, const std::string& source = "elevation_deg = 45") {
        return error_of([&] {
            parse_scenario_text(flat(source, "[buildings]\n" + b + "[materials]\nterrain = \"wet_ground_p527\"\n"), kInline);
        });
    };
    CHECK_THAT(err("materials = { a = \"brick\" }\n"), Contains("needs buildings.material_attribute"));
    CHECK_THAT(err("material_attribute = \"m\"\nmaterials = { a = \"bricks\" }\n"),
               Contains("buildings.materials.a = \"bricks\" is not a material"));
    CHECK_THAT(err("material_attribute = \"m\"\nmaterials = { a = \"brick\" }\n", "frequency_hz = 60e9"),
               Contains("buildings.materials.a = \"brick\"") && Contains("60 GHz") && Contains("[1, 40]"));
    fs::remove_all(dir);
}
