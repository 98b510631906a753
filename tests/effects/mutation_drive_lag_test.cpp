// The public Plant with a current-loop lag as its only line effect (scripts/mutants.txt,
// effects_lag_only_not_enabled): the lag must act although no other effect is on. Expected states
// from the lag's exact first-order step (tau u' = u_cmd - u over one period, command held) fed to
// the paper's discrete model LineModel::step (eqs. 3-5, Euler, one sub-step, no noise).
#include <gtest/gtest.h>

#include <cmath>

#include "r2r/line.hpp"
#include "r2r/plant.hpp"

namespace {

TEST(MutationDriveLag, LagAloneActsOnThePublicPlant) {
  const r2r::LineParams lp = r2r::LineParams::paper(2);
  const r2r::LineModel m(lp);
  const double v0 = 0.01, dt = 0.01, tau = 0.05;
  const r2r::Equilibrium eq = m.equilibrium(Eigen::VectorXd::Constant(2, 30.0), v0);
  const Eigen::VectorXd x0 = eq.x();
  Eigen::VectorXd cmd = eq.u;
  cmd[0] += 10.0;  // a torque step on roller 1; roller 2 holds its equilibrium torque

  r2r::PlantOptions o;
  o.noise = false;
  o.effects.drive.lag = {tau};
  r2r::Plant lagged(lp, o);
  lagged.reset(x0);
  o.effects = r2r::LineEffects{};
  r2r::Plant direct(lp, o);
  direct.reset(x0);

  // The drive's history is the holding torque eq.u; each period the applied torque moves by the
  // fraction 1 - exp(-dt / tau) of its distance to the command.
  const double a = 1.0 - std::exp(-dt / tau);
  Eigen::VectorXd ua = eq.u, x = x0, x_direct = x0;
  for (int k = 0; k < 3; ++k) {
    ua += a * (cmd - ua);
    x = m.step(x, ua, v0, dt);
    x_direct = m.step(x_direct, cmd, v0, dt);
    lagged.advance(cmd, v0, dt);
    direct.advance(cmd, v0, dt);
    for (int c = 0; c < 4; ++c) {
      EXPECT_NEAR(lagged.state()[c], x[c], 1e-9 * (1.0 + std::abs(x[c]))) << "step " << k << " channel " << c;
      EXPECT_NEAR(direct.state()[c], x_direct[c], 1e-9 * (1.0 + std::abs(x_direct[c]))) << "step " << k << " channel " << c;
    }
  }
  // The lag is visible: roller 1 accelerates less than under the unlagged command.
  EXPECT_LT(lagged.state()[2] - x0[2], 0.9 * (direct.state()[2] - x0[2]));
}

}  // namespace
