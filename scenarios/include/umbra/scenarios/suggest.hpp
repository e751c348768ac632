// "Did you mean …?" for names a user typed (scenario keys and values, command-line subcommands and options).
#pragma once
#include <cstddef>
#include <string>
#include <vector>

namespace umbra::scenarios {

/// Names longer than this are never compared: no suggestion for them, and the cost of one comparison stays bounded.
inline constexpr std::size_t kMaxSuggestLength = 64;

/// Optimal-string-alignment distance (Levenshtein plus adjacent transpositions), case-insensitive:
/// "recievers" is one edit from "receivers". Its cost is bounded: a string longer than kMaxSuggestLength is never
/// compared (the larger length is returned), so the matrix is at most (kMaxSuggestLength + 1)² cells.
std::size_t edit_distance(const std::string& a, const std::string& b);

/// The candidate nearest to `typed` when it is close enough to be a typo of it (at most max(2, |typed| / 3) edits;
/// ties: the first), else "". Cost: one edit_distance per candidate.
std::string nearest_name(const std::string& typed, const std::vector<std::string>& candidates);

}  // namespace umbra::scenarios
