// Transmission in scenarios: the keys trace.max_transmissions, trace.transmission_with_reflection and
// receivers.indoor (defaults by source kind, errors), the canonical wall-penetration scene against free space × the
// slab's closed-form T, and indoor receivers of the Taunton corner getting their paths through walls and roofs.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <filesystem>
#include <string>

#include "support/errors.hpp"
#include "raytrace/reference.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "umbra/scenarios/adapters.hpp"
#include "umbra/scenarios/run.hpp"
#include "umbra/scenarios/scenario.hpp"
#include "umbra/scenarios/scene_build.hpp"

namespace fs = std::filesystem;
using namespace umbra;
using namespace umbra::scenarios;
using Catch::Matchers::Contains;
using Complex = std::complex<double>;
using umbra::test::error_of;

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string path_of() {
    const fs::path dir = fs::path(UMBRA_BINARY_DIR) / "test_transmission_scenario";
    fs::create_directories(dir);
    return (dir / "t.toml").string();
}
const std::string kHead = "version = 1\n[terrain]\nkind = \"flat\"\nextent = [-100, -100, 100, 100]\n";
const std::string kTx = "[source]\nkind = \"transmitter\"\nposition = [0, 0]\nfrequency_hz = 3.5e9\n";
const std::string kSat = "[source]\nkind = \"satellite\"\nelevation_deg = 40\n";
Scenario parse(const std::string& body) { return parse_scenario_text(kHead + body, path_of()); }

using umbra_ref::slab_t_reference;  // Born & Wolf §1.6 (raytrace/reference.hpp)

}  // namespace

TEST_CASE("transmission keys: defaults by source kind, overrides, errors", "[raytrace][transmission][scenario]") {
    const Scenario tx = parse(kTx);
    CHECK(tx.trace.max_transmissions == 2);
    CHECK(tx.receivers.indoor == true);
    CHECK(trace_options(tx.trace).max_transmissions == 2);
    CHECK(trace_options(tx.trace).transmission_with_reflection);
    const Scenario sat = parse(kSat);
    CHECK(sat.trace.max_transmissions == 0);
    CHECK(sat.receivers.indoor == false);
    CHECK(trace_options(sat.trace).max_transmissions == 0);
    const Scenario asked = parse(kSat + "[receivers]\nindoor = true\n[trace]\nmax_transmissions = 1\n"
                                        "transmission_with_reflection = false\n");
    CHECK(asked.trace.max_transmissions == 1);
    CHECK(asked.receivers.indoor == true);
    CHECK_FALSE(trace_options(asked.trace).transmission_with_reflection);
    const Scenario off = parse(kTx + "[receivers]\nindoor = false\n[trace]\nmax_transmissions = 0\n");
    CHECK(off.trace.max_transmissions == 0);
    CHECK(off.receivers.indoor == false);
    // above_roofs for a transmitter: the receivers over buildings go above the roofs, not indoors.
    CHECK(parse(kTx + "[receivers]\nabove_roofs = true\n").receivers.indoor == false);
    CHECK_THAT(error_of([&] { parse(kTx + "[receivers]\nabove_roofs = true\nindoor = true\n"); }),
               Contains("receivers.indoor = true and receivers.above_roofs = true"));
    CHECK_THAT(error_of([&] { parse(kTx + "[trace]\nmax_transmissions = 7\n"); }),
               Contains("trace.max_transmissions = 7 is not in [0, 6]"));
    CHECK_THAT(error_of([&] { parse(kTx + "[trace]\nmax_transmision = 1\n"); }),
               Contains("did you mean 'trace.max_transmissions'?"));
}

