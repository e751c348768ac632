// Contour stacks: readers, orientation and inclusion forests, planar region overlap, mapping groups (thesis
// §3.2.2, Algorithms 1 and 2), re-slicing and mesh files. No CGAL here.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "slices/internal.hpp"
#include "umbra/base/error.hpp"

namespace umbra::modeling {
using namespace slices_internal;

const char* to_string(GroupKind kind) {
    switch (kind) {
        case GroupKind::solids: return "solids";
        case GroupKind::holes: return "holes";
        case GroupKind::solid_cap: return "solid_cap";
        case GroupKind::hole_cap: return "hole_cap";
    }
    return "?";
}

namespace slices_internal {

bool inside_ring(const std::vector<Vec2>& ring, const Vec2& p) {
    bool in = false;
    const std::size_t n = ring.size();
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
        const Vec2& a = ring[i];
        const Vec2& b = ring[j];
        if ((a.y > p.y) != (b.y > p.y)) {
            const double x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if (p.x < x) in = !in;
        }
    }
    return in;
}

bool inside_rings(const Rings& rings, const Vec2& p) {
    bool in = false;
    for (const auto& r : rings)
        if (inside_ring(r, p)) in = !in;
    return in;
}

double segment_distance(const Vec2& p, const Vec2& a, const Vec2& b) {
    const double dx = b.x - a.x, dy = b.y - a.y;
    const double l2 = dx * dx + dy * dy;
    double t = l2 > 0 ? ((p.x - a.x) * dx + (p.y - a.y) * dy) / l2 : 0.0;
    t = std::clamp(t, 0.0, 1.0);
    return std::hypot(a.x + t * dx - p.x, a.y + t * dy - p.y);
}

}  // namespace slices_internal

std::vector<Vec2> simplify_ring(const std::vector<Vec2>& ring, double tolerance) {
    const std::size_t n = ring.size();
    if (n <= 3 || !(tolerance > 0)) return ring;
    // Anchors: the vertex of least x and the vertex farthest from it (both on the convex hull, so kept by any
    // simplification); Douglas-Peucker (1973) on the two chains between them, with an explicit stack.
    std::size_t a = 0;
    for (std::size_t i = 1; i < n; ++i)
        if (ring[i].x < ring[a].x || (ring[i].x == ring[a].x && ring[i].y < ring[a].y)) a = i;
    std::size_t b = a;
    double far = -1;
    for (std::size_t i = 0; i < n; ++i) {
        const double d = std::hypot(ring[i].x - ring[a].x, ring[i].y - ring[a].y);
        if (d > far) { far = d; b = i; }
    }
    std::vector<char> keep(n, 0);
    keep[a] = keep[b] = 1;
    std::vector<std::pair<std::size_t, std::size_t>> todo{{a, b}, {b, a}};  // chains i -> j, indices mod n
    while (!todo.empty()) {
        const auto [i, j] = todo.back();
        todo.pop_back();
        double worst = -1;
        std::size_t at = i;
        for (std::size_t k = (i + 1) % n; k != j; k = (k + 1) % n) {
            const double d = segment_distance(ring[k], ring[i], ring[j]);
            if (d > worst) { worst = d; at = k; }
        }
        if (worst > tolerance) {
            keep[at] = 1;
            todo.push_back({i, at});
            todo.push_back({at, j});
        }
    }
    // The anchors themselves go when the chord between their kept neighbours covers them and everything between.
    for (const std::size_t v : {a, b}) {
        std::size_t p = (v + n - 1) % n, q = (v + 1) % n;
        while (!keep[p]) p = (p + n - 1) % n;
        while (!keep[q]) q = (q + 1) % n;
        if (p == q || p == v) continue;
        bool covered = true;
        for (std::size_t k = (p + 1) % n; k != q && covered; k = (k + 1) % n)
            covered = segment_distance(ring[k], ring[p], ring[q]) <= tolerance;
        if (covered) keep[v] = 0;
    }
    std::vector<Vec2> out;
    for (std::size_t i = 0; i < n; ++i)
        if (keep[i]) out.push_back(ring[i]);
    return out.size() >= 3 ? out : ring;
}

// =============================================================================================================
// Readers

