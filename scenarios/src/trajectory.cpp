// Trajectories (CSV, GPX, polyline) and the channel figures of a time series: Doppler, Rice factor, fades
// (trajectory.hpp).
#include "umbra/scenarios/trajectory.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"

namespace umbra::scenarios {

namespace {

/// The shortest time between two samples [s] (check_increasing).
constexpr double k_min_trajectory_step_s = 1e-6;

/// A trajectory file is text of at most this many bytes (a million samples of ~60 characters).
constexpr std::uintmax_t k_max_trajectory_bytes = std::uintmax_t(256) << 20;

std::string read_trajectory_file(const std::string& path) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (!fs::exists(path, ec)) throw InputError(path, "cannot open the trajectory file: it does not exist");
    if (!fs::is_regular_file(path, ec)) throw InputError(path, "the trajectory file is not a regular file");
    const auto size = fs::file_size(path, ec);
    if (!ec && size > k_max_trajectory_bytes)
        throw InputError(path, "the trajectory file has " + std::to_string(size) + " bytes, more than the " +
                                   std::to_string(k_max_trajectory_bytes) + " a trajectory may have");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path, "cannot open the trajectory file");
    std::ostringstream os;
    os << in.rdbuf();
    return os.str();
}

std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t\r\n"), e = s.find_last_not_of(" \t\r\n");
    return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

/// A whole-text finite number, or nullopt.
std::optional<double> number_of(const std::string& text) {
    const std::string s = trim(text);
    if (s.empty()) return std::nullopt;
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) return std::nullopt;
    return v;
}

/// RFC 4180-ish split of one CSV line (double quotes around a field, "" inside).
std::vector<std::string> split_csv(const std::string& line) {
    std::vector<std::string> out(1);
    bool quoted = false;
    for (std::size_t i = 0; i < line.size(); ++i) {
        const char c = line[i];
        if (quoted) {
            if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') out.back() += '"', ++i;
            else if (c == '"') quoted = false;
            else out.back() += c;
        } else if (c == '"') {
            quoted = true;
        } else if (c == ',') {
            out.emplace_back();
        } else {
            out.back() += c;
        }
    }
    return out;
}

std::string shown(const std::string& s) { return s.size() > 40 ? s.substr(0, 40) + "…" : s; }

void check_sample_count(std::size_t n, const std::string& source) {
    if (n > k_max_trajectory_samples)
        throw InputError(source, "more than " + std::to_string(k_max_trajectory_samples) + " trajectory samples");
}

void check_increasing(const Trajectory& tr, const std::string& where_prefix) {
    if (tr.samples.size() < 2)
        throw InputError(tr.source, "a trajectory needs at least 2 samples, got " + std::to_string(tr.samples.size()));
    for (std::size_t k = 1; k < tr.samples.size(); ++k) {
        const auto& a = tr.samples[k - 1];
        const auto& b = tr.samples[k];
        // At least k_min_trajectory_step_s apart: the receiver's velocity (the Doppler of every path) is the
        // difference quotient of the positions, which a step of 1e-300 s would make infinite.
        if (!(b.t_s - a.t_s >= k_min_trajectory_step_s)) {
            std::ostringstream os;
            os.precision(12);
            os << "time " << b.t_s << " s is not after the previous sample's " << a.t_s << " s (line " << a.line
               << "): times must increase strictly, by at least 1 µs";
            throw InputError(where_prefix + ":" + std::to_string(b.line), os.str());
        }
    }
}

}  // namespace

// ---- CSV ----------------------------------------------------------------------------------------------------------

