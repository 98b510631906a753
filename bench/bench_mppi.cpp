// Google Benchmark of one MPPI control step over K x H x N x threads.
//
// Default (short) run: the paper point K = 30 000, H = 9, N = 6 on 1 and 2 threads, a K sweep and
// an N sweep at H = 9. The full grid K in {1k, 10k, 30k, 100k}, H in {9, 20, 50},
// N in {6, 24, 100}, threads in {1, 2} is registered when R2R_BENCH_FULL=1 is set.
// Counters per benchmark: median_ms and p99_ms of the step time, rollout-steps/s and
// ns per rollout-roller-step (the per-roller cost that should stay flat in N).
// Also the paper study's setting: target_ess = 300, quadratic + L1 (q_L1 = 100 Q_11), iterations
// 1, 3, 5 (mppi_step_ess300/...).
//   ./build/<dir>/bench/bench_mppi --benchmark_filter='K:30000/H:9/N:6'
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <string>
#include <vector>

#include "r2r/cost.hpp"
#include "r2r/mppi.hpp"

namespace {

void bm_step(benchmark::State& state, int k, int h, int n, int threads, double target_ess = 0.0, int iterations = 1) {
  const r2r::LineModel model(r2r::LineParams::paper(n));
  r2r::MppiSettings s;
  s.samples = k;
  s.horizon = h - 1;  // h = Algorithm 1's H (the benchmark's argument)
  s.threads = threads;
  s.target_ess = target_ess;
  s.iterations = iterations;
  const Eigen::VectorXd q = r2r::bryson_q(n, 30.0, 3e5, 0.01, 1.0);
  // The paper study's setting (target_ess, iterations) uses the L1 cost at q_L1 = 100 Q_11.
  r2r::MppiController c(model, 0.01, s,
                        target_ess > 0.0 ? r2r::CostSpec::quadratic_l1(q, 100.0 * q[0]) : r2r::CostSpec::quadratic(q));
  const r2r::Equilibrium eq = model.equilibrium(Eigen::VectorXd::Constant(n, 30.0), 0.01);
  r2r::ReferencePoint rp;
  rp.v0 = 0.01;
  rp.T = eq.T;
  rp.v = eq.v;
  rp.u_eq = eq.u;
  const std::vector<r2r::ReferencePoint> refs(static_cast<std::size_t>(h), rp);
  Eigen::VectorXd x = eq.x();
  x[0] += 2.0;
  r2r::ControlInput in;
  in.x = &x;
  in.reference = refs;
  for (int i = 0; i < 3; ++i) c.step(in);  // warm up
  std::vector<double> t;
  t.reserve(4096);
  for (auto _ : state) {
    const r2r::ControlOutput& o = c.step(in);
    benchmark::DoNotOptimize(o.u.data());
    t.push_back(o.compute_time_s);
    state.SetIterationTime(o.compute_time_s);
  }
  std::sort(t.begin(), t.end());
  const std::size_t m = t.size();
  const double med = t[m / 2], p99 = t[std::min(m - 1, static_cast<std::size_t>(0.99 * static_cast<double>(m)))];
  const double rs = static_cast<double>(k) * (h - 1);
  state.counters["median_ms"] = 1e3 * med;
  state.counters["p99_ms"] = 1e3 * p99;
  state.counters["p99_over_median"] = p99 / med;
  state.counters["rollout_steps_per_s"] = rs / med;
  state.counters["ns_per_roller_step"] = 1e9 * med / (rs * n);
}

void add(int k, int h, int n, int threads) {
  const std::string name = "mppi_step/K:" + std::to_string(k) + "/H:" + std::to_string(h) + "/N:" +
                           std::to_string(n) + "/threads:" + std::to_string(threads);
  auto* b = benchmark::RegisterBenchmark(name.c_str(), [=](benchmark::State& st) { bm_step(st, k, h, n, threads); });
  b->UseManualTime()->Unit(benchmark::kMillisecond);
  const double work = static_cast<double>(k) * (h - 1) * n;  // rollout-roller-steps per control step
  if (work > 5e7) b->Iterations(5); else if (work > 5e6) b->MinTime(0.3); else b->MinTime(0.5);
}

// target_ess = 300 with quadratic + L1 (q_L1 = 100 Q_11), the setting of the paper study.
void add_ess(int iterations, int threads) {
  const std::string name = "mppi_step_ess300/iterations:" + std::to_string(iterations) +
                           "/K:30000/H:9/N:6/threads:" + std::to_string(threads);
  auto* b = benchmark::RegisterBenchmark(name.c_str(), [=](benchmark::State& st) { bm_step(st, 30000, 9, 6, threads, 300.0, iterations); });
  b->UseManualTime()->Unit(benchmark::kMillisecond)->MinTime(0.5);
}

const bool kRegistered = [] {
  const char* full = std::getenv("R2R_BENCH_FULL");
  if (full && std::string(full) == "1") {
    for (int threads : {1, 2})
      for (int n : {6, 24, 100})
        for (int h : {9, 20, 50})
          for (int k : {1000, 10000, 30000, 100000}) add(k, h, n, threads);
    return true;
  }
  add(30000, 9, 6, 1);
  add(30000, 9, 6, 2);
  for (int k : {1000, 10000, 100000}) add(k, 9, 6, 1);
  for (int n : {24, 100}) add(30000, 9, n, 1);
  add(30000, 20, 6, 1);
  for (int it : {1, 3, 5}) add_ess(it, 1);
  add_ess(3, 2);
  return true;
}();

}  // namespace
