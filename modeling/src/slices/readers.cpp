// Contour-stack readers and writer: the umbra text and JSON formats and DICOM RT-structure dumps (text or JSON),
// as documented at read_contour_stacks in slices.hpp. These are stacks of closed planar contours per object (ROI),
// with contour ids and plane checks; contour-line map files (GeoJSON, Shapefile) are read by geo's OGR reader
// (umbra/geo/contours.hpp) instead.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "slices/internal.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/memory_budget.hpp"

namespace umbra::modeling {
using namespace slices_internal;

std::string slices_internal::number_text(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.10g", v);
    return buf;
}

namespace {

/// Drops consecutive duplicates and a closing repetition; throws when fewer than 3 distinct vertices remain.
void clean_contour(Contour& c, const std::string& location) {
    std::vector<Vec2> out;
    out.reserve(c.points.size());
    for (const auto& p : c.points) {
        if (!std::isfinite(p.x) || !std::isfinite(p.y))
            throw InputError(location, "contour '" + c.id + "' has a non-finite coordinate; expected finite numbers");
        if (out.empty() || out.back().x != p.x || out.back().y != p.y) out.push_back(p);
    }
    while (out.size() > 1 && out.front().x == out.back().x && out.front().y == out.back().y) out.pop_back();
    if (out.size() < 3)
        throw InputError(location, "contour '" + c.id + "' has " + std::to_string(out.size()) +
                                       " distinct vertices; expected at least 3");
    c.points = std::move(out);
}

/// Sorts the slices by z and merges equal z.
void finish_stack(ContourStack& s) {
    std::stable_sort(s.slices.begin(), s.slices.end(), [](const Slice& a, const Slice& b) { return a.z < b.z; });
    std::vector<Slice> merged;
    for (auto& sl : s.slices) {
        if (!merged.empty() && merged.back().z == sl.z) {
            for (auto& c : sl.contours) merged.back().contours.push_back(std::move(c));
        } else {
            merged.push_back(std::move(sl));
        }
    }
    s.slices = std::move(merged);
}

struct LineReader {
    std::istringstream in;
    std::string source, line;
    int number = 0;
    explicit LineReader(const std::string& text, std::string src) : in(text), source(std::move(src)) {}
    /// Next non-empty, non-comment line; false at the end.
    bool next() {
        while (std::getline(in, line)) {
            ++number;
            const auto hash = line.find('#');
            if (hash != std::string::npos) line.erase(hash);
            // The blanks of tokens() (operator>>: isspace), so that a returned line always has a first token.
            if (line.find_first_not_of(" \t\r\n\v\f") != std::string::npos) return true;
        }
        return false;
    }
    std::string where() const { return source + ":" + std::to_string(number); }
};

double parse_number(const std::string& token, const LineReader& r, const char* what) {
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);
    if (token.empty() || *end != '\0' || !std::isfinite(v))
        throw InputError(r.where(), std::string(what) + " = '" + token + "' is not a finite number");
    return v;
}

long parse_count(const std::string& token, const LineReader& r, const char* what) {
    char* end = nullptr;
    const long v = std::strtol(token.c_str(), &end, 10);
    if (token.empty() || *end != '\0' || v < 0)
        throw InputError(r.where(), std::string(what) + " = '" + token + "' is not a non-negative integer");
    return v;
}

std::vector<std::string> tokens(const std::string& line) {
    std::istringstream ss(line);
    std::vector<std::string> t;
    std::string w;
    while (ss >> w) t.push_back(w);
    return t;
}

std::vector<ContourStack> parse_umbra_text(const std::string& text, const std::string& source) {
    LineReader r(text, source);
    std::vector<ContourStack> stacks;
    r.next();  // the header, checked by the caller
    {
        const auto t = tokens(r.line);
        if (t.size() != 2 || t[1] != "1")
            throw InputError(r.where(), "header '" + r.line + "': expected 'umbra-contours 1'");
    }
    Slice* slice = nullptr;
    auto current_stack = [&]() -> ContourStack& {
        if (stacks.empty()) {
            stacks.push_back({std::filesystem::path(source).stem().string(), source, {}});
        }
        return stacks.back();
    };
    while (r.next()) {
        const auto t = tokens(r.line);
        if (t[0] == "stack") {
            if (t.size() < 2) throw InputError(r.where(), "'stack' needs a name");
            std::string name = r.line.substr(r.line.find("stack") + 5);
            name.erase(0, name.find_first_not_of(" \t"));
            name.erase(name.find_last_not_of(" \t\r") + 1);
            stacks.push_back({name, source, {}});
            slice = nullptr;
        } else if (t[0] == "slice") {
            if (t.size() != 2) throw InputError(r.where(), "expected 'slice Z', got '" + r.line + "'");
            auto& s = current_stack();
            s.slices.push_back({parse_number(t[1], r, "slice z"), {}});
            slice = &s.slices.back();
        } else if (t[0] == "contour") {
            if (!slice) throw InputError(r.where(), "'contour' before any 'slice Z'");
            if (t.size() != 3) throw InputError(r.where(), "expected 'contour ID N', got '" + r.line + "'");
            Contour c;
            c.id = t[1];
            const long n = parse_count(t[2], r, "contour vertex count");
            const std::string start = r.where();
            for (long k = 0; k < n; ++k) {
                if (!r.next()) throw InputError(r.where(), "contour '" + c.id + "' ends after " + std::to_string(k) +
                                                              " of " + std::to_string(n) + " vertices");
                const auto p = tokens(r.line);
                if (p.size() != 2)
                    throw InputError(r.where(), "expected 'x y' (vertex " + std::to_string(k + 1) + " of contour '" +
                                                    c.id + "'), got '" + r.line + "'");
                c.points.push_back({parse_number(p[0], r, "x"), parse_number(p[1], r, "y")});
            }
            clean_contour(c, start);
            slice->contours.push_back(std::move(c));
        } else {
            throw InputError(r.where(), "unknown keyword '" + t[0] + "'; expected stack, slice or contour");
        }
    }
    for (auto& s : stacks) finish_stack(s);
    return stacks;
}

/// The DICOM RT-structure dump of shared/data/prostate-slices (see its SOURCE.txt).
std::vector<ContourStack> parse_rtstruct_text(const std::string& text, const std::string& source) {
    LineReader r(text, source);
    std::vector<ContourStack> stacks;
    long remaining = 0;
    while (r.next()) {
        const auto t = tokens(r.line);
        if (t[0] == "ROI") {
            if (remaining > 0)
                throw InputError(r.where(), "ROI '" + stacks.back().name + "' announced " +
                                                std::to_string(remaining) + " more contours");
            if (t.size() < 4) throw InputError(r.where(), "expected 'ROI <number> <name> <ncontours>'");
            std::string name;
            for (std::size_t k = 2; k + 1 < t.size(); ++k) name += (name.empty() ? "" : " ") + t[k];
            remaining = parse_count(t.back(), r, "ROI contour count");
            stacks.push_back({name, source, {}});
        } else if (t[0] == "CONTOUR") {
            if (stacks.empty()) throw InputError(r.where(), "CONTOUR before any ROI line");
            if (t.size() != 4) throw InputError(r.where(), "expected 'CONTOUR <npts> <type> <z>'");
            if (remaining-- <= 0)
                throw InputError(r.where(), "ROI '" + stacks.back().name + "' has more contours than announced");
            const long n = parse_count(t[1], r, "contour point count");
            const double z = parse_number(t[3], r, "contour z");
            const std::string start = r.where();
            auto& stack = stacks.back();
            Contour c;
            c.id = stack.name + "#" + std::to_string(stack.slices.size() + 1) + "@z=" + number_text(z);
            for (long k = 0; k < n; ++k) {
                if (!r.next()) throw InputError(r.where(), "contour ends after " + std::to_string(k) + " points");
                const auto p = tokens(r.line);
                if (p.size() != 3) throw InputError(r.where(), "expected 'x y z', got '" + r.line + "'");
                const double pz = parse_number(p[2], r, "z");
                if (std::abs(pz - z) > 1e-3 * std::max(1.0, std::abs(z)))
                    throw InputError(r.where(), "point z = " + p[2] + " is off the contour plane z = " +
                                                    number_text(z) + "; expected planar contours");
                c.points.push_back({parse_number(p[0], r, "x"), parse_number(p[1], r, "y")});
            }
            if (t[2] != "CLOSED_PLANAR") continue;  // points and open polylines carry no region
            clean_contour(c, start);
            stack.slices.push_back({z, {std::move(c)}});
        } else {
            throw InputError(r.where(), "unknown line '" + r.line + "'; expected ROI or CONTOUR");
        }
    }
    for (auto& s : stacks) finish_stack(s);
    return stacks;
}

std::vector<Vec2> json_points(const nlohmann::json& pts, const std::string& where, bool with_z, double z) {
    if (!pts.is_array()) throw InputError(where, "'points' must be an array of [x, y] pairs");
    std::vector<Vec2> out;
    for (std::size_t k = 0; k < pts.size(); ++k) {
        const auto& p = pts[k];
        const std::size_t need = with_z ? 3 : 2;
        if (!p.is_array() || p.size() < need || !p[0].is_number() || !p[1].is_number())
            throw InputError(where, "point " + std::to_string(k) + " = " + p.dump() + "; expected [x, y" +
                                        (with_z ? ", z]" : "]"));
        if (with_z && p.size() >= 3 && p[2].is_number() &&
            std::abs(p[2].get<double>() - z) > 1e-3 * std::max(1.0, std::abs(z)))
            throw InputError(where, "point " + std::to_string(k) + " z = " + number_text(p[2].get<double>()) +
                                        " is off the contour plane z = " + number_text(z));
        out.push_back({p[0].get<double>(), p[1].get<double>()});
    }
    return out;
}

std::vector<ContourStack> parse_json(const std::string& text, const std::string& source) {
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::parse_error& e) {
        throw InputError(source, std::string("invalid JSON: ") + e.what());
    }
    std::vector<ContourStack> stacks;
    if (j.contains("rois")) {
        for (const auto& roi : j.at("rois")) {
            ContourStack s{roi.value("name", std::string("roi")), source, {}};
            std::size_t k = 0;
            for (const auto& c : roi.at("contours")) {
                ++k;
                const std::string where = source + ": ROI '" + s.name + "' contour " + std::to_string(k);
                if (!c.contains("z") || !c["z"].is_number()) throw InputError(where, "missing numeric 'z'");
                if (c.value("type", std::string("CLOSED_PLANAR")) != "CLOSED_PLANAR") continue;
                const double z = c["z"].get<double>();
                Contour con;
                con.id = s.name + "#" + std::to_string(k) + "@z=" + number_text(z);
                con.points = json_points(c.at("points"), where, true, z);
                clean_contour(con, where);
                s.slices.push_back({z, {std::move(con)}});
            }
            finish_stack(s);
            stacks.push_back(std::move(s));
        }
        return stacks;
    }
    if (j.value("format", std::string()) != "umbra-contours")
        throw InputError(source, "JSON without 'rois' needs \"format\": \"umbra-contours\"");
    // Compared as JSON: j.value("version", 0) would convert 1e30 to int out of range (UB).
    if (!j.contains("version") || !j.at("version").is_number_integer() || j.at("version") != 1)
        throw InputError(source, "version = " + j.value("version", nlohmann::json()).dump() + "; expected 1");
    for (const auto& js : j.at("stacks")) {
        ContourStack s{js.value("name", std::string("stack")), source, {}};
        std::size_t si = 0;
        for (const auto& jsl : js.at("slices")) {
            const std::string where = source + ": stack '" + s.name + "' slice " + std::to_string(si++);
            if (!jsl.contains("z") || !jsl["z"].is_number()) throw InputError(where, "missing numeric 'z'");
            Slice sl{jsl["z"].get<double>(), {}};
            std::size_t ci = 0;
            for (const auto& jc : jsl.at("contours")) {
                Contour c;
                c.id = jc.value("id", "s" + std::to_string(si - 1) + "c" + std::to_string(ci));
                const std::string cw = where + " contour '" + c.id + "'";
                c.points = json_points(jc.at("points"), cw, false, 0);
                clean_contour(c, cw);
                sl.contours.push_back(std::move(c));
                ++ci;
            }
            s.slices.push_back(std::move(sl));
        }
        finish_stack(s);
        stacks.push_back(std::move(s));
    }
    return stacks;
}

}  // namespace

