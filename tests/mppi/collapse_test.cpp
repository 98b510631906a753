// MPPI weight collapse (detection, the flag in the diagnostics and the status, the opt-in
// ess_temperature remedy) and the eq.-8-consistent r_follows_temperature option, on the fast
// controller and the oracle.
#include <gtest/gtest.h>

#include <cmath>

#include "mppi_test_util.hpp"
#include "r2r/cost.hpp"
#include "r2r/error.hpp"
#include "r2r/mppi.hpp"

namespace r2r {
namespace {

using test::constant_reference;
using test::eq_point;

struct Case {
  LineModel model{LineParams::paper(6)};
  double dt = 0.01;
  ReferencePoint ref;
  Eigen::VectorXd x;
  std::vector<ReferencePoint> refs;
  ControlInput in;
  explicit Case(int h = 6) {
    ref = eq_point(model, test::paper_tensions(), 0.01);
    x = Eigen::VectorXd(12);
    x.head(6) = ref.T;
    x.tail(6) = ref.v;
    x[2] += 3.0;
    refs = constant_reference(ref, h);
    in.x = &x;
    in.reference = refs;
  }
  CostSpec cost() const { return CostSpec::quadratic_l1(bryson_q(6, 30.0, 3e5, 0.01, 1.0), 3e5 / 900.0); }
};

MppiSettings collapsing_settings() {
  MppiSettings s;
  s.samples = 500;
  s.horizon = 5;  // H = 6
  s.lambda = 1e-6;  // the cost spread is ~1e3: one sample takes all the weight
  s.collapse_steps = 3;
  return s;
}

TEST(MppiCollapse, DetectedAfterConsecutiveLowEssStepsAndReportedInTheStatus) {
  Case c;
  const MppiSettings s = collapsing_settings();
  MppiController fast(c.model, c.dt, s, c.cost());
  MppiReferenceController oracle(c.model, c.dt, s, c.cost());
  for (int step = 1; step <= 5; ++step) {
    const ControlStatus sf = fast.step(c.in).status, sr = oracle.step(c.in).status;
    for (const MppiDiagnostics* d : {&fast.last_diagnostics(), &oracle.last_diagnostics()}) {
      EXPECT_LT(d->ess, s.collapse_ess) << step;
      EXPECT_EQ(d->low_ess_run, step);
      EXPECT_EQ(d->collapsed, step >= 3) << step;
      EXPECT_EQ(d->collapsed_steps, std::max(0, step - 2));
      EXPECT_FALSE(d->remedy_active);  // on_collapse = none: report only
    }
    EXPECT_EQ(sf, step >= 3 ? ControlStatus::kWeightCollapse : ControlStatus::kOk) << step;
    EXPECT_EQ(sr, sf);
  }
  EXPECT_STREQ(to_string(ControlStatus::kWeightCollapse), "weight_collapse");
  fast.reset();
  EXPECT_EQ(fast.last_diagnostics().collapsed_steps, 0);
  EXPECT_EQ(fast.last_diagnostics().low_ess_run, 0);
}

TEST(MppiCollapse, HealthyWeightsNeverCollapse) {
  Case c;
  MppiSettings s;
  s.samples = 500;
  s.horizon = 5;  // H = 6
  s.target_ess = 50;
  s.collapse_steps = 1;
  MppiController fast(c.model, c.dt, s, c.cost());
  for (int step = 0; step < 4; ++step) {
    EXPECT_EQ(fast.step(c.in).status, ControlStatus::kOk);
    EXPECT_FALSE(fast.last_diagnostics().collapsed);
    EXPECT_EQ(fast.last_diagnostics().low_ess_run, 0);
  }
}

TEST(MppiCollapse, EssTemperatureRemedyRaisesTheEssWhileCollapsed) {
  Case c;
  MppiSettings s = collapsing_settings();
  s.on_collapse = CollapseRemedy::kEssTemperature;
  s.collapse_target_ess = 40;
  MppiController fast(c.model, c.dt, s, c.cost());
  MppiReferenceController oracle(c.model, c.dt, s, c.cost());
  for (int step = 1; step <= 6; ++step) {
    fast.set_nominal(oracle.nominal());
    fast.step(c.in);
    oracle.step(c.in);
    const MppiDiagnostics& df = fast.last_diagnostics();
    const MppiDiagnostics& dr = oracle.last_diagnostics();
    // Steps 1-3 collapse (the flag rises at 3); from step 4 on the weights use the ESS
    // temperature while the ESS at lambda stays low, so the flag stays up.
    EXPECT_EQ(df.remedy_active, step >= 4) << step;
    EXPECT_EQ(dr.remedy_active, df.remedy_active) << step;
    EXPECT_EQ(df.collapsed, step >= 3) << step;
    EXPECT_EQ(dr.collapsed, df.collapsed) << step;
    if (step >= 4) {
      EXPECT_NEAR(df.ess, 40.0, 0.02 * 40.0) << step;
      EXPECT_NEAR(dr.ess, 40.0, 0.01 * 40.0) << step;
      EXPECT_GT(df.temperature, 1e3 * s.lambda);
      EXPECT_NEAR(df.temperature, dr.temperature, 0.02 * dr.temperature);
    }
  }
}

TEST(MppiCollapse, SettingsAreValidated) {
  Case c;
  auto build = [&](auto edit) {
    MppiSettings s;
    s.samples = 100;
    edit(s);
    MppiController m(c.model, c.dt, s, c.cost());
  };
  EXPECT_THROW(build([](MppiSettings& s) { s.collapse_ess = 0.5; }), ConfigError);
  EXPECT_THROW(build([](MppiSettings& s) { s.collapse_steps = 0; }), ConfigError);
  EXPECT_THROW(build([](MppiSettings& s) {
                 s.on_collapse = CollapseRemedy::kEssTemperature;
                 s.collapse_target_ess = 101;
               }),
               ConfigError);
  EXPECT_THROW(build([](MppiSettings& s) {
                 s.on_collapse = CollapseRemedy::kEssTemperature;
                 s.target_ess = 10;
               }),
               ConfigError);
  EXPECT_THROW(build([](MppiSettings& s) { s.r_follows_temperature = true; }), ConfigError);  // needs target_ess
  EXPECT_NO_THROW(build([](MppiSettings& s) {
    s.r_follows_temperature = true;
    s.target_ess = 10;
  }));
}

// ---- r_follows_temperature ----

// With R following the temperature T of the ESS search, the step is plain MPPI with lambda = T
// (eq. 8: R = lambda G^T (B B^T)^-1 G; the noise does not depend on lambda): same costs, same
// update. The oracle is checked against a second oracle run at lambda = T, the fast controller
// against the oracle.
TEST(MppiRFollowsTemperature, StepEqualsPlainMppiAtTheFoundTemperature) {
  Case c;
  MppiSettings s;
  s.samples = 400;
  s.horizon = 5;  // H = 6
  s.target_ess = 30;
  s.r_follows_temperature = true;
  MppiReferenceController oracle(c.model, c.dt, s, c.cost());
  MppiController fast(c.model, c.dt, s, c.cost());
  Eigen::MatrixXd nom = Eigen::MatrixXd::Constant(5, 6, 0.4);  // a nonzero u_bar: R enters linearly too
  oracle.set_nominal(nom);
  fast.set_nominal(nom);
  const Eigen::VectorXd ur = oracle.step(c.in).u, uf = fast.step(c.in).u;
  const MppiDiagnostics& dr = oracle.last_diagnostics();
  const double t = dr.temperature;
  EXPECT_NEAR(dr.ess, 30.0, 30.0 * 1e-3);
  EXPECT_NEAR(dr.r_factor, t / s.lambda, 1e-12 * t);
  ASSERT_GT(t, 2.0 * s.lambda);  // the case is one where it matters

  MppiSettings p = s;
  p.target_ess = 0.0;
  p.r_follows_temperature = false;
  p.lambda = t;
  MppiReferenceController plain(c.model, c.dt, p, c.cost());
  plain.set_nominal(nom);
  const Eigen::VectorXd up = plain.step(c.in).u;
  for (int k = 0; k < s.samples; ++k)
    ASSERT_NEAR(oracle.last_costs()[static_cast<std::size_t>(k)], plain.last_costs()[static_cast<std::size_t>(k)],
                1e-9 * std::abs(plain.last_costs()[static_cast<std::size_t>(k)]))
        << k;
  EXPECT_LT((ur - up).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_NEAR(dr.ess, plain.last_diagnostics().ess, 1e-6 * dr.ess);

  // Fast against the oracle (float vs double).
  const MppiDiagnostics& df = fast.last_diagnostics();
  EXPECT_NEAR(df.temperature, t, 0.02 * t);
  EXPECT_NEAR(df.ess, 30.0, 0.6);
  for (int k = 0; k < s.samples; ++k)
    ASSERT_NEAR(fast.last_costs()[static_cast<std::size_t>(k)], oracle.last_costs()[static_cast<std::size_t>(k)],
                2e-3 * std::abs(oracle.last_costs()[static_cast<std::size_t>(k)]) + 1e-3)
        << k;
  for (int r = 0; r < 6; ++r) EXPECT_NEAR(uf[r], ur[r], 5e-3 * (1.0 + std::abs(ur[r]))) << r;

  // Off (the default): R stays at lambda, and the costs differ from the R-following ones.
  MppiSettings off = s;
  off.r_follows_temperature = false;
  MppiReferenceController weights_only(c.model, c.dt, off, c.cost());
  weights_only.set_nominal(nom);
  weights_only.step(c.in);
  EXPECT_EQ(weights_only.last_diagnostics().r_factor, 1.0);
  double max_rel = 0.0;
  for (int k = 0; k < s.samples; ++k)
    max_rel = std::max(max_rel, std::abs(weights_only.last_costs()[static_cast<std::size_t>(k)] -
                                         oracle.last_costs()[static_cast<std::size_t>(k)]) /
                                    std::abs(oracle.last_costs()[static_cast<std::size_t>(k)]));
  EXPECT_GT(max_rel, 1e-3);
}

}  // namespace
}  // namespace r2r
