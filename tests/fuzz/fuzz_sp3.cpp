// libFuzzer harness: SP3-c/d text through the parser, the writer (round trip) and Lagrange interpolation.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "umbra/geo/ephemeris.hpp"
#include "umbra/geo/sp3.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    umbra::fuzz::input_errors_only([&] {
        auto sp3 = umbra::geo::parse_sp3(text, "fuzz.sp3");
        // What the writer makes of a parsed file must parse again (format_sp3 is the inverse of parse_sp3). The
        // writer labels epochs in GPS time only; epoch_gps_s is on the GPS scale whatever the file's time system.
        sp3.time_system = "GPS";
        const std::string again = umbra::geo::format_sp3(sp3);
        try {
            umbra::geo::parse_sp3(again, "fuzz.sp3 (formatted)");
        }
        catch (const umbra::InputError& e) {
            umbra::fuzz::finding(std::string("format_sp3 output does not parse: ") + e.what());
        }
    });
    umbra::fuzz::input_errors_only([&] {
        const auto eph = umbra::geo::sp3_ephemeris_from_text(text, "fuzz.sp3", 10);
        const auto t0 = umbra::geo::UtcTime::from_calendar(2012, 11, 1, 0, 0, 0.0);
        const auto t1 = umbra::geo::UtcTime::from_calendar(2012, 11, 1, 0, 7, 30.0);
        umbra::fuzz::exercise_ephemeris(*eph, t0, t1);
    });
    return 0;
}