namespace {

std::string fmt(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.10g", v);
    return buf;
}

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
            if (line.find_first_not_of(" \t\r") != std::string::npos) return true;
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
            c.id = stack.name + "#" + std::to_string(stack.slices.size() + 1) + "@z=" + fmt(z);
            for (long k = 0; k < n; ++k) {
                if (!r.next()) throw InputError(r.where(), "contour ends after " + std::to_string(k) + " points");
                const auto p = tokens(r.line);
                if (p.size() != 3) throw InputError(r.where(), "expected 'x y z', got '" + r.line + "'");
                const double pz = parse_number(p[2], r, "z");
                if (std::abs(pz - z) > 1e-3 * std::max(1.0, std::abs(z)))
                    throw InputError(r.where(), "point z = " + p[2] + " is off the contour plane z = " + fmt(z) +
                                                    "; expected planar contours");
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
            throw InputError(where, "point " + std::to_string(k) + " z = " + fmt(p[2].get<double>()) +
                                        " is off the contour plane z = " + fmt(z));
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
                con.id = s.name + "#" + std::to_string(k) + "@z=" + fmt(z);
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
    if (j.value("version", 0) != 1)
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
            r.next();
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
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path, "cannot open the contour file");
    std::ostringstream ss;
    ss << in.rdbuf();
    return parse_contour_stacks(ss.str(), path);
}

std::string format_contour_stacks(const std::vector<ContourStack>& stacks) {
    std::ostringstream out;
    out.precision(17);
    out << "umbra-contours 1\n";
    for (const auto& s : stacks) {
        out << "stack " << s.name << "\n";
        for (const auto& sl : s.slices) {
            out << "slice " << sl.z << "\n";
            for (const auto& c : sl.contours) {
                out << "contour " << c.id << " " << c.points.size() << "\n";
                for (const auto& p : c.points) out << p.x << " " << p.y << "\n";
            }
        }
    }
    return out.str();
}

// =============================================================================================================
// Orientation and inclusion forest

double signed_area(const std::vector<Vec2>& ring) {
    double a = 0;
    const std::size_t n = ring.size();
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) a += (ring[j].x + ring[i].x) * (ring[i].y - ring[j].y);
    return 0.5 * a;
}

namespace {

struct Box {
    double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
    void add(const Vec2& p) {
        x0 = std::min(x0, p.x); y0 = std::min(y0, p.y);
        x1 = std::max(x1, p.x); y1 = std::max(y1, p.y);
    }
    bool overlaps(const Box& o) const { return x0 <= o.x1 && o.x0 <= x1 && y0 <= o.y1 && o.y0 <= y1; }
    bool contains(const Box& o) const { return x0 <= o.x0 && o.x1 <= x1 && y0 <= o.y0 && o.y1 <= y1; }
    double diag() const { return std::hypot(x1 - x0, y1 - y0); }
};

Box box_of(const std::vector<Vec2>& pts) {
    Box b;
    for (const auto& p : pts) b.add(p);
    return b;
}

/// Segments a-b and c-d intersect (touching and collinear overlap included).
bool segments_intersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
    const double o1 = cross2(a, b, c), o2 = cross2(a, b, d), o3 = cross2(c, d, a), o4 = cross2(c, d, b);
    if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0))) return true;
    auto on = [](const Vec2& p, const Vec2& q, const Vec2& r) {  // r on segment pq, given collinear
        return std::min(p.x, q.x) <= r.x && r.x <= std::max(p.x, q.x) && std::min(p.y, q.y) <= r.y &&
               r.y <= std::max(p.y, q.y);
    };
    return (o1 == 0 && on(a, b, c)) || (o2 == 0 && on(a, b, d)) || (o3 == 0 && on(c, d, a)) ||
           (o4 == 0 && on(c, d, b));
}

/// A uniform grid over segments (contour edges), for crossing searches and overlap areas.
struct EdgeRef {
    std::uint32_t ring, index;
};

