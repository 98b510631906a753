#include "r2r/thread_pool.hpp"

#include "r2r/error.hpp"

namespace r2r {

namespace {
constexpr int kSpinIterations = 20000;  // ~ tens of microseconds before sleeping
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
  generation_.fetch_add(1);
  generation_.notify_all();
  for (auto& t : threads_) t.join();
}

void ThreadPool::drain(int worker) {
  for (;;) {
    const int task = next_task_.fetch_add(1);
    if (task >= tasks_) break;
    fn_(ctx_, task, worker);
  }
}

void ThreadPool::run(int tasks, Fn fn, void* ctx) {
  if (tasks <= 0) return;
  if (size_ == 1 || tasks == 1) {
    for (int t = 0; t < tasks; ++t) fn(ctx, t, 0);
    return;
  }
  tasks_ = tasks;
  fn_ = fn;
  ctx_ = ctx;
  next_task_.store(0);
  busy_.store(size_ - 1);
  generation_.fetch_add(1);
  generation_.notify_all();
  drain(0);
  // Wait for the background workers to finish their tasks.
  int spins = 0;
  for (;;) {
    const int b = busy_.load();
    if (b == 0) break;
    if (++spins < kSpinIterations) {
      cpu_relax();
    } else {
      busy_.wait(b);
    }
  }
}

void ThreadPool::worker_loop(int worker) {
  unsigned seen = 0;  // the generation at construction (a worker may start after the first run())
  for (;;) {
    int spins = 0;
    unsigned g;
    while ((g = generation_.load()) == seen) {
      if (++spins < kSpinIterations) {
        cpu_relax();
      } else {
        generation_.wait(seen);
      }
    }
    seen = g;
    if (stop_.load()) return;
    drain(worker);
    if (busy_.fetch_sub(1) == 1) busy_.notify_one();
  }
}

}  // namespace r2r
