#include "umbra/base/memory_budget.hpp"

#include <unistd.h>

#include <atomic>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "umbra/base/error.hpp"

namespace umbra {
namespace {

constexpr double k_kib = 1024.0;
std::atomic<std::uint64_t> g_limit_bytes{0};  // 0: the default
std::atomic<const char*> g_limit_source{nullptr};  // where the set limit came from (a string literal)

}  // namespace

std::uint64_t parse_memory_size(const std::string& text, const std::string& location) {
    const std::string expected = "'" + text + "' is not a memory size; expected a positive number with an optional "
                                 "unit K, M, G or T (powers of 1024), e.g. 8G or 512M";
    std::size_t i = 0;
    while (i < text.size() && (std::isdigit(static_cast<unsigned char>(text[i])) || text[i] == '.')) ++i;
    const std::string number = text.substr(0, i);
    std::string unit;
    for (std::size_t k = i; k < text.size(); ++k) unit += char(std::tolower(static_cast<unsigned char>(text[k])));
    if (number.empty() || number == "." || std::count(number.begin(), number.end(), '.') > 1)
        throw InputError(location, expected);
    double scale = 0;
    if (unit.empty() || unit == "b") scale = 1;
    else if (unit == "k" || unit == "kb" || unit == "kib") scale = k_kib;
    else if (unit == "m" || unit == "mb" || unit == "mib") scale = k_kib * k_kib;
    else if (unit == "g" || unit == "gb" || unit == "gib") scale = k_kib * k_kib * k_kib;
    else if (unit == "t" || unit == "tb" || unit == "tib") scale = k_kib * k_kib * k_kib * k_kib;
    else throw InputError(location, expected);
    const double bytes = std::strtod(number.c_str(), nullptr) * scale;
    if (!(bytes >= 1)) throw InputError(location, "'" + text + "' is below one byte; a positive memory size is expected");
    if (!(bytes < 9.2e18)) throw InputError(location, "'" + text + "' is larger than any machine's memory");
    return std::uint64_t(bytes);
}

std::uint64_t physical_memory_bytes() {
    const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
    if (pages > 0 && page > 0) return std::uint64_t(pages) * std::uint64_t(page);
    std::ifstream in("/proc/meminfo");
    std::string key;
    std::uint64_t kib = 0;
    while (in >> key) {
        if (key == "MemTotal:" && in >> kib) return kib * 1024;
        in.ignore(1 << 20, '\n');
    }
    return 0;
}

std::uint64_t default_memory_limit_bytes() {
    const std::uint64_t phys = physical_memory_bytes();
    if (phys == 0) return std::uint64_t(8) << 30;
    return std::uint64_t(double(phys) * default_memory_fraction);
}

std::uint64_t memory_limit_bytes() {
    const std::uint64_t set = g_limit_bytes.load(std::memory_order_relaxed);
    return set ? set : default_memory_limit_bytes();
}

void set_memory_limit(std::uint64_t bytes, const char* source) {
    g_limit_source.store(bytes ? source : nullptr, std::memory_order_relaxed);
    g_limit_bytes.store(bytes, std::memory_order_relaxed);
}

std::string memory_text(double bytes) {
    char buf[64];
    if (!(bytes < 1e300)) std::snprintf(buf, sizeof buf, "%g bytes", bytes);
    else if (bytes >= k_kib * k_kib * k_kib) std::snprintf(buf, sizeof buf, "%.4g GiB", bytes / (k_kib * k_kib * k_kib));
    else if (bytes >= k_kib * k_kib) std::snprintf(buf, sizeof buf, "%.4g MiB", bytes / (k_kib * k_kib));
    else std::snprintf(buf, sizeof buf, "%.0f bytes", bytes);
    return buf;
}

void check_memory(double estimate_bytes, const std::string& location, const std::string& what) {
    const std::uint64_t limit = memory_limit_bytes();
    if (estimate_bytes <= double(limit)) return;
    std::ostringstream os;
    os << what << " would need " << memory_text(estimate_bytes) << ", the limit is " << memory_text(double(limit));
    const char* source = g_limit_bytes.load(std::memory_order_relaxed) ? g_limit_source.load(std::memory_order_relaxed)
                                                                       : nullptr;
    if (source) os << " (" << source << ")";
    else os << " (--max-memory; default " << int(default_memory_fraction * 100) << " % of the machine's memory)";
    throw InputError(location, os.str());
}

}  // namespace umbra
