// Receiver models: DOP by Gauss–Jordan on the normal matrix, the early-minus-late DLL zero on its quadratic
// pieces, thermal noise, nominal EIRP.
#include "umbra/scenarios/gnss_receiver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"

namespace umbra::scenarios {

namespace {
constexpr double k_boltzmann_j_per_k = 1.380649e-23;  // SI, exact
}  // namespace

namespace {

constexpr int k_max_unknowns = 3 + 8;  // position + up to 8 system clocks

/// Inverse of the symmetric positive (semi)definite n × n matrix `a` (row-major, n ≤ k_max_unknowns) into `inv`, by
/// Gauss–Jordan with partial pivoting; false when a pivot falls below 1e-12 of the largest diagonal (singular).
bool invert(const double* a_in, int n, double* inv) {
    double a[k_max_unknowns][2 * k_max_unknowns] = {};
    double scale = 0;
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) a[i][j] = a_in[i * n + j];
        a[i][n + i] = 1.0;
        scale = std::max(scale, a[i][i]);
    }
    for (int c = 0; c < n; ++c) {
        int p = c;
        for (int r = c + 1; r < n; ++r)
            if (std::fabs(a[r][c]) > std::fabs(a[p][c])) p = r;
        if (!(std::fabs(a[p][c]) >= 1e-12 * scale) || scale == 0) return false;
        if (p != c)
            for (int k = 0; k < 2 * n; ++k) std::swap(a[p][k], a[c][k]);
        const double iv = 1.0 / a[c][c];
        for (int k = 0; k < 2 * n; ++k) a[c][k] *= iv;
        for (int r = 0; r < n; ++r) {
            if (r == c) continue;
            const double f = a[r][c];
            for (int k = 0; k < 2 * n; ++k) a[r][k] -= f * a[c][k];
        }
    }
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) inv[i * n + j] = a[i][n + j];
    return true;
}

/// The compact clock columns: column 3 + col[c] for each clock c that has a measurement (−1 otherwise); returns
/// the number of unknowns.
int clock_columns(const std::vector<int>& clock, int n_clocks, int* col) {
    UMBRA_CHECK(n_clocks >= 1 && n_clocks <= k_max_unknowns - 3, "1 to 8 receiver clocks");
    for (int c = 0; c < n_clocks; ++c) col[c] = -1;
    for (int c : clock) {
        UMBRA_CHECK(c >= 0 && c < n_clocks, "clock index out of range");
        col[c] = 0;
    }
    int n = 3;
    for (int c = 0; c < n_clocks; ++c)
        if (col[c] == 0) col[c] = n++;
    return n;
}

/// Q = (HᵀWH)⁻¹ of rows (−e, clock one-hot) with weights w (all 1 when empty), `dim` unknowns.
bool normal_inverse(const std::vector<Vec3>& dirs, const std::vector<int>& clock, const int* col,
                    const std::vector<double>& w, int dim, double* q) {
    double n[k_max_unknowns * k_max_unknowns] = {};
    for (std::size_t k = 0; k < dirs.size(); ++k) {
        double row[k_max_unknowns] = {};
        row[0] = -dirs[k].x, row[1] = -dirs[k].y, row[2] = -dirs[k].z, row[col[clock[k]]] = 1.0;
        const double wk = w.empty() ? 1.0 : w[k];
        for (int i = 0; i < dim; ++i)
            for (int j = 0; j < dim; ++j) n[i * dim + j] += wk * row[i] * row[j];
    }
    return invert(n, dim, q);
}

}  // namespace

Dop dop_from_geometry(const std::vector<Vec3>& directions, const std::vector<int>& clock, int n_clocks) {
    UMBRA_CHECK(clock.size() == directions.size(), "one clock per direction");
    Dop out;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    out.gdop = out.pdop = out.hdop = out.vdop = out.tdop = nan;
    int col[k_max_unknowns];
    const int dim = clock_columns(clock, n_clocks, col);
    if (int(directions.size()) < dim) return out;
    double q[k_max_unknowns * k_max_unknowns];
    if (!normal_inverse(directions, clock, col, {}, dim, q)) return out;
    double tr = 0;
    for (int i = 0; i < dim; ++i) {
        if (!(q[i * dim + i] > 0)) return out;
        tr += q[i * dim + i];
    }
    out.valid = true;
    out.gdop = std::sqrt(tr);
    out.pdop = std::sqrt(q[0] + q[dim + 1] + q[2 * dim + 2]);
    out.hdop = std::sqrt(q[0] + q[dim + 1]);
    out.vdop = std::sqrt(q[2 * dim + 2]);
    out.tdop = std::sqrt(q[3 * dim + 3]);
    return out;
}