class SegmentGrid {
public:
    SegmentGrid(const Rings& rings, std::size_t edge_count) : m_rings(rings) {
        for (const auto& r : rings)
            for (const auto& p : r) m_box.add(p);
        const double w = std::max(m_box.x1 - m_box.x0, 1e-300), h = std::max(m_box.y1 - m_box.y0, 1e-300);
        const double cells = std::max<double>(1.0, static_cast<double>(edge_count));
        m_cell = std::max(std::sqrt(w * h / cells), std::max(w, h) / 2048.0);
        m_nx = std::min<long>(4096, static_cast<long>(w / m_cell) + 1);
        m_ny = std::min<long>(4096, static_cast<long>(h / m_cell) + 1);
        m_cells.resize(static_cast<std::size_t>(m_nx * m_ny));
        for (std::uint32_t ri = 0; ri < rings.size(); ++ri) {
            const auto& r = rings[ri];
            for (std::uint32_t i = 0; i < r.size(); ++i) {
                const Vec2& a = r[i];
                const Vec2& b = r[(i + 1) % r.size()];
                long cx0, cy0, cx1, cy1;
                cell_range(std::min(a.x, b.x), std::min(a.y, b.y), std::max(a.x, b.x), std::max(a.y, b.y), cx0, cy0,
                           cx1, cy1);
                for (long cy = cy0; cy <= cy1; ++cy)
                    for (long cx = cx0; cx <= cx1; ++cx) m_cells[cy * m_nx + cx].push_back({ri, i});
            }
        }
        m_stamp.resize(rings.size());
        for (std::size_t ri = 0; ri < rings.size(); ++ri) m_stamp[ri].assign(rings[ri].size(), 0);
    }
    /// Calls f(EdgeRef) once for every edge whose cells meet the box.
    template <class F>
    void query(double x0, double y0, double x1, double y1, F&& f) {
        if (x1 < m_box.x0 || x0 > m_box.x1 || y1 < m_box.y0 || y0 > m_box.y1) return;
        ++m_query;
        long cx0, cy0, cx1, cy1;
        cell_range(x0, y0, x1, y1, cx0, cy0, cx1, cy1);
        for (long cy = cy0; cy <= cy1; ++cy)
            for (long cx = cx0; cx <= cx1; ++cx)
                for (const auto& e : m_cells[cy * m_nx + cx]) {
                    auto& s = m_stamp[e.ring][e.index];
                    if (s == m_query) continue;
                    s = m_query;
                    f(e);
                }
    }
    const Rings& rings() const { return m_rings; }
    const std::vector<std::vector<EdgeRef>>& cells() const { return m_cells; }

private:
    void cell_range(double x0, double y0, double x1, double y1, long& cx0, long& cy0, long& cx1, long& cy1) const {
        auto cl = [](double v, long n) { return std::clamp(static_cast<long>(std::floor(v)), 0L, n - 1); };
        cx0 = cl((x0 - m_box.x0) / m_cell, m_nx);
        cx1 = cl((x1 - m_box.x0) / m_cell, m_nx);
        cy0 = cl((y0 - m_box.y0) / m_cell, m_ny);
        cy1 = cl((y1 - m_box.y0) / m_cell, m_ny);
    }
    const Rings& m_rings;
    Box m_box;
    double m_cell = 1;
    long m_nx = 1, m_ny = 1;
    std::vector<std::vector<EdgeRef>> m_cells;
    std::vector<std::vector<std::uint32_t>> m_stamp;
    std::uint32_t m_query = 0;
};

}  // namespace

