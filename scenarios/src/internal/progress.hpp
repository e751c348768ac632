// Progress on stderr shared by the study pipelines: stage lines with timings (for summary.json) and a progress bar.
#pragma once
#include <chrono>
#include <cmath>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

namespace umbra::scenarios::internal {

/// Times named stages and prints "[umbra] NAME ..." / "... done in S s" unless quiet.
class StageLog {
public:
    explicit StageLog(bool quiet) : m_quiet(quiet) {}
    void begin(const std::string& name) {
        m_name = name;
        m_start = Clock::now();
        if (!m_quiet) std::cerr << "[umbra] " << name << " ..." << std::endl;
    }
    void end() {
        const double s = std::chrono::duration<double>(Clock::now() - m_start).count();
        m_timings[m_name] = std::round(s * 1000.0) / 1000.0;
        if (!m_quiet) std::cerr << "[umbra] " << m_name << " done in " << s << " s" << std::endl;
    }
    void note(const std::string& text) const {
        if (!m_quiet) std::cerr << "[umbra] " << text << std::endl;
    }
    const nlohmann::json& timings() const { return m_timings; }
    bool quiet() const { return m_quiet; }
    /// RunOptions::poll, called between long steps (it may throw to abort).
    void set_poll(std::function<void()> poll) { m_poll = std::move(poll); }
    void poll() const {
        if (m_poll) m_poll();
    }

private:
    using Clock = std::chrono::steady_clock;
    bool m_quiet;
    std::function<void()> m_poll;
    std::string m_name;
    Clock::time_point m_start;
    nlohmann::json m_timings = nlohmann::json::object();
};

/// A text progress bar on stderr, redrawn at most every percent.
class ProgressBar {
public:
    ProgressBar(bool quiet, std::string label) : m_quiet(quiet), m_label(std::move(label)) {}
    void operator()(std::size_t done, std::size_t total) {
        if (m_quiet || total == 0) return;
        const int percent = int(100.0 * double(done) / double(total));
        if (percent == m_last) return;
        m_last = percent;
        const int width = 40, filled = percent * width / 100;
        std::cerr << "\r[umbra] " << m_label << " [" << std::string(std::size_t(filled), '#')
                  << std::string(std::size_t(width - filled), '.') << "] " << percent << "% (" << done << "/" << total
                  << ")" << (done == total ? "\n" : "") << std::flush;
    }

private:
    bool m_quiet;
    std::string m_label;
    int m_last = -1;
};

}  // namespace umbra::scenarios::internal
