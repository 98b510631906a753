// r2r bench: time per MPPI control step on this machine, and the largest K that fits a budget.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/limits.hpp"
#include "r2r/cost.hpp"
#include "r2r/effects_model.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/mppi.hpp"
#include "r2r/prediction.hpp"

namespace r2r::app {

namespace {

struct BenchResult {
  double median_s = 0.0, p99_s = 0.0, mean_s = 0.0;
  double sampling_s = 0.0, rollout_s = 0.0, update_s = 0.0;  // per step, summed over workers
  double ess = 0.0;
};

/// Times `steps` control steps (after `warmup`) of MPPI on a uniform Table 2 line of n rollers,
/// 30 N everywhere, started 2 N off its set-point on span 1 (closed loop on the model itself).
BenchResult bench_once(const MppiSettings& s, int n, int steps, int warmup) {
  const int h = mppi_steps(s);  // reference points = Algorithm 1's H
  const LineModel model(LineParams::paper(n));
  MppiController c(model, 0.01, s, CostSpec::quadratic(bryson_q(n, 30.0, 3e5, 0.01, 1.0)));
  const Eigen::VectorXd t_ref = Eigen::VectorXd::Constant(n, 30.0);
  const Equilibrium eq = model.equilibrium(t_ref, 0.01);
  ReferencePoint rp;
  rp.v0 = 0.01;
  rp.T = eq.T;
  rp.v = eq.v;
  rp.u_eq = eq.u;
  const std::vector<ReferencePoint> refs(static_cast<std::size_t>(h), rp);
  Eigen::VectorXd x = eq.x();
  x[0] += 2.0;
  ControlInput in;
  in.x = &x;
  in.reference = refs;
  std::vector<double> t;
  t.reserve(static_cast<std::size_t>(steps));
  BenchResult r;
  for (int i = 0; i < warmup + steps; ++i) {
    const ControlOutput& o = c.step(in);
    x = model.step(x, o.u, rp.v0, 0.01);  // follow the plan so the costs stay realistic
    if (i < warmup) continue;
    t.push_back(o.compute_time_s);
    const MppiDiagnostics& d = c.last_diagnostics();
    r.sampling_s += d.time_sampling_s;
    r.rollout_s += d.time_rollout_s;
    r.update_s += d.time_update_s;
    r.ess += d.ess;
  }
  std::sort(t.begin(), t.end());
  const auto m = t.size();
  r.median_s = m % 2 ? t[m / 2] : 0.5 * (t[m / 2 - 1] + t[m / 2]);
  r.p99_s = t[std::min(m - 1, static_cast<std::size_t>(0.99 * static_cast<double>(m)))];
  for (double v : t) r.mean_s += v / static_cast<double>(m);
  r.sampling_s /= static_cast<double>(m);
  r.rollout_s /= static_cast<double>(m);
  r.update_s /= static_cast<double>(m);
  r.ess /= static_cast<double>(m);
  return r;
}

void print(const BenchResult& r, const MppiSettings& s, int n) {
  const int k = s.samples, h = mppi_steps(s);
  const double rollout_steps = static_cast<double>(k) * (h - 1);
  std::printf("K=%d H=%d N=%d threads=%d: median %.3f ms  p99 %.3f ms  mean %.3f ms\n", k, h, n, s.threads,
              1e3 * r.median_s, 1e3 * r.p99_s, 1e3 * r.mean_s);
  std::printf("  rollout-steps/s %.3g  (%.2f ns per rollout-roller-step)\n", rollout_steps / r.median_s,
              1e9 * r.median_s / (rollout_steps * n));
  if (s.uncertainty_on())
    std::printf("  uncertainty sampling: M = %d parameter sets per perturbation (%.2f ns per perturbation-set-roller-step)\n",
                s.parameter_samples, 1e9 * r.median_s / (rollout_steps * n * s.parameter_samples));
  if (s.backend == MppiBackend::kCuda)
    std::printf("  MPPI backend cuda (%s; R2R_CUDA_GRAPH=%s), normals %s; times include the transfers\n",
                mppi_cuda_device_name().c_str(), std::getenv("R2R_CUDA_GRAPH") ? std::getenv("R2R_CUDA_GRAPH") : "1",
                to_string(s.normals));
  else
    std::printf("  MPPI backend cpu, ISA path %s (isa = %s; built: %s), normals %s\n", mppi_resolve_isa(s.isa),
                to_string(s.isa), mppi_isas_built().c_str(), to_string(s.normals));
  std::printf("  per step (CPU, all workers): sampling %.3f ms  rollouts %.3f ms  update %.3f ms;  mean ESS %.0f\n",
              1e3 * r.sampling_s, 1e3 * r.rollout_s, 1e3 * r.update_s, r.ess);
}

}  // namespace

void register_bench(CLI::App& app) {
  struct Opts {
    int samples = 30000, horizon = 8, rollers = 6, threads = 1, steps = 200, warmup = 20, model_substeps = 1;
    double budget_ms = 0.0;
    std::string budget_on = "median";
    std::string normals = "box_muller";
    std::string backend = "cpu";
    std::string isa = "auto";
    std::string scenario;  // --scenario F: its [effects.*] in the rollouts (mppi+effects)
    int parameter_samples = 0;      // --parameter-samples M: the uncertainty sampling (0: off)
    double uncertainty_ea = 0.2;    // --uncertainty-ea S: its E A spread (uniform half-width)
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "bench",
      "Time MPPI control steps on this machine (a uniform Table 2 line, quadratic cost): median and\n"
      "p99 time per step and rollout-steps/s. With --budget-ms B, find the largest K whose median (or\n"
      "p99, --budget-on) fits B (how the paper chose K = 30 000 for its 10 ms period).");
  sub->add_option("-k,--samples", o->samples, "Rollouts K")->check(cli::integer_in(1, io::limits::kMaxSamples))->capture_default_str();
  sub->add_option("--horizon", o->horizon, "Control moves, as [mppi] horizon and r2r run --horizon (Algorithm 1's H = moves + 1)")
      ->check(cli::integer_in(1, io::limits::kMaxHorizon - 1))
      ->capture_default_str();
  sub->add_option("-n,--rollers", o->rollers, "Rollers / spans N")->check(cli::integer_in(1, io::limits::kMaxSpans))->capture_default_str();
  sub->add_option("-t,--threads", o->threads, "Worker threads")->check(cli::integer_in(1, io::limits::kMaxThreads))->capture_default_str();
  sub->add_option("--steps", o->steps, "Timed control steps")->check(cli::integer_in(1, 1000000))->capture_default_str();
  sub->add_option("--warmup", o->warmup, "Untimed steps first")->check(cli::integer_in(0, 1000000))->capture_default_str();
  sub->add_option("--budget-ms", o->budget_ms, "Find the largest K whose median (--budget-on) fits this budget [ms]")
      ->check(cli::finite_number(true));
  sub->add_option("--budget-on", o->budget_on,
                  "Statistic that must fit the budget: median (default: on a shared machine one preemption\n"
                  "spike decides the p99) or p99 (the tail, on a dedicated real-time machine); the result\n"
                  "warns when the other statistic disagrees by more than a factor 2")
      ->check(CLI::IsMember({"p99", "median"}))
      ->capture_default_str();
  sub->add_option("--model-substeps", o->model_substeps,
                  "Euler sub-steps of the rollout model per period ([controller] model_substeps; docs/model.md)")
      ->check(cli::integer_in(1, kMaxModelSubsteps))
      ->capture_default_str();
  sub->add_option("--normals", o->normals, "Normals from the Philox words, as [mppi] normals: box_muller or icdf16")
      ->check(CLI::IsMember({"box_muller", "icdf16"}))
      ->capture_default_str();
  sub->add_option("--backend", o->backend, "Where the step runs, as [mppi] backend: cpu or cuda (a CUDA build with a GPU)")
      ->check(CLI::IsMember({"cpu", "cuda"}))
      ->capture_default_str();
  sub->add_option("--isa", o->isa, "CPU ISA path, as [mppi] isa: auto, avx512 or portable (r2r --version lists those built)")
      ->check(CLI::IsMember({"auto", "avx512", "portable"}))
      ->capture_default_str();
  sub->add_option("--scenario", o->scenario,
                  "Roll out this scenario's line effects ([effects.*], as mppi+effects does) on its N rollers:\n"
                  "the cost of the effects against the ideal model (issue 19)")
      ->check(CLI::ExistingFile);
  sub->add_option("--parameter-samples", o->parameter_samples,
                  "The uncertainty sampling ([mppi] parameter_samples): every perturbation rolled out under M\n"
                  "drawn parameter sets (E A uniform within --uncertainty-ea); 0 = off (the default)")
      ->check(cli::integer_in(0, 64))
      ->capture_default_str();
  sub->add_option("--uncertainty-ea", o->uncertainty_ea,
                  "With --parameter-samples: the relative half-width of E A ([mppi] uncertainty_ea, uniform)")
      ->check(CLI::Range(1e-6, 0.999))
      ->capture_default_str();
  sub->callback([o] {
    MppiSettings ms;
    ms.samples = o->samples;
    ms.horizon = o->horizon;  // control moves, as MppiSettings::horizon
    const int h = mppi_steps(ms);  // Algorithm 1's H, as printed
    ms.threads = o->threads;
    ms.model_substeps = o->model_substeps;
    ms.normals = o->normals == "icdf16" ? NormalTransform::kIcdf16 : NormalTransform::kBoxMuller;
    ms.backend = o->backend == "cuda" ? MppiBackend::kCuda : MppiBackend::kCpu;
    ms.isa = o->isa == "avx512" ? MppiIsa::kAvx512 : o->isa == "portable" ? MppiIsa::kPortable : MppiIsa::kAuto;
    if (o->parameter_samples > 0) {
      ms.uncertainty_ea = {o->uncertainty_ea};
      ms.uncertainty_distribution = UncertaintyDistribution::kUniform;
      ms.parameter_samples = o->parameter_samples;
    }
    if (!o->scenario.empty()) {
      const io::ScenarioFile f = io::load_scenario(o->scenario);
      ms.effects = f.scenario.plant.effects;
      o->rollers = f.scenario.line.n();
      ms.model_substeps = std::max(ms.model_substeps, effects_min_substeps(ms.effects, 0.01));
      const LineEffects& e = ms.effects;
      std::printf("rollout effects of %s:%s%s%s%s%s (model sub-steps %d)\n", o->scenario.c_str(),
                  e.slack.enabled ? " slack" : "", rollout_effects(e).drive.lag.empty() ? "" : " lag",
                  e.rewind.enabled ? " rewind" : "", e.backlash.enabled() ? " backlash" : "",
                  rollout_effects_any(e) ? "" : " none (the ideal model)", ms.model_substeps);
    }
    const double bytes = io::mppi_workspace_bytes(ms, o->rollers);
    if (bytes > io::limits::kMaxMemoryBytes)
      throw ConfigError("-k/--horizon/-n/-t: MPPI with K = " + std::to_string(o->samples) + ", H = " +
                        std::to_string(h) + ", N = " + std::to_string(o->rollers) + " needs about " +
                        check::fmt(std::ceil(bytes / 1e6)) + " MB, must be <= " +
                        check::fmt(std::ceil(io::limits::kMaxMemoryBytes / 1e6)) + " MB");
    if (o->budget_ms <= 0.0) {
      const BenchResult r = bench_once(ms, o->rollers, o->steps, o->warmup);
      print(r, ms, o->rollers);
      return;
    }
    // Doubling, then bisection on K (to 1 %), each probe with a shorter run.
    const double budget = o->budget_ms * 1e-3;
    const int probe_steps = std::max(20, o->steps / 4);
    const bool on_median = o->budget_on == "median";
    auto fits = [&](int k) {
      MppiSettings mk = ms;
      mk.samples = k;
      const BenchResult r = bench_once(mk, o->rollers, probe_steps, 5);
      const double t = on_median ? r.median_s : r.p99_s;
      std::printf("  K=%-8d p99 %.3f ms  median %.3f ms  %s\n", k, 1e3 * r.p99_s, 1e3 * r.median_s,
                  t <= budget ? "fits" : "too slow");
      return t <= budget;
    };
    int lo = 0, hi = 1000;
    while (hi <= 50'000'000 && fits(hi)) {
      lo = hi;
      hi *= 2;
    }
    while (hi - lo > std::max(100, lo / 100)) {
      const int mid = lo + (hi - lo) / 2;
      if (fits(mid)) lo = mid; else hi = mid;
    }
    if (lo == 0) {
      std::printf("no K >= 1000 fits %s <= %.3f ms (H=%d N=%d threads=%d)\n", o->budget_on.c_str(), o->budget_ms,
                  h, o->rollers, o->threads);
      return;
    }
    std::printf("largest K with %s <= %.3f ms: %d (H=%d N=%d threads=%d)\n", o->budget_on.c_str(), o->budget_ms, lo,
                h, o->rollers, o->threads);
    ms.samples = lo;
    const BenchResult r = bench_once(ms, o->rollers, o->steps, o->warmup);
    print(r, ms, o->rollers);
    // The two statistics disagree: say what the one not decided on means at this K.
    if (r.p99_s > 2.0 * r.median_s)
      std::printf("warning: at K = %d the p99 (%.3f ms) is %.1fx the median (%.3f ms)%s: the tail is other processes' "
                  "preemptions or frequency changes more than MPPI; %s\n",
                  lo, 1e3 * r.p99_s, r.p99_s / r.median_s, 1e3 * r.median_s,
                  r.p99_s > budget ? ", above the budget" : "",
                  on_median ? "on a dedicated real-time machine decide on the tail (--budget-on p99)"
                            : "on a shared machine decide on the median (--budget-on median)");
  });
}

}  // namespace r2r::app
