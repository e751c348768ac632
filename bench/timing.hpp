// Timing helpers shared by the benchmarks.
#pragma once
#include <sys/resource.h>

#include <algorithm>
#include <vector>

namespace umbra::bench {

/// CPU seconds of this process (user + system): on a shared, loaded machine wall time mostly measures the others.
inline double cpu_s() {
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    return double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) + 1e-6 * double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

/// Median of the values (0 for none).
inline double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

}  // namespace umbra::bench
