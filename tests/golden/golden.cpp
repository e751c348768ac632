// umbra_golden — runs a fixed set of umbra commands and compares every file they write with a manifest of hashes, so
// that a refactoring can show its outputs are byte-identical to those before it.
//
//   umbra_golden --tool UMBRA --src SOURCE_ROOT --cases CASES --manifest MANIFEST --work DIR [--update] [--only NAME]
//
// CASES: one case a line, "NAME: ARGS", where ARGS are umbra's arguments with {src} (the source root) and {out} (the
// case's output folder) substituted; "> FILE" at the end captures stdout into {out}/FILE. '#' starts a comment.
// Before hashing, text outputs have the source root and the output folder replaced by "{src}" and "{out}", and JSON
// outputs (and the summary.json embedded in report.html) are compared by value (parsed and dumped again, so layout
// and number spelling do not count) without the fields that legitimately change from run to run (timings,
// throughput, the umbra version, the thread count).
// Exit status: 0 when every file matches (or --update wrote the manifest), 1 on any difference, 2 on usage errors.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

struct Case {
    std::string name, args, stdout_file;
};

std::string read_file(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream os;
    os << in.rdbuf();
    return os.str();
}

void replace_all(std::string& s, const std::string& from, const std::string& to) {
    if (from.empty()) return;
    for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
        s.replace(at, from.size(), to);
}

std::uint64_t fnv1a64(const std::string& s) {
    std::uint64_t h = 1469598103934665603ull;
    for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
    return h;
}

// Fields that differ between two runs of the same build: wall-clock figures, the program version, the machine.
bool volatile_key(const std::string& k) {
    static const std::set<std::string> exact{"version_umbra", "umbra_version", "timings", "timings_s", "threads",
                                             "hardware_threads", "seconds", "elapsed_s", "wall_s", "generator"};
    if (exact.count(k)) return true;
    const auto ends = [&](const std::string& suf) {
        return k.size() >= suf.size() && k.compare(k.size() - suf.size(), suf.size(), suf) == 0;
    };
    return ends("_seconds") || ends("_time_s") || ends("_ms") || ends("_per_s") || ends("_per_trace_s");
}

// In the output folder's manifest.json the start and end times change every run, and so does the size it records of
// summary.json (its timings); the files themselves are hashed one by one, so the manifest is compared by its names.
bool volatile_manifest_key(const std::string& k) { return k == "started_utc" || k == "finished_utc" || k == "size"; }

void strip(nlohmann::json& j, bool manifest) {
    if (j.is_object()) {
        for (auto it = j.begin(); it != j.end();) {
            if (volatile_key(it.key()) || (manifest && volatile_manifest_key(it.key()))) it = j.erase(it);
            else { strip(*it, manifest); ++it; }
        }
    } else if (j.is_array()) {
        for (auto& v : j) strip(v, manifest);
    } else if (j.is_number_float()) {
        // JSON numbers compare by value: 1 and 1.0 are the same number, however a writer spells it.
        const double v = j.get<double>();
        if (std::isfinite(v) && std::abs(v) < 9007199254740992.0 && v == double(static_cast<long long>(v)))
            j = static_cast<long long>(v);
    }
}

bool is_text(const fs::path& p) {
    static const std::set<std::string> ext{".json", ".csv", ".txt", ".obj", ".xml", ".mtl", ".toml", ".vrt", ".gltf",
                                           ".html"};
    return ext.count(p.extension().string()) > 0;
}

std::string normalized(const fs::path& file, const std::string& src, const std::string& out) {
    std::string data = read_file(file);
    if (!is_text(file)) return data;
    replace_all(data, out, "{out}");
    replace_all(data, src, "{src}");
    if (file.extension() == ".json") {
        try {
            auto j = nlohmann::json::parse(data);
            strip(j, file.filename() == "manifest.json");
            data = j.dump(1);
        } catch (const std::exception&) {
            // not JSON after all: hashed as text
        }
    }
    if (file.extension() == ".html") {
        // report.html embeds summary.json in one script element: compared by value without its volatile fields.
        const std::string open = "<script type=\"application/json\" id=\"umbra-summary\">";
        const auto a = data.find(open), b = a == std::string::npos ? a : data.find("</script>", a);
        if (b != std::string::npos) {
            try {
                auto j = nlohmann::json::parse(data.substr(a + open.size(), b - a - open.size()));
                strip(j, false);
                data.replace(a + open.size(), b - a - open.size(), j.dump(1));
            } catch (const std::exception&) {
                // not JSON: hashed as it is
            }
        }
    }
    return data;
}

