#pragma once
// The project's one thread pool (the MPPI controller's blocks, run_experiment's jobs): threads
// are created once, at construction; parallel_for() creates none and allocates nothing. The
// calling thread is worker 0 and takes tasks too (parallel_for_background: it does not, and runs
// its own loop meanwhile).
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
#include <type_traits>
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

  /// The thread count for "as many as the hardware has": std::thread::hardware_concurrency(),
  /// at least 1.
  static int hardware_threads();

  /// Runs fn(task, worker) for every task in [0, tasks), tasks handed out dynamically; returns
  /// when all are done. worker is in [0, size()) and no two concurrent calls of fn share one.
  /// fn must not throw. Not reentrant.
  template <class F>
  void parallel_for(int tasks, F&& fn) {
    run(tasks, &call<F>, static_cast<void*>(&fn));
  }

  /// As parallel_for, but the tasks run on the background workers only (worker in [1, size()),
  /// tasks handed out in index order) while the calling thread runs foreground(); returns when
  /// foreground() has returned and every task is done (also when foreground() throws: the
  /// exception is rethrown after the tasks finish). With size() == 1 the tasks run on the calling
  /// thread first (worker 0), then foreground(). fn must not throw. Not reentrant.
  template <class F, class G>
  void parallel_for_background(int tasks, F&& fn, G&& foreground) {
    if (tasks <= 0) {
      foreground();
      return;
    }
    if (size_ == 1) {
      run(tasks, &call<F>, static_cast<void*>(&fn));
      foreground();
      return;
    }
    start(tasks, &call<F>, static_cast<void*>(&fn));
    try {
      foreground();
    } catch (...) {
      finish(tasks);
      throw;
    }
    finish(tasks);
  }

 private:
  using Fn = void (*)(void*, int, int);
  template <class F>
  static void call(void* ctx, int task, int worker) {
    (*static_cast<std::remove_reference_t<F>*>(ctx))(task, worker);
  }
  void run(int tasks, Fn fn, void* ctx);
  void start(int tasks, Fn fn, void* ctx);  ///< hands out a new generation of tasks
  void finish(int tasks);                   ///< waits until the generation's tasks are done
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
