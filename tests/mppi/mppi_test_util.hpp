#pragma once
// Helpers shared by the MPPI tests.
#include <Eigen/Dense>
#include <vector>

#include "r2r/line.hpp"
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

}  // namespace r2r::test
