// libFuzzer harness: RINEX 2/3 GPS navigation text through the parser and the broadcast-ephemeris positions.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "umbra/geo/ephemeris.hpp"
#include "umbra/geo/rinex.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    umbra::fuzz::input_errors_only([&] { umbra::geo::parse_rinex_nav(text, "fuzz.nav"); });
    for (const bool allow_unhealthy : {false, true}) {
        umbra::fuzz::input_errors_only([&] {
            const auto eph = umbra::geo::rinex_ephemeris_from_text(text, "fuzz.nav", allow_unhealthy);
            // The sample of tests/data/geo is of 2012-10-31 (day 305); records far from it give nullopt.
            const auto t0 = umbra::geo::UtcTime::from_calendar(2012, 10, 31, 0, 0, 0.0);
            const auto t1 = umbra::geo::UtcTime::from_calendar(2012, 10, 31, 13, 30, 0.0);
            umbra::fuzz::exercise_ephemeris(*eph, t0, t1);
        });
    }
    return 0;
}
