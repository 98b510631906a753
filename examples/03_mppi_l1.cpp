// Example 3: the README's snippet. MPPI with the L1 tension term (cost 14.B) on the paper's
// tension-step case, with 3 iterations per step and the temperature set for an effective sample
// size of 300 (docs/results.md), driven by the core library's closed loop.
#include <cstdio>

#include "r2r/cost.hpp"
#include "r2r/metrics.hpp"
#include "r2r/mppi.hpp"
#include "r2r/simulation.hpp"

int main() {
  r2r::Scenario sc = r2r::paper_tension_step();
  r2r::LineModel model(sc.line);
  r2r::MppiSettings s;  // K = 30000, H = 9, lambda = nu = 1
  s.iterations = 3;
  s.target_ess = 300;
  const Eigen::VectorXd q = r2r::bryson_q(6, 30.0, 3e5, 0.01, 1.0);
  r2r::MppiController mppi(model, sc.dt, s, r2r::CostSpec::quadratic_l1(q, 100 * q[0]));
  const r2r::Trajectory tr = r2r::run_closed_loop(sc, mppi);
  const r2r::RunMetrics m = r2r::compute_metrics(tr, sc);
  std::printf("average convergence time %.2f s, average maximum deviation %.2f %% (paper: 0.18 s, 4.71 %%)\n",
              m.mean_convergence_time, m.mean_max_deviation_pct);
  return m.unsettled_spans == 0 ? 0 : 1;
}
