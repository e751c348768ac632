// A constellation study's work units: receiver subsets and their tally files (internal/distributed_study.hpp).
#include "internal/distributed_study.hpp"
#include "internal/unit_bytes.hpp"

#include <algorithm>
#include <cstring>
#include <type_traits>

#include "umbra/base/error.hpp"

namespace umbra::scenarios::internal {
namespace {

constexpr char kMagic[8] = {'U', 'M', 'B', 'R', 'A', 'G', 'N', 'S'};
constexpr std::uint32_t kFormat = 1;
constexpr std::uint32_t kByteOrder = 0x01020304u;

// Rows are copied as raw bytes (values bit for bit); a field added to one of them changes its size and stops the
// build here, so that the unit files cannot silently drop it (internal/study_stages.hpp).
static_assert(std::is_trivially_copyable<SeriesRow>::value && std::is_trivially_copyable<EpochRow>::value &&
                  std::is_trivially_copyable<PositionRow>::value,
              "study rows must be plain data");
static_assert(sizeof(StudyTally) == 504 || sizeof(void*) != 8,
              "internal::StudyTally changed: update tally_columns and the counters below");

/// One per-receiver column of a tally: `width` values per receiver.
struct Column {
    std::vector<std::uint32_t>* u32 = nullptr;
    std::vector<double>* f64 = nullptr;
    std::size_t width = 1;
};

/// Every per-receiver column of `t`, in file order. Per-system and position columns only where `t` has them.
std::vector<Column> tally_columns(StudyTally& t) {
    const std::size_t bins = std::size_t(k_error_bins);
    std::vector<Column> c;
    for (auto* v : {&t.available, &t.los, &t.nlos, &t.blocked, &t.pdop_n, &t.cn0_n}) c.push_back({v, nullptr, 1});
    c.push_back({nullptr, &t.pdop_sum, 1});
    c.push_back({nullptr, &t.cn0_sum, 1});
    c.push_back({&t.error_hist, nullptr, bins});
    for (SystemTally& s : t.per_system) {
        for (auto* v : {&s.available, &s.los, &s.pdop_n, &s.cn0_n}) c.push_back({v, nullptr, 1});
        c.push_back({nullptr, &s.pdop_sum, 1});
        c.push_back({nullptr, &s.cn0_sum, 1});
        c.push_back({&s.error_hist, nullptr, bins});
    }
    if (!t.solutions.empty()) {
        c.push_back({&t.solutions, nullptr, 1});
        c.push_back({&t.horizontal_hist, nullptr, bins});
        c.push_back({&t.vertical_hist, nullptr, bins});
    }
    return c;
}

using Writer = UnitWriter;
using Reader = UnitReader;

template <class Row>
void put_rows(Writer& w, const std::map<std::size_t, std::vector<Row>>& rows, const WorkUnit& unit) {
    std::uint64_t n = 0;
    for (const auto& [i, r] : rows) n += i < unit.receivers.size();
    w.put(n);
    for (const auto& [i, r] : rows) {
        if (i >= unit.receivers.size()) continue;  // an anchor's rows (not this unit's)
        w.put(std::uint64_t(unit.receivers[i])), w.put(std::uint64_t(r.size()));
        w.put_n(r.data(), r.size());
    }
}

/// The fields of a row that the output stages use as indices or flags: a corrupted file is an InputError, never
/// an index out of range (series_satellites.csv names the state) or a bool that is neither (position rows).
void check_epoch(std::size_t epoch, const StudyUnitBounds& bounds, const std::string& file) {
    if (epoch >= bounds.epochs)
        throw InputError(file, "a series row of epoch " + std::to_string(epoch) + ", the study has " +
                                   std::to_string(bounds.epochs) + " epochs (a corrupted file?)");
}
void check_row(const SeriesRow& r, const StudyUnitBounds& bounds, const std::string& file) {
    if (r.state < 0 || r.state > 2)
        throw InputError(file, "a series row of satellite state " + std::to_string(r.state) +
                                   " (0, 1 or 2 expected; a corrupted file?)");
    check_epoch(r.epoch, bounds, file);
    if (r.sat >= bounds.satellites)
        throw InputError(file, "a series row of satellite " + std::to_string(r.sat) + ", below " +
                                   std::to_string(bounds.satellites) + " expected (a corrupted file?)");
}
void check_row(const EpochRow& r, const StudyUnitBounds& bounds, const std::string& file) {
    check_epoch(r.epoch, bounds, file);
}
void check_row(const PositionRow& r, const StudyUnitBounds& bounds, const std::string& file) {
    check_epoch(r.epoch, bounds, file);
    unsigned char b = 0;
    std::memcpy(&b, &r.valid, 1);
    if (b > 1) throw InputError(file, "a position row whose solution flag is " + std::to_string(b) + " (a corrupted file?)");
}

template <class Row>
void get_rows(Reader& in, std::map<std::size_t, std::vector<Row>>& rows, const WorkUnit& unit,
              const StudyUnitBounds& bounds, const std::string& file) {
    const auto n = in.get<std::uint64_t>();
    for (std::uint64_t k = 0; k < n; ++k) {
        const auto i = in.get<std::uint64_t>();
        if (!std::binary_search(unit.receivers.begin(), unit.receivers.end(), std::size_t(i)))
            throw InputError(file, "series rows of receiver " + std::to_string(i) + ", not one of work unit " +
                                       std::to_string(unit.id));
        if (bounds.series && !std::binary_search(bounds.series->begin(), bounds.series->end(), std::size_t(i)))
            throw InputError(file, "series rows of receiver " + std::to_string(i) +
                                       ", which is not a series receiver of the study (a corrupted file?)");
        std::vector<Row>& r = rows[std::size_t(i)];
        r.resize(in.count(in.get<std::uint64_t>(), sizeof(Row), "series rows"));
        in.get_n(r.data(), r.size());
        for (const Row& row : r) check_row(row, bounds, file);
        for (std::size_t k = 1; k < r.size(); ++k)
            if (r[k].epoch < r[k - 1].epoch)
                throw InputError(file, "series rows of receiver " + std::to_string(i) + " out of epoch order (epoch " +
                                           std::to_string(r[k].epoch) + " after " + std::to_string(r[k - 1].epoch) +
                                           "; a corrupted file?)");
    }
}

/// One row per epoch, epochs 0, 1, ... in order, for every series receiver of the unit: the time-series outputs
/// index their plots with the row's position (epoch and position rows; the tracer writes one per epoch).
template <class Row>
void check_one_row_per_epoch(const std::map<std::size_t, std::vector<Row>>& rows, const WorkUnit& unit,
                             const StudyUnitBounds& bounds, const std::string& file, const char* what) {
    if (!bounds.series || bounds.epochs == std::size_t(-1)) return;
    for (std::size_t i : unit.receivers) {
        if (!std::binary_search(bounds.series->begin(), bounds.series->end(), i)) continue;
        const auto it = rows.find(i);
        const std::size_t have = it == rows.end() ? 0 : it->second.size();
        bool ordered = have == bounds.epochs;
        for (std::size_t e = 0; ordered && e < have; ++e) ordered = it->second[e].epoch == e;
        if (!ordered)
            throw InputError(file, "series receiver " + std::to_string(i) + " has " + std::to_string(have) + " " + what +
                                       " rows, one per epoch (" + std::to_string(bounds.epochs) +
                                       ", in order) expected (a corrupted file?)");
    }
}

}  // namespace

StudyReceivers unit_study_receivers(const StudyReceivers& all, const WorkUnit& unit,
                                    const std::vector<std::size_t>& extra) {
    std::vector<std::size_t> members = unit.receivers;
    for (std::size_t a : extra)
        if (!std::binary_search(unit.receivers.begin(), unit.receivers.end(), a)) members.push_back(a);
    const std::size_t none = std::size_t(-1);
    std::vector<std::size_t> local(all.set.positions.size(), none);
    for (std::size_t k = 0; k < members.size(); ++k) local[members[k]] = k;
    StudyReceivers out;
    ReceiverSet& s = out.set;
    for (std::size_t i : members) {
        s.positions.push_back(all.set.positions[i]);
        s.names.push_back(all.set.names[i]);
        s.cell.push_back(i < all.set.cell.size() ? all.set.cell[i] : -1);
    }
    s.coverage = all.set.coverage.cells_only();
    for (std::size_t i : all.sweep_order)
        if (local[i] != none) out.sweep_order.push_back(local[i]), out.sweep_positions.push_back(all.set.positions[i]);
    // Series receivers among the unit's own (an anchor's rows are dropped): ascending in the whole set, and the
    // unit's receivers are ascending, so they stay ascending here.
    for (std::size_t i : all.series)
        if (local[i] != none && local[i] < unit.receivers.size()) out.series.push_back(local[i]);
    return out;
}

std::string encode_study_unit(std::uint64_t run_hash, const WorkUnit& unit, const StudyTally& tally) {
    StudyTally& t = const_cast<StudyTally&>(tally);  // tally_columns only reads through the pointers here
    const std::size_t n = unit.receivers.size();
    Writer w;
    for (char c : kMagic) w.put(c);
    w.put(kFormat), w.put(kByteOrder), w.put(run_hash), w.put(std::uint64_t(unit.id)), w.put(std::uint64_t(n));
    w.put(std::uint32_t(t.per_system.size())), w.put(std::uint8_t(!t.solutions.empty()));
    w.put_n(unit.receivers.data(), n);
    for (const Column& c : tally_columns(t)) {
        if (c.u32) {
            UMBRA_CHECK(c.u32->size() >= n * c.width, "study tally column too short");
            w.put_n(c.u32->data(), n * c.width);
        } else {
            UMBRA_CHECK(c.f64->size() >= n * c.width, "study tally column too short");
            w.put_n(c.f64->data(), n * c.width);
        }
    }
    put_rows(w, t.series, unit);
    put_rows(w, t.epoch_rows, unit);
    put_rows(w, t.position_rows, unit);
    w.put(t.traces), w.put(t.trace_s), w.put(t.aggregate_s), w.put(t.position_s);
    return w.take();
}

void decode_study_unit(const std::string& bytes, const std::string& file, std::uint64_t run_hash,
                       const WorkUnit& unit, std::size_t n_rx, StudyTally& whole, const StudyUnitBounds& bounds) {
    Reader in(bytes, file);
    for (char c : kMagic)
        if (in.get<char>() != c) throw InputError(file, "not an umbra study work unit file");
    if (const auto f = in.get<std::uint32_t>(); f != kFormat)
        throw InputError(file, "study work unit file format " + std::to_string(f) + ", expected " + std::to_string(kFormat));
    if (in.get<std::uint32_t>() != kByteOrder)
        throw InputError(file, "work unit file written on a machine of another byte order");
    if (in.get<std::uint64_t>() != run_hash) throw InputError(file, "work unit file of another run (hash differs)");
    if (const auto id = in.get<std::uint64_t>(); id != unit.id)
        throw InputError(file, "holds work unit " + std::to_string(id) + ", expected " + std::to_string(unit.id));
    const auto n = std::size_t(in.get<std::uint64_t>());
    if (n != unit.receivers.size())
        throw InputError(file, std::to_string(n) + " receivers, the unit has " + std::to_string(unit.receivers.size()));
    const auto systems = std::size_t(in.get<std::uint32_t>());
    // GPS, GLONASS, Galileo, BeiDou, QZSS, NavIC, SBAS: a study has a few per-system tallies (k_max_systems bounds
    // what a corrupted count could make this allocate).
    constexpr std::size_t k_max_systems = 64;
    if (systems > k_max_systems)
        throw InputError(file, "a study work unit of " + std::to_string(systems) + " per-system tallies (at most " +
                                   std::to_string(k_max_systems) + "; a corrupted file?)");
    const std::uint8_t solutions_byte = in.get<std::uint8_t>();
    if (solutions_byte > 1)
        throw InputError(file, "a study work unit whose position-solution flag is " + std::to_string(solutions_byte) +
                                   " (a corrupted file?)");
    const bool solutions = solutions_byte != 0;
    // The whole tally's layout from the first unit; every later one must have the same.
    if (whole.available.empty()) {
        whole.per_system.resize(systems);
        if (solutions) whole.solutions.assign(1, 0);  // marks the columns as present; sized below
    } else if (whole.per_system.size() != systems || whole.solutions.empty() == solutions) {
        throw InputError(file, "a study work unit of another layout (systems or position solutions) than the others");
    }
    std::vector<std::size_t> rx(n);
    in.get_n(rx.data(), n);
    if (rx != unit.receivers) throw InputError(file, "the receivers are not those of work unit " + std::to_string(unit.id));
    for (std::size_t i : rx)
        if (i >= n_rx) throw InputError(file, "receiver " + std::to_string(i) + " out of range");
    std::vector<std::uint32_t> u32;
    std::vector<double> f64;
    for (const Column& c : tally_columns(whole)) {
        if (c.u32) {
            if (c.u32->size() != n_rx * c.width) c.u32->assign(n_rx * c.width, 0);
            u32.resize(n * c.width);
            in.get_n(u32.data(), u32.size());
            for (std::size_t k = 0; k < n; ++k)
                std::copy_n(u32.data() + k * c.width, c.width, c.u32->data() + rx[k] * c.width);
        } else {
            if (c.f64->size() != n_rx * c.width) c.f64->assign(n_rx * c.width, 0.0);
            f64.resize(n * c.width);
            in.get_n(f64.data(), f64.size());
            for (std::size_t k = 0; k < n; ++k)
                std::copy_n(f64.data() + k * c.width, c.width, c.f64->data() + rx[k] * c.width);
        }
    }
    get_rows(in, whole.series, unit, bounds, file);
    get_rows(in, whole.epoch_rows, unit, bounds, file);
    get_rows(in, whole.position_rows, unit, bounds, file);
    check_one_row_per_epoch(whole.epoch_rows, unit, bounds, file, "epoch");
    if (solutions) check_one_row_per_epoch(whole.position_rows, unit, bounds, file, "position");
    // Work counters and timings: summed over the units (summary.json's work figures; not in the maps or tables).
    whole.traces += in.get<std::uint64_t>();
    whole.trace_s += in.get<double>();
    whole.aggregate_s += in.get<double>();
    whole.position_s += in.get<double>();
    if (!in.at_end()) throw InputError(file, "trailing bytes after the study work unit");
}

}  // namespace umbra::scenarios::internal
