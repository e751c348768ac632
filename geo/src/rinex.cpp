// RINEX 2 GPS navigation parsing (RINEX 2.11, Gurtner & Estey 2007, Table A3/A4) and IS-GPS-200 positions.
#include "umbra/geo/rinex.hpp"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "umbra/geo/error.hpp"
#include "internal/text.hpp"

namespace umbra::geo {

namespace {

using internal::trim;

struct Line {
    const std::string& text;
    std::string location;
    std::string field(int col0, int width) const {  // 0-based start column
        if (static_cast<int>(text.size()) <= col0) return "";
        return text.substr(col0, width);
    }
    [[noreturn]] void fail(const std::string& name, int col0, int width, const std::string& why) const {
        std::ostringstream os;
        os << "field `" << name << "` (columns " << col0 + 1 << "-" << col0 + width << ") = \"" << field(col0, width)
           << "\" " << why;
        throw InputError(location, os.str());
    }
    // Fortran D19.12 (also E, and blank = 0 for the optional trailing fields).
    double real(const std::string& name, int col0, int width) const {
        std::string s = trim(field(col0, width));
        if (s.empty()) return 0.0;
        for (char& c : s)
            if (c == 'D' || c == 'd') c = 'E';
        // Fortran also reads an exponent without its letter ("0.499063314480-269", seen in IGS brdc files).
        if (s.find_first_of("Ee") == std::string::npos) {
            const auto p = s.find_last_of("+-");
            if (p != std::string::npos && p > 0 && (std::isdigit(static_cast<unsigned char>(s[p - 1])) || s[p - 1] == '.'))
                s.insert(p, "E");
        }
        char* end = nullptr;
        errno = 0;
        const double v = std::strtod(s.c_str(), &end);
        if (end == s.c_str() || *end != '\0' || errno == ERANGE) fail(name, col0, width, "is not a number");
        return v;
    }
    int integer(const std::string& name, int col0, int width) const {
        const std::string s = trim(field(col0, width));
        if (s.empty()) fail(name, col0, width, "is blank");
        char* end = nullptr;
        const long v = std::strtol(s.c_str(), &end, 10);
        if (*end != '\0') fail(name, col0, width, "is not an integer");
        return static_cast<int>(v);
    }
};

}  // namespace

RinexNav parse_rinex_nav(const std::string& text, const std::string& source, const RinexParseOptions& options) {
    const std::vector<std::string> lines = internal::split_lines(text);
    auto where = [&](std::size_t i) { return source + ":" + std::to_string(i + 1); };
    RinexNav nav;

    // Header: labels in columns 61-80.
    std::size_t i = 0;
    bool end_of_header = false;
    for (; i < lines.size(); ++i) {
        const Line L{lines[i], where(i)};
        const std::string label = trim(L.field(60, 20));
        if (i == 0) {
            if (label != "RINEX VERSION / TYPE")
                throw InputError(L.location, "first line must be \"RINEX VERSION / TYPE\", got label \"" + label + "\"");
            nav.header.version = L.real("format version", 0, 9);
            const std::string type = trim(L.field(20, 1));
            if (type != "N")
                L.fail("file type", 20, 1, "is not 'N' (GPS navigation); GLONASS 'G' and mixed files are not supported");
            if (!(nav.header.version >= 2.0 && nav.header.version < 3.0))
                L.fail("format version", 0, 9, "is not a RINEX 2 version (2.10/2.11 are supported)");
            continue;
        }
        if (label == "END OF HEADER") {
            end_of_header = true;
            ++i;
            break;
        }
        if (label == "ION ALPHA" || label == "ION BETA") {
            double* dst = label == "ION ALPHA" ? nav.header.ion_alpha : nav.header.ion_beta;
            for (int k = 0; k < 4; ++k) dst[k] = L.real(label + "[" + std::to_string(k) + "]", 2 + 12 * k, 12);
        } else if (label == "DELTA-UTC: A0,A1,T,W") {
            nav.header.utc_a0_s = L.real("A0", 3, 19);
            nav.header.utc_a1_s_s = L.real("A1", 22, 19);
            nav.header.utc_ref_sow = L.integer("T", 41, 9);
            nav.header.utc_ref_week = L.integer("W", 50, 9);
        } else if (label == "LEAP SECONDS") {
            nav.header.leap_seconds = L.integer("leap seconds", 0, 6);
            nav.header.has_leap_seconds = true;
        }
    }
    if (!end_of_header) throw InputError(source, "no \"END OF HEADER\" line");

    // Records: epoch line (PRN, date, clock) and seven "broadcast orbit" lines of 4 D19.12 fields at column 4.
    auto parse_record = [&](std::size_t i) {
        if (i + 7 >= lines.size())
            throw InputError(where(i), "truncated ephemeris record: " + std::to_string(lines.size() - i) +
                                           " lines where 8 are needed");
        const Line E{lines[i], where(i)};
        GpsEphemeris eph;
        eph.source_line = static_cast<int>(i + 1);
        eph.prn = E.integer("PRN", 0, 2);
        if (eph.prn < 1 || eph.prn > 63) E.fail("PRN", 0, 2, "is not in [1, 63]");
        int yy = E.integer("year", 3, 2);
        const int year = yy < 80 ? 2000 + yy : 1900 + yy;
        const int month = E.integer("month", 6, 2), day = E.integer("day", 9, 2), hour = E.integer("hour", 12, 2),
                  minute = E.integer("minute", 15, 2);
        const double second = E.real("second", 17, 5);
        try {
            // The epoch is a GPS time label; UtcTime serves as a calendar here (no leap seconds inside GPS time).
            const UtcTime label = UtcTime::from_calendar(year, month, day, hour, minute, second);
            const double s = label.seconds_since(UtcTime::from_calendar(1980, 1, 6));
            eph.toc.week = static_cast<int>(std::floor(s / 604800.0));
            eph.toc.seconds_of_week = s - eph.toc.week * 604800.0;
        } catch (const InputError& e) {
            throw InputError(E.location, "epoch of clock: " + e.message());
        }
        eph.af0_s = E.real("SV clock bias", 22, 19);
        eph.af1_s_s = E.real("SV clock drift", 41, 19);
        eph.af2_s_s2 = E.real("SV clock drift rate", 60, 19);

        double v[7][4];
        static const char* names[7][4] = {
            {"IODE", "Crs", "Delta n", "M0"},
            {"Cuc", "e", "Cus", "sqrt(A)"},
            {"Toe", "Cic", "OMEGA0", "Cis"},
            {"i0", "Crc", "omega", "OMEGA DOT"},
            {"IDOT", "codes on L2", "GPS week", "L2 P flag"},
            {"SV accuracy", "SV health", "TGD", "IODC"},
            {"transmission time", "fit interval", "spare", "spare"},
        };
        for (int r = 0; r < 7; ++r) {
            const Line B{lines[i + 1 + r], where(i + 1 + r)};
            if (trim(B.field(0, 3)) != "")
                B.fail("broadcast orbit " + std::to_string(r + 1) + " indent", 0, 3,
                       "is not blank (a record has 7 orbit lines after its epoch line)");
            for (int k = 0; k < 4; ++k) {
                if (r == 6 && k >= 2) {  // spare fields: unused, and filled with junk by some producers
                    v[r][k] = 0.0;
                    continue;
                }
                v[r][k] = B.real(names[r][k], 3 + 19 * k, 19);
            }
        }
        eph.iode = v[0][0];
        eph.crs_m = v[0][1];
        eph.delta_n_rad_s = v[0][2];
        eph.m0_rad = v[0][3];
        eph.cuc_rad = v[1][0];
        eph.e = v[1][1];
        eph.cus_rad = v[1][2];
        eph.sqrt_a_sqrt_m = v[1][3];
        eph.toe_sow = v[2][0];
        eph.cic_rad = v[2][1];
        eph.omega0_rad = v[2][2];
        eph.cis_rad = v[2][3];
        eph.i0_rad = v[3][0];
        eph.crc_m = v[3][1];
        eph.omega_rad = v[3][2];
        eph.omega_dot_rad_s = v[3][3];
        eph.idot_rad_s = v[4][0];
        eph.l2_codes = v[4][1];
        eph.toe_week = static_cast<int>(std::lround(v[4][2]));
        eph.l2p_flag = v[4][3];
        eph.sv_accuracy_m = v[5][0];
        eph.sv_health = static_cast<int>(std::lround(v[5][1]));
        eph.tgd_s = v[5][2];
        eph.iodc = v[5][3];
        eph.transmission_sow = v[6][0];
        eph.fit_interval_h = v[6][1];

        const Line O2{lines[i + 2], where(i + 2)};
        if (!(eph.e >= 0.0 && eph.e < 0.1)) O2.fail("e", 22, 19, "is not a GPS eccentricity in [0, 0.1)");
        if (!(eph.sqrt_a_sqrt_m > 4000.0 && eph.sqrt_a_sqrt_m < 6000.0))
            O2.fail("sqrt(A)", 60, 19, "is not in (4000, 6000) sqrt(m)");
        const Line O3{lines[i + 3], where(i + 3)};
        if (!(eph.toe_sow >= 0.0 && eph.toe_sow < 604800.0)) O3.fail("Toe", 3, 19, "is not in [0, 604800) s");
        return eph;
    };
    for (; i < lines.size(); ++i) {
        if (trim(lines[i]).empty()) continue;
        if (!options.skip_bad_records) {
            nav.ephemerides.push_back(parse_record(i));
            i += 7;
            continue;
        }
        try {
            nav.ephemerides.push_back(parse_record(i));
            i += 7;
        } catch (const InputError& e) {
            nav.skipped_records.push_back(e.what());
            // Resume at the next epoch line: orbit lines start with 3 blanks, epoch lines with the PRN.
            while (i + 1 < lines.size() && (trim(lines[i + 1]).empty() || trim(lines[i + 1].substr(0, 3)).empty())) ++i;
        }
    }
    return nav;
}

RinexNav read_rinex_nav(const std::string& path, const RinexParseOptions& options) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path, "cannot open RINEX navigation file");
    std::ostringstream ss;
    ss << in.rdbuf();
    return parse_rinex_nav(ss.str(), path, options);
}