Trajectory read_trajectory_csv_text(const std::string& text, const std::string& source, const geo::UtcTime& start) {
    Trajectory tr;
    tr.start = start;
    tr.source = source;
    std::istringstream in(text);
    std::string line;
    int n = 0;
    int col_t = -1, col_x = -1, col_y = -1, col_z = -1;
    std::size_t needed = 0;
    bool header = false;
    auto where = [&](int l) { return source + ":" + std::to_string(l); };
    while (std::getline(in, line)) {
        ++n;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (trim(line).empty() || trim(line)[0] == '#') continue;
        const std::vector<std::string> f = split_csv(line);
        if (!header) {
            for (std::size_t i = 0; i < f.size(); ++i) {
                const std::string name = lower(trim(f[i]));
                int* slot = name == "time" || name == "t" || name == "time_s" || name == "time_utc" ? &col_t
                            : name == "x"                                                              ? &col_x
                            : name == "y"                                                              ? &col_y
                            : name == "z"                                                              ? &col_z
                                                                                                       : nullptr;
                if (!slot) continue;
                if (*slot >= 0)
                    throw InputError(where(n), "the header names column `" + name + "` twice (columns " +
                                                   std::to_string(*slot + 1) + " and " + std::to_string(i + 1) + ")");
                *slot = int(i);
            }
            const char* missing = col_t < 0 ? "time" : col_x < 0 ? "x" : col_y < 0 ? "y" : nullptr;
            if (missing)
                throw InputError(where(n), std::string("the header \"") + shown(line) + "\" has no column `" + missing +
                                               "` (expected a header naming time, x, y and optionally z)");
            needed = std::size_t(std::max({col_t, col_x, col_y, col_z})) + 1;
            header = true;
            continue;
        }
        if (f.size() < needed)
            throw InputError(where(n), "the row has " + std::to_string(f.size()) + " field(s), the header's columns need " +
                                           std::to_string(needed));
        TrajectorySample s;
        s.line = n;
        auto value = [&](int col, const char* name) {
            const auto v = number_of(f[std::size_t(col)]);
            if (!v)
                throw InputError(where(n), std::string("column `") + name + "` = \"" + shown(trim(f[std::size_t(col)])) +
                                               "\" is not a number");
            if (!(std::fabs(*v) <= 1e8))
                throw InputError(where(n), std::string("column `") + name + "` = " + trim(f[std::size_t(col)]) +
                                               " is not in [-1e8, 1e8]");
            return *v;
        };
        const std::string t_text = trim(f[std::size_t(col_t)]);
        if (const auto t = number_of(t_text)) {
            s.t_s = *t;
        } else {
            try {
                s.t_s = geo::parse_iso8601(t_text).seconds_since(start);
            } catch (const InputError& e) {
                throw InputError(where(n), "column `time` = \"" + shown(t_text) +
                                               "\" is neither seconds nor an ISO 8601 UTC time (" + e.message() + ")");
            }
        }
        s.xy = {value(col_x, "x"), value(col_y, "y")};
        if (col_z >= 0) s.z_m = value(col_z, "z");
        tr.samples.push_back(s);
        check_sample_count(tr.samples.size(), source);
    }
    if (!header) throw InputError(source, "no header line (expected columns time, x, y and optionally z)");
    check_increasing(tr, source);
    return tr;
}

// ---- GPX ----------------------------------------------------------------------------------------------------------

