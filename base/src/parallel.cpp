#include "umbra/base/parallel.hpp"

#include <algorithm>
#include <thread>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/task_arena.h>

namespace umbra {

int thread_count(int threads) {
    if (threads > 0) return threads;
    return std::max(1, tbb::this_task_arena::max_concurrency());
}

void parallel_for(std::size_t n, std::size_t grain, int threads,
                  const std::function<void(std::size_t, std::size_t)>& body) {
    if (n == 0) return;
    grain = std::max<std::size_t>(grain, 1);
    const int workers = thread_count(threads);
    if (workers == 1 || n <= grain) {
        // One chunk at a time on the caller: the same chunks the parallel path may form do not matter, since bodies
        // only write their own indices.
        for (std::size_t b = 0; b < n; b += grain) body(b, std::min(n, b + grain));
        return;
    }
    auto run = [&] {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain),
                          [&](const tbb::blocked_range<std::size_t>& r) { body(r.begin(), r.end()); });
    };
    if (threads <= 0) return run();  // the caller's arena: every core, or the enclosing call's workers
    tbb::task_arena arena(workers);
    arena.execute(run);
}

void parallel_for_each_index(std::size_t n, int threads, const std::function<void(std::size_t)>& body,
                             std::size_t grain) {
    parallel_for(n, grain, threads, [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) body(i);
    });
}

void parallel_invoke(const std::function<void()>& a, const std::function<void()>& b, int threads) {
    if (thread_count(threads) == 1) {
        a();
        b();
        return;
    }
    if (threads <= 0) return tbb::parallel_invoke(a, b);
    tbb::task_arena arena(thread_count(threads));
    arena.execute([&] { tbb::parallel_invoke(a, b); });
}

int worker_index() {
    const int i = tbb::this_task_arena::current_thread_index();
    return i < 0 ? 0 : i;
}

int max_workers(int threads) {
    // A parallel_for with threads > 0 runs in its own arena of thread_count(threads) slots; with threads ≤ 0, or on
    // its serial path, the body runs in the caller's arena, whose slots may be more (a nested call).
    return std::max(thread_count(threads), tbb::this_task_arena::max_concurrency());
}

}  // namespace umbra
