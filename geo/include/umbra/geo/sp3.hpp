// SP3-c / SP3-d precise orbit files (Hilla 2002, 2016) and Lagrange interpolation of their positions.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "umbra/geo/time.hpp"
#include "umbra/base/vec.hpp"

namespace umbra::geo {

/// A precise orbit product: satellite positions in an Earth-fixed frame (ITRF/IGS) at tabulated epochs.
struct Sp3 {
    char version = 'c';                 ///< 'c' or 'd'
    char pos_vel = 'P';                 ///< 'P' positions only, 'V' positions and velocities (velocities not kept)
    std::string coordinate_system;      ///< line 1, e.g. "IGS08"
    std::string orbit_type;             ///< line 1, e.g. "FIT", "HLM"
    std::string agency;                 ///< line 1, e.g. "IGS"
    std::string time_system = "GPS";    ///< %c line: GPS, UTC, TAI, GLO, GAL, QZS, BDT, IRN
    double interval_s = 0;              ///< line 2, nominal epoch interval
    std::vector<std::string> satellites;  ///< ids as the header gives them ("G01", "R05"), in header order
    /// Epochs as continuous GPS seconds since 1980-01-06 (converted from the file's time system), increasing.
    std::vector<double> epoch_gps_s;
    /// position_m[s][e]: satellite s at epoch e, metres; valid[s][e] = 0 where the file gives no position
    /// (0.000000 in all three coordinates, or no record at that epoch).
    std::vector<std::vector<Vec3>> position_m;
    std::vector<std::vector<unsigned char>> valid;
    std::string source;                 ///< file name for messages

    /// Index of a satellite id ("G05"), or −1.
    int index_of(const std::string& id) const;
};

/// Parses SP3-c or SP3-d text. Throws InputError "source:line: ..." naming the field, its columns and text for a
/// malformed header, epoch or position line, an epoch that does not increase, an unknown time system, a satellite
/// not listed in the header, or a body without epochs. Velocity ('V'), correlation ('EP'/'EV') and comment lines are
/// skipped.
Sp3 parse_sp3(const std::string& text, const std::string& source);
/// Reads and parses a file; throws InputError when it cannot be read, is not a regular file (a FIFO, a device, a
/// directory) or is larger than 512 MiB.
Sp3 read_sp3(const std::string& path);

/// Writes SP3-c text (positions only, km with 6 decimals, clocks as 999999.999999 "unknown"); epochs must be on
/// the GPS scale (time system "GPS"). For tests and for exporting orbits computed from other sources.
std::string format_sp3(const Sp3& sp3);

/// Position [m] of satellite `sat` (index into Sp3::satellites) at `t`, by Lagrange interpolation over `points`
/// consecutive valid epochs ([2, 20], default 10: 9th order, the usual choice for 15-min IGS orbits), centred on
/// `t` where the data allow. Accuracy on 15-min GPS data: ~1 mm; a few cm within half a window of the file's
/// ends, where the window cannot be centred (tests/geo/test_sp3.cpp). Returns nullopt when `t` lies outside the
/// tabulated span or when no run of `points` consecutive valid epochs brackets `t` (a gap in the data).
std::optional<Vec3> sp3_position(const Sp3& sp3, std::size_t sat, const UtcTime& t, int points = 10);
/// Same with the time as continuous GPS seconds.
std::optional<Vec3> sp3_position_gps(const Sp3& sp3, std::size_t sat, double gps_s, int points = 10);

}  // namespace umbra::geo
