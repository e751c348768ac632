// Tabulated antenna patterns: the CSV grid and MSI/Planet files (readers, writers, interpolation; antenna.hpp).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"
#include "umbra/base/memory_budget.hpp"
#include "umbra/raytrace/antenna.hpp"

namespace umbra::raytrace {
namespace {

using Complex = std::complex<double>;

std::string trim(const std::string& s) {
    std::size_t a = 0, b = s.size();
    while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
    while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
    return s.substr(a, b - a);
}

std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

std::string shown(const std::string& s) { return s.size() <= 40 ? s : s.substr(0, 40) + "…"; }

std::string where(const std::string& path, std::size_t line) { return path + ":" + std::to_string(line); }

/// A whole field as a number (strtod: "-inf" and "inf" too); false when anything else is in it.
bool parse_number(const std::string& text, double& out) {
    const std::string t = trim(text);
    if (t.empty()) return false;
    char* end = nullptr;
    out = std::strtod(t.c_str(), &end);
    return end == t.c_str() + t.size() && !std::isnan(out);
}

std::string number_text(double v) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

std::vector<std::string> split_csv(const std::string& line) {
    std::vector<std::string> out;
    std::string cur;
    for (char c : line) {
        if (c == ',') out.push_back(cur), cur.clear();
        else cur += c;
    }
    out.push_back(cur);
    return out;
}

/// A pattern file is text of at most this many bytes (a 0.1° grid over the sphere, 6.5 million rows of ~60
/// characters, is 390 MB; real files are a few MB).
constexpr std::uintmax_t k_max_pattern_bytes = std::uintmax_t(512) << 20;

/// Opens a pattern file after checking that it is a regular file of a bounded size: a FIFO would block the reader
/// forever and /dev/zero (one endless line) would fill memory. `bytes_per_file_byte` is a lower bound of what the
/// reader keeps per byte of text (memory_budget.hpp), checked against --max-memory before any line is read.
std::ifstream open_text(const std::string& path, const char* what, double bytes_per_file_byte) {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (!ec && fs::exists(st) && !fs::is_regular_file(st))
        throw InputError(path, std::string(fs::is_directory(st) ? "is a directory" : fs::is_fifo(st) ? "is a FIFO (named pipe)"
                                                                          : "is not a regular file (a device?)") +
                                   "; a regular file is expected as the " + what);
    const auto size = fs::file_size(path, ec);
    if (!ec && size > k_max_pattern_bytes)
        throw InputError(path, "the " + std::string(what) + " has " + std::to_string(size) + " bytes, more than the " +
                                   std::to_string(k_max_pattern_bytes) + " a pattern file may have");
    if (!ec)
        check_memory(bytes_per_file_byte * double(size), path,
                     std::string("reading the ") + what + " (" + memory_text(double(size)) + ")");
    std::ifstream in(path);
    if (!in) throw InputError(path, std::string("cannot open the ") + what);
    return in;
}

/// Pattern values are bounded so that every field the tracer multiplies a path by, and its power, stays finite:
/// gains in dBi within ±k_max_gain_dbi (a dish of 100 m at 100 GHz has ~100 dBi), field components within
/// ±k_max_field (|F|² of 1e100 is 1000 dBi), MSI attenuations within ±k_max_attenuation_db.
constexpr double k_max_gain_dbi = 300;
constexpr double k_max_field = 1e100;
constexpr double k_max_attenuation_db = 1000;

/// Values of a regular axis: first, step, count; false when the sorted distinct values are not evenly spaced.
bool regular(const std::vector<double>& v, double& step) {
    if (v.size() < 2) return step = 0, true;
    step = (v.back() - v.front()) / double(v.size() - 1);
    for (std::size_t i = 0; i < v.size(); ++i)
        if (std::abs(v[i] - (v.front() + step * double(i))) > 1e-9 * std::max(1.0, std::abs(v[i]))) return false;
    return true;
}

class GridPattern final : public AntennaPattern {
public:
    explicit GridPattern(PatternGrid g) : m_g(std::move(g)) {
        m_dtheta = pi / double(m_g.n_theta - 1);
        m_dphi = two_pi / double(m_g.n_phi);
    }
    FarField field(double theta, double phi) const override {
        // Bilinear in (θ, φ), periodic in φ, on the complex components (antenna.hpp PatternGrid).
        const double x = std::clamp(theta, 0.0, pi) / m_dtheta;
        std::size_t i0 = std::min(std::size_t(x), m_g.n_theta - 2);
        const double t = x - double(i0);
        double p = std::fmod(phi, two_pi);
        if (p < 0) p += two_pi;
        const double y = p / m_dphi;
        const double jf = std::floor(y);
        const double u = y - jf;
        const std::size_t j0 = std::size_t(jf) % m_g.n_phi, j1 = (j0 + 1) % m_g.n_phi;
        auto at = [&](std::size_t i, std::size_t j) { return m_g.samples[i * m_g.n_phi + j]; };
        const FarField a = at(i0, j0), b = at(i0, j1), c = at(i0 + 1, j0), d = at(i0 + 1, j1);
        auto mix = [&](Complex fa, Complex fb, Complex fc, Complex fd) {
            return (1 - t) * ((1 - u) * fa + u * fb) + t * ((1 - u) * fc + u * fd);
        };
        return {mix(a.theta, b.theta, c.theta, d.theta), mix(a.phi, b.phi, c.phi, d.phi)};
    }
    std::string description() const override {
        return "tabulated pattern " + m_g.name + " (" + std::to_string(m_g.n_theta) + " x " +
               std::to_string(m_g.n_phi) + " samples)";
    }

private:
    PatternGrid m_g;
    double m_dtheta = 0, m_dphi = 0;
};

/// Linear interpolation of a cut (angles strictly increasing in [0, 360)), periodic.
double cut_value(const std::vector<std::pair<double, double>>& cut, double angle_deg) {
    double a = std::fmod(angle_deg, 360.0);
    if (a < 0) a += 360.0;
    if (cut.size() == 1) return cut[0].second;
    auto it = std::upper_bound(cut.begin(), cut.end(), a,
                               [](double v, const std::pair<double, double>& s) { return v < s.first; });
    std::pair<double, double> lo, hi;
    if (it == cut.begin() || it == cut.end()) {
        // Between the last sample and the first + 360°.
        lo = cut.back(), hi = {cut.front().first + 360.0, cut.front().second};
        if (it == cut.begin()) a += 360.0;
    } else {
        lo = *(it - 1), hi = *it;
    }
    const double f = (a - lo.first) / (hi.first - lo.first);
    return lo.second + f * (hi.second - lo.second);
}

class MsiPatternImpl final : public AntennaPattern {
public:
    MsiPatternImpl(MsiPattern m, Jones j) : m_msi(std::move(m)), m_j(j) {}
    FarField field(double theta, double phi) const override {
        const double e = 90.0 - theta * deg_per_rad;
        const double g_dbi = m_msi.gain_dbi - msi_attenuation_db(m_msi, e, phi * deg_per_rad);
        const double s = std::sqrt(std::pow(10.0, g_dbi / 10));
        // F = √G (a_h φ̂′ − a_v θ̂′)
        return {-m_j.v * s, m_j.h * s};
    }
    std::string description() const override {
        return "MSI file " + (m_msi.name.empty() ? m_msi.path : m_msi.name) + " (GAIN " + number_text(m_msi.gain_dbi) +
               " dBi)";
    }

private:
    MsiPattern m_msi;
    Jones m_j;
};

}  // namespace

std::shared_ptr<const AntennaPattern> grid_pattern(PatternGrid grid) {
    UMBRA_CHECK(grid.n_theta >= 2 && grid.n_phi >= 1 && grid.samples.size() == grid.n_theta * grid.n_phi,
                "a pattern grid of the wrong shape");
    return std::make_shared<GridPattern>(std::move(grid));
}

// ---- CSV -----------------------------------------------------------------------------------------------------------

PatternGrid read_pattern_csv(const std::string& path) {
    // Per row of at most ~150 characters (six numbers of 17 digits) the reader keeps a Row (56 bytes), its two axis
    // values (16) and its grid node and seen mark (40): at least 0.75 byte per byte of text.
    std::ifstream in = open_text(path, "antenna pattern (CSV)", 112.0 / 150.0);
    const std::string complex_header = "theta_deg,phi_deg,e_theta_re,e_theta_im,e_phi_re,e_phi_im";
    const std::string gain_header = "theta_deg,phi_deg,gain_theta_dbi,phase_theta_deg,gain_phi_dbi,phase_phi_deg";
    static const char* const columns_complex[] = {"theta_deg", "phi_deg", "e_theta_re", "e_theta_im", "e_phi_re",
                                                  "e_phi_im"};
    static const char* const columns_gain[] = {"theta_deg", "phi_deg", "gain_theta_dbi", "phase_theta_deg",
                                               "gain_phi_dbi", "phase_phi_deg"};
    struct Row {
        double theta, phi;
        FarField f;
        std::size_t line;
    };
    std::vector<Row> rows;
    std::string line;
    std::size_t n = 0;
    int kind = 0;   // 1 complex, 2 gain + phase
    while (std::getline(in, line)) {
        ++n;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        const std::string t = trim(line);
        if (t.empty() || t[0] == '#') continue;
        if (kind == 0) {
            std::string h;
            for (char c : t)
                if (!std::isspace(static_cast<unsigned char>(c))) h += c;
            if (h == complex_header) kind = 1;
            else if (h == gain_header) kind = 2;
            else
                throw InputError(where(path, n), "header \"" + shown(t) + "\" is not \"" + complex_header +
                                                     "\" or \"" + gain_header + "\"");
            continue;
        }
        const std::vector<std::string> f = split_csv(t);
        if (f.size() != 6)
            throw InputError(where(path, n), std::to_string(f.size()) + " fields; expected 6 (" +
                                                 (kind == 1 ? complex_header : gain_header) + ")");
        double v[6];
        for (int i = 0; i < 6; ++i) {
            const char* col = kind == 1 ? columns_complex[i] : columns_gain[i];
            const bool gain_col = kind == 2 && (i == 2 || i == 4);
            if (!parse_number(f[std::size_t(i)], v[i]) || (!std::isfinite(v[i]) && !(gain_col && v[i] < 0)))
                throw InputError(where(path, n), std::string(col) + " = \"" + shown(trim(f[std::size_t(i)])) +
                                                     "\" is not a finite number" +
                                                     (gain_col ? " (or -inf for no field)" : ""));
        }
        for (int i = 2; i < 6; ++i) {
            const bool gain_col = kind == 2 && (i == 2 || i == 4), phase_col = kind == 2 && !gain_col;
            if (gain_col && std::isinf(v[i])) continue;   // -inf: no field
            const double limit = gain_col ? k_max_gain_dbi : phase_col ? 1e6 : k_max_field;
            if (!(std::abs(v[i]) <= limit)) {
                const char* col = kind == 1 ? columns_complex[i] : columns_gain[i];
                throw InputError(where(path, n), std::string(col) + " = " + number_text(v[i]) + " is not in [" +
                                                     number_text(-limit) + ", " + number_text(limit) + "]" +
                                                     (gain_col ? " dBi (or -inf for no field)" : phase_col ? " degrees" : ""));
            }
        }
        if (!(v[0] >= 0 && v[0] <= 180))
            throw InputError(where(path, n), "theta_deg = " + number_text(v[0]) + " is not in [0, 180]");
        if (!(v[1] >= 0 && v[1] < 360))
            throw InputError(where(path, n), "phi_deg = " + number_text(v[1]) + " is not in [0, 360)");
        Row r{v[0], v[1], {}, n};
        if (kind == 1) {
            r.f = {Complex(v[2], v[3]), Complex(v[4], v[5])};
        } else {
            r.f = {std::polar(std::sqrt(std::pow(10.0, v[2] / 10)), v[3] * rad_per_deg),
                   std::polar(std::sqrt(std::pow(10.0, v[4] / 10)), v[5] * rad_per_deg)};
        }
        rows.push_back(r);
    }
    if (kind == 0) throw InputError(path, "no header line: expected \"" + complex_header + "\" or \"" + gain_header + "\"");
    std::vector<double> thetas, phis;
    for (const Row& r : rows) thetas.push_back(r.theta), phis.push_back(r.phi);
    auto distinct = [](std::vector<double>& v) {
        std::sort(v.begin(), v.end());
        v.erase(std::unique(v.begin(), v.end()), v.end());
    };
    distinct(thetas);
    distinct(phis);
    if (thetas.size() < 2 || thetas.front() != 0 || thetas.back() != 180)
        throw InputError(path, "theta_deg takes " + std::to_string(thetas.size()) +
                                   " values; expected an even grid from 0 to 180 (at least 2 values)");
    double dtheta = 0, dphi = 0;
    if (!regular(thetas, dtheta))
        throw InputError(path, "theta_deg values are not evenly spaced (expected 0, d, 2d, …, 180)");
    if (phis.front() != 0)
        throw InputError(path, "phi_deg starts at " + number_text(phis.front()) + "; expected 0");
    if (!regular(phis, dphi) || (phis.size() > 1 && std::abs(dphi * double(phis.size()) - 360) > 1e-9))
        throw InputError(path, "phi_deg values are not evenly spaced over [0, 360) (expected 0, d, …, 360 − d)");
    // Every (θ, φ) of the grid once: a grid of more nodes than rows misses some. Below a million nodes the check
    // further down names the first missing node; above, the grid is refused here, before allocating the product of
    // two long axes (two axes of 1e5 values would ask for 320 GB).
    const double nodes = double(thetas.size()) * double(phis.size());
    if (nodes > double(rows.size()) && nodes > 1e6)
        throw InputError(path, "the grid of " + std::to_string(thetas.size()) + " theta and " +
                                   std::to_string(phis.size()) + " phi values needs " +
                                   number_text(double(thetas.size()) * double(phis.size())) + " rows, the file has " +
                                   std::to_string(rows.size()) + ": expected every combination once");
    PatternGrid g;
    g.n_theta = thetas.size();
    g.n_phi = phis.size();
    g.name = path;
    check_memory(nodes * double(sizeof(FarField) + sizeof(std::size_t)), path,
                 "the pattern grid of " + std::to_string(thetas.size()) + " x " + std::to_string(phis.size()) + " nodes");
    g.samples.assign(g.n_theta * g.n_phi, FarField{});
    std::vector<std::size_t> seen(g.samples.size(), 0);
    auto index_of = [](const std::vector<double>& axis, double v) {
        return std::size_t(std::lower_bound(axis.begin(), axis.end(), v) - axis.begin());
    };
    for (const Row& r : rows) {
        const std::size_t k = index_of(thetas, r.theta) * g.n_phi + index_of(phis, r.phi);
        if (seen[k])
            throw InputError(where(path, r.line), "(theta_deg, phi_deg) = (" + number_text(r.theta) + ", " +
                                                      number_text(r.phi) + ") repeats line " + std::to_string(seen[k]));
        seen[k] = r.line;
        g.samples[k] = r.f;
    }
    for (std::size_t k = 0; k < seen.size(); ++k)
        if (!seen[k])
            throw InputError(path, "the grid misses (theta_deg, phi_deg) = (" + number_text(thetas[k / g.n_phi]) +
                                       ", " + number_text(phis[k % g.n_phi]) + "): expected every combination of the " +
                                       std::to_string(g.n_theta) + " theta and " + std::to_string(g.n_phi) +
                                       " phi values once");
    return g;
}

void write_pattern_csv(const std::string& path, const AntennaPattern& pattern, double step_theta_deg,
                       double step_phi_deg) {
    const double nt = 180.0 / step_theta_deg, np = 360.0 / step_phi_deg;
    UMBRA_CHECK(step_theta_deg > 0 && step_phi_deg > 0 && nt == std::round(nt) && np == std::round(np),
                "pattern steps must divide 180 and 360");
    std::ostringstream os;
    os << "# " << pattern.description() << "\n";
    os << "theta_deg,phi_deg,e_theta_re,e_theta_im,e_phi_re,e_phi_im\n";
    for (int i = 0; i <= int(nt); ++i)
        for (int j = 0; j < int(np); ++j) {
            const double t = i * step_theta_deg, p = j * step_phi_deg;
            const FarField f = pattern.field(t * rad_per_deg, p * rad_per_deg);
            os << number_text(t) << ',' << number_text(p) << ',' << number_text(f.theta.real()) << ','
               << number_text(f.theta.imag()) << ',' << number_text(f.phi.real()) << ',' << number_text(f.phi.imag())
               << '\n';
        }
    write_text_atomically(path, os.str());
}

// ---- MSI -----------------------------------------------------------------------------------------------------------

MsiPattern read_msi(const std::string& path) {
    // Per "angle value" line of at most ~50 characters, one pair of doubles (16 bytes).
    std::ifstream in = open_text(path, "antenna pattern (MSI)", 16.0 / 50.0);
    MsiPattern m;
    m.path = path;
    std::string line;
    std::size_t n = 0;
    bool gain_seen = false;
    std::vector<std::pair<double, double>>* cut = nullptr;
    std::size_t remaining = 0;
    const char* cut_name = "";
    bool h_seen = false, v_seen = false;
    while (std::getline(in, line)) {
        ++n;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        const std::string t = trim(line);
        if (t.empty()) continue;
        std::istringstream ls(t);
        std::string key;
        ls >> key;
        std::string rest;
        std::getline(ls, rest);
        rest = trim(rest);
        if (remaining > 0) {
            double angle = 0, att = 0;
            std::istringstream vs(rest);
            std::string extra;
            if (!parse_number(key, angle) || !(vs >> att) || (vs >> extra))
                throw InputError(where(path, n), std::string(cut_name) + " sample \"" + shown(t) +
                                                     "\" is not \"angle attenuation_dB\" (two numbers)");
            if (!(std::abs(att) <= k_max_attenuation_db))
                throw InputError(where(path, n), std::string(cut_name) + " attenuation " + shown(rest) + " dB is not in [" +
                                                     number_text(-k_max_attenuation_db) + ", " +
                                                     number_text(k_max_attenuation_db) + "]");
            if (!(angle >= 0 && angle < 360))
                throw InputError(where(path, n), std::string(cut_name) + " angle " + number_text(angle) +
                                                     " is not in [0, 360)");
            if (!cut->empty() && !(angle > cut->back().first))
                throw InputError(where(path, n), std::string(cut_name) + " angle " + number_text(angle) +
                                                     " does not follow " + number_text(cut->back().first) +
                                                     ": angles must increase");
            cut->push_back({angle, att});
            --remaining;
            continue;
        }
        const std::string k = lower(key);
        if (k == "horizontal" || k == "vertical") {
            double count = 0;
            if (!parse_number(rest, count) || count < 1 || count > 36000 || count != std::floor(count))
                throw InputError(where(path, n), key + " \"" + shown(rest) +
                                                     "\": expected the number of samples that follow (1 to 36000)");
            bool& seen = k == "horizontal" ? h_seen : v_seen;
            if (seen) throw InputError(where(path, n), key + " appears twice");
            seen = true;
            cut = k == "horizontal" ? &m.horizontal : &m.vertical;
            cut_name = k == "horizontal" ? "HORIZONTAL" : "VERTICAL";
            remaining = std::size_t(count);
            continue;
        }
        if (h_seen || v_seen)
            throw InputError(where(path, n), "\"" + shown(t) + "\" after the " + cut_name +
                                                 " samples: expected HORIZONTAL N or VERTICAL N");
        if (k == "name") m.name = rest;
        else if (k == "make") m.make = rest;
        else if (k == "polarization" || k == "polarisation") m.polarization_text = rest;
        else if (k == "tilt") m.tilt_text = rest;
        else if (k == "comment") m.comment = rest;
        else if (k == "frequency") {
            std::istringstream fs(rest);
            std::string value, unit;
            fs >> value >> unit;
            double f = 0;
            const std::string u = lower(unit);
            if (!parse_number(value, f) || !(f > 0) || !(u.empty() || u == "mhz" || u == "ghz"))
                throw InputError(where(path, n), "FREQUENCY \"" + shown(rest) + "\": expected a frequency > 0 in MHz "
                                                                                "(optionally followed by MHz or GHz)");
            m.frequency_mhz = u == "ghz" ? f * 1000 : f;
            if (!(m.frequency_mhz <= 1e7))
                throw InputError(where(path, n), "FREQUENCY \"" + shown(rest) + "\" is above 1e7 MHz (10 THz)");
        } else if (k == "gain") {
            std::istringstream gs(rest);
            std::string value, unit, extra;
            gs >> value >> unit >> extra;
            double g = 0;
            const std::string u = lower(unit);
            if (!parse_number(value, g) || !std::isfinite(g) || !(u.empty() || u == "dbd" || u == "dbi") || !extra.empty())
                throw InputError(where(path, n), "GAIN \"" + shown(rest) + "\": expected a number, then dBd or dBi "
                                                                           "(dBd when no unit)");
            // dBd → dBi: + 2.15 dB, the half-wave dipole's gain.
            m.gain_dbi = u == "dbi" ? g : g + 2.15;
            if (!(std::abs(m.gain_dbi) <= k_max_gain_dbi))
                throw InputError(where(path, n), "GAIN \"" + shown(rest) + "\" is not in [" + number_text(-k_max_gain_dbi) +
                                                     ", " + number_text(k_max_gain_dbi) + "] dBi");
            gain_seen = true;
        } else if (n == 1 && k != "name") {
            m.name = t;   // some vendors write the bare name on the first line
        }
        // Other keys (H_WIDTH, V_WIDTH, FRONT_TO_BACK, vendor keys) carry no pattern data.
    }
    if (remaining > 0)
        throw InputError(where(path, n), std::string(cut_name) + " ends " + std::to_string(remaining) +
                                             " samples short of the count its header gives");
    if (!gain_seen) throw InputError(path, "no GAIN line: expected \"GAIN value [dBd|dBi]\"");
    if (!h_seen) throw InputError(path, "no HORIZONTAL section: expected \"HORIZONTAL N\" and N samples");
    if (!v_seen) throw InputError(path, "no VERTICAL section: expected \"VERTICAL N\" and N samples");
    return m;
}

void write_msi(const std::string& path, const MsiPattern& m) {
    std::ostringstream os;
    os << "NAME " << m.name << "\n";
    if (!m.make.empty()) os << "MAKE " << m.make << "\n";
    if (m.frequency_mhz > 0) os << "FREQUENCY " << number_text(m.frequency_mhz) << "\n";
    os << "GAIN " << number_text(m.gain_dbi) << " dBi\n";
    if (!m.tilt_text.empty()) os << "TILT " << m.tilt_text << "\n";
    if (!m.polarization_text.empty()) os << "POLARIZATION " << m.polarization_text << "\n";
    if (!m.comment.empty()) os << "COMMENT " << m.comment << "\n";
    os << "HORIZONTAL " << m.horizontal.size() << "\n";
    for (const auto& [a, v] : m.horizontal) os << number_text(a) << " " << number_text(v) << "\n";
    os << "VERTICAL " << m.vertical.size() << "\n";
    for (const auto& [a, v] : m.vertical) os << number_text(a) << " " << number_text(v) << "\n";
    write_text_atomically(path, os.str());
}

bool msi_polarization(const std::string& text, Source::Polarization& out) {
    const std::string t = lower(trim(text));
    using P = Source::Polarization;
    if (t == "v" || t == "vert" || t == "vertical") return out = P::vertical, true;
    if (t == "h" || t == "hor" || t == "horz" || t == "horizontal") return out = P::horizontal, true;
    if (t == "+45" || t == "45" || t == "slant" || t == "slant45" || t == "+45deg") return out = P::slant, true;
    if (t == "rhcp" || t == "rhc") return out = P::rhcp, true;
    if (t == "lhcp" || t == "lhc") return out = P::lhcp, true;
    return false;
}

double msi_attenuation_db(const MsiPattern& m, double e, double phi_deg) {
    // φ′ counter-clockwise from the boresight; the MSI horizontal cut runs clockwise: its angle is −φ′.
    double phi = std::fmod(phi_deg, 360.0);
    if (phi > 180) phi -= 360;
    if (phi <= -180) phi += 360;
    const double w = 1 - std::abs(phi) / 180;
    const double a_f = cut_value(m.vertical, -e);          // front: depression −e
    const double a_b = cut_value(m.vertical, 180.0 + e);   // back: 180° + elevation
    const double h = cut_value(m.horizontal, -phi);
    const double h0 = cut_value(m.horizontal, 0), h180 = cut_value(m.horizontal, 180);
    return w * a_f + (1 - w) * a_b + std::cos(e * rad_per_deg) * (h - w * h0 - (1 - w) * h180);
}

std::shared_ptr<const AntennaPattern> msi_pattern(const MsiPattern& msi, Source::Polarization polarization) {
    UMBRA_CHECK(!msi.horizontal.empty() && !msi.vertical.empty(), "an MSI pattern without cuts");
    return std::make_shared<MsiPatternImpl>(msi, jones_of(polarization));
}

}  // namespace umbra::raytrace
