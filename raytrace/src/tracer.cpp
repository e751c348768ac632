// Tracing, the driver of the stages (tracer.hpp "Stages"), and the candidate generators of line of sight and
// first-order specular reflections (image method). Per block of 16 receivers: packet rays (LOS by
// RayScene::line_of_sight16, first reflection guess) → exact specular points (double) → ray checks of both legs →
// PathGeometry records; then per receiver the field stage (field.cpp) and the accumulation stage (accumulate.cpp).
// trace_coverage with LOS only: one coherent line_of_sight16 packet per block, gains straight into flat arrays.
#include "umbra/raytrace/tracer.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <thread>
#include <ctime>
#include <cstdio>
#include <cstdlib>

#include "internal/context.hpp"
#include "internal/scattering_patches.hpp"
#include "internal/diffraction_series.hpp"
#include "internal/horizontal.hpp"
#include "internal/terrain_profile.hpp"
#include "internal/steep_index.hpp"
#include "internal/transmission.hpp"
#include "umbra/raytrace/field.hpp"
#include "umbra/raytrace/path_geometry.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/parallel.hpp"

namespace umbra::raytrace {
namespace {

constexpr double kSteepNormalZ = 0.5;        // |n_z| below this: a "wall" (steep), else terrain/roof (gentle)
constexpr int kMaxSpecularIterations = 4;    // rays cast by the gentle-surface fixed-point search
constexpr int kBlock = 16;                   // receivers per block = Embree packet width
constexpr double kInf = std::numeric_limits<double>::infinity();

using internal::Complex;
using internal::Context;
using Setup = internal::Context;

struct Triangle {
    Vec3 a, b, c, n;
};

Triangle triangle_of(const RayScene& scene, std::uint32_t t) {
    const auto& m = scene.mesh();
    const auto& tri = m.triangles[t];
    return {m.vertices[tri[0]], m.vertices[tri[1]], m.vertices[tri[2]], scene.triangle_normal(t)};
}

using internal::inside_triangle;

/// Is the leg from a reflection point (offset off the surface along n) to the source free?
bool source_leg_free(const Setup& s, const Vec3& spec, const Vec3& n) {
    const Vec3 origin = spec + n * surface_offset_m(spec);
    if (s.plane) return !s.scene.occluded(origin, s.u, 0.0, kInf);
    const Vec3 d = s.source.position - origin;
    const double len = norm(d);
    const double stop = len - surface_offset_m(s.source.position);
    if (stop <= 0) return true;
    return !s.scene.occluded(origin, d / len, 0.0, stop);
}

/// The geometry of a reflection off triangle t at `spec` (both legs already checked).
void add_reflection(const Setup& s, const Vec3& rx, const Vec3& spec, std::uint32_t t, const Vec3& n,
                    std::vector<PathGeometry>& out) {
    const Vec3 k_in = s.plane ? s.k_i : normalized(spec - s.source.position);
    const Vec3 to_rx = rx - spec;
    const double leg2 = norm(to_rx);
    const Vec3 k_out = to_rx / leg2;
    PathGeometry& g = out.emplace_back();
    g.type = PathType::reflection;
    internal::add_reflection_interaction(g, s.scene, spec, t, k_in, k_out, n);
    g.length_m = (s.plane ? s.source.range_m - dot(s.u, spec) : norm(spec - s.source.position)) + leg2;
    g.direct_length_m = internal::direct_length(s, rx);
    g.departure = k_in;
    g.arrival = k_out;
}

/// Specular point on the plane of triangle T for the receiver; false when the plane does not face both ends.
bool specular_on_plane(const Setup& s, const Triangle& T, const Vec3& rx, Vec3& spec, Vec3& dir) {
    const double h_rx = dot(T.n, rx - T.a);
    if (h_rx <= 0) return false;
    if (s.plane) {
        if (dot(T.n, s.u) <= 1e-9) return false;
        const Vec3 k_r = s.k_i - 2.0 * dot(s.k_i, T.n) * T.n;
        const double t = h_rx / dot(T.n, k_r);   // back-trace from the receiver along −k_r to the plane
        spec = rx - t * k_r;
        dir = -k_r;
    } else {
        const double h_src = dot(T.n, s.source.position - T.a);
        if (h_src <= 0) return false;
        const Vec3 image = s.source.position - 2.0 * h_src * T.n;
        const double f = h_src / (h_src + h_rx);  // image → receiver segment crosses the plane here
        spec = image + f * (rx - image);
        dir = normalized(spec - rx);
    }
    return true;
}

/// Gentle surfaces (terrain, roofs): fixed-point search from the receiver. `first` is the hit of the first guess
/// ray (plane wave: the mirror direction for flat ground, `first_dir`; point source: straight down).
void gentle_reflection(const Setup& s, const Vec3& rx, const Hit& first, const Vec3* first_dir,
                       std::vector<PathGeometry>& out) {
    Hit h = first;
    Vec3 cast_dir = first_dir ? *first_dir : Vec3{0, 0, -1};
    bool cast_is_specular_guess = first_dir != nullptr;
    const double eps = surface_offset_m(rx);
    for (int cast = 1;; ++cast) {
        if (!h.hit) return;
        const Triangle T = triangle_of(s.scene, h.triangle);
        if (std::abs(T.n.z) < kSteepNormalZ) return;    // a wall is in the way (handled by the steep search)
        Vec3 spec, dir;
        if (!specular_on_plane(s, T, rx, spec, dir)) return;
        if (internal::horizontally_beyond(spec, rx, s.options.max_reflection_distance_m)) return;
        const double leg = norm(spec - rx);
        // Converged: the ray just cast along `cast_dir` hit T first, and T's plane puts the specular point on
        // that same ray (within 1e-7 rad).
        if (cast_is_specular_guess && norm(dir - cast_dir) < 1e-7) {
            if (!inside_triangle(T.a, T.b, T.c, spec, 1e-6)) return;
            if (std::abs(h.distance - leg) > 1e-3 * leg + 10 * eps) return;
            if (!source_leg_free(s, spec, T.n)) return;
            add_reflection(s, rx, spec, h.triangle, T.n, out);
            return;
        }
        if (cast >= kMaxSpecularIterations) return;
        h = s.scene.intersect(rx, dir, eps, kInf);
        cast_dir = dir;
        cast_is_specular_guess = true;
    }
}

struct WallCandidate {
    std::uint32_t ordinal;
    Vec3 spec;
};

/// Steep surfaces (walls): exact specular points of the indexed candidates, de-duplicated on shared edges,
/// then both legs checked.
void wall_reflections(const Setup& s, const Vec3& rx, std::vector<WallCandidate>& scratch,
                      std::vector<PathGeometry>& out) {
    const std::uint32_t* end = nullptr;
    const std::uint32_t* it = s.steep->begin(rx, end);
    if (!it) return;
    const auto& tris = s.steep->triangles();
    scratch.clear();
    for (; it != end; ++it) {
        const internal::SteepTriangle& w = tris[*it];
        const double h_rx = dot(w.n, rx - w.a);
        if (h_rx <= 0) continue;
        Vec3 spec;
        if (s.plane) {
            spec = rx - (h_rx / dot(w.n, w.k_r)) * w.k_r;
        } else {
            const double h_src = dot(w.n, s.source.position - w.a);
            spec = w.k_r + (h_src / (h_src + h_rx)) * (rx - w.k_r);
        }
        if (internal::horizontally_beyond(spec, rx, s.options.max_reflection_distance_m)) continue;
        if (!inside_triangle(w.a, w.b, w.c, spec, 1e-9)) continue;
        scratch.push_back({*it, spec});
    }
    // Shared edges: the same specular point found in two coplanar triangles counts once (lowest ordinal kept;
    // candidates are in ordinal order).
    for (std::size_t i = 0; i < scratch.size(); ++i) {
        bool duplicate = false;
        for (std::size_t j = 0; j < i && !duplicate; ++j)
            duplicate = norm(scratch[i].spec - scratch[j].spec) < 1e-6 * (1.0 + norm(scratch[i].spec - rx)) &&
                        dot(tris[scratch[i].ordinal].n, tris[scratch[j].ordinal].n) > 1 - 1e-9;
        if (duplicate) continue;
        const internal::SteepTriangle& w = tris[scratch[i].ordinal];
        const Vec3 spec = scratch[i].spec;
        const Vec3 d = spec - rx;
        const double leg = norm(d);
        const double eps = surface_offset_m(spec);
        if (leg <= eps) continue;
        // Receiver leg: the first hit towards the specular point must be the wall itself (or nothing before it).
        const Hit h = s.scene.intersect(rx, d / leg, surface_offset_m(rx), leg + 10 * eps);
        bool legs_free = true;
        if (h.hit && h.triangle != w.triangle && h.distance < leg - 10 * eps) {
            const Vec3 hn = s.scene.triangle_normal(h.triangle);
            const Triangle T = triangle_of(s.scene, h.triangle);
            const bool coplanar = dot(hn, w.n) > 1 - 1e-9 && std::abs(dot(w.n, T.a - w.a)) < 10 * eps;
            legs_free = coplanar;
        }
        if (!legs_free || !source_leg_free(s, spec, w.n)) {
            // Transmission: the blocked legs walked through walls (R-T, T-R).
            if (s.transmission && s.transmission->with_reflection)
                internal::reflection_through_walls(s, rx, spec, w.triangle, w.n, out);
            continue;
        }
        add_reflection(s, rx, spec, w.triangle, w.n, out);
    }
}

/// Field and accumulation stages of one receiver: every geometry of `geoms` becomes a path, in order.
/// The path records of an earlier call into the same results are overwritten in place (FieldStage::evaluate sets
/// every member), so that their interaction lists keep their storage: no allocation per path and call.
void finish(const Setup& s, const std::vector<PathGeometry>& geoms, ReceiverResult& r) {
    if (r.paths.size() > geoms.size()) r.paths.resize(geoms.size());
    r.paths.reserve(geoms.size());
    for (std::size_t k = 0; k < geoms.size(); ++k)
        s.field->evaluate(geoms[k], k < r.paths.size() ? r.paths[k] : r.paths.emplace_back());
    accumulate(s.source, s.options.keep_paths, r);
}

/// Per-worker buffers of the stages.
struct Scratch {
    std::vector<WallCandidate> walls;
    std::vector<PathGeometry> geoms;   // the candidate stage's output for one receiver
};

// UMBRA_TRACE_STATS: thread CPU time of each per-receiver stage, summed over the receivers (printed by trace()).
enum Stage { kStageReflections, kStageDiffraction, kStageTransmission, kStageScattering, kStageDoubleDiffraction,
             kStageProfile, kStageField, kStageCount };
std::atomic<long long> g_stage_ns[kStageCount];
const bool g_stage_stats = std::getenv("UMBRA_TRACE_STATS") != nullptr;
long long thread_cpu_ns() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return static_cast<long long>(t.tv_sec) * 1000000000LL + t.tv_nsec;
}
/// Adds the thread CPU time since `t` to stage `k` and restarts `t` (no-op without UMBRA_TRACE_STATS).
void stage_lap(long long& t, int k) {
    if (!g_stage_stats) return;
    const long long now = thread_cpu_ns();
    g_stage_ns[k].fetch_add(now - t, std::memory_order_relaxed);
    t = now;
}

/// One block of up to 16 consecutive receivers (fixed partition: results do not depend on the thread count).
void trace_block(const Setup& s, const std::vector<Vec3>& receivers, std::size_t first, int count,
                 std::vector<ReceiverResult>& results, Scratch& scratch) {
    Vec3 org[kBlock], dir[kBlock];
    double t_min[kBlock] = {}, t_max[kBlock] = {}, los_len[kBlock] = {};
    for (int i = 0; i < count; ++i) {
        // Reused storage: start from a fresh result; the path records are overwritten by finish (or cleared below).
        ReceiverResult& r = results[first + i];
        r.los = false;
        r.path_gain_db = r.power_dbm = r.cross_path_gain_db = no_path_db;
        r.rms_delay_spread_s = 0;
        r.strongest_path = -1;
        r.n_paths = 0;
        r.diffuse_path_gain_db = r.diffuse_cross_path_gain_db = no_path_db;
    }
    // Candidates, LOS: one coherent packet (RayScene::line_of_sight16: from rx + ε·dir towards the source).
    for (int i = 0; i < count; ++i) {
        const Vec3& rx = receivers[first + i];
        if (s.plane) {
            dir[i] = s.u;
            los_len[i] = kInf;
        } else {
            const Vec3 d = s.source.position - rx;
            los_len[i] = norm(d);
            dir[i] = los_len[i] > 0 ? d / los_len[i] : Vec3{0, 0, 1};
        }
    }
    std::uint8_t free[kBlock];
    s.scene.line_of_sight16(receivers.data() + first, count, s.u, s.plane ? nullptr : &s.source.position, free);
    for (int i = 0; i < count; ++i) results[first + i].los = free[i] != 0;
    if (!s.options.keep_paths && !s.options.reflections && !s.options.diffraction && !s.transmission &&
        !s.options.scattering && s.options.terrain_diffraction == TraceOptions::TerrainDiffraction::none) {
        // Coverage only, LOS only: the gain is Friis times the (ray-independent) polarization match; no path lists.
        for (int i = 0; i < count; ++i) {
            ReceiverResult& r = results[first + i];
            r.paths.clear();
            if (!r.los || !(s.plane || los_len[i] > 0)) continue;
            const double fs = s.plane ? s.los_plane_fs_db : 20 * std::log10(s.lambda / (4 * pi * los_len[i]));
            double co = s.los_co_db, cross = s.los_cross_db;
            if (!s.plane && has_antennas(s.source)) los_polarization_match_db(s.source, -dir[i], co, cross);
            accumulate_los_only(s.source, fs, co, cross, r);
        }
        return;
    }
    // Stage 2 (reflections): first guess of the gentle-surface reflection, one packet (plane wave: mirror direction
    // of flat ground, parallel rays; point source: straight down to find the surface under the receiver).
    const Vec3 guess = s.plane ? Vec3{s.u.x, s.u.y, -s.u.z} : Vec3{0, 0, -1};
    Hit hits[kBlock];
    if (s.options.reflections) {
        for (int i = 0; i < count; ++i) {
            org[i] = receivers[first + i];
            dir[i] = guess;
            t_min[i] = surface_offset_m(org[i]);
            t_max[i] = kInf;
        }
        s.scene.intersect16(org, dir, t_min, t_max, count, hits);
    }
    // Stage 3: per receiver, every mechanism's geometries (exact points, leg checks), then field and accumulation.
    std::vector<PathGeometry>& geoms = scratch.geoms;
    for (int i = 0; i < count; ++i) {
        const Vec3& rx = receivers[first + i];
        ReceiverResult& r = results[first + i];
        geoms.clear();
        if (r.los && (s.plane || los_len[i] > 0)) {
            PathGeometry& g = geoms.emplace_back();
            g.type = PathType::los;
            g.length_m = g.direct_length_m = internal::direct_length(s, rx);
            g.departure = g.arrival = s.plane ? s.k_i : -((s.source.position - rx) / los_len[i]);
        }
        long long t = g_stage_stats ? thread_cpu_ns() : 0;
        if (s.options.reflections) {
            gentle_reflection(s, rx, hits[i], s.plane ? &guess : nullptr, geoms);
            if (s.steep) wall_reflections(s, rx, scratch.walls, geoms);
            if (s.options.max_reflection_order >= 2) internal::higher_order_reflections(s, rx, geoms);
            stage_lap(t, kStageReflections);
        }
        if (s.options.diffraction) internal::diffraction_paths(s, rx, geoms), stage_lap(t, kStageDiffraction);
        if (s.transmission && !r.los)   // T, T-T, … (transmission.cpp)
            internal::transmission_paths(s, rx, geoms), stage_lap(t, kStageTransmission);
        if (s.scattering) internal::scattering_paths(s, rx, geoms), stage_lap(t, kStageScattering);
        if (s.options.diffraction && s.options.double_diffraction)
            internal::double_diffraction_paths(s, rx, geoms), stage_lap(t, kStageDoubleDiffraction);
        // Receivers left without any path: the terrain profile method, when asked for (terrain_profile.hpp).
        if (geoms.empty() && !s.plane && s.options.terrain_diffraction != TraceOptions::TerrainDiffraction::none)
            internal::terrain_profile_path(s, rx, geoms), stage_lap(t, kStageProfile);
        finish(s, geoms, r);
        stage_lap(t, kStageField);
    }
}

constexpr const char* k_beyond_frame = "is not finite or beyond +-1e7 m, what Embree's float frame holds";

std::string frame_text(const Vec3& p) {
    return "(" + std::to_string(p.x) + ", " + std::to_string(p.y) + ", " + std::to_string(p.z) + ")";
}

void validate_receivers(const std::vector<Vec3>& receivers) {
    for (std::size_t i = 0; i < receivers.size(); ++i)
        if (!in_float_frame(receivers[i]))
            throw InputError("receiver " + std::to_string(i),
                             "position " + frame_text(receivers[i]) + " m (local frame) " + k_beyond_frame);
}

void validate(const RayScene& scene, const Source& source, const TraceOptions& options) {
    if (!(source.frequency_hz > 0) || !std::isfinite(source.frequency_hz))
        throw InputError("source", "frequency_hz = " + std::to_string(source.frequency_hz) + " is not > 0");
    if (source.kind == Source::Kind::plane_wave) {
        const double n = norm(source.direction_to_source);
        if (!(n > 0) || !std::isfinite(n))
            throw InputError("source", "direction_to_source has length " + std::to_string(n) + "; must be > 0");
        if (!(source.range_m > 0))
            throw InputError("source", "range_m = " + std::to_string(source.range_m) + " is not > 0");
    } else if (!in_float_frame(source.position)) {
        throw InputError("source", "position " + frame_text(source.position) + " m (local frame) " + k_beyond_frame);
    }
    if (!(options.max_reflection_order >= 1 && options.max_reflection_order <= 6))
        throw InputError("trace options", "max_reflection_order = " + std::to_string(options.max_reflection_order) +
                                              " is not in [1, 6]");
    if (!(options.edge_min_turn_deg > 0 && options.edge_min_turn_deg <= 180))
        throw InputError("trace options", "edge_min_turn_deg = " + std::to_string(options.edge_min_turn_deg) +
                                              " is not in (0, 180]");
    if (!(options.max_double_diffraction_pairs >= 1 && options.max_double_diffraction_pairs <= 100000))
        throw InputError("trace options", "max_double_diffraction_pairs = " +
                                              std::to_string(options.max_double_diffraction_pairs) +
                                              " is not in [1, 100000]");
    if (!(options.terrain_profile_step_m > 0 && options.terrain_profile_step_m <= 1000))
        throw InputError("trace options", "terrain_profile_step_m = " + std::to_string(options.terrain_profile_step_m) +
                                              " is not in (0, 1000]");
    if (!(options.sbr_spacing_m > 0))
        throw InputError("trace options", "sbr_spacing_m = " + std::to_string(options.sbr_spacing_m) + " is not > 0");
    if (!(options.max_transmissions >= 0 && options.max_transmissions <= 6))
        throw InputError("trace options", "max_transmissions = " + std::to_string(options.max_transmissions) +
                                              " is not in [0, 6]");
    if (options.scattering) internal::validate_scattering_options(options);
    if (!(options.max_reflection_distance_m >= 0))
        throw InputError("trace options", "max_reflection_distance_m = " +
                                              std::to_string(options.max_reflection_distance_m) + " is not >= 0");
    // Every material used by the mesh must be defined at the frequency (P.2040-3 Table 3 ranges).
    const std::vector<bool>& used = scene.used_materials();
    for (std::size_t m = 0; m < used.size(); ++m)
        if (used[m]) scene.materials()[m].check_frequency(source.frequency_hz);
}

}  // namespace

