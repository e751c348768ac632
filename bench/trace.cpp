// Tracer benchmark on the Taunton scene (one command: build/bench/bench_trace [SCENARIO.toml] [--quick]; --kinds N:
// sections 1, 2, 5, 6 on N receivers; --scattering: sections 1 and 6 (scattering alone) on every receiver):
//  1. LOS-only coverage (raytrace::trace_coverage, flat arrays) vs raw Embree rtcOccluded16 of the same rays (same
//     scene flags, same packets, same order), with the coherent and the default context (the faster is the baseline),
//     interleaved, median of 15; ratio; LOS counts, 1-vs-2-thread and trace()-vs-coverage agreement checked;
//  2. full coverage (LOS + reflections up to order 2 + first-order diffraction): receivers/s, paths/s;
//  3. growth with reflection order and receiver count;
//  4. threads 1 → 2 efficiency, and determinism across thread counts;
//  5. every other ray kind the tracer casts, through RayScene (umbra's wrapper) vs raw Embree for the same rays (same
//     float rays, same partition): the reflection first-guess packets (rtcIntersect16), the receiver legs of
//     reflections (rtcIntersect1), the source legs and the legs between interaction points (rtcOccluded1) — the
//     legs of the paths the full trace found; rays/s, ratio, answers compared;
//  6. transmission (trace.max_transmissions): the same mesh with 20 cm concrete walls and 15 cm concrete roofs
//     (slabs), a 3.5 GHz transmitter 25 m above the scene centre, the grid with its indoor receivers: the rays the
//     transmission walk casts (RayScene::intersect past each hit) vs raw Embree for the same rays; the cost of the
//     mechanism on its own (T only vs LOS only; full R ≤ 2 + D with and without T ≤ 2), paths by kind, indoor
//     receivers reached, determinism 1 vs 2 threads.
//  7. diffuse scattering (materials given S): its cost alone and on top of the full trace, satellite and terrestrial
//     transmitter; its ray kinds (patch legs) vs raw Embree; determinism across thread counts.
//  8. --mechanisms [--spacing M] [--stride K] [--reps N] [--all-only]: issue 11's all-mechanism terrestrial case (taunton_tx.toml):
//     each mechanism's cost on its own against LOS only in the same run, receivers without a path (outdoor, indoor)
//     as mechanisms are added, and everything on against the 120 s target (mechanisms_cost).
// Medians over repeats; every figure printed. With UMBRA_TRACE_STATS=1 every trace also prints (stderr) its set-up
// CPU, its per-receiver CPU and the thread CPU of each per-receiver stage in µs per receiver (tracer.cpp): the
// figures the 2 m extrapolation of section 8 is best made from (set-up + N × per receiver) on a loaded machine.

#include <embree3/rtcore.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <functional>
#include <map>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "umbra/base/parallel.hpp"
#include "umbra/geo/frames.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "umbra/scenarios/adapters.hpp"
#include "umbra/scenarios/scenario.hpp"
#include "umbra/scenarios/scene_build.hpp"

using namespace umbra;
using Clock = std::chrono::steady_clock;

namespace {

double seconds(const std::function<void()>& f) {
    const auto t0 = Clock::now();
    f();
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

/// The baseline: the same mesh in a bare Embree scene (robust, medium quality, as RayScene), the same rays in the
/// same 16-wide packets, on the same umbra::parallel_for partition (chunks of 8 packets).
struct RawEmbree {
    RTCDevice device;
    RTCScene scene;
    explicit RawEmbree(const TriangleMesh& mesh) {
        device = rtcNewDevice(umbra::raytrace::embree_device_config());
        scene = rtcNewScene(device);
        rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
        rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_MEDIUM);
        RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
        auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                              3 * sizeof(float), mesh.vertices.size()));
        auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                   3 * sizeof(unsigned), mesh.triangles.size()));
        for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
            v[3 * i] = float(mesh.vertices[i].x), v[3 * i + 1] = float(mesh.vertices[i].y), v[3 * i + 2] = float(mesh.vertices[i].z);
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
            for (int k = 0; k < 3; ++k) idx[3 * t + k] = mesh.triangles[t][k];
        rtcCommitGeometry(g);
        rtcAttachGeometry(scene, g);
        rtcReleaseGeometry(g);
        rtcCommitScene(scene);
    }
    ~RawEmbree() {
        rtcReleaseScene(scene);
        rtcReleaseDevice(device);
    }
    /// LOS of every receiver towards direction u; returns the number of free rays.
    /// `coherent`: RTC_INTERSECT_CONTEXT_FLAG_COHERENT (the rays are parallel), else the default (incoherent) context.
    std::size_t los(const std::vector<Vec3>& rx, const Vec3& u, int threads, bool coherent) const {
        const std::size_t blocks = (rx.size() + 15) / 16;
        std::vector<unsigned char> free(rx.size());
        parallel_for(blocks, 8, threads, [&](std::size_t begin, std::size_t end) {
            for (std::size_t b = begin; b != end; ++b) {
                alignas(64) int valid[16];
                alignas(64) RTCRay16 ray;
                const std::size_t first = b * 16;
                const int count = int(std::min<std::size_t>(16, rx.size() - first));
                for (int i = 0; i < 16; ++i) {
                    const bool on = i < count;
                    valid[i] = on ? -1 : 0;
                    const Vec3 p = on ? rx[first + i] : Vec3{0, 0, 0};
                    const double eps = raytrace::surface_offset_m(p);
                    ray.org_x[i] = float(p.x + u.x * eps), ray.org_y[i] = float(p.y + u.y * eps), ray.org_z[i] = float(p.z + u.z * eps);
                    ray.dir_x[i] = float(u.x), ray.dir_y[i] = float(u.y), ray.dir_z[i] = float(u.z);
                    ray.tnear[i] = 0, ray.tfar[i] = on ? std::numeric_limits<float>::infinity() : 0.0f;
                    ray.time[i] = 0, ray.mask[i] = 0xFFFFFFFFu, ray.id[i] = unsigned(i), ray.flags[i] = 0;
                }
                RTCIntersectContext ctx;
                rtcInitIntersectContext(&ctx);
                if (coherent) ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
                rtcOccluded16(valid, scene, &ctx, &ray);
                for (int i = 0; i < count; ++i) free[first + i] = ray.tfar[i] != -std::numeric_limits<float>::infinity();
            }
        });
        std::size_t n = 0;
        for (unsigned char f : free) n += f;
        return n;
    }
};

/// One ray of the tracer: origin, unit direction, t in (t0, t1).
struct Ray {
    Vec3 o, d;
    double t0, t1;
};

float float_t(double t) {
    return t >= double(std::numeric_limits<float>::max()) ? std::numeric_limits<float>::infinity() : float(t);
}

void set_raw(RTCRay& r, const Ray& x) {
    r.org_x = float(x.o.x), r.org_y = float(x.o.y), r.org_z = float(x.o.z);
    r.dir_x = float(x.d.x), r.dir_y = float(x.d.y), r.dir_z = float(x.d.z);
    r.tnear = float(std::max(0.0, x.t0)), r.tfar = float_t(x.t1);
    r.time = 0, r.mask = 0xFFFFFFFFu, r.id = 0, r.flags = 0;
}

