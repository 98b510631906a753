// LmpcSettings::l1_band (the dead-zone L1 surrogate of the band criterion): limit cases.
#include <gtest/gtest.h>

#include "r2r/error.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/simulation.hpp"

namespace {

// A band wider than every error switches the L1 term off: lmpc-l1 = the quadratic LMPC. A zero
// band is the plain L1 (bit-identical to the default).
TEST(LmpcDeadZone, WideBandIsTheQuadraticLmpcAndZeroBandThePlainL1) {
  r2r::Scenario sc = r2r::paper_tension_step();
  sc.duration = 1.0;
  const r2r::LineModel model(sc.line);
  r2r::LmpcSettings l1;
  l1.variant = r2r::LmpcVariant::kL1;
  r2r::LmpcSettings wide = l1;
  wide.l1_band = 1e3;
  r2r::LmpcSettings zero = l1;
  zero.l1_band = 0.0;
  r2r::LmpcController quad(model, sc.dt), c_wide(model, sc.dt, wide), c_l1(model, sc.dt, l1), c_zero(model, sc.dt, zero);
  const r2r::Trajectory tq = r2r::run_closed_loop(sc, quad);
  const r2r::Trajectory tw = r2r::run_closed_loop(sc, c_wide);
  const r2r::Trajectory t1 = r2r::run_closed_loop(sc, c_l1);
  const r2r::Trajectory t0 = r2r::run_closed_loop(sc, c_zero);
  EXPECT_LT((tq.u - tw.u).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_EQ(t1.u, t0.u);
  EXPECT_GT((t1.u - tw.u).cwiseAbs().maxCoeff(), 1e-2);  // the L1 term does act when there is no band
  r2r::LmpcSettings bad = l1;
  bad.l1_band = -1.0;
  EXPECT_THROW({ r2r::LmpcController c(model, sc.dt, bad); }, r2r::ConfigError);
}

}  // namespace