std::string path_type_name(const Path& path) {
    if (path.type == PathType::scattering) return "scattering";
    if (path.interactions.empty()) return "LOS";
    std::string s;
    for (const Interaction& i : path.interactions)
        s += i.kind == Interaction::Kind::reflection        ? 'R'
             : i.kind == Interaction::Kind::diffraction     ? 'D'
             : i.kind == Interaction::Kind::transmission    ? 'T'
             : i.kind == Interaction::Kind::terrain_profile ? 'P'
                                                            : 'S';
    return s;
}

namespace internal {

double direct_length(const Context& c, const Vec3& rx) {
    return c.plane ? c.source.range_m - dot(c.u, rx) : norm(rx - c.source.position);
}

}  // namespace internal

double free_space_path_gain_db(double distance_m, double frequency_hz) {
    const double lambda = speed_of_light_m_s / frequency_hz;
    return 20.0 * std::log10(lambda / (4.0 * pi * distance_m));
}

namespace {
/// The context's source-derived constants.
void set_up(Context& s, const Source& source, const TraceOptions& options) {
    s.source = source;
    s.options = options;
    s.plane = source.kind == Source::Kind::plane_wave;
    if (s.plane) {
        s.u = normalized(source.direction_to_source);
        s.k_i = -s.u;
    }
    s.field.emplace(source, s.scene.materials());
    s.lambda = s.field->wavelength_m();
    s.k = s.field->wavenumber();
    // Isotropic antennas: the match is the same for every LOS ray. Patterns: a plane wave's LOS rays all share k_i;
    // a point source's LOS-only paths evaluate theirs per receiver (los_match).
    if (has_antennas(source) && s.plane) los_polarization_match_db(source, s.k_i, s.los_co_db, s.los_cross_db);
    else los_polarization_match_db(source, s.los_co_db, s.los_cross_db);
    s.los_plane_fs_db = 20 * std::log10(s.lambda / (4 * pi * source.range_m));
    s.transmission = internal::set_up_transmission(s);   // null unless some material of the scene transmits
}
}  // namespace