SliceForest orient_and_nest(Slice& slice, const std::string& location) {
    const std::size_t k = slice.contours.size();
    auto where_c = [&](std::size_t i) { return "contour '" + slice.contours[i].id + "'"; };
    const std::string loc = location + ": slice z = " + fmt(slice.z);
    if (k == 0) throw InputError(loc, "slice has no contour");
    Rings rings(k);
    std::size_t edges = 0;
    std::vector<double> area(k);
    std::vector<Box> boxes(k);
    for (std::size_t i = 0; i < k; ++i) {
        rings[i] = slice.contours[i].points;
        edges += rings[i].size();
        area[i] = signed_area(rings[i]);
        boxes[i] = box_of(rings[i]);
    }
    // Crossings: every pair of edges that share a grid cell, except consecutive edges of one contour.
    SegmentGrid grid(rings, edges);
    for (const auto& cell : grid.cells()) {
        for (std::size_t u = 0; u < cell.size(); ++u) {
            for (std::size_t v = u + 1; v < cell.size(); ++v) {
                const EdgeRef e = cell[u], f = cell[v];
                const auto& r1 = rings[e.ring];
                const auto& r2 = rings[f.ring];
                const Vec2 &a = r1[e.index], &b = r1[(e.index + 1) % r1.size()];
                const Vec2 &c = r2[f.index], &d = r2[(f.index + 1) % r2.size()];
                const std::size_t n = r1.size();
                if (e.ring == f.ring) {
                    const bool next = (e.index + 1) % n == f.index, prev = (f.index + 1) % n == e.index;
                    if (next || prev) {
                        // Consecutive edges meet at one vertex; they overlap only if they fold back on each other.
                        const Vec2 &p = next ? a : c, &q = next ? b : d, &s = next ? d : b;
                        if (cross2(p, q, s) == 0 && (q.x - p.x) * (s.x - q.x) + (q.y - p.y) * (s.y - q.y) < 0)
                            throw InputError(loc, where_c(e.ring) + " self-intersects: it folds back at vertex (" +
                                                      fmt(q.x) + ", " + fmt(q.y) + "); expected a simple polygon");
                        if (n > 3) continue;
                        continue;
                    }
                }
                if (!segments_intersect(a, b, c, d)) continue;
                const Vec2 at{(a.x + b.x + c.x + d.x) / 4, (a.y + b.y + c.y + d.y) / 4};
                const std::string near = " near (" + fmt(at.x) + ", " + fmt(at.y) + ")";
                if (e.ring == f.ring)
                    throw InputError(loc, where_c(e.ring) + " self-intersects: edges " + std::to_string(e.index) +
                                              " and " + std::to_string(f.index) + " meet" + near +
                                              "; expected a simple polygon");
                throw InputError(loc, "contours '" + slice.contours[e.ring].id + "' and '" +
                                          slice.contours[f.ring].id + "' cross or touch" + near +
                                          "; expected disjoint or nested contours");
            }
        }
    }
    for (std::size_t i = 0; i < k; ++i)
        if (!(std::abs(area[i]) > 1e-12 * boxes[i].diag() * boxes[i].diag()))
            throw InputError(loc, where_c(i) + " has zero area; expected a simple closed polygon");
    // Inclusion: the parent is the smallest contour containing one of the vertices (no crossings, so any vertex).
    SliceForest forest;
    forest.nodes.resize(k);
    for (std::size_t i = 0; i < k; ++i) {
        int best = -1;
        for (std::size_t j = 0; j < k; ++j) {
            if (j == i || std::abs(area[j]) <= std::abs(area[i]) || !boxes[j].contains(boxes[i])) continue;
            if (!inside_ring(rings[j], rings[i][0])) continue;
            if (best < 0 || std::abs(area[j]) < std::abs(area[best])) best = static_cast<int>(j);
        }
        forest.nodes[i].parent = best;
    }
    for (std::size_t i = 0; i < k; ++i) {
        const int p = forest.nodes[i].parent;
        if (p < 0) forest.roots.push_back(static_cast<int>(i));
        else forest.nodes[p].children.push_back(static_cast<int>(i));
    }
    // Depth by walking up (forests are shallow).
    for (std::size_t i = 0; i < k; ++i) {
        int d = 0;
        for (int p = forest.nodes[i].parent; p >= 0; p = forest.nodes[p].parent) ++d;
        auto& node = forest.nodes[i];
        node.depth = d;
        node.solid = d % 2 == 0;
        auto& pts = slice.contours[i].points;
        if ((area[i] > 0) != node.solid) std::reverse(pts.begin(), pts.end());
        node.signed_area = node.solid ? std::abs(area[i]) : -std::abs(area[i]);
    }
    return forest;
}

// =============================================================================================================
// Region overlap: Area(A ∩ B) by Green's theorem over the boundary pieces of each region inside the other.

