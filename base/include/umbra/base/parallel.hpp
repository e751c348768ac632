// The one way umbra runs work on several cores (oneTBB behind the interface, no other thread pool).
// Results must not depend on the thread count: bodies write to their own indices, and reductions are done by the
// caller in index order afterwards.
#pragma once
#include <cstddef>
#include <functional>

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

}  // namespace umbra
