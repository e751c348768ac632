// RINEX 2 (2.10-2.12: GPS 'N', GLONASS 'G', QZSS 'N'/'J') and RINEX 3 (3.00-3.05, one system or mixed) navigation
// files: the broadcast ephemerides of GPS, Galileo, QZSS and BeiDou (Keplerian elements) and of GLONASS (PZ-90 state
// vectors), and satellite positions from them.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "umbra/geo/time.hpp"
#include "umbra/base/vec.hpp"

namespace umbra::geo {

/// One Keplerian broadcast record: GPS (IS-GPS-200), Galileo (OS SIS ICD §5.1.1), QZSS (IS-QZSS-PNT §5.1.1, the GPS
/// algorithm) or BeiDou (BDS-SIS-ICD-B1I §5.2.4). RINEX 2.11 Table A4 and the RINEX 3.04 GPS, Galileo, QZSS and
/// BeiDou records hold the same seven orbit lines; a few fields change meaning (Galileo: "codes on L2" = data
/// sources, "TGD" = BGD E5a/E1, "IODC" = BGD E5b/E1; BeiDou: "IODE" = AODE, "IODC" = AODC). Angles in radians;
/// times in seconds of week of the system's own time scale: GPST (GPS, QZSS), GST (Galileo: aligned to GPST, RINEX
/// writes Galileo weeks continuous with GPS weeks), BDT (BeiDou: BDT = GPST − 14 s, BDT week = GPS week − 1356).
struct KeplerEphemeris {
    char system = 'G';           ///< 'G' GPS, 'E' Galileo, 'J' QZSS, 'C' BeiDou
    int prn = 0;
    GpsTime toc;                 ///< epoch of clock, on GPS time (the record's calendar epoch, converted from BDT)
    double af0_s = 0, af1_s_s = 0, af2_s_s2 = 0;
    double iode = 0, crs_m = 0, delta_n_rad_s = 0, m0_rad = 0;
    double cuc_rad = 0, e = 0, cus_rad = 0, sqrt_a_sqrt_m = 0;
    double toe_sow = 0, cic_rad = 0, omega0_rad = 0, cis_rad = 0;
    double i0_rad = 0, crc_m = 0, omega_rad = 0, omega_dot_rad_s = 0;
    double idot_rad_s = 0, l2_codes = 0, l2p_flag = 0;
    int toe_week = 0;            ///< continuous week of toe in the system's scale (RINEX stores it without roll-over)
    double sv_accuracy_m = 0, tgd_s = 0, iodc = 0, transmission_sow = 0, fit_interval_h = 0;
    int sv_health = 0;           ///< 0 = healthy (Galileo: the SV health bits of E1-B/E5a/E5b; BeiDou: SatH1)
    int source_line = 0;         ///< line of the record's epoch in the file
    /// toe on GPS time (BeiDou: BDT week + 1356, + 14 s).
    GpsTime toe() const;
    /// BeiDou GEO satellites (C01–C05, C59–C63) use the rotated-frame algorithm of BDS-SIS-ICD §5.2.4.12.
    bool is_beidou_geo() const { return system == 'C' && (prn <= 5 || prn >= 59); }
};

/// One GLONASS broadcast record (RINEX 2.11 Table A11, RINEX 3.04 GLONASS record): the PZ-90 state vector at t_b with
/// the luni-solar accelerations of the immediate information (GLONASS ICD edition 5.1 §4.4, Table 4.5).
struct GlonassEphemeris {
    int slot = 0;                ///< orbital slot (R01–R27)
    GpsTime toc;                 ///< t_b, the epoch of the state vector, on GPS time (RINEX writes it in UTC)
    double minus_tau_n_s = 0;    ///< −τ_n: the SV clock bias (RINEX's sign convention)
    double gamma_n = 0;          ///< relative frequency bias γ_n
    double message_frame_time_s = 0;
    Vec3 position_m, velocity_m_s, acceleration_m_s2;  ///< PZ-90.11 Earth-fixed (RINEX: km, km/s, km/s²)
    int health = 0;              ///< B_n: 0 = healthy
    int frequency_channel = 0;   ///< k in [−7, 13]: L1 = 1602 + 0.5625·k MHz, L2 = 1246 + 0.4375·k MHz
    double age_days = 0;         ///< E_n, age of the operational information
    int source_line = 0;
};

/// GLONASS FDMA L1 carrier of channel k [Hz] (GLONASS ICD edition 5.1 §3.3.1.4).
constexpr double glonass_l1_frequency_hz(int channel) { return 1602.0e6 + 0.5625e6 * channel; }

struct RinexNavHeader {
    double version = 0;          ///< 2.10, 2.11, 2.12, 3.00 … 3.05
    /// 'G' GPS, 'R' GLONASS, 'E', 'C', 'J' or 'M' (mixed). RINEX 2: 'N' files are GPS, 'G' files GLONASS, and a
    /// 2.12 'N' file with a system letter in column 41 (QZSS 'J') is that system's.
    char satellite_system = 'G';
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
    std::vector<KeplerEphemeris> ephemerides;   ///< GPS, Galileo, QZSS and BeiDou records, in file order
    std::vector<GlonassEphemeris> glonass;      ///< GLONASS records, in file order
    /// Records of systems umbra does not propagate (IRNSS 'I', SBAS 'S'), passed over by their system's line count,
    /// per system letter. A diagnostic, not an error.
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

/// Parses a navigation text, RINEX 2.10-2.12 or 3.00-3.05 as its first header line says ('D' or 'E' exponents, blank
/// trailing fields as 0): GPS, Galileo, QZSS and BeiDou records into `ephemerides`, GLONASS records into `glonass`;
/// IRNSS and SBAS records are checked to be complete and counted in skipped_systems. Throws InputError
/// "source:line: ..." naming the field, its text and what was expected, for malformed or truncated input and for
/// other versions (RINEX 4 included) and file types.
RinexNav parse_rinex_nav(const std::string& text, const std::string& source, const RinexParseOptions& options = {});
/// Reads and parses a file; InputError as parse_rinex_nav, and when the path is not a regular file (a FIFO, a
/// device, a directory) or is larger than 512 MiB.
RinexNav read_rinex_nav(const std::string& path, const RinexParseOptions& options = {});

/// The record of satellite (`system`, `prn`) whose toe is nearest to `t` within ±`max_age_s` (default 2 h, GPS's
/// nominal 4 h fit interval); unhealthy records are skipped unless `allow_unhealthy`. nullptr when none qualifies.
const KeplerEphemeris* select_ephemeris(const RinexNav& nav, char system, int prn, const GpsTime& t,
                                        double max_age_s = 7200.0, bool allow_unhealthy = false);
/// The same for GPS (system 'G').
inline const KeplerEphemeris* select_ephemeris(const RinexNav& nav, int prn, const GpsTime& t,
                                               double max_age_s = 7200.0, bool allow_unhealthy = false) {
    return select_ephemeris(nav, 'G', prn, t, max_age_s, allow_unhealthy);
}
/// The GLONASS record of `slot` whose t_b is nearest to `t` within ±`max_age_s` (records come every 30 min: 15 min
/// is the nominal use; the default allows a missing record); unhealthy ones skipped unless `allow_unhealthy`.
const GlonassEphemeris* select_glonass(const RinexNav& nav, int slot, const GpsTime& t, double max_age_s = 1800.0,
                                       bool allow_unhealthy = false);

/// Satellite antenna phase centre position, Earth-fixed [m], at GPS time `t`, by the user algorithm of the record's
/// system: IS-GPS-200 Table 20-IV (GPS, QZSS), Galileo OS SIS ICD Table 58, BDS-SIS-ICD-B1I Table 5-11 (with the
/// −5° rotation of GEO satellites): corrected mean motion, Kepler's equation iterated to |ΔE| < 1e-12 rad, second
/// harmonic corrections, Ω corrected for Earth rotation at `t`, each system's μ and Ω̇_e. Frames: WGS84 (GPS),
/// GTRF (Galileo), JGS (QZSS), CGCS2000 (BeiDou) — all ITRF realisations within a few centimetres, taken as one.
/// The frame is Earth-fixed at `t` itself: the rotation of the Earth during the signal travel time (~70 ms, ~30 m)
/// is not applied — a receiver-side concern, irrelevant for the geometry (directions) umbra uses.
Vec3 kepler_satellite_ecef(const KeplerEphemeris& eph, const GpsTime& t);

/// Position [m] and Earth-fixed velocity [m/s] (central difference of kepler_satellite_ecef over ±0.5 s; velocity
/// error < 0.1 m/s).
void kepler_satellite_state(const KeplerEphemeris& eph, const GpsTime& t, Vec3& position_m, Vec3& velocity_m_s);

/// GLONASS position and velocity, PZ-90 Earth-fixed [m, m/s], at GPS time `t`: the record's state vector integrated
/// from t_b to `t` by 4th-order Runge–Kutta (steps of at most 60 s) of the equations of motion in the rotating
/// frame with the central term, J2 and the broadcast luni-solar accelerations (GLONASS ICD edition 5.1
/// §A.3.1.2, the simplified algorithm). PZ-90.11 and ITRF2008 agree to a few centimetres: taken as one.
void glonass_satellite_state(const GlonassEphemeris& eph, const GpsTime& t, Vec3& position_m, Vec3& velocity_m_s);
Vec3 glonass_satellite_ecef(const GlonassEphemeris& eph, const GpsTime& t);

/// IS-GPS-200 constants (also QZSS's).
constexpr double k_gps_mu_m3_s2 = 3.986005e14;
constexpr double k_gps_earth_rate_rad_s = 7.2921151467e-5;
/// Galileo OS SIS ICD §5.1.1 and BDS-SIS-ICD §5.2.4.9 (CGCS2000): μ and the Earth's rotation rate.
constexpr double k_galileo_mu_m3_s2 = 3.986004418e14;
constexpr double k_galileo_earth_rate_rad_s = 7.2921151467e-5;
constexpr double k_beidou_mu_m3_s2 = 3.986004418e14;
constexpr double k_beidou_earth_rate_rad_s = 7.2921150e-5;
/// PZ-90.11 (GLONASS ICD edition 5.1 §3.1.3): μ, semi-major axis, J2⁰ and the Earth's rotation rate.
constexpr double k_glonass_mu_m3_s2 = 3.986004418e14;
constexpr double k_glonass_ae_m = 6378136.0;
constexpr double k_glonass_j2 = 1082625.75e-9;
constexpr double k_glonass_earth_rate_rad_s = 7.292115e-5;

}  // namespace umbra::geo