namespace {

/// Sum of ∫ x dy over the pieces of ∂P inside Q. Pieces on ∂Q count when they run the same way and `take_shared`.
double boundary_inside(const Rings& p, SegmentGrid& q, bool take_shared, double tol) {
    double sum = 0;
    std::vector<double> ts;
    for (const auto& ring : p) {
        const std::size_t n = ring.size();
        for (std::size_t i = 0; i < n; ++i) {
            const Vec2 a = ring[i], b = ring[(i + 1) % n];
            const double dx = b.x - a.x, dy = b.y - a.y;
            const double len2 = dx * dx + dy * dy;
            if (len2 == 0) continue;
            ts.assign({0.0, 1.0});
            q.query(std::min(a.x, b.x) - tol, std::min(a.y, b.y) - tol, std::max(a.x, b.x) + tol,
                    std::max(a.y, b.y) + tol, [&](EdgeRef e) {
                        const auto& r = q.rings()[e.ring];
                        const Vec2 c = r[e.index], d = r[(e.index + 1) % r.size()];
                        const double ex = d.x - c.x, ey = d.y - c.y;
                        const double den = dx * ey - dy * ex;
                        const double len = std::sqrt(len2);
                        if (std::abs(den) > 1e-12 * len * std::hypot(ex, ey)) {
                            const double t = ((c.x - a.x) * ey - (c.y - a.y) * ex) / den;
                            const double s = ((c.x - a.x) * dy - (c.y - a.y) * dx) / den;
                            if (t > 0 && t < 1 && s >= -1e-12 && s <= 1 + 1e-12) ts.push_back(t);
                        } else {
                            // Parallel: the other segment's ends split this one where they lie on it.
                            for (const Vec2& w : {c, d}) {
                                const double t = ((w.x - a.x) * dx + (w.y - a.y) * dy) / len2;
                                if (t > 0 && t < 1 && segment_distance(w, a, b) <= tol) ts.push_back(t);
                            }
                        }
                    });
            std::sort(ts.begin(), ts.end());
            for (std::size_t k = 0; k + 1 < ts.size(); ++k) {
                const double t0 = ts[k], t1 = ts[k + 1];
                if (t1 - t0 <= 1e-15) continue;
                const Vec2 u{a.x + t0 * dx, a.y + t0 * dy}, v{a.x + t1 * dx, a.y + t1 * dy};
                const Vec2 m{(u.x + v.x) / 2, (u.y + v.y) / 2};
                // On ∂Q?
                int shared = 0;  // +1 same direction, −1 opposite
                q.query(m.x - tol, m.y - tol, m.x + tol, m.y + tol, [&](EdgeRef e) {
                    if (shared != 0) return;
                    const auto& r = q.rings()[e.ring];
                    const Vec2 c = r[e.index], d = r[(e.index + 1) % r.size()];
                    if (segment_distance(m, c, d) <= tol) shared = (dx * (d.x - c.x) + dy * (d.y - c.y)) > 0 ? 1 : -1;
                });
                bool in;
                if (shared != 0) in = take_shared && shared > 0;
                else in = inside_rings(q.rings(), m);
                if (in) sum += 0.5 * (u.x + v.x) * (v.y - u.y);
            }
        }
    }
    return sum;
}

std::size_t edge_count(const Rings& r) {
    std::size_t n = 0;
    for (const auto& x : r) n += x.size();
    return n;
}

double rings_tolerance(const Rings& a, const Rings& b) {
    Box bx;
    for (const auto& r : a)
        for (const auto& p : r) bx.add(p);
    for (const auto& r : b)
        for (const auto& p : r) bx.add(p);
    return 1e-9 * std::max(bx.diag(), std::max(std::abs(bx.x1), std::abs(bx.y1)));
}

}  // namespace

double region_area(const Rings& a) {
    double s = 0;
    for (const auto& r : a) s += signed_area(r);
    return s;
}

double region_intersection_area(const Rings& a, const Rings& b) {
    if (a.empty() || b.empty()) return 0;
    const double tol = rings_tolerance(a, b);
    SegmentGrid ga(a, edge_count(a)), gb(b, edge_count(b));
    return boundary_inside(a, gb, true, tol) + boundary_inside(b, ga, false, tol);
}

// =============================================================================================================
// Mapping groups