namespace {

/// A minimal reader of GPX's flat structure: elements found by name in document order, with their attributes and
/// text, and the line each starts on. Comments, CDATA and processing instructions are skipped; entities in text
/// are not needed for numbers and times.
struct GpxPoint {
    int line = 0;
    std::optional<std::string> lat, lon, time;
};

int line_at(const std::string& text, std::size_t pos, std::size_t& scanned, int& line) {
    for (; scanned < pos && scanned < text.size(); ++scanned)
        if (text[scanned] == '\n') ++line;
    return line;
}

/// The value of attribute `name` in a start tag's text, or nullopt.
std::optional<std::string> attribute(const std::string& tag, const std::string& name) {
    std::size_t p = 0;
    while ((p = tag.find(name, p)) != std::string::npos) {
        const bool boundary = p > 0 && std::isspace(static_cast<unsigned char>(tag[p - 1]));
        std::size_t q = p + name.size();
        while (q < tag.size() && std::isspace(static_cast<unsigned char>(tag[q]))) ++q;
        if (boundary && q < tag.size() && tag[q] == '=') {
            ++q;
            while (q < tag.size() && std::isspace(static_cast<unsigned char>(tag[q]))) ++q;
            if (q < tag.size() && (tag[q] == '"' || tag[q] == '\'')) {
                const char quote = tag[q];
                const std::size_t e = tag.find(quote, q + 1);
                if (e != std::string::npos) return tag.substr(q + 1, e - q - 1);
            }
            return std::string();
        }
        p += name.size();
    }
    return std::nullopt;
}

/// Element name of a tag's text without a namespace prefix ("gpx:trkpt" → "trkpt").
std::string local_name(const std::string& tag) {
    std::size_t e = 0;
    while (e < tag.size() && !std::isspace(static_cast<unsigned char>(tag[e])) && tag[e] != '/' && tag[e] != '>') ++e;
    std::string name = tag.substr(0, e);
    const auto colon = name.find(':');
    return colon == std::string::npos ? name : name.substr(colon + 1);
}

std::vector<GpxPoint> gpx_points(const std::string& text, const std::string& source, const char* point_name,
                                 bool& is_gpx) {
    std::vector<GpxPoint> out;
    std::size_t pos = 0, scanned = 0;
    int line = 1;
    GpxPoint* open_point = nullptr;
    bool in_time = false;
    std::string time_text;
    while ((pos = text.find('<', pos)) != std::string::npos) {
        if (text.compare(pos, 4, "<!--") == 0) {
            const auto e = text.find("-->", pos);
            if (e == std::string::npos) break;
            pos = e + 3;
            continue;
        }
        if (text.compare(pos, 9, "<![CDATA[") == 0) {
            const auto e = text.find("]]>", pos);
            if (e == std::string::npos) break;
            if (in_time) time_text += text.substr(pos + 9, e - pos - 9);
            pos = e + 3;
            continue;
        }
        const auto close = text.find('>', pos);
        if (close == std::string::npos) {
            throw InputError(source + ":" + std::to_string(line_at(text, pos, scanned, line)),
                             "a tag is not closed by '>' before the end of the file");
        }
        const std::string tag = text.substr(pos + 1, close - pos - 1);
        const int tag_line = line_at(text, pos, scanned, line);
        if (!tag.empty() && (tag[0] == '?' || tag[0] == '!')) {
            pos = close + 1;
            continue;
        }
        const bool end_tag = !tag.empty() && tag[0] == '/';
        const bool empty_element = !tag.empty() && tag.back() == '/';
        const std::string name = local_name(end_tag ? tag.substr(1) : tag);
        if (name == "gpx" && !end_tag) is_gpx = true;
        if (!end_tag && name == point_name) {
            out.push_back({tag_line, attribute(tag, "lat"), attribute(tag, "lon"), std::nullopt});
            open_point = empty_element ? nullptr : &out.back();
        } else if (end_tag && name == point_name) {
            open_point = nullptr;
        } else if (open_point && name == "time") {
            if (!end_tag && !empty_element) {
                in_time = true;
                time_text.clear();
                // Text up to the next tag.
                const auto next = text.find('<', close + 1);
                time_text = text.substr(close + 1, (next == std::string::npos ? text.size() : next) - close - 1);
            } else if (end_tag && in_time) {
                open_point->time = trim(time_text);
                in_time = false;
            }
        }
        pos = close + 1;
    }
    return out;
}

}  // namespace

Trajectory read_trajectory_gpx_text(const std::string& text, const std::string& source,
                                    const std::function<Vec2(const geo::GeodeticPoint&)>& to_scene,
                                    const std::optional<geo::UtcTime>& start) {
    bool is_gpx = false;
    std::vector<GpxPoint> points = gpx_points(text, source, "trkpt", is_gpx);
    if (!is_gpx) throw InputError(source, "not a GPX file: no <gpx> element");
    if (points.empty()) points = gpx_points(text, source, "rtept", is_gpx);
    if (points.empty()) throw InputError(source, "the GPX file has no track point (<trkpt>) or route point (<rtept>)");
    if (!to_scene)
        throw InputError(source, "a GPX trajectory needs a scene with a CRS (its points are WGS84 longitudes and "
                                 "latitudes)");
    check_sample_count(points.size(), source);
    Trajectory tr;
    tr.source = source;
    std::vector<geo::UtcTime> times;
    for (const GpxPoint& p : points) {
        const std::string where = source + ":" + std::to_string(p.line);
        auto coordinate = [&](const std::optional<std::string>& v, const char* name, double limit) {
            if (!v) throw InputError(where, std::string("point has no `") + name + "` attribute");
            const auto x = number_of(*v);
            if (!x) throw InputError(where, std::string("`") + name + "` = \"" + shown(*v) + "\" is not a number");
            if (!(std::fabs(*x) <= limit))
                throw InputError(where, std::string("`") + name + "` = " + *v + " is not in [" +
                                            std::to_string(int(-limit)) + ", " + std::to_string(int(limit)) + "]");
            return *x;
        };
        const double lat = coordinate(p.lat, "lat", 90), lon = coordinate(p.lon, "lon", 180);
        if (!p.time) throw InputError(where, "point has no <time> (a trajectory needs the time of every point)");
        geo::UtcTime t;
        try {
            t = geo::parse_iso8601(*p.time);
        } catch (const InputError& e) {
            throw InputError(where, "<time> = \"" + shown(*p.time) + "\" is not an ISO 8601 UTC time (" + e.message() +
                                        ")");
        }
        times.push_back(t);
        TrajectorySample s;
        s.line = p.line;
        s.xy = to_scene({lat, lon, 0.0});
        tr.samples.push_back(s);
    }
    tr.start = start ? *start : times.front();
    for (std::size_t k = 0; k < times.size(); ++k) tr.samples[k].t_s = times[k].seconds_since(tr.start);
    check_increasing(tr, source);
    return tr;
}

