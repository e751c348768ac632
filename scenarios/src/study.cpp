// GNSS over a scene: sky geometry from scene points, receiver models (DOP, C/N0, code multipath), the study run.
#include "umbra/scenarios/study.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <thread>

#include <cpl_string.h>
#include <gdal_priv.h>
#include <nlohmann/json.hpp>
#include <ogr_spatialref.h>

#include "internal/files.hpp"
#include "internal/gdal_util.hpp"
#include "umbra/base/error.hpp"
#include "umbra/geo/fixed_sources.hpp"
#include "umbra/geo/look_angles.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "internal/progress.hpp"
#include "internal/summary.hpp"

namespace umbra::scenarios {

namespace {
constexpr double k_c_m_s = 299792458.0;
constexpr double k_boltzmann = 1.380649e-23;

/// Runs f(begin, end) over [0, n) on `threads` threads (0: hardware concurrency).
template <class F>
void parallel_chunks(std::size_t n, int threads, F f) {
    unsigned t = threads > 0 ? unsigned(threads) : std::max(1u, std::thread::hardware_concurrency());
    t = unsigned(std::min<std::size_t>(t, std::max<std::size_t>(1, n / 64)));
    if (t <= 1) {
        f(std::size_t(0), n);
        return;
    }
    std::vector<std::thread> pool;
    const std::size_t chunk = (n + t - 1) / t;
    for (unsigned k = 0; k < t; ++k) {
        const std::size_t b = k * chunk, e = std::min(n, b + chunk);
        if (b < e) pool.emplace_back([=, &f] { f(b, e); });
    }
    for (auto& th : pool) th.join();
}

}  // namespace

// ---- geometry in the scene ----------------------------------------------------------------------------------------

Vec3 scene_direction(const BuiltScene& scene, double az_deg, double el_deg) {
    return geo::enu_direction_from_az_el(az_deg - scene.convergence_deg, el_deg);
}

bool line_of_sight(const BuiltScene& scene, const Vec3& point_local, const Vec3& direction) {
    return !scene.ray_scene->occluded(point_local, direction, raytrace::surface_offset_m(point_local), 1e6);
}

void los_sweep(const BuiltScene& scene, const std::vector<Vec3>& receivers, const Vec3& direction,
               std::vector<std::uint8_t>& los, int threads) {
    los.assign(receivers.size(), 0);
    const std::size_t blocks = (receivers.size() + 15) / 16;
    parallel_chunks(blocks, threads, [&](std::size_t b0, std::size_t b1) {
        Vec3 org[16], dir[16];
        double t_max[16];
        bool blocked[16];
        for (std::size_t b = b0; b < b1; ++b) {
            const std::size_t first = b * 16;
            const int count = int(std::min<std::size_t>(16, receivers.size() - first));
            for (int k = 0; k < count; ++k) {
                const Vec3& rx = receivers[first + std::size_t(k)];
                dir[k] = direction;
                t_max[k] = std::numeric_limits<double>::infinity();
                org[k] = rx + direction * raytrace::surface_offset_m(rx);
            }
            scene.ray_scene->occluded16(org, dir, t_max, count, blocked);
            for (int k = 0; k < count; ++k) los[first + std::size_t(k)] = blocked[k] ? 0 : 1;
        }
    });
}

SkyMask sky_mask(const BuiltScene& scene, const Vec3& point_local, int az_cells, int el_cells) {
    SkyMask m;
    m.az_cells = az_cells;
    m.el_cells = el_cells;
    m.blocked.assign(std::size_t(az_cells) * std::size_t(el_cells), 0);
    const double t_min = raytrace::surface_offset_m(point_local);
    std::vector<Vec3> origins(16, point_local), dirs(16);
    std::vector<double> t_max(16, 1e6);
    bool blocked[16];
    const std::size_t n = m.blocked.size();
    for (std::size_t base = 0; base < n; base += 16) {
        const int count = int(std::min<std::size_t>(16, n - base));
        for (int k = 0; k < count; ++k) {
            const std::size_t i = base + std::size_t(k);
            const double az = (double(i % std::size_t(az_cells)) + 0.5) * 360.0 / az_cells;
            const double el = (double(i / std::size_t(az_cells)) + 0.5) * 90.0 / el_cells;
            dirs[std::size_t(k)] = scene_direction(scene, az, el);
            // Packets start at t = 0: move the origin off the surface along the ray instead.
            origins[std::size_t(k)] = point_local + dirs[std::size_t(k)] * t_min;
        }
        scene.ray_scene->occluded16(origins.data(), dirs.data(), t_max.data(), count, blocked);
        for (int k = 0; k < count; ++k) m.blocked[base + std::size_t(k)] = blocked[k] ? 1 : 0;
    }
    return m;
}

ScenePoint place_point(const BuiltScene& scene, const Vec2& scene_xy, double height_above_surface_m,
                       double geoid_undulation_m) {
    const double x = scene_xy.x - scene.origin.x, y = scene_xy.y - scene.origin.y;
    const auto surface = surface_height_at(scene, x, y);
    if (!surface) {
        const auto& g = scene.grid;
        std::ostringstream os;
        os.precision(10);
        os << "the site (" << scene_xy.x << ", " << scene_xy.y << ") is outside the scene's terrain [" << g.origin_x
           << ", " << g.origin_y - g.rows * g.cell_dy << ", " << g.origin_x + g.cols * g.cell_dx << ", " << g.origin_y
           << "] or over a void";
        throw InputError(g.source, os.str());
    }
    ScenePoint p;
    p.scene_xy = scene_xy;
    p.local = {x, y, *surface + height_above_surface_m};
    if (scene.grid.crs_wkt.empty()) throw InputError(scene.grid.source, "the terrain has no CRS: no WGS84 position");
    p.geodetic = geo::geodetic_from_crs(scene.grid.crs_wkt, scene_xy.x, scene_xy.y, p.local.z + geoid_undulation_m);
    return p;
}

// ---- receiver models ----------------------------------------------------------------------------------------------

Dop dop_from_directions(const std::vector<Vec3>& directions) {
    Dop out;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    out.gdop = out.pdop = out.hdop = out.vdop = out.tdop = nan;
    if (directions.size() < 4) return out;
    // Normal matrix N = GᵀG, then its inverse by Gauss–Jordan with partial pivoting.
    double a[4][8] = {};
    for (const Vec3& e : directions) {
        const double row[4] = {-e.x, -e.y, -e.z, 1.0};
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) a[i][j] += row[i] * row[j];
    }
    double scale = 0;
    for (int i = 0; i < 4; ++i) scale = std::max(scale, a[i][i]);
    for (int i = 0; i < 4; ++i) a[i][4 + i] = 1.0;
    for (int c = 0; c < 4; ++c) {
        int p = c;
        for (int r = c + 1; r < 4; ++r)
            if (std::fabs(a[r][c]) > std::fabs(a[p][c])) p = r;
        if (std::fabs(a[p][c]) < 1e-12 * scale) return out;  // singular: e.g. all satellites on one cone
        if (p != c)
            for (int k = 0; k < 8; ++k) std::swap(a[p][k], a[c][k]);
        const double inv = 1.0 / a[c][c];
        for (int k = 0; k < 8; ++k) a[c][k] *= inv;
        for (int r = 0; r < 4; ++r) {
            if (r == c) continue;
            const double f = a[r][c];
            for (int k = 0; k < 8; ++k) a[r][k] -= f * a[c][k];
        }
    }
    const double q11 = a[0][4], q22 = a[1][5], q33 = a[2][6], q44 = a[3][7];
    if (!(q11 > 0 && q22 > 0 && q33 > 0 && q44 > 0)) return out;
    out.valid = true;
    out.gdop = std::sqrt(q11 + q22 + q33 + q44);
    out.pdop = std::sqrt(q11 + q22 + q33);
    out.hdop = std::sqrt(q11 + q22);
    out.vdop = std::sqrt(q33);
    out.tdop = std::sqrt(q44);
    return out;
}