namespace {

struct UnionFind {
    std::vector<int> p;
    explicit UnionFind(std::size_t n) : p(n) { std::iota(p.begin(), p.end(), 0); }
    int find(int x) { return p[x] == x ? x : p[x] = find(p[x]); }
    void unite(int a, int b) { p[find(a)] = find(b); }
};

/// The solid region of a solid contour (itself minus its children), or the void region of a hole, region-left.
Rings own_region(const Slice& s, const SliceForest& f, int c) {
    Rings r;
    r.push_back(s.contours[c].points);
    for (int ch : f.nodes[c].children) r.push_back(s.contours[ch].points);
    if (!f.nodes[c].solid)
        for (auto& ring : r) std::reverse(ring.begin(), ring.end());
    return r;
}

Rings slice_region(const Slice& s) {
    Rings r;
    for (const auto& c : s.contours) r.push_back(c.points);
    return r;
}

/// Groups = connected components of the pair relation; contours without pairs become one-sided groups.
std::vector<MappingGroup> components(std::size_t nl, std::size_t nu, const std::vector<std::pair<int, int>>& pairs,
                                     const SliceForest& lf, const SliceForest& uf) {
    UnionFind u(nl + nu);
    for (const auto& [a, b] : pairs) u.unite(a, static_cast<int>(nl) + b);
    std::map<int, MappingGroup> by_root;
    std::vector<int> order;
    for (std::size_t i = 0; i < nl + nu; ++i) {
        const int r = u.find(static_cast<int>(i));
        if (!by_root.count(r)) order.push_back(r);
        auto& g = by_root[r];
        if (i < nl) g.lower.push_back(static_cast<int>(i));
        else g.upper.push_back(static_cast<int>(i - nl));
    }
    std::vector<MappingGroup> out;
    for (int r : order) {
        auto g = by_root[r];
        const bool solid = !g.lower.empty() ? lf.nodes[g.lower[0]].solid : uf.nodes[g.upper[0]].solid;
        if (!g.lower.empty() && !g.upper.empty()) g.kind = solid ? GroupKind::solids : GroupKind::holes;
        else g.kind = solid ? GroupKind::solid_cap : GroupKind::hole_cap;
        out.push_back(std::move(g));
    }
    return out;
}

}  // namespace

