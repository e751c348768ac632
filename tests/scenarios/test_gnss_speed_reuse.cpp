// The GNSS study traces every satellite of every epoch into the same result buffers (raytrace::trace's overload with
// `results`), and the tracer now overwrites the path records of the previous call in place (their interaction lists
// keep their storage). Reuse must be invisible: a sequence of traces into one buffer — directions whose path counts
// and kinds go up and down from call to call, LOS-only calls in between — gives every receiver's result, every path
// and every interaction, bit for bit as a fresh trace of the same direction into a new buffer; on the small Taunton
// scene, first-order reflections (the study's mechanisms) and with diffraction and second-order chains (every path
// kind the field stage writes).
#include <catch2/catch.hpp>

#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "umbra/raytrace/tracer.hpp"
#include "scenarios/small_gnss_scenario.hpp"
#include "umbra/scenarios/scenario.hpp"
#include "umbra/scenarios/study.hpp"

namespace fs = std::filesystem;
using namespace umbra;
using namespace umbra::scenarios;

namespace {

Scenario small_scenario(double spacing_m) { return umbra_test::small_gnss_scenario("gnss_speed_reuse", spacing_m); }

template <class T>
bool same_bits(const T& a, const T& b) {
    return std::memcmp(&a, &b, sizeof(T)) == 0;
}
bool same_bits_vec(const Vec3& a, const Vec3& b) { return same_bits(a.x, b.x) && same_bits(a.y, b.y) && same_bits(a.z, b.z); }

/// Every member of two receiver results, doubles bit for bit; counts the paths and interactions compared.
void require_identical(const raytrace::ReceiverResult& a, const raytrace::ReceiverResult& b, std::size_t& paths,
                       std::size_t& interactions) {
    REQUIRE(a.los == b.los);
    REQUIRE(a.n_paths == b.n_paths);
    REQUIRE(a.strongest_path == b.strongest_path);
    REQUIRE(same_bits(a.path_gain_db, b.path_gain_db));
    REQUIRE(same_bits(a.cross_path_gain_db, b.cross_path_gain_db));
    REQUIRE(same_bits(a.power_dbm, b.power_dbm));
    REQUIRE(same_bits(a.rms_delay_spread_s, b.rms_delay_spread_s));
    REQUIRE(same_bits(a.diffuse_path_gain_db, b.diffuse_path_gain_db));
    REQUIRE(a.paths.size() == b.paths.size());
    for (std::size_t k = 0; k < a.paths.size(); ++k) {
        const raytrace::Path& p = a.paths[k];
        const raytrace::Path& q = b.paths[k];
        REQUIRE(p.type == q.type);
        REQUIRE(same_bits_vec(p.interaction, q.interaction));
        REQUIRE(p.triangle == q.triangle);
        REQUIRE(same_bits(p.length_m, q.length_m));
        REQUIRE(same_bits(p.excess_delay_s, q.excess_delay_s));
        REQUIRE(same_bits(p.amplitude, q.amplitude));
        REQUIRE(same_bits(p.amplitude_cross, q.amplitude_cross));
        for (int c = 0; c < 3; ++c) REQUIRE(same_bits(p.field[std::size_t(c)], q.field[std::size_t(c)]));
        REQUIRE(same_bits_vec(p.departure, q.departure));
        REQUIRE(same_bits_vec(p.arrival, q.arrival));
        REQUIRE(p.interactions.size() == q.interactions.size());
        for (std::size_t j = 0; j < p.interactions.size(); ++j) {
            const raytrace::Interaction& x = p.interactions[j];
            const raytrace::Interaction& y = q.interactions[j];
            REQUIRE(x.kind == y.kind);
            REQUIRE(same_bits_vec(x.point, y.point));
            REQUIRE(x.triangle == y.triangle);
            REQUIRE(x.edge == y.edge);
            REQUIRE(x.material == y.material);
            ++interactions;
        }
        ++paths;
    }
}

}  // namespace

TEST_CASE("Path records overwritten in place across traces are those of fresh traces, bit for bit",
          "[scenarios][gnss][speed]") {
    const Scenario sc = small_scenario(12.0);
    const auto scene = build_scene(sc);
    const ReceiverSet rs = place_receivers(sc, scene->grid, scene->origin, scene->joined.buildings);
    const std::vector<Vec3>& rx = rs.positions;
    REQUIRE(rx.size() > 200);
    raytrace::TraceOptions first_order;       // the study's mechanisms: LOS, gentle and wall reflections
    raytrace::TraceOptions more = first_order;  // every path kind of the field stage's first-order and chains
    more.diffraction = true;
    more.max_reflection_order = 2;
    raytrace::TraceOptions los_only = first_order;
    los_only.reflections = false;
    los_only.keep_paths = false;
    // Path counts go up and down between neighbouring calls (low and high elevations, other azimuths), with a
    // LOS-only call (its path lists cleared) between them.
    const struct {
        double az, el;
        const raytrace::TraceOptions* options;
    } calls[] = {{140, 8, &first_order}, {20, 65, &first_order}, {250, 5, &first_order}, {250, 5, &los_only},
                 {80, 30, &first_order}, {200, 12, &more},       {20, 65, &more},        {300, 40, &first_order},
                 {140, 8, &more},        {140, 8, &first_order}};
    std::vector<raytrace::ReceiverResult> reused;
    std::size_t paths = 0, interactions = 0, shrunk = 0, grown = 0;
    std::vector<std::size_t> previous;
    for (const auto& call : calls) {
        raytrace::Source src;
        src.direction_to_source = scene_direction(*scene, call.az, call.el);
        src.range_m = 21.0e6;
        src.polarization = raytrace::Source::Polarization::rhcp;
        raytrace::trace(*scene->ray_scene, src, rx, *call.options, reused);
        const std::vector<raytrace::ReceiverResult> fresh = raytrace::trace(*scene->ray_scene, src, rx, *call.options);
        REQUIRE(reused.size() == fresh.size());
        for (std::size_t i = 0; i < rx.size(); ++i) {
            require_identical(reused[i], fresh[i], paths, interactions);
            if (!previous.empty()) {
                shrunk += reused[i].paths.size() < previous[i];
                grown += reused[i].paths.size() > previous[i];
            }
        }
        previous.clear();
        for (const auto& r : reused) previous.push_back(r.paths.size());
    }
    // The sequence exercised what it is meant to: many paths and interactions, path lists growing and shrinking.
    CHECK(paths > 10 * rx.size());
    CHECK(interactions > 2 * rx.size());
    CHECK(shrunk > rx.size());
    CHECK(grown > rx.size());
}
