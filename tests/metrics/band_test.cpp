// The tolerance band per span, in N or % of the set-point (include/r2r/band.hpp): one definition
// for the metrics, the band criterion and its MPPI term; read from [quality] and from --band.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "config_error.hpp"
#include "metrics/metrics_fixture.hpp"
#include "r2r/band.hpp"
#include "r2r/cost.hpp"
#include "r2r/error.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/metrics.hpp"
#include "r2r/quality.hpp"

namespace {
using namespace r2r;

const auto& error_of = r2r_test::config_error_of;

TEST(Band, HalfWidthInNewtonsPerSpanAndInPercent) {
  const ToleranceBand one{{0.5}, false};
  EXPECT_DOUBLE_EQ(one.half_width(0, 30.0), 0.5);
  EXPECT_DOUBLE_EQ(one.half_width(4, 80.0), 0.5);
  const ToleranceBand per{{0.5, 1.0, 2.0}, false};
  EXPECT_DOUBLE_EQ(per.half_width(2, 30.0), 2.0);
  const ToleranceBand pct{{2.0}, true};
  EXPECT_DOUBLE_EQ(pct.half_width(0, 30.0), 0.6);
  EXPECT_DOUBLE_EQ(pct.half_width(1, -50.0), 1.0);  // |T_ref|
  EXPECT_TRUE(pct.outside(0, 0.61, 30.0));
  EXPECT_FALSE(pct.outside(0, -0.6, 30.0));  // on the edge is inside
  EXPECT_TRUE(one.uniform_newtons());
  EXPECT_FALSE(per.uniform_newtons());
  EXPECT_FALSE(pct.uniform_newtons());
  EXPECT_EQ(one.text(), "+/-0.5 N");
  EXPECT_EQ(pct.text(), "+/-2 % of T_ref");
  EXPECT_EQ(per.text(), "+/-[0.5, 1, 2] N");
}

TEST(Band, ParsesTheFlagFormsAndRefusesTheRest) {
  EXPECT_EQ(parse_band("0.5", "--band").width, std::vector<double>({0.5}));
  const ToleranceBand p = parse_band("1,2,3%", "--band");
  EXPECT_EQ(p.width, std::vector<double>({1, 2, 3}));
  EXPECT_TRUE(p.percent);
  for (const char* bad : {"", "%", "abc", "0.5,,1", "1,", "-1", "nan", "150%", "0.5N"})
    EXPECT_NE(error_of([&] { (void)parse_band(bad, "--band"); }).find("--band"), std::string::npos) << bad;
  EXPECT_NE(error_of([] { ToleranceBand{{1, 2}, false}.validate("quality.band", 3); }).find("1 or N = 3"),
            std::string::npos);
  EXPECT_NE(error_of([] { ToleranceBand{{}, false}.validate("quality.band", 3); }).find("quality.band"), std::string::npos);
}

// Two spans at 30 and 60 N; span 1 off by 0.8 N and span 2 by 1.0 N for 3 rows after the event.
Trajectory two_spans() {
  Trajectory tr = metrics_fixture::on_setpoints({30.0, 60.0}, {0.0, 0.0}, 20, 0.1, 0.01);
  for (int k = 6; k < 9; ++k) {
    tr.x(k, 0) += 0.8;
    tr.x(k, 1) -= 1.0;
  }
  return tr;
}

TEST(Band, MetricsUseTheWidthOfEachSpan) {
  const LineModel model(LineParams::paper(2));
  MetricOptions o;
  o.event_time = 0.5;
  const Trajectory tr = two_spans();
  // Default: +/-0.5 N, both spans outside for 3 rows, back in at t = 0.9 s.
  RunMetrics m = compute_metrics(tr, model, o);
  EXPECT_NEAR(m.spans[0].time_outside_band, 0.3, 1e-12);
  EXPECT_NEAR(m.spans[1].convergence_time, 0.4, 1e-12);
  EXPECT_DOUBLE_EQ(m.band, 0.5);
  // Per span [1, 0.5] N: span 1 never leaves, span 2 does.
  o.band = ToleranceBand{{1.0, 0.5}, false};
  m = compute_metrics(tr, model, o);
  EXPECT_DOUBLE_EQ(m.spans[0].time_outside_band, 0.0);
  EXPECT_DOUBLE_EQ(m.spans[0].convergence_time, 0.0);
  EXPECT_NEAR(m.spans[1].time_outside_band, 0.3, 1e-12);
  EXPECT_TRUE(std::isnan(m.band));
  EXPECT_EQ(m.band_text, "+/-[1, 0.5] N");
  // 2 % of the set-point: 0.6 N on span 1 (0.8 outside), 1.2 N on span 2 (1.0 inside).
  o.band = ToleranceBand{{2.0}, true};
  m = compute_metrics(tr, model, o);
  EXPECT_NEAR(m.spans[0].time_outside_band, 0.3, 1e-12);
  EXPECT_DOUBLE_EQ(m.spans[1].time_outside_band, 0.0);
  // A per-span band of the wrong size names the field.
  o.band = ToleranceBand{{1.0, 0.5, 0.5}, false};
  EXPECT_NE(error_of([&] { (void)compute_metrics(tr, model, o); }).find("metrics.band"), std::string::npos);
}

TEST(Band, TheCriterionAndItsMppiTermUseTheSameWidths) {
  const ToleranceBand pct{{2.0}, true};
  const double T[] = {30.8, 59.0}, R[] = {30.0, 60.0};
  EXPECT_EQ(band_count(2, T, R, pct), 1);  // 0.8 > 0.6; 1.0 < 1.2
  EXPECT_EQ(band_count(2, T, R, ToleranceBand{{0.5}, false}), 2);
  // The MPPI term: float path and double reference agree with the metric's count and excess.
  std::vector<float> x(4 * 16, 0.0f), ref = {30.0f, 60.0f, 0.01f, 0.01f};
  x[0] = 30.8f;
  x[16] = 59.0f;
  CostBatch b;
  b.n = 2;
  b.count = 1;
  b.stride = 16;
  b.x = x.data();
  b.x_ref = ref.data();
  float out = -1.0f;
  TensionBand(pct, true).evaluate(b, &out);
  EXPECT_FLOAT_EQ(out, 1.0f);
  TensionBand(pct, false).evaluate(b, &out);
  EXPECT_NEAR(out, 0.2, 1e-5);  // (0.8 - 0.6) + 0
  const double xd[] = {30.8, 59.0, 0.01, 0.01}, rd[] = {30.0, 60.0, 0.01, 0.01};
  EXPECT_NEAR(TensionBand(pct, false).evaluate_reference(2, xd, rd, nullptr, nullptr, nullptr, 1, false, 0.01), 0.2, 1e-12);
  // Three widths on a 2-span batch: refused, naming the field.
  EXPECT_NE(error_of([&] { TensionBand(ToleranceBand{{1, 2, 3}, false}).evaluate(b, &out); }).find("cost.band"),
            std::string::npos);
}

std::string scenario_with(const std::string& quality) {
  return "[line]\nn = 3\n[reference]\ntension = [30.0, 40.0, 50.0]\nv0 = 0.01\n[quality]\n" + quality;
}

TEST(Band, QualitySectionSetsTheScenariosBand) {
  EXPECT_EQ(io::parse_scenario(scenario_with("criterion = \"l1\"\n"), "a.toml").scenario.band.text(), "+/-0.5 N");
  EXPECT_EQ(io::parse_scenario(scenario_with("band = 1.5\n"), "a.toml").scenario.band.text(), "+/-1.5 N");
  EXPECT_EQ(io::parse_scenario(scenario_with("band = [0.5, 1, 2]\n"), "a.toml").scenario.band.text(), "+/-[0.5, 1, 2] N");
  const io::ScenarioFile f = io::parse_scenario(scenario_with("band = 2\nband_unit = \"%\"\n"), "a.toml");
  EXPECT_TRUE(f.scenario.band.percent);
  EXPECT_DOUBLE_EQ(f.scenario.band.half_width(2, 50.0), 1.0);
  // Errors name the file, the key and the rule.
  const std::string e1 = error_of([] { (void)io::parse_scenario(scenario_with("band = [1, 2]\n"), "b.toml"); });
  EXPECT_NE(e1.find("b.toml"), std::string::npos) << e1;
  EXPECT_NE(e1.find("band"), std::string::npos) << e1;
  const std::string e2 = error_of([] { (void)io::parse_scenario(scenario_with("band = 150\nband_unit = \"%\"\n"), "c.toml"); });
  EXPECT_NE(e2.find("c.toml"), std::string::npos) << e2;
  EXPECT_NE(e2.find("<= 100"), std::string::npos) << e2;
  const std::string e3 = error_of([] { (void)io::parse_scenario(scenario_with("band_unit = \"mm\"\n"), "d.toml"); });
  EXPECT_NE(e3.find("band_unit"), std::string::npos) << e3;
  // The scenario's band reaches the metrics computed with it.
  const Scenario& sc = f.scenario;
  Trajectory tr = metrics_fixture::on_setpoints({30.0, 40.0, 50.0}, {0.0, 0.0, 0.0}, 10, sc.dt, 0.01);
  for (int k = 0; k < tr.steps(); ++k)
    for (int i = 0; i < 3; ++i) tr.x(k, i) += 0.7;  // outside 2 % of 30 N (0.6), inside 2 % of 40 and 50 N
  MetricOptions o;
  o.event_time = 0.0;
  const RunMetrics m = compute_metrics(tr, sc, o);
  EXPECT_FALSE(m.spans[0].settled);
  EXPECT_TRUE(m.spans[1].settled);
  EXPECT_TRUE(m.spans[2].settled);
}

}  // namespace
