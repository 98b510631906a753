// The winder's PI (issue 19 item 3): diameter-adapted gains and feed-forward of the rewind roll by
// hand, the fixed gains without a measured radius, the factory's automatic adaptation on a line with
// [effects.rewind], and a closed loop on real-rewind (shortened) that stays finite and in its limits.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/pi.hpp"
#include "r2r/simulation.hpp"
#include "pi_test_util.hpp"

namespace {

using r2r::PiController;
using r2r::PiSettings;

r2r::RewindSettings board() {  // real-rewind.toml's roll on the paper line (R_N = 0.04 m, J_N = 0.95)
  r2r::RewindSettings w;
  w.enabled = true;
  w.thickness = 0.7e-3;
  w.width = 0.0171;
  w.density = 1000.0;
  w.core_radius = 0.04;
  w.core_inertia = 0.95;
  w.radius = 0.04;
  return w;
}

TEST(PiRewind, GainsFollowThePlantGainOfTheWoundRoll) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  const PiSettings s = r2r_test::pi_gains(30.0, 10.0, 2000.0);
  PiController c(model, 0.01, s);
  EXPECT_FALSE(c.rewind_adapted());
  EXPECT_DOUBLE_EQ(c.rewind_gains(0.08)(0), 30.0);  // not adapted: the fixed gains
  c.adapt_to_rewind(board());
  ASSERT_TRUE(c.rewind_adapted());
  // At the core (r = R_N, J = J_core = J_N) the scale is 1.
  EXPECT_NEAR(c.rewind_gains(0.04)(0), 30.0, 1e-12);
  // At r = 0.08 m: J = 0.95 + 0.5 pi 1000 0.0171 (0.08^4 - 0.04^4) = 0.95 + 26.861 * 3.84e-5
  // = 0.951031; s = (J / 0.95) (0.04 / 0.08) = 0.500543.
  const double J = 0.95 + 0.5 * M_PI * 1000.0 * 0.0171 * (std::pow(0.08, 4) - std::pow(0.04, 4));
  const double scale = (J / 0.95) * 0.5;
  EXPECT_NEAR(scale, 0.500543, 1e-6);
  const Eigen::Vector3d g = c.rewind_gains(0.08);
  EXPECT_NEAR(g(0), 30.0 * scale, 1e-12);
  EXPECT_NEAR(g(1), 10.0 * scale, 1e-12);
  EXPECT_NEAR(g(2), 2000.0 * scale, 1e-9);
  r2r::RewindSettings bad = board();
  bad.density = -1.0;
  EXPECT_THROW(c.adapt_to_rewind(bad), r2r::ConfigError);
}

TEST(PiRewind, StepUsesAdaptedGainsAndTheHoldingTorqueAtTheMeasuredRadius) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  const PiSettings s = r2r_test::pi_gains(2.0, 5.0, 100.0);
  PiController c(model, 0.01, s);
  c.adapt_to_rewind(board());
  const std::vector<r2r::ReferencePoint> pts = {sc.reference().at(0.0)};
  Eigen::VectorXd x = pts[0].x();
  x(5) -= 1.5;    // span 6: 1.5 N below its set-point
  x(11) += 0.001; // roller 6: 1 mm/s too fast
  r2r::ControlInput in{0.0, &x, pts};
  in.rewind_radius = 0.08;
  const auto& o = c.step(in);
  ASSERT_EQ(o.status, r2r::ControlStatus::kOk);
  const double sc6 = c.rewind_gains(0.08)(0) / 2.0;  // the scale s of the test above
  // u_6 = u_eq,6 + (r - R) T_ref,6 + f v_ref,6 (1/r - 1/R) + s (kp e + kv (v_ref - v))
  //     = u_eq,6 + 0.04 T_ref,6 + 10 v_ref,6 (12.5 - 25) + s (2 * 1.5 - 100 * 0.001)
  const double T6 = pts[0].T(5), v6 = pts[0].v(5);
  EXPECT_NEAR(o.u(5), pts[0].u_eq(5) + 0.04 * T6 + 10.0 * v6 * (12.5 - 25.0) + sc6 * 2.9, 1e-12);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(o.u(i), pts[0].u_eq(i), 1e-12) << "roller " << i + 1 << " unchanged";
  EXPECT_NEAR(c.integrators()(5), 0.01 * 5.0 * sc6 * 1.5, 1e-15);
  // Without a measured radius the step is the fixed PI's.
  c.reset();
  in.rewind_radius = 0.0;
  EXPECT_NEAR(c.step(in).u(5), pts[0].u_eq(5) + 2.9, 1e-12);
}

TEST(PiRewind, FactoryAdaptsOnTheRewindLineAndTheLoopStaysInLimits) {
  r2r::io::ScenarioFile f = r2r::io::load_scenario(std::string(R2R_SOURCE_DIR) + "/scenarios/real-rewind.toml");
  f.scenario.duration = 3.0;  // a short slice of the 4-minute wind
  auto c = r2r::io::make_controller("pi", f);
  auto* pi = dynamic_cast<PiController*>(c.get());
  ASSERT_NE(pi, nullptr);
  EXPECT_TRUE(pi->rewind_adapted());
  const r2r::Trajectory tr = r2r::run_closed_loop(f.scenario, *c);
  EXPECT_TRUE(tr.u.allFinite());
  EXPECT_LE(tr.u.maxCoeff(), 50.0);
  EXPECT_GE(tr.u.minCoeff(), -50.0);
  // On the paper line (no rewind) the PI keeps its fixed gains.
  r2r::io::ScenarioFile g = r2r::io::load_scenario(std::string(R2R_SOURCE_DIR) + "/scenarios/paper-tension-step.toml");
  auto p = r2r::io::make_controller("pi", g);
  EXPECT_FALSE(dynamic_cast<PiController*>(p.get())->rewind_adapted());
}

}  // namespace
