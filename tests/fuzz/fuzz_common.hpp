// What a harness accepts as the answer to an input: success or umbra::InputError (bad input, reported clearly).
// Anything else — another exception type (std::bad_alloc, umbra::InternalError, std::out_of_range, ...), a crash, a
// sanitizer report, a hang or an allocation beyond -rss_limit_mb — is a finding: the harness aborts so that libFuzzer
// keeps the input as a reproducer.
#pragma once
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <string>
#include <typeinfo>

#include <unistd.h>

#include "umbra/base/error.hpp"
#include "umbra/geo/ephemeris.hpp"

namespace umbra::fuzz {

[[noreturn]] inline void finding(const std::string& what) {
    std::fprintf(stderr, "umbra fuzz finding: %s\n", what.c_str());
    std::fflush(stderr);
    std::abort();
}

/// Runs `body`, accepting InputError; every other exception is a finding.
template <class Body>
void input_errors_only(Body&& body) {
    try {
        body();
    }
    catch (const umbra::InputError&) {
    }
    catch (const std::exception& e) {
        finding(std::string("unexpected exception ") + typeid(e).name() + ": " + e.what());
    }
    catch (...) {
        finding("unexpected exception of a non-std type");
    }
}

/// Asks a loaded ephemeris what a study asks of it: the span warnings over [t0, t1] and the positions of its first
/// satellites at both ends (a position may be absent, with its reason; it may not crash).
inline void exercise_ephemeris(const umbra::geo::Ephemeris& eph, const umbra::geo::UtcTime& t0,
                               const umbra::geo::UtcTime& t1) {
    eph.span_warnings(t0, t1);
    for (std::size_t i = 0; i < eph.size() && i < 8; ++i) {
        std::string why;
        eph.position_ecef(i, t0, &why);
        eph.position_ecef(i, t1, &why);
    }
}

/// A scratch file of this process for readers that take a path and check that it is a regular file (std::filesystem,
/// not GDAL's /vsimem/): $TMPDIR (or /tmp)/umbra-fuzz-<pid>-<name><ext>, rewritten with each input, removed at exit.
class ScratchFile {
public:
    explicit ScratchFile(const std::string& name, const std::string& ext = "") {
        const char* tmp = std::getenv("TMPDIR");
        m_path = std::string(tmp && *tmp ? tmp : "/tmp") + "/umbra-fuzz-" + std::to_string(::getpid()) + "-" + name + ext;
    }
    ScratchFile(const ScratchFile&) = delete;
    ScratchFile& operator=(const ScratchFile&) = delete;
    ~ScratchFile() { std::remove(m_path.c_str()); }
    /// Writes `bytes` as the whole file; returns its path.
    const std::string& write(const std::string& bytes) const {
        std::ofstream out(m_path, std::ios::binary | std::ios::trunc);
        out.write(bytes.data(), std::streamsize(bytes.size()));
        if (!out) finding("cannot write the scratch file " + m_path);
        return m_path;
    }
    const std::string& path() const { return m_path; }

private:
    std::string m_path;
};

}  // namespace umbra::fuzz
