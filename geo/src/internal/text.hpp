// Text helpers shared by the geo file readers (TLE, RINEX, SP3, ephemeris selectors).
#pragma once
#include <sstream>
#include <string>
#include <vector>

namespace umbra::geo::internal {

/// `s` without leading and trailing blanks (space, tab, CR, LF).
inline std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t\r\n");
    if (b == std::string::npos) return "";
    const auto e = s.find_last_not_of(" \t\r\n");
    return s.substr(b, e - b + 1);
}

/// The lines of `text` without their end-of-line characters (LF or CRLF); line i is file line i + 1.
inline std::vector<std::string> split_lines(const std::string& text) {
    std::vector<std::string> lines;
    std::istringstream in(text);
    std::string l;
    while (std::getline(in, l)) {
        while (!l.empty() && (l.back() == '\r' || l.back() == '\n')) l.pop_back();
        lines.push_back(l);
    }
    return lines;
}

}  // namespace umbra::geo::internal
