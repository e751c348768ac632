// Work unit files and their manifest as `umbra run --resume` reads them back (work_units.hpp): a corrupted file is
// an InputError naming it and what is wrong, before any allocation its counts would ask for (issue 17; the
// fuzz_work_units harness found these classes, tests/fuzz/corpus/fuzz_work_units/repro_*).
#include <catch2/catch.hpp>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "internal/distributed_study.hpp"
#include "umbra/base/error.hpp"
#include "umbra/scenarios/work_units.hpp"

using Catch::Matchers::Contains;
namespace rt = umbra::raytrace;
namespace sc = umbra::scenarios;

namespace {

sc::WorkUnit unit() {
    sc::WorkUnit u;
    u.id = 2;
    u.receivers = {1, 3, 4};
    return u;
}

/// Three receivers; the first has two paths (a reflection with one interaction, then a diffraction).
std::string unit_file(std::uint64_t hash) {
    std::vector<rt::ReceiverResult> r(3);
    rt::Path p;
    p.type = rt::PathType::reflection;
    p.interactions.resize(1);
    r[0].paths = {p, p};
    r[0].paths[1].type = rt::PathType::diffraction;
    r[0].paths[1].interactions[0].kind = rt::Interaction::Kind::diffraction;
    r[0].n_paths = 2;
    r[0].strongest_path = 1;
    return sc::encode_unit_results(hash, unit(), r);
}

template <class T>
void poke(std::string& bytes, std::size_t at, T v) {
    REQUIRE(at + sizeof v <= bytes.size());
    std::memcpy(&bytes[at], &v, sizeof v);
}

std::string error_of(const std::string& bytes) {
    std::vector<rt::ReceiverResult> out(6);
    try {
        sc::decode_unit_results(bytes, "units/unit-000002.bin", 7, unit(), out);
    } catch (const umbra::InputError& e) {
        return e.what();
    }
    return "";
}

// Offsets in the file (encode_unit_results): header 32 bytes, the receiver count (8), the first receiver's index
// (8), then its record: los (1), 4 doubles, strongest path (8), path count (8), 2 doubles, the paths' count (8),
// the first path's type (1).
constexpr std::size_t k_strongest = 48 + 1 + 32, k_paths = 48 + 65, k_first_type = k_paths + 8;

}  // namespace

TEST_CASE("a corrupted work unit file is an InputError naming it, never an allocation of its counts",
          "[scenarios][units][bad-input]") {
    const std::string good = unit_file(7);
    CHECK(error_of(good).empty());   // the file as written decodes
    {
        std::vector<rt::ReceiverResult> out(6);
        sc::decode_unit_results(good, "u", 7, unit(), out);
        CHECK(out[1].paths.size() == 2);
        CHECK(out[1].strongest_path == 1);
        CHECK(out[1].paths[1].type == rt::PathType::diffraction);
    }
    std::string bad = good;
    poke<std::uint64_t>(bad, k_paths, std::uint64_t(1) << 61);
    CHECK_THAT(error_of(bad), Contains("units/unit-000002.bin") && Contains("announces 2305843009213693952 paths in"));
    bad = good;
    poke<std::int64_t>(bad, k_strongest, 99);
    CHECK_THAT(error_of(bad), Contains("strongest path 99 of 2 paths"));
    bad = good;
    poke<std::uint8_t>(bad, k_first_type, 9);
    CHECK_THAT(error_of(bad), Contains("path type 9 is not one umbra writes"));
    bad = good;
    // The first path's interaction count: after its type and fixed fields (180 bytes).
    poke<std::uint64_t>(bad, k_first_type + 173, std::uint64_t(1) << 62);
    CHECK_THAT(error_of(bad), Contains("interactions in"));
    bad = good;
    poke<std::uint8_t>(bad, k_first_type + 181, 77);   // the first interaction's kind
    CHECK_THAT(error_of(bad), Contains("interaction kind 77"));
    CHECK_THAT(error_of(good.substr(0, good.size() - 5)), Contains("cut short"));
}

