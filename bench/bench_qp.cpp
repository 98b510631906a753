// QP solver benchmarks (docs/baselines.md has the figures and the commands).
//
//  * BM_PaperLmpc/<scenario>/<variant>/<warm>: the LMPC in closed loop on the paper's case studies
//    (N = 6, H = 9: 54 variables with box constraints; lmpc-l1: 108 variables, 108 rows). One
//    benchmark iteration is one whole 3 s run (300 control steps, plant included); the counters
//    are per QP solve / per control step over all runs: median, p99 and max, in microseconds.
//    umax: torque limit [N m]; the default 50 is rarely reached, 10 (tension step) and 30 (speed-up)
//    keep the bounds active through the transients.
//    Targets (lmpc, warm): median <= 20 us, p99 <= 200 us per solve.
//  * BM_QpGrowth/<N>/<H>: growth with line size and horizon: the condensed QP of an N-roller
//    paper line (a 24 N set-point step on the middle span, so torque bounds are active), solved
//    repeatedly through LmpcController::step with the same input. Counters: QP solve time,
//    iterations, active constraints, and the one-off build (linearise + condense + factorise).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <vector>

#include "r2r/line_generator.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/simulation.hpp"

namespace {

// CPU time of this thread [s]: on a shared machine the wall clock also counts the other jobs.
double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double quantile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double h = (static_cast<double>(v.size()) - 1.0) * p;
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (h - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// Wraps an LmpcController to record its per-step diagnostics.
class Recorder final : public r2r::Controller {
 public:
  explicit Recorder(r2r::LmpcController& c) : c_(c) {
    qp_.reserve(1 << 16);
    step_.reserve(1 << 16);
  }
  std::string name() const override { return c_.name(); }
  int n() const override { return c_.n(); }
  int horizon() const override { return c_.horizon(); }
  void reset() override { c_.reset(); }
  const r2r::ControlOutput& step(const r2r::ControlInput& in) override {
    const auto& out = c_.step(in);
    const auto& d = c_.diagnostics();
    if (!d.relinearized) qp_.push_back(d.qp_solve_time_s);  // steps that rebuilt the QP are in step_
    step_.push_back(out.compute_time_s);
    iterations_ += d.qp_iterations;
    max_active_ = std::max(max_active_, d.active_constraints);
    constrained_ += d.active_constraints > 0;
    ++steps_;
    return out;
  }
  std::vector<double> qp_, step_;
  long iterations_ = 0, steps_ = 0, constrained_ = 0;
  int max_active_ = 0;

 private:
  r2r::LmpcController& c_;
};

void BM_PaperLmpc(benchmark::State& state) {
  const r2r::Scenario sc = state.range(0) == 0 ? r2r::paper_tension_step() : r2r::paper_speed_up();
  const r2r::LineModel model(sc.line);
  r2r::LmpcSettings s;
  s.variant = state.range(1) == 0 ? r2r::LmpcVariant::kQuadratic : r2r::LmpcVariant::kL1;
  s.warm_start = state.range(2) != 0;
  const double umax = static_cast<double>(state.range(3));  // [N m] torque limit +-umax
  s.u_min = {-umax};
  s.u_max = {umax};
  r2r::LmpcController c(model, sc.dt, s);
  Recorder rec(c);
  for (auto _ : state) {
    const r2r::Trajectory tr = r2r::run_closed_loop(sc, rec);
    benchmark::DoNotOptimize(tr.x.data());
  }
  state.SetLabel(sc.name + " " + c.name() + (s.warm_start ? " warm" : " cold") + " |u|<=" + std::to_string(state.range(3)));
  state.counters["constrained_steps_pct"] = 100.0 * static_cast<double>(rec.constrained_) / static_cast<double>(std::max(1L, rec.steps_));
  state.counters["qp_median_us"] = 1e6 * quantile(rec.qp_, 0.5);
  state.counters["qp_p99_us"] = 1e6 * quantile(rec.qp_, 0.99);
  state.counters["qp_max_us"] = 1e6 * quantile(rec.qp_, 1.0);
  state.counters["step_median_us"] = 1e6 * quantile(rec.step_, 0.5);
  state.counters["step_p99_us"] = 1e6 * quantile(rec.step_, 0.99);
  state.counters["mean_iter"] = static_cast<double>(rec.iterations_) / static_cast<double>(std::max(1L, rec.steps_));
  state.counters["max_active"] = rec.max_active_;
}
BENCHMARK(BM_PaperLmpc)
    ->ArgNames({"scenario", "l1", "warm", "umax"})
    ->Args({0, 0, 1, 50})
    ->Args({1, 0, 1, 50})
    ->Args({0, 0, 1, 10})
    ->Args({1, 0, 1, 30})
    ->Args({0, 0, 0, 10})
    ->Args({1, 0, 0, 30})
    ->Args({0, 1, 1, 50})
    ->Args({1, 1, 1, 50})
    ->Args({0, 1, 0, 50})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

void BM_QpGrowth(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0)), H = static_cast<int>(state.range(1));
  const r2r::LineModel model(r2r::LineParams::paper(n));
  const double v0 = 0.01, dt = 0.01;
  Eigen::VectorXd T_old = Eigen::VectorXd::Constant(n, 30.0), T_new = T_old;
  T_new(n / 2) += 24.0;  // [N] the paper's 24 N step, on the middle span
  const r2r::Equilibrium e_old = model.equilibrium(T_old, v0), e_new = model.equilibrium(T_new, v0);
  r2r::LmpcSettings s;
  s.horizon = H;
  s.u_min = {-20.0};
  s.u_max = {20.0};
  r2r::LmpcController c(model, dt, s);
  std::vector<r2r::ReferencePoint> ref(static_cast<std::size_t>(c.horizon()),
                                       r2r::ReferencePoint{0.0, v0, e_new.T, e_new.v, e_new.u});
  Eigen::VectorXd x = e_old.x();
  c.step({0.0, &x, ref});  // linearise, condense, factorise (one-off)
  const double build_s = c.diagnostics().build_time_s;
  std::vector<double> qp;
  int iters = 0, active = 0;
  for (auto _ : state) {
    const auto& out = c.step({0.0, &x, ref});
    benchmark::DoNotOptimize(out.u.data());
    qp.push_back(c.diagnostics().qp_solve_time_s);
    iters = c.diagnostics().qp_iterations;
    active = c.diagnostics().active_constraints;
  }
  state.counters["vars"] = n * H;
  state.counters["qp_median_us"] = 1e6 * quantile(qp, 0.5);
  state.counters["qp_p99_us"] = 1e6 * quantile(qp, 0.99);
  state.counters["iterations"] = iters;
  state.counters["active"] = active;
  state.counters["build_ms"] = 1e3 * build_s;
}
BENCHMARK(BM_QpGrowth)
    ->ArgNames({"N", "H"})
    ->ArgsProduct({{6, 24, 100}, {9, 20, 50}})
    ->Unit(benchmark::kMicrosecond)
    ->MinTime(0.5);

