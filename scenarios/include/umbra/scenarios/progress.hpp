// Progress of a command's stages on stderr ("[umbra] NAME ...", "[umbra] NAME done in S s"; nothing when quiet) and
// their timings for summary.json (summary.hpp, SummaryTimings). stdout stays for the data a command prints.
#pragma once
#include <chrono>
#include <functional>
#include <cmath>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

namespace umbra::scenarios {

/// Times named stages and prints "[umbra] NAME ..." / "[umbra] NAME done in S s" on stderr unless quiet.
class StageLog {
public:
    explicit StageLog(bool quiet) : m_quiet(quiet), m_created(Clock::now()) {}
    void begin(const std::string& name) {
        m_name = name;
        m_start = Clock::now();
        if (!m_quiet) std::cerr << "[umbra] " << name << " ..." << std::endl;
    }
    void end() {
        const double s = std::chrono::duration<double>(Clock::now() - m_start).count();
        m_timings.emplace_back(m_name, std::round(s * 1000.0) / 1000.0);
        if (!m_quiet) std::cerr << "[umbra] " << m_name << " done in " << s << " s" << std::endl;
    }
    /// A remark between stages (a rejected building, a warning), on stderr unless quiet.
    void note(const std::string& text) const {
        if (!m_quiet) std::cerr << "[umbra] " << text << std::endl;
    }
    /// Seconds per stage, in the order they ended, rounded to the millisecond.
    const std::vector<std::pair<std::string, double>>& timings() const { return m_timings; }
    /// Seconds since the log was made, rounded to the millisecond.
    double elapsed_s() const {
        return std::round(std::chrono::duration<double>(Clock::now() - m_created).count() * 1000.0) / 1000.0;
    }
    bool quiet() const { return m_quiet; }
    /// RunOptions::poll, called between long steps (it may throw to abort, e.g. on Ctrl-C in Python).
    void set_poll(std::function<void()> poll) { m_poll = std::move(poll); }
    void poll() const {
        if (m_poll) m_poll();
    }

private:
    using Clock = std::chrono::steady_clock;
    bool m_quiet;
    std::function<void()> m_poll;
    Clock::time_point m_created;
    std::string m_name;
    Clock::time_point m_start;
    std::vector<std::pair<std::string, double>> m_timings;
};

}  // namespace umbra::scenarios
