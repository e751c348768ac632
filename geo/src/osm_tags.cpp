// OSM tag text: hstore `other_tags` and Simple 3D Buildings lengths (osm_tags.hpp).
#include "umbra/geo/osm_tags.hpp"

#include <cctype>
#include <cmath>
#include <cstdlib>

namespace umbra::geo {
namespace {

void skip_blanks(const std::string& s, std::size_t& i) {
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
}

/// Reads a double-quoted hstore string at s[i] ('"'), unescaping; false when it is not one or does not end.
bool read_quoted(const std::string& s, std::size_t& i, std::string& out, std::string& error) {
    if (i >= s.size() || s[i] != '"') {
        error = "a '\"' at character " + std::to_string(i) + " is expected";
        return false;
    }
    const std::size_t start = i++;
    out.clear();
    while (i < s.size()) {
        const char c = s[i++];
        if (c == '"') return true;
        if (c == '\\') {
            if (i >= s.size()) break;
            out.push_back(s[i++]);
        } else {
            out.push_back(c);
        }
    }
    error = "the string opened at character " + std::to_string(start) + " is not closed by '\"'";
    return false;
}

std::string lower_trimmed(const std::string& text) {
    std::string out;
    for (char c : text)
        if (!std::isspace(static_cast<unsigned char>(c))) out.push_back(char(std::tolower(static_cast<unsigned char>(c))));
    return out;
}

}  // namespace

bool parse_hstore(const std::string& text, std::vector<OsmTag>& tags, std::string& error) {
    tags.clear();
    std::size_t i = 0;
    skip_blanks(text, i);
    if (i == text.size()) return true;
    while (true) {
        OsmTag tag;
        if (!read_quoted(text, i, tag.key, error)) return false;
        skip_blanks(text, i);
        if (text.compare(i, 2, "=>") != 0) {
            error = "'=>' at character " + std::to_string(i) + " is expected after key \"" + tag.key + "\"";
            return false;
        }
        i += 2;
        skip_blanks(text, i);
        if (text.compare(i, 4, "NULL") == 0 || text.compare(i, 4, "null") == 0) {
            tag.is_null = true;
            i += 4;
        } else if (!read_quoted(text, i, tag.value, error)) {
            return false;
        }
        tags.push_back(std::move(tag));
        skip_blanks(text, i);
        if (i == text.size()) return true;
        if (text[i] != ',') {
            error = "',' or the end at character " + std::to_string(i) + " is expected";
            return false;
        }
        ++i;
        skip_blanks(text, i);
    }
}

bool parse_length_m(const std::string& text, double& value_m, bool allow_unit) {
    std::size_t i = 0;
    skip_blanks(text, i);
    // The number: sign, digits, one decimal separator ('.' or ','), digits, an optional exponent.
    std::string number;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) number.push_back(text[i++]);
    bool digits = false, separator = false;
    while (i < text.size()) {
        const char c = text[i];
        if (std::isdigit(static_cast<unsigned char>(c))) {
            number.push_back(c), digits = true;
        } else if ((c == '.' || c == ',') && !separator) {
            number.push_back('.'), separator = true;
        } else {
            break;
        }
        ++i;
    }
    if (!digits) return false;
    // An exponent (not OSM's, but numeric fields of other formats print large values so: "1e+30").
    if (i + 1 < text.size() && (text[i] == 'e' || text[i] == 'E')) {
        std::size_t j = i + 1;
        std::string exponent = "e";
        if (j < text.size() && (text[j] == '+' || text[j] == '-')) exponent.push_back(text[j++]);
        const std::size_t first_digit = j;
        while (j < text.size() && std::isdigit(static_cast<unsigned char>(text[j]))) exponent.push_back(text[j++]);
        if (j > first_digit) number += exponent, i = j;
    }
    char* end = nullptr;
    double value = std::strtod(number.c_str(), &end);
    if (*end != 0 || !std::isfinite(value)) return false;
    skip_blanks(text, i);
    std::string unit = text.substr(i);
    while (!unit.empty() && std::isspace(static_cast<unsigned char>(unit.back()))) unit.pop_back();
    if (unit.empty()) {
        value_m = value;
        return true;
    }
    if (!allow_unit) return false;
    if (unit == "m" || unit == "meter" || unit == "meters" || unit == "metre" || unit == "metres") {
        value_m = value;
        return true;
    }
    if (unit == "ft" || unit == "feet" || unit == "'") {
        value_m = value * 0.3048;
        return true;
    }
    // Feet and inches: 40'6" (the inches a whole or decimal number below 12).
    if (unit[0] == '\'' && unit.size() >= 3 && unit.back() == '"') {
        const std::string inches_text = unit.substr(1, unit.size() - 2);
        double inches = 0;
        std::size_t j = 0;
        skip_blanks(inches_text, j);
        if (inches_text.find_first_not_of("0123456789. ", j) != std::string::npos) return false;
        char* iend = nullptr;
        inches = std::strtod(inches_text.c_str() + j, &iend);
        while (*iend == ' ') ++iend;
        if (iend == inches_text.c_str() + j || *iend != 0 || !(inches >= 0 && inches < 12)) return false;
        value_m = value * 0.3048 + (value < 0 ? -inches : inches) * 0.0254;
        return true;
    }
    return false;
}

bool osm_value_denies(const std::string& value) {
    const std::string v = lower_trimmed(value);
    return v.empty() || v == "no" || v == "false" || v == "0";
}

}  // namespace umbra::geo
