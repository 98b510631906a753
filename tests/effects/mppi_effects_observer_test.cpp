// The hidden states of the line effects reconstructed from what a line can know (EffectsObserver,
// include/r2r/effects_model.hpp) against the plant's true extended state (EffectsPlant).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "effects/effects_test_util.hpp"
#include "model/plant_effects.hpp"
#include "r2r/effects_model.hpp"
#include "r2r/line.hpp"

namespace r2r {
namespace {

using effects_test::LineRun;

/// The equilibrium torque plus a slow wave of amplitude a per roller.
Eigen::VectorXd holding(const LineRun& r, int k, double a = 0.3) {
  Eigen::VectorXd u = r.u_eq;
  for (int i = 0; i < 6; ++i) u[i] += a * std::sin(0.05 * k + i);
  return u;
}

// The applied torque through delay, rate limit and lag: the command history gives it exactly.
TEST(EffectsObserver, LaggedTorqueFromTheCommandHistory) {
  LineRun r;
  r.fx.drive.rate_limit = {10.0};
  r.fx.drive.lag = {0.02, 0.05, 0.0, 0.02, 0.01, 0.03};
  r.fx.drive.delay = true;
  double worst = 0.0, moved = 0.0;
  r.go(
      200, [&](int k, const Eigen::VectorXd&) { return holding(r, k, 8.0); },
      [&](int k, const detail::EffectsPlant& p, const EffectsState& s) {
        if (k == 0) return;
        worst = std::max(worst, (s.applied - p.applied()).cwiseAbs().maxCoeff());
        moved = std::max(moved, p.applied().cwiseAbs().maxCoeff());
      });
  EXPECT_GT(moved, 5.0);       // the torque did move
  EXPECT_LT(worst, 1e-9);      // exact but for round-off
}

// The slack length from the measured speeds while the load cell reads zero: the virtual tension
// (-slack E A / L) against the plant's, on a start-up from rest with the unwind feeding slack.
TEST(EffectsObserver, SlackLengthFromMeasuredSpeeds) {
  LineRun r;
  r.fx.slack.enabled = true;
  r.x0.setZero();
  double worst = 0.0, deepest = 0.0;
  int slack_samples = 0;
  r.go(
      150,
      [&](int k, const Eigen::VectorXd&) {
        Eigen::VectorXd u = Eigen::VectorXd::Constant(6, k < 40 ? 0.0 : 0.4);  // rest, then take up
        return u;
      },
      [&](int, const detail::EffectsPlant& p, const EffectsState& s) {
        for (int i = 0; i < 6; ++i) {
          const double tv = p.extended()[i];
          if (tv < 0.0) {
            ++slack_samples;
            deepest = std::min(deepest, tv);
            worst = std::max(worst, std::abs(s.tension[i] - tv));
          }
        }
      },
      4);
  ASSERT_GT(slack_samples, 50);
  EXPECT_LT(deepest, -20.0);  // a real slack: T^v = -20 N is 8 mm of web (E A = 2400 N, L = 1 m)
  EXPECT_LT(worst, 0.02 * -deepest);
  RecordProperty("slack_worst_N", std::to_string(worst));
  RecordProperty("slack_deepest_N", std::to_string(deepest));
}

TEST(EffectsObserver, RewindRadiusAsMeasured) {
  LineRun r;
  r.fx.rewind.enabled = true;
  r.fx.rewind.thickness = 0.7e-3;
  r.fx.rewind.width = 0.0171;
  r.fx.rewind.radius = 0.05;
  int n = 0;
  r.go(
      30, [&](int k, const Eigen::VectorXd&) { return holding(r, k); },
      [&](int, const detail::EffectsPlant& p, const EffectsState& s) {
        EXPECT_EQ(s.rewind_radius, p.rewind_radius());
        ++n;
      });
  EXPECT_EQ(n, 30);
}

// Backlash without a motor encoder: the shaft taken as loaded. Against the plant's true twist and
// motor speed while the drive holds a slowly varying torque (the contact the assumption needs).
TEST(EffectsObserver, BacklashTwistTakenAsLoaded) {
  LineRun r;
  r.fx.backlash.rollers = {3, 4};
  r.fx.backlash.gap = 0.005;
  double worst_d = 0.0, worst_w = 0.0;
  r.go(
      300, [&](int k, const Eigen::VectorXd&) { return holding(r, k); },
      [&](int k, const detail::EffectsPlant& p, const EffectsState& s) {
        if (k < 50) return;  // the start transient
        for (int j = 0; j < 2; ++j) {
          worst_d = std::max(worst_d, std::abs(s.twist[j] - p.extended()[12 + 2 * j + 1]));
          worst_w = std::max(worst_w, std::abs(s.motor_speed[j] - p.extended()[12 + 2 * j]));
        }
      });
  // The loaded twist is alpha + u / k ~ 5 mm rad + 5 mrad; the estimate is within 10 % of the gap.
  EXPECT_LT(worst_d, 0.1 * r.fx.backlash.gap);
  EXPECT_LT(worst_w, 5e-3);  // 2 % of the roller's 0.25 rad/s
  RecordProperty("backlash_twist_worst_rad", std::to_string(worst_d));
}

}  // namespace
}  // namespace r2r

