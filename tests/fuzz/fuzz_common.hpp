// What a harness accepts as the answer to an input: success or umbra::InputError (bad input, reported clearly).
// Anything else — another exception type (std::bad_alloc, umbra::InternalError, std::out_of_range, ...), a crash, a
// sanitizer report, a hang or an allocation beyond -rss_limit_mb — is a finding: the harness aborts so that libFuzzer
// keeps the input as a reproducer.
#pragma once
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <typeinfo>

#include "umbra/base/error.hpp"
#include "umbra/geo/ephemeris.hpp"

namespace umbra::fuzz {

[[noreturn]] inline void finding(const std::string& what) {
    std::fprintf(stderr, "umbra fuzz finding: %s\n", what.c_str());
    std::fflush(stderr);
    std::abort();
}

/// Runs `body`, accepting InputError; every other exception is a finding.
template <class Body>
void input_errors_only(Body&& body) {
    try {
        body();
    }
    catch (const umbra::InputError&) {
    }
    catch (const std::exception& e) {
        finding(std::string("unexpected exception ") + typeid(e).name() + ": " + e.what());
    }
    catch (...) {
        finding("unexpected exception of a non-std type");
    }
}

/// Asks a loaded ephemeris what a study asks of it: the span warnings over [t0, t1] and the positions of its first
/// satellites at both ends (a position may be absent, with its reason; it may not crash).
inline void exercise_ephemeris(const umbra::geo::Ephemeris& eph, const umbra::geo::UtcTime& t0,
                               const umbra::geo::UtcTime& t1) {
    eph.span_warnings(t0, t1);
    for (std::size_t i = 0; i < eph.size() && i < 8; ++i) {
        std::string why;
        eph.position_ecef(i, t0, &why);
        eph.position_ecef(i, t1, &why);
    }
}

}  // namespace umbra::fuzz
