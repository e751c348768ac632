// The constellation study: its stages up to the per-receiver figures, and the runner that calls them in order.
#include "umbra/scenarios/study.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include "internal/progress.hpp"
#include "internal/distributed_study.hpp"
#include "internal/study_stages.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/output_dir.hpp"
#include "umbra/base/parallel.hpp"
#include "umbra/geo/crs.hpp"
#include "umbra/geo/fixed_sources.hpp"
#include "umbra/raytrace/field.hpp"
#include "umbra/geo/gnss_signals.hpp"
#include "umbra/geo/look_angles.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "umbra/scenarios/run_results.hpp"

namespace umbra::scenarios {

std::unique_ptr<geo::Ephemeris> load_ephemeris(const std::string& path, const std::string& format) {
    std::string f = format;
    if (f == "auto" || f.empty()) {
        // Sniffed from the start of the first line, read only from a regular file: a FIFO would block the open and
        // /dev/zero (one endless line) fill memory. Anything else goes to the TLE reader, whose regular-file check
        // names it.
        std::error_code ec;
        std::string first;
        if (std::filesystem::is_regular_file(path, ec)) {
            std::ifstream in(path, std::ios::binary);
            if (!in) throw InputError(path, "cannot open the ephemeris file");
            char head[256];
            in.read(head, sizeof head);
            first.assign(head, std::size_t(in.gcount()));
            first = first.substr(0, first.find('\n'));
        }
        if (first.size() >= 2 && first[0] == '#' && (first[1] == 'c' || first[1] == 'd')) f = "sp3";
        else if (first.find("RINEX VERSION / TYPE") != std::string::npos) f = "rinex";
        else f = "tle";
    }
    if (f == "sp3") return geo::load_sp3(path);
    if (f == "rinex") return geo::load_rinex_nav(path);
    if (f == "tle") return geo::load_tle(path);
    throw InputError(path, "ephemeris format \"" + format + "\" is not one of auto, tle, rinex, sp3");
}

namespace internal {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_between(Clock::time_point t0, Clock::time_point t1) {
    return std::chrono::duration<double>(t1 - t0).count();
}

/// Receivers per parallel task in the per-receiver sums (each receiver's sums are written by one task only, so the
/// results are the same for any thread count).
constexpr std::size_t k_receivers_per_task = 1024;

/// |error| histogram for percentiles without keeping every value: bin 0 = exactly zero (a lone LOS path: below
/// 1 µm), bin 1 = (0, 1 cm), then 62 log-spaced bins up to 1 km (×1.2 each, ~20 % resolution; the percentile is
/// interpolated geometrically inside its bin); the last bin also holds anything larger.
constexpr int kBins = k_error_bins;
constexpr double kBinLo = 0.01, kBinHi = 1000.0;
inline int bin_of(double v) {
    if (v < 1e-6) return 0;
    if (v < kBinLo) return 1;
    const int b = 2 + int(std::floor(std::log(v / kBinLo) / std::log(kBinHi / kBinLo) * (kBins - 2)));
    return std::clamp(b, 2, kBins - 1);
}
inline double bin_edge(int b) {  // lower edge of bin b ≥ 2
    return kBinLo * std::pow(kBinHi / kBinLo, double(b - 2) / (kBins - 2));
}
double percentile(const std::uint32_t* h, double q) {
    std::uint64_t total = 0;
    for (int b = 0; b < kBins; ++b) total += h[b];
    if (total == 0) return std::numeric_limits<double>::quiet_NaN();
    const double target = q * double(total);
    double below = 0;
    for (int b = 0; b < kBins; ++b) {
        if (below + h[b] >= target && h[b] > 0) {
            const double f = (target - below) / h[b];
            if (b == 0) return 0.0;
            if (b == 1) return f * kBinLo;
            const double lo = bin_edge(b), hi = bin_edge(b + 1);
            return lo * std::pow(hi / lo, f);
        }
        below += h[b];
    }
    return bin_edge(kBins);
}

/// Receiver order for line-of-sight sweeps: Morton (Z-curve) order of their cells. A 16-ray packet of parallel rays
/// from a compact 4 × 4 patch stays coherent in Embree's BVH (a row of 16 is 16 cells long).
std::vector<std::size_t> morton_order(const std::vector<Vec3>& positions, double cell) {
    auto spread = [](std::uint32_t v) {
        std::uint64_t x = v;
        x = (x | (x << 16)) & 0x0000FFFF0000FFFFull;
        x = (x | (x << 8)) & 0x00FF00FF00FF00FFull;
        x = (x | (x << 4)) & 0x0F0F0F0F0F0F0F0Full;
        x = (x | (x << 2)) & 0x3333333333333333ull;
        x = (x | (x << 1)) & 0x5555555555555555ull;
        return x;
    };
    const std::size_t n = positions.size();
    double xmin = 1e300, ymin = 1e300;
    for (const Vec3& p : positions) xmin = std::min(xmin, p.x), ymin = std::min(ymin, p.y);
    std::vector<std::pair<std::uint64_t, std::size_t>> keys(n);
    for (std::size_t i = 0; i < n; ++i) {
        const auto cx = std::uint32_t(std::max(0.0, (positions[i].x - xmin) / cell));
        const auto cy = std::uint32_t(std::max(0.0, (positions[i].y - ymin) / cell));
        keys[i] = {spread(cx) | (spread(cy) << 1), i};
    }
    std::sort(keys.begin(), keys.end());
    std::vector<std::size_t> order(n);
    for (std::size_t k = 0; k < n; ++k) order[k] = keys[k].second;
    return order;
}

/// One epoch's outcome per receiver while its satellites are traced.
struct EpochCounts {
    std::size_t words = 1;                ///< 64-bit words of LOS bits per receiver
    std::vector<std::uint64_t> los_bits;  ///< receiver i sees satellite k: bit k % 64 of word i·words + k / 64
    std::vector<std::uint16_t> los, nlos, blocked;
    std::size_t n_vis = 0;
    /// Position error, traced runs: pseudorange bias [m] of satellite k at receiver i (entry i·n_vis + k; NaN: not
    /// received or no lock point) and its C/N0 [dB-Hz].
    std::vector<float> bias_m, cn0_dbhz;