bool position_error_gain(const std::vector<RangeMeasurement>& m, int n_clocks, std::vector<double>& gain) {
    gain.clear();
    // Scratch kept per thread: the study calls this once per receiver and epoch.
    thread_local std::vector<Vec3> dirs;
    thread_local std::vector<int> clock;
    thread_local std::vector<double> w;
    dirs.resize(m.size()), clock.resize(m.size()), w.resize(m.size());
    for (std::size_t k = 0; k < m.size(); ++k) {
        UMBRA_CHECK(m[k].weight > 0, "measurement weights must be positive");
        dirs[k] = m[k].direction, clock[k] = m[k].clock, w[k] = m[k].weight;
    }
    int col[k_max_unknowns];
    const int dim = clock_columns(clock, n_clocks, col);
    if (int(m.size()) < dim) return false;
    double q[k_max_unknowns * k_max_unknowns];
    if (!normal_inverse(dirs, clock, col, w, dim, q)) return false;
    // gain = rows 0–2 of Q·Hᵀ·W: gain[r][k] = w_k · Σ_j Q[r][j]·H[k][j].
    const std::size_t n = m.size();
    gain.assign(3 * n, 0.0);
    for (std::size_t k = 0; k < n; ++k) {
        const double h[3] = {-dirs[k].x, -dirs[k].y, -dirs[k].z};
        const int c = col[clock[k]];
        for (int r = 0; r < 3; ++r)
            gain[std::size_t(r) * n + k] =
                w[k] * (q[r * dim] * h[0] + q[r * dim + 1] * h[1] + q[r * dim + 2] * h[2] + q[r * dim + c]);
    }
    return true;
}

std::optional<Vec3> position_error_m(const std::vector<RangeMeasurement>& m, int n_clocks) {
    thread_local std::vector<double> gain;
    if (!position_error_gain(m, n_clocks, gain)) return std::nullopt;
    const std::size_t n = m.size();
    double e[3] = {0, 0, 0};
    for (int r = 0; r < 3; ++r)
        for (std::size_t k = 0; k < n; ++k) e[r] += gain[std::size_t(r) * n + k] * m[k].bias_m;
    return Vec3{e[0], e[1], e[2]};
}

double pseudorange_sigma_m(double el_deg, double cn0_dbhz, double sigma_zenith_m, double dll_bandwidth_hz,
                           double chip_rate_hz, double spacing_chips) {
    const double sin_el = std::sin(std::max(el_deg, 1.0) * pi / 180.0);
    const double s_el = sigma_zenith_m / sin_el;
    const double cn0 = std::pow(10.0, cn0_dbhz / 10.0);
    const double s_th = speed_of_light_m_s / chip_rate_hz * std::sqrt(dll_bandwidth_hz * spacing_chips / (2.0 * cn0));
    return std::max(1e-3, std::sqrt(s_el * s_el + s_th * s_th));
}

double seeded_normal(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t c) {
    return seeded_normal_of(seeded_key(seed, a, b), c);
}

double seeded_normal_of(std::uint64_t key, std::uint64_t c) {
    // Marsaglia's polar method (Marsaglia & Bray 1964): (u, v) uniform on the square (−1, 1)², kept inside the unit
    // disc (π/4 of the draws), x = u·√(−2 ln s / s) with s = u² + v² is standard normal. No cosine (the costly part
    // of Box–Muller); the draws are the splitmix64 chain of the key (seed, a, b, c), continued on a rejection.
    std::uint64_t h = seeded_mix(key ^ c);
    for (;;) {
        const std::uint64_t h2 = seeded_mix(h);
        const double u = (double(h >> 11) + 0.5) * 0x1.0p-52 - 1.0;  // (−1, 1), 2^53 steps
        const double v = (double(h2 >> 11) + 0.5) * 0x1.0p-52 - 1.0;
        const double s = u * u + v * v;
        if (s < 1.0 && s > 0.0) return u * std::sqrt(-2.0 * std::log(s) / s);
        h = seeded_mix(h2);
    }
}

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
    if (paths.size() == 1) return paths[0].delay_s * speed_of_light_m_s;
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
    if (da == 0.0) return a / chip_rate_hz * speed_of_light_m_s;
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
    if (db == 0.0) return b / chip_rate_hz * speed_of_light_m_s;
    // The zero inside the bracket, exactly: the triangle correlation is piecewise linear with knots at
    // ε = τ_i ± d/2 + {−1, 0, 1}, so between consecutive knots E(ε) and L(ε) are linear and D(ε) is a quadratic.
    // Narrow the bracket to the piece holding the sign change, then solve that quadratic (fitted through three
    // points, exact up to rounding), where bisection would need ~20 discriminator evaluations: the study calls this
    // once per receiver, satellite and epoch.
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
        if (dk == 0.0) return knots[k] / chip_rate_hz * speed_of_light_m_s;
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
    return (lo + t) / chip_rate_hz * speed_of_light_m_s;
}

double noise_density_dbw_hz(double antenna_noise_temperature_k, double noise_figure_db) {
    const double t_sys = antenna_noise_temperature_k + 290.0 * (std::pow(10.0, noise_figure_db / 10.0) - 1.0);
    return 10.0 * std::log10(k_boltzmann_j_per_k * std::max(t_sys, 1e-3));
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

}  // namespace umbra::scenarios
