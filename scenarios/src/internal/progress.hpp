// Progress on stderr shared by the study pipelines: stage lines with timings (umbra/scenarios/progress.hpp) and a
// progress bar.
#pragma once
#include <iostream>
#include <string>

#include "umbra/scenarios/progress.hpp"

namespace umbra::scenarios::internal {

using StageLog = umbra::scenarios::StageLog;  ///< umbra/scenarios/progress.hpp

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
