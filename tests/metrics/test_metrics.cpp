// Metrics on hand-built trajectories; every expected value is derived by hand beside its assertion.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/metrics.hpp"
#include "metrics/metrics_fixture.hpp"

namespace r2r {
namespace {

using namespace metrics_fixture;  // kDt, kSteps, kEvent, kV, opts(), model2(), on_setpoints()

// Paper Table 2 line (f = 10, R = 0.04): u_eq_i = f v_i / R + R (T_i - T_{i+1}), T_{N+1} = 0.
double u_eq_by_hand(const std::vector<double>& T, int i) {
  const double next = i + 1 < static_cast<int>(T.size()) ? T[static_cast<std::size_t>(i + 1)] : 0.0;
  return 10.0 * kV / 0.04 + 0.04 * (T[static_cast<std::size_t>(i)] - next);
}

// A trajectory sitting exactly on constant references T_ref with equilibrium torques.
Trajectory flat(const std::vector<double>& T_ref) {
  std::vector<double> u;
  for (int i = 0; i < static_cast<int>(T_ref.size()); ++i) u.push_back(u_eq_by_hand(T_ref, i));
  return on_setpoints(T_ref, u);
}

TEST(Metrics, NeverLeavesBandGivesZeroConvergence) {
  Trajectory tr = flat({30.0, 30.0});
  tr.x(8, 0) = 30.4;  // inside the 0.5 N band
  tr.x(9, 0) = 29.5;  // exactly on the edge counts as inside (|e| > band is outside)
  const RunMetrics m = compute_metrics(tr, model2(), opts());
  const SpanMetrics& s = m.spans[0];
  EXPECT_EQ(s.span, 1);
  EXPECT_DOUBLE_EQ(s.convergence_time, 0.0);
  EXPECT_TRUE(s.settled);
  EXPECT_FALSE(s.stepped);
  EXPECT_EQ(s.band_exits, 0);
  EXPECT_DOUBLE_EQ(s.time_outside_band, 0.0);
  EXPECT_NEAR(s.max_deviation_pct, 0.5 / 30.0 * 100.0, 1e-12);  // 1.6667 %
  EXPECT_NEAR(s.iae, (0.4 + 0.5) * kDt, 1e-12);                 // 0.09 N s
  EXPECT_NEAR(s.rms_deviation, std::sqrt((0.16 + 0.25) / 15.0), 1e-12);
  EXPECT_DOUBLE_EQ(m.spans[1].max_deviation_pct, 0.0);
  EXPECT_EQ(m.window_steps, 15);
  EXPECT_EQ(m.unsettled_spans, 0);
}

TEST(Metrics, BandExitsConvergenceAndIaeByHand) {
  Trajectory tr = flat({30.0, 30.0});
  tr.x(2, 0) = 35.0;  // before the event: ignored by every metric
  // After the event (k = 5..19): e = [0, +0.6, +0.7, +0.2, -0.8, +0.1, 0, ...].
  const double e[] = {0.0, 0.6, 0.7, 0.2, -0.8, 0.1};
  for (int j = 0; j < 6; ++j) tr.x(5 + j, 0) = 30.0 + e[j];
  const RunMetrics m = compute_metrics(tr, model2(), opts());
  const SpanMetrics& s = m.spans[0];
  // Outside at k = 6, 7 and 9: two exits (k = 6 and k = 9); last outside k = 9, so the tension is
  // in the band for good from t_10 = 1.0 s: convergence 1.0 - 0.5 = 0.5 s.
  EXPECT_EQ(s.band_exits, 2);
  EXPECT_NEAR(s.convergence_time, 0.5, 1e-12);
  EXPECT_TRUE(s.settled);
  EXPECT_NEAR(s.time_outside_band, 3 * kDt, 1e-12);
  EXPECT_NEAR(s.max_deviation_pct, 0.8 / 30.0 * 100.0, 1e-12);  // 2.6667 %, not the 35 N pre-event
  EXPECT_NEAR(s.max_abs_deviation, 0.8, 1e-12);
  EXPECT_NEAR(s.iae, kDt * (0.6 + 0.7 + 0.2 + 0.8 + 0.1), 1e-12);  // 0.24 N s
  EXPECT_NEAR(s.rms_deviation, std::sqrt((0.36 + 0.49 + 0.04 + 0.64 + 0.01) / 15.0), 1e-12);
  // Averages over the 2 spans (span 2 is perfect).
  EXPECT_NEAR(m.mean_convergence_time, 0.25, 1e-12);
  EXPECT_NEAR(m.mean_max_deviation_pct, 0.8 / 30.0 * 100.0 / 2.0, 1e-12);
  EXPECT_NEAR(m.mean_iae, 0.12, 1e-12);
}

TEST(Metrics, OutsideAtTheEventRowCountsAsAnExit) {
  Trajectory tr = flat({30.0, 30.0});
  tr.x(5, 1) = 31.0;  // outside exactly at the event row, in the band before and after
  const SpanMetrics s = compute_metrics(tr, model2(), opts()).spans[1];
  EXPECT_EQ(s.band_exits, 1);
  EXPECT_NEAR(s.convergence_time, 0.1, 1e-12);  // in the band from t_6 = 0.6 s
}

TEST(Metrics, NeverSettlesReportsTimeToEndAndFlag) {
  Trajectory tr = flat({30.0, 30.0});
  tr.x(19, 1) = 29.0;  // the last row is outside: never settles
  const RunMetrics m = compute_metrics(tr, model2(), opts());
  const SpanMetrics& s = m.spans[1];
  EXPECT_FALSE(s.settled);
  // From the event to the end of the run: t_19 + dt - 0.5 = 1.9 + 0.1 - 0.5 = 1.5 s.
  EXPECT_NEAR(s.convergence_time, 1.5, 1e-12);
  EXPECT_EQ(m.unsettled_spans, 1);
  EXPECT_TRUE(m.spans[0].settled);
}

// Span 2 steps 20 -> 44 N at the event, as span 3 of section 5.2 (Table 3's 0.41 %).
Trajectory stepped_up() {
  Trajectory tr = flat({28.0, 20.0});
  for (int k = 5; k < kSteps; ++k) tr.x_ref(k, 1) = 44.0;
  for (int k = 5; k < kSteps; ++k) tr.x(k, 1) = 44.0;
  tr.x(5, 1) = 20.0;   // the state has not moved yet at the event row: e = -24 N
  tr.x(6, 1) = 35.0;   // rising, e = -9 N (below the new set-point: not overshoot)
  tr.x(7, 1) = 44.18;  // overshoot 0.18 N
  tr.x(8, 1) = 43.9;
  return tr;
}

TEST(Metrics, SteppedSpanDeviationIsOvershootBeyondNewSetPoint) {
  const RunMetrics m = compute_metrics(stepped_up(), model2(), opts());
  const SpanMetrics& s = m.spans[1];
  EXPECT_TRUE(s.stepped);
  EXPECT_NEAR(s.step, 24.0, 1e-12);
  EXPECT_NEAR(s.max_deviation_pct, 0.18 / 44.0 * 100.0, 1e-9);  // 0.409 %, not 24/44 = 54.5 %
  EXPECT_NEAR(s.max_abs_deviation, 24.0, 1e-12);                // the plain rule is kept apart
  // Outside at k = 5 (24 N) and 6 (9 N); inside from k = 7 (0.18 N): 0.7 - 0.5 = 0.2 s.
  EXPECT_NEAR(s.convergence_time, 0.2, 1e-12);
  EXPECT_FALSE(m.spans[0].stepped);
}

TEST(Metrics, SteppedSpanWithoutOvershootHasZeroDeviation) {
  Trajectory tr = stepped_up();
  tr.x(7, 1) = 43.8;  // approaches from below only
  EXPECT_DOUBLE_EQ(compute_metrics(tr, model2(), opts()).spans[1].max_deviation_pct, 0.0);
}

TEST(Metrics, StepDownOvershootIsBelowTheNewSetPoint) {
  Trajectory tr = flat({28.0, 44.0});
  for (int k = 5; k < kSteps; ++k) tr.x_ref(k, 1) = tr.x(k, 1) = 20.0;
  tr.x(5, 1) = 44.0;  // lagging above the new set-point (+24 N): opposite to the step, not counted
  tr.x(6, 1) = 19.7;  // 0.3 N below 20 N: 1.5 %
  tr.x(7, 1) = 20.2;  // above again by 0.2 N: opposite direction, not counted
  const SpanMetrics s = compute_metrics(tr, model2(), opts()).spans[1];
  EXPECT_TRUE(s.stepped);
  EXPECT_NEAR(s.step, -24.0, 1e-12);
  EXPECT_NEAR(s.max_deviation_pct, 0.3 / 20.0 * 100.0, 1e-9);
}

TEST(Metrics, RampedSetPointOvershootCountsOnceTheRampEnds) {
  Trajectory tr = flat({28.0, 20.0});
  // Reference 20 N until k = 5, then 20 -> 30 N linearly until k = 8, then 30 N.
  const double ramp[] = {20.0, 23.3333333333, 26.6666666667, 30.0};
  for (int k = 5; k < kSteps; ++k) tr.x_ref(k, 1) = tr.x(k, 1) = k < 8 ? ramp[k - 5] : 30.0;
  tr.x(7, 1) = tr.x_ref(7, 1) + 0.5;  // ahead of the ramp while it still moves: not overshoot
  tr.x(9, 1) = 30.3;                  // after the ramp: 0.3 / 30 = 1 %
  const SpanMetrics s = compute_metrics(tr, model2(), opts()).spans[1];
  EXPECT_TRUE(s.stepped);
  EXPECT_NEAR(s.max_deviation_pct, 1.0, 1e-9);
}

TEST(Metrics, ControlEffortRelativeToEquilibriumTorque) {
  Trajectory tr = flat({30.0, 30.0});
  // Hand values of the equilibrium torques: u_eq_1 = 2.5 + 0.04 (30 - 30) = 2.5 N m,
  // u_eq_2 = 2.5 + 0.04 * 30 = 3.7 N m (flat() uses the same formula; check it independently).
  EXPECT_NEAR(tr.u(0, 0), 2.5, 1e-12);
  EXPECT_NEAR(tr.u(0, 1), 3.7, 1e-12);
  tr.u(1, 0) += 100.0;  // before the event: ignored
  tr.u(6, 0) += 2.0;    // d = u - u_eq over the window: 0, 2, -3, 0, ...
  tr.u(7, 0) -= 3.0;
  const RunMetrics m = compute_metrics(tr, model2(), opts());
  const SpanMetrics& s = m.spans[0];
  EXPECT_NEAR(s.effort_max, 3.0, 1e-12);
  EXPECT_NEAR(s.effort_rms, std::sqrt((4.0 + 9.0) / 15.0), 1e-12);
  // du over k = 6..19 (14 differences): +2, -5, +3, 0...: sqrt((4 + 25 + 9) / 14).
  EXPECT_NEAR(s.du_rms, std::sqrt(38.0 / 14.0), 1e-12);
  EXPECT_NEAR(m.spans[1].effort_max, 0.0, 1e-12);  // u = u_eq exactly on roller 2
  EXPECT_NEAR(m.effort_max, 3.0, 1e-12);
}

TEST(Metrics, EffortFollowsTheSteppedEquilibrium) {
  // After the step of span 2 to 44 N, u_eq_2 = 2.5 + 0.04 * 44 = 4.26 N m and
  // u_eq_1 = 2.5 + 0.04 (28 - 44) = 1.86 N m. Holding the old torques (2.5 + 0.04 * 8 = 2.82 and
  // 2.5 + 0.04 * 20 = 3.3 N m) is an effort of 0.96 N m on both rollers.
  Trajectory tr = stepped_up();
  const RunMetrics m = compute_metrics(tr, model2(), opts());
  EXPECT_NEAR(m.spans[0].effort_max, 0.96, 1e-9);
  EXPECT_NEAR(m.spans[1].effort_max, 0.96, 1e-9);
  EXPECT_NEAR(m.spans[0].effort_rms, 0.96, 1e-9);
}

TEST(Metrics, ComputeTimePercentilesAndDeadlineMisses) {
  Trajectory tr = flat({30.0, 30.0});
  for (int k = 0; k < kSteps; ++k) tr.compute_time_s[static_cast<std::size_t>(19 - k)] = 0.001 * k;
  tr.status[3] = ControlStatus::kSolverFailed;
  tr.status[12] = ControlStatus::kMaxIterations;
  MetricOptions o = opts();
  o.deadline = 0.0155;
  const ComputeTimeStats c = compute_metrics(tr, model2(), o).compute;
  EXPECT_EQ(c.steps, 20);
  // Sorted times 0, 0.001, ..., 0.019. Median: h = 19 * 0.5 = 9.5 -> 0.0095.
  EXPECT_NEAR(c.median, 0.0095, 1e-15);
  // p99: h = 19 * 0.99 = 18.81 -> 0.018 + 0.81 * 0.001 = 0.01881.
  EXPECT_NEAR(c.p99, 0.01881, 1e-15);
  EXPECT_NEAR(c.max, 0.019, 1e-15);
  EXPECT_NEAR(c.mean, 0.0095, 1e-15);
  EXPECT_EQ(c.deadline_misses, 4);  // 0.016 .. 0.019 > 0.0155
  EXPECT_NEAR(c.miss_fraction, 0.2, 1e-15);
  EXPECT_EQ(c.non_ok_status, 2);
  // Default deadline is dt = 0.1 s: no misses.
  EXPECT_EQ(compute_metrics(tr, model2(), opts()).compute.deadline_misses, 0);
}

TEST(Metrics, PercentileMatchesLinearInterpolation) {
  const std::vector<double> v = {7, 3, 10, 1, 5, 2, 9, 4, 8, 6};  // 1..10 shuffled
  EXPECT_DOUBLE_EQ(percentile(v, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(percentile(v, 1.0), 10.0);
  EXPECT_DOUBLE_EQ(percentile(v, 0.5), 5.5);             // h = 4.5
  EXPECT_NEAR(percentile(v, 0.99), 9.91, 1e-12);          // h = 8.91
  EXPECT_NEAR(percentile(v, 0.25), 3.25, 1e-12);          // h = 2.25
  EXPECT_DOUBLE_EQ(percentile({42.0}, 0.99), 42.0);
  EXPECT_THROW(percentile({}, 0.5), ConfigError);
  EXPECT_THROW(percentile(v, 1.5), ConfigError);
}

TEST(Metrics, ScenarioOverloadUsesEventTimeAndDt) {
  Scenario sc;
  sc.line = LineParams::paper(2);
  sc.dt = kDt;
  sc.event_time = 0.75;  // rows from k = 8 (t = 0.8 >= 0.75)
  Trajectory tr = flat({30.0, 30.0});
  tr.x(7, 0) = 31.0;  // before the window
  tr.x(8, 0) = 30.6;
  const RunMetrics m = compute_metrics(tr, sc);
  EXPECT_DOUBLE_EQ(m.event_time, 0.75);
  EXPECT_EQ(m.window_steps, 12);
  EXPECT_NEAR(m.spans[0].convergence_time, 0.9 - 0.75, 1e-12);
  EXPECT_NEAR(m.spans[0].max_abs_deviation, 0.6, 1e-12);
}

TEST(Metrics, RejectsMalformedInput) {
  Trajectory tr = flat({30.0, 30.0});
  MetricOptions late = opts();
  late.event_time = 5.0;  // after the last row
  EXPECT_THROW(compute_metrics(tr, model2(), late), ConfigError);
  MetricOptions bad_band = opts();
  bad_band.band = ToleranceBand{{-0.5}, false};
  EXPECT_THROW(compute_metrics(tr, model2(), bad_band), ConfigError);
  Trajectory bad_u = tr;
  bad_u.u.resize(kSteps, 3);
  EXPECT_THROW(compute_metrics(bad_u, model2(), opts()), ConfigError);
  const LineModel model3(LineParams::paper(3));
  EXPECT_THROW(compute_metrics(tr, model3, opts()), ConfigError);
  try {
    compute_metrics(tr, model2(), late);
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("metrics.event_time"), std::string::npos) << e.what();
  }
}

TEST(Metrics, SummarizeAndAggregateOverSeeds) {
  const std::vector<double> v = {1.0, 2.0, 3.0, 4.0};
  const Stat s = summarize(v);
  EXPECT_EQ(s.n, 4);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  // Sample std: sqrt((1.5^2 + 0.5^2 + 0.5^2 + 1.5^2) / 3) = sqrt(5 / 3).
  EXPECT_NEAR(s.std, std::sqrt(5.0 / 3.0), 1e-12);
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(summarize(std::vector<double>{3.0}).std, 0.0);

  // Three "seeds": span 1 convergence 0.2, 0.4, 0.9 s (third never settles).
  Trajectory a = flat({30.0, 30.0}), b = a, c = a;
  a.x(6, 0) = 31.0;   // last outside k = 6 -> 0.7 - 0.5 = 0.2 s
  b.x(8, 0) = 31.0;   // 0.9 - 0.5 = 0.4 s
  c.x(19, 0) = 31.0;  // never settles: 1.5 s
  const std::vector<RunMetrics> runs = {compute_metrics(a, model2(), opts()), compute_metrics(b, model2(), opts()),
                                        compute_metrics(c, model2(), opts())};
  const RunMetricsStats g = aggregate(runs);
  EXPECT_EQ(g.runs, 3);
  ASSERT_EQ(g.spans.size(), 2u);
  EXPECT_NEAR(g.spans[0].convergence_time.mean, (0.2 + 0.4 + 1.5) / 3.0, 1e-12);
  EXPECT_NEAR(g.spans[0].convergence_time.min, 0.2, 1e-12);
  EXPECT_NEAR(g.spans[0].convergence_time.max, 1.5, 1e-12);
  EXPECT_EQ(g.spans[0].unsettled_runs, 1);
  EXPECT_EQ(g.unsettled_spans, 1);
  // Each run's span average is half its span-1 value (span 2 is perfect).
  EXPECT_NEAR(g.mean_convergence_time.mean, (0.1 + 0.2 + 0.75) / 3.0, 1e-12);
  EXPECT_NEAR(g.spans[0].max_deviation_pct.mean, 100.0 / 30.0, 1e-12);  // 1 N of 30 N in every run
  EXPECT_NEAR(g.spans[0].max_deviation_pct.std, 0.0, 1e-12);
  EXPECT_THROW(aggregate(std::vector<RunMetrics>{}), ConfigError);
  std::vector<RunMetrics> mixed = runs;
  mixed[1].spans.pop_back();
  EXPECT_THROW(aggregate(mixed), ConfigError);
}

TEST(Metrics, ReductionPercent) {
  EXPECT_NEAR(reduction_pct(0.18, 0.56), 100.0 * (1.0 - 0.18 / 0.56), 1e-12);  // paper: 67.9 %
  EXPECT_TRUE(std::isnan(reduction_pct(1.0, 0.0)));
}

}  // namespace
}  // namespace r2r
