// Input-file checks shared by every geo reader: an input must be a regular file of a bounded size before any reader
// (GDAL, OGR, the text parsers) touches it. A FIFO would block a reader forever, /dev/zero would fill memory, a
// directory would read as an empty or odd data set.
#pragma once
#include <cstdint>
#include <string>

namespace umbra::geo::internal {

constexpr std::uint64_t k_mib = std::uint64_t(1) << 20;
constexpr std::uint64_t k_gib = std::uint64_t(1) << 30;

/// Size limits per kind of input file (the file on disk; what a grid needs in memory is checked separately).
/// Text ephemerides (TLE, RINEX navigation, SP3): read whole into memory; a day of a full GNSS SP3 is ~1 MiB and a
/// whole-catalogue TLE ~5 MiB, so 512 MiB leaves a wide margin.
constexpr std::uint64_t k_max_text_ephemeris_bytes = 512 * k_mib;
/// Vector files (footprints, contours): 4 GiB (a continent's buildings as GeoJSON is a few GiB).
constexpr std::uint64_t k_max_vector_bytes = 4 * k_gib;
/// Elevation rasters: 16 GiB on disk.
constexpr std::uint64_t k_max_raster_bytes = 16 * k_gib;

/// Throws InputError(path, ...) when `path` exists but is not a regular file (a FIFO, a device, a socket, and a
/// directory unless `allow_directory`; symbolic links are followed), or when it is larger than `max_bytes` (the
/// message gives both sizes). GDAL/OGR readers allow directories: folder data sets (an Esri File Geodatabase
/// "*.gdb", a folder of Shapefiles, an ArcInfo binary grid) are ordinary inputs, and a folder cannot block a reader
/// or fill memory as a FIFO or a device can.
/// `what` names the kind of input ("TLE file"). A path that does not exist passes, so that the reader's own
/// "cannot open" error reports it. GDAL virtual paths ("/vsizip/...", "/vsicurl/...") are left to GDAL.
void check_regular_file(const std::string& path, const char* what, std::uint64_t max_bytes,
                        bool allow_directory = false);

/// The whole content of a text input after check_regular_file, read up to max_bytes (a file that grows past it while
/// being read is refused too); InputError "cannot open WHAT" when unreadable.
std::string read_text_file(const std::string& path, const char* what, std::uint64_t max_bytes);

/// "1.5 GiB", "12 MiB", "300 bytes": a byte count for messages.
std::string byte_text(double bytes);

}  // namespace umbra::geo::internal
