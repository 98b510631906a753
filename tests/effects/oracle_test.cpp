// "+oracle" (issue 19 item 2): the controller reads the plant's TRUE hidden states of the line
// effects (ControlInput::plant_effects) instead of EffectsObserver's reconstruction, an upper
// bound no real line has; the motor encoder of the backlash rollers and the twist integrated from
// it; and two bugs of "+kf" around an "+effects" controller (the command the observer records, the
// drive's rate limit of the output).
#include <gtest/gtest.h>

#include "effects/effects_test_util.hpp"
#include "with_flags.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <string>

#include "model/plant_effects.hpp"
#include "r2r/effects_model.hpp"
#include "r2r/error.hpp"
#include "r2r/estimator.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/simulation.hpp"

namespace r2r {
namespace {

io::ScenarioFile short_oracle_file(const std::string& name, int steps) {
  io::ScenarioFile f = effects_test::shipped_scenario(name, steps);
  f.scenario.event_time = std::min(f.scenario.event_time, 0.5 * f.scenario.duration);
  return f;
}

/// The hidden states a controller planned from (MPPI's or the LMPC's observer), or null.
const EffectsState* planned_from(const Controller& c) {
  if (const auto* m = dynamic_cast<const MppiController*>(&c)) return m->effects_state();
  if (const auto* l = dynamic_cast<const LmpcController*>(&c)) return l->effects_state();
  if (const auto* e = dynamic_cast<const EstimatingController*>(&c)) return planned_from(e->inner());
  return nullptr;
}

/// Runs the inner controller and calls check(in, out) after each step (in the closed loop of
/// run_closed_loop, which fills ControlInput::plant_effects).
class Probe final : public Controller {
 public:
  Probe(Controller& inner, std::function<void(const ControlInput&, const ControlOutput&)> check)
      : inner_(inner), check_(std::move(check)) {}
  std::string name() const override { return inner_.name(); }
  int n() const override { return inner_.n(); }
  int horizon() const override { return inner_.horizon(); }
  void reset() override { inner_.reset(); }
  const ControlOutput& step(const ControlInput& in) override {
    const ControlOutput& o = inner_.step(in);
    check_(in, o);
    return o;
  }
  TorqueBounds torque_limits() const override { return inner_.torque_limits(); }
  std::vector<double> rate_limits() const override { return inner_.rate_limits(); }

