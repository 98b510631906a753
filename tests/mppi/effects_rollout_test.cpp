// MPPI rollouts with the line effects (issue 19): the fast float rollout against the double oracle
// (which rolls out the plant's own EffectsPlant equations) on the same noise, per effect and all
// together; the explicit-Euler sub-step rule of the backlash shaft.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "mppi_test_util.hpp"
#include "r2r/cost.hpp"
#include "r2r/effects_model.hpp"
#include "r2r/error.hpp"
#include "r2r/mppi.hpp"

namespace r2r {
namespace {

using test::constant_reference;
using test::eq_point;

struct FxVariant {
  const char* name;
  bool slack, lag, rewind, backlash;
};

LineEffects make_effects(const FxVariant& v) {
  LineEffects fx;
  fx.slack.enabled = v.slack;
  if (v.lag) fx.drive.lag = {0.02};
  if (v.rewind) {
    fx.rewind.enabled = true;
    fx.rewind.thickness = 0.7e-3;
    fx.rewind.width = 0.0171;
    fx.rewind.radius = 0.06;
  }
  if (v.backlash) {
    fx.backlash.rollers = {3, 4};
    fx.backlash.gap = 0.005;
  }
  return fx;
}

class MppiEffectsFastVsOracle : public ::testing::TestWithParam<FxVariant> {};

// The stated float tolerance: each S_k within 2e-4 relative (+1e-4) of the oracle's, the emitted
// torque within 5e-3 (1 + |u|) N m, over three steps from the oracle's nominal.
TEST_P(MppiEffectsFastVsOracle, SameNoiseSameResult) {
  const FxVariant v = GetParam();
  const LineModel model(LineParams::paper(6));
  const double dt = 0.01;
  const ReferencePoint ref = eq_point(model, test::paper_tensions(), 0.01);
  Eigen::VectorXd x(12);
  x.head(6) = ref.T;
  x.tail(6) = ref.v;
  x[2] = v.slack ? 0.4 : x[2] + 3.0;  // span 3 nearly slack (it goes slack inside the rollouts)
  x[7] -= 2e-4;
  x[8] -= v.slack ? 1e-3 : 0.0;
  MppiSettings s;
  s.samples = 300;
  s.horizon = 5;  // H = 6
  s.seed = 7;
  s.effects = make_effects(v);
  s.model_substeps = effects_min_substeps(s.effects, dt);
  ASSERT_TRUE(rollout_effects_any(s.effects));
  const Eigen::VectorXd q = bryson_q(6, 30.0, 3e5, 0.01, 1.0);
  MppiController fast(model, dt, s, CostSpec::quadratic_l1(q, q[0]));
  MppiReferenceController oracle(model, dt, s, CostSpec::quadratic_l1(q, q[0]));
  const auto refs = constant_reference(ref, mppi_steps(s));
  ControlInput in;
  in.x = &x;
  in.reference = refs;
  in.rewind_radius = v.rewind ? 0.06 : 0.0;
  double worst = 0.0;
  ASSERT_NO_FATAL_FAILURE(test::expect_fast_matches_oracle(fast, oracle, in, v.name, &worst));
  ASSERT_EQ(fast.last_costs().size(), static_cast<std::size_t>(s.samples));
  RecordProperty("worst_relative_cost_error", std::to_string(worst));
}

INSTANTIATE_TEST_SUITE_P(Effects, MppiEffectsFastVsOracle,
                         ::testing::Values(FxVariant{"slack", true, false, false, false},
                                           FxVariant{"lag", false, true, false, false},
                                           FxVariant{"rewind", false, false, true, false},
                                           FxVariant{"backlash", false, false, false, true},
                                           FxVariant{"all", true, true, true, true}),
                         [](const auto& p) { return std::string(p.param.name); });

// The effects change the rollouts: the same problem without them gives other costs (the test
// above would also pass if both sides ignored the effects).
TEST(MppiEffects, EffectsChangeTheCosts) {
  const LineModel model(LineParams::paper(6));
  const ReferencePoint ref = eq_point(model, test::paper_tensions(), 0.01);
  Eigen::VectorXd x(12);
  x.head(6) = ref.T;
  x.tail(6) = ref.v;
  x[2] += 3.0;
  const Eigen::VectorXd q = bryson_q(6, 30.0, 3e5, 0.01, 1.0);
  const auto refs = constant_reference(ref, 6);
  ControlInput in;
  in.x = &x;
  in.reference = refs;
  in.rewind_radius = 0.06;
  MppiSettings plain;
  plain.samples = 64;
  plain.horizon = 5;  // H = 6
  for (const FxVariant& v : {FxVariant{"lag", false, true, false, false}, FxVariant{"rewind", false, false, true, false},
                             FxVariant{"backlash", false, false, false, true}}) {
    MppiSettings s = plain;
    s.effects = make_effects(v);
    s.model_substeps = effects_min_substeps(s.effects, 0.01);
    MppiSettings p2 = plain;
    p2.model_substeps = s.model_substeps;
    MppiReferenceController a(model, 0.01, s, CostSpec::quadratic(q));
    MppiReferenceController b(model, 0.01, p2, CostSpec::quadratic(q));
    a.step(in);
    b.step(in);
    double diff = 0.0;
    for (std::size_t k = 0; k < 64; ++k) diff = std::max(diff, std::abs(a.last_costs()[k] - b.last_costs()[k]));
    EXPECT_GT(diff, 1e-6) << v.name;
  }
}

TEST(MppiEffects, BacklashSubsteps) {
  LineEffects fx;
  EXPECT_EQ(effects_min_substeps(fx, 0.01), 1);
  fx.backlash.rollers = {3};
  fx.backlash.stiffness = 1000.0;
  fx.backlash.damping = 5.0;
  EXPECT_EQ(effects_min_substeps(fx, 0.01), 4);  // h = c / (2 k) = 2.5 ms
  fx.backlash.damping = 2.0;
  EXPECT_EQ(effects_min_substeps(fx, 0.01), 10);
  fx.backlash.damping = 0.0;
  try {
    (void)effects_min_substeps(fx, 0.01);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("effects.backlash.damping"), std::string::npos);
  }
}

TEST(MppiEffects, CudaRefusesEffects) {
  MppiSettings s;
  s.samples = 16;
  s.effects.drive.lag = {0.02};
  s.backend = MppiBackend::kCuda;
  EXPECT_THROW(MppiController(LineModel(LineParams::paper(2)), 0.01, s, CostSpec::quadratic(Eigen::VectorXd::Ones(4))),
               ConfigError);
}

}  // namespace
}  // namespace r2r
