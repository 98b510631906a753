#pragma once
// A small persistent thread pool: threads are created once, at construction; parallel_for()
// creates none and allocates nothing. The calling thread is worker 0. Idle workers spin briefly,
// then sleep on an atomic wait (futex), so a pool costs nothing between control steps.
#include <atomic>
#include <thread>
#include <vector>

namespace r2r {

class ThreadPool {
 public:
  /// threads >= 1 (threads - 1 background workers). Throws ConfigError otherwise.
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return size_; }

  /// Runs fn(task, worker) for every task in [0, tasks), tasks handed out dynamically; returns
  /// when all are done. worker is in [0, size()). fn must not throw. Not reentrant.
  template <class F>
  void parallel_for(int tasks, F&& fn) {
    run(tasks, [](void* ctx, int task, int worker) { (*static_cast<F*>(ctx))(task, worker); },
        static_cast<void*>(&fn));
  }

 private:
  using Fn = void (*)(void*, int, int);
  void run(int tasks, Fn fn, void* ctx);
  void worker_loop(int worker);
  void drain(int worker);

  int size_ = 1;
  std::vector<std::thread> threads_;
  std::atomic<unsigned> generation_{0};
  std::atomic<int> next_task_{0};
  std::atomic<int> busy_{0};
  std::atomic<bool> stop_{false};
  int tasks_ = 0;
  Fn fn_ = nullptr;
  void* ctx_ = nullptr;
};

}  // namespace r2r
