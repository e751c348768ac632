// Test helper shared by the test binaries: the message of the InputError a call throws.
#pragma once
#include <functional>
#include <string>

#include "umbra/base/error.hpp"

namespace umbra::test {

/// what() of the umbra::InputError that `f` throws; "" when it returns normally. Other exceptions propagate, so a
/// crash-like failure is not mistaken for a clean input error.
inline std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

}  // namespace umbra::test