/// Rays one at a time (rtcOccluded1 / rtcIntersect1) on the raw scene: number blocked / hit.
std::size_t raw_single(RTCScene scene, const std::vector<Ray>& rays, bool occlusion, int threads) {
    std::vector<unsigned char> out(rays.size());
    parallel_for(rays.size(), 1024, threads, [&](std::size_t b, std::size_t e) {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        for (std::size_t i = b; i != e; ++i) {
            if (occlusion) {
                RTCRay r;
                set_raw(r, rays[i]);
                rtcOccluded1(scene, &ctx, &r);
                out[i] = r.tfar == -std::numeric_limits<float>::infinity();
            } else {
                RTCRayHit rh;
                set_raw(rh.ray, rays[i]);
                rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
                rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
                rtcIntersect1(scene, &ctx, &rh);
                out[i] = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
            }
        }
    });
    std::size_t n = 0;
    for (unsigned char x : out) n += x;
    return n;
}

/// The same through RayScene::occluded / intersect.
std::size_t umbra_single(const raytrace::RayScene& scene, const std::vector<Ray>& rays, bool occlusion, int threads) {
    std::vector<unsigned char> out(rays.size());
    parallel_for(rays.size(), 1024, threads, [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i != e; ++i)
            out[i] = occlusion ? scene.occluded(rays[i].o, rays[i].d, rays[i].t0, rays[i].t1)
                               : scene.intersect(rays[i].o, rays[i].d, rays[i].t0, rays[i].t1).hit;
    });
    std::size_t n = 0;
    for (unsigned char x : out) n += x;
    return n;
}

/// 16-ray packets (rtcIntersect16, default context, as RayScene::intersect16) on the raw scene: number of hits.
std::size_t raw_packets16(RTCScene scene, const std::vector<Ray>& rays, int threads) {
    const std::size_t blocks = (rays.size() + 15) / 16;
    std::vector<unsigned char> out(rays.size());
    parallel_for(blocks, 8, threads, [&](std::size_t b0, std::size_t b1) {
        for (std::size_t b = b0; b != b1; ++b) {
            alignas(64) int valid[16];
            alignas(64) RTCRayHit16 rh;
            const std::size_t first = b * 16;
            const int count = int(std::min<std::size_t>(16, rays.size() - first));
            for (int i = 0; i < 16; ++i) {
                const bool on = i < count;
                valid[i] = on ? -1 : 0;
                const Ray x = on ? rays[first + i] : Ray{{0, 0, 0}, {0, 0, 1}, 0, 0};
                rh.ray.org_x[i] = float(x.o.x), rh.ray.org_y[i] = float(x.o.y), rh.ray.org_z[i] = float(x.o.z);
                rh.ray.dir_x[i] = float(x.d.x), rh.ray.dir_y[i] = float(x.d.y), rh.ray.dir_z[i] = float(x.d.z);
                rh.ray.tnear[i] = on ? float(std::max(0.0, x.t0)) : 0.0f, rh.ray.tfar[i] = on ? float_t(x.t1) : 0.0f;
                rh.ray.time[i] = 0, rh.ray.mask[i] = 0xFFFFFFFFu, rh.ray.id[i] = unsigned(i), rh.ray.flags[i] = 0;
                rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
                rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
            }
            RTCIntersectContext ctx;
            rtcInitIntersectContext(&ctx);
            rtcIntersect16(valid, scene, &ctx, &rh);
            for (int i = 0; i < count; ++i) out[first + i] = rh.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID;
        }
    });
    std::size_t n = 0;
    for (unsigned char x : out) n += x;
    return n;
}

std::size_t umbra_packets16(const raytrace::RayScene& scene, const std::vector<Ray>& rays, int threads) {
    const std::size_t blocks = (rays.size() + 15) / 16;
    std::vector<unsigned char> out(rays.size());
    parallel_for(blocks, 8, threads, [&](std::size_t b0, std::size_t b1) {
        Vec3 o[16], d[16];
        double t0[16], t1[16];
        raytrace::Hit h[16];
        for (std::size_t b = b0; b != b1; ++b) {
            const std::size_t first = b * 16;
            const int count = int(std::min<std::size_t>(16, rays.size() - first));
            for (int i = 0; i < count; ++i)
                o[i] = rays[first + i].o, d[i] = rays[first + i].d, t0[i] = rays[first + i].t0, t1[i] = rays[first + i].t1;
            scene.intersect16(o, d, t0, t1, count, h);
            for (int i = 0; i < count; ++i) out[first + i] = h[i].hit;
        }
    });
    std::size_t n = 0;
    for (unsigned char x : out) n += x;
    return n;
}

std::size_t count_paths(const std::vector<raytrace::ReceiverResult>& r) {
    std::size_t n = 0;
    for (const auto& x : r) n += x.paths.size();
    return n;
}

/// The scene's RayScene with scattering coefficients: terrain materials 0.3, the others 0.4 (section 6).
std::unique_ptr<raytrace::RayScene> rough_scene(const scenarios::BuiltScene& scene) {
    std::vector<raytrace::Material> mats = scene.ray_scene->materials();
    const TriangleMesh& mesh = scene.joined.mesh;
    std::vector<std::uint16_t> mat_of(mesh.triangle_count());
    std::vector<bool> terrain_mat(mats.size(), false);
    for (std::size_t t = 0; t < mat_of.size(); ++t) {
        mat_of[t] = scene.ray_scene->material_index_of(std::uint32_t(t));
        if (mesh.kind[t] == SurfaceKind::terrain) terrain_mat[mat_of[t]] = true;
    }
    for (std::size_t m = 0; m < mats.size(); ++m)
        if (!mats[m].transparent()) mats[m].scattering_coefficient = terrain_mat[m] ? 0.3 : 0.4;
    return std::make_unique<raytrace::RayScene>(mesh, mats, mat_of);
}

/// A terrestrial transmitter 25 m above the receiver nearest the receivers' centre (23.5 m above its 1.5 m).
raytrace::Source transmitter_over(const std::vector<Vec3>& rx) {
    raytrace::Source tx;
    tx.kind = raytrace::Source::Kind::point;
    tx.frequency_hz = 3.5e9;
    Vec3 c{};
    for (const Vec3& p : rx) c = c + p / double(rx.size());
    Vec3 best = rx.front();
    for (const Vec3& p : rx)
        if (std::hypot(p.x - c.x, p.y - c.y) < std::hypot(best.x - c.x, best.y - c.y)) best = p;
    tx.position = best + Vec3{0, 0, 23.5};
    return tx;
}

/// --scattering: the cost of diffuse scattering alone on every receiver (satellite and transmitter): LOS only vs
/// LOS + scattering, wall and process CPU time, median of `reps`.
void scattering_cost(const scenarios::BuiltScene& scene, const raytrace::Source& sat, const std::vector<Vec3>& rx,
                     int reps) {
    const auto rough = rough_scene(scene);
    const raytrace::Source tx = transmitter_over(rx);
    raytrace::TraceOptions only;
    only.reflections = false;
    only.scattering = true;
    only.threads = 2;
    raytrace::TraceOptions los = only;
    los.scattering = false;
    std::printf("\n[7] diffuse scattering alone (S: terrain 0.3, walls/roofs 0.4; Lambertian, patch %.1f m, <= %d paths, "
                "%.0f m), 2 threads, %zu receivers, median of %d\n", only.scattering_patch_m, only.scattering_max_patches,
                only.scattering_max_distance_m, rx.size(), reps);
    for (const raytrace::Source* src : {&sat, &tx}) {
        std::vector<double> w_los, w_s, c_s;
        std::size_t ns = 0;
        for (int r = 0; r < reps; ++r) {
            std::vector<raytrace::ReceiverResult> res;
            w_los.push_back(seconds([&] { res = raytrace::trace(*rough, *src, rx, los); }));
            const std::clock_t c0 = std::clock();
            w_s.push_back(seconds([&] { res = raytrace::trace(*rough, *src, rx, only); }));
            c_s.push_back(double(std::clock() - c0) / CLOCKS_PER_SEC);
            ns = 0;
            for (const auto& x : res)
                for (const auto& p : x.paths) ns += p.type == raytrace::PathType::scattering;
        }
        std::printf("    %s: LOS only %.2f s; LOS + scattering %.2f s wall (+%.2f s), %.2f s CPU (both threads; CPU / 2 "
                    "= %.2f s); %zu scattering paths\n", src == &sat ? "satellite  " : "transmitter", median(w_los),
                    median(w_s), median(w_s) - median(w_los), median(c_s), median(c_s) / 2, ns);
    }
}

