// JSON text of an nlohmann document in the layout of umbra's small report files (frame.json, the certificate): one
// top-level member per line, every nested value on one line with ", " between elements and ": " after keys. Strings,
// integers, booleans and null are written by nlohmann (full escaping; invalid UTF-8 replaced by U+FFFD). Floating-point
// numbers are written with a fixed number of significant digits (printf %g), not nlohmann's shortest round-trip
// form: grisu2 gives 17 digits for about 0.5 % of doubles that have a 15-digit form, and a report keeps a fixed
// precision; a non-finite number is written as null. Private to the modeling module.
#pragma once
#include <cmath>
#include <cstddef>
#include <iomanip>
#include <ostream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

namespace umbra::modeling::internal {

/// `value` on one line; floating-point numbers with `digits` significant digits.
inline void write_json_inline(std::ostream& out, const nlohmann::ordered_json& value, int digits) {
    if (value.is_array()) {
        out << '[';
        bool first = true;
        for (const auto& element : value) {
            out << (first ? "" : ", ");
            write_json_inline(out, element, digits);
            first = false;
        }
        out << ']';
    } else if (value.is_object()) {
        out << '{';
        bool first = true;
        for (const auto& [key, member] : value.items()) {
            out << (first ? "" : ", ") << nlohmann::ordered_json(key).dump() << ": ";
            write_json_inline(out, member, digits);
            first = false;
        }
        out << '}';
    } else if (value.is_number_float()) {
        const double v = value.get<double>();
        if (!std::isfinite(v)) {
            out << "null";
            return;
        }
        std::ostringstream number;
        number << std::setprecision(digits) << v;
        out << number.str();
    } else {
        out << value.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
    }
}

/// `object` with one member per line, each indented by `indent` + 2 spaces and the closing brace by `indent`; no
/// newline after the closing brace.
inline std::string json_text(const nlohmann::ordered_json& object, int digits, int indent = 0) {
    const std::string pad(std::size_t(indent), ' ');
    std::ostringstream out;
    out << "{\n";
    bool first = true;
    for (const auto& [key, member] : object.items()) {
        out << (first ? "" : ",\n") << pad << "  " << nlohmann::ordered_json(key).dump() << ": ";
        write_json_inline(out, member, digits);
        first = false;
    }
    out << '\n' << pad << '}';
    return out.str();
}

}  // namespace umbra::modeling::internal
