// RINEX 2 (2.10/2.11) and RINEX 3 (3.00-3.05, GPS or mixed) navigation files: the GPS broadcast ephemerides, and
// satellite positions from them (IS-GPS-200 Table 20-IV).
#pragma once
#include <map>
#include <string>
#include <vector>

#include "umbra/geo/time.hpp"
#include "umbra/base/vec.hpp"

namespace umbra::geo {

/// One GPS broadcast ephemeris record (RINEX 2.11 Table A4; RINEX 3 GPS records hold the same fields). Angles in
/// radians, times in GPS seconds of week.
struct GpsEphemeris {
    int prn = 0;
    GpsTime toc;                 ///< epoch of clock (from the record's calendar epoch, GPS time)
    double af0_s = 0, af1_s_s = 0, af2_s_s2 = 0;
    double iode = 0, crs_m = 0, delta_n_rad_s = 0, m0_rad = 0;
    double cuc_rad = 0, e = 0, cus_rad = 0, sqrt_a_sqrt_m = 0;
    double toe_sow = 0, cic_rad = 0, omega0_rad = 0, cis_rad = 0;
    double i0_rad = 0, crc_m = 0, omega_rad = 0, omega_dot_rad_s = 0;
    double idot_rad_s = 0, l2_codes = 0, l2p_flag = 0;
    int toe_week = 0;            ///< continuous GPS week of toe (RINEX 2 and 3 store it without the 1024 roll-over)
    double sv_accuracy_m = 0, tgd_s = 0, iodc = 0, transmission_sow = 0, fit_interval_h = 0;
    int sv_health = 0;           ///< 0 = healthy
    int source_line = 0;         ///< line of the record's epoch in the file
    GpsTime toe() const { return GpsTime{toe_week, toe_sow}; }
};

struct RinexNavHeader {
    double version = 0;          ///< 2.10, 2.11, 3.00 … 3.05
    char satellite_system = 'G'; ///< RINEX 3: 'G' (GPS) or 'M' (mixed); RINEX 2 'N' files are GPS
    bool has_leap_seconds = false;
    int leap_seconds = 0;        ///< "LEAP SECONDS": GPS − UTC [s]
    /// ION ALPHA / ION BETA (RINEX 2), IONOSPHERIC CORR GPSA / GPSB (RINEX 3); DELTA-UTC (RINEX 2), TIME SYSTEM
    /// CORR GPUT (RINEX 3). The reference week is as the file gives it (RINEX 2 files often write it modulo 1024).
    double ion_alpha[4] = {0, 0, 0, 0}, ion_beta[4] = {0, 0, 0, 0};
    double utc_a0_s = 0, utc_a1_s_s = 0;
    int utc_ref_sow = 0, utc_ref_week = 0;
};

struct RinexNav {
    RinexNavHeader header;
    std::vector<GpsEphemeris> ephemerides;  ///< GPS records, in file order
    /// RINEX 3 mixed files: records of other systems passed over (by their system's line count), per system
    /// letter ('R' GLONASS, 'E' Galileo, 'C' BeiDou, 'J' QZSS, 'I' IRNSS, 'S' SBAS). A diagnostic, not an error.
    std::map<char, int> skipped_systems;
    /// With RinexParseOptions::skip_bad_records: one "source:line: message" per record that was skipped.
    std::vector<std::string> skipped_records;
};

struct RinexParseOptions {
    /// A malformed or truncated ephemeris record throws by default; with this set it is skipped, its error is kept
    /// in RinexNav::skipped_records, and parsing resumes at the next epoch line (a line whose columns 1-3 are not
    /// blank). Header errors always throw.
    bool skip_bad_records = false;
};

/// Parses a GPS navigation text, RINEX 2.10/2.11 or 3.00-3.05 as its first header line says ('D' or 'E'
/// exponents, blank trailing fields as 0). RINEX 3 files may be GPS ('G') or mixed ('M'): GPS records are read,
/// the other systems' records are checked to be complete and counted in skipped_systems. Throws InputError
/// "source:line: ..." naming the field, its text and what was expected, for malformed or truncated input and for
/// other versions (RINEX 4 included), file types and (RINEX 3) satellite systems.
RinexNav parse_rinex_nav(const std::string& text, const std::string& source, const RinexParseOptions& options = {});
/// Reads and parses a file; InputError as parse_rinex_nav, and when the path is not a regular file (a FIFO, a
/// device, a directory) or is larger than 512 MiB.
RinexNav read_rinex_nav(const std::string& path, const RinexParseOptions& options = {});

/// The record of `prn` whose toe is nearest to `t` within ±`max_age_s` (default 2 h, the nominal 4 h fit
/// interval); unhealthy records are skipped unless `allow_unhealthy`. Returns nullptr when none qualifies.
const GpsEphemeris* select_ephemeris(const RinexNav& nav, int prn, const GpsTime& t, double max_age_s = 7200.0,
                                     bool allow_unhealthy = false);

/// Satellite antenna phase centre position in ECEF (WGS84) [m] at GPS time `t`, by the IS-GPS-200 user
/// algorithm (Table 20-IV): corrected mean motion, Kepler's equation iterated to |ΔE| < 1e-12 rad, second
/// harmonic corrections, Ω corrected for Earth rotation at `t`. The frame is Earth-fixed at `t` itself: the
/// rotation of the Earth during the signal travel time (~70 ms, ~30 m) is not applied — a receiver-side
/// concern, irrelevant for the geometry (directions) umbra uses.
Vec3 gps_satellite_ecef(const GpsEphemeris& eph, const GpsTime& t);

/// Position [m] and Earth-fixed velocity [m/s] (central difference of gps_satellite_ecef over ±0.5 s; velocity
/// error < 0.1 m/s).
void gps_satellite_state(const GpsEphemeris& eph, const GpsTime& t, Vec3& position_m, Vec3& velocity_m_s);

/// IS-GPS-200 constants.
constexpr double k_gps_mu_m3_s2 = 3.986005e14;
constexpr double k_gps_earth_rate_rad_s = 7.2921151467e-5;

}  // namespace umbra::geo
