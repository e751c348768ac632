#include "umbra/base/output_dir.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"
#include "umbra/base/version.hpp"

namespace umbra {
namespace fs = std::filesystem;
namespace {

std::string utc_now() {
    const std::time_t t = std::time(nullptr);
    std::tm tm{};
    ::gmtime_r(&t, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return buf;
}

std::string read_all(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream os;
    os << in.rdbuf();
    return os.str();
}

/// A path a manifest may name: relative, inside the folder (no "..", not absolute).
bool safe_relative(const std::string& p) {
    if (p.empty()) return false;
    const fs::path path(p);
    if (path.is_absolute()) return false;
    for (const auto& part : path)
        if (part == "..") return false;
    return true;
}

/// Reads the file list of a manifest; a manifest that cannot be parsed names nothing (its files are left alone).
/// A manifest.json that is not umbra's (no "umbra_version") belongs to someone else: the folder is refused.
std::set<std::string> manifest_files(const fs::path& manifest, const OutputFolder::Note& note) {
    std::set<std::string> files;
    nlohmann::json parsed;
    try {
        parsed = nlohmann::json::parse(read_all(manifest));
    } catch (const std::exception&) {
        parsed = nullptr;
    }
    if (!parsed.is_object() || !parsed.contains("umbra_version"))
        throw InputError(manifest.string(), "this manifest was not written by umbra (no \"umbra_version\"); umbra "
                                            "would replace it: choose another output folder");
    try {
        const auto& j = parsed;
        for (const auto& f : j.at("files")) {
            const std::string p = f.at("path").get<std::string>();
            if (safe_relative(p)) files.insert(fs::path(p).lexically_normal().string());
        }
    } catch (const std::exception& e) {
        if (note)
            note("ignoring the unreadable manifest '" + manifest.string() + "' (" + e.what() +
                 "): no earlier output is removed");
        files.clear();
    }
    return files;
}

/// True when `rel` (relative to `dir`) resolves inside `dir`: no parent folder on the way is a link leading out.
bool inside_folder(const fs::path& dir, const std::string& rel) {
    std::error_code ec;
    const fs::path root = fs::canonical(dir, ec);
    if (ec) return false;
    const fs::path parent = fs::weakly_canonical(dir / fs::path(rel).parent_path(), ec);
    if (ec) return false;
    const auto r = parent.lexically_relative(root);
    return !r.empty() && *r.begin() != "..";
}

}  // namespace

bool is_umbra_temp_name(const std::string& name) {
    std::string n = name;
    const std::string aux = ".aux.xml";
    if (n.size() > aux.size() && n.compare(n.size() - aux.size(), aux.size(), aux) == 0) n.resize(n.size() - aux.size());
    const std::string tag = ".tmp-";
    if (n.size() < tag.size() + 6 + 1) return false;
    const std::size_t at = n.size() - 6 - tag.size();
    if (n.compare(at, tag.size(), tag) != 0) return false;
    for (std::size_t i = n.size() - 6; i < n.size(); ++i)
        if (!std::isalnum(static_cast<unsigned char>(n[i]))) return false;
    return true;
}

OutputFolder::OutputFolder(std::string dir, std::string scenario_path, Note note)
    : m_dir(std::move(dir)), m_scenario(std::move(scenario_path)), m_started(utc_now()), m_note(std::move(note)) {
    if (m_dir.empty()) throw InputError("", "the output folder has an empty name");
    const fs::path d(m_dir);
    std::error_code ec;
    fs::create_directories(d, ec);
    if (ec) throw InputError(m_dir, "cannot create the output folder: " + ec.message());
    if (!fs::is_directory(d, ec))
        throw InputError(m_dir, "the output folder is not a folder (a file of that name is in the way)");

    // Writable? A probe file, created and removed, before any work is done.
    {
        const std::string probe = (d / (".umbra-probe-" + std::to_string(::getpid()))).string();
        const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd < 0)
            throw InputError(m_dir, std::string("the output folder is not writable (cannot create a file there: ") +
                                        std::strerror(errno) + ")");
        ::close(fd);
        ::unlink(probe.c_str());
    }