// BM_LmpcPath/<N>/<l1>/<sparse>/<warm>: one LMPC step on a generated N-span line (r2r scenario rules,
// seed 1, tension-step event) in closed loop on the noiseless model from a state 2 N off on every
// stepped span, the event applied: the QP has active torque bounds and, for lmpc-l1, active L1
// pairs. One benchmark iteration = one control step (warm-started from the previous one). Counters:
// per-step median / p99 / max [us] wall clock, median / p99 thread CPU time [us] and mean QP
// iterations. warm = 0: LmpcSettings::warm_start off (the sparse path then starts cold every step).
/// The generated N-span tension-step line of the LMPC benchmarks (r2r scenario rules, seed 1).
r2r::Scenario generated_line(int n) {
  r2r::LineGeneratorSettings gs;
  gs.spans = n;
  return r2r::generate_line(gs);
}

/// Their LMPC: with the exact L1 term where l1, warm-started where warm.
r2r::LmpcSettings bench_lmpc(bool l1, r2r::LmpcSolver solver, bool warm) {
  r2r::LmpcSettings s;
  s.variant = l1 ? r2r::LmpcVariant::kL1 : r2r::LmpcVariant::kQuadratic;
  s.solver = solver;
  s.warm_start = warm;
  return s;
}

void BM_LmpcPath(benchmark::State& state) {
  const r2r::Scenario sc = generated_line(static_cast<int>(state.range(0)));
  const r2r::LineModel model(sc.line);
  r2r::LmpcSettings s = bench_lmpc(state.range(1) != 0, state.range(2) ? r2r::LmpcSolver::kSparse : r2r::LmpcSolver::kDense,
                                   state.range(3) != 0);
  s.u_min = {-20.0};
  s.u_max = {20.0};
  r2r::LmpcController c(model, sc.dt, s);
  const r2r::Reference ref = sc.reference();
  const r2r::ReferencePoint after = ref.at(1.0);
  std::vector<r2r::ReferencePoint> refs(static_cast<std::size_t>(c.horizon()), after);
  Eigen::VectorXd x = sc.initial_state();
  std::vector<double> t, cpu;
  long iters = 0;
  int k = 0;
  for (auto _ : state) {
    const double c0 = thread_cpu_s();
    const auto& out = c.step({0.0, &x, refs});
    cpu.push_back(thread_cpu_s() - c0);
    x = model.step(x, out.u, after.v0, sc.dt);
    if (++k % 50 == 0) x = sc.initial_state();  // keep the transient going
    t.push_back(out.compute_time_s);
    iters += c.diagnostics().qp_iterations;
  }
  state.SetLabel(std::string(c.sparse() ? "sparse " : "dense ") + c.name() + (s.warm_start ? " warm" : " cold"));
  state.counters["cpu_median_us"] = 1e6 * quantile(cpu, 0.5);
  state.counters["cpu_p99_us"] = 1e6 * quantile(cpu, 0.99);
  state.counters["median_us"] = 1e6 * quantile(t, 0.5);
  state.counters["p99_us"] = 1e6 * quantile(t, 0.99);
  state.counters["max_us"] = 1e6 * quantile(t, 1.0);
  state.counters["mean_iter"] = static_cast<double>(iters) / static_cast<double>(std::max<std::size_t>(1, t.size()));
}
BENCHMARK(BM_LmpcPath)
    ->ArgNames({"N", "l1", "sparse", "warm"})
    ->ArgsProduct({{6, 12, 24, 48, 100, 200}, {0, 1}, {0, 1}, {1}})
    ->ArgsProduct({{6, 24, 100, 200}, {0, 1}, {1}, {0}})
    ->Unit(benchmark::kMicrosecond)
    ->MinTime(0.3);