SlabMapping map_slices(const Slice& lower, const SliceForest& lf, const Slice& upper, const SliceForest& uf,
                       double threshold) {
    const std::size_t nl = lower.contours.size(), nu = upper.contours.size();
    std::vector<Rings> lr(nl), ur(nu);
    std::vector<double> la(nl), ua(nu);
    std::vector<Box> lb(nl), ub(nu);
    for (std::size_t i = 0; i < nl; ++i) {
        lr[i] = own_region(lower, lf, static_cast<int>(i));
        la[i] = region_area(lr[i]);
        lb[i] = box_of(lower.contours[i].points);
    }
    for (std::size_t i = 0; i < nu; ++i) {
        ur[i] = own_region(upper, uf, static_cast<int>(i));
        ua[i] = region_area(ur[i]);
        ub[i] = box_of(upper.contours[i].points);
    }
    // Overlap of solid regions (solids with solids) and of void regions (holes with holes).
    std::vector<std::pair<int, int>> pairs;
    for (std::size_t a = 0; a < nl; ++a)
        for (std::size_t b = 0; b < nu; ++b) {
            if (lf.nodes[a].solid != uf.nodes[b].solid || !lb[a].overlaps(ub[b])) continue;
            const double area = region_intersection_area(lr[a], ur[b]);
            if (area > 1e-9 * std::min(la[a], ua[b])) pairs.emplace_back(static_cast<int>(a), static_cast<int>(b));
        }
    SlabMapping m;
    m.candidates = components(nl, nu, pairs, lf, uf);

    // Algorithm 1 (depuration): contours by depth, deepest first; each keeps only its deepest partners, so that a
    // nested contour claims its nested counterpart and the pair relation no longer chains unrelated levels.
    std::vector<int> order(nl + nu);
    std::iota(order.begin(), order.end(), 0);
    auto depth = [&](int i) { return i < static_cast<int>(nl) ? lf.nodes[i].depth : uf.nodes[i - nl].depth; };
    std::stable_sort(order.begin(), order.end(), [&](int x, int y) { return depth(x) > depth(y); });
    std::vector<char> alive(pairs.size(), 1);
    for (int c : order) {
        int deepest = -1;
        for (std::size_t k = 0; k < pairs.size(); ++k) {
            if (!alive[k]) continue;
            const int a = pairs[k].first, b = static_cast<int>(nl) + pairs[k].second;
            if (a == c) deepest = std::max(deepest, depth(b));
            if (b == c) deepest = std::max(deepest, depth(a));
        }
        for (std::size_t k = 0; k < pairs.size(); ++k) {
            if (!alive[k]) continue;
            const int a = pairs[k].first, b = static_cast<int>(nl) + pairs[k].second;
            if ((a == c && depth(b) < deepest) || (b == c && depth(a) < deepest)) alive[k] = 0;
        }
    }
    std::vector<std::pair<int, int>> kept;
    for (std::size_t k = 0; k < pairs.size(); ++k)
        if (alive[k]) kept.push_back(pairs[k]);
    m.depurated = components(nl, nu, kept, lf, uf);

    // Algorithm 2 (hole mapping validity).
    std::vector<int> lgroup(nl, -1), ugroup(nu, -1);
    auto index_groups = [&](const std::vector<MappingGroup>& gs) {
        for (std::size_t g = 0; g < gs.size(); ++g) {
            for (int c : gs[g].lower) lgroup[c] = static_cast<int>(g);
            for (int c : gs[g].upper) ugroup[c] = static_cast<int>(g);
        }
    };
    index_groups(m.depurated);
    std::vector<MappingGroup> groups;
    std::vector<std::pair<int, bool>> lone_holes;  // (contour, on the lower slice)
    for (const auto& g : m.depurated) {
        if (g.kind == GroupKind::holes) {
            // Eq. 5: the parents of the holes on both sides must lie in one solids group.
            int pg = -2;
            bool ok = true;
            for (int c : g.lower) {
                const int q = lgroup[lf.nodes[c].parent];
                if (pg == -2) pg = q;
                ok = ok && q == pg;
            }
            for (int c : g.upper) ok = ok && ugroup[uf.nodes[c].parent] == pg;
            ok = ok && pg >= 0 && m.depurated[pg].kind == GroupKind::solids;
            if (ok) {
                groups.push_back(g);
            } else {
                ++m.discarded_hole_groups;
                for (int c : g.lower) lone_holes.emplace_back(c, true);
                for (int c : g.upper) lone_holes.emplace_back(c, false);
            }
        } else if (g.kind == GroupKind::hole_cap) {
            for (int c : g.lower) lone_holes.emplace_back(c, true);
            for (int c : g.upper) lone_holes.emplace_back(c, false);
        } else {
            groups.push_back(g);
        }
    }
    // Eq. 6: a hole with nothing to map to is capped when the other slice is solid over it, else it joins its
    // parent's tiling (a 1-handle when it lies over the outside, a direct tiling when partly covered).
    std::fill(lgroup.begin(), lgroup.end(), -1);
    std::fill(ugroup.begin(), ugroup.end(), -1);
    index_groups(groups);
    const Rings lower_all = slice_region(lower), upper_all = slice_region(upper);
    std::vector<MappingGroup> caps;
    for (const auto& [c, on_lower] : lone_holes) {
        const Slice& s = on_lower ? lower : upper;
        Rings x{s.contours[c].points};
        std::reverse(x[0].begin(), x[0].end());  // the hole's interior, CCW
        const double ax = region_area(x);
        const double ratio = region_intersection_area(x, on_lower ? upper_all : lower_all) / ax;
        if (ratio >= 1 - threshold) {
            MappingGroup g;
            g.kind = GroupKind::hole_cap;
            (on_lower ? g.lower : g.upper).push_back(c);
            caps.push_back(std::move(g));
            continue;
        }
        if (ratio <= threshold) ++m.one_handles;
        else ++m.direct_holes;
        const int parent = on_lower ? lf.nodes[c].parent : uf.nodes[c].parent;
        const int g = on_lower ? lgroup[parent] : ugroup[parent];
        UMBRA_CHECK(g >= 0, "the parent solid of a hole belongs to a group");
        (on_lower ? groups[g].lower : groups[g].upper).push_back(c);
    }
    for (auto& g : caps) groups.push_back(std::move(g));
    m.groups = std::move(groups);
    return m;
}

// =============================================================================================================
// Re-slicing and files

