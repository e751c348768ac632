// libFuzzer harness: trajectories (scenarios/trajectory.hpp) — CSV text, GPX text and a polyline driven at a speed —
// and what the trajectory study computes from them first (the receiver velocities, scenarios/trajectory.hpp).
// A trajectory a reader returns must be what the study assumes: at least 2 and at most k_max_trajectory_samples
// samples, finite positions, times finite and strictly increasing, and finite velocities (the Doppler of every path).
//
// Input layout: the first byte picks the reader (0: CSV, 1: GPX with the first point as start, 2: GPX with a given
// start, 3: polyline); the rest is the file's text, or for the polyline (FuzzedDataProvider) the vertex count, the
// vertices (in the scenario reader's range [-1e8, 1e8] m, no vertex repeating the one before: what
// trajectory.polyline accepts), the speed in (0, 1e4] m/s and the step in (0, 86400] s.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <fuzzer/FuzzedDataProvider.h>

#include "fuzz_common.hpp"
#include "umbra/scenarios/trajectory.hpp"

namespace {

using umbra::fuzz::finding;
namespace sc = umbra::scenarios;

constexpr double k_max_fuzz_samples = 1e5;

void check(const sc::Trajectory& tr, const char* what) {
    const auto n = tr.samples.size();
    if (n < 2 || n > sc::k_max_trajectory_samples + 1)
        finding(std::string(what) + ": a trajectory of " + std::to_string(n) + " samples");
    std::vector<umbra::Vec3> p;
    std::vector<double> t;
    for (std::size_t k = 0; k < n; ++k) {
        const sc::TrajectorySample& s = tr.samples[k];
        if (!std::isfinite(s.t_s) || !std::isfinite(s.xy.x) || !std::isfinite(s.xy.y) ||
            (s.z_m && !std::isfinite(*s.z_m)))
            finding(std::string(what) + ": sample " + std::to_string(k) + " is not finite");
        if (k > 0 && !(s.t_s > tr.samples[k - 1].t_s))
            finding(std::string(what) + ": sample " + std::to_string(k) + " does not follow the one before");
        p.push_back({s.xy.x, s.xy.y, s.z_m.value_or(0.0)});
        t.push_back(s.t_s);
    }
    for (const umbra::Vec3& v : sc::sample_velocities(p, t))
        if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
            finding(std::string(what) + ": a non-finite receiver velocity");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    const int mode = data[0] % 4;
    const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
    const auto start = umbra::geo::UtcTime::from_calendar(2012, 10, 31, 10, 0, 0.0);
    // WGS84 → a scene CRS: a local equirectangular map around (51 N, 3 W), metres.
    const auto to_scene = [](const umbra::geo::GeodeticPoint& g) {
        return umbra::Vec2{(g.lon_deg + 3.0) * 70000.0, (g.lat_deg - 51.0) * 111000.0};
    };
    umbra::fuzz::input_errors_only([&] {
        if (mode == 0) {
            check(sc::read_trajectory_csv_text(text, "fuzz.csv", start), "CSV");
        } else if (mode == 1 || mode == 2) {
            check(sc::read_trajectory_gpx_text(text, "fuzz.gpx", to_scene,
                                               mode == 2 ? std::optional<umbra::geo::UtcTime>(start) : std::nullopt),
                  "GPX");
        } else {
            FuzzedDataProvider in(data + 1, size - 1);
            const std::size_t n = in.ConsumeIntegralInRange<std::size_t>(2, 64);
            std::vector<umbra::Vec2> v;
            while (v.size() < n && in.remaining_bytes() > 0) {
                umbra::Vec2 q;
                if (in.ConsumeBool()) {   // small integer lattice (the usual polylines) or any double in range
                    q = {double(in.ConsumeIntegralInRange<int>(-1000, 1000)), double(in.ConsumeIntegralInRange<int>(-1000, 1000))};
                } else {
                    q = {in.ConsumeFloatingPointInRange<double>(-1e8, 1e8), in.ConsumeFloatingPointInRange<double>(-1e8, 1e8)};
                }
                if (!v.empty() && v.back().x == q.x && v.back().y == q.y) continue;
                v.push_back(q);
            }
            if (v.size() < 2) return;
            double speed = in.ConsumeFloatingPointInRange<double>(0.0, 1e4);
            double step = in.ConsumeFloatingPointInRange<double>(0.0, 86400.0);
            if (in.ConsumeBool()) speed = std::ldexp(1.0, -in.ConsumeIntegralInRange<int>(0, 1074));  // tiny speeds
            if (in.ConsumeBool()) step = std::ldexp(1.0, -in.ConsumeIntegralInRange<int>(0, 1074));
            if (!(speed > 0) || !(step > 0)) return;
            // Polylines of more than k_max_fuzz_samples samples are not fuzzed: a legitimate polyline of up to
            // k_max_trajectory_samples (1e6) samples takes seconds under the sanitizers on a loaded machine, which
            // -timeout would report as a hang; the sample limit itself is covered by the trajectory tests.
            double length = 0;
            for (std::size_t k = 1; k < v.size(); ++k) length += std::hypot(v[k].x - v[k - 1].x, v[k].y - v[k - 1].y);
            if (length / speed / step > k_max_fuzz_samples) return;
            check(sc::polyline_trajectory(v, speed, step, start), "polyline");
        }
    });
    return 0;
}