 private:
  Controller& inner_;
  std::function<void(const ControlInput&, const ControlOutput&)> check_;
};

TEST(OracleKind, Grammar) {
  io::ControllerKind k;
  ASSERT_EQ(io::controller_kind_rule("mppi+kf+oracle+effects", &k), "");
  EXPECT_TRUE(k.oracle);
  EXPECT_EQ(k.canonical(), "mppi+effects+oracle+kf");
  for (const char* s : {"lmpc+effects+oracle", "lmpc-l1+oracle+effects+kf", "mppi+effects+oracle+drive+startup"})
    EXPECT_EQ(io::controller_kind_rule(s), "") << s;
  const std::string alone = io::controller_kind_rule("mppi+oracle");
  EXPECT_NE(alone.find("'+oracle' needs '+effects'"), std::string::npos) << alone;
  EXPECT_NE(io::controller_kind_rule("mppi+kf+oracle").find("needs '+effects'"), std::string::npos);
  EXPECT_NE(io::controller_kind_rule("mppi+effects+oracle+oracle").find("repeats '+oracle'"), std::string::npos);
  EXPECT_NE(io::controller_kind_rule("mppi+effects+orcale").find("+oracle"), std::string::npos);  // the suggestion
  const auto ov = [](const auto& file) { return r2r_test::with_flags(file, {{"samples", "64"}}); };
  const io::ScenarioFile f = short_oracle_file("real-backlash.toml", 5);
  EXPECT_THROW((void)io::make_controller("mppi+oracle", ov(f)), ConfigError);
  auto c = io::make_controller("mppi+effects+oracle", ov(f));
  EXPECT_TRUE(dynamic_cast<const MppiController*>(c.get())->settings().effects_oracle);
  EXPECT_FALSE(dynamic_cast<const MppiController*>(io::make_controller("mppi+effects", ov(f)).get())->settings().effects_oracle);
}

// On every real-* scenario, the hidden states a +oracle controller plans from are the plant's, to
// the bit (the slack virtual tension while slack; a taut span keeps the load cell's reading), and
// the torques stay finite and within the limits.
TEST(OracleKind, HiddenStatesAreThePlantsOnEveryRealScenario) {
  const auto ov = [](const auto& file) { return r2r_test::with_flags(file, {{"samples", "64"}}); };
  for (const char* name : {"real-backlash.toml", "real-drive-limits.toml", "real-drive-rate-delay.toml",
                           "real-measurement.toml", "real-mismatch.toml", "real-rewind.toml", "real-slack-startup.toml"}) {
    const io::ScenarioFile f = short_oracle_file(name, 40);
    for (const char* kind : {"mppi+effects+oracle", "mppi+effects+oracle+kf", "lmpc+effects+oracle", "lmpc-l1+effects+oracle"}) {
      auto c = io::make_controller(kind, ov(f));
      const TorqueBounds lim = c->torque_limits();
      int compared = 0;
      Probe probe(*c, [&](const ControlInput& in, const ControlOutput& out) {
        ASSERT_TRUE(out.u.allFinite()) << name << " " << kind;
        for (Eigen::Index i = 0; i < out.u.size(); ++i) {
          const auto q = static_cast<std::size_t>(i);
          if (!lim.hi.empty()) {
            EXPECT_LE(out.u[i], lim.hi[lim.hi.size() == 1 ? 0 : q]) << name << " " << kind;
          }
          if (!lim.lo.empty()) {
            EXPECT_GE(out.u[i], lim.lo[lim.lo.size() == 1 ? 0 : q]) << name << " " << kind;
          }
        }
        const EffectsState* e = planned_from(*c);
        if (e == nullptr) return;  // no effect that this controller models (the observer is off)
        ASSERT_NE(in.plant_effects, nullptr) << name;
        const EffectsState& t = *in.plant_effects;
        EXPECT_EQ(e->applied, t.applied) << name << " " << kind;
        EXPECT_EQ(e->rewind_radius, f.scenario.plant.effects.rewind.enabled ? t.rewind_radius : 0.0) << name;
        EXPECT_EQ(e->twist, t.twist) << name << " " << kind;
        EXPECT_EQ(e->motor_speed, t.motor_speed) << name << " " << kind;
        for (Eigen::Index i = 0; i < t.tension.size(); ++i) {
          if (f.scenario.plant.effects.slack.enabled && t.tension[i] <= 0.0) {
            EXPECT_EQ(e->tension[i], t.tension[i]) << name;
          }
        }
        ++compared;
      });
      const Trajectory tr = run_closed_loop(f.scenario, probe);
      EXPECT_TRUE(tr.x.allFinite()) << name << " " << kind;
      // Every scenario with an effect the controller models was compared at every step (MPPI:
      // slack, lag, rewind, backlash; the LMPC: lag, rewind).
      const LineEffects& fx = f.scenario.plant.effects;
      const bool lag = std::any_of(fx.drive.lag.begin(), fx.drive.lag.end(), [](double v) { return v > 0.0; });
      const bool models = std::string(kind).rfind("mppi", 0) == 0 ? rollout_effects_any(fx) : (fx.rewind.enabled || lag);
      EXPECT_EQ(compared, models ? 40 : 0) << name << " " << kind;
    }
  }
}

// Without an effect in the rollouts the oracle has nothing to read: mppi+effects+oracle = mppi.
TEST(OracleKind, EffectFreeIsMppiBitForBit) {
  effects_test::expect_same_run(short_oracle_file("paper-tension-step.toml", 60), "mppi", "mppi+effects+oracle");
}

// A +oracle controller outside the simulation (no plant_effects): the safe torque, kInvalidState.
TEST(OracleKind, WithoutThePlantsStateTheSafeTorque) {
  const auto ov = [](const auto& file) { return r2r_test::with_flags(file, {{"samples", "64"}}); };
  const io::ScenarioFile f = short_oracle_file("real-drive-limits.toml", 5);
  const Reference ref = f.scenario.reference();
  for (const char* kind : {"mppi+effects+oracle", "lmpc+effects+oracle"}) {
    auto c = io::make_controller(kind, ov(f));
    c->reset();
    std::vector<ReferencePoint> window(static_cast<std::size_t>(c->horizon()), ref.at(0.0));
    const Eigen::VectorXd x = f.scenario.initial_state();
    ControlInput in;
    in.x = &x;
    in.reference = window;
    const ControlOutput& o = c->step(in);
    EXPECT_EQ(o.status, ControlStatus::kInvalidState) << kind;
    ASSERT_TRUE(o.u.allFinite()) << kind;
    EXPECT_LE(o.u.cwiseAbs().maxCoeff(), 50.0) << kind;
  }
}

// Bug: under +kf the inner controller's observer recorded the inner command, not the one sent
// (u - d_u, clamped): its lagged torque was off the plant's by about d_u. It now records what the
// wrapper sends (Controller::command_sent) and equals the plant's applied torque (the drive model
// is the plant's: delay, rate limit, lag exact over the period) once the start (the holding torque
// from the controller's line) has decayed.
TEST(OracleKind, KalmanWrapperRecordsTheCommandSent) {
  const auto ov = [](const auto& file) { return r2r_test::with_flags(file, {{"samples", "64"}}); };
  const io::ScenarioFile f = short_oracle_file("real-drive-limits.toml", 150);
  for (const char* kind : {"lmpc+effects+kf", "mppi+effects+kf"}) {
    auto c = io::make_controller(kind, ov(f));
    double worst = 0.0;
    int k = 0;
    Probe probe(*c, [&](const ControlInput& in, const ControlOutput&) {
      const EffectsState* e = planned_from(*c);
      ASSERT_NE(e, nullptr);
      if (k++ >= 20) worst = std::max(worst, (e->applied - in.plant_effects->applied).cwiseAbs().maxCoeff());
    });
    (void)run_closed_loop(f.scenario, probe);
    std::printf("%s: worst |reconstructed - true applied torque| %.3g N m\n", kind, worst);
    EXPECT_LT(worst, 1e-9) << kind;
  }
}

// Bug: +kf clamped u - d_u to the torque limits only, not to the drive's rate limit the inner
// controller plans with (lmpc+effects+kf changed 0.28 N m per period against 0.10 on
// real-drive-limits). Its output now changes by at most rate_limit dt per period.
TEST(OracleKind, KalmanWrapperHoldsTheRateLimit) {
  const auto ov = [](const auto& file) { return r2r_test::with_flags(file, {{"samples", "64"}}); };
  const io::ScenarioFile f = short_oracle_file("real-drive-limits.toml", 150);
  const double step = 10.0 * f.scenario.dt;  // [effects.drive] rate_limit = 10 N m/s
  for (const char* kind : {"lmpc+effects+kf", "lmpc+drive+kf", "mppi+effects+kf"}) {
    auto c = io::make_controller(kind, ov(f));
    ASSERT_FALSE(c->rate_limits().empty()) << kind;
    const Trajectory tr = run_closed_loop(f.scenario, *c);
    const Reference ref = f.scenario.reference();
    double worst = (tr.u.row(0).transpose() - ref.at(0.0).u_eq).cwiseAbs().maxCoeff();
    for (Eigen::Index k = 1; k < tr.u.rows(); ++k) worst = std::max(worst, (tr.u.row(k) - tr.u.row(k - 1)).cwiseAbs().maxCoeff());
    EXPECT_LE(worst, step + 1e-9) << kind;
  }
}

// The motor encoder: the backlash twist integrated from (motor - roller) speed from the loaded
// initial state, against the plant's true twist, with a torque wave that reverses rollers 3 and 4
// through the dead band (the gap opens: the loaded assumption is then wrong).
struct BacklashRun : effects_test::LineRun {
  BacklashRun() {
    fx.backlash.rollers = {3, 4};
    fx.backlash.gap = 0.005;
  }
  /// Worst |twist error| over the run; opened: steps with |true twist| < gap (the gap open).
  double run(bool encoder, int& opened, double& worst_loaded) {
    LineEffects f = fx;
    f.backlash.motor_encoder = encoder;
    detail::EffectsPlant plant(model, f, true, 20, false, 1);
    plant.reset(x0);
    EffectsObserver obs(model.params(), f, dt), loaded(model.params(), fx, dt);
    EffectsState truth;
    double worst = 0.0;
    opened = 0;
    worst_loaded = 0.0;
    for (int k = 0; k < 300; ++k) {
      const Eigen::VectorXd& ms = plant.measured_motor_speed();
      EXPECT_EQ(ms.size(), encoder ? 2 : 0);
      const EffectsState& s = obs.update(plant.measured(), plant.rewind_radius(), v0, encoder ? &ms : nullptr);
      const EffectsState& l = loaded.update(plant.measured(), plant.rewind_radius(), v0);
      plant.true_effects(truth);
      for (int j = 0; j < 2; ++j) {
        worst = std::max(worst, std::abs(s.twist[j] - truth.twist[j]));
        worst_loaded = std::max(worst_loaded, std::abs(l.twist[j] - truth.twist[j]));
        if (std::abs(truth.twist[j]) < fx.backlash.gap) ++opened;
      }
      Eigen::VectorXd u = u_eq;
      for (int i = 0; i < 6; ++i) u[i] += 4.0 * std::sin(0.05 * k + i);
      obs.commanded(u);
      loaded.commanded(u);
      plant.advance(u, v0, dt, k);
    }
    return worst;
  }
};

TEST(MotorEncoder, TwistFromCountedMotorAndRollerAngles) {
  BacklashRun r;
  r.fx.measurement.encoder_counts = {8192.0};
  int opened = 0;
  double loaded = 0.0;
  const double worst = r.run(true, opened, loaded);
  const double count = 2.0 * std::numbers::pi / 8192.0;
  std::printf("twist error: motor encoder (8192 counts) %.3g rad (2 counts = %.3g), loaded assumption %.3g rad, "
              "gap open on %d samples\n", worst, 2.0 * count, loaded, opened);
  EXPECT_GT(opened, 20);                 // the reversals open the gap
  EXPECT_GT(loaded, r.fx.backlash.gap);  // where the loaded assumption is off by more than the gap
  EXPECT_LE(worst, 2.0 * count + 1e-9);  // the count difference: exact to two counts
}

TEST(MotorEncoder, TwistFromExactSpeeds) {
  BacklashRun r;
  int opened = 0;
  double loaded = 0.0;
  const double worst = r.run(true, opened, loaded);
  std::printf("twist error: motor encoder (exact speeds, trapezoid) %.3g rad, loaded assumption %.3g rad\n", worst, loaded);
  EXPECT_GT(opened, 20);
  EXPECT_LT(worst, 0.5 * loaded);
  int o2 = 0;
  double l2 = 0.0;
  (void)r.run(false, o2, l2);  // no motor encoder: no measured motor speed (checked in run)
}

// The plant's motor encoder counts the motor angle theta_l + d: the measured speeds summed over
// the periods are the count difference of the motor angle (a whole number of counts).
TEST(MotorEncoder, PlantCountsTheMotorAngle) {
  BacklashRun r;
  r.fx.measurement.encoder_counts = {1024.0};
  r.fx.backlash.motor_encoder = true;
  detail::EffectsPlant plant(r.model, r.fx, true, 20, false, 1);
  plant.reset(r.x0);
  const double count = 2.0 * std::numbers::pi / 1024.0;
  double angle = 0.0;
  for (int k = 0; k < 100; ++k) {
    plant.advance(r.u_eq, r.v0, r.dt, k);
    angle += plant.measured_motor_speed()[0] * r.dt;
    const double counts = angle / count;
    EXPECT_NEAR(counts, std::round(counts), 1e-6);
  }
  // The motor turned with the roller (~0.25 rad/s over 1 s): about 0.25 rad.
  EXPECT_NEAR(angle, r.x0[6 + 2] / r.model.params().R[2] * 1.0, 2.0 * count + 0.01);
}

}  // namespace
}  // namespace r2r
