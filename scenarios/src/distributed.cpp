// A distributed `umbra run` over MPI ranks (distributed.hpp). Three agreement points, in this order on every rank:
//   C1 after the setup (scene built, receivers placed; rank 0 has read or started the unit manifest): all ranks ok?
//   C2 after the work units: per-rank figures to rank 0, and all ranks ok?
//   C3 in finish(): every rank's exit status and error to rank 0, which prints one and sends back the job's status.
// Between C1 and C2 rank 0 hands out units: a coordinator thread (the only thread of rank 0 that calls MPI then)
// answers each worker's "done u…, next?" with the next unit of the queue, while rank 0's main thread traces units from
// the same queue; without MPI_THREAD_SERIALIZED rank 0 only coordinates. Threads that never call MPI: on every rank
// a writer (a unit's pieces and file, beside the next unit's trace) and, on the last rank, the side job (scene.glb);
// on rank 0 the assembler (each done unit read back as it arrives).
#include "umbra/scenarios/distributed.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <condition_variable>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <optional>
#include <cstring>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>
#include <sys/resource.h>
#include <unistd.h>

#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"
#include "umbra/base/mpi.hpp"
#include "umbra/base/output_dir.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/raytrace/scene.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "umbra/scenarios/outputs.hpp"
#include "umbra/scenarios/scene_build.hpp"
#include "umbra/scenarios/work_units.hpp"
#include "internal/distributed_study.hpp"
#include "internal/run_outputs.hpp"