std::vector<ReceiverResult> trace(const RayScene& scene, const Source& source, const std::vector<Vec3>& receivers,
                                  const TraceOptions& options,
                                  const std::function<void(std::size_t, std::size_t)>& progress) {
    std::vector<ReceiverResult> results;
    trace(scene, source, receivers, options, results, progress);
    return results;
}

void trace(const RayScene& scene, const Source& source, const std::vector<Vec3>& receivers,
           const TraceOptions& options, std::vector<ReceiverResult>& results,
           const std::function<void(std::size_t, std::size_t)>& progress) {
    validate(scene, source, options);
    validate_receivers(receivers);
    const std::clock_t cpu0 = std::clock();
    Context s(scene);
    set_up(s, source, options);
    for (auto& x : g_stage_ns) x.store(0);

    results.resize(receivers.size());
    const std::size_t total = receivers.size();
    const std::size_t blocks = (total + kBlock - 1) / kBlock;
    const std::thread::id caller = std::this_thread::get_id();
    std::atomic<std::size_t> done{0};
    auto last_report = std::chrono::steady_clock::now();

    std::unique_ptr<internal::SteepIndex> steep;
    if (options.reflections)
        steep = std::make_unique<internal::SteepIndex>(scene, source, receivers, options.max_reflection_distance_m,
                                                       kSteepNormalZ, options.threads);
    s.steep = steep.get();
    if (options.max_reflection_order >= 2 || options.diffraction) internal::build_multipath(s, receivers);
    if (options.scattering) internal::build_scattering(s);
    if (options.diffraction && options.double_diffraction) internal::build_double_diffraction(s);
    if (options.terrain_diffraction != TraceOptions::TerrainDiffraction::none) internal::set_up_terrain_profile(s);
    const std::clock_t cpu1 = std::clock();
    // Chunks of 8 blocks; each block is traced alone, so the partition does not change the results. Progress is
    // reported by the calling thread only (it takes part in the loop).
    parallel_for(blocks, 8, options.threads, [&](std::size_t begin, std::size_t end) {
        Scratch scratch;
        for (std::size_t b = begin; b != end; ++b) {
            const std::size_t first = b * kBlock;
            const int count = static_cast<int>(std::min<std::size_t>(kBlock, total - first));
            trace_block(s, receivers, first, count, results, scratch);
            done.fetch_add(static_cast<std::size_t>(count), std::memory_order_relaxed);
        }
        if (progress && std::this_thread::get_id() == caller) {
            const auto now = std::chrono::steady_clock::now();
            if (now - last_report > std::chrono::milliseconds(200)) {
                last_report = now;
                progress(done.load(std::memory_order_relaxed), total);
            }
        }
    });
    if (progress) progress(total, total);
    if (g_stage_stats) {
        const double setup_s = double(cpu1 - cpu0) / CLOCKS_PER_SEC, all_s = double(std::clock() - cpu0) / CLOCKS_PER_SEC;
        const char* names[kStageCount] = {"R", "D+RD/DR", "T", "scattering", "D-D", "profile", "field+LOS"};
        std::fprintf(stderr, "[trace] CPU: set-up %.2f s, per-receiver stages %.2f s (process CPU) for %zu receivers;"
                     " thread CPU by stage [us/receiver]:", setup_s, all_s - setup_s, total);
        for (int k = 0; k < kStageCount; ++k)
            std::fprintf(stderr, " %s %.1f", names[k], total ? 1e-3 * double(g_stage_ns[k].load()) / double(total) : 0.0);
        std::fprintf(stderr, "\n");
    }
}

