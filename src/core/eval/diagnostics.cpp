// Run findings in words (include/r2r/diagnostics.hpp).
#include "r2r/diagnostics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include "eval/limit_of.hpp"

namespace r2r {
namespace {

std::string fmt(const char* f, double a, double b = 0.0, double c = 0.0) {
  char buf[512];
  std::snprintf(buf, sizeof buf, f, a, b, c);
  return buf;
}

using eval_detail::limit_of;  // eval/limit_of.hpp

bool at(double u, double lim) { return std::isfinite(lim) && std::abs(u - lim) <= 1e-9 * std::max(1.0, std::abs(lim)); }

}  // namespace

std::vector<RunFinding> run_findings(const Trajectory& tr, const RunMetrics& m, const TorqueBounds& limits) {
  std::vector<RunFinding> out;
  const int steps = tr.steps();
  const std::string of = " of " + std::to_string(steps) + " steps";
  int count[5] = {0, 0, 0, 0, 0};
  for (const ControlStatus s : tr.status) {
    const auto i = static_cast<std::size_t>(s);
    if (i < 5) ++count[i];
  }
  const auto status = [&](ControlStatus s) { return count[static_cast<std::size_t>(s)]; };
  if (const int c = status(ControlStatus::kWeightCollapse); c > 0)
    out.push_back({"weight_collapse", c,
                   "weight collapse on " + std::to_string(c) + of +
                       ": MPPI's weights fell on about one sample (effective sample size near 1), so its update "
                       "was nearly best-of-K; remedy: a temperature by target ESS (--target-ess 300, [mppi] "
                       "target_ess) or a larger --lambda"});
  if (const int c = status(ControlStatus::kSolverFailed); c > 0)
    out.push_back({"solver_failed", c,
                   "solver failed on " + std::to_string(c) + of +
                       ": the controller sent its safe control instead of a plan; check the torque limits "
                       "against the set-points and the solver settings ([lmpc] qp_max_iter, time_limit_s)"});
  if (const int c = status(ControlStatus::kMaxIterations); c > 0)
    out.push_back({"max_iterations", c,
                   "the optimiser stopped at its iteration or time limit on " + std::to_string(c) + of +
                       " (its iterate was used); remedy: raise [lmpc] qp_max_iter or time_limit_s"});
  if (const int c = status(ControlStatus::kInvalidState); c > 0)
    out.push_back({"invalid_state", c,
                   "invalid measurement on " + std::to_string(c) + of +
                       ": a non-finite or out-of-range state reached the controller, which held its safe control"});
  if (m.compute.deadline_misses > 0)
    out.push_back({"deadline_misses", m.compute.deadline_misses,
                   std::to_string(m.compute.deadline_misses) + of +
                       fmt(" took longer than the deadline (%.3g ms; p99 %.3g ms): on a line these would be late "
                           "torques; remedy: fewer samples (r2r bench --budget-ms %.3g finds the largest K "
                           "that fits), a shorter horizon or more threads",
                           1e3 * m.compute.deadline, 1e3 * m.compute.p99, 1e3 * m.compute.deadline)});
  if (!limits.lo.empty() || !limits.hi.empty()) {
    int any = 0, worst = -1, worst_count = 0;
    for (int k = 0; k < steps; ++k) {
      bool sat = false;
      for (int i = 0; i < tr.n; ++i) {
        const double u = tr.u(k, i);
        sat = sat || at(u, limit_of(limits.lo, i)) || at(u, limit_of(limits.hi, i));
      }
      any += sat ? 1 : 0;
    }
    for (int i = 0; i < tr.n; ++i) {
      int c = 0;
      for (int k = 0; k < steps; ++k)
        c += at(tr.u(k, i), limit_of(limits.lo, i)) || at(tr.u(k, i), limit_of(limits.hi, i)) ? 1 : 0;
      if (c > worst_count) {
        worst_count = c;
        worst = i;
      }
    }
    if (any > 0)
      out.push_back({"torque_saturation", any,
                     "torque saturation on " + std::to_string(any) + of + " (roller " + std::to_string(worst + 1) +
                         fmt(" most often: %.1f %% of the steps): the controller asked for more torque than "
                             "its limits allow; a softer set-point change, a larger control weight (r_scale) or "
                             "stronger drives",
                             100.0 * worst_count / std::max(1, steps))});
  }
  return out;
}

}  // namespace r2r