std::vector<ContourStack> parse_contour_stacks(const std::string& text, const std::string& source) {
    const auto first = text.find_first_not_of(" \t\r\n");
    if (first == std::string::npos) throw InputError(source, "empty contour file");
    std::vector<ContourStack> stacks;
    try {
        if (text[first] == '{') {
            stacks = parse_json(text, source);
        } else {
            LineReader r(text, source);
            if (!r.next()) throw InputError(source, "no contour data (only comments and blank lines)");
            const auto t = tokens(r.line);
            if (t[0] == "umbra-contours") stacks = parse_umbra_text(text, source);
            else if (t[0] == "ROI") stacks = parse_rtstruct_text(text, source);
            else
                throw InputError(r.where(), "unrecognised contour file: first line '" + r.line +
                                                "'; expected 'umbra-contours 1', 'ROI ...' or JSON");
        }
    } catch (const nlohmann::json::exception& e) {
        throw InputError(source, std::string("malformed contour JSON: ") + e.what());
    }
    if (stacks.empty()) throw InputError(source, "no contour stack in the file");
    for (const auto& s : stacks)
        if (s.slices.empty()) throw InputError(source, "stack '" + s.name + "' has no closed contour");
    return stacks;
}

std::vector<ContourStack> read_contour_stacks(const std::string& path) {
    // A regular file only: a FIFO would block the read forever, a device (/dev/zero) fill memory, a directory read
    // as an empty file. The text is held three times while parsed (the stream, its string, the line reader's copy).
    std::error_code ec;
    const auto status = std::filesystem::status(path, ec);
    if (!ec && std::filesystem::exists(status)) {
        if (!std::filesystem::is_regular_file(status))
            throw InputError(path, std::string("is ") +
                                       (std::filesystem::is_directory(status) ? "a directory"
                                        : std::filesystem::is_fifo(status)    ? "a FIFO (named pipe)"
                                        : std::filesystem::is_character_file(status) ? "a character device"
                                                                                     : "not a regular file") +
                                       "; a regular file is expected as the contour file");
        const auto size = std::filesystem::file_size(path, ec);
        if (!ec) check_memory(3.0 * double(size), path, "reading the contour file (" + memory_text(double(size)) + ")");
    }
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path, "cannot open the contour file");
    std::ostringstream ss;
    ss << in.rdbuf();
    return parse_contour_stacks(ss.str(), path);
}

std::string format_contour_stacks(const std::vector<ContourStack>& stacks) {
    // Names and ids are written as one token the text reader reads back: '#' starts a comment there and blanks
    // separate tokens, so both (and control characters) become '_' (DICOM ids are "ROI#k@z=..", JSON names are
    // free text); an empty one is written "_".
    auto token = [](std::string text) {
        for (char& ch : text)
            if (ch == '#' || static_cast<unsigned char>(ch) <= ' ' || ch == '\x7f') ch = '_';
        return text.empty() ? std::string("_") : text;
    };
    std::ostringstream out;
    out.precision(17);
    out << "umbra-contours 1\n";
    for (const auto& s : stacks) {
        out << "stack " << token(s.name) << "\n";
        for (const auto& sl : s.slices) {
            out << "slice " << sl.z << "\n";
            for (const auto& c : sl.contours) {
                out << "contour " << token(c.id) << " " << c.points.size() << "\n";
                for (const auto& p : c.points) out << p.x << " " << p.y << "\n";
            }
        }
    }
    return out.str();
}

}  // namespace umbra::modeling