namespace {
inline double triangle(double x) {
    x = std::fabs(x);
    return x < 1.0 ? 1.0 - x : 0.0;
}
}  // namespace

double code_multipath_error_m(const std::vector<CodePath>& paths, double chip_rate_hz, double spacing_chips) {
    if (paths.empty()) return std::numeric_limits<double>::quiet_NaN();
    UMBRA_CHECK(chip_rate_hz > 0 && spacing_chips > 0, "chip rate and correlator spacing must be positive");
    const double half = 0.5 * spacing_chips;
    // Delays in chips; the discriminator D(ε) = |E(ε)|² − |L(ε)|² rises through its stable zero.
    std::vector<double> tau(paths.size());
    std::size_t strongest = 0;
    for (std::size_t i = 0; i < paths.size(); ++i) {
        tau[i] = paths[i].delay_s * chip_rate_hz;
        if (std::abs(paths[i].amplitude) > std::abs(paths[strongest].amplitude)) strongest = i;
    }
    if (paths.size() == 1) return paths[0].delay_s * k_c_m_s;
    auto discriminator = [&](double eps) {
        std::complex<double> e, l;
        for (std::size_t i = 0; i < paths.size(); ++i) {
            e += paths[i].amplitude * triangle(eps - half - tau[i]);
            l += paths[i].amplitude * triangle(eps + half - tau[i]);
        }
        return std::norm(e) - std::norm(l);
    };
    // Walk from the strongest path towards the zero crossing, then bisect.
    const double h = std::min(spacing_chips / 8.0, 0.1);
    double a = tau[strongest];
    double da = discriminator(a);
    if (da == 0.0) return a / chip_rate_hz * k_c_m_s;
    const double dir = da > 0 ? -1.0 : 1.0;
    double b = a;
    double db = da;
    const double limit = 2.0 + spacing_chips;
    for (double walked = 0; walked < limit; walked += h) {
        b = a + dir * h;
        db = discriminator(b);
        if ((db > 0) != (da > 0) || db == 0.0) break;
        a = b;
        da = db;
    }
    if ((db > 0) == (da > 0) && db != 0.0) return std::numeric_limits<double>::quiet_NaN();  // no lock point
    if (db == 0.0) return b / chip_rate_hz * k_c_m_s;
    // The zero inside the bracket, exactly: the triangle correlation is piecewise linear with knots at
    // ε = τ_i ± d/2 + {−1, 0, 1}, so between consecutive knots E(ε) and L(ε) are linear and D(ε) is a quadratic.
    // Narrow the bracket to the piece holding the sign change, then solve that quadratic (fitted through three
    // points, exact up to rounding). This replaces ~20 bisection steps: the study calls this once per receiver,
    // satellite and epoch (issue 6's speed target).
    double lo = std::min(a, b), hi = std::max(a, b);
    double d_lo = lo == a ? da : db, d_hi = lo == a ? db : da;
    // Up to 8 paths (the usual case) the knots sit on the stack; with more, bisection below finds the piece.
    constexpr std::size_t kMaxKnotPaths = 8;
    const bool by_knots = paths.size() <= kMaxKnotPaths;
    double knots[6 * kMaxKnotPaths];
    std::size_t n_knots = 0;
    for (std::size_t i = 0; by_knots && i < paths.size(); ++i)
        for (double side : {-half, half})
            for (double k : {-1.0, 0.0, 1.0}) {
                const double x = tau[i] + side + k;
                if (x > lo && x < hi) knots[n_knots++] = x;
            }
    std::sort(knots, knots + n_knots);
    for (std::size_t k = 0; k < n_knots; ++k) {
        const double dk = discriminator(knots[k]);
        if (dk == 0.0) return knots[k] / chip_rate_hz * k_c_m_s;
        if ((dk > 0) == (d_lo > 0)) lo = knots[k], d_lo = dk;
        else {
            hi = knots[k], d_hi = dk;
            break;
        }
    }
    if (!by_knots)
        for (int it = 0; it < 60 && hi - lo > 1e-7; ++it) {  // 1e-7 chip: 0.03 mm at 1.023 Mchip/s
            const double mid = 0.5 * (lo + hi);
            const double dm = discriminator(mid);
            if ((dm > 0) == (d_lo > 0)) lo = mid, d_lo = dm;
            else hi = mid, d_hi = dm;
        }
    // D(lo + t) = q2 t² + q1 t + d_lo on [0, w], through D at lo, the middle and hi.
    const double w = hi - lo;
    const double d_mid = discriminator(lo + 0.5 * w);
    const double q2 = 2.0 * (d_hi - 2.0 * d_mid + d_lo) / (w * w);
    const double q1 = (4.0 * d_mid - d_hi - 3.0 * d_lo) / w;
    double t = 0.5 * w;
    if (std::fabs(q2) * w < 1e-12 * (std::fabs(q1) + std::fabs(d_lo) / w)) {
        t = -d_lo / q1;
    } else {
        const double disc = std::max(0.0, q1 * q1 - 4.0 * q2 * d_lo);
        const double qq = -0.5 * (q1 + std::copysign(std::sqrt(disc), q1));  // stable roots: qq/q2 and d_lo/qq
        const double r1 = qq / q2, r2 = qq != 0.0 ? d_lo / qq : r1;
        t = (r1 >= -1e-12 * w && r1 <= w * (1 + 1e-12)) ? r1 : r2;
    }
    t = std::clamp(t, 0.0, w);
    return (lo + t) / chip_rate_hz * k_c_m_s;
}