    void reset(std::size_t n_rx, std::size_t n_visible, bool measurements) {
        words = std::max<std::size_t>(1, (n_visible + 63) / 64);
        n_vis = n_visible;
        los_bits.assign(n_rx * words, 0);
        los.assign(n_rx, 0);
        nlos.assign(n_rx, 0);
        blocked.assign(n_rx, 0);
        if (measurements) {
            bias_m.assign(n_rx * n_visible, std::numeric_limits<float>::quiet_NaN());
            cn0_dbhz.assign(n_rx * n_visible, 0.0f);
        }
    }
    void set_los(std::size_t i, std::size_t k) {
        ++los[i];
        los_bits[i * words + k / 64] |= std::uint64_t(1) << (k % 64);
    }
};

/// DOP and summed free-space C/N0 of one set of LOS satellites, in all and per system; with the position error,
/// the satellites of the set and the position rows of the solution's gain (HᵀWH)⁻¹HᵀW (gnss_receiver.hpp).
struct SetFigures {
    Dop dop;
    double cn0_sum = 0;
    std::vector<Dop> dop_sys;
    std::vector<double> cn0_sum_sys;
    std::vector<std::uint16_t> los_sys;
    bool solution = false;
    std::vector<std::uint32_t> sats;  ///< visible-list indices of the set
    std::vector<double> gain;         ///< 3 × sats.size()
};

/// Receiver clocks in a solution: one per system.
constexpr int k_max_clocks = 8;

/// Traces the epochs of a study one by one, adding each receiver's outcomes to a StudyTally.
class EpochTracer {
public:
    EpochTracer(const Scenario& sc, const BuiltScene& scene, const StudyReceivers& receivers,
                const StudySource& source, int n_systems, StudyTally& tally)
        : m_sc(sc), m_gc(sc.gnss), m_scene(scene), m_rx(receivers), m_n_rx(receivers.set.positions.size()),
          m_source(source.source), m_options(trace_options(sc.trace)), m_los_only(los_only(sc.trace)),
          m_n0_dbw_hz(noise_density_dbw_hz(sc.gnss.antenna_noise_temperature_k, sc.gnss.noise_figure_db)),
          m_n_sys(n_systems), m_position(sc.gnss.position_error), m_tally(tally) {}

    void epoch(std::size_t e, const std::vector<Visible>& vis) {
        m_counts.reset(m_n_rx, vis.size(), m_position && !m_los_only);
        // Distinct directions only: two entries with the same direction (a satellite listed twice) share a trace.
        m_traced.clear();
        m_swept.clear();
        m_pool_used = 0;
        for (std::size_t k = 0; k < vis.size(); ++k) satellite(e, k, vis[k]);
        sum_epoch(e, vis);
    }

private:
    using Results = std::vector<raytrace::ReceiverResult>;
    using Direction = std::tuple<double, double, double>;  // (az_deg, el_deg, frequency_hz)

    /// Satellite k of the epoch over every receiver, then the series receivers' rows.
    void satellite(std::size_t e, std::size_t k, const Visible& v) {
        m_source.direction_to_source = v.direction;
        m_source.range_m = v.range_m;
        m_source.eirp_dbm = v.eirp_dbw + 30.0;
        m_source.frequency_hz = v.frequency_hz;  // each satellite at its own signal's carrier (geo::open_signal)
        const auto t0 = Clock::now();
        auto t1 = t0;
        if (!m_los_only) {
            const Results& res = traced(v);
            t1 = Clock::now();
            add_traced(k, v, res);
        } else {
            const std::vector<std::uint8_t>& los = swept(v);
            t1 = Clock::now();
            for (std::size_t i = 0; i < m_n_rx; ++i) {
                if (los[i]) m_counts.set_los(i, k);
                else ++m_counts.blocked[i];
            }
        }
        m_tally.evaluations += m_n_rx;
        series_rows(e, v);
        m_tally.trace_s += seconds_between(t0, t1);
        m_tally.aggregate_s += seconds_between(t1, Clock::now());
    }

    const Results& traced(const Visible& v) {
        auto& slot = m_traced[{v.az_deg, v.el_deg, v.frequency_hz}];
        if (!slot) {
            // The result buffers of earlier epochs are reused (trace's overload that keeps each receiver's path
            // list storage): the same results without reallocating them every epoch.
            if (m_pool_used == m_pool.size()) m_pool.push_back(std::make_shared<Results>());
            const std::shared_ptr<Results>& buffer = m_pool[m_pool_used++];
            raytrace::trace(*m_scene.ray_scene, m_source, m_rx.set.positions, m_options, *buffer);
            slot = buffer;
            ++m_tally.traces;
        }
        return *slot;
    }

    /// Line of sight only: the tracer's first stage without its per-receiver path records, in sweep order.
    const std::vector<std::uint8_t>& swept(const Visible& v) {
        auto& slot = m_swept[{v.az_deg, v.el_deg, v.frequency_hz}];
        if (!slot) {
            std::vector<std::uint8_t> sorted;
            los_sweep(m_scene, m_rx.sweep_positions, v.direction, sorted, m_sc.trace.threads);
            auto flags = std::make_shared<std::vector<std::uint8_t>>(m_n_rx);
            for (std::size_t k = 0; k < m_n_rx; ++k) (*flags)[m_rx.sweep_order[k]] = sorted[k];
            slot = flags;
            ++m_tally.traces;
        }
        return *slot;
    }

    /// Counts, C/N0 and the code multipath error of satellite k at every receiver, from its trace.
    void add_traced(std::size_t k, const Visible& v, const Results& res) {
        SystemTally* st = m_n_sys > 1 ? &m_tally.per_system[std::size_t(v.system)] : nullptr;
        parallel_for(m_n_rx, k_receivers_per_task, m_sc.trace.threads, [&](std::size_t b, std::size_t end) {
            std::vector<CodePath> cp;
            for (std::size_t i = b; i < end; ++i) {
                const raytrace::ReceiverResult& r = res[i];
                if (r.los) {
                    m_counts.set_los(i, k);
                } else if (!r.paths.empty()) {
                    ++m_counts.nlos[i];
                } else {
                    ++m_counts.blocked[i];
                    continue;
                }
                const double cn0 =
                    carrier_to_noise_dbhz(v.eirp_dbw, r.path_gain_db, m_gc.antenna_gain_dbi, m_n0_dbw_hz);
                m_tally.cn0_sum[i] += cn0;
                ++m_tally.cn0_n[i];
                double mp = 0;
                if (r.paths.size() > 1 || !r.los) {
                    cp.clear();
                    for (const auto& p : r.paths) cp.push_back({p.excess_delay_s, p.amplitude});
                    mp = code_multipath_error_m(cp, v.chip_rate_hz, m_gc.correlator_spacing_chips);
                }
                const std::size_t bin = std::isfinite(mp) ? std::size_t(bin_of(std::fabs(mp))) : 0;
                if (std::isfinite(mp)) ++m_tally.error_hist[i * kBins + bin];
                if (st) {
                    st->cn0_sum[i] += cn0;
                    ++st->cn0_n[i];
                    if (std::isfinite(mp)) ++st->error_hist[i * kBins + bin];
                }
                if (!m_counts.bias_m.empty()) {  // the pseudorange this satellite gives the position solution
                    m_counts.bias_m[i * m_counts.n_vis + k] = float(mp);
                    m_counts.cn0_dbhz[i * m_counts.n_vis + k] = float(cn0);
                }
            }
        });
    }

    /// The series receivers' full path records of one satellite (cheap: a few receivers).
    void series_rows(std::size_t e, const Visible& v) {
        const std::vector<std::size_t>& series_rx = m_rx.series;
        if (series_rx.empty()) return;
        Results series_res;
        if (!m_los_only) {
            for (std::size_t i : series_rx) series_res.push_back((*m_traced[{v.az_deg, v.el_deg, v.frequency_hz}])[i]);
        } else {
            std::vector<Vec3> pos;
            for (std::size_t i : series_rx) pos.push_back(m_rx.set.positions[i]);
            series_res = raytrace::trace(*m_scene.ray_scene, m_source, pos, m_options);
        }
        const double nan = std::numeric_limits<double>::quiet_NaN();
        for (std::size_t k = 0; k < series_rx.size(); ++k) {
            const std::size_t i = series_rx[k];
            const auto& r = series_res[k];
            const int state = r.los ? 1 : (r.paths.empty() ? 0 : 2);
            SeriesRow row{e, v.sat, v.az_deg, v.el_deg, v.range_m, state, r.paths.size(),
                          r.paths.empty() ? nan : r.path_gain_db, nan, nan, nan};
            if (!r.paths.empty()) {
                row.cn0_dbhz = carrier_to_noise_dbhz(v.eirp_dbw, r.path_gain_db, m_gc.antenna_gain_dbi, m_n0_dbw_hz);
                std::vector<CodePath> cp;
                double strongest = -1;
                for (const auto& p : r.paths) {
                    cp.push_back({p.excess_delay_s, p.amplitude});
                    if (p.type != raytrace::PathType::los && std::abs(p.amplitude) > strongest) {
                        strongest = std::abs(p.amplitude);
                        row.nlos_excess_m = p.excess_delay_s * speed_of_light_m_s;
                    }
                }
                row.multipath_m = code_multipath_error_m(cp, v.chip_rate_hz, m_gc.correlator_spacing_chips);
            }
            m_tally.series[i].push_back(row);
        }
    }