namespace {
double seconds_between(const GpsTime& a, const GpsTime& b) {
    return static_cast<double>(a.week - b.week) * 604800.0 + (a.seconds_of_week - b.seconds_of_week);
}
}  // namespace

const GpsEphemeris* select_ephemeris(const RinexNav& nav, int prn, const GpsTime& t, double max_age_s,
                                     bool allow_unhealthy) {
    const GpsEphemeris* best = nullptr;
    double best_dt = 0.0;
    for (const auto& e : nav.ephemerides) {
        if (e.prn != prn || (e.sv_health != 0 && !allow_unhealthy)) continue;
        const double dt = std::fabs(seconds_between(t, e.toe()));
        if (dt > max_age_s) continue;
        if (!best || dt < best_dt) {  // ties keep the first (earlier transmission) record
            best = &e;
            best_dt = dt;
        }
    }
    return best;
}

Vec3 gps_satellite_ecef(const GpsEphemeris& eph, const GpsTime& t) {
    // IS-GPS-200 Table 20-IV, step by step.
    const double a = eph.sqrt_a_sqrt_m * eph.sqrt_a_sqrt_m;
    const double n0 = std::sqrt(k_gps_mu_m3_s2 / (a * a * a));
    double tk = seconds_between(t, eph.toe());  // continuous weeks make the ±302400 s wrap unnecessary
    const double n = n0 + eph.delta_n_rad_s;
    const double mk = eph.m0_rad + n * tk;

    // Kepler's equation, Newton iteration to |ΔE| < 1e-12 rad (e < 0.03 for GPS: a few iterations).
    double ek = mk;
    for (int it = 0; it < 30; ++it) {
        const double d = (ek - eph.e * std::sin(ek) - mk) / (1.0 - eph.e * std::cos(ek));
        ek -= d;
        if (std::fabs(d) < 1e-12) break;
    }
    const double vk = std::atan2(std::sqrt(1.0 - eph.e * eph.e) * std::sin(ek), std::cos(ek) - eph.e);
    const double phik = vk + eph.omega_rad;
    const double s2 = std::sin(2.0 * phik), c2 = std::cos(2.0 * phik);
    const double duk = eph.cus_rad * s2 + eph.cuc_rad * c2;  // second harmonic perturbations
    const double drk = eph.crs_m * s2 + eph.crc_m * c2;
    const double dik = eph.cis_rad * s2 + eph.cic_rad * c2;
    const double uk = phik + duk;
    const double rk = a * (1.0 - eph.e * std::cos(ek)) + drk;
    const double ik = eph.i0_rad + dik + eph.idot_rad_s * tk;
    const double xp = rk * std::cos(uk), yp = rk * std::sin(uk);
    const double omk = eph.omega0_rad + (eph.omega_dot_rad_s - k_gps_earth_rate_rad_s) * tk -
                       k_gps_earth_rate_rad_s * eph.toe_sow;
    const double co = std::cos(omk), so = std::sin(omk), ci = std::cos(ik), si = std::sin(ik);
    return {xp * co - yp * ci * so, xp * so + yp * ci * co, yp * si};
}

void gps_satellite_state(const GpsEphemeris& eph, const GpsTime& t, Vec3& position_m, Vec3& velocity_m_s) {
    GpsTime tm = t, tp = t;
    tm.seconds_of_week -= 0.5;
    tp.seconds_of_week += 0.5;
    position_m = gps_satellite_ecef(eph, t);
    velocity_m_s = gps_satellite_ecef(eph, tp) - gps_satellite_ecef(eph, tm);
}

}  // namespace umbra::geo
