// Closed-loop experiment runner: the jobs on a thread pool (thread_pool.hpp), taken in index order;
// results are written to the job's own slot, so the outcome does not depend on the worker count
// or timing.
#include "r2r/experiment.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <map>
#include <mutex>
#include <stdexcept>

#include "r2r/error.hpp"
#include "util/thread_pool.hpp"
#include "util/clock.hpp"

namespace r2r {

void ExperimentOptions::validate() const {
  check::at_least("experiment.workers", static_cast<long>(workers), 0L);
  metrics.validate();
}

std::vector<ExperimentJob> make_jobs(const std::vector<Scenario>& scenarios,
                                     const std::vector<ControllerSpec>& controllers,
                                     const std::vector<std::uint64_t>& seeds) {
  std::vector<ExperimentJob> jobs;
  jobs.reserve(scenarios.size() * controllers.size() * seeds.size());
  for (const Scenario& sc : scenarios)
    for (const ControllerSpec& c : controllers)
      for (std::uint64_t seed : seeds) jobs.push_back(ExperimentJob{sc, c.name, c.make, seed});
  return jobs;
}

std::vector<std::uint64_t> seed_range(int count, std::uint64_t first) {
  check::at_least("experiment.seeds", static_cast<long>(count), 1L);
  std::vector<std::uint64_t> s(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) s[static_cast<std::size_t>(i)] = first + static_cast<std::uint64_t>(i);
  return s;
}

int ExperimentResult::failed() const {
  int f = 0;
  for (const JobResult& r : runs)
    if (!r.ok) ++f;
  return f;
}

int ExperimentResult::diverged() const {
  int d = 0;
  for (const JobResult& r : runs)
    if (r.ok && r.diverged) ++d;
  return d;
}

std::vector<ExperimentGroup> ExperimentResult::groups() const {
  std::vector<ExperimentGroup> g;
  for (int j = 0; j < static_cast<int>(runs.size()); ++j) {
    const JobResult& r = runs[static_cast<std::size_t>(j)];
    ExperimentGroup* grp = nullptr;
    for (ExperimentGroup& e : g)
      if (e.scenario == r.scenario && e.controller == r.controller) grp = &e;
    if (!grp) {
      g.push_back(ExperimentGroup{r.scenario, r.controller, {}, {}, 0});
      grp = &g.back();
    }
    grp->runs.push_back(j);
  }
  for (ExperimentGroup& e : g) {
    std::vector<const RunMetrics*> ok;
    for (int j : e.runs)
      if (runs[static_cast<std::size_t>(j)].ok) ok.push_back(&runs[static_cast<std::size_t>(j)].metrics);
    if (!ok.empty()) e.stats = aggregate(std::span<const RunMetrics* const>(ok));
    e.diverged = e.stats.diverged_runs;
  }
  return g;
}

const JobResult* ExperimentResult::find(const std::string& scenario, const std::string& controller,
                                        std::uint64_t seed) const {
  for (const JobResult& r : runs)
    if (r.scenario == scenario && r.controller == controller && r.seed == seed) return &r;
  return nullptr;
}

namespace {

using util::Clock;
using util::seconds_since;


std::string job_label(const ExperimentJob& job, std::size_t index) {
  return "job " + std::to_string(index) + " (" + job.scenario.name + " / " + job.controller + " / seed " +
         std::to_string(job.seed) + ")";
}

// Held around the whole closed loop (and the destruction) of every job whose controller is not
// thread-safe (Controller::thread_safe()), in every run_experiment of the process.
std::mutex& serial_mutex() {
  static std::mutex mu;
  return mu;
}

/// The controllers that jobs are running now, process-wide: their objects and their instances
/// (Controller::instance()). A job whose factory returns one of them is refused.
class LiveControllers {
 public:
  static LiveControllers& get() {
    static LiveControllers l;
    return l;
  }
  /// A job's registration, removed when it goes out of scope.
  class Ticket {
   public:
    Ticket() = default;
    Ticket(const Ticket&) = delete;
    Ticket& operator=(const Ticket&) = delete;
    ~Ticket() {
      if (object_) get().leave(object_, instance_);
    }
    /// Registers the job's controller, or throws ConfigError when it (or its instance) is live in
    /// another job. A pointer that another job owns is released here, never deleted twice.
    void enter(std::unique_ptr<Controller>& c, const std::string& label, std::uint64_t seed) {
      LiveControllers& l = get();
      const Controller* object = c.get();
      const Controller* instance = c->instance();
      std::lock_guard<std::mutex> lk(l.mu_);
      const auto by_object = l.objects_.find(object);
      const auto by_instance = l.instances_.find(instance);
      if (by_object != l.objects_.end() || by_instance != l.instances_.end()) {
        const std::string other = by_object != l.objects_.end() ? by_object->second : by_instance->second;
        if (by_object != l.objects_.end()) (void)c.release();  // owned by the other job
        throw ConfigError("controller '" + label + "' (seed " + std::to_string(seed) +
                          "): the factory returned the same controller instance as " + other +
                          ", which is still running; each job needs its own controller (a shared instance "
                          "gives wrong trajectories): make a new one in every call of the factory");
      }
      const std::string who = "the job of controller '" + label + "', seed " + std::to_string(seed);
      l.objects_.emplace(object, who);
      l.instances_.emplace(instance, who);
      object_ = object;
      instance_ = instance;
    }