    /// The epoch's counts, availability and DOP per receiver, DOP once per distinct LOS set (most receivers of an
    /// open area share the full set); per system in multi-system studies; the position error (gnss.position_error).
    void sum_epoch(std::size_t e, const std::vector<Visible>& vis) {
        const auto t2 = Clock::now();
        const std::size_t n_sys = std::size_t(m_n_sys);
        const bool multi = n_sys > 1;
        std::vector<double> los_cn0(vis.size());  // line-of-sight-only runs: free-space C/N0 per satellite
        for (std::size_t k = 0; k < vis.size(); ++k) {
            double match_db = 0;   // receivers.antenna's pattern towards the satellite (isotropic: not applied)
            if (raytrace::has_antennas(m_source)) {
                double cross_db = 0;
                raytrace::los_polarization_match_db(m_source, -vis[k].direction, match_db, cross_db);
            }
            los_cn0[k] = carrier_to_noise_dbhz(
                vis[k].eirp_dbw, raytrace::free_space_path_gain_db(vis[k].range_m, vis[k].frequency_hz) + match_db,
                m_gc.antenna_gain_dbi, m_n0_dbw_hz);
        }
        // Line of sight only, the same at every receiver: each satellite's σ (position error).
        m_los_sigma.resize(vis.size());
        for (std::size_t k = 0; m_position && m_los_only && k < vis.size(); ++k)
            m_los_sigma[k] = sigma_of(vis[k], los_cn0[k]);
        auto figures_of = [&](const std::uint64_t* bits) {
            SetFigures f;
            std::vector<Vec3> dirs;
            std::vector<int> clocks;
            std::vector<std::vector<Vec3>> dirs_sys(multi ? n_sys : 0);
            f.cn0_sum_sys.assign(multi ? n_sys : 0, 0.0);
            f.los_sys.assign(multi ? n_sys : 0, 0);
            std::vector<RangeMeasurement> meas;
            for (std::size_t k = 0; k < vis.size(); ++k) {
                if (!(bits[k / 64] >> (k % 64) & 1u)) continue;
                dirs.push_back(vis[k].direction), clocks.push_back(vis[k].system), f.cn0_sum += los_cn0[k];
                if (multi) {
                    const std::size_t sy = std::size_t(vis[k].system);
                    dirs_sys[sy].push_back(vis[k].direction);
                    f.cn0_sum_sys[sy] += los_cn0[k];
                    ++f.los_sys[sy];
                }
                if (m_position && m_los_only) {
                    f.sats.push_back(std::uint32_t(k));
                    meas.push_back({vis[k].direction, vis[k].system, 0.0, 1.0 / square(m_los_sigma[k])});
                }
            }
            // One receiver clock per system: a single-system set keeps the four-unknown DOP it always had.
            f.dop = multi ? dop_from_geometry(dirs, clocks, m_n_sys) : dop_from_directions(dirs);
            for (std::size_t sy = 0; multi && sy < n_sys; ++sy) f.dop_sys.push_back(dop_from_directions(dirs_sys[sy]));
            if (m_position && m_los_only) f.solution = position_error_gain(meas, m_n_sys, f.gain);
            return f;
        };
        const EpochCounts& c = m_counts;
        const std::size_t words = c.words;
        std::uint64_t epoch_los_total = 0;
        for (std::size_t i = 0; i < m_n_rx; ++i) epoch_los_total += c.los[i];
        m_tally.los_evaluations += epoch_los_total;
        // Position errors of this epoch (for the series receivers' rows).
        if (m_position) {
            m_epoch_error.assign(m_n_rx * 3, std::numeric_limits<double>::quiet_NaN());
            m_epoch_used.assign(m_n_rx, 0);
        }
        // One cache of set figures per worker: a figure depends only on its set, so sharing is invisible.
        std::vector<std::map<std::vector<std::uint64_t>, SetFigures>> caches(
            std::size_t(max_workers(m_sc.trace.threads)));
        parallel_for(m_n_rx, k_receivers_per_task, m_sc.trace.threads, [&](std::size_t b, std::size_t end) {
            auto& cache = caches[std::size_t(worker_index())];
            std::vector<std::uint64_t> key(words);
            std::vector<RangeMeasurement> meas;
            for (std::size_t i = b; i < end; ++i) {
                m_tally.los[i] += c.los[i];
                m_tally.nlos[i] += c.nlos[i];
                m_tally.blocked[i] += c.blocked[i];
                if (c.los[i] >= m_gc.min_los_satellites) ++m_tally.available[i];
                if (m_position && !m_los_only) solve_traced(e, i, vis, meas);
                if (c.los[i] == 0) continue;
                std::copy(&c.los_bits[i * words], &c.los_bits[i * words] + words, key.begin());
                auto it = cache.find(key);
                if (it == cache.end()) it = cache.emplace(key, figures_of(&c.los_bits[i * words])).first;
                const SetFigures& f = it->second;
                if (f.dop.valid) m_tally.pdop_sum[i] += f.dop.pdop, ++m_tally.pdop_n[i];
                if (m_los_only) {  // every LOS satellite: free-space C/N0, zero multipath
                    m_tally.cn0_sum[i] += f.cn0_sum;
                    m_tally.cn0_n[i] += c.los[i];
                    m_tally.error_hist[i * kBins] += c.los[i];
                }
                for (std::size_t sy = 0; multi && sy < n_sys; ++sy) {
                    SystemTally& st = m_tally.per_system[sy];
                    st.los[i] += f.los_sys[sy];
                    if (f.los_sys[sy] >= m_gc.min_los_satellites) ++st.available[i];
                    if (f.dop_sys[sy].valid) st.pdop_sum[i] += f.dop_sys[sy].pdop, ++st.pdop_n[i];
                    if (m_los_only) {
                        st.cn0_sum[i] += f.cn0_sum_sys[sy];
                        st.cn0_n[i] += f.los_sys[sy];
                        st.error_hist[i * kBins] += f.los_sys[sy];
                    }
                }
                if (m_position && m_los_only) solve_los_only(e, i, vis, f);
            }
        });
        for (std::size_t i : m_rx.series) {
            m_tally.epoch_rows[i].push_back(
                {e, c.los[i], c.nlos[i], c.blocked[i], figures_of(&c.los_bits[i * words]).dop});
            if (m_position)
                m_tally.position_rows[i].push_back(
                    {e, m_epoch_used[i], std::isfinite(m_epoch_error[i * 3]),
                     Vec3{m_epoch_error[i * 3], m_epoch_error[i * 3 + 1], m_epoch_error[i * 3 + 2]}});
        }
        m_tally.aggregate_s += seconds_between(t2, Clock::now());
    }

    /// σ of a satellite's pseudorange at C/N0 `cn0_dbhz` (gnss_receiver.hpp, pseudorange_sigma_m).
    double sigma_of(const Visible& v, double cn0_dbhz) const {
        return pseudorange_sigma_m(v.el_deg, cn0_dbhz, m_gc.sigma_zenith_m, m_gc.dll_bandwidth_hz, v.chip_rate_hz,
                                   m_gc.correlator_spacing_chips);
    }
    static double square(double x) { return x * x; }

    /// The seeded noise of a satellite's pseudorange at receiver i, epoch e (0 without gnss.pseudorange_noise):
    /// σ·seeded_normal(noise_seed, i, e, v.sat), with the key of (noise_seed, i, e) made once per receiver and epoch
    /// (noise_key) and shared by its satellites — the same bits.
    std::uint64_t noise_key(std::size_t e, std::size_t i) const {
        return seeded_key(std::uint64_t(m_gc.noise_seed), i, e);
    }
    double noise_m(std::uint64_t key, const Visible& v, double sigma_m) const {
        if (!m_gc.pseudorange_noise) return 0.0;
        return sigma_m * seeded_normal_of(key, v.sat);
    }

    /// Adds one epoch's solution of receiver i to its histograms.
    void add_solution(std::size_t i, int used, const std::optional<Vec3>& err) {
        m_epoch_used[i] = used;
        if (!err) return;
        ++m_tally.solutions[i];
        const double h = std::hypot(err->x, err->y), v = std::fabs(err->z);
        ++m_tally.horizontal_hist[i * kBins + std::size_t(bin_of(h))];
        ++m_tally.vertical_hist[i * kBins + std::size_t(bin_of(v))];
        m_epoch_error[i * 3] = err->x, m_epoch_error[i * 3 + 1] = err->y, m_epoch_error[i * 3 + 2] = err->z;
    }

