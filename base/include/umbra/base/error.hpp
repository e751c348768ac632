// umbra's error kinds: InputError for bad input (with location and offending value), UMBRA_CHECK for bugs.
#pragma once
#include <stdexcept>
#include <string>

namespace umbra {

/// Bad input: a missing file, a malformed value, data that violates a documented contract.
/// what() reads "LOCATION: MESSAGE", e.g. "scenarios/taunton.toml:14:5: receivers.height_m = -3 is not in [0, 500]".
class InputError : public std::runtime_error {
public:
    InputError(const std::string& location, const std::string& message)
        : std::runtime_error(location.empty() ? message : location + ": " + message),
          m_location(location), m_message(message) {}
    const std::string& location() const { return m_location; }
    const std::string& message() const { return m_message; }

private:
    std::string m_location;
    std::string m_message;
};

/// A broken internal invariant (a bug in umbra, not in the data).
class InternalError : public std::logic_error {
public:
    using std::logic_error::logic_error;
};

[[noreturn]] void fail_check(const char* expr, const char* file, int line, const std::string& detail);

}  // namespace umbra

#define UMBRA_CHECK(cond, detail)                                                  \
    do {                                                                           \
        if (!(cond)) ::umbra::fail_check(#cond, __FILE__, __LINE__, (detail));     \
    } while (0)
