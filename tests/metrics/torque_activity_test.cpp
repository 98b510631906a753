// Torque activity metrics (docs/metrics.md "Torque activity"): total variation, the largest change
// within one period and the steps at the torque limit, on hand-built torques; every expected value
// is derived by hand beside its assertion. Also: the experiment runner counts against the
// controller's own limits, and the line-level max |e| equals the quality criterion's.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/experiment.hpp"
#include "r2r/metrics.hpp"
#include "r2r/quality.hpp"
#include "metrics/metrics_fixture.hpp"

namespace r2r {
namespace {

using namespace metrics_fixture;  // kDt, kSteps, kEvent, kV, opts(), model2(), on_setpoints()

// Two spans of the paper line at T_ref = 30 N: u_eq = f v / R + R (T_i - T_{i+1}) = 2.5 and 3.7 N m.
Trajectory flat2() { return on_setpoints({30.0, 30.0}, {2.5, 3.7}); }

// Roller 1: 10 N m at rows 2-3 (before the event: ignored), then 4.5, 3.5 at rows 5, 6 and back to
// 2.5 from row 7. Changes in the window (k = 5..19, each from row k - 1): +2 (row 5, the reaction
// to the event counts), -1 (row 6), -1 (row 7), 0 afterwards.
Trajectory pulsed() {
  Trajectory tr = flat2();
  tr.u(2, 0) = tr.u(3, 0) = 10.0;
  tr.u(5, 0) = 4.5;
  tr.u(6, 0) = 3.5;
  return tr;
}

TEST(TorqueActivity, TotalVariationAndLargestChangeByHand) {
  const RunMetrics m = compute_metrics(pulsed(), model2(), opts());
  EXPECT_NEAR(m.spans[0].torque_tv, 2.0 + 1.0 + 1.0, 1e-12);  // 4 N m
  EXPECT_NEAR(m.spans[0].du_max, 2.0, 1e-12);
  EXPECT_DOUBLE_EQ(m.spans[1].torque_tv, 0.0);
  EXPECT_DOUBLE_EQ(m.spans[1].du_max, 0.0);
  EXPECT_NEAR(m.mean_torque_tv, (4.0 + 0.0) / 2.0, 1e-12);  // mean over rollers
  EXPECT_NEAR(m.du_max, 2.0, 1e-12);                         // max over rollers
  // No limits given: nothing counts as at the limit.
  EXPECT_EQ(m.spans[0].torque_limit_steps, 0);
  EXPECT_EQ(m.torque_limit_steps, 0);
}

TEST(TorqueActivity, EventAtTheFirstRowHasNoChangeBeforeIt) {
  Trajectory tr = flat2();
  tr.u(0, 0) = 7.5;  // row 0 has no predecessor; row 1 changes by -5
  MetricOptions o;
  o.event_time = 0.0;
  const RunMetrics m = compute_metrics(tr, model2(), o);
  EXPECT_NEAR(m.spans[0].torque_tv, 5.0, 1e-12);
  EXPECT_NEAR(m.spans[0].du_max, 5.0, 1e-12);
}

TEST(TorqueActivity, StepsAtTheLimitCountAtOrBeyondPerRoller) {
  MetricOptions o = opts();
  o.torque_limits = {{-50.0}, {4.5}};  // one entry for every roller: roller 1 reaches 4.5 at row 5
  RunMetrics m = compute_metrics(pulsed(), model2(), o);
  EXPECT_EQ(m.spans[0].torque_limit_steps, 1);
  EXPECT_EQ(m.spans[1].torque_limit_steps, 0);
  EXPECT_EQ(m.torque_limit_steps, 1);
  // Rows 2-3 (10 N m, beyond 4.5) are before the event and do not count.
  o.torque_limits = {{-50.0, -50.0}, {4.0, 3.7}};  // per roller: beyond a limit counts too;
  m = compute_metrics(pulsed(), model2(), o);      // roller 2 sits at 3.7 on all 15 window rows
  EXPECT_EQ(m.spans[0].torque_limit_steps, 1);      // row 5 (4.5 > 4.0); row 6 (3.5) does not
  EXPECT_EQ(m.spans[1].torque_limit_steps, 15);
  EXPECT_EQ(m.torque_limit_steps, 16);              // roller-steps, summed over rollers
  o.torque_limits = {{2.5}, {}};                    // the lower limit alone: roller 1 at 2.5 on rows 7..19
  m = compute_metrics(pulsed(), model2(), o);
  EXPECT_EQ(m.spans[0].torque_limit_steps, 13);
  EXPECT_EQ(m.spans[1].torque_limit_steps, 0);
}

TEST(TorqueActivity, BadLimitsNameTheField) {
  MetricOptions o = opts();
  o.torque_limits = {{-50.0, -50.0, -50.0}, {50.0}};
  try {
    (void)compute_metrics(pulsed(), model2(), o);
    FAIL() << "3 lower limits on a 2-roller line were accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("metrics.torque_limits.lo"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("0, 1 or N = 2"), std::string::npos) << e.what();
  }
  o.torque_limits = {{}, {std::numeric_limits<double>::quiet_NaN()}};
  EXPECT_THROW((void)compute_metrics(pulsed(), model2(), o), ConfigError);
}

TEST(TorqueActivity, DivergedRunHasNanActivityAndAggregatesOverSeeds) {
  Trajectory bad = pulsed();
  bad.x(12, 1) = std::numeric_limits<double>::quiet_NaN();
  const RunMetrics d = compute_metrics(bad, model2(), opts());
  EXPECT_TRUE(std::isnan(d.spans[0].torque_tv));
  EXPECT_TRUE(std::isnan(d.du_max));
  EXPECT_TRUE(std::isnan(d.mean_torque_tv));
  // Two good runs: roller 1's TV 4 and 0 (flat) -> mean 2, std sqrt(((4-2)^2 + (0-2)^2) / 1) = 2.83.
  const std::vector<RunMetrics> runs = {compute_metrics(pulsed(), model2(), opts()),
                                        compute_metrics(flat2(), model2(), opts())};
  const RunMetricsStats a = aggregate(std::span<const RunMetrics>(runs));
  EXPECT_NEAR(a.spans[0].torque_tv.mean, 2.0, 1e-12);
  EXPECT_NEAR(a.spans[0].torque_tv.std, std::sqrt(8.0), 1e-12);
  EXPECT_NEAR(a.du_max.max, 2.0, 1e-12);
  EXPECT_NEAR(a.mean_torque_tv.mean, 1.0, 1e-12);
}

TEST(TorqueActivity, LineMaxAbsDeviationIsTheMaxCriterion) {
  Trajectory tr = flat2();
  tr.x(3, 0) = 40.0;  // before the event: ignored by both
  tr.x(8, 0) = 30.6;  // +0.6 N on span 1
  tr.x(9, 1) = 28.9;  // -1.1 N on span 2: the line's max
  const RunMetrics m = compute_metrics(tr, model2(), opts());
  EXPECT_NEAR(m.spans[0].max_abs_deviation, 0.6, 1e-12);
  EXPECT_NEAR(m.max_abs_deviation, 1.1, 1e-12);
  QualitySettings q;
  EXPECT_DOUBLE_EQ(m.max_abs_deviation, quality_metrics(tr, kEvent, kDt, q).max_deviation);
}

// A controller that holds roller 1 at 5 N m, the upper limit it reports for roller 1 (roller 2 at its
// u_eq, far from its limits): the runner must count against the controller's own limits.
class AtLimit final : public Controller {
 public:
  std::string name() const override { return "at-limit"; }
  int n() const override { return 2; }  // the test's two-span line
  int horizon() const override { return 1; }
  void reset() override {}
  const ControlOutput& step(const ControlInput& in) override {
    out_.u = in.reference[0].u_eq;
    out_.u[0] = 5.0;
    return out_;
  }
  TorqueBounds torque_limits() const override { return {{-50.0}, {5.0, 50.0}}; }

 private:
  ControlOutput out_;
};

TEST(TorqueActivity, ExperimentRunnerCountsAgainstTheControllersLimits) {
  Scenario sc;
  sc.name = "hold";
  sc.line = LineParams::paper(2);
  sc.tension = {Schedule(30.0), Schedule(30.0)};
  sc.v0 = Schedule(0.01);
  sc.dt = 0.01;
  sc.duration = 0.2;  // 20 rows
  sc.event_time = 0.05;  // window: rows 5..19
  sc.plant.noise = false;
  const std::vector<ExperimentJob> jobs =
      make_jobs({sc}, {ControllerSpec{"at-limit", [] { return std::make_unique<AtLimit>(); }}}, seed_range(1));
  const ExperimentResult res = run_experiment(jobs, {});
  ASSERT_EQ(res.runs.size(), 1u);
  ASSERT_TRUE(res.runs[0].ok) << res.runs[0].error;
  EXPECT_EQ(res.runs[0].metrics.spans[0].torque_limit_steps, 15);
  EXPECT_EQ(res.runs[0].metrics.spans[1].torque_limit_steps, 0);
  EXPECT_EQ(res.runs[0].metrics.torque_limit_steps, 15);
}

}  // namespace
}  // namespace r2r