    /// Line of sight only: zero biases; the LOS set's gain (cached with its figures) applied to the noise.
    void solve_los_only(std::size_t e, std::size_t i, const std::vector<Visible>& vis, const SetFigures& f) {
        const int used = int(f.sats.size());
        if (!f.solution) return add_solution(i, used, std::nullopt);
        const std::size_t n = f.sats.size();
        Vec3 err{0, 0, 0};
        const std::uint64_t key = m_gc.pseudorange_noise ? noise_key(e, i) : 0;
        if (m_gc.pseudorange_noise)
            for (std::size_t j = 0; j < n; ++j) {
                const double b = noise_m(key, vis[f.sats[j]], m_los_sigma[f.sats[j]]);
                err.x += f.gain[j] * b, err.y += f.gain[n + j] * b, err.z += f.gain[2 * n + j] * b;
            }
        add_solution(i, used, err);
    }

    /// Traced runs: every received satellite with a lock point, biased by its code multipath (NLOS) error, weighted
    /// by its traced C/N0 and elevation.
    void solve_traced(std::size_t e, std::size_t i, const std::vector<Visible>& vis,
                      std::vector<RangeMeasurement>& meas) {
        meas.clear();
        const std::size_t n_vis = m_counts.n_vis;
        const std::uint64_t key = m_gc.pseudorange_noise ? noise_key(e, i) : 0;
        for (std::size_t k = 0; k < n_vis; ++k) {
            const float b = m_counts.bias_m[i * n_vis + k];
            if (!std::isfinite(b)) continue;
            const Visible& v = vis[k];
            const double sigma = sigma_of(v, m_counts.cn0_dbhz[i * n_vis + k]);
            meas.push_back({v.direction, v.system, double(b) + noise_m(key, v, sigma), 1.0 / square(sigma)});
        }
        add_solution(i, int(meas.size()), position_error_m(meas, m_n_sys));
    }