// BM_LmpcScenario/<N>/<l1>/<warm>: one whole closed-loop run (plant noise on, the event, 300 steps)
// of the sparse LMPC on the generated N-span tension-step line (seed 1), as `r2r run` and the
// scaling study do it. Counters per control step: median / p99 step time [us] (wall), mean QP
// iterations, the share of steps that re-linearised.
void BM_LmpcScenario(benchmark::State& state) {
  const r2r::Scenario sc = generated_line(static_cast<int>(state.range(0)));
  const r2r::LineModel model(sc.line);
  const r2r::LmpcSettings s = bench_lmpc(state.range(1) != 0, r2r::LmpcSolver::kSparse, state.range(2) != 0);
  r2r::LmpcController c(model, sc.dt, s);
  Recorder rec(c);
  for (auto _ : state) {
    const r2r::Trajectory tr = r2r::run_closed_loop(sc, rec);
    benchmark::DoNotOptimize(tr.x.data());
  }
  state.SetLabel(std::string("sparse ") + c.name() + (s.warm_start ? " warm" : " cold"));
  state.counters["step_median_us"] = 1e6 * quantile(rec.step_, 0.5);
  state.counters["step_p99_us"] = 1e6 * quantile(rec.step_, 0.99);
  state.counters["mean_iter"] = static_cast<double>(rec.iterations_) / static_cast<double>(std::max(1L, rec.steps_));
  state.counters["relin_pct"] = 100.0 * (1.0 - static_cast<double>(rec.qp_.size()) / static_cast<double>(std::max(1L, rec.steps_)));
}
BENCHMARK(BM_LmpcScenario)
    ->ArgNames({"N", "l1", "warm"})
    ->ArgsProduct({{24, 100}, {0, 1}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace
