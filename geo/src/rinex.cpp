// RINEX 2 and 3 navigation parsing (RINEX 2.11, Gurtner & Estey 2007, Tables A3/A4 GPS, A10/A11 GLONASS; RINEX 2.12
// QZSS files as JAXA writes them; RINEX 3.04, IGS/RTCM-SC104 2018, the navigation records of every system) and the
// broadcast positions: Keplerian (IS-GPS-200, Galileo OS SIS ICD, BDS-SIS-ICD) and GLONASS (ICD edition 5.1).
#include "umbra/geo/rinex.hpp"

#include <cctype>
#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>

#include "umbra/geo/ephemeris.hpp"  // system_name
#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"
#include "internal/fixed_columns.hpp"
#include "internal/text.hpp"
#include "internal/input_file.hpp"

namespace umbra::geo {

namespace {

using internal::trim;
using Line = internal::FixedColumnLine;

/// GPS week and seconds of a calendar label read on the GPS time scale (RINEX record epochs of GPS, Galileo and
/// QZSS satellites: GST and QZSST are steered to GPST); UtcTime serves as a calendar here (no leap seconds inside GPS
/// time). `offset_s` is added: +14 s for a BeiDou label (BDT = GPST − 14 s).
GpsTime gps_time_from_label(const UtcTime& label, double offset_s = 0.0) {
    const double s = label.seconds_since(UtcTime::from_calendar(1980, 1, 6)) + offset_s;
    GpsTime t;
    t.week = static_cast<int>(std::floor(s / 604800.0));
    t.seconds_of_week = s - t.week * 604800.0;
    return t;
}

/// BDT − GPST at every epoch since BDT's origin (2006-01-01 00:00:00 UTC, when GPST − UTC was 14 s).
constexpr double k_gps_minus_bdt_s = 14.0;
/// GPS week of BDT week 0.
constexpr int k_bdt_week_in_gps_weeks = 1356;

/// The record's calendar epoch on GPS time: GLONASS labels are UTC(SU) (+3 h already removed by RINEX), BeiDou's
/// BDT, the others GPST.
GpsTime gps_time_of_epoch(char system, const UtcTime& label) {
    if (system == 'R') return gps_from_utc(label);
    return gps_time_from_label(label, system == 'C' ? k_gps_minus_bdt_s : 0.0);
}

/// Orbit line `r` (1-based) of the record whose epoch line is lines[i] must be indented by `col0` blanks; otherwise
/// the record is truncated (the next record's epoch line stands there) or misaligned.
void check_orbit_indent(const std::vector<std::string>& lines, std::size_t i, int r, int total, int col0,
                        const std::function<std::string(std::size_t)>& where, char system) {
    const std::string& line = lines[i + std::size_t(r)];
    if (trim(line.substr(0, std::min<std::size_t>(std::size_t(col0), line.size()))).empty() && !trim(line).empty())
        return;
    throw InputError(where(i + std::size_t(r)),
                     "truncated " + std::string(system_name(system)) + " record " + trim(lines[i].substr(0, 3)) +
                         " (line " + std::to_string(i + 1) + "): \"" + trim(line).substr(0, 23) +
                         "\" where broadcast orbit line " + std::to_string(r) + " of " + std::to_string(total) +
                         " (indented by " + std::to_string(col0) + " blanks) was expected");
}

/// The seven "broadcast orbit" lines of a Keplerian record, lines[i + 1] .. lines[i + 7], whose 4 D19.12 fields start
/// at column `col0` (RINEX 2: 3, RINEX 3: 4; RINEX 2.11 Table A4 and the RINEX 3.04 GPS/Galileo/QZSS/BeiDou data
/// records, same positions): the Keplerian elements, harmonic corrections, week, health and fit interval, with the
/// plausibility checks of the record's system.
void read_kepler_orbit_lines(const std::vector<std::string>& lines, std::size_t i, int col0,
                          const std::function<std::string(std::size_t)>& where, KeplerEphemeris& eph) {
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
        check_orbit_indent(lines, i, r + 1, 7, col0, where, eph.system);
        const Line B{lines[i + 1 + r], where(i + 1 + r)};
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
    // GPS orbits are near circular at 26,560 km; Galileo's (two satellites at e = 0.16), QZSS's IGSO/GEO (42,164 km)
    // and BeiDou's MEO/IGSO/GEO orbits need wider bounds.
    const bool gps = eph.system == 'G';
    const double max_e = gps ? 0.1 : 0.3, max_sqrt_a = gps ? 6000.0 : 7000.0;
    if (!(eph.e >= 0.0 && eph.e < max_e))
        O2.fail("e", col0 + 19, 19, std::string("is not a ") + system_name(eph.system) + " eccentricity in [0, " +
                                        (gps ? "0.1" : "0.3") + ")");
    if (!(eph.sqrt_a_sqrt_m > 4000.0 && eph.sqrt_a_sqrt_m < max_sqrt_a))
        O2.fail("sqrt(A)", col0 + 57, 19, std::string("is not in (4000, ") + (gps ? "6000" : "7000") + ") sqrt(m)");
    const Line O3{lines[i + 3], where(i + 3)};
    if (!(eph.toe_sow >= 0.0 && eph.toe_sow < 604800.0)) O3.fail("Toe", col0, 19, "is not in [0, 604800) s");
}

/// The three GLONASS "broadcast orbit" lines after an epoch line (RINEX 2.11 Table A11, RINEX 3.04: X, Ẋ, Ẍ, health;
/// Y, Ẏ, Ÿ, frequency number; Z, Ż, Z̈, age — km, km/s, km/s², fields at column `col0`), with plausibility checks.
void read_glonass_orbit_lines(const std::vector<std::string>& lines, std::size_t i, int col0,
                              const std::function<std::string(std::size_t)>& where, GlonassEphemeris& eph) {
    static const char* names[3][4] = {{"X", "X velocity", "X acceleration", "health"},
                                      {"Y", "Y velocity", "Y acceleration", "frequency number"},
                                      {"Z", "Z velocity", "Z acceleration", "age of operation"}};
    double v[3][4];
    for (int r = 0; r < 3; ++r) {
        check_orbit_indent(lines, i, r + 1, 3, col0, where, 'R');
        const Line B{lines[i + 1 + r], where(i + 1 + r)};
        for (int k = 0; k < 4; ++k) v[r][k] = B.fortran_real(names[r][k], col0 + 19 * k, 19);
        if (!(std::abs(v[r][0]) < 1e5)) B.fail(names[r][0], col0, 19, "is not a GLONASS coordinate (|x| < 100,000 km)");
        if (!(std::abs(v[r][1]) < 20)) B.fail(names[r][1], col0 + 19, 19, "is not a GLONASS velocity (< 20 km/s)");
        if (!(std::abs(v[r][2]) < 1e-3)) B.fail(names[r][2], col0 + 38, 19, "is not a luni-solar acceleration (< 1e-3 km/s²)");
    }
    eph.position_m = Vec3{v[0][0], v[1][0], v[2][0]} * 1000.0;
    eph.velocity_m_s = Vec3{v[0][1], v[1][1], v[2][1]} * 1000.0;
    eph.acceleration_m_s2 = Vec3{v[0][2], v[1][2], v[2][2]} * 1000.0;
    eph.health = static_cast<int>(std::lround(v[0][3]));
    eph.frequency_channel = static_cast<int>(std::lround(v[1][3]));
    // Some converters write the channel as an unsigned byte (254 for −2; seen in IGS brdc files of 2012).
    if (eph.frequency_channel >= 256 - 7 && eph.frequency_channel <= 255) eph.frequency_channel -= 256;
    eph.age_days = v[2][3];
    const double r_m = norm(eph.position_m);
    if (!(r_m > 2.0e7 && r_m < 3.0e7)) {
        std::ostringstream os;
        os << "state vector is " << r_m / 1000.0 << " km from the Earth's centre; GLONASS orbits are at ~25,500 km";
        throw InputError(where(i + 1), os.str());
    }
    const Line F{lines[i + 2], where(i + 2)};
    if (eph.frequency_channel < -7 || eph.frequency_channel > 13)
        F.fail("frequency number", col0 + 57, 19, "is not a GLONASS channel in [-7, 13]");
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

    // Header: labels in columns 61-80. The first line says version, file type and satellite system:
    // RINEX 2.1x: F9.2,11X,A1 ('N' = GPS navigation, 'G' = GLONASS; 2.12 QZSS files put the system 'J' in column 41);
    // RINEX 3.0x: F9.2,11X,A1,19X,A1 ('N', then the system: G, R, E, C, J, I, S or 'M' mixed).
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
                       "is RINEX 4, whose navigation records are typed messages (not supported; RINEX 2.10-2.12 "
                       "and 3.00-3.05 are)");
            if (!v2 && !v3)
                L.fail("format version", 0, 9, "is not a supported RINEX version (2.10-2.12 or 3.00-3.05)");
            const std::string type = trim(L.field(20, 1));
            const std::string system = trim(L.field(40, 1));
            if (v2) {
                if (type == "G") {
                    nav.header.satellite_system = 'R';
                } else if (type == "N") {
                    nav.header.satellite_system = 'G';
                    if (system == "J" || system == "E" || system == "C") nav.header.satellite_system = system[0];
                } else {
                    L.fail("file type", 20, 1, "is not 'N' (GPS or QZSS navigation) or 'G' (GLONASS navigation)");
                }
            }
            if (v3) {
                if (type != "N") L.fail("file type", 20, 1, "is not 'N' (navigation data)");
                if (system.size() != 1 || std::string("GRECJISM").find(system[0]) == std::string::npos)
                    L.fail("satellite system", 40, 1,
                           "is not a RINEX 3 system letter (G, R, E, C, J, I, S, or M for mixed)");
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
    const char file_system = nav.header.satellite_system;

    // The number of a satellite: 1-63 for the Keplerian systems (BeiDou-3 goes to C63), slots 1-27 for GLONASS.
    auto check_prn = [](const Line& E, char system, int prn, int col0, int width) {
        const int max = system == 'R' ? 27 : 63;
        if (prn < 1 || prn > max) E.fail("PRN", col0, width, "is not in [1, " + std::to_string(max) + "]");
    };

    // The record whose epoch line E is lines[i]: its three clock (GLONASS: −τ_n, γ_n, frame time) D19.12 fields from
    // column `clock_col`, its orbit lines' fields from column `orbit_col` (RINEX 2: 23 and 4, RINEX 3: 24 and 5).
    auto append_record = [&](const Line& E, std::size_t i, char system, int prn, const GpsTime& toc, int clock_col,
                             int orbit_col) {
        if (system == 'R') {
            GlonassEphemeris g;
            g.source_line = static_cast<int>(i + 1);
            g.slot = prn;
            g.toc = toc;
            g.minus_tau_n_s = E.fortran_real("SV clock bias (-TauN)", clock_col, 19);
            g.gamma_n = E.fortran_real("relative frequency bias (GammaN)", clock_col + 19, 19);
            g.message_frame_time_s = E.fortran_real("message frame time", clock_col + 38, 19);
            read_glonass_orbit_lines(lines, i, orbit_col, where, g);
            nav.glonass.push_back(g);
            return;
        }
        KeplerEphemeris eph;
        eph.system = system;
        eph.source_line = static_cast<int>(i + 1);
        eph.prn = prn;
        eph.toc = toc;
        eph.af0_s = E.fortran_real("SV clock bias", clock_col, 19);
        eph.af1_s_s = E.fortran_real("SV clock drift", clock_col + 19, 19);
        eph.af2_s_s2 = E.fortran_real("SV clock drift rate", clock_col + 38, 19);
        read_kepler_orbit_lines(lines, i, orbit_col, where, eph);
        nav.ephemerides.push_back(eph);
    };

    // RINEX 2 record: epoch line "PP YY MM DD HH MM SS.S" (I2,5I3,F5.1) with three D19.12 (GPS: clock bias, drift,
    // drift rate; GLONASS: −τ_n, γ_n, message frame time), then 7 (GPS) or 3 (GLONASS) orbit lines of 4 D19.12 at
    // column 4. RINEX 2.12 QZSS files write the satellite as "J nn" (A1,I2): every field then sits one column later.
    auto parse_record_v2 = [&](std::size_t i) -> std::size_t {
        const bool glonass = file_system == 'R';
        const std::size_t orbit_lines = glonass ? 3 : 7;
        if (i + orbit_lines >= lines.size())
            throw InputError(where(i), "truncated ephemeris record: " + std::to_string(lines.size() - i) +
                                           " lines where " + std::to_string(orbit_lines + 1) + " are needed");
        const Line E{lines[i], where(i)};
        const int o = std::isalpha(static_cast<unsigned char>(lines[i][0])) ? 1 : 0;
        const char system = o ? lines[i][0] : file_system;
        if (o && system != file_system)
            E.fail("satellite system", 0, 1, std::string("is not the file's system '") + file_system + "'");
        const int prn = E.integer("PRN", o, 2);
        check_prn(E, system, prn, o, 2);
        int yy = E.integer("year", 3 + o, 2);
        const int year = yy < 80 ? 2000 + yy : 1900 + yy;
        const int month = E.integer("month", 6 + o, 2), day = E.integer("day", 9 + o, 2),
                  hour = E.integer("hour", 12 + o, 2), minute = E.integer("minute", 15 + o, 2);
        const double second = E.fortran_real("second", 17 + o, 5);
        GpsTime toc;
        try {
            toc = gps_time_of_epoch(system, UtcTime::from_calendar(year, month, day, hour, minute, second));
        } catch (const InputError& e) {
            throw InputError(E.location, "epoch of clock: " + e.message());
        }
        append_record(E, i, system, prn, toc, 22 + o, 3 + o);
        return orbit_lines + 1;
    };

    // RINEX 3 record: epoch line "Snn YYYY MM DD HH MM SS" (A1,I2.2,1X,I4,5(1X,I2.2)) with three D19.12 from column
    // 24, then the system's orbit lines of 4 D19.12 fields at column 5.
    auto parse_record_v3 = [&](std::size_t i, char system, int orbit_lines) -> std::size_t {
        if (i + std::size_t(orbit_lines) >= lines.size())
            throw InputError(where(i), "truncated " + std::string(system_name(system)) + " ephemeris record \"" +
                                           trim(lines[i].substr(0, 23)) + "\": " + std::to_string(lines.size() - i) +
                                           " lines where " + std::to_string(orbit_lines + 1) + " are needed");
        const Line E{lines[i], where(i)};
        const int prn = E.integer("PRN", 1, 2);
        check_prn(E, system, prn, 1, 2);
        const GpsTime toc = gps_time_of_epoch(system, E.calendar(4, 2, "epoch of clock"));
        append_record(E, i, system, prn, toc, 23, 4);
        return std::size_t(orbit_lines) + 1;
    };

    // One record at line i; returns the number of lines it spans. IRNSS and SBAS records are checked to be complete
    // and counted in skipped_systems.
    auto parse_record = [&](std::size_t i) -> std::size_t {
        if (!v3) return parse_record_v2(i);
        const Line E{lines[i], where(i)};
        const char system = lines[i][0];  // not blank: the caller skips blank lines
        const int orbit_lines = rinex3_orbit_lines(system, version_hundredths);
        auto digit = [&](std::size_t c) {
            return c < lines[i].size() && std::isdigit(static_cast<unsigned char>(lines[i][c]));
        };
        if (orbit_lines == 0 || !digit(1) || !digit(2))
            E.fail("satellite", 0, 3,
                   "is not a record's satellite id (a system letter G, R, E, C, J, I or S and two digits, e.g. G05)");
        if (file_system != 'M' && system != file_system)
            E.fail("satellite", 0, 3, std::string("is not of the file's system '") + file_system + "'");
        if (std::string("GRECJ").find(system) != std::string::npos) return parse_record_v3(i, system, orbit_lines);
        // A system umbra does not propagate: check its orbit lines are there (indented by 4 blanks), then skip them.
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

GpsTime KeplerEphemeris::toe() const {
    if (system != 'C') return GpsTime{toe_week, toe_sow};
    GpsTime t{toe_week + k_bdt_week_in_gps_weeks, toe_sow + k_gps_minus_bdt_s};
    if (t.seconds_of_week >= 604800.0) t.seconds_of_week -= 604800.0, ++t.week;
    return t;
}

const KeplerEphemeris* select_ephemeris(const RinexNav& nav, char system, int prn, const GpsTime& t,
                                        double max_age_s, bool allow_unhealthy) {
    const KeplerEphemeris* best = nullptr;
    double best_dt = 0.0;
    for (const auto& e : nav.ephemerides) {
        if (e.system != system || e.prn != prn || (e.sv_health != 0 && !allow_unhealthy)) continue;
        const double dt = std::fabs(seconds_between(t, e.toe()));
        if (dt > max_age_s) continue;
        if (!best || dt < best_dt) {  // ties keep the first (earlier transmission) record
            best = &e;
            best_dt = dt;
        }
    }
    return best;
}

const GlonassEphemeris* select_glonass(const RinexNav& nav, int slot, const GpsTime& t, double max_age_s,
                                       bool allow_unhealthy) {
    const GlonassEphemeris* best = nullptr;
    double best_dt = 0.0;
    for (const auto& e : nav.glonass) {
        if (e.slot != slot || (e.health != 0 && !allow_unhealthy)) continue;
        const double dt = std::fabs(seconds_between(t, e.toc));
        if (dt > max_age_s) continue;
        if (!best || dt < best_dt) best = &e, best_dt = dt;
    }
    return best;
}

Vec3 kepler_satellite_ecef(const KeplerEphemeris& eph, const GpsTime& t) {
    // IS-GPS-200 Table 20-IV, step by step; Galileo and BeiDou use the same steps with their own constants.
    const double mu = eph.system == 'E' ? k_galileo_mu_m3_s2 : eph.system == 'C' ? k_beidou_mu_m3_s2 : k_gps_mu_m3_s2;
    const double earth_rate = eph.system == 'E'   ? k_galileo_earth_rate_rad_s
                              : eph.system == 'C' ? k_beidou_earth_rate_rad_s
                                                  : k_gps_earth_rate_rad_s;
    const double a = eph.sqrt_a_sqrt_m * eph.sqrt_a_sqrt_m;
    const double n0 = std::sqrt(mu / (a * a * a));
    const double tk = seconds_between(t, eph.toe());  // continuous weeks make the ±302400 s wrap unnecessary
    const double n = n0 + eph.delta_n_rad_s;
    const double mk = eph.m0_rad + n * tk;

    // Kepler's equation, Newton iteration to |ΔE| < 1e-12 rad (a few iterations at e < 0.2).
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
    if (eph.is_beidou_geo()) {
        // BDS-SIS-ICD-B1I §5.2.4.12 (Table 5-11, GEO): Ω without the Earth's rotation over tk, the orbit in a frame
        // rotated by −5° about x, then rotated by Ω̇_e·tk about z into BDCS.
        const double omk = eph.omega0_rad + eph.omega_dot_rad_s * tk - earth_rate * eph.toe_sow;
        const double co = std::cos(omk), so = std::sin(omk), ci = std::cos(ik), si = std::sin(ik);
        const double xg = xp * co - yp * ci * so, yg = xp * so + yp * ci * co, zg = yp * si;
        const double f = -5.0 * pi / 180.0, cf = std::cos(f), sf = std::sin(f);
        const double z = earth_rate * tk, cz = std::cos(z), sz = std::sin(z);
        const double y1 = yg * cf + zg * sf, z1 = -yg * sf + zg * cf;  // R_x(−5°)
        return {xg * cz + y1 * sz, -xg * sz + y1 * cz, z1};            // R_z(Ω̇_e·tk)
    }
    const double omk = eph.omega0_rad + (eph.omega_dot_rad_s - earth_rate) * tk - earth_rate * eph.toe_sow;
    const double co = std::cos(omk), so = std::sin(omk), ci = std::cos(ik), si = std::sin(ik);
    return {xp * co - yp * ci * so, xp * so + yp * ci * co, yp * si};
}

namespace {

struct GlonassState {
    Vec3 r, v;
};

// GLONASS ICD edition 5.1 §A.3.1.2: the equations of motion in the rotating PZ-90 frame — central field, J2⁰,
// centrifugal and Coriolis terms — plus the broadcast luni-solar accelerations, constant over the interval.
GlonassState glonass_derivative(const GlonassState& s, const Vec3& luni_solar_m_s2) {
    const double r2 = dot(s.r, s.r), r = std::sqrt(r2);
    const double mu_r3 = k_glonass_mu_m3_s2 / (r2 * r);
    const double j2 = 1.5 * k_glonass_j2 * k_glonass_mu_m3_s2 * k_glonass_ae_m * k_glonass_ae_m / (r2 * r2 * r);
    const double z2_r2 = s.r.z * s.r.z / r2;
    const double w = k_glonass_earth_rate_rad_s, w2 = w * w;
    Vec3 a;
    a.x = -mu_r3 * s.r.x - j2 * s.r.x * (1.0 - 5.0 * z2_r2) + w2 * s.r.x + 2.0 * w * s.v.y + luni_solar_m_s2.x;
    a.y = -mu_r3 * s.r.y - j2 * s.r.y * (1.0 - 5.0 * z2_r2) + w2 * s.r.y - 2.0 * w * s.v.x + luni_solar_m_s2.y;
    a.z = -mu_r3 * s.r.z - j2 * s.r.z * (3.0 - 5.0 * z2_r2) + luni_solar_m_s2.z;
    return {s.v, a};
}

}  // namespace

void glonass_satellite_state(const GlonassEphemeris& eph, const GpsTime& t, Vec3& position_m, Vec3& velocity_m_s) {
    const double span_s = seconds_between(t, eph.toc);
    const int steps = std::max(1, static_cast<int>(std::ceil(std::fabs(span_s) / 60.0)));
    const double h = span_s / steps;
    GlonassState s{eph.position_m, eph.velocity_m_s};
    auto add = [](const GlonassState& a, const GlonassState& d, double k) {
        return GlonassState{a.r + d.r * k, a.v + d.v * k};
    };
    for (int k = 0; k < steps; ++k) {  // classical 4th-order Runge–Kutta
        const GlonassState k1 = glonass_derivative(s, eph.acceleration_m_s2);
        const GlonassState k2 = glonass_derivative(add(s, k1, 0.5 * h), eph.acceleration_m_s2);
        const GlonassState k3 = glonass_derivative(add(s, k2, 0.5 * h), eph.acceleration_m_s2);
        const GlonassState k4 = glonass_derivative(add(s, k3, h), eph.acceleration_m_s2);
        s.r = s.r + (k1.r + k2.r * 2.0 + k3.r * 2.0 + k4.r) * (h / 6.0);
        s.v = s.v + (k1.v + k2.v * 2.0 + k3.v * 2.0 + k4.v) * (h / 6.0);
    }
    position_m = s.r;
    velocity_m_s = s.v;
}

Vec3 glonass_satellite_ecef(const GlonassEphemeris& eph, const GpsTime& t) {
    Vec3 p, v;
    glonass_satellite_state(eph, t, p, v);
    return p;
}

void kepler_satellite_state(const KeplerEphemeris& eph, const GpsTime& t, Vec3& position_m, Vec3& velocity_m_s) {
    GpsTime tm = t, tp = t;
    tm.seconds_of_week -= 0.5;
    tp.seconds_of_week += 0.5;
    position_m = kepler_satellite_ecef(eph, t);
    velocity_m_s = kepler_satellite_ecef(eph, tp) - kepler_satellite_ecef(eph, tm);
}

}  // namespace umbra::geo
