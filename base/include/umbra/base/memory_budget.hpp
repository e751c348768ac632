// The memory budget of one umbra process: every allocation whose size an input decides (a receiver grid, a DEM, a
// contour or record count, a CSV output) is estimated first and refused with a sized error when it would not fit.
//
// Contract:
//  * The limit is process-wide, set once by the command line (`--max-memory SIZE`) before any work; readers in every
//    module call check_memory() with their estimate, so the limit needs no threading through the readers' APIs.
//  * Default: default_memory_fraction (3/4) of the machine's physical memory (sysconf _SC_PHYS_PAGES x _SC_PAGE_SIZE;
//    /proc/meminfo MemTotal when sysconf cannot say; 8 GiB when neither can). The rest is left to the OS, the
//    libraries' own allocations (Embree's BVH, GDAL's block cache) and estimates that are lower bounds.
//  * An estimate is a lower bound of what the step allocates (the largest arrays it keeps, not every temporary): a
//    refusal is certain to be right, an acceptance is not a promise.
#pragma once
#include <cstdint>
#include <string>

namespace umbra {

/// Fraction of the physical memory used as the default limit.
constexpr double default_memory_fraction = 0.75;

/// Parses a size: a non-negative number with an optional unit K, M, G, T (powers of 1024; "KiB", "MB", "GiB",
/// "k"... accepted alike, case-insensitive) or B / none for bytes: "8G", "512M", "1.5GiB", "4000000".
/// Throws InputError(location, ...) naming the text and the expected form; 0 and values of 2^63 bytes and above are
/// refused (a limit of zero would refuse everything).
std::uint64_t parse_memory_size(const std::string& text, const std::string& location);

/// Physical memory of the machine in bytes (0 when unknown).
std::uint64_t physical_memory_bytes();

/// default_memory_fraction of physical_memory_bytes(), or 8 GiB when the machine's memory is unknown.
std::uint64_t default_memory_limit_bytes();

/// The limit in force: the one set by set_memory_limit, else the default.
std::uint64_t memory_limit_bytes();

/// Sets the process-wide limit (bytes > 0); 0 restores the default. `source` says where the limit came from, for the
/// messages of check_memory (a string literal: it is kept, not copied), e.g. "--max-memory-per-rank".
void set_memory_limit(std::uint64_t bytes, const char* source = "--max-memory");

/// Throws InputError(location, "WHAT would need N GiB, the limit is M GiB (SOURCE)") when `estimate_bytes`
/// (a double: products of input counts may exceed 2^64, and NaN is refused too) is above the limit.
void check_memory(double estimate_bytes, const std::string& location, const std::string& what);

/// "1.5 GiB", "12 MiB", "300 bytes": a byte count for messages.
std::string memory_text(double bytes);

}  // namespace umbra