// ---- polyline -----------------------------------------------------------------------------------------------------

Trajectory polyline_trajectory(const std::vector<Vec2>& vertices, double speed_m_s, double step_s,
                               const geo::UtcTime& start, const std::string& where) {
    UMBRA_CHECK(vertices.size() >= 2 && speed_m_s > 0 && step_s > 0, "polyline_trajectory preconditions");
    std::vector<double> at(vertices.size(), 0.0);  // distance along the line at each vertex [m]
    for (std::size_t k = 1; k < vertices.size(); ++k)
        at[k] = at[k - 1] + std::hypot(vertices[k].x - vertices[k - 1].x, vertices[k].y - vertices[k - 1].y);
    const double length = at.back();
    const double duration = length / speed_m_s;
    // Two samples at least, 1 µs apart (check_increasing): the start and the end of the line.
    if (!(duration >= k_min_trajectory_step_s) || !(step_s >= k_min_trajectory_step_s)) {
        std::ostringstream os;
        os.precision(6);
        os << "the polyline (" << length << " m at " << speed_m_s << " m/s, a sample every " << step_s
           << " s) gives samples less than 1 µs apart; a trajectory needs at least 2 samples 1 µs apart";
        throw InputError(where, os.str());
    }
    if (duration / step_s > double(k_max_trajectory_samples))
        throw InputError(where, "the polyline (" + std::to_string(length) + " m at " + std::to_string(speed_m_s) +
                                    " m/s, a sample every " + std::to_string(step_s) + " s) gives more than " +
                                    std::to_string(k_max_trajectory_samples) + " samples");
    Trajectory tr;
    tr.start = start;
    tr.source = where;
    std::size_t seg = 0;
    auto point_at = [&](double d) {
        while (seg + 2 < vertices.size() && d > at[seg + 1]) ++seg;
        const double len = at[seg + 1] - at[seg];
        const double f = len > 0 ? std::clamp((d - at[seg]) / len, 0.0, 1.0) : 0.0;
        return Vec2{vertices[seg].x + f * (vertices[seg + 1].x - vertices[seg].x),
                    vertices[seg].y + f * (vertices[seg + 1].y - vertices[seg].y)};
    };
    // Samples at k·step; the end of the line closes the series unless a sample already lies (within 1 µs) on it.
    for (std::size_t k = 0;; ++k) {
        const double t = double(k) * step_s;
        if (t > duration - 1e-6) break;
        tr.samples.push_back({t, point_at(t * speed_m_s), std::nullopt, 0});
    }
    tr.samples.push_back({duration, vertices.back(), std::nullopt, 0});
    return tr;
}

