// Example 02: a user-defined MPPI cost term, written against the batched interface.
//
// Slack is worse than over-tension on many webs (wrinkles, lost registration), so this term
// penalises only the tension *below* its reference, quadratically beyond a dead band:
//     c(x) = sum_i max(0, (T_ref_i - band) - T_i)^2          [N^2]
// The controller calls evaluate() once per block of samples and time step with struct-of-arrays
// floats (tension of span i for sample s at b.T(i)[s]); write plain loops over s and the
// compiler vectorises them. Then run the paper's tension-step scenario in closed loop with the
// quadratic cost plus this term and print the paper's metrics.
//
//   ./build/<dir>/example_02_custom_cost [K] [threads]
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "r2r/cost.hpp"
#include "r2r/metrics.hpp"
#include "r2r/mppi.hpp"
#include "r2r/simulation.hpp"

namespace {

class SlackPenalty final : public r2r::CostTerm {
 public:
  explicit SlackPenalty(double band) : band_(static_cast<float>(band)) {}
  std::string name() const override { return "slack"; }
  void evaluate(const r2r::CostBatch& b, float* out) const override {
    for (int s = 0; s < b.count; ++s) out[s] = 0.0f;
    for (int i = 0; i < b.n; ++i) {
      const float floor = b.x_ref[i] - band_;  // [N]
      const float* t = b.T(i);
      for (int s = 0; s < b.count; ++s) {
        const float e = floor - t[s];
        out[s] += e > 0.0f ? e * e : 0.0f;
      }
    }
  }

 private:
  float band_;
};

}  // namespace

int main(int argc, char** argv) {
  const int k = argc > 1 ? std::atoi(argv[1]) : 10000;
  const int threads = argc > 2 ? std::atoi(argv[2]) : 1;
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);

  r2r::MppiSettings s;  // the defaults: dt integration, deviation control cost, lambda = nu = 1
  s.samples = k;
  s.threads = threads;
  r2r::CostSpec cost = r2r::CostSpec::quadratic(r2r::bryson_q(model.n(), 30.0, 3e5, 0.01, 1.0));
  cost.add(std::make_shared<SlackPenalty>(0.25), 300.0);  // weight 300 N^-2 below T_ref - 0.25 N

  r2r::MppiController mppi(model, sc.dt, s, cost);
  const r2r::Trajectory tr = r2r::run_closed_loop(sc, mppi);
  const r2r::RunMetrics m = r2r::compute_metrics(tr, sc);

  std::printf("MPPI (quadratic + slack term), K = %d, %d thread(s), %s\n", k, threads, sc.name.c_str());
  std::printf("span  conv.time[s]  max.dev[%%]  final T[N]  T_ref[N]\n");
  const int last = tr.steps() - 1;
  for (const auto& sp : m.spans)
    std::printf("%4d  %11.2f%s  %10.2f  %10.2f  %8.2f\n", sp.span, sp.convergence_time, sp.settled ? " " : "*",
                sp.max_deviation_pct, tr.x(last, sp.span - 1), tr.x_ref(last, sp.span - 1));
  std::printf("mean convergence %.2f s, mean max deviation %.2f %%  (* = not settled)\n", m.mean_convergence_time,
              m.mean_max_deviation_pct);
  const r2r::MppiDiagnostics& d = mppi.last_diagnostics();
  std::printf("last step: ESS %.0f, cost shares:", d.ess);
  for (std::size_t j = 0; j < d.term_names.size(); ++j) std::printf(" %s %.2f", d.term_names[j].c_str(), d.term_share[j]);
  std::printf("\n");
  return 0;
}
