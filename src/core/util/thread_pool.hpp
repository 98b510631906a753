#pragma once
// A small persistent thread pool: threads are created once, at construction; parallel_for()
// creates none and allocates nothing. The calling thread is worker 0 and takes tasks too.
//
// Tasks are claimed from one 64-bit word (generation << 32 | next task), so a worker that wakes
// late (descheduled on a busy machine) can never take a task of a later call, and the caller
// waits only for claimed tasks to finish, never for a worker to wake up: if the workers are
// slow, the caller simply runs every task itself. Idle threads spin briefly (a few tens of
// microseconds, with pause), then sleep on an atomic wait (futex): a pool costs nothing between
// control steps and does not steal a shared core from other processes.
#include <atomic>
#include <cstdint>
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
  /// when all are done. worker is in [0, size()) and no two concurrent calls of fn share one.
  /// fn must not throw. Not reentrant.
  template <class F>
  void parallel_for(int tasks, F&& fn) {
    run(tasks, [](void* ctx, int task, int worker) { (*static_cast<F*>(ctx))(task, worker); },
        static_cast<void*>(&fn));
  }

 private:
  using Fn = void (*)(void*, int, int);
  void run(int tasks, Fn fn, void* ctx);
  void worker_loop(int worker);
  void work(std::uint32_t generation, int worker);

  int size_ = 1;
  std::vector<std::thread> threads_;
  alignas(64) std::atomic<std::uint64_t> claim_{0};  // generation << 32 | next task index
  alignas(64) std::atomic<std::uint32_t> epoch_{0};  // generation, for sleeping workers
  alignas(64) std::atomic<int> done_{0};             // finished tasks of this generation
  std::atomic<int> tasks_{0};
  std::atomic<bool> stop_{false};
  std::uint32_t generation_ = 0;  // written by the caller only
  Fn fn_ = nullptr;
  void* ctx_ = nullptr;
};

}  // namespace r2r