namespace umbra::scenarios {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

constexpr int kTagRequest = 1401;  // worker → 0: "done u (or −1), failed?"
constexpr int kTagAssign = 1402;   // 0 → worker: the next unit, −1 when there is none

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// CPU seconds of this process, every thread (user + system): the cost of a unit whatever else shares the cores
/// (oversubscribed ranks, other jobs).
double thread_cpu_s() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

double process_cpu_s() {
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    return double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) + 1e-6 * double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

std::string read_file(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    if (!in) throw InputError(p.string(), "cannot be read");
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

std::string xml_escape(const std::string& s) {
    std::string out;
    for (char c : s) {
        switch (c) {
            case '&': out += "&amp;"; break;
            case '<': out += "&lt;"; break;
            case '>': out += "&gt;"; break;
            case '"': out += "&quot;"; break;
            default: out += c;
        }
    }
    return out;
}

std::string g17(double v) {
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", v);
    return b;
}

/// A tile's GeoTIFF, relative to the run's folder: tiles/PREFIX_rRRR_cCCC.tif.
std::string tile_file_name(const std::string& prefix, const WorkUnit& u) {
    char name[96];
    std::snprintf(name, sizeof name, "tiles/%s_r%03d_c%03d.tif", prefix.c_str(), u.tile_row, u.tile_col);
    return name;
}

/// A unit's piece of receivers.csv (its rows, no header), relative to the run's folder.
std::string csv_piece_name(std::size_t id) {
    char name[64];
    std::snprintf(name, sizeof name, "units/receivers-%06zu.csv", id);
    return name;
}

/// The VRT (GDAL's virtual raster, which QGIS opens) of the tiles of grid `g` (its size, georeferencing and bands:
/// names, units, category names): one band per band of `g`, each tile a SimpleSource placed at its cells
/// (gdal.org/drivers/raster/vrt.html). `tiles`: each tile unit and its file relative to the VRT.
std::string tiles_vrt(const geo::RasterGrid& g, const std::string& crs_wkt,
                      const std::vector<std::pair<const WorkUnit*, std::string>>& tiles);

/// Test hook (tests/tools/test_mpi.cpp): UMBRA_TEST_KILL_AT="RANK:UNITS:before|after" makes rank RANK kill itself
/// (SIGKILL, as a node failure would) before tracing its (UNITS+1)-th unit, or after committing the file of its
/// UNITS-th unit and before reporting it to rank 0.
struct KillPoint {
    int rank = -1;
    std::size_t units = 0;
    bool after = false;
    static KillPoint from_environment() {
        KillPoint k;
        const char* v = std::getenv("UMBRA_TEST_KILL_AT");
        if (!v) return k;
        int r = -1;
        unsigned long u = 0;
        char where[16] = {};
        if (std::sscanf(v, "%d:%lu:%15s", &r, &u, where) == 3) k.rank = r, k.units = u, k.after = std::string(where) == "after";
        return k;
    }
};

/// The halo a tile's scene would need (issue #14, docs/cluster.md "Memory"), measured on the whole scene but not
/// used to cut it: the shadow length (highest obstacle above the lowest receiver ÷ tan(source elevation)), plus the
/// reach of the interactions (max_reflection_order × max_reflection_distance_m; max_diffraction_distance_m;
/// scattering_max_distance_m), and
/// per tile the triangles a tile + halo scene would hold, against those over the tile alone.
nlohmann::ordered_json halo_report(const TraceRequest& req, const std::vector<WorkUnit>& units) {
    nlohmann::ordered_json j;
    const TriangleMesh& mesh = req.scene.mesh();
    const std::vector<Vec3>& pos = req.receivers.positions;
    if (mesh.triangles.empty() || pos.empty()) return j;
    double z_top = -1e300, z_rx = 1e300;
    for (const Vec3& v : mesh.vertices) z_top = std::max(z_top, v.z);
    for (const Vec3& p : pos) z_rx = std::min(z_rx, p.z);
    double reach = 0;
    if (req.options.reflections) reach = std::max(reach, req.options.max_reflection_order * req.options.max_reflection_distance_m);
    if (req.options.diffraction) reach = std::max(reach, req.options.max_diffraction_distance_m);
    if (req.options.scattering) reach = std::max(reach, req.options.scattering_max_distance_m);
    if (req.source.kind != raytrace::Source::Kind::plane_wave) {
        j["halo_m"] = nullptr;
        j["why"] = "point source: every path ends at the transmitter, so a tile's scene must reach it";
        return j;
    }
    const double el = std::asin(std::clamp(normalized(req.source.direction_to_source).z, -1.0, 1.0));
    const double shadow = el > 1e-6 ? std::max(0.0, z_top - z_rx) / std::tan(el) : 1e300;
    const double halo = shadow + reach;
    j["source_elevation_deg"] = el * 180.0 / 3.14159265358979323846;
    j["highest_point_m"] = z_top;
    j["lowest_receiver_m"] = z_rx;
    j["shadow_length_m"] = shadow;
    j["interaction_reach_m"] = reach;
    j["halo_m"] = halo;
    // Triangle boxes, then per tile: triangles over the tile's receivers' box, and over it grown by the halo.
    std::vector<std::array<double, 4>> box(mesh.triangles.size());
    for (std::size_t t = 0; t < box.size(); ++t) {
        const auto& tri = mesh.triangles[t];
        const Vec3 &a = mesh.vertices[tri[0]], &b = mesh.vertices[tri[1]], &c = mesh.vertices[tri[2]];
        box[t] = {std::min({a.x, b.x, c.x}), std::min({a.y, b.y, c.y}), std::max({a.x, b.x, c.x}), std::max({a.y, b.y, c.y})};
    }
    double sum_fraction = 0, max_fraction = 0, sum_overhead = 0;
    std::size_t tiles = 0;
    for (const WorkUnit& u : units) {
        if (u.tile_row < 0 || u.receivers.empty()) continue;
        double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
        for (std::size_t i : u.receivers)
            x0 = std::min(x0, pos[i].x), y0 = std::min(y0, pos[i].y), x1 = std::max(x1, pos[i].x), y1 = std::max(y1, pos[i].y);
        std::size_t inside = 0, with_halo = 0;
        for (const auto& b : box) {
            if (b[2] >= x0 && b[0] <= x1 && b[3] >= y0 && b[1] <= y1) ++inside;
            if (b[2] >= x0 - halo && b[0] <= x1 + halo && b[3] >= y0 - halo && b[1] <= y1 + halo) ++with_halo;
        }
        const double fraction = double(with_halo) / double(box.size());
        sum_fraction += fraction, max_fraction = std::max(max_fraction, fraction);
        sum_overhead += inside ? double(with_halo - inside) / double(inside) : 0.0;
        ++tiles;
    }
    if (tiles) {
        j["mean_scene_fraction"] = sum_fraction / double(tiles);  // of the whole scene's triangles, per tile + halo
        j["max_scene_fraction"] = max_fraction;
        j["mean_halo_overhead"] = sum_overhead / double(tiles);    // (tile + halo − tile) / tile triangles
    }
    j["used"] = false;  // every rank builds the whole scene today
    return j;
}

/// A line-of-sight study's halo scene for work unit `unit` (DistributedOptions::halo_scenes): the triangles of the
/// whole traced mesh whose xy box meets the unit's receivers' box grown by the shadow halo, in an Embree scene of
/// their own (the same materials, so the same transparent triangles are left out).
///
/// Why the results are the same: a line-of-sight ray leaves receiver p towards a satellite of elevation ≥ el_min;
/// at a horizontal distance s from p it is at height p.z + s·tan(el) ≥ z_rx_min + s·tan(el_min). Beyond
/// s = (z_top − z_rx_min) ÷ tan(el_min) it is above the highest vertex z_top and can hit nothing; every point it can
/// hit is within that distance of p, so inside the grown box, and so is the triangle's box. The triangles kept are
/// thus all those the ray can hit, and a ray–triangle test does not depend on the other triangles (the 1 m margin
/// covers the ray's start offset and rounding). `tan_el_min`: the lowest tan(elevation) of the study's satellites,
/// in the local frame (> 0).
struct HaloScene {
    BuiltScene scene;      // origin, convergence and ray_scene set (all a line-of-sight sweep reads)
    std::size_t triangles = 0;
    double halo_m = 0;
};

std::unique_ptr<HaloScene> halo_scene(const BuiltScene& whole, const std::vector<Vec3>& positions, const WorkUnit& unit,
                                      double z_top, double tan_el_min) {
    auto h = std::make_unique<HaloScene>();
    const TriangleMesh& mesh = whole.joined.mesh;
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300, z_rx = 1e300;
    for (std::size_t i : unit.receivers) {
        const Vec3& p = positions[i];
        x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
        z_rx = std::min(z_rx, p.z);
    }
    h->halo_m = std::max(0.0, z_top - z_rx) / tan_el_min + 1.0;
    x0 -= h->halo_m, y0 -= h->halo_m, x1 += h->halo_m, y1 += h->halo_m;
    TriangleMesh sub;
    std::vector<std::uint16_t> material;
    std::vector<std::uint32_t> vertex_of(mesh.vertices.size(), std::uint32_t(-1));
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const auto& tri = mesh.triangles[t];
        const Vec3 &a = mesh.vertices[tri[0]], &b = mesh.vertices[tri[1]], &c = mesh.vertices[tri[2]];
        if (std::max({a.x, b.x, c.x}) < x0 || std::min({a.x, b.x, c.x}) > x1 || std::max({a.y, b.y, c.y}) < y0 ||
            std::min({a.y, b.y, c.y}) > y1)
            continue;
        std::array<std::uint32_t, 3> k{};
        for (int j = 0; j < 3; ++j) {
            std::uint32_t& v = vertex_of[tri[j]];
            if (v == std::uint32_t(-1)) v = std::uint32_t(sub.vertices.size()), sub.vertices.push_back(mesh.vertices[tri[j]]);
            k[j] = v;
        }
        sub.triangles.push_back({k[0], k[1], k[2]});
        if (!mesh.kind.empty()) sub.kind.push_back(mesh.kind[t]);
        material.push_back(whole.ray_scene->material_index_of(std::uint32_t(t)));
    }
    h->triangles = sub.triangles.size();
    h->scene.origin = whole.origin;
    h->scene.convergence_deg = whole.convergence_deg;
    h->scene.ray_scene = std::make_unique<raytrace::RayScene>(sub, whole.ray_scene->materials(), std::move(material));
    return h;
}

// --- memory estimates (fit_tile_cells; docs/cluster.md "Memory") ------------------------------------------------

/// The traced mesh and Embree's copy of it: double vertices and their float copy, 3 indices, kind and material per
/// triangle, and ~64 bytes a triangle of BVH (Embree 3's BVH4: a lower bound).
double mesh_bytes(const TriangleMesh& m) {
    return double(m.vertices.size()) * (24.0 + 12.0) + double(m.triangles.size()) * (12.0 + 1.0 + 2.0 + 12.0 + 64.0);
}

/// The receiver set every rank holds: positions, cells, names, and the coverage raster's cells (~16 float bands).
double receiver_set_bytes(const ReceiverSet& r) {
    return double(r.positions.size()) * (24.0 + 8.0 + 32.0) + double(r.coverage.cols) * double(r.coverage.rows) * 16.0 * 4.0;
}

/// One traced receiver's results: the record and its paths (1 + 4 per reflection order + 4 diffracted: an
/// assumed typical count, each of 2 interactions).
double traced_receiver_bytes(const raytrace::TraceOptions& o) {
    const double paths = 1.0 + (o.reflections ? 4.0 * o.max_reflection_order : 0.0) + (o.diffraction ? 4.0 : 0.0);
    return double(sizeof(raytrace::ReceiverResult)) +
           paths * double(sizeof(raytrace::Path) + 2 * sizeof(raytrace::Interaction));
}

RankMemory run_memory(const TraceRequest& req) {
    RankMemory m;
    m.fixed_bytes = mesh_bytes(req.scene.mesh()) + receiver_set_bytes(req.receivers);
    // Two units' results (one written while the next is traced) and the encoded copy of one, its unit file.
    m.per_unit_receiver_bytes = 3.0 * traced_receiver_bytes(req.options);
    // Rank 0: every receiver's results, and receivers.csv (~100 bytes a row) built in memory.
    m.root_bytes = double(req.receivers.positions.size()) * (traced_receiver_bytes(req.options) + 100.0);
    return m;
}

RankMemory study_memory(const internal::StudyTraceRequest& req) {
    const std::size_t n_rx = req.receivers.set.positions.size();
    std::size_t visible = 1;
    int n_sys = 1;
    for (const auto& e : req.sky.visible) {
        visible = std::max(visible, e.size());
        for (const auto& v : e) n_sys = std::max(n_sys, v.system + 1);
    }
    // The tally per receiver: 6 counters, 2 sums and a 64-bin histogram, again per system when there are several;
    // position solutions: a counter and 2 more histograms.
    const double tally = (6.0 * 4 + 2.0 * 8 + 64.0 * 4) * (1.0 + (n_sys > 1 ? double(n_sys) : 0.0)) +
                         (req.scenario.gnss.position_error ? 4.0 + 2.0 * 64 * 4 : 0.0);
    const double epoch = internal::los_only(req.scenario.trace)
                             ? double(visible) * 2.0  // one epoch's line-of-sight flags, in sweep order and not
                             : double(visible) * traced_receiver_bytes(trace_options(req.scenario.trace));
    RankMemory m;
    m.fixed_bytes = mesh_bytes(req.scene.joined.mesh) + receiver_set_bytes(req.receivers.set) +
                    double(n_rx) * 2.0 * 32.0;  // sweep order and positions
    m.per_unit_receiver_bytes = 3.0 * tally + epoch;  // two units' tallies (pipelined) and one encoded
    m.root_bytes = double(n_rx) * tally;
    return m;
}

std::string tiles_vrt(const geo::RasterGrid& g, const std::string& crs_wkt,
                      const std::vector<std::pair<const WorkUnit*, std::string>>& tiles) {
    std::string vrt = "<VRTDataset rasterXSize=\"" + std::to_string(g.cols) + "\" rasterYSize=\"" + std::to_string(g.rows) + "\">\n";
    if (!crs_wkt.empty()) vrt += "  <SRS dataAxisToSRSAxisMapping=\"1,2\">" + xml_escape(crs_wkt) + "</SRS>\n";
    vrt += "  <GeoTransform>" + g17(g.origin_x) + ", " + g17(g.spacing_m) + ", 0, " + g17(g.origin_y) + ", 0, " +
           g17(-g.spacing_m) + "</GeoTransform>\n";
    for (std::size_t b = 0; b < g.bands.size(); ++b) {
        const geo::RasterBand& band = g.bands[b];
        vrt += "  <VRTRasterBand dataType=\"Float32\" band=\"" + std::to_string(b + 1) + "\">\n";
        vrt += "    <Description>" + xml_escape(band.name) + "</Description>\n";
        vrt += "    <NoDataValue>" + g17(geo::geotiff_no_data) + "</NoDataValue>\n";
        if (!band.unit.empty()) vrt += "    <UnitType>" + xml_escape(band.unit) + "</UnitType>\n";
        if (!band.categories.empty()) {
            vrt += "    <CategoryNames>\n";
            for (const std::string& c : band.categories) vrt += "      <Category>" + xml_escape(c) + "</Category>\n";
            vrt += "    </CategoryNames>\n";
        }
        for (const auto& [u, name] : tiles) {
            const std::string size = "xSize=\"" + std::to_string(u->cols) + "\" ySize=\"" + std::to_string(u->rows) + "\"";
            vrt += "    <SimpleSource>\n      <SourceFilename relativeToVRT=\"1\">" + xml_escape(name) +
                   "</SourceFilename>\n      <SourceBand>" + std::to_string(b + 1) + "</SourceBand>\n" +
                   "      <SrcRect xOff=\"0\" yOff=\"0\" " + size + "/>\n      <DstRect xOff=\"" + std::to_string(u->col0) +
                   "\" yOff=\"" + std::to_string(u->row0) + "\" " + size + "/>\n    </SimpleSource>\n";
        }
        vrt += "  </VRTRasterBand>\n";
    }
    vrt += "</VRTDataset>\n";
    return vrt;
}

/// The tile `u` of the whole grid `g`: its cells, the same bands (names, units, categories) and metadata.
geo::RasterGrid tile_of(const geo::RasterGrid& g, const WorkUnit& u) {
    geo::RasterGrid t = g.cells_only();
    t.cols = u.cols, t.rows = u.rows;
    t.origin_x = g.origin_x + u.col0 * g.spacing_m;
    t.origin_y = g.origin_y - u.row0 * g.spacing_m;
    t.metadata = g.metadata;
    for (const geo::RasterBand& b : g.bands) {
        geo::RasterBand& tb = t.add_band(b.name, b.unit);
        tb.categories = b.categories;
        for (int r = 0; r < u.rows; ++r)
            std::copy_n(b.values.begin() + std::ptrdiff_t(std::size_t(u.row0 + r) * std::size_t(g.cols) + std::size_t(u.col0)),
                        u.cols, tb.values.begin() + std::ptrdiff_t(std::size_t(r) * std::size_t(u.cols)));
    }
    return t;
}

}  // namespace

