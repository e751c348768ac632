// RINEX 2 and 3 GPS navigation parsing (RINEX 2.11, Gurtner & Estey 2007, Tables A3/A4; RINEX 3.04, IGS/RTCM-SC104
// 2018, GPS navigation message file) and IS-GPS-200 positions.
#include "umbra/geo/rinex.hpp"

#include <cctype>
#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>

#include "umbra/geo/ephemeris.hpp"  // system_name
#include "umbra/base/error.hpp"
#include "internal/fixed_columns.hpp"
#include "internal/text.hpp"
#include "internal/input_file.hpp"

namespace umbra::geo {

namespace {

using internal::trim;
using Line = internal::FixedColumnLine;

/// GPS week and seconds of a calendar label read on the GPS time scale (RINEX record epochs of GPS satellites);
/// UtcTime serves as a calendar here (no leap seconds inside GPS time).
GpsTime gps_time_from_label(const UtcTime& label) {
    const double s = label.seconds_since(UtcTime::from_calendar(1980, 1, 6));
    GpsTime t;
    t.week = static_cast<int>(std::floor(s / 604800.0));
    t.seconds_of_week = s - t.week * 604800.0;
    return t;
}

/// The seven "broadcast orbit" lines of a GPS record, lines[i + 1] .. lines[i + 7], whose 4 D19.12 fields start at
/// column `col0` (RINEX 2: 3, RINEX 3: 4; RINEX 2.11 Table A4 and the RINEX 3.04 GPS data record, same fields): the
/// Keplerian elements, harmonic corrections, week, health and fit interval, with the plausibility checks.
void read_gps_orbit_lines(const std::vector<std::string>& lines, std::size_t i, int col0,
                          const std::function<std::string(std::size_t)>& where, GpsEphemeris& eph) {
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
        if (trim(B.field(0, col0)) != "")
            B.fail("broadcast orbit " + std::to_string(r + 1) + " indent", 0, col0,
                   "is not blank (a GPS record has 7 orbit lines after its epoch line)");
        for (int k = 0; k < 4; ++k) {
            if (r == 6 && k >= 2) {  // spare fields: unused, and filled with junk by some producers
                v[r][k] = 0.0;
                continue;
            }
            v[r][k] = B.fortran_real(names[r][k], col0 + 19 * k, 19);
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
    if (!(eph.e >= 0.0 && eph.e < 0.1)) O2.fail("e", col0 + 19, 19, "is not a GPS eccentricity in [0, 0.1)");
    if (!(eph.sqrt_a_sqrt_m > 4000.0 && eph.sqrt_a_sqrt_m < 6000.0))
        O2.fail("sqrt(A)", col0 + 57, 19, "is not in (4000, 6000) sqrt(m)");
    const Line O3{lines[i + 3], where(i + 3)};
    if (!(eph.toe_sow >= 0.0 && eph.toe_sow < 604800.0)) O3.fail("Toe", col0, 19, "is not in [0, 604800) s");
}

/// Broadcast orbit lines after the epoch line of a RINEX 3 navigation record of `system` (RINEX 3.04 appendix,
/// one data record description per system; 3.05 adds a fourth GLONASS line: status flags, L1/L2 group delay
/// difference, URAI, health). 0 for an unknown letter.
int rinex3_orbit_lines(char system, int version_hundredths) {
    switch (system) {
        case 'G': case 'E': case 'C': case 'J': case 'I': return 7;
        case 'R': return version_hundredths >= 305 ? 4 : 3;
        case 'S': return 3;
        default: return 0;
    }
}

}  // namespace

RinexNav parse_rinex_nav(const std::string& text, const std::string& source, const RinexParseOptions& options) {
    const std::vector<std::string> lines = internal::split_lines(text);
    const std::function<std::string(std::size_t)> where = [&](std::size_t i) {
        return source + ":" + std::to_string(i + 1);
    };
    RinexNav nav;

    // Header: labels in columns 61-80. The first line says version, file type and (RINEX 3) satellite system:
    // RINEX 2.11: F9.2,11X,A1 ('N' = GPS navigation); RINEX 3.0x: F9.2,11X,A1,19X,A1 ('N', then 'G' GPS or
    // 'M' mixed).
    std::size_t i = 0;
    int version_hundredths = 0;
    bool end_of_header = false;
    for (; i < lines.size(); ++i) {
        const Line L{lines[i], where(i)};
        const std::string label = trim(L.field(60, 20));
        if (i == 0) {
            if (label != "RINEX VERSION / TYPE")
                throw InputError(L.location, "first line must be \"RINEX VERSION / TYPE\", got label \"" + label + "\"");
            nav.header.version = L.fortran_real("format version", 0, 9);
            version_hundredths = static_cast<int>(std::lround(nav.header.version * 100.0));
            const bool v2 = nav.header.version >= 2.0 && nav.header.version < 3.0;
            const bool v3 = version_hundredths >= 300 && version_hundredths <= 305;
            if (version_hundredths >= 400 && version_hundredths < 500)
                L.fail("format version", 0, 9,
                       "is RINEX 4, whose navigation records are typed messages (not supported; RINEX 2.10/2.11 "
                       "and 3.00-3.05 are)");
            if (!v2 && !v3)
                L.fail("format version", 0, 9, "is not a supported RINEX version (2.10/2.11 or 3.00-3.05)");
            const std::string type = trim(L.field(20, 1));
            if (v2 && type != "N")
                L.fail("file type", 20, 1, "is not 'N' (GPS navigation); GLONASS 'G' and mixed files are not supported");
            if (v3) {
                if (type != "N") L.fail("file type", 20, 1, "is not 'N' (navigation data)");
                const std::string system = trim(L.field(40, 1));
                if (system != "G" && system != "M")
                    L.fail("satellite system", 40, 1,
                           "is not 'G' (GPS) or 'M' (mixed): only GPS broadcast records are read");
                nav.header.satellite_system = system[0];
            }
            continue;
        }
        if (label == "END OF HEADER") {
            end_of_header = true;
            ++i;
            break;
        }
        if (label == "ION ALPHA" || label == "ION BETA") {  // RINEX 2 (and 3.00)
            double* dst = label == "ION ALPHA" ? nav.header.ion_alpha : nav.header.ion_beta;
            for (int k = 0; k < 4; ++k) dst[k] = L.fortran_real(label + "[" + std::to_string(k) + "]", 2 + 12 * k, 12);
        } else if (label == "IONOSPHERIC CORR") {  // RINEX 3.01+: A4,1X,4D12.4; GPSA = alpha, GPSB = beta
            const std::string kind = trim(L.field(0, 4));
            if (kind == "GPSA" || kind == "GPSB") {
                double* dst = kind == "GPSA" ? nav.header.ion_alpha : nav.header.ion_beta;
                for (int k = 0; k < 4; ++k)
                    dst[k] = L.fortran_real(kind + "[" + std::to_string(k) + "]", 5 + 12 * k, 12);
            }
        } else if (label == "DELTA-UTC: A0,A1,T,W") {
            nav.header.utc_a0_s = L.fortran_real("A0", 3, 19);
            nav.header.utc_a1_s_s = L.fortran_real("A1", 22, 19);
            nav.header.utc_ref_sow = L.integer("T", 41, 9);
            nav.header.utc_ref_week = L.integer("W", 50, 9);
        } else if (label == "TIME SYSTEM CORR") {  // RINEX 3.01+: A4,1X,D17.10,D16.9,1X,I6,1X,I4; GPUT = GPS − UTC
            if (trim(L.field(0, 4)) == "GPUT") {
                nav.header.utc_a0_s = L.fortran_real("a0", 5, 17);
                nav.header.utc_a1_s_s = L.fortran_real("a1", 22, 16);
                nav.header.utc_ref_sow = L.integer("T", 38, 7);
                nav.header.utc_ref_week = L.integer("W", 45, 5);
            }
        } else if (label == "LEAP SECONDS") {
            nav.header.leap_seconds = L.integer("leap seconds", 0, 6);
            nav.header.has_leap_seconds = true;
        }
    }
    if (!end_of_header) throw InputError(source, "no \"END OF HEADER\" line");
    const bool v3 = version_hundredths >= 300;

    // RINEX 2 record: epoch line "PP YY MM DD HH MM SS.S" (I2,5I3,F5.1) with the clock (3D19.12), then seven
    // broadcast orbit lines of 4 D19.12 fields at column 4.
    auto parse_record_v2 = [&](std::size_t i) {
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
        const double second = E.fortran_real("second", 17, 5);
        try {
            eph.toc = gps_time_from_label(UtcTime::from_calendar(year, month, day, hour, minute, second));
        } catch (const InputError& e) {
            throw InputError(E.location, "epoch of clock: " + e.message());
        }
        eph.af0_s = E.fortran_real("SV clock bias", 22, 19);
        eph.af1_s_s = E.fortran_real("SV clock drift", 41, 19);
        eph.af2_s_s2 = E.fortran_real("SV clock drift rate", 60, 19);
        read_gps_orbit_lines(lines, i, 3, where, eph);
        return eph;
    };

    // RINEX 3 GPS record: epoch line "Gnn YYYY MM DD HH MM SS" (A1,I2.2,1X,I4,5(1X,I2.2)) with the clock
    // (3D19.12 from column 24), then seven broadcast orbit lines of 4 D19.12 fields at column 5.
    auto parse_record_v3_gps = [&](std::size_t i) {
        if (i + 7 >= lines.size())
            throw InputError(where(i), "truncated GPS ephemeris record \"" + trim(lines[i].substr(0, 23)) + "\": " +
                                           std::to_string(lines.size() - i) + " lines where 8 are needed");
        const Line E{lines[i], where(i)};
        GpsEphemeris eph;
        eph.source_line = static_cast<int>(i + 1);
        eph.prn = E.integer("PRN", 1, 2);
        if (eph.prn < 1 || eph.prn > 63) E.fail("PRN", 1, 2, "is not in [1, 63]");
        eph.toc = gps_time_from_label(E.calendar(4, 2, "epoch of clock"));
        eph.af0_s = E.fortran_real("SV clock bias", 23, 19);
        eph.af1_s_s = E.fortran_real("SV clock drift", 42, 19);
        eph.af2_s_s2 = E.fortran_real("SV clock drift rate", 61, 19);
        read_gps_orbit_lines(lines, i, 4, where, eph);
        return eph;
    };

    // One record at line i: a GPS ephemeris is appended; a RINEX 3 record of another system is counted in
    // skipped_systems and passed over by its system's line count. Returns the number of lines it spans.
    auto parse_record = [&](std::size_t i) -> std::size_t {
        if (!v3) {
            nav.ephemerides.push_back(parse_record_v2(i));
            return 8;
        }
        const Line E{lines[i], where(i)};
        const char system = lines[i][0];  // not blank: the caller skips blank lines
        const int orbit_lines = rinex3_orbit_lines(system, version_hundredths);
        auto digit = [&](std::size_t c) {
            return c < lines[i].size() && std::isdigit(static_cast<unsigned char>(lines[i][c]));
        };
        if (orbit_lines == 0 || !digit(1) || !digit(2))
            E.fail("satellite", 0, 3,
                   "is not a record's satellite id (a system letter G, R, E, C, J, I or S and two digits, e.g. G05)");
        if (system == 'G') {
            nav.ephemerides.push_back(parse_record_v3_gps(i));
            return 8;
        }
        // Another system's record: check its orbit lines are there (indented by 4 blanks), then skip them.
        const std::string sat = E.field(0, 3);
        for (int r = 1; r <= orbit_lines; ++r) {
            const std::size_t k = i + std::size_t(r);
            if (k >= lines.size() || trim(lines[k].substr(0, std::min<std::size_t>(4, lines[k].size()))) != "" ||
                trim(lines[k]).empty())
                throw InputError(k < lines.size() ? where(k) : where(i),
                                 "truncated " + std::string(system_name(system)) + " record " + sat +
                                     " (line " + std::to_string(i + 1) + "): " +
                                     (k < lines.size() ? "\"" + trim(lines[k]).substr(0, 23) + "\"" : "end of file") +
                                     " where broadcast orbit line " + std::to_string(r) + " of " +
                                     std::to_string(orbit_lines) + " (indented by 4 blanks) was expected");
        }
        ++nav.skipped_systems[system];
        return std::size_t(orbit_lines) + 1;
    };

    for (; i < lines.size(); ++i) {
        if (trim(lines[i]).empty()) continue;
        if (!options.skip_bad_records) {
            i += parse_record(i) - 1;
            continue;
        }
        try {
            i += parse_record(i) - 1;
        } catch (const InputError& e) {
            nav.skipped_records.push_back(e.what());
            // Resume at the next epoch line: orbit lines start with 3 (RINEX 2) or 4 (RINEX 3) blanks, epoch lines
            // with the PRN or satellite id.
            while (i + 1 < lines.size() && (trim(lines[i + 1]).empty() || trim(lines[i + 1].substr(0, 3)).empty())) ++i;
        }
    }
    return nav;
}

RinexNav read_rinex_nav(const std::string& path, const RinexParseOptions& options) {
    return parse_rinex_nav(internal::read_text_file(path, "RINEX navigation file", internal::k_max_text_ephemeris_bytes), path, options);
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
