#include "util/thread_pool.hpp"

#include <algorithm>

#include "r2r/error.hpp"

namespace r2r {

namespace {
// Spin budget before sleeping: ~2000 x pause (~20-60 cycles each on current x86) is a few tens of
// microseconds: long enough to bridge the serial gaps inside one control step, short enough not
// to burn a shared core between steps.
constexpr int kSpinIterations = 2000;
inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}
}  // namespace

ThreadPool::ThreadPool(int threads) {
  check::at_least("threads", static_cast<long>(threads), 1L);
  size_ = threads;
  threads_.reserve(static_cast<std::size_t>(threads - 1));
  for (int w = 1; w < threads; ++w) threads_.emplace_back([this, w] { worker_loop(w); });
}

ThreadPool::~ThreadPool() {
  stop_.store(true);
  epoch_.fetch_add(1);
  epoch_.notify_all();
  for (auto& t : threads_) t.join();
}

void ThreadPool::work(std::uint32_t generation, int worker) {
  const std::uint64_t tag = static_cast<std::uint64_t>(generation) << 32;
  std::uint64_t v = claim_.load(std::memory_order_acquire);
  for (;;) {
    if ((v & ~0xffffffffull) != tag) return;  // a later (or earlier) call: not ours
    const int task = static_cast<int>(v & 0xffffffffull);
    if (task >= tasks_.load(std::memory_order_relaxed)) return;
    if (!claim_.compare_exchange_weak(v, v + 1, std::memory_order_acq_rel, std::memory_order_acquire)) continue;
    // The claim succeeded in this generation: fn_/ctx_ are this call's, and stay so until every
    // claimed task has reported done.
    fn_(ctx_, task, worker);
    if (done_.fetch_add(1, std::memory_order_acq_rel) + 1 == tasks_.load(std::memory_order_relaxed))
      done_.notify_one();
    v = claim_.load(std::memory_order_acquire);
  }
}

int ThreadPool::hardware_threads() { return std::max(1, static_cast<int>(std::thread::hardware_concurrency())); }

void ThreadPool::run(int tasks, Fn fn, void* ctx) {
  if (tasks <= 0) return;
  if (size_ == 1 || tasks == 1) {
    for (int t = 0; t < tasks; ++t) fn(ctx, t, 0);
    return;
  }
  start(tasks, fn, ctx);
  work(generation_, 0);
  finish(tasks);
}

void ThreadPool::start(int tasks, Fn fn, void* ctx) {
  ++generation_;
  fn_ = fn;
  ctx_ = ctx;
  tasks_.store(tasks, std::memory_order_relaxed);
  done_.store(0, std::memory_order_relaxed);
  claim_.store(static_cast<std::uint64_t>(generation_) << 32, std::memory_order_release);
  epoch_.store(generation_, std::memory_order_release);
  epoch_.notify_all();
}

void ThreadPool::finish(int tasks) {
  if (tasks <= 0) return;
  // Wait for the tasks still running (or, in parallel_for_background, not yet claimed) on other
  // threads.
  int spins = 0;
  for (;;) {
    const int d = done_.load(std::memory_order_acquire);
    if (d == tasks) break;
    if (++spins < kSpinIterations) {
      cpu_relax();
    } else {
      done_.wait(d, std::memory_order_acquire);
    }
  }
}

void ThreadPool::worker_loop(int worker) {
  std::uint32_t seen = 0;  // the epoch at construction (a worker may start after the first run())
  for (;;) {
    int spins = 0;
    std::uint32_t g;
    while ((g = epoch_.load(std::memory_order_acquire)) == seen) {
      if (++spins < kSpinIterations) {
        cpu_relax();
      } else {
        epoch_.wait(seen, std::memory_order_acquire);
      }
    }
    seen = g;
    if (stop_.load()) return;
    work(g, worker);
  }
}

}  // namespace r2r
