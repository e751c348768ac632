// Physical and numerical constants shared by every module. One definition each, so that the "no path" value and
// the speed of light cannot drift between the tracer, the study outputs and the tests.
#pragma once

namespace umbra {

inline constexpr double pi = 3.14159265358979323846264338327950288;
inline constexpr double two_pi = 2 * pi;
inline constexpr double deg_per_rad = 180 / pi;
inline constexpr double rad_per_deg = pi / 180;

/// Speed of light in vacuum, m/s (SI, exact).
inline constexpr double speed_of_light_m_s = 299792458.0;

/// The path gain (and power) reported where a receiver has no path, dB: far below any physical value, finite so that
/// CSVs and rasters stay numeric. Every gain in dB is clamped from below to this value.
inline constexpr double no_path_db = -300.0;

/// 10·log10(power) clamped to no_path_db; no_path_db for power ≤ 0 (or NaN).
double power_db(double power);

}  // namespace umbra