Trajectory read_trajectory(const Scenario& sc, const std::function<Vec2(const geo::GeodeticPoint&)>& to_scene) {
    UMBRA_CHECK(sc.trajectory.has_value(), "read_trajectory needs [trajectory]");
    const TrajectoryConfig& c = *sc.trajectory;
    if (!c.polyline.empty())
        return polyline_trajectory(c.polyline, c.speed_m_s, c.step_s, c.start, sc.location_of("trajectory.polyline"));
    bool gpx = c.format == TrajectoryConfig::Format::gpx;
    if (c.format == TrajectoryConfig::Format::auto_detect) gpx = lower(std::filesystem::path(c.file).extension().string()) == ".gpx";
    const std::string text = read_trajectory_file(c.file);
    if (gpx)
        return read_trajectory_gpx_text(text, c.file, to_scene,
                                        c.start_given || sc.source.kind == SourceConfig::Kind::constellation
                                            ? std::optional<geo::UtcTime>(c.start)
                                            : std::nullopt);
    return read_trajectory_csv_text(text, c.file, c.start);
}

// ---- channel figures ----------------------------------------------------------------------------------------------

std::vector<Vec3> sample_velocities(const std::vector<Vec3>& p, const std::vector<double>& t) {
    UMBRA_CHECK(p.size() == t.size(), "one time per position");
    std::vector<Vec3> v(p.size());
    if (p.size() < 2) return v;
    for (std::size_t k = 0; k < p.size(); ++k) {
        const std::size_t a = k == 0 ? 0 : k - 1, b = k + 1 == p.size() ? k : k + 1;
        v[k] = (p[b] - p[a]) / (t[b] - t[a]);
    }
    return v;
}

double path_doppler_hz(const Vec3& v_rx_m_s, const Vec3& arrival, const Vec3& v_tx_m_s, const Vec3& departure,
                       double frequency_hz) {
    // f_D = −(1/λ)·dL/dt with dL/dt = v_rx·k̂_arr − v_tx·k̂_dep (trajectory.hpp).
    return -(dot(v_rx_m_s, arrival) - dot(v_tx_m_s, departure)) * frequency_hz / speed_of_light_m_s;
}

std::optional<double> rice_factor_db(const std::vector<double>& power, std::size_t dominant) {
    if (dominant >= power.size() || !(power[dominant] > 0)) return std::nullopt;
    double rest = 0;
    for (std::size_t k = 0; k < power.size(); ++k)
        if (k != dominant) rest += power[k];
    if (!(rest > 0)) return std::nullopt;
    return 10.0 * std::log10(power[dominant] / rest);
}

std::vector<FadeEvent> fade_events(const std::vector<double>& t, const std::vector<double>& level,
                                   double threshold) {
    UMBRA_CHECK(t.size() == level.size(), "one level per time");
    std::vector<FadeEvent> out;
    const double inf = std::numeric_limits<double>::infinity();
    // The time at which the level crosses the threshold between samples a and b (one above, one below).
    auto crossing = [&](std::size_t a, std::size_t b) {
        const double la = level[a], lb = level[b];
        if (!std::isfinite(la) || !std::isfinite(lb)) return 0.5 * (t[a] + t[b]);  // a sample without path
        return t[a] + (threshold - la) / (lb - la) * (t[b] - t[a]);
    };
    bool in_fade = false;
    FadeEvent cur;
    std::size_t prev = 0;  // the previous observed sample of this run
    bool have_prev = false;
    auto close_run = [&](bool censored_end) {
        if (in_fade) {
            cur.end_s = t[prev];
            cur.censored = cur.censored || censored_end;
            out.push_back(cur);
        }
        in_fade = false;
        have_prev = false;
    };
    for (std::size_t k = 0; k < t.size(); ++k) {
        if (std::isnan(level[k])) {  // not observed: the run ends at the previous sample
            close_run(true);
            continue;
        }
        const bool below = level[k] < threshold;
        if (!have_prev) {
            if (below) in_fade = true, cur = FadeEvent{t[k], t[k], level[k], true};
        } else if (below && !in_fade) {
            in_fade = true;
            cur = FadeEvent{crossing(prev, k), 0, level[k], false};
        } else if (!below && in_fade) {
            cur.end_s = crossing(prev, k);
            out.push_back(cur);
            in_fade = false;
        }
        if (in_fade) cur.min_level_db = std::min(cur.min_level_db, level[k] == -inf ? -inf : level[k]);
        prev = k;
        have_prev = true;
    }
    close_run(true);
    return out;
}

}  // namespace umbra::scenarios