std::vector<Case> read_cases(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error("cannot read " + path);
    std::vector<Case> cases;
    std::string line;
    while (std::getline(in, line)) {
        const auto hash = line.find('#');
        if (hash != std::string::npos) line.erase(hash);
        const auto colon = line.find(':');
        if (line.find_first_not_of(" \t") == std::string::npos) continue;
        if (colon == std::string::npos) throw std::runtime_error(path + ": a case needs 'NAME: ARGS': " + line);
        Case c;
        c.name = line.substr(0, colon);
        c.args = line.substr(colon + 1);
        const auto gt = c.args.find('>');
        if (gt != std::string::npos) {
            c.stdout_file = c.args.substr(gt + 1);
            c.args.erase(gt);
            c.stdout_file.erase(0, c.stdout_file.find_first_not_of(' '));
            c.stdout_file.erase(c.stdout_file.find_last_not_of(' ') + 1);
        }
        c.name.erase(c.name.find_last_not_of(' ') + 1);
        cases.push_back(c);
    }
    return cases;
}

}  // namespace

int main(int argc, char** argv) {
    std::string tool, src, cases_path, manifest_path, work, only;
    bool update = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto next = [&]() -> std::string {
            if (i + 1 >= argc) { std::cerr << "error: " << a << " needs a value\n"; std::exit(2); }
            return argv[++i];
        };
        if (a == "--tool") tool = next();
        else if (a == "--src") src = next();
        else if (a == "--cases") cases_path = next();
        else if (a == "--manifest") manifest_path = next();
        else if (a == "--work") work = next();
        else if (a == "--only") only = next();
        else if (a == "--update") update = true;
        else { std::cerr << "error: unknown argument " << a << "\n"; return 2; }
    }
    if (tool.empty() || src.empty() || cases_path.empty() || manifest_path.empty() || work.empty()) {
        std::cerr << "usage: umbra_golden --tool UMBRA --src ROOT --cases FILE --manifest FILE --work DIR [--update]"
                     " [--only NAME]\n";
        return 2;
    }
    try {
        src = fs::canonical(src).string();
        tool = fs::absolute(tool).string();
        const auto cases = read_cases(cases_path);
        std::map<std::string, std::string> actual;  // "case/file" -> "size hash"
        for (const auto& c : cases) {
            if (!only.empty() && c.name != only) continue;
            const fs::path out = fs::absolute(fs::path(work) / c.name);
            fs::remove_all(out);
            fs::create_directories(out);
            std::string args = c.args;
            replace_all(args, "{src}", src);
            replace_all(args, "{out}", out.string());
            std::string cmd = "cd '" + out.string() + "' && '" + tool + "' " + args;
            if (!c.stdout_file.empty()) cmd += " > '" + (out / c.stdout_file).string() + "'";
            cmd += " 2> '" + (out / "stderr.log").string() + "'";
            std::cerr << "[golden] " << c.name << "\n";
            const int rc = std::system(cmd.c_str());
            std::vector<fs::path> files;
            for (const auto& e : fs::recursive_directory_iterator(out))
                if (e.is_regular_file() && e.path().filename() != "stderr.log") files.push_back(e.path());
            std::sort(files.begin(), files.end());
            actual[c.name + "/(exit status)"] = std::to_string(rc);
            for (const auto& f : files) {
                const std::string data = normalized(f, src, out.string());
                char buf[64];
                std::snprintf(buf, sizeof buf, "%zu %016llx", data.size(), (unsigned long long)fnv1a64(data));
                actual[c.name + "/" + fs::relative(f, out).string()] = buf;
            }
        }
        if (update) {
            std::map<std::string, std::string> merged;
            if (!only.empty()) {
                std::ifstream in(manifest_path);
                std::string line;
                while (std::getline(in, line)) {
                    const auto tab = line.find('\t');
                    if (tab == std::string::npos || line.rfind(only + "/", 0) == 0) continue;
                    merged[line.substr(0, tab)] = line.substr(tab + 1);
                }
            }
            for (const auto& [k, v] : actual) merged[k] = v;
            std::ofstream o(manifest_path);
            for (const auto& [k, v] : merged) o << k << '\t' << v << '\n';
            std::cerr << "[golden] wrote " << merged.size() << " entries to " << manifest_path << "\n";
            return 0;
        }
        std::map<std::string, std::string> expected;
        {
            std::ifstream in(manifest_path);
            if (!in) throw std::runtime_error("cannot read " + manifest_path);
            std::string line;
            while (std::getline(in, line)) {
                const auto tab = line.find('\t');
                if (tab == std::string::npos) continue;
                const std::string key = line.substr(0, tab);
                if (!only.empty() && key.rfind(only + "/", 0) != 0) continue;
                expected[key] = line.substr(tab + 1);
            }
        }
        int differences = 0;
        for (const auto& [k, v] : expected) {
            const auto it = actual.find(k);
            if (it == actual.end()) { std::cout << "missing:   " << k << "\n"; ++differences; }
            else if (it->second != v) {
                std::cout << "different: " << k << " (expected " << v << ", got " << it->second << ")\n";
                ++differences;
            }
        }
        for (const auto& [k, v] : actual)
            if (!expected.count(k)) { std::cout << "new:       " << k << "\n"; ++differences; }
        std::cout << "[golden] " << expected.size() << " files expected, " << differences << " differences\n";
        return differences == 0 ? 0 : 1;
    } catch (const std::exception& e) {
        std::cerr << "error: " << e.what() << "\n";
        return 2;
    }
}