struct DistributedRun::State {
    const mpi::World& world;
    DistributedOptions options;
    Clock::time_point t0 = Clock::now();
    KillPoint kill = KillPoint::from_environment();

    // Agreement points passed.
    bool c1 = false, c2 = false, finished = false;
    // This rank's error (kept for finish) and its exit status.
    std::string error;
    int code = 0;

    // The run (every rank).
    std::string kind;                                    // "run" or "study"
    /// A traced unit's second half (writer thread): writes its pieces, returns its file's bytes.
    using Finish = std::function<std::string()>;
    std::function<Finish(const WorkUnit&)> compute;  // traces a unit
    std::string refused;  // an option this run cannot take (--halo-scenes): refused at C1 on every rank
    double halo_build_s = 0;          // --halo-scenes: cutting and building the units' halo scenes
    std::size_t halo_triangles = 0;   // their triangles, summed over this rank's units
    double halo_m_max = 0;
    std::vector<WorkUnit> units;
    std::vector<std::size_t> anchors;
    std::uint64_t hash = 0;
    /// The tiled layout (a run of several tiles without --layout single): each rank writes its tiles' GeoTIFFs and
    /// receivers.csv pieces; rank 0 the VRT and the joined receivers.csv, and no coverage.tif (docs/cluster.md).
    bool tiled = false;
    /// Called by the last rank of several once the units are handed out, before its first unit (scene.glb).
    std::function<void()> side_job;
    bool side_job_done = false;

    // Rank 0: the queue and the manifest, shared by the coordinator thread and the main thread.
    std::mutex mutex;
    std::deque<std::size_t> queue;
    UnitManifest manifest;
    bool stop = false;
    std::size_t resumed = 0;
    std::vector<std::string> rank_figures;  // C2: per-rank JSON objects (rank 0)
    nlohmann::ordered_json halo;            // rank 0: halo_report
    double work_wall_s = 0;

    // This rank's figures.
    std::size_t units_traced = 0, receivers_traced = 0, units_written = 0;
    std::size_t units_started = 0;  // traced (units_traced: committed)
    double setup_s = 0, trace_s = 0, write_s = 0, wait_s = 0;
    double pieces_s = 0;     // writing the units' tiles and receivers.csv pieces (part of write_s)
    double side_job_s = 0;   // the side job (scene.glb)
    double join_s = 0;       // rank 0: joining receivers.csv from its pieces
    double trace_cpu_s = 0;  // CPU time of this process (all its threads) in the work phase, less the writer's,
                             // the side job's and the assembler's threads: the tracing
    double work_cpu_s = 0;   // CPU time of this process in the work phase
    double writer_cpu_s = 0, writer_cpu_s_side = 0, assemble_cpu_s = 0;  // those threads' CPU
    double assemble_s = 0;       // rank 0: reading the unit files back (on the assembler thread, beside the units)
    double assemble_tail_s = 0;  // rank 0: of which after its work phase ended (waiting for the last units' read-back)