namespace r2r {
namespace {

// The backlash rollout law (the plant's equations, explicit Euler at h = c / (2 k), 4 sub-steps)
// against the plant (RK4, 20 sub-steps) over a horizon of 8 periods from the plant's true state,
// with a torque wave that reverses rollers 3 and 4 through the dead band; and the ideal model's
// error (no backlash) for scale. Numbers in docs/mppi.md "Rollouts with the line effects".
TEST(EffectsRolloutLaw, BacklashPredictionErrorAgainstThePlant) {
  LineRun r;
  r.fx.backlash.rollers = {3, 4};
  r.fx.backlash.gap = 0.005;
  const int horizon = 8, steps = 200;
  auto cmd = [&](int k) { return holding(r, k, 4.0); };
  detail::EffectsPlant plant(r.model, r.fx, true, 20, false, 1);
  plant.reset(r.x0);
  detail::EffectsPlant roll(r.model, rollout_effects(r.fx), false, effects_min_substeps(r.fx, r.dt), false, 1);
  roll.reset(r.x0);
  std::vector<Eigen::VectorXd> z(steps + horizon + 1), ua(steps + horizon + 1);
  for (int k = 0; k <= steps + horizon; ++k) {
    z[static_cast<std::size_t>(k)] = plant.extended();
    ua[static_cast<std::size_t>(k)] = plant.applied();
    plant.advance(cmd(k), r.v0, r.dt, k);
  }
  double err_fx = 0.0, err_ideal = 0.0;
  for (int k = 20; k < steps; ++k) {
    roll.set_extended(z[static_cast<std::size_t>(k)], ua[static_cast<std::size_t>(k)]);
    Eigen::VectorXd x = z[static_cast<std::size_t>(k)].head(12);
    for (int i = 0; i < horizon; ++i) {
      roll.advance(cmd(k + i), r.v0, r.dt, 0);
      x = r.model.step(x, cmd(k + i), r.v0, r.dt);
    }
    const Eigen::VectorXd truth = z[static_cast<std::size_t>(k + horizon)].head(6);
    err_fx = std::max(err_fx, (roll.extended().head(6) - truth).cwiseAbs().maxCoeff());
    err_ideal = std::max(err_ideal, (x.head(6) - truth).cwiseAbs().maxCoeff());
  }
  RecordProperty("backlash_rollout_err_N", std::to_string(err_fx));
  RecordProperty("ideal_model_err_N", std::to_string(err_ideal));
  std::printf("8-period tension prediction error: backlash rollout law %.4g N, ideal model %.4g N\n", err_fx, err_ideal);
  EXPECT_LT(err_fx, err_ideal);
  EXPECT_LT(err_fx, 1.0);
}

}  // namespace
}  // namespace r2r
