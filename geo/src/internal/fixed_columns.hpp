// Fixed-column field readers shared by the RINEX and SP3 readers: both formats are Fortran-style records whose
// fields sit at fixed columns, and both report a bad field the same way — "file:line: field `NAME` (columns A-B) =
// "TEXT" is not a number".
#pragma once
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>

#include "umbra/base/error.hpp"
#include "umbra/geo/time.hpp"
#include "internal/text.hpp"

namespace umbra::geo::internal {

/// One line of a file, with its "source:line" location; columns are 0-based in the calls, 1-based in messages.
struct FixedColumnLine {
    const std::string& text;
    std::string location;

    /// The `width` characters from column `col0` (shorter or empty past the end of the line).
    std::string field(int col0, int width) const {
        if (static_cast<int>(text.size()) <= col0) return "";
        return text.substr(std::size_t(col0), std::size_t(width));
    }
    /// Throws InputError "location: field `name` (columns a-b) = "text" why".
    [[noreturn]] void fail(const std::string& name, int col0, int width, const std::string& why) const {
        std::ostringstream os;
        os << "field `" << name << "` (columns " << col0 + 1 << "-" << col0 + width << ") = \"" << field(col0, width)
           << "\" " << why;
        throw InputError(location, os.str());
    }
    /// A real number (C/Fortran E notation); a blank field fails.
    double real(const std::string& name, int col0, int width) const {
        const std::string s = trim(field(col0, width));
        if (s.empty()) fail(name, col0, width, "is blank");
        return parse_real(s, name, col0, width);
    }
    /// A Fortran Dw.d / Ew.d field as RINEX writes it: 'D' or 'E' exponent letter, or none at all
    /// ("0.499063314480-269", seen in IGS brdc files: Fortran reads a signed exponent without its letter); a blank
    /// field reads as 0 (RINEX leaves unknown and trailing optional fields blank).
    double fortran_real(const std::string& name, int col0, int width) const {
        std::string s = trim(field(col0, width));
        if (s.empty()) return 0.0;
        for (char& c : s)
            if (c == 'D' || c == 'd') c = 'E';
        if (s.find_first_of("Ee") == std::string::npos) {
            const auto p = s.find_last_of("+-");
            if (p != std::string::npos && p > 0 &&
                (std::isdigit(static_cast<unsigned char>(s[p - 1])) || s[p - 1] == '.'))
                s.insert(p, "E");
        }
        return parse_real(s, name, col0, width);
    }
    /// A decimal integer; a blank field fails.
    int integer(const std::string& name, int col0, int width) const {
        const std::string s = trim(field(col0, width));
        if (s.empty()) fail(name, col0, width, "is blank");
        char* end = nullptr;
        const long v = std::strtol(s.c_str(), &end, 10);
        if (*end != '\0') fail(name, col0, width, "is not an integer");
        return static_cast<int>(v);
    }
    /// The calendar label "YYYY MM DD HH MM SS…" starting at column `col0`: year I4, then month, day, hour, minute
    /// as I2 each after one blank, then the second in `second_width` columns after one blank (SP3: F11.8,
    /// RINEX 3 navigation: I2). Returned on the label's own scale (UtcTime as a calendar); an impossible date
    /// throws "location: `what`: …".
    UtcTime calendar(int col0, int second_width, const std::string& what) const {
        const int year = integer("year", col0, 4), month = integer("month", col0 + 5, 2),
                  day = integer("day", col0 + 8, 2), hour = integer("hour", col0 + 11, 2),
                  minute = integer("minute", col0 + 14, 2);
        const double second = real("second", col0 + 17, second_width);
        try {
            return UtcTime::from_calendar(year, month, day, hour, minute, second);
        } catch (const InputError& e) {
            throw InputError(location, what + ": " + e.message());
        }
    }

private:
    double parse_real(const std::string& s, const std::string& name, int col0, int width) const {
        char* end = nullptr;
        errno = 0;
        const double v = std::strtod(s.c_str(), &end);
        if (end == s.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
            fail(name, col0, width, "is not a number");
        return v;
    }
};

}  // namespace umbra::geo::internal