    // Rank 0: the read-back of the units beside the work phase (docs/cluster.md, "Where the time goes"). Each unit
    // reported done (and, before the first, each unit a resumed run found done) is queued for the assembler thread,
    // which hands its bytes to `take` — rank 0's own units from memory, the others' from their committed files. The
    // results go to disjoint receivers, so the order the units arrive in does not change them.
    using Take = std::function<void(const std::string& bytes, const std::string& file, const WorkUnit&)>;
    Take take;
    std::function<void()> prelude;  // run first on the assembler thread (halo_report)
    std::mutex assemble_mutex;
    std::condition_variable assemble_cv;
    std::deque<std::pair<std::size_t, std::optional<std::string>>> to_assemble;
    bool assemble_closed = false;
    std::size_t assembled = 0;
    std::string assemble_error;
    int assemble_code = 0;
    RankMemory rank_memory;  // the estimates the tile size was fitted to

    State(const mpi::World& w, DistributedOptions o) : world(w), options(std::move(o)) {}

    fs::path out() const { return fs::path(options.out_dir); }
    bool is_root() const { return world.rank() == 0; }

    void note(const std::string& text) const {
        if (!options.quiet) std::cerr << "[umbra] " << text << std::endl;
    }

    std::mutex error_mutex;  // fail_here: the main thread, the writer and the side job's threads
    void fail_here(int status, const std::string& message) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (error.empty()) error = message, code = status;
    }

    // --- rank 0: the manifest ---------------------------------------------------------------------------------

    void write_manifest() { write_text_atomically((out() / "units" / "manifest.json").string(), unit_manifest_json(manifest)); }

    /// Opens units/ for this run: a fresh start, or a resume that keeps the units the manifest lists as done (and
    /// whose files are there, of the listed size). Throws InputError when the run's hash changed.
    void prepare_units() {
        const fs::path dir = out() / "units";
        fs::create_directories(dir);
        // Temporaries of unit files a killed rank left (no other run writes here: rank 0 holds the folder's lock).
        for (const fs::path& d : {dir, out() / "tiles"}) {
            std::error_code ec;
            if (!fs::is_directory(d, ec)) continue;
            for (const auto& e : fs::directory_iterator(d))
                if (e.is_regular_file() && is_umbra_temp_name(e.path().filename().string())) fs::remove(e.path());
        }
        const fs::path mpath = dir / "manifest.json";
        UnitManifest previous;
        bool have_previous = false;
        if (options.resume) {
            if (fs::exists(mpath)) {
                previous = parse_unit_manifest(read_file(mpath), mpath.string());
                have_previous = true;
                if (previous.run_hash != hash || previous.tile_cells != options.tile_cells ||
                    previous.units != units.size()) {
                    char b[200];
                    std::snprintf(b, sizeof b, "hash %016llx, %zu units of %d cells; now hash %016llx, %zu units of %d cells",
                                  static_cast<unsigned long long>(previous.run_hash), previous.units, previous.tile_cells,
                                  static_cast<unsigned long long>(hash), units.size(), options.tile_cells);
                    throw InputError(mpath.string(),
                                     std::string("--resume refused: the scenario, its inputs or the tile size changed since the "
                                                 "run being resumed (") + b + "); run without --resume to start again");
                }
            } else {
                note("--resume: " + mpath.string() + " does not exist, starting from the first work unit");
            }
        } else {
            // A fresh start: the unit files of an earlier run are removed (their results would not be used).
            for (const auto& e : fs::directory_iterator(dir)) {
                const std::string name = e.path().filename().string();
                if (e.is_regular_file() && ((name.rfind("unit-", 0) == 0 && e.path().extension() == ".bin") ||
                                            (name.rfind("receivers-", 0) == 0 && e.path().extension() == ".csv") ||
                                            name == "manifest.json"))
                    fs::remove(e.path());
            }
            // And the tiles of an earlier run (another tile size would leave tiles the VRT does not name).
            std::error_code ec;
            if (fs::is_directory(out() / "tiles", ec))
                for (const auto& e : fs::directory_iterator(out() / "tiles")) {
                    const std::string name = e.path().filename().string();
                    if (e.is_regular_file() && (name.rfind("coverage_r", 0) == 0 || name.rfind("gnss_r", 0) == 0)) fs::remove(e.path());
                }
        }
        manifest = UnitManifest{};
        manifest.run_hash = hash;
        manifest.tile_cells = options.tile_cells;
        manifest.units = units.size();
        if (have_previous) {
            if (!previous.running.empty()) {
                std::string held;
                for (const auto& [u, r] : previous.running)
                    held += (held.empty() ? "" : ", ") + std::to_string(u) + " (rank " + std::to_string(r) + ")";
                // A report, not progress: said also with --quiet (a dead rank's units).
                std::cerr << "[umbra] the run being resumed stopped with work units " << held
                          << " unfinished: they are traced again" << std::endl;
            }
            for (const auto& [u, size] : previous.done) {
                std::error_code ec;
                const fs::path f = out() / unit_file_name(u);
                if (u < units.size() && fs::is_regular_file(f, ec) && fs::file_size(f, ec) == size) manifest.done[u] = size;
                else note("work unit " + std::to_string(u) + ": its file is missing or of another size, traced again");
            }
            resumed = manifest.done.size();
            std::cerr << "[umbra] --resume: " << resumed << " of " << units.size() << " work units done" << std::endl;
        }
        for (std::size_t u = 0; u < units.size(); ++u)
            if (!manifest.done.count(u)) queue.push_back(u);
        write_manifest();
    }

    /// Takes the next unit for `rank` (−1: none, or the job is stopping). Caller holds the mutex.
    long take_locked(int rank) {
        if (stop || queue.empty()) return -1;
        const std::size_t u = queue.front();
        queue.pop_front();
        manifest.running[u] = rank;
        write_manifest();
        return long(u);
    }

    /// Records unit u as done (its file committed by `rank`). Caller holds the mutex.
    void done_locked(std::size_t u, std::optional<std::string> bytes = std::nullopt) {
        queue_for_assembly(u, std::move(bytes));
        manifest.running.erase(u);
        std::error_code ec;
        manifest.done[u] = fs::file_size(out() / unit_file_name(u), ec);
        write_manifest();
        if (!options.quiet)
            std::cerr << "\r[umbra] work units done " << manifest.done.size() << "/" << units.size()
                      << (manifest.done.size() == units.size() ? "\n" : "") << std::flush;
    }

    // --- rank 0: the assembler thread -------------------------------------------------------------------------

    void queue_for_assembly(std::size_t u, std::optional<std::string> bytes) {
        if (!take) return;
        {
            std::lock_guard<std::mutex> lock(assemble_mutex);
            to_assemble.emplace_back(u, std::move(bytes));
        }
        assemble_cv.notify_one();
    }

    /// The assembler thread: the queued units until the queue is closed and empty. An error (a unit file that does
    /// not decode) is kept for the work phase's agreement point and stops the hand-out.
    void assemble_loop() {
        const double cpu0 = thread_cpu_s();
        struct Cpu {  // the thread's CPU, however it ends
            State* s;
            double cpu0;
            ~Cpu() { s->assemble_cpu_s = thread_cpu_s() - cpu0; }
        } cpu{this, cpu0};
        try {
            if (prelude) prelude();
            for (;;) {
                std::pair<std::size_t, std::optional<std::string>> job;
                {
                    std::unique_lock<std::mutex> lock(assemble_mutex);
                    assemble_cv.wait(lock, [this] { return assemble_closed || !to_assemble.empty(); });
                    if (to_assemble.empty()) return;
                    job = std::move(to_assemble.front());
                    to_assemble.pop_front();
                }
                const auto t = Clock::now();
                const fs::path f = out() / unit_file_name(job.first);
                take(job.second ? *job.second : read_file(f), f.string(), units[job.first]);
                ++assembled;
                assemble_s += seconds_since(t);
            }
        } catch (const InputError& e) {
            assemble_code = 2, assemble_error = std::string("error: ") + e.what();
        } catch (const std::exception& e) {
            assemble_code = 1, assemble_error = std::string("error: internal: ") + e.what();
        }
        std::lock_guard<std::mutex> lock(mutex);
        stop = true;  // only reached on an error: the loop returns above otherwise
    }

    // --- every rank: one unit, traced then written beside the next -----------------------------------------------
    //
    // A unit is traced on the rank's main thread (the tracer's threads), then written — its tile and receivers.csv
    // rows (tiled layout), its unit file — on a writer thread while the main thread traces the next unit; it is
    // reported done once its file is committed, with the rank's next request. So a rank holds at most two units'
    // results (run_memory, study_memory).

    /// Traces unit u; the closure returned writes its pieces and encodes its file's bytes. Empty when it failed
    /// (this rank's error set).
    Finish trace_unit(std::size_t u) {
        if (kill.rank == world.rank() && !kill.after && units_started == kill.units) std::raise(SIGKILL);
        const WorkUnit& unit = units[u];
        try {
            // Test hook: UMBRA_TEST_FAIL_UNIT=U makes work unit U fail as bad input would, on whichever rank has it.
            if (const char* f = std::getenv("UMBRA_TEST_FAIL_UNIT"); f && std::strtoul(f, nullptr, 10) == u)
                throw InputError("UMBRA_TEST_FAIL_UNIT", "failure injected into work unit " + std::to_string(u));
            const auto t_trace = Clock::now();
            Finish finish = compute(unit);
            trace_s += seconds_since(t_trace);
            ++units_started;
            return finish;
        } catch (const InputError& e) {
            fail_here(2, "error: " + std::string(e.what()) + " (work unit " + std::to_string(u) + ", " + unit.label() + ")");
        } catch (const std::exception& e) {
            fail_here(1, "error: internal: " + std::string(e.what()) + " (work unit " + std::to_string(u) + ", " + unit.label() + ")");
        }
        return {};
    }

    /// On the writer thread: unit u's pieces and file, committed; `keep` (rank 0) receives the file's bytes for the
    /// assembler. False (and this rank's error set) when it failed.
    bool write_unit(std::size_t u, const Finish& finish, std::optional<std::string>* keep) {
        const WorkUnit& unit = units[u];
        const double cpu0 = thread_cpu_s();
        const auto t_write = Clock::now();
        try {
            std::string bytes = finish();
            write_text_atomically((out() / unit_file_name(u)).string(), bytes);
            if (keep) *keep = std::move(bytes);
        } catch (const InputError& e) {
            fail_here(2, "error: " + std::string(e.what()) + " (work unit " + std::to_string(u) + ", " + unit.label() + ")");
            return false;
        } catch (const std::exception& e) {
            fail_here(1, "error: internal: " + std::string(e.what()) + " (work unit " + std::to_string(u) + ", " + unit.label() + ")");
            return false;
        }
        write_s += seconds_since(t_write);
        writer_cpu_s += thread_cpu_s() - cpu0;
        ++units_traced;
        if (kill.rank == world.rank() && kill.after && units_traced == kill.units) std::raise(SIGKILL);
        return true;
    }

    /// The unit being written while the next one is traced.
    struct InFlight {
        std::size_t unit = 0;
        std::optional<std::string> bytes;  // rank 0: the unit file's bytes, for the assembler
        std::future<bool> ok;
    };

    std::unique_ptr<InFlight> start_write(std::size_t u, Finish finish) {
        auto w = std::make_unique<InFlight>();
        w->unit = u;
        std::optional<std::string>* keep = is_root() && take ? &w->bytes : nullptr;
        w->ok = std::async(std::launch::async, [this, u, keep, finish = std::move(finish)] { return write_unit(u, finish, keep); });
        return w;
    }

    // --- the work phase ----------------------------------------------------------------------------------------

    /// Rank 0's own share: units from the queue until it is empty or the job stops.
    void root_loop() {
        std::unique_ptr<InFlight> writing;
        auto settle = [&] {  // the unit written beside the last trace: done, or the job stops
            if (!writing) return;
            const bool ok = writing->ok.get();
            std::lock_guard<std::mutex> lock(mutex);
            if (ok) done_locked(writing->unit, std::move(writing->bytes));
            else stop = true;
            writing.reset();
        };
        for (;;) {
            long u;
            {
                std::lock_guard<std::mutex> lock(mutex);
                u = take_locked(0);
            }
            if (u < 0) break;
            Finish finish = trace_unit(std::size_t(u));
            settle();
            if (!finish) {
                std::lock_guard<std::mutex> lock(mutex);
                stop = true;
                break;
            }
            writing = start_write(std::size_t(u), std::move(finish));
        }
        settle();
    }

    /// Rank 0's coordinator: answers the workers' requests ("ASK FAILED K u1 … uK": the units committed since the
    /// last one, and whether the worker wants another) until each has sent its last (ASK 0).
    void coordinate() {
        int active = world.size() - 1;
        while (active > 0) {
            int from = -1;
            if (!world.probe(kTagRequest, from)) {
                std::this_thread::sleep_for(std::chrono::milliseconds(1));
                continue;
            }
            std::istringstream msg(world.recv(from, kTagRequest));
            int ask = 0, failed = 0;
            std::size_t k = 0;
            msg >> ask >> failed >> k;
            long next = -1;
            {
                std::lock_guard<std::mutex> lock(mutex);
                for (std::size_t i = 0; i < k; ++i) {
                    std::size_t done = 0;
                    if (msg >> done && done < units.size()) done_locked(done);
                }
                if (failed) stop = true;
                if (ask) next = take_locked(from);
            }
            if (ask) world.send(from, kTagAssign, std::to_string(next));
            else --active;
        }
    }

    /// The side job (scene.glb) of the last rank of several, on a thread beside its units; false when it failed.
    bool side_job_body() {
        const auto t = Clock::now();
        const double cpu0 = thread_cpu_s();
        bool ok = false;
        try {
            side_job();
            ok = side_job_done = true;
        } catch (const InputError& e) {
            fail_here(2, std::string("error: ") + e.what());
        } catch (const std::exception& e) {
            fail_here(1, std::string("error: internal: ") + e.what());
        }
        side_job_s = seconds_since(t);
        writer_cpu_s_side = thread_cpu_s() - cpu0;
        return ok;
    }

    void worker_loop() {
        std::future<bool> side;
        if (side_job && world.size() >= 2 && world.rank() == world.size() - 1)
            side = std::async(std::launch::async, [this] { return side_job_body(); });
        std::unique_ptr<InFlight> writing;
        std::vector<std::size_t> done;  // committed since the last request
        bool failed = false;
        auto settle = [&] {
            if (!writing) return;
            if (writing->ok.get()) done.push_back(writing->unit);
            else failed = true;
            writing.reset();
        };
        auto check_side = [&](bool wait) {  // a failed side job stops the job at the next request
            if (side.valid() && (wait || side.wait_for(std::chrono::seconds(0)) == std::future_status::ready))
                failed = !side.get() || failed;
        };
        auto request = [&](bool ask) {
            std::string msg = std::string(ask ? "1 " : "0 ") + (failed ? "1 " : "0 ") + std::to_string(done.size());
            for (std::size_t d : done) msg += " " + std::to_string(d);
            done.clear();
            world.send(0, kTagRequest, msg);
        };
        for (;;) {
            check_side(false);
            request(true);
            const auto t_wait = Clock::now();
            const long u = std::stol(world.recv(0, kTagAssign));
            wait_s += seconds_since(t_wait);
            if (u < 0) break;
            Finish finish = trace_unit(std::size_t(u));
            settle();
            if (!finish) {
                failed = true;  // said with the next request; rank 0 then hands out no more
                continue;
            }
            writing = start_write(std::size_t(u), std::move(finish));
        }
        settle();
        check_side(true);
        request(false);
    }

    void work() {
        const auto t_work = Clock::now();
        const double cpu0 = process_cpu_s();
        if (world.size() == 1) {
            root_loop();
        } else if (is_root()) {
            if (world.serialized_threads()) {
                std::exception_ptr coordinator_error;
                std::thread coordinator([this, &coordinator_error] {
                    try {
                        coordinate();
                    } catch (...) {
                        coordinator_error = std::current_exception();
                    }
                });
                root_loop();
                coordinator.join();
                if (coordinator_error) std::rethrow_exception(coordinator_error);
            } else {
                coordinate();
            }
        } else {
            worker_loop();
        }
        work_wall_s = seconds_since(t_work);
        work_cpu_s = process_cpu_s() - cpu0;
    }

    std::string figures_json() const {
        nlohmann::ordered_json j;
        j["rank"] = world.rank();
        j["host"] = world.host();
        j["pid"] = long(getpid());
        j["units"] = units_traced;
        j["receivers"] = receivers_traced;
        j["setup_s"] = setup_s;
        j["trace_s"] = trace_s;
        j["trace_cpu_s"] = trace_cpu_s;
        j["work_cpu_s"] = work_cpu_s;      // the whole work phase, every thread of the rank
        j["writer_cpu_s"] = writer_cpu_s;  // writing the units beside the tracing
        if (options.halo_scenes) {
            j["halo_build_s"] = halo_build_s;      // cutting and building its units' halo scenes (in trace_s)
            j["halo_triangles"] = halo_triangles;  // their triangles, summed over its units
            j["halo_m_max"] = halo_m_max;
        }
        j["write_s"] = write_s;
        j["pieces_s"] = pieces_s;
        j["side_job_s"] = side_job_s;
        j["wait_s"] = wait_s;
        j["peak_rss_mib"] = mpi::peak_rss_bytes() / (1024.0 * 1024.0);
        return j.dump();
    }

    /// Rank 0, after C2: every unit was handed to `take` (assemble_loop); the manifest then says the run is complete.
    void assembled_all() {
        UMBRA_CHECK(assembled == units.size(), "the assembler did not read back every work unit");
        manifest.running.clear();
        manifest.complete = true;
        write_manifest();
    }

    // --- the hooks ---------------------------------------------------------------------------------------------

    /// The work phase of either kind of run, on every rank: the units of `receivers` (C1), each computed by
    /// `compute_unit` into its file, the figures gathered (C2). On rank 0 each unit's bytes are handed to `take_unit`
    /// on the assembler thread as soon as the unit is done (after `prelude`), so that only the last units' read-back
    /// is left when the work phase ends. True on rank 0 (every unit taken), false on the others. Throws JobStopped
    /// when a rank failed.
    bool run_units(const ReceiverSet& receivers, const RankMemory& memory,
                   std::function<Finish(const WorkUnit&)> compute_unit, Take take_unit,
                   std::function<void()> prelude_fn = {}) {
        setup_s = seconds_since(t0);
        bool ok = true;
        try {
            if (!refused.empty()) throw InputError("--halo-scenes", refused);
            rank_memory = memory;
            if (options.max_memory_per_rank_bytes > 0)  // the same estimate, so the same tile size, on every rank
                options.tile_cells = fit_tile_cells(options.tile_cells, options.tile_cells_given,
                                                    options.max_memory_per_rank_bytes, memory, "--max-memory-per-rank");
            units = make_work_units(receivers, options.tile_cells);
            anchors = anchor_receivers(receivers.positions);
            tiled = !options.single_layout && tile_unit_count(units) > 1;
            // The layout is part of the run: a unit done in one layout has no tile pieces for the other.
            hash = run_hash(read_file(options.scenario_path) + (tiled ? "\n#layout tiles" : ""), options.tile_cells, receivers);
            compute = std::move(compute_unit);
            if (is_root()) prepare_units();
        } catch (const InputError& e) {
            fail_here(2, std::string("error: ") + e.what());
            ok = false;
        } catch (const std::exception& e) {
            fail_here(1, std::string("error: internal: ") + e.what());
            ok = false;
        }
        ok = world.all_ok(ok);  // C1
        c1 = true;
        if (!ok) {
            c2 = true;  // every rank skips C2 when C1 fails (also a rank that failed before reaching C1: finish)
            throw JobStopped();
        }
        std::thread assembler;
        if (is_root()) {
            take = std::move(take_unit);
            prelude = std::move(prelude_fn);
            for (const auto& [u, size] : manifest.done) to_assemble.emplace_back(u, std::nullopt);  // resumed units
            assembler = std::thread([this] { assemble_loop(); });
        }
        try {
            work();
        } catch (const std::exception& e) {
            fail_here(1, std::string("error: internal: ") + e.what());
        }
        if (assembler.joinable()) {
            const auto t_tail = Clock::now();
            {
                std::lock_guard<std::mutex> lock(assemble_mutex);
                assemble_closed = true;
            }
            assemble_cv.notify_one();
            assembler.join();
            assemble_tail_s = seconds_since(t_tail);
            if (!assemble_error.empty()) fail_here(assemble_code, assemble_error);
        }
        trace_cpu_s = work_cpu_s - writer_cpu_s - writer_cpu_s_side - assemble_cpu_s;
        const std::vector<std::string> figures = world.gather(figures_json());  // C2
        ok = world.all_ok(error.empty());
        c2 = true;
        if (is_root()) rank_figures = figures;
        if (!ok) throw JobStopped();
        if (is_root()) assembled_all();
        return is_root();
    }

    std::optional<std::vector<raytrace::ReceiverResult>> trace(const TraceRequest& req) {
        kind = "run";
        if (options.halo_scenes)
            refused = "only a line-of-sight constellation study is traced against halo scenes (a coverage run's paths "
                      "reach the transmitter and reflect: docs/cluster.md, \"Memory\")";
        if (req.built) side_job = [this, &req] { write_scene_glb((out() / "scene.glb").string(), req.built->joined.mesh); };
        const std::size_t n = req.receivers.positions.size();
        std::vector<raytrace::ReceiverResult> results;  // rank 0: every receiver's, filled by the assembler thread
        std::vector<char> seen;
        if (is_root()) results.resize(n), seen.assign(n, 0);
        const bool root = run_units(
            req.receivers, run_memory(req),
            [this, &req](const WorkUnit& unit) -> Finish {
                auto r = std::make_shared<std::vector<raytrace::ReceiverResult>>(
                    raytrace::trace(req.scene, req.source, unit_trace_positions(unit, req.receivers.positions, anchors), req.options));
                r->resize(unit.receivers.size());  // the anchors' results are not this unit's
                receivers_traced += unit.receivers.size();
                return [this, &req, &unit, r] {
                    if (tiled) write_pieces(req, unit, *r);
                    return encode_unit_results(hash, unit, *r);
                };
            },
            [this, &results, &seen](const std::string& bytes, const std::string& file, const WorkUnit& u) {
                decode_unit_results(bytes, file, hash, u, results);
                for (std::size_t i : u.receivers) seen[i] = 1;
            },
            [this, &req] { halo = halo_report(req, units); });
        if (!root) return std::nullopt;
        UMBRA_CHECK(std::count(seen.begin(), seen.end(), 1) == std::ptrdiff_t(n), "the work units do not cover every receiver");
        return results;
    }

    /// The tiled layout's pieces of unit `unit`, before its unit file (which commits them: a unit whose file exists
    /// has its pieces): its tile of coverage.tif (the same bands, from its receivers alone: every band is per cell)
    /// and its rows of receivers.csv, each written atomically.
    void write_pieces(const TraceRequest& req, const WorkUnit& unit, const std::vector<raytrace::ReceiverResult>& results) {
        UMBRA_CHECK(req.scenario && req.built, "a tiled run needs the scenario and the scene");
        const auto t = Clock::now();
        const ReceiverSet& all = req.receivers;
        if (unit.tile_row >= 0) {
            ReceiverSet tile;
            tile.coverage = all.coverage.cells_only();
            tile.coverage.cols = unit.cols, tile.coverage.rows = unit.rows;
            tile.coverage.origin_x = all.coverage.origin_x + unit.col0 * all.coverage.spacing_m;
            tile.coverage.origin_y = all.coverage.origin_y - unit.row0 * all.coverage.spacing_m;
            const std::int64_t cols = all.coverage.cols;
            for (std::size_t i : unit.receivers) {
                tile.positions.push_back(all.positions[i]);
                tile.names.push_back(all.names[i]);
                const std::int64_t row = all.cell[i] / cols - unit.row0, col = all.cell[i] % cols - unit.col0;
                tile.cell.push_back(row * unit.cols + col);
                if (!all.indoor.empty()) tile.indoor.push_back(all.indoor[i]);
            }
            internal::fill_coverage_bands(*req.scenario, req.scene, tile, results, req.source, req.options);
            fs::create_directories(out() / "tiles");
            write_coverage_geotiff((out() / tile_file_name("coverage", unit)).string(), tile.coverage,
                                   req.built->grid.crs_wkt);
        }
        write_text_atomically((out() / csv_piece_name(unit.id)).string(),
                              internal::receivers_csv_rows(all, results, &unit.receivers, req.built->origin, req.source));
        pieces_s += seconds_since(t);
    }

    /// receivers.csv from the units' pieces (rank 0, tiled layout): the header, then every receiver's row in the
    /// whole set's order — the rows of one process, byte for byte (each piece holds its unit's rows in its order).
    void join_receivers_csv(const std::string& path) {
        const auto t = Clock::now();
        std::size_t n = 0;
        for (const WorkUnit& u : units) n += u.receivers.size();
        std::vector<std::string> pieces(units.size());
        std::vector<std::pair<const char*, std::size_t>> row(n, {nullptr, 0});
        std::size_t bytes = 0;
        for (const WorkUnit& u : units) {
            const fs::path f = out() / csv_piece_name(u.id);
            pieces[u.id] = read_file(f);
            const std::string& p = pieces[u.id];
            std::size_t at = 0;
            for (std::size_t i : u.receivers) {
                const std::size_t nl = p.find('\n', at);
                if (nl == std::string::npos || i >= n) throw InputError(f.string(), "fewer rows than the unit's receivers");
                row[i] = {p.data() + at, nl + 1 - at};
                at = nl + 1;
            }
            if (at != p.size()) throw InputError(f.string(), "more rows than the unit's receivers");
            bytes += p.size();
        }
        std::string csv = internal::receivers_csv_header();
        csv.reserve(csv.size() + bytes);
        for (const auto& [text, size] : row) {
            UMBRA_CHECK(text != nullptr, "a receiver without a row in receivers.csv's pieces");
            csv.append(text, size);
        }
        write_text_atomically(path, csv);
        join_s = seconds_since(t);
    }

    /// A constellation study (internal/distributed_study.hpp): each unit's receivers over every epoch.
    bool trace_study(const internal::StudyTraceRequest& req, internal::StudyTally& whole) {
        kind = "study";
        const bool traced = !internal::los_only(req.scenario.trace);
        if (options.halo_scenes && traced)
            refused = "only a line-of-sight constellation study is traced against halo scenes (this study traces "
                      "reflections: [trace] los_only or no mechanisms; docs/cluster.md, \"Memory\")";
        // --halo-scenes: the highest vertex and the lowest tan(elevation) of the satellites, in the local frame.
        double z_top = -1e300, tan_el_min = 1e300;
        if (options.halo_scenes && !traced) {
            for (const Vec3& v : req.scene.joined.mesh.vertices) z_top = std::max(z_top, v.z);
            for (const auto& epoch : req.sky.visible)
                for (const internal::Visible& v : epoch)
                    tan_el_min = std::min(tan_el_min, v.direction.z / std::hypot(v.direction.x, v.direction.y));
        }
        const bool cut = options.halo_scenes && !traced && tan_el_min > 1e-9 && tan_el_min < 1e300 &&
                         !req.scene.joined.mesh.vertices.empty();
        const std::size_t n = req.receivers.set.positions.size();
        whole = internal::StudyTally{};
        std::vector<char> seen(is_root() ? n : 0, 0);
        internal::StudyUnitBounds bounds;
        bounds.epochs = req.sky.epochs.size();
        bounds.series = &req.receivers.series;
        bounds.satellites = 0;
        for (const auto& visible : req.sky.visible)
            for (const internal::Visible& v : visible) bounds.satellites = std::max(bounds.satellites, v.sat + 1);
        // The tally's columns are per receiver (each unit's disjoint); the work counters and timings are sums.
        const bool root = run_units(
            req.receivers.set, study_memory(req),
            [this, &req, traced, cut, z_top, tan_el_min](const WorkUnit& unit) -> Finish {
                // Traced studies: the anchors keep the tracer's candidate grids those of the whole set
                // (work_units.hpp); line-of-sight sweeps cast one ray per receiver and need none.
                const internal::StudyReceivers sub =
                    internal::unit_study_receivers(req.receivers, unit, traced ? anchors : std::vector<std::size_t>{});
                internal::StageLog log(true);
                std::unique_ptr<HaloScene> halo_cut;
                if (cut) {
                    const auto t_halo = Clock::now();
                    halo_cut = halo_scene(req.scene, req.receivers.set.positions, unit, z_top, tan_el_min);
                    halo_build_s += seconds_since(t_halo);
                    halo_triangles += halo_cut->triangles;
                    halo_m_max = std::max(halo_m_max, halo_cut->halo_m);
                }
                auto t = std::make_shared<internal::StudyTally>(internal::trace_epochs(
                    req.scenario, halo_cut ? halo_cut->scene : req.scene, sub, req.sky, req.source, log));
                receivers_traced += unit.receivers.size();
                return [this, &unit, t] { return internal::encode_study_unit(hash, unit, *t); };
            },
            [this, &whole, &seen, &bounds, n](const std::string& bytes, const std::string& file, const WorkUnit& u) {
                internal::decode_study_unit(bytes, file, hash, u, n, whole, bounds);
                for (std::size_t i : u.receivers) seen[i] = 1;
            });
        if (!root) return false;
        UMBRA_CHECK(std::count(seen.begin(), seen.end(), 1) == std::ptrdiff_t(n), "the work units do not cover every receiver");
        // The work counters of the whole set, as one process counts them: every receiver once per satellite-epoch,
        // and its line-of-sight satellites (the anchors' extra work is not counted).
        whole.evaluations = std::uint64_t(n) * std::uint64_t(req.sky.visible_total);
        whole.los_evaluations = 0;
        for (std::uint32_t l : whole.los) whole.los_evaluations += l;
        return true;
    }

    /// The tiled layout's outputs once the whole grid `g` is known (its bands: the VRT's): a run's tiles (written by
    /// the ranks) and their VRT coverage_tiles.vrt; a study's tiles of `g` (gnss.tif's) and gnss_tiles.vrt, written
    /// here. Then the unit files, their pieces and their manifest (so that the folder's manifest.json names them).
    std::vector<std::string> more_outputs(const geo::RasterGrid& g, const std::string& crs_wkt) {
        std::vector<std::string> written;
        if (tiled && g.cols > 0 && !g.bands.empty()) {
            const std::string prefix = kind == "study" ? "gnss" : "coverage";
            fs::create_directories(out() / "tiles");
            std::vector<std::pair<const WorkUnit*, std::string>> tiles;
            for (const WorkUnit& u : units) {
                if (u.tile_row < 0) continue;
                const std::string name = tile_file_name(prefix, u);
                if (kind == "study") {
                    for (const std::string& f : geo::write_geotiff((out() / name).string(), tile_of(g, u), crs_wkt)) written.push_back(f);
                } else {
                    written.push_back((out() / name).string());
                    std::error_code ec;
                    if (fs::exists(out() / (name + ".aux.xml"), ec)) written.push_back((out() / (name + ".aux.xml")).string());
                }
                tiles.push_back({&u, name});
            }
            const std::string vrt_path = (out() / (prefix + "_tiles.vrt")).string();
            write_text_atomically(vrt_path, tiles_vrt(g, crs_wkt, tiles));
            written.push_back(vrt_path);
        }
        for (const WorkUnit& u : units) {
            written.push_back((out() / unit_file_name(u.id)).string());
            if (tiled && kind == "run") written.push_back((out() / csv_piece_name(u.id)).string());
        }
        written.push_back((out() / "units" / "manifest.json").string());
        return written;
    }

    std::string summary_section() const {
        nlohmann::ordered_json j;
        j["kind"] = kind;
        j["ranks"] = world.size();
        j["mpi"] = mpi::version_line();
        j["tile_cells"] = options.tile_cells;
        j["layout"] = tiled ? "tiles" : "single";
        j["max_memory_per_rank_mib"] = options.max_memory_per_rank_bytes / (1024.0 * 1024.0);
        j["memory_estimate_mib"] = {{"fixed", rank_memory.fixed_bytes / (1024.0 * 1024.0)},
                                    {"per_unit_receiver_bytes", rank_memory.per_unit_receiver_bytes},
                                    {"root", rank_memory.root_bytes / (1024.0 * 1024.0)}};
        j["tiles"] = tile_unit_count(units);
        j["work_units"] = units.size();
        j["work_units_resumed"] = resumed;
        j["scene_per_rank"] = "the whole scene; the certificate on rank 0 only, on a thread beside its units (docs/cluster.md)";
        j["work_wall_s"] = work_wall_s;
        j["assemble_s"] = assemble_s;            // reading the units back, on a thread beside the work phase
        j["assemble_tail_s"] = assemble_tail_s;  // of which left after the work phase (serial)
        j["join_receivers_csv_s"] = join_s;
        nlohmann::ordered_json per_rank = nlohmann::ordered_json::array();
        double max_busy = 0, sum_busy = 0, max_rss = 0;
        for (const std::string& f : rank_figures) {
            auto r = nlohmann::ordered_json::parse(f);
            const double busy = r["trace_s"].get<double>() + r["write_s"].get<double>();
            max_busy = std::max(max_busy, busy), sum_busy += busy;
            max_rss = std::max(max_rss, r["peak_rss_mib"].get<double>());
            per_rank.push_back(r);
        }
        j["per_rank"] = per_rank;
        // Load imbalance: the busiest rank's tracing + writing time over the mean (1 = perfectly balanced).
        const double mean_busy = rank_figures.empty() ? 0 : sum_busy / double(rank_figures.size());
        j["load_imbalance"] = mean_busy > 0 ? max_busy / mean_busy : 1.0;
        j["max_peak_rss_mib"] = max_rss;
        j["halo"] = halo;
        j["halo_scenes"] = options.halo_scenes;
        return j.dump();
    }
};

