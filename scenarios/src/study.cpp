// GNSS over a scene: sky geometry from scene points, receiver models (DOP, C/N0, code multipath), the study run.
#include "umbra/scenarios/study.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>

#include <gdal_priv.h>
#include <nlohmann/json.hpp>
#include <ogr_spatialref.h>

#include "internal/files.hpp"
#include "internal/gdal_util.hpp"
#include "umbra/geo/error.hpp"
#include "umbra/geo/look_angles.hpp"
#include "umbra/raytrace/tracer.hpp"

namespace umbra::scenarios {

namespace {
constexpr double k_c_m_s = 299792458.0;
constexpr double k_boltzmann = 1.380649e-23;
}  // namespace

// ---- geometry in the scene ----------------------------------------------------------------------------------------

Vec3 scene_direction(const BuiltScene& scene, double az_deg, double el_deg) {
    return geo::enu_direction_from_az_el(az_deg - scene.convergence_deg, el_deg);
}

bool line_of_sight(const BuiltScene& scene, const Vec3& point_local, const Vec3& direction) {
    return !scene.ray_scene->occluded(point_local, direction, raytrace::surface_offset_m(point_local), 1e6);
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
    const double h = std::min(spacing_chips / 8.0, 0.05);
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
    double lo = std::min(a, b), hi = std::max(a, b);
    for (int it = 0; it < 60 && hi - lo > 1e-12; ++it) {
        const double mid = 0.5 * (lo + hi);
        if (discriminator(mid) > 0) hi = mid;
        else lo = mid;
    }
    return 0.5 * (lo + hi) / chip_rate_hz * k_c_m_s;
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

}  // namespace umbra::scenarios