double noise_density_dbw_hz(double antenna_noise_temperature_k, double noise_figure_db) {
    const double t_sys = antenna_noise_temperature_k + 290.0 * (std::pow(10.0, noise_figure_db / 10.0) - 1.0);
    return 10.0 * std::log10(k_boltzmann * std::max(t_sys, 1e-3));
}

double nominal_eirp_dbw(char system) {
    // Nominal open-signal EIRP near the edge of coverage, chosen so that a 0 dBi antenna receives about each
    // system's specified minimum power (GPS L1 C/A −158.5 dBW, IS-GPS-200 §3.3.1.6; Galileo E1 −157 dBW; GLONASS
    // −161 dBW; BeiDou B1I −163 dBW) at the largest slant range.
    switch (system) {
        case 'R': return 25.0;
        case 'E': return 27.5;
        case 'C': return 25.5;
        case 'I': return 26.0;
        case 'S': return 27.0;
        default: return 26.8;  // GPS, QZSS, unknown
    }
}

std::unique_ptr<geo::Ephemeris> load_ephemeris(const std::string& path, const std::string& format) {
    std::string f = format;
    if (f == "auto" || f.empty()) {
        std::ifstream in(path, std::ios::binary);
        if (!in) throw InputError(path, "cannot open the ephemeris file");
        std::string first;
        std::getline(in, first);
        if (first.size() >= 2 && first[0] == '#' && (first[1] == 'c' || first[1] == 'd')) f = "sp3";
        else if (first.find("RINEX VERSION / TYPE") != std::string::npos) f = "rinex";
        else f = "tle";
    }
    if (f == "sp3") return geo::load_sp3(path);
    if (f == "rinex") return geo::load_rinex_nav(path);
    if (f == "tle") return geo::load_tle(path);
    throw InputError(path, "ephemeris format \"" + format + "\" is not one of auto, tle, rinex, sp3");
}

// ---- the study ----------------------------------------------------------------------------------------------------

namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

using StudyStages = internal::StageLog;

/// |error| histogram for percentiles without keeping every value: bin 0 = exactly zero (a lone LOS path: below
/// 1 µm), bin 1 = (0, 1 cm), then 62 log-spaced bins up to 1 km (×1.2 each, ~20 % resolution; the percentile is
/// interpolated geometrically inside its bin); the last bin also holds anything larger.
constexpr int kBins = 64;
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

/// A satellite above the mask at one epoch.
struct Visible {
    std::size_t sat;       ///< index into the ephemeris
    double az_deg, el_deg, range_m;
    Vec3 direction;        ///< local frame, towards the satellite
    double eirp_dbw;
};

/// One (epoch, satellite) outcome at a series receiver.
struct SeriesRow {
    std::size_t epoch, sat;
    double az_deg, el_deg, range_m;
    int state;             ///< 1 LOS, 2 NLOS-only, 0 blocked
    std::size_t n_paths;
    double path_gain_db, cn0_dbhz, multipath_m, nlos_excess_m;
};

std::string safe_name(const std::string& s) {
    std::string out;
    for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
    return out.empty() ? "point" : out;
}

std::string fmt(double v, int decimals) {
    if (!std::isfinite(v)) return "";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    return buf;
}

/// Multi-band Float32 GeoTIFF (NoData −9999), written beside and renamed.
void write_layers_geotiff(const std::string& path, const std::vector<std::pair<std::string, const MapLayer*>>& bands,
                          const std::string& crs_wkt) {
    UMBRA_CHECK(!bands.empty(), "no band to write");
    const MapLayer& g = *bands.front().second;
    internal::ensure_gdal_registered();
    internal::GdalErrorScope errors;
    GDALDriver* drv = GetGDALDriverManager()->GetDriverByName("GTiff");
    if (!drv) throw InputError(path, "GDAL has no GTiff driver");
    const std::string temp = internal::make_temp_beside(path);
    internal::TempGuard guard(temp);
    char** opts = CSLSetNameValue(nullptr, "COMPRESS", "LZW");
    GDALDataset* ds = drv->Create(temp.c_str(), g.cols, g.rows, int(bands.size()), GDT_Float32, opts);
    CSLDestroy(opts);
    if (!ds) throw InputError(path, "cannot create the GeoTIFF: " + errors.last_message());
    double gt[6] = {g.origin_x, g.spacing_m, 0, g.origin_y, 0, -g.spacing_m};
    ds->SetGeoTransform(gt);
    if (!crs_wkt.empty()) ds->SetProjection(crs_wkt.c_str());
    bool ok = true;
    for (std::size_t b = 0; b < bands.size(); ++b) {
        std::vector<float> v = bands[b].second->values;
        for (float& x : v)
            if (std::isnan(x)) x = -9999.0f;
        GDALRasterBand* band = ds->GetRasterBand(int(b) + 1);
        band->SetNoDataValue(-9999.0);
        band->SetDescription(bands[b].first.c_str());
        ok = ok && band->RasterIO(GF_Write, 0, 0, g.cols, g.rows, v.data(), g.cols, g.rows, GDT_Float32, 0, 0,
                                  nullptr) == CE_None;
    }
    GDALClose(ds);
    if (!ok || errors.failed()) throw InputError(path, "cannot write the GeoTIFF: " + errors.last_message());
    internal::commit_temp(temp, path);
    guard.release();
}

/// The 2nd–98th percentile range of the finite values (for map colour scales).
std::pair<double, double> robust_range(const std::vector<float>& v, double floor_lo, double min_span) {
    std::vector<float> f;
    for (float x : v)
        if (std::isfinite(x)) f.push_back(x);
    if (f.empty()) return {floor_lo, floor_lo + min_span};
    std::sort(f.begin(), f.end());
    double lo = f[std::size_t(0.02 * double(f.size() - 1))], hi = f[std::size_t(0.98 * double(f.size() - 1))];
    lo = std::max(lo, floor_lo);
    if (hi - lo < min_span) hi = lo + min_span;
    return {lo, hi};
}

}  // namespace