void trace_coverage(const RayScene& scene, const Source& source, const std::vector<Vec3>& receivers,
                    const TraceOptions& options, Coverage& out) {
    const std::size_t total = receivers.size();
    out.los.resize(total);
    out.path_gain_db.resize(total);
    out.cross_path_gain_db.resize(total);
    if (options.reflections || options.diffraction || transmission_active(scene, options) || options.scattering ||
        options.terrain_diffraction != TraceOptions::TerrainDiffraction::none) {
        TraceOptions o = options;
        o.keep_paths = false;
        const std::vector<ReceiverResult> r = trace(scene, source, receivers, o);
        for (std::size_t i = 0; i < total; ++i) {
            out.los[i] = r[i].los;
            out.path_gain_db[i] = r[i].path_gain_db;
            out.cross_path_gain_db[i] = r[i].cross_path_gain_db;
        }
        return;
    }
    validate(scene, source, options);
    validate_receivers(receivers);
    Context s(scene);
    set_up(s, source, options);
    const std::size_t blocks = (total + kBlock - 1) / kBlock;
    const Vec3 target = s.plane ? Vec3{} : source.position;
    const Vec3* to = s.plane ? nullptr : &target;
    const double plane_co = los_only_gain_db(s.los_plane_fs_db, s.los_co_db);
    const double plane_cross = los_only_gain_db(s.los_plane_fs_db, s.los_cross_db);
    parallel_for(blocks, 8, options.threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t b = begin; b != end; ++b) {
            const std::size_t first = b * kBlock;
            const int count = static_cast<int>(std::min<std::size_t>(kBlock, total - first));
            std::uint8_t* los = out.los.data() + first;
            s.scene.line_of_sight16(receivers.data() + first, count, s.u, to, los);
            double* g = out.path_gain_db.data() + first;
            double* gx = out.cross_path_gain_db.data() + first;
            if (s.plane) {
                for (int i = 0; i < count; ++i) {
                    g[i] = los[i] ? plane_co : no_path_db;
                    gx[i] = los[i] ? plane_cross : no_path_db;
                }
                continue;
            }
            for (int i = 0; i < count; ++i) {
                g[i] = gx[i] = no_path_db;
                const double d = norm(source.position - receivers[first + i]);
                if (!los[i] || !(d > 0)) continue;
                const double fs = 20 * std::log10(s.lambda / (4 * pi * d));
                double co = s.los_co_db, cross = s.los_cross_db;
                if (has_antennas(source))   // patterns: the match of this receiver's LOS ray (source → receiver)
                    los_polarization_match_db(source, (receivers[first + i] - source.position) / d, co, cross);
                g[i] = los_only_gain_db(fs, co);
                gx[i] = los_only_gain_db(fs, cross);
            }
        }
    });
}

}  // namespace umbra::raytrace