    const Scenario& m_sc;
    const GnssConfig& m_gc;
    const BuiltScene& m_scene;
    const StudyReceivers& m_rx;
    const std::size_t m_n_rx;
    raytrace::Source m_source;
    const raytrace::TraceOptions m_options;
    const bool m_los_only;
    const double m_n0_dbw_hz;
    const int m_n_sys;      ///< systems (receiver clocks) of the study
    const bool m_position;  ///< gnss.position_error
    StudyTally& m_tally;
    EpochCounts m_counts;
    std::vector<double> m_epoch_error;  ///< this epoch's position error per receiver (x, y, z), NaN: no solution
    std::vector<int> m_epoch_used;
    std::vector<double> m_los_sigma;    ///< line of sight only: σ of each visible satellite this epoch
    std::map<Direction, std::shared_ptr<const Results>> m_traced;
    std::vector<std::shared_ptr<Results>> m_pool;  ///< result buffers, the first m_pool_used taken this epoch
    std::size_t m_pool_used = 0;
    std::map<Direction, std::shared_ptr<const std::vector<std::uint8_t>>> m_swept;
};

/// Several ephemeris files as one source (constellation.ephemeris = [...]): the satellites of each in turn; a
/// satellite whose id an earlier file already has is left out (reported).
class MergedEphemeris final : public geo::Ephemeris {
public:
    explicit MergedEphemeris(std::vector<std::unique_ptr<geo::Ephemeris>> parts) : m_parts(std::move(parts)) {
        std::map<std::string, std::string> seen;  // id → source
        for (std::size_t p = 0; p < m_parts.size(); ++p) {
            const geo::Ephemeris& e = *m_parts[p];
            m_source += (p ? " + " : "") + e.source();
            for (const auto& q : e.problems()) m_problems.push_back(q);
            for (std::size_t k = 0; k < e.size(); ++k) {
                const geo::SatelliteInfo& info = e.satellites()[k];
                const auto [it, fresh] = seen.emplace(info.id(), e.source());
                if (!fresh) {
                    m_problems.push_back(e.source() + ": " + info.id() + " is also in " + it->second +
                                         ": the earlier file's orbit is used");
                    continue;
                }
                m_satellites.push_back(info);
                m_index.emplace_back(p, k);
            }
        }
    }
    std::string kind() const override {
        std::string k;
        for (const auto& p : m_parts)
            if (k.find(p->kind()) == std::string::npos) k += (k.empty() ? "" : " + ") + p->kind();
        return k;
    }
    std::vector<std::string> span_warnings(const geo::UtcTime& first, const geo::UtcTime& last) const override {
        std::vector<std::string> out;
        for (const auto& p : m_parts)
            for (auto& w : p->span_warnings(first, last)) out.push_back(std::move(w));
        return out;
    }
    std::optional<Vec3> position_ecef(std::size_t index, const geo::UtcTime& t, std::string* why) const override {
        UMBRA_CHECK(index < m_index.size(), "satellite index out of range");
        return m_parts[m_index[index].first]->position_ecef(m_index[index].second, t, why);
    }

private:
    std::vector<std::unique_ptr<geo::Ephemeris>> m_parts;
    std::vector<std::pair<std::size_t, std::size_t>> m_index;  // (part, index in part)
};

}  // namespace

std::string system_tag(char system) {
    switch (system) {
        case 'G': return "gps";
        case 'R': return "glonass";
        case 'E': return "galileo";
        case 'C': return "beidou";
        case 'J': return "qzss";
        case 'I': return "navic";
        case 'S': return "sbas";
        default: return "unknown";
    }
}

StudySatellites load_satellites(const Scenario& sc, StageLog& log) {
    const auto& src = sc.source;
    StudySatellites out;
    const bool geostationary = !src.geostationary_lon_deg.empty();
    out.sources = geostationary ? "constellation.geostationary_lon_deg" : src.ephemeris_path;
    log.begin(geostationary ? "placing the geostationary satellites" : "reading the ephemeris " + out.sources);
    if (geostationary) {
        std::vector<geo::FixedSatellite> sats;
        for (double lon : src.geostationary_lon_deg) {
            char text[40];
            std::snprintf(text, sizeof text, "%.17g", lon);
            sats.push_back(
                geo::parse_geostationary_source(text, sc.location_of("constellation.geostationary_lon_deg")));
        }
        out.ephemeris = geo::fixed_ephemeris(std::move(sats), out.sources);
    } else if (src.ephemeris_paths.size() > 1) {
        std::vector<std::unique_ptr<geo::Ephemeris>> parts;
        for (const auto& path : src.ephemeris_paths)
            parts.push_back(load_ephemeris(path, ephemeris_format_name(src.ephemeris_format)));
        out.ephemeris = std::make_unique<MergedEphemeris>(std::move(parts));
        out.sources = out.ephemeris->source();
    } else {
        out.ephemeris = load_ephemeris(src.ephemeris_path, ephemeris_format_name(src.ephemeris_format));
    }
    try {
        out.chosen = geo::select_satellites(*out.ephemeris, src.satellites);
    } catch (const InputError& e) {
        throw InputError(sc.location_of("constellation.satellites"), e.message());
    }
    // constellation.systems keeps the satellites of the listed systems; a listed system without one is an error.
    const auto& infos = out.ephemeris->satellites();
    if (!src.systems.empty()) {
        std::vector<std::size_t> kept;
        for (std::size_t s : out.chosen)
            if (std::find(src.systems.begin(), src.systems.end(), infos[s].system) != src.systems.end())
                kept.push_back(s);
        for (char sys : src.systems)
            if (std::none_of(kept.begin(), kept.end(), [&](std::size_t s) { return infos[s].system == sys; }))
                throw InputError(sc.location_of("constellation.systems"),
                                 std::string("constellation.systems lists ") + geo::system_name(sys) +
                                     " but no selected satellite of " + out.sources + " is of that system");
        out.chosen = std::move(kept);
    }
    for (char sys : std::string("GRECJIS?"))
        if (std::any_of(out.chosen.begin(), out.chosen.end(), [&](std::size_t s) { return infos[s].system == sys; }))
            out.systems.push_back(sys);
    UMBRA_CHECK(out.systems.size() <= std::size_t(k_max_clocks), "at most 8 systems");
    log.end();
    out.problems = out.ephemeris->problems();
    for (const auto& p : out.problems) log.note("skipped: " + p);
    for (const auto& w : out.ephemeris->warnings()) out.problems.push_back(w), log.note("warning: " + w);
    return out;
}

StudyReceivers place_study_receivers(const Scenario& sc, const BuiltScene& scene, StageLog& log) {
    StudyReceivers out;
    log.begin("placing receivers");
    out.set = place_receivers(sc, scene.grid, scene.origin, scene.joined.buildings);
    log.end();
    const std::vector<Vec3>& positions = out.set.positions;
    out.sweep_order = morton_order(positions, sc.receivers.grid_spacing_m);
    out.sweep_positions.resize(positions.size());
    for (std::size_t k = 0; k < positions.size(); ++k) out.sweep_positions[k] = positions[out.sweep_order[k]];
    // Series receivers: the named points chosen by gnss.series_receivers (default: all of them).
    const auto& gc = sc.gnss;
    for (std::size_t i = 0; i < positions.size(); ++i) {
        const std::string& name = out.set.names[i];
        if (name.empty()) continue;
        if (std::find(gc.series_receivers.begin(), gc.series_receivers.end(), name) != gc.series_receivers.end())
            out.series.push_back(i);
    }
    return out;
}

StudySky sky_over_window(const Scenario& sc, const BuiltScene& scene, StudySatellites& sats, StageLog& log) {
    const auto& src = sc.source;
    const geo::Ephemeris& eph = *sats.ephemeris;
    StudySky sky;
    log.begin("satellite positions");
    const double origin_ground = modeling::terrain_height_at(scene.grid, scene.origin, 0, 0).value_or(0.0);
    if (scene.grid.crs_wkt.empty())
        throw InputError(sc.terrain.dem_label(), "the terrain has no CRS: satellites cannot be placed");
    sky.origin_geo = geo::geodetic_from_projected(scene.grid.crs_wkt, scene.origin.x, scene.origin.y, origin_ground);
    const geo::EnuFrame frame(sky.origin_geo);
    const double span = src.end.seconds_since(src.start);
    for (long k = 0; double(k) * src.step_s <= span + 1e-6; ++k)
        sky.epochs.push_back(src.start.plus_seconds(double(k) * src.step_s));
    sky.visible.resize(sky.epochs.size());
    if (!sky.epochs.empty())
        for (const auto& w : eph.span_warnings(sky.epochs.front(), sky.epochs.back())) {
            sats.problems.push_back(w);
            log.note("warning: " + w);
        }
    std::map<std::size_t, std::pair<int, std::string>> no_position;  // sat → (epochs, first reason)
    for (std::size_t e = 0; e < sky.epochs.size(); ++e) {
        for (std::size_t s : sats.chosen) {
            std::string why;
            const auto p = eph.position_ecef(s, sky.epochs[e], &why);
            if (!p) {
                auto& np = no_position[s];
                if (np.first++ == 0) np.second = geo::format_iso8601(sky.epochs[e]) + ": " + why;
                continue;
            }
            const geo::LookAngles la = geo::look_angles(frame, *p);
            if (la.el_deg < src.elevation_mask_deg) continue;
            const geo::SatelliteInfo& info = eph.satellites()[s];
            const char system = info.system;
            // GLONASS FDMA: the record's channel, else the nominal plan of its slot (TLE sets), else channel 0.
            const int channel = info.frequency_channel.value_or(geo::nominal_glonass_channel(info.prn).value_or(0));
            const geo::GnssSignal signal = geo::open_signal(system, channel);
            const int sys_index = int(std::find(sats.systems.begin(), sats.systems.end(), system) - sats.systems.begin());
            sky.visible[e].push_back({s, la.az_deg, la.el_deg, la.range_m, scene_direction(scene, la.az_deg, la.el_deg),
                                      src.eirp_given ? src.eirp_dbm - 30.0 : nominal_eirp_dbw(system), sys_index,
                                      signal.carrier_hz, sc.gnss.chip_rate_given ? sc.gnss.chip_rate_hz
                                                                                 : signal.chip_rate_hz});
            ++sky.visible_total;
        }
    }
    for (const auto& [s, np] : no_position) {
        sats.problems.push_back(eph.satellites()[s].label + ": no position at " + std::to_string(np.first) + " of " +
                                std::to_string(sky.epochs.size()) + " epochs (first " + np.second + ")");
        log.note("warning: " + sats.problems.back());
    }
    log.end();
    if (sky.visible_total == 0) {
        std::ostringstream os;
        os << "no satellite is above the elevation mask (" << src.elevation_mask_deg << "°) at any of the "
           << sky.epochs.size() << " epochs from " << geo::format_iso8601(src.start) << " to "
           << geo::format_iso8601(src.end) << " (" << sats.chosen.size() << " satellite(s) selected from "
           << sats.sources << ")";
        throw InputError(sc.location_of("constellation.start"), os.str());
    }
    return sky;
}

StudyTally trace_epochs(const Scenario& sc, const BuiltScene& scene, const StudyReceivers& receivers,
                        const StudySky& sky, const StudySource& source, StageLog& log) {
    int n_systems = 1;
    for (const auto& epoch : sky.visible)
        for (const Visible& v : epoch) n_systems = std::max(n_systems, v.system + 1);
    const std::size_t n_rx = receivers.set.positions.size();
    StudyTally tally;
    tally.available.assign(n_rx, 0);
    tally.los.assign(n_rx, 0);
    tally.nlos.assign(n_rx, 0);
    tally.blocked.assign(n_rx, 0);
    tally.pdop_n.assign(n_rx, 0);
    tally.cn0_n.assign(n_rx, 0);
    tally.pdop_sum.assign(n_rx, 0.0);
    tally.cn0_sum.assign(n_rx, 0.0);
    tally.error_hist.assign(n_rx * kBins, 0);
    if (n_systems > 1) {
        tally.per_system.resize(std::size_t(n_systems));
        for (SystemTally& st : tally.per_system) {
            for (auto* v : {&st.available, &st.los, &st.pdop_n, &st.cn0_n}) v->assign(n_rx, 0);
            st.pdop_sum.assign(n_rx, 0.0);
            st.cn0_sum.assign(n_rx, 0.0);
            st.error_hist.assign(n_rx * kBins, 0);
        }
    }
    if (sc.gnss.position_error) {
        tally.solutions.assign(n_rx, 0);
        tally.horizontal_hist.assign(n_rx * kBins, 0);
        tally.vertical_hist.assign(n_rx * kBins, 0);
    }
    EpochTracer tracer(sc, scene, receivers, source, n_systems, tally);
    log.begin("tracing " + std::to_string(sky.visible_total) + " satellite-epochs over " + std::to_string(n_rx) +
              " receivers");
    const std::size_t n_epochs = sky.epochs.size();
    for (std::size_t e = 0; e < n_epochs; ++e) {
        log.poll();
        tracer.epoch(e, sky.visible[e]);
        if (!log.quiet())
            std::cerr << "\r[umbra] epoch " << e + 1 << "/" << n_epochs << (e + 1 == n_epochs ? "\n" : "")
                      << std::flush;
    }
    log.end();
    return tally;
}

ReceiverFigures aggregate_receivers(const StudyTally& t, std::size_t n_epochs, const std::vector<char>& systems) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const std::size_t n_rx = t.available.size();
    ReceiverFigures f;
    for (auto* v : {&f.availability_pct, &f.mean_los, &f.mean_nlos_only, &f.mean_blocked, &f.mean_pdop,
                    &f.p95_multipath_m, &f.mean_cn0_dbhz})
        v->resize(n_rx);
    for (std::size_t i = 0; i < n_rx; ++i) {
        f.availability_pct[i] = 100.0 * t.available[i] / double(n_epochs);
        f.mean_los[i] = t.los[i] / double(n_epochs);
        f.mean_nlos_only[i] = t.nlos[i] / double(n_epochs);
        f.mean_blocked[i] = t.blocked[i] / double(n_epochs);
        f.mean_pdop[i] = t.pdop_n[i] ? t.pdop_sum[i] / t.pdop_n[i] : nan;
        f.p95_multipath_m[i] = percentile(&t.error_hist[i * kBins], 0.95);
        f.mean_cn0_dbhz[i] = t.cn0_n[i] ? t.cn0_sum[i] / t.cn0_n[i] : nan;
    }
    for (std::size_t sy = 0; sy < t.per_system.size(); ++sy) {
        const SystemTally& st = t.per_system[sy];
        ReceiverFigures::System fs;
        fs.name = system_tag(sy < systems.size() ? systems[sy] : '?');
        for (auto* v : {&fs.availability_pct, &fs.mean_los, &fs.mean_pdop, &fs.p95_multipath_m, &fs.mean_cn0_dbhz})
            v->resize(n_rx);
        for (std::size_t i = 0; i < n_rx; ++i) {
            fs.availability_pct[i] = 100.0 * st.available[i] / double(n_epochs);
            fs.mean_los[i] = st.los[i] / double(n_epochs);
            fs.mean_pdop[i] = st.pdop_n[i] ? st.pdop_sum[i] / st.pdop_n[i] : nan;
            fs.p95_multipath_m[i] = percentile(&st.error_hist[i * kBins], 0.95);
            fs.mean_cn0_dbhz[i] = st.cn0_n[i] ? st.cn0_sum[i] / st.cn0_n[i] : nan;
        }
        f.per_system.push_back(std::move(fs));
    }
    if (!t.solutions.empty()) {
        for (auto* v : {&f.solution_pct, &f.median_horizontal_error_m, &f.p95_horizontal_error_m,
                        &f.median_vertical_error_m, &f.p95_vertical_error_m})
            v->resize(n_rx);
        for (std::size_t i = 0; i < n_rx; ++i) {
            f.solution_pct[i] = 100.0 * t.solutions[i] / double(n_epochs);
            f.median_horizontal_error_m[i] = percentile(&t.horizontal_hist[i * kBins], 0.5);
            f.p95_horizontal_error_m[i] = percentile(&t.horizontal_hist[i * kBins], 0.95);
            f.median_vertical_error_m[i] = percentile(&t.vertical_hist[i * kBins], 0.5);
            f.p95_vertical_error_m[i] = percentile(&t.vertical_hist[i * kBins], 0.95);
        }
    }
    return f;
}

}  // namespace internal