TEST_CASE("canonical wall_penetration: free space times the slab's T behind the wall, LOS + R in front",
          "[raytrace][transmission][canonical]") {
    const Scenario sc = parse_scenario(std::string(UMBRA_SCENARIOS_DIR) + "/canonical/wall_penetration.toml");
    const auto scene = build_scene(sc);
    const auto rs = place_receivers(sc, scene->grid, scene->origin, scene->joined.buildings);
    const raytrace::Source src = source_for(sc, *scene);
    const auto res = raytrace::trace(*scene->ray_scene, src, rs.positions, trace_options(sc.trace));
    raytrace::Material wall = raytrace::material_by_name("concrete");
    wall.thickness_m = 0.2;
    const Complex eta = wall.relative_permittivity(3.5e9);
    const double lambda = speed_of_light_m_s / 3.5e9;
    const double theta[3] = {0, 30, 50};
    for (int i = 0; i < 3; ++i) {
        INFO(rs.names[std::size_t(i)]);
        REQUIRE(res[std::size_t(i)].paths.size() == 1);
        const raytrace::Path& p = res[std::size_t(i)].paths[0];
        CHECK(raytrace::path_type_name(p) == "T");
        const double d = norm(rs.positions[std::size_t(i)] - src.position);
        CHECK(d == Approx(20 / std::cos(theta[i] * kPi / 180)).epsilon(1e-9));
        const Complex expected = std::polar(lambda / (4 * kPi * d), -2 * kPi / lambda * d) *
                                 slab_t_reference(eta, 0.2, 3.5e9, std::cos(theta[i] * kPi / 180), false);
        CHECK(std::abs(p.amplitude - expected) < 1e-9 * std::abs(expected));
        // Vertical polarization through a vertical wall is TE: no cross-polar field.
        CHECK(std::abs(p.amplitude_cross) < 1e-12 * std::abs(expected));
    }
    const auto& front = res[3];
    CHECK(front.los);
    CHECK(front.paths.size() == 2);   // LOS and the slab-R reflection; no transmission in front
    CHECK(raytrace::path_type_name(front.paths[1]) == "R");

    // `umbra run`: the transmission bands are written (the mechanism runs: a material has a thickness).
    RunOptions ro;
    ro.out_dir = (fs::path(UMBRA_BINARY_DIR) / "test_transmission_scenario" / "wall_penetration").string();
    ro.quiet = true;
    const auto rr = run_study(sc, ro);
    CHECK(rr.receivers == 4);
    CHECK(fs::exists(ro.out_dir + "/paths.csv"));
}

TEST_CASE("indoor receivers: kept inside the footprints, reached through walls and roofs (Taunton corner)",
          "[raytrace][transmission][indoor][scenario]") {
    const std::string data = std::string(UMBRA_TEST_DATA_DIR) + "/taunton_small/";
    const std::string text = "version = 1\n[terrain]\ndem = \"" + data + "dtm.tif\"\n[buildings]\nfootprints = \"" +
                             data + "buildings.geojson\"\nid_attribute = \"ogc_fid\"\ndefault_height_m = 8.0\n"
                             "[[materials.custom]]\nname = \"brick_25cm\"\nbase = \"brick\"\nthickness_m = 0.25\n"
                             "[[materials.custom]]\nname = \"concrete_15cm\"\nbase = \"concrete\"\nthickness_m = 0.15\n"
                             "[materials]\nwalls = \"brick_25cm\"\nroofs = \"concrete_15cm\"\n"
                             "[source]\nkind = \"transmitter\"\nposition = [321960.0, 129840.0]\n"
                             "height_above_ground_m = 12\nfrequency_hz = 3.5e9\n"
                             "[receivers]\ngrid_spacing_m = 8.0\nheight_m = 1.5\n";
    const Scenario sc = parse_scenario_text(text, path_of());
    REQUIRE(sc.receivers.indoor == true);
    const auto scene = build_scene(sc);
    const auto rs = place_receivers(sc, scene->grid, scene->origin, scene->joined.buildings);
    // Off: the same grid without the receivers inside buildings.
    Scenario no_indoor = sc;
    no_indoor.receivers.indoor = false;
    const auto rs0 = place_receivers(no_indoor, scene->grid, scene->origin, scene->joined.buildings);
    REQUIRE(rs.indoor.size() == rs.positions.size());
    CHECK(rs.in_buildings == 0);
    CHECK(rs0.in_buildings > 0);
    CHECK(rs.indoor_receivers == rs0.in_buildings);   // default height 1.5 m: every one below its roof
    CHECK(rs.positions.size() == rs0.positions.size() + rs0.in_buildings);
    const raytrace::Source src = source_for(sc, *scene);
    const auto res = raytrace::trace(*scene->ray_scene, src, rs.positions, trace_options(sc.trace));
    std::size_t indoor = 0, reached = 0, outdoor_blocked = 0;
    for (std::size_t i = 0; i < rs.positions.size(); ++i) {
        if (!rs.indoor[i]) {
            outdoor_blocked += res[i].paths.empty();
            continue;
        }
        ++indoor;
        CHECK_FALSE(res[i].los);   // inside a closed building
        reached += !res[i].paths.empty();
        for (const auto& p : res[i].paths) CHECK(p.type == raytrace::PathType::transmission);
    }
    std::printf("indoor receivers (Taunton corner, 8 m grid, T <= 2): %zu, %zu with a path; outdoor without a path: %zu\n",
                indoor, reached, outdoor_blocked);
    CHECK(indoor > 0);
    // Through its own wall or roof (1) and at most one more crossing: most indoor receivers are reached.
    CHECK(double(reached) > 0.5 * double(indoor));
    // Without transmission none is.
    raytrace::TraceOptions off = trace_options(sc.trace);
    off.max_transmissions = 0;
    const auto none = raytrace::trace(*scene->ray_scene, src, rs.positions, off);
    for (std::size_t i = 0; i < rs.positions.size(); ++i)
        if (rs.indoor[i]) CHECK(none[i].paths.empty());
}
