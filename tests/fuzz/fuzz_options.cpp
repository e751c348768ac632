// libFuzzer harness: the small text parsers of command-line option values and scenario strings — memory sizes
// (--max-memory, --max-memory-per-rank: parse_memory_size), ISO 8601 UTC instants (parse_iso8601: --start, --end,
// trajectory and constellation times), fixed satellites (--ecef X,Y,Z[:NAME], --geo LON[:NAME],
// --azel AZ,EL[,RANGE][:NAME]: fixed_sources.hpp). What a parser accepts must be usable: a memory size of at least
// one byte, an instant that formats and parses back to within the formatted precision, finite satellite positions.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "umbra/base/memory_budget.hpp"
#include "umbra/geo/fixed_sources.hpp"
#include "umbra/geo/time.hpp"

namespace {

using umbra::fuzz::finding;
namespace geo = umbra::geo;

void finite(const geo::FixedSatellite& s, const char* what) {
    if (!std::isfinite(s.ecef.x) || !std::isfinite(s.ecef.y) || !std::isfinite(s.ecef.z))
        finding(std::string(what) + ": a satellite position that is not finite");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    umbra::fuzz::input_errors_only([&] {
        if (umbra::parse_memory_size(text, "--max-memory") < 1) finding("a memory size below one byte");
    });
    umbra::fuzz::input_errors_only([&] {
        const geo::UtcTime t = geo::parse_iso8601(text);
        const std::string shown = geo::format_iso8601(t, 9);
        const geo::UtcTime back = geo::parse_iso8601(shown);
        if (!(std::fabs(back.seconds_since(t)) <= 1e-9)) finding("an instant formatted as " + shown + " parses back elsewhere");
    });
    umbra::fuzz::input_errors_only([&] { finite(geo::parse_ecef_source(text), "--ecef"); });
    umbra::fuzz::input_errors_only([&] { finite(geo::parse_geostationary_source(text), "--geo"); });
    umbra::fuzz::input_errors_only([&] {
        finite(geo::parse_azel_source(text, geo::GeodeticPoint{51.06, -3.11, 60.0}), "--azel");
    });
    return 0;
}
