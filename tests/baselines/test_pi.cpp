// Decentralised PI: the control law and both anti-windup rules by hand, validation, safe
// control on bad input, and closed loops on both paper case studies with the default tuning.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "config_error.hpp"
#include "r2r/error.hpp"
#include "r2r/pi.hpp"
#include "r2r/simulation.hpp"
#include "pi_test_util.hpp"

namespace {

using r2r::AntiWindup;
using r2r::ControlStatus;
using r2r::PiController;
using r2r::PiSettings;

std::vector<r2r::ReferencePoint> ref_at(const r2r::Scenario& sc, double t) { return {sc.reference().at(t)}; }

std::string config_error(const PiSettings& s) {
  const r2r::LineModel model(r2r::LineParams::paper(6));
  return r2r_test::config_error_of([&] { PiController c(model, 0.01, s); });
}

TEST(Pi, ControlLawByHand) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  const PiSettings s = r2r_test::pi_gains(2.0, 5.0, 100.0);
  PiController c(model, 0.01, s);
  const auto pts = ref_at(sc, 0.0);
  Eigen::VectorXd x = pts[0].x();
  x(0) -= 1.5;     // span 1: 1.5 N below its set-point
  x(6) += 0.001;   // roller 1: 1 mm/s too fast
  const auto& o1 = c.step({0.0, &x, pts});
  ASSERT_EQ(o1.status, ControlStatus::kOk);
  // u_1 = u_eq,1 + kp e + I + kv (v_ref - v) = u_eq,1 + 2 * 1.5 + 0 + 100 * (-0.001) = u_eq,1 + 2.9;
  // the integrator then holds dt ki e = 0.01 * 5 * 1.5 = 0.075 (no saturation: no back-calculation).
  EXPECT_NEAR(o1.u(0), pts[0].u_eq(0) + 2.9, 1e-12);
  for (int i = 1; i < 6; ++i) EXPECT_NEAR(o1.u(i), pts[0].u_eq(i), 1e-12);
  EXPECT_NEAR(c.integrators()(0), 0.075, 1e-15);
  const auto& o2 = c.step({0.01, &x, pts});
  EXPECT_NEAR(o2.u(0), pts[0].u_eq(0) + 2.9 + 0.075, 1e-12);
  EXPECT_NEAR(c.integrators()(0), 0.15, 1e-15);
}

TEST(Pi, AntiWindupClampingAndBackCalculation) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  const auto pts = ref_at(sc, 0.0);
  Eigen::VectorXd x = pts[0].x();
  x(0) -= 10.0;  // e = 10 N: kp e = 10 N m pushes u_1 far above u_max = u_eq,1 + 1
  PiSettings s = r2r_test::pi_gains(1.0, 2.0, 0.0);
  s.u_max = {pts[0].u_eq(0) + 1.0};
  s.u_min = {-50.0};
  s.anti_windup = AntiWindup::kClamping;
  PiController clamp(model, 0.01, s);
  const auto& o = clamp.step({0.0, &x, pts});
  EXPECT_NEAR(o.u(0), s.u_max[0], 1e-12);  // saturated
  EXPECT_EQ(clamp.integrators()(0), 0.0);  // saturated and e pushes further up: frozen
  // Back-calculation with T_t = 0.5 s: I += dt (ki e + (u_sat - u_unsat) / T_t)
  // = 0.01 (2 * 10 + (-(10 - 1)) / 0.5) = 0.01 (20 - 18) = 0.02.
  s.anti_windup = AntiWindup::kBackCalculation;
  s.tracking_time = 0.5;
  PiController back(model, 0.01, s);
  back.step({0.0, &x, pts});
  EXPECT_NEAR(back.integrators()(0), 0.02, 1e-12);
  back.reset();
  EXPECT_EQ(back.integrators()(0), 0.0);
}

