// Issue 8 item 6: a run whose state or torque becomes non-finite is "diverged": its metrics are
// NaN and every span unsettled (the plain formulas, whose comparisons with NaN are all false, used
// to report 0.00 s and 0 %), and the aggregate and the experiment runner count such runs.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>

#include "r2r/experiment.hpp"
#include "r2r/metrics.hpp"

namespace r2r {
namespace {

Scenario small() {
  Scenario sc;
  sc.name = "small";
  sc.line = LineParams::paper(2);
  sc.tension = {Schedule(30.0), Schedule::step(0.05, 30.0, 32.0)};
  sc.dt = 0.01;
  sc.duration = 0.2;
  sc.event_time = 0.05;
  return sc;
}

/// Holds the equilibrium torque, or a huge one from `from_step` on (the plant blows up).
class Torque final : public Controller {
 public:
  Torque(int n, int from_step) : from_(from_step) { out_.u = Eigen::VectorXd::Zero(n); }
  std::string name() const override { return "torque"; }
  int n() const override { return static_cast<int>(out_.u.size()); }
  int horizon() const override { return 1; }
  void reset() override { k_ = 0; }
  const ControlOutput& step(const ControlInput& in) override {
    out_.u = in.reference[0].u_eq;
    if (from_ >= 0 && k_ >= from_) out_.u.setConstant(1e306);
    ++k_;
    return out_;
  }

 private:
  int from_, k_ = 0;
  ControlOutput out_;
};

/// small() in closed loop with Torque(2, from_step).
Trajectory torque_run(int from_step) {
  Torque c(2, from_step);
  return run_closed_loop(small(), c);
}

TEST(Diverged, BlownUpRunHasNanMetricsNotPerfectOnes) {
  const Scenario sc = small();
  const Trajectory tr = torque_run(10);
  ASSERT_FALSE(tr.x.allFinite()) << "the plant was meant to blow up";
  const RunMetrics m = compute_metrics(tr, sc);
  EXPECT_TRUE(m.diverged);
  EXPECT_GT(m.diverged_time, 0.09);  // the torque is applied from t = 0.10 s; the state follows a step later
  EXPECT_LT(m.diverged_time, 0.2);
  EXPECT_TRUE(std::isnan(m.mean_convergence_time));
  EXPECT_TRUE(std::isnan(m.mean_max_deviation_pct));
  EXPECT_TRUE(std::isnan(m.mean_iae));
  EXPECT_EQ(m.unsettled_spans, 2);
  for (const SpanMetrics& s : m.spans) {
    EXPECT_FALSE(s.settled);
    EXPECT_TRUE(std::isnan(s.convergence_time));
    EXPECT_TRUE(std::isnan(s.max_deviation_pct));
  }
}

TEST(Diverged, FiniteRunIsNotDiverged) {
  const Scenario sc = small();
  const RunMetrics m = compute_metrics(torque_run(-1), sc);
  EXPECT_FALSE(m.diverged);
  EXPECT_TRUE(std::isnan(m.diverged_time));
  EXPECT_TRUE(std::isfinite(m.mean_convergence_time));
}

TEST(Diverged, NonFiniteTorqueAloneMarksTheRunDiverged) {
  const Scenario sc = small();
  Trajectory tr = torque_run(-1);
  tr.u(tr.steps() - 1, 1) = std::numeric_limits<double>::quiet_NaN();
  const RunMetrics m = compute_metrics(tr, sc);
  EXPECT_TRUE(m.diverged);
  EXPECT_DOUBLE_EQ(m.diverged_time, tr.t.back());
}

TEST(Diverged, AggregateAndExperimentCountDivergedRuns) {
  const Scenario sc = small();
  std::vector<ControllerSpec> specs = {
      ControllerSpec{"blowup", [](std::uint64_t seed) { return std::make_unique<Torque>(2, seed == 2 ? 5 : -1); }}};
  ExperimentOptions o;
  o.workers = 2;
  const ExperimentResult r = run_experiment(make_jobs({sc}, specs, seed_range(3)), o);
  EXPECT_EQ(r.failed(), 0);
  EXPECT_EQ(r.diverged(), 1);
  ASSERT_NE(r.find("small", "blowup", 2), nullptr);
  EXPECT_TRUE(r.find("small", "blowup", 2)->diverged);
  EXPECT_FALSE(r.find("small", "blowup", 1)->diverged);
  const auto groups = r.groups();
  ASSERT_EQ(groups.size(), 1u);
  EXPECT_EQ(groups[0].diverged, 1);
  EXPECT_EQ(groups[0].stats.diverged_runs, 1);
  EXPECT_EQ(groups[0].stats.runs, 3);
  // The diverged run's NaN makes the aggregate NaN rather than a flattering mean of the others.
  EXPECT_TRUE(std::isnan(groups[0].stats.mean_convergence_time.mean));
  EXPECT_TRUE(std::isnan(groups[0].stats.mean_convergence_time.max));
}

TEST(Diverged, SummarizePropagatesNan) {
  const double v[] = {1.0, std::numeric_limits<double>::quiet_NaN(), 3.0};
  const Stat s = summarize(v);
  EXPECT_EQ(s.n, 3);
  EXPECT_TRUE(std::isnan(s.mean));
  EXPECT_TRUE(std::isnan(s.min));
  EXPECT_TRUE(std::isnan(s.max));
  const double w[] = {1.0, 3.0};
  EXPECT_DOUBLE_EQ(summarize(w).mean, 2.0);
}

}  // namespace
}  // namespace r2r
