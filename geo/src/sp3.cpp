// SP3-c/d precise orbits: parsing (Hilla, "The Extended Standard Product 3 Orbit Format (SP3-c)", 2002, and SP3-d,
// 2016), writing SP3-c, and Lagrange interpolation (e.g. Schenewerk 2003, GPS Solutions 7: 9th order on 15-min data).
#include "umbra/geo/sp3.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "umbra/base/error.hpp"
#include "internal/fixed_columns.hpp"
#include "internal/text.hpp"
#include "internal/input_file.hpp"

namespace umbra::geo {

namespace {

constexpr std::int64_t k_gps_epoch_mjd = 44244;  // 1980-01-06

using internal::trim;

/// One line of the file with fixed-column field readers that name the field, its columns and text on failure.
struct Line : internal::FixedColumnLine {
    /// Calendar epoch in the SP3 layout "YYYY MM DD HH MM SS.SSSSSSSS" starting at column `col0` (0-based).
    UtcTime epoch(int col0) const { return calendar(col0, 11, "epoch"); }
};

/// "G 1" → "G01"; a blank system letter (SP3-a/b style) means GPS.
std::string normalize_id(std::string id) {
    if (id.size() != 3) return id;
    if (id[0] == ' ') id[0] = 'G';
    for (std::size_t i = 1; i < 3; ++i)
        if (id[i] == ' ') id[i] = '0';
    return id;
}

/// Seconds of the calendar label since 1980-01-06 00:00 on the label's own scale (every day 86400 s).
double label_seconds(const UtcTime& label) {
    return double(label.mjd_day() - k_gps_epoch_mjd) * 86400.0 + label.seconds_of_day();
}

/// An epoch label of the file's time system → continuous GPS seconds.
double gps_seconds_from_label(const UtcTime& label, const std::string& system) {
    const double s = label_seconds(label);
    if (system == "GPS" || system == "GAL" || system == "QZS" || system == "IRN") return s;  // steered to GPS time
    if (system == "TAI") return s - 19.0;                                                     // TAI − GPS = 19 s
    if (system == "BDT") return s + 14.0;                                                     // GPS − BDT = 14 s
    if (system == "UTC") return s + gps_minus_utc_s(label);
    if (system == "GLO") {  // GLONASS time = UTC + 3 h
        const UtcTime utc = label.plus_seconds(-3 * 3600.0);
        return s - 3 * 3600.0 + gps_minus_utc_s(utc);
    }
    UMBRA_CHECK(false, "time system " + system + " was not validated");
}

}  // namespace

int Sp3::index_of(const std::string& id) const {
    for (std::size_t i = 0; i < satellites.size(); ++i)
        if (satellites[i] == id) return int(i);
    return -1;
}

Sp3 parse_sp3(const std::string& text, const std::string& source) {
    const std::vector<std::string> lines = internal::split_lines(text);
    auto where = [&](std::size_t i) { return source + ":" + std::to_string(i + 1); };
    Sp3 out;
    out.source = source;
    if (lines.empty()) throw InputError(source, "empty file: not an SP3 orbit file");

    // Line 1: "#cP2012 10 31  0  0  0.00000000      97 ORBIT IGS08 HLM  IGS".
    const Line L1{lines[0], where(0)};
    if (lines[0].size() < 3 || lines[0][0] != '#' || lines[0][1] == '#')
        L1.fail("version", 0, 2, "is not an SP3 header (\"#c\" or \"#d\")");
    if (lines[0][1] != 'c' && lines[0][1] != 'd')
        L1.fail("version", 1, 1, "is not a supported SP3 version ('c' or 'd'; SP3-a/b are not read)");
    out.version = lines[0][1];
    out.pos_vel = lines[0][2];
    if (out.pos_vel != 'P' && out.pos_vel != 'V') L1.fail("position/velocity flag", 2, 1, "is not 'P' or 'V'");
    L1.epoch(3);
    const int header_epochs = L1.integer("number of epochs", 32, 7);
    if (header_epochs < 1) L1.fail("number of epochs", 32, 7, "is not a positive integer");
    out.coordinate_system = trim(L1.field(46, 5));
    out.orbit_type = trim(L1.field(52, 3));
    out.agency = trim(L1.field(56, 4));

    if (lines.size() < 2 || lines[1].compare(0, 2, "##") != 0)
        throw InputError(where(1), "second header line must start with \"##\" (GPS week, seconds, interval)");
    const Line L2{lines[1], where(1)};
    out.interval_s = L2.real("epoch interval", 24, 14);
    if (!(out.interval_s > 0)) L2.fail("epoch interval", 24, 14, "is not > 0 s");

    // Header lines up to the first epoch: satellite list ("+ "), accuracies ("++"), %c/%f/%i, comments ("/*").
    std::size_t i = 2;
    int declared_sats = -1, percent_c = 0;
    std::size_t count_line = 0;
    for (; i < lines.size(); ++i) {
        const std::string& l = lines[i];
        const Line L{l, where(i)};
        if (l.compare(0, 1, "*") == 0) break;
        if (l.compare(0, 2, "+ ") == 0) {
            if (declared_sats < 0) {
                declared_sats = L.integer("number of satellites", 3, 3);
                count_line = i;
                if (declared_sats < 1) L.fail("number of satellites", 3, 3, "is not a positive integer");
            }
            for (int k = 0; k < 17; ++k) {
                const std::string id = L.field(9 + 3 * k, 3);
                if (trim(id).empty() || trim(id) == "0" || trim(id) == "00") continue;
                if (static_cast<int>(out.satellites.size()) < declared_sats) out.satellites.push_back(normalize_id(id));
            }
        } else if (l.compare(0, 2, "++") == 0 || l.compare(0, 2, "%f") == 0 || l.compare(0, 2, "%i") == 0 ||
                   l.compare(0, 2, "/*") == 0) {
            continue;
        } else if (l.compare(0, 2, "%c") == 0) {
            if (percent_c++ == 0) {
                out.time_system = trim(L.field(9, 3));
                static const char* known[] = {"GPS", "UTC", "TAI", "GLO", "GAL", "QZS", "BDT", "IRN"};
                if (std::find(std::begin(known), std::end(known), out.time_system) == std::end(known))
                    L.fail("time system", 9, 3, "is not one of GPS, UTC, TAI, GLO, GAL, QZS, BDT, IRN");
            }
        } else if (trim(l).empty()) {
            continue;
        } else {
            throw InputError(L.location, "unexpected header line \"" + trim(l).substr(0, 20) +
                                             "\" (expected '+', '++', '%c', '%f', '%i', '/*' or the first '*' epoch)");
        }
    }
    if (declared_sats < 0) throw InputError(source, "no satellite list (\"+\" lines) in the header");
    if (static_cast<int>(out.satellites.size()) != declared_sats)
        throw InputError(where(count_line), "header declares " + std::to_string(declared_sats) + " satellites but lists " +
                                                std::to_string(out.satellites.size()));
    out.position_m.assign(out.satellites.size(), {});
    out.valid.assign(out.satellites.size(), {});

    // Body: "*  YYYY MM DD HH MM SS.SSSSSSSS" then one "P" line per satellite (km; 0.000000 = no position).
    bool eof = false;
    for (; i < lines.size(); ++i) {
        const std::string& l = lines[i];
        const Line L{l, where(i)};
        if (trim(l).empty()) continue;
        if (eof) throw InputError(L.location, "text after the \"EOF\" line");
        if (l.compare(0, 3, "EOF") == 0) {
            eof = true;
        } else if (l[0] == '*') {
            const double s = gps_seconds_from_label(L.epoch(3), out.time_system);
            if (!out.epoch_gps_s.empty() && !(s > out.epoch_gps_s.back()))
                throw InputError(L.location, "epoch does not increase (it is not after the previous epoch)");
            out.epoch_gps_s.push_back(s);
            for (std::size_t k = 0; k < out.satellites.size(); ++k) {
                out.position_m[k].push_back({});
                out.valid[k].push_back(0);
            }
        } else if (l[0] == 'P') {
            if (out.epoch_gps_s.empty()) throw InputError(L.location, "position record before the first epoch");
            const std::string id = normalize_id(L.field(1, 3));
            const int k = out.index_of(id);
            if (k < 0) L.fail("satellite", 1, 3, "is not in the header's satellite list");
            const double x = L.real("x [km]", 4, 14), y = L.real("y [km]", 18, 14), z = L.real("z [km]", 32, 14);
            const bool ok = !(x == 0.0 && y == 0.0 && z == 0.0);  // SP3: zeros mark a missing position
            if (ok && !(std::fabs(x) < 1e6 && std::fabs(y) < 1e6 && std::fabs(z) < 1e6))
                L.fail("x [km]", 4, 42, "is not a position within 1e6 km of the Earth's centre");
            out.position_m[std::size_t(k)].back() = Vec3{x, y, z} * 1000.0;
            out.valid[std::size_t(k)].back() = ok ? 1 : 0;
        } else if (l[0] == 'V' || l.compare(0, 2, "EP") == 0 || l.compare(0, 2, "EV") == 0 ||
                   l.compare(0, 2, "/*") == 0) {
            continue;  // velocities, correlations and comments: not used for geometry
        } else {
            throw InputError(L.location, "unexpected line \"" + trim(l).substr(0, 20) +
                                             "\" (expected '*' epoch, 'P' position, 'V' velocity or EOF)");
        }
    }
    if (out.epoch_gps_s.empty()) throw InputError(source, "no epoch (\"*\" line) in the file");
    if (static_cast<int>(out.epoch_gps_s.size()) != header_epochs)
        throw InputError(where(0), "header declares " + std::to_string(header_epochs) + " epochs but the file has " +
                                       std::to_string(out.epoch_gps_s.size()) + " (truncated file?)");
    return out;
}

Sp3 read_sp3(const std::string& path) {
    return parse_sp3(internal::read_text_file(path, "SP3 orbit file", internal::k_max_text_ephemeris_bytes), path);
}

std::string format_sp3(const Sp3& sp3) {
    UMBRA_CHECK(sp3.time_system == "GPS", "format_sp3 writes GPS time only");
    UMBRA_CHECK(!sp3.epoch_gps_s.empty(), "format_sp3 needs at least one epoch");
    auto label = [](double gps_s) {  // the GPS-time calendar label
        return UtcTime::from_mjd(k_gps_epoch_mjd, 0.0).plus_seconds(gps_s);
    };
    auto calendar = [&](double gps_s) {
        char buf[64];
        const auto c = label(gps_s).calendar();
        std::snprintf(buf, sizeof buf, "%4d %2d %2d %2d %2d %11.8f", c.year, c.month, c.day, c.hour, c.minute,
                      c.second);
        return std::string(buf);
    };
    std::string out;
    char buf[256];
    const double t0 = sp3.epoch_gps_s.front();
    std::snprintf(buf, sizeof buf, "#c%c%s %7zu ORBIT %-5.5s %-3.3s %-4.4s\n", 'P', calendar(t0).c_str(),
                  sp3.epoch_gps_s.size(), sp3.coordinate_system.empty() ? "IGS08" : sp3.coordinate_system.c_str(),
                  sp3.orbit_type.empty() ? "FIT" : sp3.orbit_type.c_str(),
                  sp3.agency.empty() ? "UMBR" : sp3.agency.c_str());
    out += buf;
    const int week = int(std::floor(t0 / 604800.0));
    const UtcTime l0 = label(t0);
    std::snprintf(buf, sizeof buf, "## %4d %15.8f %14.8f %5lld %15.13f\n", week, t0 - week * 604800.0, sp3.interval_s,
                  static_cast<long long>(l0.mjd_day()), l0.seconds_of_day() / 86400.0);
    out += buf;
    const std::size_t n = sp3.satellites.size();
    const std::size_t id_lines = std::max<std::size_t>(5, (n + 16) / 17);
    for (std::size_t line = 0; line < id_lines; ++line) {
        std::string l = line == 0 ? "+  " : "+        ";
        if (line == 0) {
            std::snprintf(buf, sizeof buf, "%3zu   ", n);
            l += buf;
        }
        for (std::size_t k = 0; k < 17; ++k) {
            const std::size_t s = line * 17 + k;
            l += s < n ? sp3.satellites[s] : std::string("  0");
        }
        out += l + "\n";
    }
    for (std::size_t line = 0; line < id_lines; ++line) out += "++         " + std::string(17 * 3, ' ') + "\n";
    out += "%c G  cc GPS ccc cccc cccc cccc cccc ccccc ccccc ccccc ccccc\n";
    out += "%c cc cc ccc ccc cccc cccc cccc cccc ccccc ccccc ccccc ccccc\n";
    out += "%f  1.2500000  1.025000000  0.00000000000  0.000000000000000\n";
    out += "%f  0.0000000  0.000000000  0.00000000000  0.000000000000000\n";
    out += "%i    0    0    0    0      0      0      0      0         0\n";
    out += "%i    0    0    0    0      0      0      0      0         0\n";
    out += "/* written by umbra (format_sp3)\n/*\n/*\n/*\n";
    for (std::size_t e = 0; e < sp3.epoch_gps_s.size(); ++e) {
        out += "*  " + calendar(sp3.epoch_gps_s[e]) + "\n";
        for (std::size_t s = 0; s < n; ++s) {
            const bool ok = sp3.valid[s][e] != 0;
            const Vec3 p = ok ? sp3.position_m[s][e] / 1000.0 : Vec3{};
            std::snprintf(buf, sizeof buf, "P%3s%14.6f%14.6f%14.6f%14.6f\n", sp3.satellites[s].c_str(), p.x, p.y, p.z,
                          999999.999999);
            out += buf;
        }
    }
    out += "EOF\n";
    return out;
}

std::optional<Vec3> sp3_position_gps(const Sp3& sp3, std::size_t sat, double t, int points) {
    UMBRA_CHECK(sat < sp3.satellites.size(), "satellite index out of range");
    UMBRA_CHECK(points >= 2 && points <= 20, "Lagrange interpolation uses 2 to 20 points");
    const auto& ep = sp3.epoch_gps_s;
    const int n = int(ep.size());
    if (n < points || !(t >= ep.front() - 1e-6 && t <= ep.back() + 1e-6)) return std::nullopt;
    // k: the interval [ep[k], ep[k+1]] holding t.
    int k = int(std::upper_bound(ep.begin(), ep.end(), t) - ep.begin()) - 1;
    k = std::clamp(k, 0, n - 2);
    // Windows [s, s + points) that contain the interval, tried from the centred one outwards.
    const int ideal = std::clamp(k + 1 - points / 2, 0, n - points);
    const int lo = std::max(0, k + 2 - points), hi = std::min(k, n - points);
    const auto& valid = sp3.valid[sat];
    for (int d = 0; d <= points; ++d) {
        for (int s : {ideal - d, ideal + d}) {
            if (s < lo || s > hi || (d == 0 && s != ideal)) continue;
            bool all = true;
            for (int j = s; j < s + points && all; ++j) all = valid[std::size_t(j)] != 0;
            if (!all) continue;
            // Lagrange basis with times relative to the window's centre (conditioning).
            const double tc = ep[std::size_t(s + points / 2)];
            const double x = t - tc;
            Vec3 sum;
            for (int i = s; i < s + points; ++i) {
                double w = 1.0;
                const double xi = ep[std::size_t(i)] - tc;
                for (int j = s; j < s + points; ++j)
                    if (j != i) w *= (x - (ep[std::size_t(j)] - tc)) / (xi - (ep[std::size_t(j)] - tc));
                sum += sp3.position_m[sat][std::size_t(i)] * w;
            }
            return sum;
        }
    }
    return std::nullopt;
}

std::optional<Vec3> sp3_position(const Sp3& sp3, std::size_t sat, const UtcTime& t, int points) {
    return sp3_position_gps(sp3, sat, gps_seconds(gps_from_utc(t)), points);
}

}  // namespace umbra::geo
