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

}  // namespace umbra::fuzz
