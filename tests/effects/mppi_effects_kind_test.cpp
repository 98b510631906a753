// "+effects" controller kinds (issue 19): the grammar, mppi+effects = mppi bit for bit where no
// rollout effect is on, the settings it builds, and closed loops on real-* scenarios with finite,
// in-limit torques.
#include <gtest/gtest.h>

#include "effects/effects_test_util.hpp"
#include "with_flags.hpp"

#include <cmath>
#include <string>

#include "r2r/effects_model.hpp"
#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/mppi.hpp"
#include "r2r/simulation.hpp"

namespace r2r {
namespace {

std::string rule(const std::string& k) { return io::controller_kind_rule(k); }

TEST(EffectsKind, Grammar) {
  io::ControllerKind k;
  ASSERT_EQ(io::controller_kind_rule("mppi+effects", &k), "");
  EXPECT_TRUE(k.effects);
  EXPECT_FALSE(k.kf);
  EXPECT_FALSE(k.drive);
  for (const char* s : {"mppi+kf+effects", "mppi+effects+kf", "mppi+effects+drive", "mppi+drive+kf+effects",
                        "lmpc+effects", "lmpc-l1+effects+kf"}) {
    io::ControllerKind q;
    EXPECT_EQ(io::controller_kind_rule(s, &q), "") << s;
    EXPECT_TRUE(q.effects) << s;
  }
  io::ControllerKind q;
  ASSERT_EQ(io::controller_kind_rule("mppi+kf+effects+drive", &q), "");
  EXPECT_EQ(q.canonical(), "mppi+drive+effects+kf");
  EXPECT_NE(rule("mppi+effects+effects").find("repeats '+effects'"), std::string::npos);
  EXPECT_NE(rule("pi+effects").find("'+effects' needs lmpc, lmpc-l1 or mppi"), std::string::npos);
  EXPECT_NE(rule("ff+effects").find("'+effects' needs"), std::string::npos);
  EXPECT_NE(rule("mppi+efects").find("+effects"), std::string::npos);  // the suggestion
}

using effects_test::shipped_scenario;

// No rollout effect in the scenario (the paper's, and one with only a rate limit and a delay,
// which +effects plans with as +drive does): the same trajectory bit for bit.
TEST(EffectsKind, NoEffectIsMppiBitForBit) {
  effects_test::expect_same_run(shipped_scenario("paper-tension-step.toml", 60), "mppi", "mppi+effects");
  effects_test::expect_same_run(shipped_scenario("real-drive-rate-delay.toml", 60), "mppi+drive", "mppi+effects");
}

TEST(EffectsKind, SettingsItBuilds) {
  const auto ov = [](const auto& file) { return r2r_test::with_flags(file, {{"samples", "64"}}); };
  const io::ScenarioFile f = shipped_scenario("real-backlash.toml", 5);
  auto c = io::make_controller("mppi+effects", ov(f));
  const auto* m = dynamic_cast<const MppiController*>(c.get());
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->settings().effects.backlash.rollers, (std::vector<int>{3, 4}));
  EXPECT_GE(m->settings().model_substeps, 4);  // h <= c / (2 k) = 2.5 ms
  auto plain = io::make_controller("mppi", ov(f));
  EXPECT_FALSE(rollout_effects_any(dynamic_cast<const MppiController*>(plain.get())->settings().effects));
}

// Closed loops with the effects in the rollouts (few samples, short): finite torques within the
// [mppi] limits, on two real-* scenarios and with +kf.
TEST(EffectsKind, ClosedLoopsStayFiniteAndInLimits) {
  const auto ov = [](const auto& file) { return r2r_test::with_flags(file, {{"samples", "128"}}); };
  for (const char* name : {"real-backlash.toml", "real-slack-startup.toml", "real-rewind.toml"}) {
    io::ScenarioFile f = shipped_scenario(name, 80);
    f.scenario.event_time = std::min(f.scenario.event_time, 0.2);
    for (const char* kind : {"mppi+effects", "mppi+effects+kf"}) {
      auto c = io::make_controller(kind, ov(f));
      const Trajectory tr = run_closed_loop(f.scenario, *c);
      ASSERT_TRUE(tr.u.allFinite()) << name << " " << kind;
      EXPECT_LE(tr.u.cwiseAbs().maxCoeff(), 50.0) << name << " " << kind;
      EXPECT_TRUE(tr.x.allFinite()) << name << " " << kind;
    }
  }
}

// The Kalman filter's offset correction u - d_u stays inside the inner controller's limits: on the
// start-up from slack (the whole 5 s run) mppi+kf emitted 75 N m against [mppi] u_max = 50 before
// EstimatingController clamped it.
TEST(EffectsKind, KalmanOffsetCorrectionStaysInLimits) {
  const auto ov = [](const auto& file) { return r2r_test::with_flags(file, {{"samples", "128"}}); };
  const io::ScenarioFile f = shipped_scenario("real-slack-startup.toml", 500);
  for (const char* kind : {"mppi+kf", "lmpc+kf", "mppi+effects+kf"}) {
    auto c = io::make_controller(kind, ov(f));
    const TorqueBounds lim = c->torque_limits();
    ASSERT_FALSE(lim.hi.empty()) << kind;
    const Trajectory tr = run_closed_loop(f.scenario, *c);
    ASSERT_TRUE(tr.u.allFinite()) << kind;
    for (Eigen::Index i = 0; i < tr.u.cols(); ++i) {
      const auto k = static_cast<std::size_t>(lim.hi.size() == 1 ? 0 : i);
      EXPECT_LE(tr.u.col(i).maxCoeff(), lim.hi[k] + 1e-12) << kind << " roller " << i + 1;
      EXPECT_GE(tr.u.col(i).minCoeff(), lim.lo[k] - 1e-12) << kind << " roller " << i + 1;
    }
  }
}

}  // namespace
}  // namespace r2r
