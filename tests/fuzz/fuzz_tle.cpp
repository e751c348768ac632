// libFuzzer harness: TLE text (two- and three-line sets) through the parser and the SGP4 ephemeris.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "umbra/geo/ephemeris.hpp"
#include "umbra/geo/sgp4.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    umbra::fuzz::input_errors_only([&] { umbra::geo::parse_tle_text(text, "fuzz.tle"); });
    umbra::fuzz::input_errors_only([&] {
        umbra::geo::TleParseOptions strict;
        strict.reject_bad_checksum = true;
        umbra::geo::parse_tle_text(text, "fuzz.tle", strict);
    });
    umbra::fuzz::input_errors_only([&] {
        const auto eph = umbra::geo::tle_ephemeris_from_text(text, "fuzz.tle");
        // Propagation of whatever initialised: SGP4 errors are reasons (nullopt), never crashes.
        const auto t0 = umbra::geo::UtcTime::from_calendar(2012, 11, 1, 0, 0, 0.0);
        const auto t1 = umbra::geo::UtcTime::from_calendar(2012, 11, 1, 12, 0, 0.0);
        umbra::fuzz::exercise_ephemeris(*eph, t0, t1);
        umbra::geo::select_satellites(*eph, {});
    });
    return 0;
}
