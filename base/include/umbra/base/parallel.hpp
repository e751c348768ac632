// The one way umbra runs work on several cores (oneTBB behind the interface, no other thread pool).
// Results must not depend on the thread count: bodies write to their own indices, and reductions are done by the
// caller in index order afterwards.
#pragma once
#include <algorithm>
#include <cstddef>
#include <functional>
#include <utility>
#include <vector>

namespace umbra {

/// Worker count that `threads` asks for: `threads` itself when > 0, else every core of the machine (≥ 1).
int thread_count(int threads);

/// Calls body(begin, end) on disjoint chunks that together cover [0, n), each at most `grain` long (grain ≥ 1),
/// on up to thread_count(threads) workers; returns when all are done. An exception thrown by a body is re-thrown
/// here (the others are cancelled). threads ≤ 0 runs in the caller's arena: every core at top level, the
/// enclosing call's workers when nested.
void parallel_for(std::size_t n, std::size_t grain, int threads,
                  const std::function<void(std::size_t begin, std::size_t end)>& body);

/// Calls body(i) for every i in [0, n), as parallel_for with chunks of `grain` (default 1: one index per task,
/// for coarse, uneven work such as one polygon or one epoch each).
void parallel_for_each_index(std::size_t n, int threads, const std::function<void(std::size_t i)>& body,
                             std::size_t grain = 1);

/// Runs a and b concurrently (on the calling worker pool) and returns when both are done; re-throws the first
/// exception.
void parallel_invoke(const std::function<void()>& a, const std::function<void()>& b, int threads = 0);

/// Index of the calling worker in [0, thread_count(threads)) inside a parallel_for body, for per-worker scratch
/// buffers; 0 outside of one.
int worker_index();

/// Number of distinct worker_index() values a call made with `threads` can see, to size per-worker scratch arrays.
int max_workers(int threads);

/// Sorts `v` by `less` (a strict weak order) on up to thread_count(threads) workers. The order of elements that
/// compare equal does not depend on the thread count either: runs of a fixed length are sorted (std::sort), then
/// merged pairwise and stably, in rounds. Needs T default-constructible (a buffer of v.size() elements).
template <class T, class Less = std::less<T>>
void parallel_sort(std::vector<T>& v, int threads, Less less = Less{}) {
    constexpr std::size_t run = std::size_t(1) << 14;
    const std::size_t n = v.size();
    if (n <= run) {
        std::sort(v.begin(), v.end(), less);
        return;
    }
    parallel_for_each_index((n + run - 1) / run, threads, [&](std::size_t r) {
        std::sort(v.begin() + std::ptrdiff_t(r * run), v.begin() + std::ptrdiff_t(std::min(n, (r + 1) * run)), less);
    });
    std::vector<T> buffer(n);
    std::vector<T>* from = &v;
    std::vector<T>* to = &buffer;
    for (std::size_t width = run; width < n; width *= 2) {
        parallel_for_each_index((n + 2 * width - 1) / (2 * width), threads, [&](std::size_t pair) {
            const auto at = [&](std::vector<T>* w, std::size_t i) { return w->begin() + std::ptrdiff_t(i); };
            const std::size_t a = pair * 2 * width, m = std::min(n, a + width), e = std::min(n, a + 2 * width);
            std::merge(at(from, a), at(from, m), at(from, m), at(from, e), at(to, a), less);
        });
        std::swap(from, to);
    }
    if (from != &v) v.swap(buffer);
}

}  // namespace umbra