RunResult run_gnss_study(const Scenario& sc, const RunOptions& options) {
    UMBRA_CHECK(sc.source.kind == SourceConfig::Kind::constellation, "run_gnss_study needs a [constellation]");
    namespace fs = std::filesystem;
    using namespace internal;
    const auto t_start = Clock::now();
    StageLog log(options.quiet);
    log.set_poll(options.poll);
    // The output folder first: a folder that cannot be written or another run's lock stops before any work.
    // (A distributed run's worker rank writes nothing and opens no folder: rank 0 holds it.)
    std::optional<OutputFolder> folder;
    if (options.distributed.writes_outputs)
        folder.emplace(options.out_dir, sc.path, [&log](const std::string& text) { log.note(text); });
    const fs::path out(options.out_dir);
    StageHooks hooks;
    hooks.begin = [&log](const std::string& name) { log.begin(name); };
    hooks.end = [&log] { log.end(); };
    hooks.note = [&log](const std::string& text) { log.note(text); };

    StudySatellites sats = load_satellites(sc, log);
    // A worker rank of a distributed run writes no summary: it skips the certificate (the mesh is the same).
    SceneBuildOptions build;
    build.certify = options.distributed.writes_outputs;
    // Rank 0 of a distributed study certifies on a thread beside the receivers, the sky and its work units
    // (docs/cluster.md, "Where the time goes"); the thread only fills the certificate.
    build.defer_certificate = bool(options.distributed.trace_study);
    const std::unique_ptr<BuiltScene> scene = build_scene(sc, hooks, build);
    std::future<double> certificate;
    if (scene->certificate_pending)
        certificate = std::async(std::launch::async, [&sc, &scene] {
            const auto t = std::chrono::steady_clock::now();
            certify_built_scene(sc, *scene);
            return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
        });
    const StudyReceivers receivers = place_study_receivers(sc, *scene, log);
    const StudySky sky = sky_over_window(sc, *scene, sats, log);
    const StudySource source{source_for(sc, *scene)};  // adapters.hpp
    StudyTally tally;
    if (options.distributed.trace_study) {  // tiles over MPI ranks (distributed.hpp, internal/distributed_study.hpp)
        log.begin("tracing " + std::to_string(sky.visible_total) + " satellite-epochs over " +
                  std::to_string(receivers.set.positions.size()) + " receivers (work units)");
        const bool root = options.distributed.trace_study(StudyTraceRequest{sc, *scene, receivers, sky, source}, tally);
        if (certificate.valid()) {
            const double s = certificate.get();
            log.note("certified the scene mesh beside the work units (" + std::to_string(s) + " s)");
            log.note(certificate_line(*scene));
        }
        log.end();
        if (!root) return {};
    } else {
        tally = trace_epochs(sc, *scene, receivers, sky, source, log);
    }
    const ReceiverFigures figures = aggregate_receivers(tally, sky.epochs.size(), sats.systems);
    const StudyResults results{sc, *scene, sats, receivers, sky, source, tally, figures};
    RunResult rr;
    geo::RasterGrid maps;  // gnss.tif's grid: a distributed study's tiles of it
    rr.outputs = write_study_outputs(results, out, log, options.distributed.more_outputs ? &maps : nullptr);
    if (options.distributed.more_outputs)  // a distributed study: its tiles, work unit files and their manifest
        for (const std::string& f : options.distributed.more_outputs(maps, scene->grid.crs_wkt)) rr.outputs.push_back(f);
    write_study_summary(results, out, log, seconds_between(t_start, Clock::now()), rr,
                        options.distributed.summary_section ? options.distributed.summary_section() : std::string());
    folder->commit(rr.outputs);  // manifest.json, last
    if (RunResults* keep = options.results) {
        const ReceiverSet& rs = receivers.set;
        *keep = RunResults{};
        keep->origin = scene->origin;
        keep->crs_wkt = scene->grid.crs_wkt;
        keep->positions = rs.positions;
        keep->names = rs.names;
        keep->cell = rs.cell;
        keep->coverage = rs.coverage.cells_only();
        keep->source = source.source;
        keep->figures = {{"availability_pct", figures.availability_pct}, {"mean_los", figures.mean_los},
                         {"mean_nlos_only", figures.mean_nlos_only},     {"mean_blocked", figures.mean_blocked},
                         {"mean_pdop", figures.mean_pdop},               {"p95_multipath_m", figures.p95_multipath_m},
                         {"mean_cn0_dbhz", figures.mean_cn0_dbhz}};
        for (const auto& fs : figures.per_system) {
            keep->figures.push_back({"availability_pct_" + fs.name, fs.availability_pct});
            keep->figures.push_back({"mean_pdop_" + fs.name, fs.mean_pdop});
        }
        if (!figures.solution_pct.empty()) {
            keep->figures.push_back({"solution_pct", figures.solution_pct});
            keep->figures.push_back({"median_horizontal_error_m", figures.median_horizontal_error_m});
            keep->figures.push_back({"p95_horizontal_error_m", figures.p95_horizontal_error_m});
            keep->figures.push_back({"median_vertical_error_m", figures.median_vertical_error_m});
            keep->figures.push_back({"p95_vertical_error_m", figures.p95_vertical_error_m});
        }
    }
    return rr;
}

}  // namespace umbra::scenarios