    // The lock: one run per folder. An flock on the lock file, held while this object lives: the kernel releases it
    // when the process ends however it ends, so a killed run never leaves a stale lock (and no pid test, which pid
    // reuse in containers would fool, is needed). The file carries the holder's pid for the message.
    const std::string lock = (d / lock_name).string();
    for (int attempt = 0; attempt < 3 && !m_locked; ++attempt) {
        const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (fd < 0) throw InputError(lock, std::string("cannot create the lock file: ") + std::strerror(errno));
        if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
            const int e = errno;
            const std::string held = read_all(lock);
            ::close(fd);
            if (e != EWOULDBLOCK) throw InputError(lock, std::string("cannot lock the output folder: ") + std::strerror(e));
            const std::string pid = held.substr(0, held.find_first_of("\r\n"));
            throw InputError(m_dir, "another umbra run (pid " + (pid.empty() ? std::string("unknown") : pid) +
                                        ") is writing into this output folder (lock file '" + lock +
                                        "'); wait for it to finish or choose another --out");
        }
        // The file may have been removed by the previous holder between our open and our flock: lock the file that is
        // at the path now, or try again.
        struct stat at_fd {}, at_path {};
        if (::fstat(fd, &at_fd) != 0 || ::stat(lock.c_str(), &at_path) != 0 || at_fd.st_ino != at_path.st_ino ||
            at_fd.st_dev != at_path.st_dev) {
            ::close(fd);
            continue;
        }
        const std::string pid = std::to_string(::getpid()) + "\n";
        if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != ssize_t(pid.size())) {
            ::close(fd);
            throw InputError(lock, "cannot write the lock file of the output folder");
        }
        m_lock_fd = fd;
        m_locked = true;
    }
    if (!m_locked) throw InputError(lock, "cannot take the lock of the output folder (it keeps reappearing)");

    try {
        // The previous manifest is set aside before any output is replaced: the folder reads as incomplete now.
        const fs::path manifest = d / manifest_name, previous = d / previous_manifest_name;
        if (fs::exists(manifest, ec)) {
            m_previous = manifest_files(manifest, m_note);
            fs::rename(manifest, previous, ec);
            if (ec) throw InputError(manifest.string(), "cannot set the previous manifest aside: " + ec.message());
        } else if (fs::exists(previous, ec)) {
            m_previous = manifest_files(previous, m_note);  // the run before was killed: its predecessor's list
        }
        // Temporaries a killed run left beside the files umbra wrote here (the previous manifest's, and the manifest
        // itself): "NAME.tmp-XXXXXX" with NAME one of them. Other files are the user's and stay, whatever their name.
        std::set<std::string> owners = m_previous;
        owners.insert(manifest_name);
        std::size_t stale = 0;
        for (auto it = fs::recursive_directory_iterator(d, ec); !ec && it != fs::recursive_directory_iterator();
             it.increment(ec)) {
            if (it->is_directory(ec)) {
                if (fs::exists(it->path() / lock_name, ec)) it.disable_recursion_pending();
                continue;
            }
            const std::string name = it->path().filename().string();
            if (!it->is_regular_file(ec) || !is_umbra_temp_name(name)) continue;
            const std::string rel = it->path().lexically_relative(d).string();
            const std::string owner = rel.substr(0, rel.rfind(".tmp-"));
            if (!owners.count(owner)) continue;
            fs::remove(it->path(), ec);
            stale += !ec;
            ec.clear();
        }
        if (stale > 0 && m_note)
            m_note("removed " + std::to_string(stale) + " temporary file(s) a killed run left in '" + m_dir + "'");
    } catch (...) {
        ::unlink(lock.c_str());
        ::close(m_lock_fd);
        m_lock_fd = -1;
        m_locked = false;
        throw;
    }
}

OutputFolder::~OutputFolder() {
    if (!m_locked) return;
    ::unlink((fs::path(m_dir) / lock_name).c_str());  // before the unlock: a waiting run then re-checks the path
    ::close(m_lock_fd);
}

void OutputFolder::commit(const std::vector<std::string>& written) {
    const fs::path d(m_dir);
    std::set<std::string> now;
    nlohmann::ordered_json files = nlohmann::ordered_json::array();
    for (const auto& w : written) {
        const fs::path abs = fs::absolute(w).lexically_normal();
        fs::path rel = abs.lexically_relative(fs::absolute(d).lexically_normal());
        if (rel.empty() || *rel.begin() == "..") {
            if (fs::path(w).is_absolute() || !safe_relative(w))
                throw InputError(w, "an output of this run lies outside its output folder '" + m_dir + "'");
            rel = fs::path(w);  // given relative to the folder
        }
        const std::string name = rel.lexically_normal().string();
        if (!now.insert(name).second) continue;
        std::error_code ec;
        const auto size = fs::file_size(d / name, ec);
        if (ec) throw InputError((d / name).string(), "an output of this run is missing: " + ec.message());
        files.push_back({{"path", name}, {"size", size}});
    }
    for (const auto& old : m_previous) {
        if (now.count(old)) continue;
        std::error_code ec;
        if (inside_folder(d, old) && fs::is_regular_file(fs::symlink_status(d / old, ec))) fs::remove(d / old, ec);
    }
    nlohmann::ordered_json j;
    j["umbra_version"] = umbra::version_string;
    j["scenario"] = m_scenario;
    j["started_utc"] = m_started;
    j["finished_utc"] = utc_now();
    j["files"] = files;
    write_text_atomically((d / manifest_name).string(), j.dump(2) + "\n");
    std::error_code ec;
    fs::remove(d / previous_manifest_name, ec);
}

}  // namespace umbra