Rings slice_mesh(const TriangleMesh& mesh, double z) {
    // A vertex exactly on the plane counts as above (a symbolic perturbation of the plane downwards).
    auto above = [&](std::uint32_t v) { return mesh.vertices[v].z >= z; };
    auto key = [](std::uint32_t a, std::uint32_t b) {
        return (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
    };
    std::unordered_map<std::uint64_t, std::uint64_t> next;  // segment start edge -> end edge
    std::unordered_map<std::uint64_t, Vec2> point;
    auto cut = [&](std::uint32_t a, std::uint32_t b) {
        const auto k = key(a, b);
        if (!point.count(k)) {
            const Vec3& p = mesh.vertices[a];
            const Vec3& q = mesh.vertices[b];
            const double t = (z - p.z) / (q.z - p.z);
            point[k] = {p.x + t * (q.x - p.x), p.y + t * (q.y - p.y)};
        }
        return k;
    };
    for (const auto& t : mesh.triangles) {
        for (int i = 0; i < 3; ++i) {
            const std::uint32_t a = t[i], b = t[(i + 1) % 3], c = t[(i + 2) % 3];
            // The edge a->b goes above->below and b->c goes below->above (or c->a ...): find the pattern once.
            if (above(a) && !above(b)) {
                // the next crossing along the triangle after a->b
                const std::uint64_t start = cut(a, b);
                const std::uint64_t end = above(c) ? cut(b, c) : cut(c, a);
                next[start] = end;
            }
        }
    }
    Rings rings;
    std::unordered_map<std::uint64_t, char> used;
    for (const auto& [s, e] : next) {
        if (used.count(s)) continue;
        std::vector<Vec2> ring;
        std::uint64_t k = s;
        while (!used.count(k)) {
            used[k] = 1;
            ring.push_back(point[k]);
            const auto it = next.find(k);
            if (it == next.end()) break;
            k = it->second;
        }
        if (ring.size() >= 3) rings.push_back(std::move(ring));
    }
    return rings;
}

void write_mesh_file(const std::string& path, const TriangleMesh& mesh) {
    const std::string ext = std::filesystem::path(path).extension().string();
    std::string data;
    if (ext == ".ply") {
        std::ostringstream h;
        h << "ply\nformat binary_little_endian 1.0\ncomment umbra reconstruct\nelement vertex " << mesh.vertices.size()
          << "\nproperty double x\nproperty double y\nproperty double z\nelement face " << mesh.triangles.size()
          << "\nproperty list uchar int vertex_indices\nend_header\n";
        data = h.str();
        auto put = [&](const void* p, std::size_t n) { data.append(static_cast<const char*>(p), n); };
        for (const auto& v : mesh.vertices) {
            const double xyz[3] = {v.x + mesh.origin.x, v.y + mesh.origin.y, v.z + mesh.origin.z};
            put(xyz, sizeof xyz);
        }
        for (const auto& t : mesh.triangles) {
            const unsigned char n = 3;
            const std::int32_t idx[3] = {static_cast<std::int32_t>(t[0]), static_cast<std::int32_t>(t[1]),
                                         static_cast<std::int32_t>(t[2])};
            put(&n, 1);
            put(idx, sizeof idx);
        }
    } else if (ext == ".obj") {
        std::ostringstream o;
        o.precision(12);
        o << "# umbra reconstruct: " << mesh.vertices.size() << " vertices, " << mesh.triangles.size()
          << " triangles\n";
        for (const auto& v : mesh.vertices)
            o << "v " << v.x + mesh.origin.x << " " << v.y + mesh.origin.y << " " << v.z + mesh.origin.z << "\n";
        for (const auto& t : mesh.triangles) o << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
        data = o.str();
    } else {
        throw InputError(path, "mesh file extension '" + ext + "' is not supported; expected .ply or .obj");
    }
    const std::filesystem::path target(path);
    const std::filesystem::path tmp = target.string() + ".tmp";
    {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        if (!out) throw InputError(path, "cannot write (temporary file " + tmp.string() + ")");
        out.write(data.data(), static_cast<std::streamsize>(data.size()));
        if (!out) throw InputError(path, "write failed");
    }
    std::error_code ec;
    std::filesystem::rename(tmp, target, ec);
    if (ec) {
        std::filesystem::remove(tmp);
        throw InputError(path, "cannot rename the temporary file into place: " + ec.message());
    }
}

}  // namespace umbra::modeling
