// "Did you mean …?" (suggest.hpp).
#include "umbra/scenarios/suggest.hpp"

#include <algorithm>
#include <cctype>

namespace umbra::scenarios {

std::size_t edit_distance(const std::string& a, const std::string& b) {
    if (a.size() > kMaxSuggestLength || b.size() > kMaxSuggestLength) return std::max(a.size(), b.size());
    auto lower = [](char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); };
    const std::size_t n = a.size(), m = b.size();
    std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1));
    for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
    for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
    for (std::size_t i = 1; i <= n; ++i) {
        for (std::size_t j = 1; j <= m; ++j) {
            const std::size_t cost = lower(a[i - 1]) == lower(b[j - 1]) ? 0 : 1;
            d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
            if (i > 1 && j > 1 && lower(a[i - 1]) == lower(b[j - 2]) && lower(a[i - 2]) == lower(b[j - 1]))
                d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
        }
    }
    return d[n][m];
}

std::string nearest_name(const std::string& typed, const std::vector<std::string>& candidates) {
    if (typed.size() > kMaxSuggestLength) return "";
    std::string best;
    std::size_t best_d = kMaxSuggestLength + 1;
    for (const auto& c : candidates) {
        const std::size_t d = edit_distance(typed, c);
        if (d < best_d) best_d = d, best = c;
    }
    return best_d <= std::max<std::size_t>(2, typed.size() / 3) ? best : "";
}

}  // namespace umbra::scenarios