TEST_CASE("a work unit manifest with numbers out of range is an InputError naming the key", "[scenarios][units][bad-input]") {
    sc::UnitManifest m;
    m.run_hash = 0xabcdef, m.tile_cells = 64, m.units = 5, m.done = {{0, 1234}}, m.running = {{3, 1}};
    const std::string good = sc::unit_manifest_json(m);
    const sc::UnitManifest back = sc::parse_unit_manifest(good, "manifest.json");
    CHECK(back.run_hash == m.run_hash);
    CHECK(back.done == m.done);
    CHECK(back.running == m.running);
    auto error_of = [](const std::string& text) {
        try {
            sc::parse_unit_manifest(text, "units/manifest.json");
        } catch (const umbra::InputError& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    auto with = [&](const std::string& from, const std::string& to) {
        std::string t = good;
        const auto at = t.find(from);
        REQUIRE(at != std::string::npos);
        return t.replace(at, from.size(), to);
    };
    CHECK_THAT(error_of(with("\"tile_cells\": 64", "\"tile_cells\": 1e30")),
               Contains("units/manifest.json") && Contains("'tile_cells' = 1e+30 is not a whole number in [0, 2147483647]"));
    CHECK_THAT(error_of(with("\"units\": 5", "\"units\": -1")), Contains("'units' = -1 is not a whole number"));
    CHECK_THAT(error_of(with("\"bytes\": 1234", "\"bytes\": 12.5")), Contains("'bytes' = 12.5"));
    CHECK_THAT(error_of(with("0000000000abcdef", "xyz")), Contains("run_hash \"xyz\" is not 1 to 16 hexadecimal digits"));
    CHECK_THAT(error_of("[1, 2"), Contains("unreadable work unit manifest"));
    // The format number out of int's range (UBSan in CI's fuzzing: corpus repro_manifest_format_1e30).
    CHECK_THAT(error_of(with("\"umbra_work_units\": 1", "\"umbra_work_units\": 1e30")),
               Contains("units/manifest.json") && Contains("not an umbra work unit manifest"));
}

TEST_CASE("a study unit file whose rows name an epoch or satellite past the study's is an InputError",
          "[scenarios][units][bad-input]") {
    // Three receivers with their columns; series rows for the first (epoch 2, satellite 3), an epoch row, a position row.
    namespace in = sc::internal;
    in::StudyTally t;
    const std::size_t n = 3, bins = std::size_t(in::k_error_bins);
    for (auto* v : {&t.available, &t.los, &t.nlos, &t.blocked, &t.pdop_n, &t.cn0_n}) v->assign(n, 5);
    t.pdop_sum.assign(n, 2.5), t.cn0_sum.assign(n, 44.0), t.error_hist.assign(n * bins, 1);
    t.series[0] = {in::SeriesRow{2, 3, 120.0, 35.0, 2.2e7, 1, 2, -130.0, 45.0, 0.3, 0.0}};
    t.epoch_rows[0] = {in::EpochRow{2, 5, 2, 1, {}}};
    const std::string bytes = in::encode_study_unit(7, unit(), t);
    auto error_of = [&](in::StudyUnitBounds b) {
        in::StudyTally whole;
        try {
            in::decode_study_unit(bytes, "units/unit-000002.bin", 7, unit(), 6, whole, b);
        } catch (const umbra::InputError& e) {
            return std::string(e.what());
        }
        CHECK(whole.series.at(1).at(0).sat == 3);
        return std::string();
    };
    CHECK(error_of({3, 4}).empty());  // epochs 0-2, satellites 0-3: the file as written
    CHECK_THAT(error_of({2, 4}), Contains("units/unit-000002.bin") && Contains("epoch 2, the study has 2 epochs"));
    CHECK_THAT(error_of({3, 3}), Contains("units/unit-000002.bin") && Contains("satellite 3, below 3 expected"));
}

TEST_CASE("a study unit file must hold one epoch row per epoch for each of its series receivers, and rows for no other",
          "[scenarios][units][bad-input]") {
    // The time-series outputs index their plots by a row's position: a series receiver with fewer rows than epochs
    // (or none: the fuzz helper's corrupted file stopped the output stage with "error: internal") must stop at
    // decoding, naming the file.
    namespace in = sc::internal;
    const std::size_t n = 3, bins = std::size_t(in::k_error_bins);
    auto tally = [&](std::vector<std::size_t> epochs_of_row, std::size_t local_rx) {
        in::StudyTally t;
        for (auto* v : {&t.available, &t.los, &t.nlos, &t.blocked, &t.pdop_n, &t.cn0_n}) v->assign(n, 5);
        t.pdop_sum.assign(n, 2.5), t.cn0_sum.assign(n, 44.0), t.error_hist.assign(n * bins, 1);
        for (std::size_t e : epochs_of_row) t.epoch_rows[local_rx].push_back(in::EpochRow{e, 5, 2, 1, {}});
        return in::encode_study_unit(7, unit(), t);
    };
    const std::vector<std::size_t> series = {1, 5};  // whole-set indices: receiver 1 is the unit's first
    auto error_of = [&](const std::string& bytes) {
        in::StudyTally whole;
        in::StudyUnitBounds b{3, 4, &series};
        try {
            in::decode_study_unit(bytes, "units/unit-000002.bin", 7, unit(), 6, whole, b);
        } catch (const umbra::InputError& e) {
            return std::string(e.what());
        }
        CHECK(whole.epoch_rows.at(1).size() == 3);
        return std::string();
    };
    CHECK(error_of(tally({0, 1, 2}, 0)).empty());
    CHECK_THAT(error_of(tally({}, 0)), Contains("units/unit-000002.bin") &&
                                           Contains("series receiver 1 has 0 epoch rows, one per epoch (3, in order)"));
    CHECK_THAT(error_of(tally({0, 2}, 0)), Contains("series receiver 1 has 2 epoch rows"));
    CHECK_THAT(error_of(tally({0, 2, 1}, 0)), Contains("out of epoch order (epoch 1 after 2"));
    CHECK_THAT(error_of(tally({0, 1, 2}, 1)), Contains("series rows of receiver 3, which is not a series receiver"));
}
