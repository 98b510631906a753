#pragma once
// Helpers shared by the MPPI tests.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "r2r/line.hpp"
#include "r2r/mppi.hpp"
#include "r2r/reference.hpp"

namespace r2r::test {

/// A reference point at the equilibrium of set-points T_ref and unwind speed v0.
inline ReferencePoint eq_point(const LineModel& model, const Eigen::VectorXd& T_ref, double v0, double t = 0.0) {
  const Equilibrium e = model.equilibrium(T_ref, v0);
  ReferencePoint p;
  p.t = t;
  p.v0 = v0;
  p.T = e.T;
  p.v = e.v;
  p.u_eq = e.u;
  return p;
}

inline std::vector<ReferencePoint> constant_reference(const ReferencePoint& p, int h) {
  return std::vector<ReferencePoint>(static_cast<std::size_t>(h), p);
}

/// The six set-points of the paper's tension-step case before the step.
inline Eigen::VectorXd paper_tensions() {
  Eigen::VectorXd t(6);
  t << 28, 36, 20, 40, 24, 32;
  return t;
}

/// The fast controller against the oracle on the same noise over `steps` steps, each from the
/// oracle's nominal, to the stated float tolerance: every S_k finite and within 2e-4 relative
/// (+1e-4) of the oracle's, the torque within 5e-3 (1 + |u|) N m. worst (nullable): the largest
/// relative cost error. Call it under ASSERT_NO_FATAL_FAILURE.
inline void expect_fast_matches_oracle(MppiController& fast, MppiReferenceController& oracle, const ControlInput& in,
                                       const std::string& name, double* worst = nullptr, int steps = 3) {
  for (int step = 0; step < steps; ++step) {
    fast.set_nominal(oracle.nominal());
    const Eigen::VectorXd uf = fast.step(in).u;
    const Eigen::VectorXd ur = oracle.step(in).u;
    ASSERT_EQ(fast.last_diagnostics().status, ControlStatus::kOk) << name;
    const auto Sf = fast.last_costs();
    const auto& Sr = oracle.last_costs();
    std::size_t finite = 0;
    for (std::size_t k = 0; k < Sf.size(); ++k) {
      ASSERT_NEAR(Sf[k], Sr[k], 2e-4 * std::abs(Sr[k]) + 1e-4) << name << " step " << step << " k " << k;
      finite += std::isfinite(Sr[k]) ? 1 : 0;
      if (worst) *worst = std::max(*worst, std::abs(Sf[k] - Sr[k]) / (std::abs(Sr[k]) + 1e-12));
    }
    EXPECT_EQ(finite, Sf.size()) << name;
    for (int r = 0; r < uf.size(); ++r) EXPECT_NEAR(uf[r], ur[r], 5e-3 * (1.0 + std::abs(ur[r]))) << name << " r " << r;
  }
}

}  // namespace r2r::test
