// Work units of a distributed run: tiles, anchors, unit files and their manifest (work_units.hpp).
#include "umbra/scenarios/work_units.hpp"
#include "internal/unit_bytes.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <type_traits>

#include "umbra/base/error.hpp"
#include "umbra/base/memory_budget.hpp"
#include "umbra/base/version.hpp"
#include "umbra/scenarios/scene_build.hpp"

namespace umbra::scenarios {
namespace {

// The encoder writes every field of these structs by name; a field added to one of them changes its size and stops
// the build here, so that the unit files cannot silently drop it (raytrace/tracer.hpp).
static_assert(sizeof(raytrace::Interaction) == 48, "raytrace::Interaction changed: update encode/decode below");
static_assert(sizeof(raytrace::Path) == 208, "raytrace::Path changed: update encode/decode below");
static_assert(sizeof(raytrace::ReceiverResult) == 96, "raytrace::ReceiverResult changed: update encode/decode below");

constexpr char kMagic[8] = {'U', 'M', 'B', 'R', 'A', 'U', 'N', 'T'};
constexpr std::uint32_t kFormat = 2;   // 2: ReceiverResult::diffuse_*_path_gain_db
constexpr std::uint32_t kByteOrder = 0x01020304u;

using Writer = internal::UnitWriter;
using Reader = internal::UnitReader;

void encode(Writer& w, const raytrace::ReceiverResult& r) {
    w.put(std::uint8_t(r.los));
    w.put(r.path_gain_db), w.put(r.power_dbm), w.put(r.cross_path_gain_db), w.put(r.rms_delay_spread_s);
    w.put(std::int64_t(r.strongest_path)), w.put(std::uint64_t(r.n_paths));
    w.put(r.diffuse_path_gain_db), w.put(r.diffuse_cross_path_gain_db);
    w.put(std::uint64_t(r.paths.size()));
    for (const raytrace::Path& p : r.paths) {
        w.put(std::uint8_t(p.type)), w.put(p.interaction), w.put(p.triangle);
        w.put(p.length_m), w.put(p.excess_delay_s), w.put(p.amplitude), w.put(p.amplitude_cross);
        for (const auto& f : p.field) w.put(f);
        w.put(p.departure), w.put(p.arrival);
        w.put(std::uint64_t(p.interactions.size()));
        for (const raytrace::Interaction& it : p.interactions)
            w.put(std::uint8_t(it.kind)), w.put(it.point), w.put(it.triangle), w.put(it.edge), w.put(it.material);
    }
}

raytrace::ReceiverResult decode(Reader& in, const std::string& file) {
    raytrace::ReceiverResult r;
    r.los = in.get<std::uint8_t>() != 0;
    r.path_gain_db = in.get<double>(), r.power_dbm = in.get<double>(), r.cross_path_gain_db = in.get<double>();
    r.rms_delay_spread_s = in.get<double>();
    r.strongest_path = int(in.get<std::int64_t>());
    r.n_paths = std::size_t(in.get<std::uint64_t>());
    r.diffuse_path_gain_db = in.get<double>(), r.diffuse_cross_path_gain_db = in.get<double>();
    // Bytes of a path without interactions and of one interaction as encode() writes them.
    constexpr std::size_t path_bytes = 1 + 24 + 4 + 8 + 8 + 16 + 16 + 3 * 16 + 24 + 24 + 8;
    constexpr std::size_t interaction_bytes = 1 + 24 + 4 + 4 + 2;
    r.paths.resize(in.count(in.get<std::uint64_t>(), path_bytes, "paths"));
    if (r.strongest_path < -1 || r.strongest_path >= int(r.paths.size()))
        throw InputError(file, "strongest path " + std::to_string(r.strongest_path) + " of " +
                                   std::to_string(r.paths.size()) + " paths (a corrupted file?)");
    for (raytrace::Path& p : r.paths) {
        const std::uint8_t type = in.get<std::uint8_t>();
        if (type > std::uint8_t(raytrace::PathType::scattering))
            throw InputError(file, "path type " + std::to_string(type) + " is not one umbra writes (a corrupted file?)");
        p.type = raytrace::PathType(type);
        p.interaction = in.vec3();
        p.triangle = in.get<std::uint32_t>();
        p.length_m = in.get<double>(), p.excess_delay_s = in.get<double>();
        p.amplitude = in.complex(), p.amplitude_cross = in.complex();
        for (auto& f : p.field) f = in.complex();
        p.departure = in.vec3(), p.arrival = in.vec3();
        p.interactions.resize(in.count(in.get<std::uint64_t>(), interaction_bytes, "interactions"));
        for (raytrace::Interaction& it : p.interactions) {
            const std::uint8_t kind = in.get<std::uint8_t>();
            if (kind > std::uint8_t(raytrace::Interaction::Kind::terrain_profile))
                throw InputError(file, "interaction kind " + std::to_string(kind) +
                                           " is not one umbra writes (a corrupted file?)");
            it.kind = raytrace::Interaction::Kind(kind);
            it.point = in.vec3();
            it.triangle = in.get<std::uint32_t>(), it.edge = in.get<std::uint32_t>();
            it.material = in.get<std::uint16_t>();
        }
    }
    return r;
}

std::string hex64(std::uint64_t v) {
    char b[17];
    std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
    return b;
}

}  // namespace

std::string WorkUnit::label() const {
    if (tile_row < 0) return "named points (" + std::to_string(receivers.size()) + " receivers)";
    return "tile r" + std::to_string(tile_row) + " c" + std::to_string(tile_col) + " (cells rows " +
           std::to_string(row0) + "-" + std::to_string(row0 + rows - 1) + ", columns " + std::to_string(col0) + "-" +
           std::to_string(col0 + cols - 1) + ", " + std::to_string(receivers.size()) + " receivers)";
}

std::vector<WorkUnit> make_work_units(const ReceiverSet& rs, int tile_cells) {
    UMBRA_CHECK(tile_cells >= 1, "tile size " + std::to_string(tile_cells));
    const int cols = rs.coverage.cols, rows = rs.coverage.rows;
    const int tiles_x = cols > 0 ? (cols + tile_cells - 1) / tile_cells : 0;
    const int tiles_y = rows > 0 ? (rows + tile_cells - 1) / tile_cells : 0;
    std::vector<std::vector<std::size_t>> of_tile(std::size_t(tiles_x) * std::size_t(tiles_y));
    std::vector<std::size_t> points;
    for (std::size_t i = 0; i < rs.positions.size(); ++i) {
        const std::int64_t c = i < rs.cell.size() ? rs.cell[i] : -1;
        if (c < 0) {
            points.push_back(i);
            continue;
        }
        const int row = int(c / cols), col = int(c % cols);
        of_tile[std::size_t(row / tile_cells) * std::size_t(tiles_x) + std::size_t(col / tile_cells)].push_back(i);
    }
    std::vector<WorkUnit> units;
    for (int ty = 0; ty < tiles_y; ++ty)
        for (int tx = 0; tx < tiles_x; ++tx) {
            auto& members = of_tile[std::size_t(ty) * std::size_t(tiles_x) + std::size_t(tx)];
            if (members.empty()) continue;
            WorkUnit u;
            u.id = units.size();
            u.tile_row = ty, u.tile_col = tx;
            u.row0 = ty * tile_cells, u.col0 = tx * tile_cells;
            u.rows = std::min(tile_cells, rows - u.row0), u.cols = std::min(tile_cells, cols - u.col0);
            u.receivers = std::move(members);
            units.push_back(std::move(u));
        }
    if (!points.empty()) {
        WorkUnit u;
        u.id = units.size();
        u.receivers = std::move(points);
        units.push_back(std::move(u));
    }
    return units;
}

int fit_tile_cells(int wanted, bool given, double budget, const RankMemory& m, const std::string& location) {
    UMBRA_CHECK(wanted >= 1, "tile size " + std::to_string(wanted));
    auto need = [&](double t) { return m.fixed_bytes + t * t * m.per_unit_receiver_bytes; };
    auto sizes = [&](double t) {
        return "the scene and the receivers need " + memory_text(m.fixed_bytes) + " on every rank, a tile of " +
               std::to_string(long(t)) + " x " + std::to_string(long(t)) + " cells " +
               memory_text(t * t * m.per_unit_receiver_bytes) + " more, and rank 0 " + memory_text(m.root_bytes) +
               " for every receiver's results; the budget is " + memory_text(budget) + " a rank (--max-memory-per-rank)";
    };
    if (m.fixed_bytes + m.root_bytes + m.per_unit_receiver_bytes > budget)
        throw InputError(location, "no tile size fits the memory per rank: " + sizes(1) +
                                       ". Give the ranks more memory (fewer ranks a node), or use coarser receivers "
                                       "(receivers.grid_spacing_m); a rank still builds the whole scene (docs/cluster.md)");
    if (need(wanted) <= budget) return wanted;
    // The largest t with need(t) ≤ budget (need grows with t; need(1) fits).
    int lo = 1, hi = wanted;
    while (lo < hi) {
        const int mid = lo + (hi - lo + 1) / 2;
        if (need(mid) <= budget) lo = mid;
        else hi = mid - 1;
    }
    if (given)
        throw InputError(location, "--tile-size " + std::to_string(wanted) + " does not fit the memory per rank: " +
                                       sizes(wanted) + "; at most --tile-size " + std::to_string(lo) + " fits");
    return lo;
}

int ranks_on_this_node() {
    for (const char* v : {"OMPI_COMM_WORLD_LOCAL_SIZE", "MPI_LOCALNRANKS", "SLURM_NTASKS_PER_NODE"}) {
        const char* s = std::getenv(v);
        if (!s) continue;
        const long n = std::strtol(s, nullptr, 10);  // Slurm may write "2(x3)": the leading count is this node's
        if (n >= 1) return int(n);
    }
    return 1;
}

std::size_t tile_unit_count(const std::vector<WorkUnit>& units) {
    return std::size_t(std::count_if(units.begin(), units.end(), [](const WorkUnit& u) { return u.tile_row >= 0; }));
}

std::vector<std::size_t> anchor_receivers(const std::vector<Vec3>& p) {
    if (p.empty()) return {};
    std::size_t ix0 = 0, ix1 = 0, iy0 = 0, iy1 = 0;
    for (std::size_t i = 1; i < p.size(); ++i) {
        if (p[i].x < p[ix0].x) ix0 = i;
        if (p[i].x > p[ix1].x) ix1 = i;
        if (p[i].y < p[iy0].y) iy0 = i;
        if (p[i].y > p[iy1].y) iy1 = i;
    }
    std::vector<std::size_t> a{ix0, ix1, iy0, iy1};
    std::sort(a.begin(), a.end());
    a.erase(std::unique(a.begin(), a.end()), a.end());
    return a;
}

std::vector<Vec3> unit_trace_positions(const WorkUnit& unit, const std::vector<Vec3>& positions,
                                       const std::vector<std::size_t>& anchors) {
    std::vector<Vec3> out;
    out.reserve(unit.receivers.size() + anchors.size());
    for (std::size_t i : unit.receivers) out.push_back(positions[i]);
    for (std::size_t a : anchors)
        if (!std::binary_search(unit.receivers.begin(), unit.receivers.end(), a)) out.push_back(positions[a]);
    return out;
}

std::string encode_unit_results(std::uint64_t hash, const WorkUnit& unit,
                                const std::vector<raytrace::ReceiverResult>& results) {
    UMBRA_CHECK(results.size() >= unit.receivers.size(), "unit " + std::to_string(unit.id) + ": results missing");
    Writer w;
    for (char c : kMagic) w.put(c);
    w.put(kFormat), w.put(kByteOrder), w.put(hash), w.put(std::uint64_t(unit.id));
    w.put(std::uint64_t(unit.receivers.size()));
    for (std::size_t k = 0; k < unit.receivers.size(); ++k) {
        w.put(std::uint64_t(unit.receivers[k]));
        encode(w, results[k]);
    }
    return w.take();
}

void decode_unit_results(const std::string& bytes, const std::string& file, std::uint64_t hash, const WorkUnit& unit,
                         std::vector<raytrace::ReceiverResult>& out) {
    Reader in(bytes, file);
    for (char c : kMagic)
        if (in.get<char>() != c) throw InputError(file, "not an umbra work unit file");
    if (const auto f = in.get<std::uint32_t>(); f != kFormat)
        throw InputError(file, "work unit file format " + std::to_string(f) + ", expected " + std::to_string(kFormat));
    if (in.get<std::uint32_t>() != kByteOrder)
        throw InputError(file, "work unit file written on a machine of another byte order");
    if (const auto h = in.get<std::uint64_t>(); h != hash)
        throw InputError(file, "work unit file of another run (hash " + hex64(h) + ", expected " + hex64(hash) + ")");
    if (const auto id = in.get<std::uint64_t>(); id != unit.id)
        throw InputError(file, "holds work unit " + std::to_string(id) + ", expected " + std::to_string(unit.id));
    const auto n = in.get<std::uint64_t>();
    if (n != unit.receivers.size())
        throw InputError(file, std::to_string(n) + " receivers, the unit has " + std::to_string(unit.receivers.size()));
    for (std::size_t k = 0; k < n; ++k) {
        const auto i = in.get<std::uint64_t>();
        if (i != unit.receivers[k] || i >= out.size())
            throw InputError(file, "receiver " + std::to_string(i) + " is not receiver " + std::to_string(k) +
                                       " of work unit " + std::to_string(unit.id));
        out[std::size_t(i)] = decode(in, file);
    }
    if (!in.at_end()) throw InputError(file, "trailing bytes after the last receiver");
}

std::uint64_t fnv1a(const void* data, std::size_t n, std::uint64_t h) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
    return h;
}

