// libFuzzer harness: what `umbra run --resume` reads back from a distributed run's folder (scenarios/work_units.hpp,
// internal/distributed_study.hpp): units/manifest.json (parse_unit_manifest), a coverage unit's results file
// (decode_unit_results) and a constellation study's unit file (decode_study_unit). The files of a killed or
// corrupted run are inputs like any other: anything but InputError is a finding, and what a decoder accepts must be
// usable by the output stages (a strongest-path index inside the paths, path and interaction kinds umbra knows,
// tally columns of the whole study's size, series states and solution flags the CSV writers can name).
//
// Input layout: the first byte picks the reader (0: manifest text; 1: coverage unit file; 2: the same after a valid
// header, so that the fuzzer reaches the records without guessing the run's hash; 3: study unit file; 4: the same
// after a valid header); study files with a first byte of 8 or 9 (the 3 and 4 layouts) are decoded with the bounds of a
// run (3 epochs, 8 satellites, receiver 1 the series receiver). The unit is fixed: id 2, receivers {1, 3, 4} of 6.
// UMBRA_FUZZ_WRITE_SEEDS=DIR: writes seed files (encoded units, a manifest) into DIR and exits (corpus/README).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "fuzz_common.hpp"
#include "internal/distributed_study.hpp"
#include "umbra/scenarios/work_units.hpp"