DistributedRun::DistributedRun(const mpi::World& world, DistributedOptions options)
    : m(std::make_unique<State>(world, std::move(options))) {
    if (m->options.tile_cells < 1)
        throw InputError("--tile-size", std::to_string(m->options.tile_cells) + " is not a tile size (at least 1 cell)");
}

DistributedRun::~DistributedRun() = default;

DistributedHooks DistributedRun::hooks() {
    DistributedHooks h;
    h.writes_outputs = m->is_root();
    State* s = m.get();
    h.trace = [s](const TraceRequest& req) { return s->trace(req); };
    h.trace_study = [s](const internal::StudyTraceRequest& req, internal::StudyTally& whole) { return s->trace_study(req, whole); };
    h.more_outputs = [s](const geo::RasterGrid& g, const std::string& crs) { return s->more_outputs(g, crs); };
    h.tiled_layout = [s] { return s->tiled; };
    h.join_receivers_csv = [s](const std::string& path) { s->join_receivers_csv(path); };
    h.scene_glb_written = [s] { return s->kind == "run" && s->world.size() > 1; };
    h.summary_section = [s] { return s->summary_section(); };
    return h;
}

int DistributedRun::finish(int code, const std::string& message) {
    State& s = *m;
    UMBRA_CHECK(!s.finished, "DistributedRun::finish called twice");
    s.finished = true;
    if (!message.empty()) s.fail_here(code, message);
    if (s.code == 0) s.code = code;
    // Catch up with the agreement points this rank did not reach (it failed before them): the others wait there.
    if (!s.c1) {
        s.world.all_ok(false);
    } else if (!s.c2) {
        s.world.gather(s.figures_json());
        s.world.all_ok(false);
    }
    // C3: the lowest rank with an error speaks for the job; without one, the largest status (e.g. 3, a failed
    // certificate on rank 0).
    const std::string mine = std::to_string(s.code) + "\n" + s.error;
    const std::vector<std::string> all = s.world.gather(mine);
    std::string verdict = "0";
    if (s.is_root()) {
        int status = 0, speaker = -1;
        std::string text;
        for (std::size_t r = 0; r < all.size(); ++r) {
            const auto nl = all[r].find('\n');
            const int c = std::atoi(all[r].substr(0, nl).c_str());
            const std::string e = nl == std::string::npos ? "" : all[r].substr(nl + 1);
            if (speaker < 0 && !e.empty()) speaker = int(r), text = e, status = c;
            if (speaker < 0) status = std::max(status, c);
        }
        if (speaker >= 0) {
            if (speaker > 0 && text.rfind("error: ", 0) == 0)
                text = "error: rank " + std::to_string(speaker) + ": " + text.substr(7);
            std::cerr << text << "\n";
            if (status == 0) status = 1;
        }
        verdict = std::to_string(status);
    }
    return std::atoi(s.world.broadcast(verdict).c_str());
}

}  // namespace umbra::scenarios