std::uint64_t run_hash(const std::string& scenario_bytes, int tile_cells, const ReceiverSet& rs) {
    std::uint64_t h = fnv1a(scenario_bytes.data(), scenario_bytes.size());
    const std::string version = umbra::version_string;
    h = fnv1a(version.data(), version.size(), h);
    h = fnv1a(&tile_cells, sizeof tile_cells, h);
    for (const Vec3& p : rs.positions) h = fnv1a(&p.x, sizeof(double), h), h = fnv1a(&p.y, sizeof(double), h),
                                       h = fnv1a(&p.z, sizeof(double), h);
    if (!rs.cell.empty()) h = fnv1a(rs.cell.data(), rs.cell.size() * sizeof(rs.cell[0]), h);
    return h;
}

std::string unit_manifest_json(const UnitManifest& m) {
    nlohmann::ordered_json j;
    j["umbra_work_units"] = 1;
    j["run_hash"] = hex64(m.run_hash);
    j["tile_cells"] = m.tile_cells;
    j["units"] = m.units;
    j["complete"] = m.complete;
    nlohmann::ordered_json done = nlohmann::ordered_json::array();
    for (const auto& [id, size] : m.done) done.push_back({{"unit", id}, {"file", unit_file_name(id)}, {"bytes", size}});
    j["done"] = done;
    nlohmann::ordered_json running = nlohmann::ordered_json::array();
    for (const auto& [id, rank] : m.running) running.push_back({{"unit", id}, {"rank", rank}});
    j["running"] = running;
    return j.dump(1) + "\n";
}