   private:
    const Controller* object_ = nullptr;
    const Controller* instance_ = nullptr;
  };

 private:
  void leave(const Controller* object, const Controller* instance) {
    std::lock_guard<std::mutex> lk(mu_);
    objects_.erase(object);
    instances_.erase(instance);
  }
  std::mutex mu_;
  std::map<const Controller*, std::string> objects_, instances_;
};

void run_job(const ExperimentJob& job, const ExperimentOptions& opt, JobResult& r, std::exception_ptr& error) {
  const auto t0 = Clock::now();
  r.scenario = job.scenario.name;
  r.controller = job.controller;
  r.seed = job.seed;
  r.plant_seed = plant_noise_seed(job.seed);
  try {
    Scenario sc = job.scenario;
    sc.plant.seed = r.plant_seed;
    // Declared in this order so that the controller is destroyed first, then its registration
    // removed, then the serialisation lock released.
    std::unique_lock<std::mutex> serial(serial_mutex(), std::defer_lock);
    LiveControllers::Ticket ticket;
    std::unique_ptr<Controller> controller = job.make_controller(job.seed);
    if (!controller) throw ConfigError("controller '" + job.controller + "': the factory returned no controller");
    if (!controller->thread_safe()) serial.lock();
    ticket.enter(controller, job.controller, job.seed);
    Trajectory tr = run_closed_loop(sc, *controller);
    MetricOptions mo = opt.metrics;  // the time at the torque limit counts against the controller's own
    if (mo.torque_limits.lo.empty() && mo.torque_limits.hi.empty()) mo.torque_limits = controller->torque_limits();
    r.metrics = compute_metrics(tr, sc, mo);
    r.diverged = r.metrics.diverged;
    if (opt.keep_trajectories) r.trajectory = std::move(tr);
    r.ok = true;
  } catch (const std::exception& e) {
    r.ok = false;
    r.error = e.what();
    error = std::current_exception();
  } catch (...) {
    r.ok = false;
    r.error = "unknown exception";
    error = std::current_exception();
  }
  r.wall_time_s = seconds_since(t0);
}

[[noreturn]] void rethrow_with_context(const std::exception_ptr& e, const std::string& label) {
  try {
    std::rethrow_exception(e);
  } catch (const ConfigError& ce) {
    throw ConfigError(label + ": " + ce.what());
  } catch (const std::exception& ex) {
    // The original stays reachable (std::rethrow_if_nested), e.g. a std::bad_alloc for the CLI.
    std::throw_with_nested(std::runtime_error(label + ": " + ex.what()));
  } catch (...) {
    throw std::runtime_error(label + ": unknown exception");
  }
}

}  // namespace

ExperimentResult run_experiment(const std::vector<ExperimentJob>& jobs, const ExperimentOptions& opt) {
  opt.validate();
  for (std::size_t j = 0; j < jobs.size(); ++j)
    if (!jobs[j].make_controller)
      throw ConfigError("experiment.jobs[" + std::to_string(j) + "].make_controller: is empty, must make a controller");

  const int total = static_cast<int>(jobs.size());
  ExperimentResult result;
  result.runs.resize(jobs.size());
  std::vector<std::exception_ptr> errors(jobs.size());
  int workers = opt.workers > 0 ? opt.workers : ThreadPool::hardware_threads();
  workers = std::max(1, std::min(workers, total));
  result.workers = total > 0 ? workers : 0;
  const auto t0 = Clock::now();

  std::atomic<bool> stop{false};
  std::mutex mu;
  std::condition_variable cv;
  int done = 0, failed = 0, settled = 0;  // guarded by mu; settled: done, or skipped after a stop

  auto report = [&](int d, int f) {
    if (opt.progress) opt.progress(ExperimentProgress{d, total, seconds_since(t0), f});
  };

  report(0, 0);
  if (total > 0) {
    if (workers == 1) {
      // Inline on the calling thread (no pool), progress after each job.
      for (int j = 0; j < total && !stop.load(); ++j) {
        const auto js = static_cast<std::size_t>(j);
        run_job(jobs[js], opt, result.runs[js], errors[js]);
        ++done;
        if (!result.runs[js].ok) {
          ++failed;
          if (opt.stop_on_error) stop.store(true);
        }
        report(done, failed);
      }
    } else {
      // The jobs on `workers` pool threads, taken in index order; the calling thread reports the
      // progress meanwhile (ProgressCallback: on the calling thread, never concurrently).
      ThreadPool pool(workers + 1);
      auto job = [&](int j, int /*worker*/) {
        const auto js = static_cast<std::size_t>(j);
        const bool run = !stop.load();
        if (run) {
          run_job(jobs[js], opt, result.runs[js], errors[js]);
          if (!result.runs[js].ok && opt.stop_on_error) stop.store(true);
        }
        {
          std::lock_guard<std::mutex> lk(mu);
          ++settled;
          if (run) {
            ++done;
            if (!result.runs[js].ok) ++failed;
          }
        }
        cv.notify_all();
      };
      std::exception_ptr callback_error;
      auto report_progress = [&] {
        int reported = 0;
        std::unique_lock<std::mutex> lk(mu);
        for (;;) {
          cv.wait(lk, [&] { return done != reported || settled == total; });
          if (done != reported) {
            reported = done;
            const int f = failed;
            lk.unlock();
            try {
              report(reported, f);
            } catch (...) {
              if (!callback_error) callback_error = std::current_exception();
              stop.store(true);
            }
            lk.lock();
            continue;
          }
          if (settled == total) break;
        }
      };
      pool.parallel_for_background(total, job, report_progress);
      if (callback_error) std::rethrow_exception(callback_error);
    }
  }
  result.wall_time_s = seconds_since(t0);

  if (opt.stop_on_error)
    for (std::size_t j = 0; j < jobs.size(); ++j)
      if (errors[j]) rethrow_with_context(errors[j], job_label(jobs[j], j));
  // Jobs skipped after a stop (none when stop_on_error is false) keep ok = false with a note.
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    JobResult& r = result.runs[j];
    if (!r.ok && r.error.empty()) {
      r.scenario = jobs[j].scenario.name;
      r.controller = jobs[j].controller;
      r.seed = jobs[j].seed;
      r.plant_seed = plant_noise_seed(jobs[j].seed);
      r.error = "not run";
    }
  }
  return result;
}

}  // namespace r2r