namespace {

using umbra::fuzz::finding;
namespace sc = umbra::scenarios;
namespace rt = umbra::raytrace;

constexpr std::uint64_t k_hash = 0x0123456789abcdefull;
constexpr std::size_t k_rx = 6;

sc::WorkUnit the_unit() {
    sc::WorkUnit u;
    u.id = 2;
    u.tile_row = 0, u.tile_col = 1, u.rows = 2, u.cols = 2;
    u.receivers = {1, 3, 4};
    return u;
}

std::string header(const char (&magic)[9], std::uint32_t format) {
    std::string h(magic, 8);
    const std::uint32_t order = 0x01020304u;
    const std::uint64_t id = 2;
    h.append(reinterpret_cast<const char*>(&format), 4);
    h.append(reinterpret_cast<const char*>(&order), 4);
    h.append(reinterpret_cast<const char*>(&k_hash), 8);
    h.append(reinterpret_cast<const char*>(&id), 8);
    return h;
}

void check_results(const std::vector<rt::ReceiverResult>& results) {
    for (const rt::ReceiverResult& r : results) {
        if (r.strongest_path < -1 || r.strongest_path >= int(r.paths.size()))
            finding("strongest_path " + std::to_string(r.strongest_path) + " of " + std::to_string(r.paths.size()) +
                    " paths");
        for (const rt::Path& p : r.paths) {
            if (std::uint8_t(p.type) > std::uint8_t(rt::PathType::scattering)) finding("an unknown path type");
            for (const rt::Interaction& it : p.interactions)
                if (std::uint8_t(it.kind) > std::uint8_t(rt::Interaction::Kind::terrain_profile))
                    finding("an unknown interaction kind");
            rt::path_type_name(p);
        }
    }
}

void check_tally(const sc::internal::StudyTally& t) {
    auto sized = [](const auto& v, std::size_t width) {
        if (v.size() != k_rx * width) finding("a study tally column of " + std::to_string(v.size()) + " values");
    };
    sized(t.available, 1), sized(t.los, 1), sized(t.pdop_sum, 1), sized(t.error_hist, sc::internal::k_error_bins);
    for (const auto& [i, rows] : t.series)
        for (const auto& r : rows)
            if (r.state < 0 || r.state > 2) finding("a series row of state " + std::to_string(r.state));
    for (const auto& [i, rows] : t.position_rows)
        for (const auto& r : rows) {
            unsigned char b = 0;
            std::memcpy(&b, &r.valid, 1);
            if (b > 1) finding("a position row whose solution flag is the byte " + std::to_string(b));
        }
}

/// A tally decoded with the study's bounds: rows only for series receivers, one epoch row per epoch in order.
void check_series(const sc::internal::StudyTally& t, const sc::internal::StudyUnitBounds& b) {
    auto only_series = [&](const auto& rows) {
        for (const auto& [i, r] : rows)
            if (!std::binary_search(b.series->begin(), b.series->end(), i))
                finding("rows of receiver " + std::to_string(i) + ", not a series receiver");
    };
    only_series(t.series), only_series(t.epoch_rows), only_series(t.position_rows);
    const auto it = t.epoch_rows.find(1);
    if (it == t.epoch_rows.end() || it->second.size() != b.epochs) finding("a series receiver without one row per epoch");
    else
        for (std::size_t e = 0; e < b.epochs; ++e)
            if (it->second[e].epoch != e) finding("epoch rows out of order");
}

/// Seeds: a unit file with every kind of path and interaction, one with no paths, a study unit with one system
/// and series rows, one with two systems and position solutions, and a manifest.
void write_seeds(const std::string& dir) {
    const sc::WorkUnit u = the_unit();
    auto save = [&](const std::string& name, char mode, const std::string& bytes) {
        std::ofstream(dir + "/" + name, std::ios::binary) << mode << bytes;
    };
    std::vector<rt::ReceiverResult> results(3);
    for (std::size_t k = 0; k < results.size(); ++k) {
        rt::ReceiverResult& r = results[k];
        for (int t = 0; t <= int(k) * 2; ++t) {
            rt::Path p;
            p.type = rt::PathType(t % 5);
            p.length_m = 100.0 + t;
            p.amplitude = {1e-3, -2e-4};
            for (int i = 0; i < t; ++i) {
                rt::Interaction it;
                it.kind = rt::Interaction::Kind(i % 5);
                it.point = {1.0 * i, 2.0, 3.0};
                it.triangle = 7, it.edge = 9, it.material = 1;
                p.interactions.push_back(it);
            }
            r.paths.push_back(p);
        }
        r.n_paths = r.paths.size();
        r.strongest_path = int(r.paths.size()) - 1;
        r.los = k == 0;
        r.path_gain_db = -80.5;
    }
    const std::string run = sc::encode_unit_results(k_hash, u, results);
    save("seed_unit_paths", 1, run);
    save("seed_unit_paths_body", 2, run.substr(32));
    save("seed_unit_no_paths", 1, sc::encode_unit_results(k_hash, u, std::vector<rt::ReceiverResult>(3)));
    for (int variant = 0; variant < 2; ++variant) {
        sc::internal::StudyTally t;
        const std::size_t n = 3, bins = std::size_t(sc::internal::k_error_bins);
        for (auto* v : {&t.available, &t.los, &t.nlos, &t.blocked, &t.pdop_n, &t.cn0_n}) v->assign(n, 5);
        t.pdop_sum.assign(n, 2.5), t.cn0_sum.assign(n, 44.0), t.error_hist.assign(n * bins, 1);
        if (variant == 1) {
            t.per_system.resize(2);
            for (auto& s : t.per_system) {
                for (auto* v : {&s.available, &s.los, &s.pdop_n, &s.cn0_n}) v->assign(n, 3);
                s.pdop_sum.assign(n, 1.5), s.cn0_sum.assign(n, 40.0), s.error_hist.assign(n * bins, 2);
            }
            t.solutions.assign(n, 4), t.horizontal_hist.assign(n * bins, 1), t.vertical_hist.assign(n * bins, 1);
            t.position_rows[0] = {sc::internal::PositionRow{0, 6, true, {0.5, -0.25, 1.0}},
                                  sc::internal::PositionRow{1, 2, false, {0, 0, 0}},
                                  sc::internal::PositionRow{2, 5, true, {0.25, 0.5, -1.0}}};
        }
        t.series[0] = {sc::internal::SeriesRow{0, 3, 120.0, 35.0, 2.2e7, 1, 2, -130.0, 45.0, 0.3, 0.0}};
        t.epoch_rows[0] = {sc::internal::EpochRow{0, 5, 2, 1, {}}, sc::internal::EpochRow{1, 4, 3, 1, {}},
                           sc::internal::EpochRow{2, 6, 1, 1, {}}};
        t.traces = 42, t.trace_s = 0.5;
        const std::string study = sc::internal::encode_study_unit(k_hash, u, t);
        save("seed_study_" + std::to_string(variant), 3, study);
        save("seed_study_body_" + std::to_string(variant), 4, study.substr(32));
        save("seed_study_strict_" + std::to_string(variant), 8, study);
        save("seed_study_strict_body_" + std::to_string(variant), 9, study.substr(32));
    }
    sc::UnitManifest m;
    m.run_hash = k_hash, m.tile_cells = 64, m.units = 5, m.done = {{0, 1234}, {2, 99}}, m.running = {{3, 1}};
    save("seed_manifest.json", 0, sc::unit_manifest_json(m));
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    if (const char* dir = std::getenv("UMBRA_FUZZ_WRITE_SEEDS")) {
        write_seeds(dir);
        std::exit(0);
    }
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    const int mode = data[0] % 5;
    const std::string body(reinterpret_cast<const char*>(data + 1), size - 1);
    const sc::WorkUnit unit = the_unit();
    umbra::fuzz::input_errors_only([&] {
        if (mode == 0) {
            const sc::UnitManifest m = sc::parse_unit_manifest(body, "units/manifest.json");
            const sc::UnitManifest back = sc::parse_unit_manifest(sc::unit_manifest_json(m), "again");
            if (back.run_hash != m.run_hash || back.tile_cells != m.tile_cells || back.units != m.units ||
                back.done != m.done || back.running != m.running || back.complete != m.complete)
                finding("a manifest written back reads differently");
        } else if (mode == 1 || mode == 2) {
            const std::string bytes = mode == 2 ? header("UMBRAUNT", 2) + body : body;
            std::vector<rt::ReceiverResult> results(k_rx);
            sc::decode_unit_results(bytes, "units/unit-000002.bin", k_hash, unit, results);
            check_results(results);
        } else {
            const std::string bytes = mode == 4 ? header("UMBRAGNS", 1) + body : body;
            sc::internal::StudyTally whole;
            // Strict inputs are decoded as a run's are (distributed.cpp): with the study's bounds (3 epochs,
            // 8 satellites) and series receivers (receiver 1), whose rows the series outputs index by position.
            static const std::vector<std::size_t> series = {1};
            const bool strict = (data[0] / 5) % 2 == 1;
            sc::internal::StudyUnitBounds bounds;
            if (strict) bounds = {3, 8, &series};
            sc::internal::decode_study_unit(bytes, "units/unit-000002.bin", k_hash, unit, k_rx, whole, bounds);
            check_tally(whole);
            if (strict) check_series(whole, bounds);
            // A second unit file of the same layout adds to the same tally.
            sc::internal::decode_study_unit(bytes, "units/unit-000002.bin", k_hash, unit, k_rx, whole);
            check_tally(whole);
        }
    });
    return 0;
}
