// The experiment runner: worker-count invariance, common random numbers, progress, failures.
#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/experiment.hpp"

namespace r2r {
namespace {

// Deterministic test controller: the reference's equilibrium torque, optionally with speed damping
// u = u_eq - kd (v - v_ref) (kd in N m s/m), so two controllers give different trajectories.
class FeedForward final : public Controller {
 public:
  explicit FeedForward(int n, double kd = 0.0) : kd_(kd) { out_.u = Eigen::VectorXd::Zero(n); }
  std::string name() const override { return kd_ > 0.0 ? "damped" : "feedforward"; }
  int n() const override { return static_cast<int>(out_.u.size()); }
  int horizon() const override { return 1; }
  void reset() override {}
  const ControlOutput& step(const ControlInput& in) override {
    const ReferencePoint& r = in.reference[0];
    const int n = static_cast<int>(r.u_eq.size());
    out_.u = r.u_eq - kd_ * (in.x->tail(n) - r.v);
    return out_;
  }

 private:
  double kd_;
  ControlOutput out_;
};

Scenario small_scenario(const std::string& name, double step_to) {
  Scenario sc;
  sc.name = name;
  sc.line = LineParams::paper(2);
  sc.tension = {Schedule(30.0), Schedule::step(0.05, 30.0, step_to)};
  sc.v0 = Schedule(0.01);
  sc.dt = 0.01;
  sc.duration = 0.2;
  sc.event_time = 0.05;
  sc.plant.noise = true;  // the noise is what common random numbers are about
  return sc;
}

std::vector<ControllerSpec> two_controllers() {
  return {ControllerSpec{"ff", [] { return std::make_unique<FeedForward>(2); }},
          ControllerSpec{"damped", [](std::uint64_t) { return std::make_unique<FeedForward>(2, 50.0); }}};
}

std::vector<ExperimentJob> twelve_jobs() {
  return make_jobs({small_scenario("up", 32.0), small_scenario("down", 28.0)}, two_controllers(), seed_range(3));
}

ExperimentResult run_with(int workers, const std::vector<ExperimentJob>& jobs) {
  ExperimentOptions o;
  o.workers = workers;
  return run_experiment(jobs, o);
}

TEST(Experiment, JobsAreFullFactorialInOrder) {
  const std::vector<ExperimentJob> jobs = twelve_jobs();
  ASSERT_EQ(jobs.size(), 12u);
  EXPECT_EQ(jobs[0].scenario.name, "up");
  EXPECT_EQ(jobs[0].controller, "ff");
  EXPECT_EQ(jobs[0].seed, 1u);
  EXPECT_EQ(jobs[2].seed, 3u);
  EXPECT_EQ(jobs[3].controller, "damped");
  EXPECT_EQ(jobs[6].scenario.name, "down");
  EXPECT_EQ(seed_range(3, 10), (std::vector<std::uint64_t>{10, 11, 12}));
  EXPECT_THROW(seed_range(0), ConfigError);
}

TEST(Experiment, ResultsDoNotDependOnWorkerCount) {
  const std::vector<ExperimentJob> jobs = twelve_jobs();
  const ExperimentResult one = run_with(1, jobs);
  EXPECT_EQ(one.workers, 1);
  for (int w : {2, 5, 16}) {
    const ExperimentResult many = run_with(w, jobs);
    EXPECT_EQ(many.workers, std::min(w, 12));
    ASSERT_EQ(many.runs.size(), one.runs.size());
    for (std::size_t j = 0; j < jobs.size(); ++j) {
      const JobResult& a = one.runs[j];
      const JobResult& b = many.runs[j];
      ASSERT_TRUE(a.ok && b.ok) << a.error << b.error;
      EXPECT_EQ(a.scenario, b.scenario);
      EXPECT_EQ(a.controller, b.controller);
      EXPECT_EQ(a.seed, b.seed);
      // Bitwise identical states and torques (compute times differ, of course).
      EXPECT_TRUE(a.trajectory.x == b.trajectory.x) << "job " << j << ", workers " << w;
      EXPECT_TRUE(a.trajectory.u == b.trajectory.u) << "job " << j << ", workers " << w;
      EXPECT_EQ(a.metrics.mean_convergence_time, b.metrics.mean_convergence_time);
      EXPECT_EQ(a.metrics.mean_max_deviation_pct, b.metrics.mean_max_deviation_pct);
      EXPECT_EQ(a.metrics.spans[1].iae, b.metrics.spans[1].iae);
    }
  }
}

TEST(Experiment, CommonRandomNumbersAcrossControllers) {
  // The same factory under two labels: identical runs for a seed, so the plant noise depends on the
  // seed only. Different seeds: different noise.
  const ControllerFactory ff = [] { return std::make_unique<FeedForward>(2); };
  const std::vector<ExperimentJob> jobs =
      make_jobs({small_scenario("up", 32.0)}, {{"a", ff}, {"b", ff}}, seed_range(2, 7));
  const ExperimentResult r = run_with(3, jobs);
  const JobResult* a7 = r.find("up", "a", 7);
  const JobResult* b7 = r.find("up", "b", 7);
  const JobResult* a8 = r.find("up", "a", 8);
  ASSERT_TRUE(a7 && b7 && a8);
  EXPECT_EQ(a7->plant_seed, plant_noise_seed(7));
  EXPECT_EQ(plant_noise_seed(7), 7u);
  EXPECT_TRUE(a7->trajectory.x == b7->trajectory.x);
  EXPECT_FALSE(a7->trajectory.x == a8->trajectory.x);
  EXPECT_EQ(r.find("up", "a", 9), nullptr);
  // Oracle: a direct closed-loop run with plant.seed = 7 reproduces the job.
  Scenario sc = small_scenario("up", 32.0);
  sc.plant.seed = 7;
  FeedForward c(2);
  const Trajectory direct = run_closed_loop(sc, c);
  EXPECT_TRUE(direct.x == a7->trajectory.x);
  // And the noise matters: the noiseless run differs.
  sc.plant.noise = false;
  EXPECT_FALSE(run_closed_loop(sc, c).x == a7->trajectory.x);
}

TEST(Experiment, FactoryReceivesTheJobSeed) {
  std::mutex mu;
  std::multiset<std::uint64_t> seen;
  const ControllerFactory f = [&](std::uint64_t seed) {
    std::lock_guard<std::mutex> lk(mu);
    seen.insert(seed);
    return std::make_unique<FeedForward>(2);
  };
  run_with(2, make_jobs({small_scenario("up", 32.0)}, {{"x", f}, {"y", f}}, {4, 9}));
  EXPECT_EQ(seen, (std::multiset<std::uint64_t>{4, 4, 9, 9}));
}

TEST(Experiment, ProgressIsMonotoneAndEndsAtTotal) {
  for (int w : {1, 3}) {
    std::vector<ExperimentProgress> calls;
    ExperimentOptions o;
    o.workers = w;
    o.progress = [&](const ExperimentProgress& p) { calls.push_back(p); };  // calling thread only
    run_experiment(twelve_jobs(), o);
    ASSERT_GE(calls.size(), 2u);
    EXPECT_EQ(calls.front().done, 0);
    EXPECT_EQ(calls.back().done, 12);
    for (std::size_t i = 1; i < calls.size(); ++i) {
      EXPECT_GT(calls[i].done, calls[i - 1].done);
      EXPECT_GE(calls[i].elapsed_s, calls[i - 1].elapsed_s);
      EXPECT_EQ(calls[i].total, 12);
    }
    if (w == 1) {
      EXPECT_EQ(calls.size(), 13u);  // start + one per job
    }
  }
}

TEST(Experiment, GroupsAggregateOverSeeds) {
  const ExperimentResult r = run_with(2, twelve_jobs());
  const std::vector<ExperimentGroup> g = r.groups();
  ASSERT_EQ(g.size(), 4u);
  EXPECT_EQ(g[0].scenario, "up");
  EXPECT_EQ(g[0].controller, "ff");
  EXPECT_EQ(g[3].scenario, "down");
  EXPECT_EQ(g[3].controller, "damped");
  for (const ExperimentGroup& e : g) {
    EXPECT_EQ(e.runs.size(), 3u);
    EXPECT_EQ(e.stats.runs, 3);
    ASSERT_EQ(e.stats.spans.size(), 2u);
    EXPECT_TRUE(e.stats.spans[1].stepped);   // span 2's set-point steps
    EXPECT_FALSE(e.stats.spans[0].stepped);
  }
  // The group's mean is the mean of its runs' values.
  const auto& runs = g[1].runs;
  double sum = 0.0;
  for (int j : runs) sum += r.runs[static_cast<std::size_t>(j)].metrics.spans[1].iae;
  EXPECT_NEAR(g[1].stats.spans[1].iae.mean, sum / 3.0, 1e-12);
}

TEST(Experiment, KeepTrajectoriesOff) {
  ExperimentOptions o;
  o.workers = 2;
  o.keep_trajectories = false;
  const ExperimentResult r = run_experiment(twelve_jobs(), o);
  EXPECT_EQ(r.runs[0].trajectory.steps(), 0);
  EXPECT_EQ(r.runs[0].metrics.spans.size(), 2u);
}

TEST(Experiment, FailuresAreReportedWithTheJob) {
  const ControllerFactory flaky = [](std::uint64_t seed) -> std::unique_ptr<Controller> {
    if (seed == 2) throw ConfigError("mppi.samples = 0: must be >= 1");
    return std::make_unique<FeedForward>(2);
  };
  const ControllerFactory null_factory = []() -> std::unique_ptr<Controller> { return nullptr; };
  const std::vector<ExperimentJob> jobs = make_jobs({small_scenario("up", 32.0)}, {{"flaky", flaky}}, seed_range(3));
  for (int w : {1, 2}) {
    ExperimentOptions o;
    o.workers = w;
    try {
      run_experiment(jobs, o);
      ADD_FAILURE() << "expected a ConfigError";
    } catch (const ConfigError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("seed 2"), std::string::npos) << msg;
      EXPECT_NE(msg.find("mppi.samples"), std::string::npos) << msg;
    }
    o.stop_on_error = false;
    const ExperimentResult r = run_experiment(jobs, o);
    EXPECT_EQ(r.failed(), 1);
    EXPECT_TRUE(r.runs[0].ok);
    EXPECT_FALSE(r.runs[1].ok);
    EXPECT_NE(r.runs[1].error.find("mppi.samples"), std::string::npos);
    EXPECT_TRUE(r.runs[2].ok);
    EXPECT_EQ(r.groups()[0].stats.runs, 2);  // aggregates the successful runs
  }
  ExperimentOptions o;
  o.stop_on_error = false;
  const ExperimentResult r = run_experiment(make_jobs({small_scenario("up", 32.0)}, {{"null", null_factory}}, {1}), o);
  EXPECT_FALSE(r.runs[0].ok);
  EXPECT_NE(r.runs[0].error.find("no controller"), std::string::npos) << r.runs[0].error;
  // Empty factory and bad options are rejected up front.
  std::vector<ExperimentJob> empty = make_jobs({small_scenario("up", 32.0)}, {{"none", ControllerFactory{}}}, {1});
  EXPECT_THROW(run_experiment(empty), ConfigError);
  ExperimentOptions bad;
  bad.workers = -1;
  EXPECT_THROW(run_experiment(twelve_jobs(), bad), ConfigError);
}

}  // namespace
}  // namespace r2r
