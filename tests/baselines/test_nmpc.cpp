// NMPC reference (Ipopt): agrees with the LMPC near the equilibrium (where the linearisation is
// exact to first order), holds tension in closed loop, validates its settings.
#ifdef R2R_HAVE_NMPC
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/nmpc.hpp"
#include "r2r/simulation.hpp"

namespace {

TEST(Nmpc, MatchesLmpcForASmallDeviation) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  r2r::NmpcController nmpc(model, sc.dt, {});
  r2r::LmpcController lmpc(model, sc.dt, {});
  const r2r::Reference ref = sc.reference();
  std::vector<r2r::ReferencePoint> pts;
  for (int k = 0; k < nmpc.horizon(); ++k) pts.push_back(ref.at(k * sc.dt));
  Eigen::VectorXd x = pts[0].x();
  x(2) += 0.3;  // [N] small: the bilinear terms contribute O(0.3 * dv) only
  const auto& on = nmpc.step({0.0, &x, pts});
  ASSERT_EQ(on.status, r2r::ControlStatus::kOk) << "Ipopt status " << nmpc.last_ipopt_status();
  const Eigen::VectorXd un = on.u;
  const Eigen::VectorXd ul = lmpc.step({0.0, &x, pts}).u;
  const Eigen::VectorXd ueq = pts[0].u_eq;
  // Same first move (as a deviation from u_eq) within 1 % of its size.
  EXPECT_LE((un - ul).lpNorm<Eigen::Infinity>(), 1e-2 * (ul - ueq).lpNorm<Eigen::Infinity>() + 1e-9);
}

TEST(Nmpc, ClosedLoopRecoversFromADisturbedStart) {
  // Constant set-points (web 3 held at 20 N), start with web 3 at 23 N and web 1 at 26 N; 0.8 s
  // (Ipopt at every step is slow under the sanitizers). The LMPC with the same cost settles such
  // a disturbance in about 0.4 s.
  r2r::Scenario sc = r2r::paper_tension_step();
  sc.tension[2] = r2r::Schedule(20.0);
  Eigen::VectorXd x0 = sc.initial_state();
  x0(2) += 3.0;
  x0(0) -= 2.0;
  sc.x0 = x0;
  sc.duration = 0.8;
  const r2r::LineModel model(sc.line);
  r2r::NmpcController c(model, sc.dt, {});
  const r2r::Trajectory tr = r2r::run_closed_loop(sc, c);
  const int steps = tr.steps(), last = 20;
  for (int i = 0; i < 6; ++i) {
    double mean_abs = 0.0;
    for (int k = steps - last; k < steps; ++k) mean_abs += std::abs(tr.x(k, i) - tr.x_ref(k, i)) / last;
    EXPECT_LT(mean_abs, 0.5) << "span " << i + 1;
  }
  for (auto st : tr.status) EXPECT_EQ(st, r2r::ControlStatus::kOk);
}

TEST(Nmpc, BadSettingsAndStates) {
  const r2r::LineModel model(r2r::LineParams::paper(6));
  r2r::NmpcSettings s;
  s.horizon = 1;
  try {
    r2r::NmpcController c(model, 0.01, s);
    FAIL() << "no error";
  } catch (const r2r::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("nmpc.horizon"), std::string::npos) << e.what();
  }
  r2r::NmpcController c(model, 0.01, {});
  const r2r::Scenario sc = r2r::paper_tension_step();
  const std::vector<r2r::ReferencePoint> pts(static_cast<std::size_t>(c.horizon()), sc.reference().at(0.0));
  Eigen::VectorXd bad = pts[0].x();
  bad(0) = std::nan("");
  const auto& out = c.step({0.0, &bad, pts});
  EXPECT_EQ(out.status, r2r::ControlStatus::kInvalidState);
  EXPECT_TRUE(out.u.allFinite());
}

}  // namespace
#endif  // R2R_HAVE_NMPC