/// --mechanisms: issue 11's all-mechanism case, a terrestrial transmitter (scenarios/taunton/taunton_tx.toml: 3.5 GHz,
/// 25 m above the centre, indoor receivers, the built-in materials with their default thicknesses), materials given
/// the scattering coefficients of section 7 (terrain 0.3, the rest 0.4) so that diffuse scattering has surfaces.
/// Every `stride`-th receiver (1: all; the cost per receiver is the same across the grid, so the time of the whole
/// grid is `stride` × this, less the per-trace set-up, which is printed on its own and not multiplied).
/// (a) each mechanism's own cost: LOS + that mechanism against LOS only, in the same run (wall and process CPU);
/// (b) mechanisms added one after the other: receivers without any path, outdoor and indoor;
/// (c) everything on (LOS, R <= 2, D, RD/DR, D-D, T <= 2, diffuse, terrain profile), the issue's 120 s target.
/// Medians of `reps`.
int mechanisms_cost(const scenarios::Scenario& sc0, double spacing_m, long stride, int reps, bool all_only) {
    scenarios::Scenario sc = sc0;
    if (spacing_m > 0) sc.receivers.grid_spacing_m = spacing_m;
    std::unique_ptr<scenarios::BuiltScene> scene;
    const double t_build = seconds([&] { scene = scenarios::build_scene(sc); });
    const scenarios::ReceiverSet rs = scenarios::place_receivers(sc, scene->grid, scene->origin, scene->joined.buildings);
    std::vector<Vec3> rx;
    std::vector<std::uint8_t> indoor;
    for (std::size_t i = 0; i < rs.positions.size(); i += std::size_t(std::max(1L, stride))) {
        rx.push_back(rs.positions[i]);
        indoor.push_back(rs.indoor.empty() ? 0 : rs.indoor[i]);
    }
    std::size_t n_indoor = 0;
    for (auto x : indoor) n_indoor += x;
    const raytrace::Source src = scenarios::source_for(sc, *scene);
    const auto rough = rough_scene(*scene);
    raytrace::TraceOptions base = scenarios::trace_options(sc.trace);
    base.threads = 2;
    std::printf("[8] all mechanisms, terrestrial transmitter: %s, %.1f m grid: %zu receivers (%zu indoor), every %ld-th: "
                "%zu traced (%zu indoor); %zu triangles; scene build %.1f s; median of %d\n",
                sc.name.c_str(), sc.receivers.grid_spacing_m, rs.positions.size(), rs.indoor_receivers, stride, rx.size(),
                n_indoor, scene->joined.mesh.triangle_count(), t_build, reps);
    std::printf("    materials: ");
    for (const auto& m : rough->materials())
        std::printf("%s (thickness %.4g m, S %.1f)  ", m.name.c_str(), m.thickness_m, m.scattering_coefficient);
    std::printf("\n");
    raytrace::TraceOptions los = base;
    los.reflections = los.diffraction = los.double_diffraction = los.scattering = false;
    los.max_transmissions = 0;
    los.terrain_diffraction = raytrace::TraceOptions::TerrainDiffraction::none;
    los.max_reflection_order = 1;
    struct Set {
        const char* name;
        raytrace::TraceOptions o;
    };
    auto with = [&](auto f) { raytrace::TraceOptions o = los; f(o); return o; };
    const auto R2 = [](raytrace::TraceOptions& o) { o.reflections = true, o.max_reflection_order = 2; };
    const auto D = [](raytrace::TraceOptions& o) { o.diffraction = true, o.diffraction_with_reflection = false; };
    const auto RD = [](raytrace::TraceOptions& o) {
        o.reflections = true, o.max_reflection_order = 2, o.diffraction = true, o.diffraction_with_reflection = true;
    };
    const auto DD = [](raytrace::TraceOptions& o) { o.diffraction = true, o.double_diffraction = true; };
    const auto T = [&](raytrace::TraceOptions& o) { o.max_transmissions = 2; };   // the issue's T <= 2
    const auto S = [](raytrace::TraceOptions& o) { o.scattering = true; };
    const auto P = [](raytrace::TraceOptions& o) { o.terrain_diffraction = raytrace::TraceOptions::TerrainDiffraction::bullington; };
    auto all = [&](raytrace::TraceOptions& o) { R2(o), RD(o), DD(o), T(o), S(o), P(o); };
    struct Run {
        double wall = 0, cpu = 0;
        std::size_t out_empty = 0, in_empty = 0, paths = 0;
        std::map<std::string, std::size_t> kinds;
        std::vector<raytrace::ReceiverResult> res;
    };
    auto run = [&](const raytrace::TraceOptions& o, bool keep) {
        std::vector<double> w, c;
        Run r;
        for (int k = 0; k < reps; ++k) {
            const std::clock_t c0 = std::clock();
            w.push_back(seconds([&] { raytrace::trace(*rough, src, rx, o, r.res); }));
            c.push_back(double(std::clock() - c0) / CLOCKS_PER_SEC);
        }
        r.wall = median(w), r.cpu = median(c);
        for (std::size_t i = 0; i < rx.size(); ++i) {
            if (r.res[i].paths.empty()) ++(indoor[i] ? r.in_empty : r.out_empty);
            r.paths += r.res[i].paths.size();
            for (const auto& p : r.res[i].paths) ++r.kinds[raytrace::path_type_name(p)];
        }
        if (!keep) r.res.clear();
        return r;
    };
    const std::size_t n_out = rx.size() - n_indoor;
    auto shares = [&](const Run& r) {
        std::printf("without a path: outdoor %zu = %.3f %%, indoor %zu of %zu", r.out_empty,
                    n_out ? 100.0 * double(r.out_empty) / double(n_out) : 0.0, r.in_empty, n_indoor);
    };
    // (a) each mechanism on its own, against LOS only in the same run.
    const Run r_los = run(los, false);
    if (!all_only) {
    std::printf("    (a) each mechanism on its own: LOS only %.2f s wall, %.2f s CPU (process CPU, both threads: on a loaded "
                "machine CPU / 2 is the wall time on 2 idle cores)\n", r_los.wall, r_los.cpu);
    const Set own[] = {{"R <= 2", with(R2)},          {"D (first order)", with(D)},   {"R <= 2 + D + RD/DR", with(RD)},
                       {"D + D-D", with(DD)},         {"T <= 2", with(T)},
                       {"T <= 6", with([](raytrace::TraceOptions& o) { o.max_transmissions = 6; })},
                       {"diffuse scattering", with(S)}, {"terrain profile", with(P)}};
    double cost_sum = 0;
    std::map<std::string, double> own_cost, own_cpu;
    for (const Set& x : own) {
        const Run r = run(x.o, false);
        own_cost[x.name] = r.wall - r_los.wall;
        own_cpu[x.name] = r.cpu - r_los.cpu;
        std::printf("        LOS + %-22s %8.2f s wall (+%7.2f s), %8.2f s CPU (+%7.2f s); %9zu paths; ", x.name, r.wall,
                    r.wall - r_los.wall, r.cpu, r.cpu - r_los.cpu, r.paths);
        shares(r);
        std::printf("\n");
    }
    // Costs of the mechanisms alone: RD/DR is (R2 + D + RD/DR) − R2 − D; D-D is (D + D-D) − D.
    for (auto* m : {&own_cost, &own_cpu}) {
        auto& x = *m;
        std::printf("        alone (%s above LOS): R<=2 %.2f s, D %.2f s, RD/DR %.2f s, D-D %.2f s, T<=2 %.2f s, diffuse "
                    "%.2f s, profile %.2f s\n", m == &own_cost ? "wall" : "CPU", x["R <= 2"], x["D (first order)"],
                    x["R <= 2 + D + RD/DR"] - x["R <= 2"] - x["D (first order)"], x["D + D-D"] - x["D (first order)"],
                    x["T <= 2"], x["diffuse scattering"], x["terrain profile"]);
    }
    (void)cost_sum;
    // (b) added one after the other.
    std::printf("    (b) mechanisms added in turn:\n");
    raytrace::TraceOptions acc = los;
    const std::pair<const char*, std::function<void(raytrace::TraceOptions&)>> steps[] = {
        {"LOS", [](raytrace::TraceOptions&) {}}, {"+ R <= 2, D, RD/DR", RD}, {"+ D-D", DD},
        {"+ T <= 2", T}, {"+ T <= scenario's bound", [&](raytrace::TraceOptions& o) {
             o.max_transmissions = std::max(2, base.max_transmissions); }},
        {"+ diffuse", S}, {"+ terrain profile", P}};
    Run last;
    for (const auto& [name, f] : steps) {
        f(acc);
        const bool classify = std::string(name) == "+ diffuse";
        last = run(acc, classify);
        std::printf("        %-22s %8.2f s wall, %8.2f s CPU; ", name, last.wall, last.cpu);
        shares(last);
        std::printf("\n");
        if (!classify) continue;
        // The receivers every traced mechanism leaves empty: what blocks their line of sight (the surfaces along it,
        // walked to the source), and how far their nearest building edge is (the D limit).
        const TriangleMesh& mesh = scene->joined.mesh;
        for (int want_indoor = 0; want_indoor < 2; ++want_indoor) {
        std::size_t by_terrain = 0, buildings_only = 0, crossings_hist[8] = {};
        for (std::size_t i = 0; i < rx.size(); ++i) {
            if (!last.res[i].paths.empty() || int(indoor[i]) != want_indoor) continue;
            const Vec3 d = src.position - rx[i];
            const double len = norm(d);
            const Vec3 u = d / len;
            double t = raytrace::surface_offset_m(rx[i]);
            bool terrain = false;
            int n = 0;
            while (t < len) {
                const raytrace::Hit h = rough->intersect(rx[i], u, t, len);
                if (!h.hit) break;
                if (mesh.kind[h.triangle] == SurfaceKind::terrain) terrain = true;
                else ++n;
                t = h.distance + 2 * raytrace::surface_offset_m(rx[i] + h.distance * u);
            }
            (terrain ? by_terrain : buildings_only)++;
            if (!terrain) crossings_hist[std::min(n, 7)]++;
        }
        std::printf("          empty %s receivers: LOS through terrain %zu; through buildings only %zu (building "
                    "surfaces crossed: 1: %zu, 2: %zu, 3: %zu, 4: %zu, 5: %zu, 6: %zu, >= 7: %zu)\n",
                    want_indoor ? "indoor" : "outdoor", by_terrain, buildings_only, crossings_hist[1], crossings_hist[2],
                    crossings_hist[3], crossings_hist[4], crossings_hist[5], crossings_hist[6], crossings_hist[7]);
        }
        last.res.clear();
    }
    }   // !all_only
    // (c) everything on: the target. Extrapolated to the whole grid linearly in receivers.
    raytrace::TraceOptions every = los;
    all(every);
    const Run r_all = run(every, true);
    std::printf("    (c) everything on (LOS, R<=2, D, RD/DR, D-D, T<=2, diffuse, terrain profile): %.2f s wall, %.2f s CPU "
                "(CPU / 2 = %.2f s) for %zu receivers; ", r_all.wall, r_all.cpu, r_all.cpu / 2, rx.size());
    shares(r_all);
    std::printf("\n");
    // The whole grid: a trace costs a set-up (edge, pair, chain and D-D indices, scattering patches, over the
    // receivers' extent) plus a cost per receiver, so it is fitted as a + b·N from this run and one over every other
    // of these receivers (the same extent), then taken at N = every receiver. LOS likewise.
    if (stride > 1) {
        std::vector<Vec3> rx_half;
        std::vector<std::uint8_t> in_half;
        for (std::size_t i = 0; i < rx.size(); i += 2) rx_half.push_back(rx[i]), in_half.push_back(indoor[i]);
        std::vector<raytrace::ReceiverResult> rh;
        const std::clock_t c0 = std::clock();
        const double wh = seconds([&] { raytrace::trace(*rough, src, rx_half, every, rh); });
        const double ch = double(std::clock() - c0) / CLOCKS_PER_SEC;
        const double n1 = double(rx.size()), n2 = double(rx_half.size()), n = double(rs.positions.size());
        const double b_cpu = (r_all.cpu - ch) / (n1 - n2), a_cpu = r_all.cpu - b_cpu * n1;
        const double b_wall = (r_all.wall - wh) / (n1 - n2), a_wall = r_all.wall - b_wall * n1;
        std::printf("        half of these (%zu receivers): %.2f s wall, %.2f s CPU; fit a + b·N: CPU a = %.2f s, b = %.3g s per "
                    "receiver; wall a = %.2f s, b = %.3g s\n", rx_half.size(), wh, ch, a_cpu, b_cpu, a_wall, b_wall);
        std::printf("        whole grid (%zu receivers), everything on: CPU %.1f s, CPU / 2 = %.1f s (the wall time on 2 idle cores; "
                    "target < 120 s); this run's wall time scaled the same way %.1f s\n", rs.positions.size(),
                    a_cpu + b_cpu * n, (a_cpu + b_cpu * n) / 2, a_wall + b_wall * n);
    } else {
        std::printf("        whole grid: %.1f s wall, CPU / 2 = %.1f s (target < 120 s); LOS baseline %.2f s wall\n", r_all.wall,
                    r_all.cpu / 2, r_los.wall);
    }
    std::printf("        paths by kind:");
    for (const auto& [k, n] : r_all.kinds) std::printf(" %s %zu", k.c_str(), n);
    std::printf("\n");
    // Determinism: 1 thread against 2.
    raytrace::TraceOptions one = every;
    one.threads = 1;
    if (rx.size() <= 20000) {
        std::vector<raytrace::ReceiverResult> r1;
        raytrace::trace(*rough, src, rx, one, r1);
        std::size_t differ = 0;
        for (std::size_t i = 0; i < rx.size(); ++i)
            differ += r1[i].path_gain_db != r_all.res[i].path_gain_db || r1[i].paths.size() != r_all.res[i].paths.size();
        std::printf("        determinism 1 vs 2 threads: %zu receivers differ\n", differ);
        if (differ) return 1;
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    std::string path = UMBRA_TAUNTON_SCENARIO;
    bool quick = false;
    long profile = 0;
    bool los_only = false;
    bool kinds_only = false;   // --kinds N: sections 1, 2 and 5 only, 2 and 5 on N receivers (a block from the middle)
    bool scattering_only = false;   // --scattering: sections 1 and 6 (scattering alone, every receiver) only
    bool mechanisms = false;   // --mechanisms [--spacing M] [--stride K] [--reps N] [--all-only]: section 8 only
    bool all_only = false;     // --all-only: section 8's LOS baseline and everything-on run only
    double spacing_m = 0;
    long stride = 1;
    int reps = 1;
    long kinds_rx = 0;   // --los-only: section 1 only   // --profile N: only the full trace of the first N receivers (for perf)
    for (int i = 1; i < argc; ++i) {
        if (std::strcmp(argv[i], "--quick") == 0) quick = true;
        else if (std::strcmp(argv[i], "--profile") == 0 && i + 1 < argc) profile = std::atol(argv[++i]);
        else if (std::strcmp(argv[i], "--los-only") == 0) los_only = true;
        else if (std::strcmp(argv[i], "--kinds") == 0 && i + 1 < argc) kinds_only = true, kinds_rx = std::atol(argv[++i]);
        else if (std::strcmp(argv[i], "--scattering") == 0) scattering_only = true;
        else if (std::strcmp(argv[i], "--mechanisms") == 0) mechanisms = true;
        else if (std::strcmp(argv[i], "--all-only") == 0) all_only = true;
        else if (std::strcmp(argv[i], "--spacing") == 0 && i + 1 < argc) spacing_m = std::atof(argv[++i]);
        else if (std::strcmp(argv[i], "--stride") == 0 && i + 1 < argc) stride = std::atol(argv[++i]);
        else if (std::strcmp(argv[i], "--reps") == 0 && i + 1 < argc) reps = std::atoi(argv[++i]);
        else path = argv[i];
    }
    std::setvbuf(stdout, nullptr, _IONBF, 0);
    if (mechanisms) {
        // Default: taunton_tx.toml beside the default scenario.
        if (path == UMBRA_TAUNTON_SCENARIO) path = path.substr(0, path.size() - std::strlen("taunton.toml")) + "taunton_tx.toml";
        std::printf("umbra tracer benchmark, all mechanisms: %s (%d hardware threads)\n", path.c_str(), thread_count(0));
        return mechanisms_cost(scenarios::parse_scenario(path), spacing_m, stride, reps, all_only);
    }
    const scenarios::Scenario sc = scenarios::parse_scenario(path);
    std::printf("umbra tracer benchmark: %s (%d hardware threads)\n", path.c_str(),
                thread_count(0));
    double t_build = 0;
    std::unique_ptr<scenarios::BuiltScene> scene;
    t_build = seconds([&] { scene = scenarios::build_scene(sc); });
    const scenarios::ReceiverSet rs = scenarios::place_receivers(sc, scene->grid, scene->origin, scene->joined.buildings);
    std::vector<Vec3> rx_all = rs.positions;
    if (profile > 0 && std::size_t(profile) < rx_all.size()) {
        // A compact block of receivers (rows from the middle of the grid).
        const std::size_t start = rx_all.size() / 2;
        rx_all = std::vector<Vec3>(rx_all.begin() + std::ptrdiff_t(start), rx_all.begin() + std::ptrdiff_t(start + std::size_t(profile)));
    }
    const auto& rx = rx_all;
    raytrace::Source src;
    src.kind = raytrace::Source::Kind::plane_wave;
    src.direction_to_source = geo::enu_direction_from_az_el(sc.source.azimuth_deg - scene->convergence_deg, sc.source.elevation_deg);
    src.range_m = sc.source.range_m;
    src.frequency_hz = sc.source.frequency_hz;
    std::printf("scene: %zu triangles, %zu receivers at %.1f m spacing (scene build %.2f s)\n",
                scene->joined.mesh.triangle_count(), rx.size(), sc.receivers.grid_spacing_m, t_build);

    if (profile > 0) {
        raytrace::TraceOptions o;
        o.max_reflection_order = 2;
        o.diffraction = true;
        o.threads = 2;
        std::vector<raytrace::ReceiverResult> r;
        const double t = seconds([&] { r = raytrace::trace(*scene->ray_scene, src, rx, o); });
        std::printf("profile: %zu receivers, %.2f s, %zu paths\n", rx.size(), t, count_paths(r));
        return 0;
    }
    // 1. LOS only vs raw Embree: umbra's coverage API (flat arrays) against the raw packets, both context kinds of
    // the raw baseline (the faster one is the baseline), interleaved with the order rotating from repeat to repeat so
    // that load from other processes affects all alike.
    raytrace::TraceOptions los_opt;
    los_opt.reflections = false;
    los_opt.keep_paths = false;   // coverage only: what a LOS coverage map needs
    los_opt.threads = 2;
    const int los_reps = quick ? 3 : 15;
    std::vector<double> t_umbra, t_raw_c, t_raw_i;
    std::size_t los_umbra = 0, los_raw_c = 0, los_raw_i = 0;
    const RawEmbree raw(scene->joined.mesh);
    const Vec3 u = normalized(src.direction_to_source);
    raytrace::Coverage cov;   // reused from run to run, as a map service would
    for (int r = 0; r < los_reps; ++r) {
        for (int k = 0; k < 3; ++k) {
            switch ((r + k) % 3) {
                case 0: t_raw_c.push_back(seconds([&] { los_raw_c = raw.los(rx, u, 2, true); })); break;
                case 1: t_raw_i.push_back(seconds([&] { los_raw_i = raw.los(rx, u, 2, false); })); break;
                default: t_umbra.push_back(seconds([&] { raytrace::trace_coverage(*scene->ray_scene, src, rx, los_opt, cov); }));
            }
        }
        los_umbra = 0;
        for (std::uint8_t x : cov.los) los_umbra += x;
    }
    const double tu = median(t_umbra), trc = median(t_raw_c), tri = median(t_raw_i);
    const bool coherent_faster = trc <= tri;
    const double tr = coherent_faster ? trc : tri;
    const std::size_t los_raw = coherent_faster ? los_raw_c : los_raw_i;
    // Same answers: the raw variants agree, 1 and 2 threads agree bitwise, and trace() (ReceiverResult) agrees.
    raytrace::Coverage cov1;
    raytrace::TraceOptions los_one = los_opt;
    los_one.threads = 1;
    raytrace::trace_coverage(*scene->ray_scene, src, rx, los_one, cov1);
    const bool cov_det = cov1.los == cov.los && cov1.path_gain_db == cov.path_gain_db &&
                         cov1.cross_path_gain_db == cov.cross_path_gain_db;
    std::vector<raytrace::ReceiverResult> los_res;
    raytrace::trace(*scene->ray_scene, src, rx, los_opt, los_res);
    std::size_t trace_differ = 0;
    for (std::size_t i = 0; i < rx.size(); ++i)
        trace_differ += los_res[i].los != bool(cov.los[i]) || los_res[i].path_gain_db != cov.path_gain_db[i] ||
                        los_res[i].cross_path_gain_db != cov.cross_path_gain_db[i];
    std::printf("\n[1] LOS-only coverage, 2 threads, median of %zu (interleaved)\n", t_umbra.size());
    std::printf("    raw Embree rtcOccluded16, coherent ctx:   %.4f s (%.1f Mrays/s), LOS %zu\n", trc, rx.size() / trc / 1e6, los_raw_c);
    std::printf("    raw Embree rtcOccluded16, incoherent ctx: %.4f s (%.1f Mrays/s), LOS %zu\n", tri, rx.size() / tri / 1e6, los_raw_i);
    std::printf("    umbra trace_coverage (LOS only):          %.4f s (%.1f Mrays/s), LOS %zu\n", tu, rx.size() / tu / 1e6, los_umbra);
    std::printf("    ratio umbra / raw (%s, the faster) = %.3f (target <= 1.25)%s\n", coherent_faster ? "coherent" : "incoherent",
                tu / tr, los_umbra == los_raw && los_raw_c == los_raw_i ? "" : "  [LOS counts differ]");
    std::printf("    determinism: coverage 1 vs 2 threads %s; trace() ReceiverResult vs coverage: %zu receivers differ\n",
                cov_det ? "bitwise identical" : "DIFFER", trace_differ);
    if (!cov_det || trace_differ != 0 || los_umbra != los_raw) return 1;

    if (los_only) return 0;
    if (scattering_only) {
        scattering_cost(*scene, src, rx, quick ? 1 : 3);
        return 0;
    }
    std::vector<Vec3> rx_kinds;
    if (kinds_only && kinds_rx > 0 && std::size_t(kinds_rx) < rx_all.size()) {
        const std::size_t start = rx_all.size() / 2;
        rx_kinds.assign(rx_all.begin() + std::ptrdiff_t(start), rx_all.begin() + std::ptrdiff_t(start + std::size_t(kinds_rx)));
    }
    const std::vector<Vec3>& rx2 = rx_kinds.empty() ? rx_all : rx_kinds;
    // 2. Full coverage.
    raytrace::TraceOptions full;
    full.max_reflection_order = 2;
    full.diffraction = true;
    full.threads = 2;
    std::vector<double> t_full;
    std::vector<raytrace::ReceiverResult> res2;
    std::vector<double> cpu_full;   // process CPU time per run: on a shared machine, wall time ≥ CPU / threads
    for (int r = 0; r < (quick ? 1 : 3); ++r) {
        const std::clock_t c0 = std::clock();
        t_full.push_back(seconds([&] { res2 = raytrace::trace(*scene->ray_scene, src, rx2, full); }));
        cpu_full.push_back(double(std::clock() - c0) / CLOCKS_PER_SEC);
    }
    const double tf = median(t_full);
    const std::size_t np = count_paths(res2);
    std::size_t by_kind[8] = {};
    for (const auto& x : res2)
        for (const auto& p : x.paths) {
            const std::string t = raytrace::path_type_name(p);
            by_kind[t == "LOS" ? 0 : t == "R" ? 1 : t == "RR" ? 2 : t == "D" ? 3 : t == "RD" ? 4 : t == "DR" ? 5 : 6]++;
        }
    std::printf("\n[2] full coverage (LOS + R up to order 2 + D1), 2 threads, median of %zu: %.2f s (target < 60 s)\n",
                t_full.size(), tf);
    std::printf("    CPU time per run (both threads): median %.2f s; CPU / 2 = %.2f s bounds the wall time on 2 idle cores from below\n", median(cpu_full),
                median(cpu_full) / 2);
    std::printf("    %.0f receivers/s, %.0f paths/s, %zu paths (LOS %zu, R %zu, RR %zu, D %zu, RD %zu, DR %zu)\n",
                rx2.size() / tf, np / tf, np, by_kind[0], by_kind[1], by_kind[2], by_kind[3], by_kind[4], by_kind[5]);

    // 5. Every other ray kind, umbra (RayScene) vs raw Embree for the same rays.
    std::vector<Ray> guess, rx_legs, src_legs, mid_legs;
    const Vec3 mirror{u.x, u.y, -u.z};
    for (const Vec3& p : rx2) guess.push_back({p, mirror, raytrace::surface_offset_m(p), std::numeric_limits<double>::infinity()});
    for (std::size_t i = 0; i < rx2.size(); ++i)
        for (const auto& p : res2[i].paths) {
            if (p.interactions.empty()) continue;
            const Vec3& first = p.interactions.front().point;
            src_legs.push_back({first, u, raytrace::surface_offset_m(first), std::numeric_limits<double>::infinity()});
            const Vec3& last = p.interactions.back().point;
            const Vec3 dl = last - rx2[i];
            const double ll = norm(dl);
            if (ll > 1e-6) rx_legs.push_back({rx2[i], dl / ll, raytrace::surface_offset_m(rx2[i]), ll + 10 * raytrace::surface_offset_m(last)});
            for (std::size_t j = 0; j < p.interactions.size(); ++j) {
                const Vec3& a = p.interactions[j].point;
                const Vec3& b = j + 1 < p.interactions.size() ? p.interactions[j + 1].point : rx2[i];
                const double len = norm(b - a), ea = raytrace::surface_offset_m(a), eb = raytrace::surface_offset_m(b);
                if (len > ea + eb) mid_legs.push_back({a, (b - a) / len, ea, len - eb});
            }
        }
    std::printf("\n[5] ray kinds of the full trace, umbra RayScene vs raw Embree, the same rays, 2 threads, median of %d\n",
                quick ? 3 : 7);
    bool kinds_agree = true;
    auto kind = [&](const char* name, const std::vector<Ray>& rays, int mode) {   // 0 packets16, 1 intersect1, 2 occluded1
        if (rays.empty()) return;
        std::vector<double> tu5, tr5;
        std::size_t nu = 0, nr = 0;
        for (int r = 0; r < (quick ? 3 : 7); ++r) {
            auto run_u = [&] { nu = mode == 0 ? umbra_packets16(*scene->ray_scene, rays, 2) : umbra_single(*scene->ray_scene, rays, mode == 2, 2); };
            auto run_r = [&] { nr = mode == 0 ? raw_packets16(raw.scene, rays, 2) : raw_single(raw.scene, rays, mode == 2, 2); };
            if (r % 2) tu5.push_back(seconds(run_u)), tr5.push_back(seconds(run_r));
            else tr5.push_back(seconds(run_r)), tu5.push_back(seconds(run_u));
        }
        const double a = median(tu5), b = median(tr5);
        kinds_agree &= nu == nr;
        std::printf("    %-44s %9zu rays: umbra %6.2f Mrays/s, raw %6.2f Mrays/s, ratio %.3f; %s %zu%s\n", name, rays.size(),
                    rays.size() / a / 1e6, rays.size() / b / 1e6, a / b, mode == 2 ? "blocked" : "hits", nu,
                    nu == nr ? "" : "  [raw differs]");
    };
    std::printf("    %-44s %9zu rays: umbra %6.2f Mrays/s, raw %6.2f Mrays/s, ratio %.3f (section 1)\n",
                "LOS packets (rtcOccluded16, coherent)", rx.size(), rx.size() / tu / 1e6, rx.size() / tr / 1e6, tu / tr);
    kind("reflection first guess (rtcIntersect16)", guess, 0);
    kind("receiver legs of paths (rtcIntersect1)", rx_legs, 1);
    kind("source legs of paths (rtcOccluded1)", src_legs, 2);
    kind("legs between points / to rx (rtcOccluded1)", mid_legs, 2);

    // 6. Transmission.
    bool transmission_ok = true;
    {
        scenarios::Scenario sc_in = sc;
        sc_in.receivers.indoor = true;
        sc_in.receivers.above_roofs = false;
        const scenarios::ReceiverSet rs_in = scenarios::place_receivers(sc_in, scene->grid, scene->origin, scene->joined.buildings);
        std::vector<Vec3> rx6 = rs_in.positions;
        std::vector<std::uint8_t> indoor6 = rs_in.indoor;
        indoor6.resize(rx6.size(), 0);
        if (!rx_kinds.empty()) {   // --kinds N: the same block from the middle of this grid
            const std::size_t start = rx6.size() / 2, n = std::min<std::size_t>(rx6.size() - start, std::size_t(kinds_rx));
            rx6.assign(rx6.begin() + std::ptrdiff_t(start), rx6.begin() + std::ptrdiff_t(start + n));
            indoor6.assign(indoor6.begin() + std::ptrdiff_t(start), indoor6.begin() + std::ptrdiff_t(start + n));
        }
        const raytrace::RayScene& base = *scene->ray_scene;
        std::vector<raytrace::Material> mats = base.materials();
        for (std::size_t m = 1; m < mats.size(); ++m)   // 0 terrain; 1 walls, 2 roofs, then objects
            mats[m].thickness_m = m == 2 ? 0.15 : 0.2;
        std::vector<std::uint16_t> mat_of(scene->joined.mesh.triangle_count());
        for (std::size_t t = 0; t < mat_of.size(); ++t) mat_of[t] = base.material_index_of(std::uint32_t(t));
        const raytrace::RayScene thick(scene->joined.mesh, mats, mat_of);
        raytrace::Source tx;
        tx.kind = raytrace::Source::Kind::point;
        tx.frequency_hz = 3.5e9;
        tx.position = {0, 0, scenarios::surface_height_at(*scene, 0, 0).value_or(0.0) + 25};
        std::size_t n_indoor = 0;
        for (std::uint8_t x : indoor6) n_indoor += x;
        std::printf("\n[6] transmission: 3.5 GHz transmitter 25 m above the centre, walls 20 cm / roofs 15 cm concrete "
                    "slabs, %zu receivers (%zu indoor), 2 threads\n", rx6.size(), n_indoor);
        // Cost of the mechanism on its own: T <= 2 on top of LOS, and on top of everything (R <= 2, D).
        raytrace::TraceOptions los6;
        los6.reflections = false;
        los6.threads = 2;
        raytrace::TraceOptions t6 = los6;
        t6.max_transmissions = 2;
        raytrace::TraceOptions full6 = full;
        raytrace::TraceOptions fullt6 = full;
        fullt6.max_transmissions = 2;
        std::vector<double> a, b, c, d;
        std::vector<raytrace::ReceiverResult> r_los, r_t, r_full, r_fullt;
        for (int r = 0; r < (quick ? 1 : 3); ++r) {
            a.push_back(seconds([&] { raytrace::trace(thick, tx, rx6, los6, r_los); }));
            b.push_back(seconds([&] { raytrace::trace(thick, tx, rx6, t6, r_t); }));
        }
        for (int r = 0; r < (quick ? 1 : 2); ++r) {
            c.push_back(seconds([&] { raytrace::trace(thick, tx, rx6, full6, r_full); }));
            d.push_back(seconds([&] { raytrace::trace(thick, tx, rx6, fullt6, r_fullt); }));
        }
        std::map<std::string, std::size_t> kinds6;   // every transmitted path type
        std::size_t indoor_reached = 0, outdoor_none_without = 0, outdoor_none_with = 0, outdoor = 0;
        for (std::size_t i = 0; i < rx6.size(); ++i) {
            for (const auto& p : r_fullt[i].paths) {
                if (p.type != raytrace::PathType::transmission) continue;
                kinds6[raytrace::path_type_name(p)]++;
            }
            if (indoor6[i]) {
                indoor_reached += !r_fullt[i].paths.empty();
            } else {
                ++outdoor;
                outdoor_none_without += r_full[i].paths.empty();
                outdoor_none_with += r_fullt[i].paths.empty();
            }
        }
        const double ta = median(a), tb = median(b), tc = median(c), td = median(d);
        std::printf("    LOS only %.3f s; LOS + T<=2 %.3f s: the mechanism alone costs %.3f s (%.2f us/receiver)\n", ta, tb, tb - ta,
                    1e6 * (tb - ta) / double(rx6.size()));
        std::printf("    full (R<=2 + D) %.2f s; full + T<=2 %.2f s: +%.2f s (%.1f %%)\n", tc, td, td - tc, 100 * (td - tc) / tc);
        std::printf("    transmitted paths:");
        for (const auto& [type, n] : kinds6) std::printf(" %s %zu", type.c_str(), n);
        std::printf("; indoor receivers with a path: %zu of %zu; outdoor without a path: %zu of %zu without T, %zu with\n",
                    indoor_reached, n_indoor, outdoor_none_without, outdoor, outdoor_none_with);
        // The rays of the walk (tracer.hpp "Transmission"): from each receiver without LOS towards the source, cast
        // again 2·surface_offset past each hit while it transmits, at most 3 casts (T <= 2).
        std::vector<Ray> walk;
        for (std::size_t i = 0; i < rx6.size(); ++i) {
            if (r_los[i].los) continue;
            const Vec3 dd = tx.position - rx6[i];
            const double len = norm(dd);
            if (!(len > 0)) continue;
            const Vec3 dir = dd / len;
            const double t1 = len - raytrace::surface_offset_m(tx.position);
            double t0 = raytrace::surface_offset_m(rx6[i]);
            for (int cast = 0; cast < 3 && t0 < t1; ++cast) {
                walk.push_back({rx6[i], dir, t0, t1});
                const raytrace::Hit h = thick.intersect(rx6[i], dir, t0, t1);
                if (!h.hit || !raytrace::material_transmits(mats[thick.material_index_of(h.triangle)])) break;
                t0 = h.distance + 2 * raytrace::surface_offset_m(rx6[i] + h.distance * dir);
            }
        }
        kind("transmission walk (rtcIntersect1)", walk, 1);
        // Determinism.
        raytrace::TraceOptions one6 = fullt6;
        one6.threads = 1;
        std::vector<raytrace::ReceiverResult> r1;
        raytrace::trace(thick, tx, rx6, one6, r1);
        std::size_t differ6 = 0;
        for (std::size_t i = 0; i < rx6.size(); ++i) {
            bool same = r1[i].paths.size() == r_fullt[i].paths.size() && r1[i].path_gain_db == r_fullt[i].path_gain_db;
            for (std::size_t k = 0; same && k < r1[i].paths.size(); ++k) same = r1[i].paths[k].amplitude == r_fullt[i].paths[k].amplitude;
            differ6 += !same;
        }
        std::printf("    determinism (full + T): %zu of %zu receivers differ between 1 and 2 threads (bitwise)\n", differ6, rx6.size());
        transmission_ok = differ6 == 0;
    }
    // 7. Diffuse scattering (tracer.hpp "Diffuse scattering"): the scene's materials with S (walls and roofs 0.4,
    // terrain 0.3), Lambertian, the default patch size, cap and distance; its cost on its own (scattering only vs LOS
    // only) and on top of the full trace, for the satellite and for a terrestrial transmitter 25 m above the scene's
    // centre; its ray kinds (patch → receiver legs of the paths found, patch → source legs) against raw Embree.
    {
        const auto rough_ptr = rough_scene(*scene);
        const raytrace::RayScene& rough = *rough_ptr;
        raytrace::TraceOptions so;
        so.scattering = true;
        so.threads = 2;
        std::printf("\n[7] diffuse scattering (S: terrain 0.3, walls/roofs 0.4; Lambertian, patch %.1f m, <= %d paths, "
                    "%.0f m), 2 threads, %zu receivers\n", so.scattering_patch_m, so.scattering_max_patches,
                    so.scattering_max_distance_m, rx2.size());
        const raytrace::Source tx = transmitter_over(rx_all);
        std::vector<raytrace::ReceiverResult> rs;
        for (const raytrace::Source* which : {static_cast<const raytrace::Source*>(&src), &tx}) {
            const bool sat = which == &src;
            raytrace::TraceOptions los0 = so;
            los0.scattering = false, los0.reflections = false;
            raytrace::TraceOptions only = so;
            only.reflections = false;
            raytrace::TraceOptions fullo = full;
            raytrace::TraceOptions fulls = full;
            fulls.scattering = true;
            std::vector<raytrace::ReceiverResult> tmp;
            const double t_los = seconds([&] { tmp = raytrace::trace(rough, *which, rx2, los0); });
            // The fixed part: patches of the whole scene and their source rays (a trace of one receiver).
            const std::clock_t c0 = std::clock();
            const double t_fixed = seconds([&] { tmp = raytrace::trace(rough, *which, {rx2.front()}, only); });
            const double cpu_fixed = double(std::clock() - c0) / CLOCKS_PER_SEC;
            const std::clock_t c1 = std::clock();
            const double t_only = seconds([&] { rs = raytrace::trace(rough, *which, rx2, only); });
            const double cpu_only = double(std::clock() - c1) / CLOCKS_PER_SEC;
            std::size_t ns = 0, with = 0;
            for (const auto& x : rs) {
                std::size_t k = 0;
                for (const auto& p : x.paths) k += p.type == raytrace::PathType::scattering;
                ns += k, with += k > 0;
            }
            const double t_full0 = seconds([&] { tmp = raytrace::trace(rough, *which, rx2, fullo); });
            const double t_fulls = seconds([&] { tmp = raytrace::trace(rough, *which, rx2, fulls); });
            std::printf("    %s: LOS only %.2f s; LOS + scattering %.2f s (scattering +%.2f s, %.0f receivers/s); "
                        "%zu scattering paths, %zu receivers with one\n",
                        sat ? "satellite  " : "transmitter", t_los, t_only, t_only - t_los, rx2.size() / (t_only - t_los),
                        ns, with);
            std::printf("    %s: full (R <= 2 + D) %.2f s; full + scattering %.2f s (+%.2f s)\n",
                        sat ? "satellite  " : "transmitter", t_full0, t_fulls, t_fulls - t_full0);
            const double per_rx = (t_only - t_fixed - t_los) / double(rx2.size());
            std::printf("    %s: fixed part (patches + source rays, 1 receiver) %.2f s wall, %.2f s CPU; LOS + scattering "
                        "CPU %.2f s; per receiver %.1f us wall -> %.0f receivers: %.1f s\n",
                        sat ? "satellite  " : "transmitter", t_fixed, cpu_fixed, cpu_only, 1e6 * per_rx, double(rx_all.size()),
                        t_fixed + per_rx * double(rx_all.size()));
            // Ray kinds of this run: patch → receiver and patch → source legs of the paths found.
            std::vector<Ray> to_rx, to_src;
            for (std::size_t i = 0; i < rx2.size(); ++i)
                for (const auto& p : rs[i].paths) {
                    if (p.type != raytrace::PathType::scattering) continue;
                    const Vec3& q = p.interactions.front().point;
                    const double off = raytrace::surface_offset_m(q) + 0.01 * so.scattering_patch_m;
                    const Vec3 d = rx2[i] - q;
                    const double len = norm(d);
                    to_rx.push_back({q, d / len, off, len - raytrace::surface_offset_m(rx2[i])});
                    if (sat) {
                        to_src.push_back({q, u, off, std::numeric_limits<double>::infinity()});
                    } else {
                        const Vec3 e = tx.position - q;
                        const double l2 = norm(e);
                        to_src.push_back({q, e / l2, off, l2 - raytrace::surface_offset_m(tx.position)});
                    }
                }
            kind(sat ? "scattering patch -> rx legs, sat (rtcOccluded1)" : "scattering patch -> rx legs, tx (rtcOccluded1)",
                 to_rx, 2);
            kind(sat ? "scattering patch -> source legs, sat (rtcOccluded1)" : "scattering patch -> source legs, tx (rtcOccluded1)",
                 to_src, 2);
        }
        // Determinism of the scattering trace across thread counts (transmitter, the last run).
        raytrace::TraceOptions one_s = so;
        one_s.reflections = false;
        one_s.threads = 1;
        const auto r1 = raytrace::trace(rough, tx, rx2, one_s);
        std::size_t differ_s = 0;
        for (std::size_t i = 0; i < rx2.size(); ++i) {
            bool same = r1[i].paths.size() == rs[i].paths.size() && r1[i].path_gain_db == rs[i].path_gain_db;
            for (std::size_t k = 0; same && k < r1[i].paths.size(); ++k) same = r1[i].paths[k].amplitude == rs[i].paths[k].amplitude;
            differ_s += !same;
        }
        std::printf("    determinism: %zu of %zu receivers differ between 1 and 2 threads (bitwise)\n", differ_s, rx2.size());
        kinds_agree &= differ_s == 0;
    }
    if (kinds_only) return kinds_agree && transmission_ok ? 0 : 1;

    // 3. Growth with order and receiver count.
    std::printf("\n[3] growth (2 threads, one run each)\n");
    for (int order = 1; order <= (quick ? 2 : 3); ++order) {
        raytrace::TraceOptions o = full;
        o.diffraction = false;
        o.max_reflection_order = order;
        std::vector<raytrace::ReceiverResult> r;
        const double t = seconds([&] { r = raytrace::trace(*scene->ray_scene, src, rx, o); });
        std::printf("    reflections up to order %d (no diffraction): %.2f s, %zu paths\n", order, t, count_paths(r));
    }
    {
        raytrace::TraceOptions o = full;
        o.max_reflection_order = 1;
        std::vector<raytrace::ReceiverResult> r;
        const double t = seconds([&] { r = raytrace::trace(*scene->ray_scene, src, rx, o); });
        std::printf("    order 1 + diffraction: %.2f s, %zu paths\n", t, count_paths(r));
    }
    for (double frac : {0.25, 0.5, 1.0}) {
        const std::vector<Vec3> sub(rx.begin(), rx.begin() + std::ptrdiff_t(frac * double(rx.size())));
        const double t = seconds([&] { (void)raytrace::trace(*scene->ray_scene, src, sub, full); });
        std::printf("    full, %zu receivers: %.2f s (%.2f us/receiver)\n", sub.size(), t, 1e6 * t / double(sub.size()));
    }

    // 4. Threads 1 → 2 and determinism.
    raytrace::TraceOptions one = full;
    one.threads = 1;
    std::vector<raytrace::ReceiverResult> res1;
    const double t1 = seconds([&] { res1 = raytrace::trace(*scene->ray_scene, src, rx, one); });
    std::printf("\n[4] threads: 1 thread %.2f s, 2 threads %.2f s: speed-up %.2f, efficiency %.0f %%\n", t1, tf, t1 / tf,
                100 * t1 / (2 * tf));
    std::size_t differ = 0;
    for (std::size_t i = 0; i < rx.size(); ++i) {
        bool same = res1[i].paths.size() == res2[i].paths.size() && res1[i].path_gain_db == res2[i].path_gain_db &&
                    res1[i].cross_path_gain_db == res2[i].cross_path_gain_db;
        for (std::size_t k = 0; same && k < res1[i].paths.size(); ++k)
            same = res1[i].paths[k].amplitude == res2[i].paths[k].amplitude;
        differ += !same;
    }
    std::printf("    determinism: %zu of %zu receivers differ between 1 and 2 threads (bitwise)\n", differ, rx.size());

    return differ == 0 && kinds_agree && transmission_ok ? 0 : 1;
}
