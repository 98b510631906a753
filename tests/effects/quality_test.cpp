// Quality criteria (include/r2r/quality.hpp): the MPPI cost terms and the metrics share one
// definition; hand-computed values.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "r2r/cost.hpp"
#include "r2r/error.hpp"
#include "r2r/quality.hpp"

namespace {

// A batch of 3 samples of a 2-span line (stride 16).
struct Batch {
  std::vector<float> x = std::vector<float>(4 * 16, 0.0f);
  std::vector<float> ref = {30.0f, 40.0f, 0.01f, 0.01f};
  r2r::CostBatch b;
  Batch(std::vector<float> t1, std::vector<float> t2) {
    for (int s = 0; s < 3; ++s) {
      x[s] = t1[static_cast<std::size_t>(s)];
      x[16 + s] = t2[static_cast<std::size_t>(s)];
    }
    b.n = 2;
    b.count = 3;
    b.stride = 16;
    b.x = x.data();
    b.x_ref = ref.data();
  }
};

TEST(Quality, CostTermsAndPerStateDefinitionsAgree) {
  Batch bt({30.2f, 31.0f, 20.0f}, {40.0f, 39.0f, 70.0f});
  r2r::QualitySettings q;
  q.band = r2r::ToleranceBand{{0.5}, false};
  q.t_min = 25.0;
  q.t_max = 60.0;
  float out[3];
  q.criterion = r2r::Criterion::kBand;
  r2r::criterion_cost_term(q)->evaluate(bt.b, out);
  EXPECT_EQ(out[0], 0.0f);
  EXPECT_EQ(out[1], 2.0f);
  EXPECT_EQ(out[2], 2.0f);
  q.criterion = r2r::Criterion::kLimits;
  r2r::criterion_cost_term(q)->evaluate(bt.b, out);
  EXPECT_EQ(out[0], 0.0f);
  EXPECT_EQ(out[1], 0.0f);
  EXPECT_EQ(out[2], 2.0f);  // 20 < 25 (wrinkle) and 70 > 60 (tear)
  for (int s = 0; s < 3; ++s) {
    const double T[2] = {bt.x[static_cast<std::size_t>(s)], bt.x[static_cast<std::size_t>(16 + s)]};
    const double R[2] = {30.0, 40.0};
    const int bc = r2r::band_count(2, T, R, r2r::ToleranceBand{{0.5}, false});
    const int lc = r2r::limit_count(2, T, 25.0, 60.0);
    EXPECT_EQ(bc, s == 0 ? 0 : 2);
    EXPECT_EQ(lc, s == 2 ? 2 : 0);
  }
  q.criterion = r2r::Criterion::kMax;
  q.p = 4;
  q.scale = 2.0;
  const auto term = r2r::criterion_cost_term(q);
  term->evaluate(bt.b, out);
  // sample 1: (1/2)^4 + (1/2)^4 = 0.125; sample 2: 5^4 + 15^4
  EXPECT_NEAR(out[1], 0.125f, 1e-6f);
  EXPECT_NEAR(out[2], 625.0f + 50625.0f, 0.01f);
  const double x[4] = {20.0, 70.0, 0.01, 0.01}, xr[4] = {30.0, 40.0, 0.01, 0.01};
  EXPECT_NEAR(term->evaluate_reference(2, x, xr, nullptr, nullptr, nullptr, 1, false, 0.01), 51250.0, 1e-9);
  EXPECT_EQ(r2r::criterion_cost_term(r2r::QualitySettings{}), nullptr);  // l1: L1Tension of [cost]
}

// The L_p surrogate orders trajectories as their max does once p is large: rollout A has one
// 3 N peak, rollout B a 2 N deviation for 20 steps (sum |e| larger, max smaller).
TEST(Quality, LpSurrogateRanksByTheMax) {
  r2r::MaxDeviationLp p2(2, 1.0), p16(16, 1.0);
  auto horizon_cost = [](const r2r::MaxDeviationLp& t, double peak, int steps) {
    double c = 0.0;
    const double xr[2] = {30.0, 0.01};
    for (int k = 0; k < 25; ++k) {
      const double x[2] = {30.0 + (k < steps ? peak : 0.0), 0.01};
      c += t.evaluate_reference(1, x, xr, nullptr, nullptr, nullptr, 1, false, 0.01);
    }
    return c;
  };
  EXPECT_LT(horizon_cost(p2, 3.0, 1), horizon_cost(p2, 2.0, 20));   // L2 prefers the peak
  EXPECT_GT(horizon_cost(p16, 3.0, 1), horizon_cost(p16, 2.0, 20));  // L16 prefers the lower max
  EXPECT_THROW(r2r::MaxDeviationLp(1, 1.0), r2r::ConfigError);
  EXPECT_THROW(r2r::MaxDeviationLp(8, 0.0), r2r::ConfigError);
}

TEST(Quality, MetricsOfAHandTrajectory) {
  r2r::Trajectory tr;
  tr.n = 2;
  tr.t = {0.0, 0.1, 0.2, 0.3};
  tr.x.setZero(4, 4);
  tr.x_ref.setZero(4, 4);
  tr.x_ref.col(0).setConstant(30.0);
  tr.x_ref.col(1).setConstant(40.0);
  tr.x.col(0) << 35.0, 30.2, 29.0, 30.0;  // row 0 is before the window
  tr.x.col(1) << 40.0, 41.0, 40.0, 62.0;
  r2r::QualitySettings q;
  q.t_min = 29.5;
  q.t_max = 61.0;
  const r2r::QualityMetrics m = r2r::quality_metrics(tr, 0.1, 0.1, q, 0.2);
  EXPECT_EQ(m.rows, 3);
  EXPECT_EQ(m.band_steps, 3);        // (0.1, span 2), (0.2, span 1), (0.3, span 2)
  EXPECT_EQ(m.limit_violations, 2);  // 29 < 29.5, 62 > 61
  EXPECT_DOUBLE_EQ(m.max_deviation, 22.0);
  EXPECT_NEAR(m.l1, (0.2 + 1.0 + 1.0 + 0.0 + 0.0 + 22.0) * 0.1, 1e-12);
  EXPECT_NEAR(m.final_offset, 11.0, 1e-12);  // last 0.2 s: span 2 mean (0 + 22) / 2
  EXPECT_THROW(r2r::quality_metrics(tr, 5.0, 0.1, q), r2r::ConfigError);
  q.band = r2r::ToleranceBand{{-1.0}, false};
  EXPECT_THROW(r2r::quality_metrics(tr, 0.0, 0.1, q), r2r::ConfigError);
}

}  // namespace