RunResult run_gnss_study(const Scenario& sc, const RunOptions& options) {
    UMBRA_CHECK(sc.source.kind == SourceConfig::Kind::constellation, "run_gnss_study needs a [constellation]");
    namespace fs = std::filesystem;
    const auto t_start = Clock::now();
    StudyStages stages(options.quiet);
    std::error_code ec;
    fs::create_directories(options.out_dir, ec);
    if (ec) throw InputError(options.out_dir, "cannot create the output folder: " + ec.message());
    const fs::path out(options.out_dir);
    const auto& src = sc.source;
    const auto& gc = sc.gnss;

    // 1. Satellites.
    const bool geostationary = !src.geostationary_lon_deg.empty();
    const std::string sources = geostationary ? "constellation.geostationary_lon_deg" : src.ephemeris_path;
    stages.begin(geostationary ? "placing the geostationary satellites" : "reading the ephemeris " + sources);
    std::unique_ptr<geo::Ephemeris> eph;
    if (geostationary) {
        std::vector<geo::FixedSatellite> sats;
        for (double lon : src.geostationary_lon_deg) {
            char text[40];
            std::snprintf(text, sizeof text, "%.17g", lon);
            sats.push_back(
                geo::parse_geostationary_source(text, sc.location_of("constellation.geostationary_lon_deg")));
        }
        eph = geo::fixed_ephemeris(std::move(sats), sources);
    } else {
        eph = load_ephemeris(src.ephemeris_path, ephemeris_format_name(src.ephemeris_format));
    }
    std::vector<std::size_t> chosen;
    try {
        chosen = geo::select_satellites(*eph, src.satellites);
    } catch (const InputError& e) {
        throw InputError(sc.location_of("constellation.satellites"), e.message());
    }
    stages.end();
    std::vector<std::string> problems = eph->problems();
    for (const auto& p : problems) stages.note("skipped: " + p);

    // 2. Scene (once) and receivers.
    StageHooks hooks;
    hooks.begin = [&stages](const std::string& name) { stages.begin(name); };
    hooks.end = [&stages] { stages.end(); };
    hooks.note = [&stages](const std::string& text) { stages.note(text); };
    const std::unique_ptr<BuiltScene> built = build_scene(sc, hooks);
    const BuiltScene& scene = *built;
    stages.begin("placing receivers");
    ReceiverSet rs = place_receivers(sc, scene.grid, scene.origin, scene.joined.buildings);
    stages.end();
    const std::size_t n_rx = rs.positions.size();
    // Line-of-sight sweeps cast their 16-ray packets over receivers in Morton (Z-curve) order of their cells: a
    // packet of parallel rays from a compact 4 × 4 patch stays coherent in Embree's BVH (a row of 16 is 16 cells long).
    std::vector<std::size_t> sweep_order(n_rx);
    std::vector<Vec3> sweep_positions(n_rx);
    {
        auto spread = [](std::uint32_t v) {
            std::uint64_t x = v;
            x = (x | (x << 16)) & 0x0000FFFF0000FFFFull;
            x = (x | (x << 8)) & 0x00FF00FF00FF00FFull;
            x = (x | (x << 4)) & 0x0F0F0F0F0F0F0F0Full;
            x = (x | (x << 2)) & 0x3333333333333333ull;
            x = (x | (x << 1)) & 0x5555555555555555ull;
            return x;
        };
        const double cell = sc.receivers.grid_spacing_m;
        double xmin = 1e300, ymin = 1e300;
        for (const Vec3& p : rs.positions) xmin = std::min(xmin, p.x), ymin = std::min(ymin, p.y);
        std::vector<std::pair<std::uint64_t, std::size_t>> keys(n_rx);
        for (std::size_t i = 0; i < n_rx; ++i) {
            const auto cx = std::uint32_t(std::max(0.0, (rs.positions[i].x - xmin) / cell));
            const auto cy = std::uint32_t(std::max(0.0, (rs.positions[i].y - ymin) / cell));
            keys[i] = {spread(cx) | (spread(cy) << 1), i};
        }
        std::sort(keys.begin(), keys.end());
        for (std::size_t k = 0; k < n_rx; ++k) {
            sweep_order[k] = keys[k].second;
            sweep_positions[k] = rs.positions[keys[k].second];
        }
    }

    // Series receivers: the named points chosen by gnss.series_receivers (default: all of them).
    std::vector<std::size_t> series_rx;
    for (std::size_t i = 0; i < n_rx; ++i) {
        if (rs.names[i].empty()) continue;
        if (!gc.series_given ||
            std::find(gc.series_receivers.begin(), gc.series_receivers.end(), rs.names[i]) != gc.series_receivers.end())
            series_rx.push_back(i);
    }

    // 3. Epochs and the satellites above the mask, seen from the scene's origin.
    stages.begin("satellite positions");
    const double origin_ground = modeling::terrain_height_at(scene.grid, scene.origin, 0, 0).value_or(0.0);
    if (scene.grid.crs_wkt.empty()) throw InputError(sc.terrain.dem_path, "the terrain has no CRS: satellites cannot be placed");
    const geo::GeodeticPoint origin_geo =
        geo::geodetic_from_crs(scene.grid.crs_wkt, scene.origin.x, scene.origin.y, origin_ground);
    const geo::EnuFrame frame(origin_geo);
    std::vector<geo::UtcTime> epochs;
    const double span = src.end.seconds_since(src.start);
    for (long k = 0; double(k) * src.step_s <= span + 1e-6; ++k) epochs.push_back(src.start.plus_seconds(double(k) * src.step_s));
    std::vector<std::vector<Visible>> visible(epochs.size());
    std::map<std::size_t, std::pair<int, std::string>> no_position;  // sat → (epochs, first reason)
    std::size_t visible_total = 0;
    for (std::size_t e = 0; e < epochs.size(); ++e) {
        for (std::size_t s : chosen) {
            std::string why;
            const auto p = eph->position_ecef(s, epochs[e], &why);
            if (!p) {
                auto& np = no_position[s];
                if (np.first++ == 0) np.second = geo::format_iso8601(epochs[e]) + ": " + why;
                continue;
            }
            const geo::LookAngles la = geo::look_angles(frame, *p);
            if (la.el_deg < src.elevation_mask_deg) continue;
            const char system = eph->satellites()[s].system;
            visible[e].push_back({s, la.az_deg, la.el_deg, la.range_m, scene_direction(scene, la.az_deg, la.el_deg),
                                  src.eirp_given ? src.eirp_dbm - 30.0 : nominal_eirp_dbw(system)});
            ++visible_total;
        }
    }
    for (const auto& [s, np] : no_position) {
        problems.push_back(eph->satellites()[s].name + ": no position at " + std::to_string(np.first) + " of " +
                           std::to_string(epochs.size()) + " epochs (first " + np.second + ")");
        stages.note("warning: " + problems.back());
    }
    stages.end();
    if (visible_total == 0) {
        std::ostringstream os;
        os << "no satellite is above the elevation mask (" << src.elevation_mask_deg << "°) at any of the "
           << epochs.size() << " epochs from " << geo::format_iso8601(src.start) << " to "
           << geo::format_iso8601(src.end) << " (" << chosen.size() << " satellite(s) selected from "
           << sources << ")";
        throw InputError(sc.location_of("constellation.start"), os.str());
    }

    // 4. Trace every (epoch, satellite) direction once over all receivers; aggregate per receiver.
    const double n0_dbw_hz = noise_density_dbw_hz(gc.antenna_noise_temperature_k, gc.noise_figure_db);
    const bool los_only = !sc.trace.reflections && !sc.trace.diffraction;
    raytrace::TraceOptions to = trace_options(sc.trace);
    raytrace::Source source = source_for(sc, scene);  // the plane-wave template: direction, range, EIRP per satellite

    std::vector<std::uint32_t> avail(n_rx, 0), los_sum(n_rx, 0), nlos_sum(n_rx, 0), blocked_sum(n_rx, 0);
    std::vector<std::uint32_t> pdop_n(n_rx, 0), cn0_n(n_rx, 0);
    std::vector<double> pdop_sum(n_rx, 0.0), cn0_sum(n_rx, 0.0);
    std::vector<std::uint32_t> hist(n_rx * kBins, 0);
    // Per receiver and epoch: which of the epoch's satellites are in LOS (bit k = visible[e][k]); DOP and LOS C/N0
    // sums are computed once per distinct set (most receivers of an open area share the full set).
    std::vector<std::uint64_t> los_bits;
    std::size_t words = 1;
    std::vector<std::uint16_t> epoch_los(n_rx, 0), epoch_nlos(n_rx, 0), epoch_blocked(n_rx, 0);
    std::map<std::size_t, std::vector<SeriesRow>> series;  // receiver → rows
    struct EpochRow {
        std::size_t epoch;
        int los, nlos, blocked;
        Dop dop;
    };
    std::map<std::size_t, std::vector<EpochRow>> epoch_rows;
    std::uint64_t evaluations = 0, los_evaluations = 0, traces = 0;
    double trace_s = 0, aggregate_s = 0;

    stages.begin("tracing " + std::to_string(visible_total) + " satellite-epochs over " + std::to_string(n_rx) +
                 " receivers");
    for (std::size_t e = 0; e < epochs.size(); ++e) {
        words = std::max<std::size_t>(1, (visible[e].size() + 63) / 64);
        los_bits.assign(n_rx * words, 0);
        std::fill(epoch_los.begin(), epoch_los.end(), 0);
        std::fill(epoch_nlos.begin(), epoch_nlos.end(), 0);
        std::fill(epoch_blocked.begin(), epoch_blocked.end(), 0);
        // Distinct directions only: two entries with the same direction (a satellite listed twice) share a trace.
        std::map<std::pair<double, double>, std::shared_ptr<const std::vector<raytrace::ReceiverResult>>> traced;
        std::map<std::pair<double, double>, std::shared_ptr<const std::vector<std::uint8_t>>> swept;
        for (std::size_t vk = 0; vk < visible[e].size(); ++vk) {
            const Visible& v = visible[e][vk];
            const std::size_t word = vk / 64;
            const std::uint64_t bit = std::uint64_t(1) << (vk % 64);
            source.direction_to_source = v.direction;
            source.range_m = v.range_m;
            source.eirp_dbm = v.eirp_dbw + 30.0;
            const auto t0 = Clock::now();
            auto t1 = t0;
            if (!los_only) {
                auto& slot = traced[{v.az_deg, v.el_deg}];
                if (!slot) {
                    slot = std::make_shared<const std::vector<raytrace::ReceiverResult>>(
                        raytrace::trace(*scene.ray_scene, source, rs.positions, to));
                    ++traces;
                }
                t1 = Clock::now();
                const std::vector<raytrace::ReceiverResult>& res = *slot;
                parallel_chunks(n_rx, sc.trace.threads, [&](std::size_t b, std::size_t end) {
                    std::vector<CodePath> cp;
                    for (std::size_t i = b; i < end; ++i) {
                        const raytrace::ReceiverResult& r = res[i];
                        if (r.los) {
                            ++epoch_los[i];
                            los_bits[i * words + word] |= bit;
                        } else if (!r.paths.empty()) {
                            ++epoch_nlos[i];
                        } else {
                            ++epoch_blocked[i];
                            continue;
                        }
                        const double cn0 = v.eirp_dbw + r.path_gain_db + gc.antenna_gain_dbi - n0_dbw_hz;
                        cn0_sum[i] += cn0;
                        ++cn0_n[i];
                        double mp = 0;
                        if (r.paths.size() > 1 || !r.los) {
                            cp.clear();
                            for (const auto& p : r.paths) cp.push_back({p.excess_delay_s, p.amplitude});
                            mp = code_multipath_error_m(cp, gc.chip_rate_hz, gc.correlator_spacing_chips);
                        }
                        if (std::isfinite(mp)) ++hist[i * kBins + std::size_t(bin_of(std::fabs(mp)))];
                    }
                });
            } else {
                // Line of sight only: the tracer's first stage without its per-receiver path records. A LOS
                // satellite arrives with the free-space gain at its range, co-polarized, and no multipath.
                auto& slot = swept[{v.az_deg, v.el_deg}];
                if (!slot) {
                    std::vector<std::uint8_t> sorted;
                    los_sweep(scene, sweep_positions, v.direction, sorted, sc.trace.threads);
                    auto flags = std::make_shared<std::vector<std::uint8_t>>(n_rx);
                    for (std::size_t k = 0; k < n_rx; ++k) (*flags)[sweep_order[k]] = sorted[k];
                    slot = flags;
                    ++traces;
                }
                t1 = Clock::now();
                const std::vector<std::uint8_t>& los = *slot;
                for (std::size_t i = 0; i < n_rx; ++i) {
                    if (los[i]) {
                        ++epoch_los[i];
                        los_bits[i * words + word] |= bit;
                    } else {
                        ++epoch_blocked[i];
                    }
                }
            }
            evaluations += n_rx;
            // Series receivers: their full path records (cheap: a few receivers).
            std::vector<raytrace::ReceiverResult> series_res;
            if (!series_rx.empty()) {
                if (!los_only) {
                    for (std::size_t i : series_rx) series_res.push_back((*traced[{v.az_deg, v.el_deg}])[i]);
                } else {
                    std::vector<Vec3> pos;
                    for (std::size_t i : series_rx) pos.push_back(rs.positions[i]);
                    series_res = raytrace::trace(*scene.ray_scene, source, pos, to);
                }
            }
            for (std::size_t k = 0; k < series_rx.size(); ++k) {
                const std::size_t i = series_rx[k];
                const auto& r = series_res[k];
                SeriesRow row{e, v.sat, v.az_deg, v.el_deg, v.range_m, r.los ? 1 : (r.paths.empty() ? 0 : 2), r.paths.size(),
                              r.paths.empty() ? std::numeric_limits<double>::quiet_NaN() : r.path_gain_db,
                              std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN(),
                              std::numeric_limits<double>::quiet_NaN()};
                if (!r.paths.empty()) {
                    row.cn0_dbhz = v.eirp_dbw + r.path_gain_db + gc.antenna_gain_dbi - n0_dbw_hz;
                    std::vector<CodePath> cp;
                    double strongest = -1;
                    for (const auto& p : r.paths) {
                        cp.push_back({p.excess_delay_s, p.amplitude});
                        if (p.type != raytrace::PathType::los && std::abs(p.amplitude) > strongest) {
                            strongest = std::abs(p.amplitude);
                            row.nlos_excess_m = p.excess_delay_s * k_c_m_s;
                        }
                    }
                    row.multipath_m = code_multipath_error_m(cp, gc.chip_rate_hz, gc.correlator_spacing_chips);
                }
                series[i].push_back(row);
            }
            trace_s += std::chrono::duration<double>(t1 - t0).count();
            aggregate_s += std::chrono::duration<double>(Clock::now() - t1).count();
        }
        // The epoch's DOP and availability per receiver, once per distinct LOS set.
        const auto t2 = Clock::now();
        const std::vector<Visible>& vis = visible[e];
        std::vector<double> los_cn0(vis.size());  // line-of-sight-only runs: free-space C/N0 per satellite
        for (std::size_t k = 0; k < vis.size(); ++k)
            los_cn0[k] = vis[k].eirp_dbw + raytrace::free_space_path_gain_db(vis[k].range_m, src.frequency_hz) +
                         gc.antenna_gain_dbi - n0_dbw_hz;
        struct SetFigures {
            Dop dop;
            double cn0_sum = 0;
        };
        auto figures_of = [&](const std::uint64_t* bits) {
            SetFigures f;
            std::vector<Vec3> dirs;
            for (std::size_t k = 0; k < vis.size(); ++k)
                if (bits[k / 64] >> (k % 64) & 1u) dirs.push_back(vis[k].direction), f.cn0_sum += los_cn0[k];
            f.dop = dop_from_directions(dirs);
            return f;
        };
        std::uint64_t epoch_los_total = 0;
        for (std::size_t i = 0; i < n_rx; ++i) epoch_los_total += epoch_los[i];
        los_evaluations += epoch_los_total;
        parallel_chunks(n_rx, sc.trace.threads, [&](std::size_t b, std::size_t end) {
            std::map<std::vector<std::uint64_t>, SetFigures> cache;
            std::vector<std::uint64_t> key(words);
            for (std::size_t i = b; i < end; ++i) {
                los_sum[i] += epoch_los[i];
                nlos_sum[i] += epoch_nlos[i];
                blocked_sum[i] += epoch_blocked[i];
                if (epoch_los[i] >= gc.min_los_satellites) ++avail[i];
                if (epoch_los[i] == 0) continue;
                std::copy(&los_bits[i * words], &los_bits[i * words] + words, key.begin());
                auto it = cache.find(key);
                if (it == cache.end()) it = cache.emplace(key, figures_of(&los_bits[i * words])).first;
                const SetFigures& f = it->second;
                if (f.dop.valid) pdop_sum[i] += f.dop.pdop, ++pdop_n[i];
                if (los_only) {  // every LOS satellite: free-space C/N0, zero multipath
                    cn0_sum[i] += f.cn0_sum;
                    cn0_n[i] += epoch_los[i];
                    hist[i * kBins] += epoch_los[i];
                }
            }
        });
        for (std::size_t i : series_rx)
            epoch_rows[i].push_back({e, epoch_los[i], epoch_nlos[i], epoch_blocked[i],
                                     figures_of(&los_bits[i * words]).dop});
        aggregate_s += std::chrono::duration<double>(Clock::now() - t2).count();
        if (!options.quiet) {
            std::cerr << "\r[umbra] epoch " << e + 1 << "/" << epochs.size() << (e + 1 == epochs.size() ? "\n" : "")
                      << std::flush;
        }
    }
    stages.end();

    // 5. Maps.
    stages.begin("writing outputs");
    RunResult rr;
    auto record = [&rr](const fs::path& p) { rr.outputs.push_back(p.string()); };
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const std::size_t n_epochs = epochs.size();
    std::vector<double> rx_avail(n_rx), rx_los(n_rx), rx_nlos(n_rx), rx_blocked(n_rx), rx_pdop(n_rx), rx_p95(n_rx),
        rx_cn0(n_rx);
    for (std::size_t i = 0; i < n_rx; ++i) {
        rx_avail[i] = 100.0 * avail[i] / double(n_epochs);
        rx_los[i] = los_sum[i] / double(n_epochs);
        rx_nlos[i] = nlos_sum[i] / double(n_epochs);
        rx_blocked[i] = blocked_sum[i] / double(n_epochs);
        rx_pdop[i] = pdop_n[i] ? pdop_sum[i] / pdop_n[i] : nan;
        rx_p95[i] = percentile(&hist[i * kBins], 0.95);
        rx_cn0[i] = cn0_n[i] ? cn0_sum[i] / cn0_n[i] : nan;
    }
    if (rs.grid_receivers > 0) {
        const CoverageGrid& cg = rs.coverage;
        auto layer = [&](const std::vector<double>& v) {
            MapLayer m;
            m.cols = cg.cols;
            m.rows = cg.rows;
            m.origin_x = cg.origin_x;
            m.origin_y = cg.origin_y;
            m.spacing_m = cg.spacing_m;
            m.values.assign(std::size_t(cg.cols) * std::size_t(cg.rows), std::numeric_limits<float>::quiet_NaN());
            for (std::size_t i = 0; i < n_rx; ++i)
                if (rs.cell[i] >= 0) m.values[std::size_t(rs.cell[i])] = float(v[i]);
            return m;
        };
        const MapLayer l_avail = layer(rx_avail), l_los = layer(rx_los), l_nlos = layer(rx_nlos),
                       l_blocked = layer(rx_blocked), l_pdop = layer(rx_pdop), l_p95 = layer(rx_p95),
                       l_cn0 = layer(rx_cn0);
        write_layers_geotiff((out / "gnss.tif").string(),
                             {{"availability_pct", &l_avail}, {"mean_los", &l_los}, {"mean_nlos_only", &l_nlos},
                              {"mean_blocked", &l_blocked}, {"mean_pdop", &l_pdop}, {"p95_multipath_m", &l_p95},
                              {"mean_cn0_dbhz", &l_cn0}},
                             scene.grid.crs_wkt);
        record(out / "gnss.tif");
        const std::string name = sc.name.empty() ? std::string("umbra") : sc.name;
        const std::string window = geo::format_iso8601(src.start) + " to " + geo::format_iso8601(src.end);
        char what[128];
        std::snprintf(what, sizeof what, "%zu satellites, mask %g°", chosen.size(), src.elevation_mask_deg);
        write_map_png((out / "availability.png").string(), l_avail,
                      name + " — availability (>= " + std::to_string(gc.min_los_satellites) + " LOS satellites), " +
                          window + ", " + what,
                      "%", 0, 100);
        record(out / "availability.png");
        double max_los = 1;
        for (double v : rx_los) max_los = std::max(max_los, v);
        write_map_png((out / "mean_los.png").string(), l_los, name + " — mean number of LOS satellites, " + window,
                      "satellites", 0, std::ceil(max_los));
        record(out / "mean_los.png");
        const auto pr = robust_range(l_pdop.values, 1.0, 1.0);
        write_map_png((out / "mean_pdop.png").string(), l_pdop,
                      name + " — mean PDOP over epochs with >= 4 LOS satellites (grey: never), " + window, "PDOP",
                      pr.first, pr.second, true);
        record(out / "mean_pdop.png");
        const auto mr = robust_range(l_p95.values, 0.0, 1.0);
        char mp_title[256];
        std::snprintf(mp_title, sizeof mp_title,
                      " — 95th percentile |code multipath error|, chip rate %.4g MHz, E-L spacing %g chip, ",
                      gc.chip_rate_hz / 1e6, gc.correlator_spacing_chips);
        write_map_png((out / "multipath_p95.png").string(), l_p95, name + mp_title + window, "m", 0.0, mr.second);
        record(out / "multipath_p95.png");
    }

    // Receivers table (every receiver, aggregates).
    {
        std::string csv = "rx,name,x,y,z,availability_pct,mean_los,mean_nlos_only,mean_blocked,mean_pdop,"
                          "p95_multipath_m,mean_cn0_dbhz\n";
        for (std::size_t i = 0; i < n_rx; ++i) {
            const Vec3& p = rs.positions[i];
            csv += std::to_string(i) + "," + rs.names[i] + "," + fmt(p.x + scene.origin.x, 3) + "," +
                   fmt(p.y + scene.origin.y, 3) + "," + fmt(p.z + scene.origin.z, 3) + "," + fmt(rx_avail[i], 2) + "," +
                   fmt(rx_los[i], 3) + "," + fmt(rx_nlos[i], 3) + "," + fmt(rx_blocked[i], 3) + "," +
                   fmt(rx_pdop[i], 3) + "," + fmt(rx_p95[i], 3) + "," + fmt(rx_cn0[i], 2) + "\n";
        }
        write_file_atomically((out / "gnss_receivers.csv").string(), csv);
        record(out / "gnss_receivers.csv");
    }

    // Time series of the series receivers: CSV, plots, sky plots.
    const bool whole_seconds = std::fmod(src.step_s, 1.0) == 0.0;
    if (!series_rx.empty()) {
        std::string sat_csv = "time_utc,receiver,sat,az_deg,el_deg,range_m,state,n_paths,path_gain_db,cn0_dbhz,"
                              "multipath_error_m,strongest_nlos_excess_delay_m\n";
        std::string ep_csv = "time_utc,receiver,n_los,n_nlos_only,n_blocked,available,gdop,pdop,hdop,vdop\n";
        static const char* state_name[3] = {"blocked", "LOS", "NLOS"};
        std::vector<double> hours(n_epochs);
        for (std::size_t e = 0; e < n_epochs; ++e) hours[e] = epochs[e].seconds_since(src.start) / 3600.0;
        for (std::size_t i : series_rx) {
            for (const auto& r : series[i])
                sat_csv += geo::format_iso8601(epochs[r.epoch], whole_seconds ? 0 : 3) + "," + rs.names[i] + "," +
                           eph->satellites()[r.sat].name + "," + fmt(r.az_deg, 4) + "," + fmt(r.el_deg, 4) + "," +
                           fmt(r.range_m, 3) + "," + state_name[r.state] + "," + std::to_string(r.n_paths) + "," + fmt(r.path_gain_db, 3) + "," +
                           fmt(r.cn0_dbhz, 2) + "," + fmt(r.multipath_m, 3) + "," + fmt(r.nlos_excess_m, 3) + "\n";
            SeriesPanel counts{"satellites", {{"LOS", {}}, {"NLOS only", {}}, {"blocked", {}}}, false};
            SeriesPanel dop{"PDOP", {{"PDOP", {}}, {"HDOP", {}}, {"VDOP", {}}}, false};
            for (const auto& r : epoch_rows[i]) {
                ep_csv += geo::format_iso8601(epochs[r.epoch], whole_seconds ? 0 : 3) + "," + rs.names[i] + "," +
                          std::to_string(r.los) + "," + std::to_string(r.nlos) + "," + std::to_string(r.blocked) + "," +
                          (r.los >= gc.min_los_satellites ? "1" : "0") + "," + fmt(r.dop.gdop, 3) + "," +
                          fmt(r.dop.pdop, 3) + "," + fmt(r.dop.hdop, 3) + "," + fmt(r.dop.vdop, 3) + "\n";
                counts.series[0].y.push_back(r.los);
                counts.series[1].y.push_back(r.nlos);
                counts.series[2].y.push_back(r.blocked);
                dop.series[0].y.push_back(r.dop.pdop);
                dop.series[1].y.push_back(r.dop.hdop);
                dop.series[2].y.push_back(r.dop.vdop);
            }
            // Per satellite: multipath error and C/N0 over time (dots).
            std::map<std::size_t, std::size_t> sat_series;
            SeriesPanel mp{"code multipath error [m]", {}, true}, cn0{"C/N0 [dB-Hz]", {}, true};
            for (const auto& r : series[i]) {
                auto it = sat_series.find(r.sat);
                if (it == sat_series.end()) {
                    it = sat_series.emplace(r.sat, mp.series.size()).first;
                    mp.series.push_back({eph->satellites()[r.sat].id(), std::vector<double>(n_epochs, nan)});
                    cn0.series.push_back({eph->satellites()[r.sat].id(), std::vector<double>(n_epochs, nan)});
                }
                mp.series[it->second].y[r.epoch] = r.multipath_m;
                cn0.series[it->second].y[r.epoch] = r.cn0_dbhz;
            }
            const std::string base = safe_name(rs.names[i]);
            write_time_series_png((out / ("series_" + base + ".png")).string(),
                                  (sc.name.empty() ? std::string("umbra") : sc.name) + " — receiver '" + rs.names[i] +
                                      "': satellites above " + fmt(src.elevation_mask_deg, 0) + "°, DOP, multipath, C/N0",
                                  "hours since " + geo::format_iso8601(src.start), hours, {counts, dop, mp, cn0});
            record(out / ("series_" + base + ".png"));
            // Sky plot with the obstruction mask from this receiver.
            std::map<std::size_t, SkyTrack> tracks;
            for (const auto& r : series[i]) {
                SkyTrack& t = tracks[r.sat];
                t.label = eph->satellites()[r.sat].id();
                t.points.push_back({r.az_deg, r.el_deg, r.state == 1 ? 1 : 2});
            }
            std::vector<SkyTrack> list;
            for (auto& [s, t] : tracks) list.push_back(std::move(t));
            const SkyMask mask = sky_mask(scene, rs.positions[i]);
            write_sky_plot_png((out / ("sky_" + base + ".png")).string(),
                               "Sky from '" + rs.names[i] + "', " + geo::format_iso8601(src.start) + " to " +
                                   geo::format_iso8601(src.end) + " — grey: blocked by the scene",
                               &mask, list);
            record(out / ("sky_" + base + ".png"));
        }
        write_file_atomically((out / "series_satellites.csv").string(), sat_csv);
        record(out / "series_satellites.csv");
        write_file_atomically((out / "series_epochs.csv").string(), ep_csv);
        record(out / "series_epochs.csv");
    }
    stages.end();

    // 6. Summary.
    rr.receivers = n_rx;
    rr.los_fraction = evaluations ? double(los_evaluations) / double(evaluations) : 0.0;
    rr.mesh_ok = scene.report.ok();
    auto mean_of = [&](const std::vector<double>& v) {
        double s = 0;
        std::size_t n = 0;
        for (double x : v)
            if (std::isfinite(x)) s += x, ++n;
        return n ? s / double(n) : nan;
    };
    json sats = json::array();
    for (std::size_t s : chosen) {
        const auto& info = eph->satellites()[s];
        sats.push_back({{"name", info.name}, {"id", info.id()}, {"system", geo::system_name(info.system)},
                        {"eirp_dbw", src.eirp_given ? src.eirp_dbm - 30.0 : nominal_eirp_dbw(info.system)}});
    }
    json frame_json = {{"crs", geo::crs_name(scene.grid.crs_wkt)},
                       {"origin_crs", {scene.origin.x, scene.origin.y, scene.origin.z}},
                       {"origin_wgs84", {{"lat_deg", origin_geo.lat_deg}, {"lon_deg", origin_geo.lon_deg},
                                         {"height_m", origin_geo.height_m}}},
                       {"heights", "scene heights used as ellipsoidal heights (no geoid model configured)"},
                       {"axes", "x = grid east, y = grid north, z = height (m); local = scene CRS - origin_crs"},
                       {"meridian_convergence_deg", scene.convergence_deg}};
    const double total_s = std::chrono::duration<double>(Clock::now() - t_start).count();
    json timings = stages.timings();
    timings["trace_s"] = std::round(trace_s * 1000) / 1000;
    timings["aggregate_s"] = std::round(aggregate_s * 1000) / 1000;
    timings["total_s"] = std::round(total_s * 1000) / 1000;
    json summary = {
        {"umbra_version", "0.1.0"},
        {"study", "gnss constellation"},
        {"scenario", {{"path", sc.path}, {"name", sc.name}, {"description", sc.description}}},
        {"inputs",
         {{"dem", sc.terrain.dem_path}, {"footprints", sc.buildings.footprints_path}, {"ephemeris", src.ephemeris_path},
          {"ephemeris_kind", eph->kind()}}},
        {"frame", frame_json},
        {"scene",
         {{"triangles", scene.joined.mesh.triangle_count()},
          {"buildings_used", scene.joined.buildings.size()},
          {"buildings_rejected", scene.joined.rejected.size()},
          {"mesh_ok", scene.report.ok()}}},
        {"constellation",
         {{"satellites", sats},
          {"skipped_and_problems", problems},
          {"start_utc", geo::format_iso8601(src.start)},
          {"end_utc", geo::format_iso8601(src.end)},
          {"step_s", src.step_s},
          {"epochs", n_epochs},
          {"elevation_mask_deg", src.elevation_mask_deg},
          {"satellite_epochs_above_mask", visible_total},
          {"mean_satellites_above_mask", double(visible_total) / double(n_epochs)},
          {"frequency_hz", src.frequency_hz},
          {"polarization", polarization_name(src.polarization)}}},
        {"receiver_model",
         {{"min_los_satellites", gc.min_los_satellites},
          {"chip_rate_hz", gc.chip_rate_hz},
          {"correlator_spacing_chips", gc.correlator_spacing_chips},
          {"dll", "non-coherent early-minus-late power, ideal triangular correlation (infinite bandwidth)"},
          {"noise_figure_db", gc.noise_figure_db},
          {"antenna_noise_temperature_k", gc.antenna_noise_temperature_k},
          {"antenna_gain_dbi", gc.antenna_gain_dbi},
          {"noise_density_dbw_hz", n0_dbw_hz}}},
        {"trace",
         {{"reflections", sc.trace.reflections},
          {"max_reflection_distance_m", sc.trace.max_reflection_distance_m},
          {"max_reflection_order", sc.trace.max_reflection_order},
          {"diffraction", sc.trace.diffraction},
          {"line_of_sight_sweep", los_only}}},
        {"receivers",
         {{"count", n_rx},
          {"grid_receivers", rs.grid_receivers},
          {"points", sc.receivers.points.size()},
          {"series_receivers", series_rx.size()},
          {"spacing_m", sc.receivers.grid_spacing_m},
          {"height_m", sc.receivers.height_m}}},
        {"results",
         {{"mean_availability_pct", mean_of(rx_avail)},
          {"mean_los", mean_of(rx_los)},
          {"mean_nlos_only", mean_of(rx_nlos)},
          {"mean_blocked", mean_of(rx_blocked)},
          {"mean_pdop", mean_of(rx_pdop)},
          {"mean_p95_multipath_m", mean_of(rx_p95)},
          {"mean_cn0_dbhz", mean_of(rx_cn0)},
          {"los_fraction", rr.los_fraction}}},
        {"performance",
         {{"satellite_epoch_receiver_evaluations", evaluations},
          {"traces", traces},
          {"evaluations_per_s", total_s > 0 ? double(evaluations) / total_s : 0.0},
          {"evaluations_per_trace_s", trace_s > 0 ? double(evaluations) / trace_s : 0.0}}},
        {"timings_s", timings},
    };
    internal::write_summary_json(summary, out, rr.outputs);
    return rr;
}

}  // namespace umbra::scenarios