UnitManifest parse_unit_manifest(const std::string& text, const std::string& file) {
    UnitManifest m;
    try {
        const auto j = nlohmann::json::parse(text);
        // The format number compared as JSON (j.value(key, 0) would convert 1e30 to int out of range: UB).
        if (!j.is_object() || !j.contains("umbra_work_units") || !j.at("umbra_work_units").is_number_integer() ||
            j.at("umbra_work_units") != 1)
            throw InputError(file, "not an umbra work unit manifest");
        // Whole numbers in range only: nlohmann's get<int>() of 1e30 or -1 as a size would convert out of range.
        auto whole = [&](const nlohmann::json& v, const char* key, double max) {
            const nlohmann::json& x = v.at(key);
            if (!x.is_number_integer() || (x.is_number_unsigned() ? double(x.get<std::uint64_t>()) > max
                                                                   : x.get<std::int64_t>() < 0 || double(x.get<std::int64_t>()) > max))
                throw InputError(file, std::string("unreadable work unit manifest: '") + key + "' = " + x.dump() +
                                           " is not a whole number in [0, " + std::to_string(std::uint64_t(max)) + "]");
            return x.is_number_unsigned() ? x.get<std::uint64_t>() : std::uint64_t(x.get<std::int64_t>());
        };
        const std::string hash = j.at("run_hash").get<std::string>();
        if (hash.empty() || hash.size() > 16 || hash.find_first_not_of("0123456789abcdefABCDEF") != std::string::npos)
            throw InputError(file, "unreadable work unit manifest: run_hash \"" + hash.substr(0, 40) +
                                       "\" is not 1 to 16 hexadecimal digits");
        m.run_hash = std::stoull(hash, nullptr, 16);
        m.tile_cells = int(whole(j, "tile_cells", 2147483647.0));
        m.units = std::size_t(whole(j, "units", 1e15));
        m.complete = j.at("complete").get<bool>();
        if (!j.at("done").is_array() || !j.at("running").is_array())
            throw InputError(file, "unreadable work unit manifest: 'done' and 'running' must be arrays");
        for (const auto& d : j.at("done")) m.done[std::size_t(whole(d, "unit", 1e15))] = whole(d, "bytes", 9e18);
        for (const auto& r : j.at("running")) m.running[std::size_t(whole(r, "unit", 1e15))] = int(whole(r, "rank", 2147483647.0));
    } catch (const InputError&) {
        throw;
    } catch (const std::exception& e) {
        throw InputError(file, std::string("unreadable work unit manifest: ") + e.what());
    }
    return m;
}

std::string unit_file_name(std::size_t id) {
    char b[40];
    std::snprintf(b, sizeof b, "units/unit-%06zu.bin", id);
    return b;
}

}  // namespace umbra::scenarios
