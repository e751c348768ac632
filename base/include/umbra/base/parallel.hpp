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

/// Calls body(begin, end) on disjoint, non-empty chunks that together cover [0, n), on up to thread_count(threads)
/// workers; returns when all are done. `grain` (≥ 1) is the size below which a chunk is not split further (TBB's
/// grain size): chunks may be longer when the workers are busy, so a body must loop over its whole range. An
/// exception thrown by a body is re-thrown here (the others are cancelled). threads ≤ 0 runs in the caller's arena:
/// every core at top level, the enclosing call's workers when nested.
void parallel_for(std::size_t n, std::size_t grain, int threads,
                  const std::function<void(std::size_t begin, std::size_t end)>& body);

/// Calls body(i) for every i in [0, n), as parallel_for with grain `grain` (default 1: indices handed out one by one
/// when workers are free, for coarse, uneven work such as one polygon or one epoch each).
void parallel_for_each_index(std::size_t n, int threads, const std::function<void(std::size_t i)>& body,
                             std::size_t grain = 1);

/// Runs a and b concurrently (on the calling worker pool) and returns when both are done; re-throws the first
/// exception.
void parallel_invoke(const std::function<void()>& a, const std::function<void()>& b, int threads = 0);

/// Index of the calling worker in [0, max_workers(threads)) inside a parallel_for body, for per-worker scratch
/// buffers; 0 outside of one.
int worker_index();

/// An upper bound of worker_index() + 1 inside a parallel_for(…, threads, …) started from the calling context (also
/// on its serial path and when nested), to size per-worker scratch arrays.
int max_workers(int threads);

/// Sorts `v` by `less` (a strict weak order) on up to thread_count(threads) workers. The order of elements that
/// compare equal does not depend on the thread count either: runs of a fixed length are sorted (std::sort), then
/// merged pairwise and stably in rounds, each merge cut into pieces of the run length at fixed output positions.
/// Needs T default-constructible (a buffer of v.size() elements).
template <class T, class Less = std::less<T>>
void parallel_sort(std::vector<T>& v, int threads, Less less = Less{}) {
    constexpr std::size_t run = std::size_t(1) << 14;
    const std::size_t n = v.size();
    if (n <= run) {
        std::sort(v.begin(), v.end(), less);
        return;
    }
    const std::size_t pieces = (n + run - 1) / run;
    parallel_for_each_index(pieces, threads, [&](std::size_t r) {
        std::sort(v.begin() + std::ptrdiff_t(r * run), v.begin() + std::ptrdiff_t(std::min(n, (r + 1) * run)), less);
    });
    std::vector<T> buffer(n);
    T* from = v.data();
    T* to = buffer.data();
    for (std::size_t width = run; width < n; width *= 2) {
        // Output piece p lies in one merge (2·width is a multiple of the run length): a = [a0, m), b = [m, e).
        parallel_for_each_index(pieces, threads, [&](std::size_t p) {
            const std::size_t a0 = p * run / (2 * width) * (2 * width);
            const std::size_t m = std::min(n, a0 + width), e = std::min(n, a0 + 2 * width);
            const T* a = from + a0;
            const T* b = from + m;
            const std::size_t na = m - a0, nb = e - m;
            // Elements of a among the first k of the stable merge (a first on ties): the smallest i with
            // b[k − i − 1] < a[i] (merge path).
            const auto from_a = [&](std::size_t k) {
                std::size_t lo = k > nb ? k - nb : 0, hi = std::min(k, na);
                while (lo < hi) {
                    const std::size_t i = lo + (hi - lo) / 2;
                    if (less(b[k - i - 1], a[i])) hi = i;
                    else lo = i + 1;
                }
                return lo;
            };
            const std::size_t k0 = p * run - a0, k1 = std::min(n, (p + 1) * run) - a0;
            const std::size_t i0 = from_a(k0), i1 = from_a(k1);
            std::merge(a + i0, a + i1, b + (k0 - i0), b + (k1 - i1), to + a0 + k0, less);
        });
        std::swap(from, to);
    }
    if (from != v.data()) v.swap(buffer);
}

}  // namespace umbra
