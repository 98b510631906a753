// The dense LMPC's rate rows (LmpcSettings::rate_limit, scripts/mutants.txt lmpc_rate_row_sign)
// by a property of convex optimisation: a constraint that the unconstrained optimum satisfies
// does not move the optimum. The plan of the LMPC without a rate limit is computed first; with a
// rate limit 1.5 times above the largest move that plan makes (its first move from u_eq, the
// drive's history, included), the QP has the same solution, so the plan must be the same. Rows
// that constrained anything other than u_k - u_{k-1} (e.g. a sum of moves, which is large when
// the plan stays away from u_eq) would bind and change it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "r2r/lmpc.hpp"
#include "r2r/simulation.hpp"

namespace {

TEST(MutationLmpcRate, NonBindingRateLimitLeavesThePlanUnchanged) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  const int n = model.n();
  const r2r::ReferencePoint ref = sc.reference().at(0.0);
  Eigen::VectorXd x(2 * n);
  x << ref.T, ref.v;
  x[1] -= 8.0;  // span 2 slack by 8 N: the plan holds torques away from u_eq over the horizon
  x[3] += 4.0;
  std::vector<r2r::ReferencePoint> refs(40, ref);

  r2r::LmpcSettings s;
  s.solver = r2r::LmpcSolver::kDense;
  r2r::LmpcController free_rate(model, sc.dt, s);
  const auto& o_free = free_rate.step({0.0, &x, refs});
  ASSERT_EQ(o_free.status, r2r::ControlStatus::kOk);
  const Eigen::MatrixXd plan = free_rate.diagnostics().plan;
  const int H = static_cast<int>(plan.rows());
  double max_move = 0.0, max_dev = 0.0;
  for (int k = 0; k < H; ++k)
    for (int i = 0; i < n; ++i) {
      const double prev = k == 0 ? ref.u_eq[i] : plan(k - 1, i);
      max_move = std::max(max_move, std::abs(plan(k, i) - prev));
      max_dev = std::max(max_dev, std::abs(plan(k, i) - ref.u_eq[i]));
    }
  ASSERT_GT(max_move, 1e-3) << "the state offset must make the plan move";

  s.rate_limit = {1.5 * max_move / sc.dt};  // [N m/s]: every move of the plan stays inside it
  r2r::LmpcController limited(model, sc.dt, s);
  const auto& o_lim = limited.step({0.0, &x, refs});
  ASSERT_EQ(o_lim.status, r2r::ControlStatus::kOk);
  const Eigen::MatrixXd plan_lim = limited.diagnostics().plan;
  ASSERT_EQ(plan_lim.rows(), H);
  for (int k = 0; k < H; ++k)
    for (int i = 0; i < n; ++i)
      EXPECT_NEAR(plan_lim(k, i), plan(k, i), 1e-7 * (1.0 + max_dev)) << "move " << k << " roller " << i + 1;
}

}  // namespace