TEST(Pi, BadSettingsNameTheField) {
  PiSettings s;
  s.kp = {std::nan("")};
  EXPECT_NE(config_error(s).find("pi.kp[1]"), std::string::npos);
  s = {};
  s.ki = {1.0, 2.0};
  EXPECT_NE(config_error(s).find("pi.ki"), std::string::npos);
  s = {};
  s.kv = {-1.0};
  EXPECT_NE(config_error(s).find("pi.kv[1]"), std::string::npos);
  s = {};
  s.u_min = {3.0};
  s.u_max = {3.0};
  EXPECT_NE(config_error(s).find("pi.u_min[1]"), std::string::npos);
  s = {};
  s.tracking_time = -1.0;
  EXPECT_NE(config_error(s).find("pi.tracking_time"), std::string::npos);
  EXPECT_EQ(config_error(PiSettings{}), "");
}

TEST(Pi, InvalidStateHoldsTheLastTorque) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  PiController c(model, 0.01, {});
  const auto pts = ref_at(sc, 0.0);
  Eigen::VectorXd bad = pts[0].x();
  bad(7) = std::numeric_limits<double>::infinity();
  const auto& o1 = c.step({0.0, &bad, pts});
  EXPECT_EQ(o1.status, ControlStatus::kInvalidState);
  EXPECT_LE((o1.u - pts[0].u_eq).lpNorm<Eigen::Infinity>(), 1e-12);
  Eigen::VectorXd x = pts[0].x();
  x(3) += 0.4;
  const Eigen::VectorXd good = c.step({0.0, &x, pts}).u;
  const auto& o2 = c.step({0.01, &bad, pts});
  EXPECT_EQ(o2.status, ControlStatus::kInvalidState);
  EXPECT_EQ(o2.u, good);
}

// Default tuning on both paper scenarios: mean |T - T_ref| over the last 0.5 s below 0.3 N and
// no excursion above 2 N after t = 1.5 s.
void expect_holds_tension(const r2r::Scenario& sc) {
  const r2r::LineModel model(sc.line);
  PiController c(model, sc.dt, {});
  const r2r::Trajectory tr = r2r::run_closed_loop(sc, c);
  const int steps = tr.steps(), last = static_cast<int>(std::lround(0.5 / sc.dt));
  for (int i = 0; i < 6; ++i) {
    double mean_abs = 0.0, max_late = 0.0;
    for (int k = steps - last; k < steps; ++k) mean_abs += std::abs(tr.x(k, i) - tr.x_ref(k, i)) / last;
    for (int k = 0; k < steps; ++k)
      if (tr.t[static_cast<std::size_t>(k)] >= 1.5) max_late = std::max(max_late, std::abs(tr.x(k, i) - tr.x_ref(k, i)));
    EXPECT_LT(mean_abs, 0.3) << sc.name << " span " << i + 1;
    EXPECT_LT(max_late, 2.0) << sc.name << " span " << i + 1;
  }
  for (auto st : tr.status) EXPECT_EQ(st, ControlStatus::kOk);
}

TEST(Pi, ClosedLoopTensionStepHoldsTension) { expect_holds_tension(r2r::paper_tension_step()); }
TEST(Pi, ClosedLoopSpeedUpHoldsTension) { expect_holds_tension(r2r::paper_speed_up()); }

TEST(Pi, PureTensionPiIsWorseThanWithSpeedLoop) {
  // The documented reason for the kv term: with kv = 0 the same scenario leaves large errors.
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  const PiSettings pure = r2r_test::pi_gains(1.0, 0.5, 0.0);
  PiController a(model, sc.dt, pure), b(model, sc.dt, {});
  const auto ta = r2r::run_closed_loop(sc, a), tb = r2r::run_closed_loop(sc, b);
  auto iae = [](const r2r::Trajectory& t) {
    return (t.x.leftCols(6) - t.x_ref.leftCols(6)).cwiseAbs().sum();
  };
  EXPECT_GT(iae(ta), 2.0 * iae(tb));
}

}  // namespace
