// Fast CPU MPPI (Algorithm 1, eqs. 8-13): the controller. step() runs the phases over one
// workspace (workspace.hpp): prepare, sample and roll out, temperature, weights, update, shift.
// The phases: sampling.cpp, rollout*.cpp, weights.cpp, regenerate.cpp.
#include <algorithm>
#include <cmath>
#include <limits>

#include "r2r/diagnostics.hpp"
#include "r2r/effects_model.hpp"
#include "r2r/error.hpp"
#include "r2r/mppi.hpp"
#include "r2r/per_roller.hpp"
#include "common.hpp"
#include "rollout.hpp"
#include "sampling.hpp"
#include "uncertainty.hpp"
#include "weights.hpp"
#include "backend/cuda/engine.hpp"
#include "util/thread_pool.hpp"

namespace r2r {

using mppi_detail::seconds;
using Clock = std::chrono::steady_clock;

struct MppiController::Impl {
  mppi_detail::Workspace ws;
  ThreadPool pool;
  bool have_good = false;
  bool remedy_active = false;  // on_collapse remedy applies to the next step
  ControlOutput out;
  MppiDiagnostics diag;

  Impl(const LineModel& m, double dt, MppiSettings st, CostSpec cs)
      : ws(m, dt, std::move(st), std::move(cs)), pool(ws.settings.threads) {
    out.u = Eigen::VectorXd::Zero(ws.n);
    diag.controls = Eigen::MatrixXd::Zero(ws.h - 1, ws.n);
    for (const auto& e : ws.cost.stage) diag.term_names.push_back(e.term->name());
    if (!ws.terminal_uses_stage)
      for (const auto& e : ws.cost.terminal) diag.term_names.push_back("phi:" + e.term->name());
    diag.term_names.push_back("control");
    diag.term_share.assign(diag.term_names.size(), 0.0);
    // Drive limits (off by default): the per-roller rate step and the rollouts' start torque.
    ws.drive_clamp = !ws.settings.rate_limit.empty() || ws.settings.input_delay;
    rate_step = expand_per_roller(ws.settings.rate_limit, ws.n, std::numeric_limits<double>::infinity()) * ws.dt;
    ws.rate_step.resize(static_cast<std::size_t>(ws.n));
    for (int r = 0; r < ws.n; ++r) ws.rate_step[static_cast<std::size_t>(r)] = static_cast<float>(rate_step[r]);
    ws.u_start.assign(static_cast<std::size_t>(ws.n), 0.0f);
    u_start.setZero(ws.n);
    // Line effects in the rollouts (settings.effects): their hidden states, reconstructed.
    if (ws.fx)
      observer = std::make_unique<EffectsObserver>(ws.model.params(), ws.settings.effects, ws.dt, ws.settings.effects_oracle);
    // ---- CUDA backend (settings.backend = cuda): the whole step on the device ----
    if (ws.settings.backend == MppiBackend::kCuda) engine = mppi_cuda::make_cuda_engine(mppi_cuda::make_engine_config(ws));
  }
  std::unique_ptr<mppi_cuda::Engine> engine;  // null on the CPU backend
  std::unique_ptr<EffectsObserver> observer;  // null without line effects in the rollouts

  /// The rollouts' start with the line effects: virtual tensions, applied torques, radius, shaft.
  void prepare_effects(const ControlInput& in) {
    const EffectsState& e = observer->update(in);
    const int n = ws.n;
    for (int r = 0; r < n; ++r) {
      ws.fx_x0[static_cast<std::size_t>(r)] = static_cast<float>(ws.fx_slack ? e.tension[r] : (*in.x)[r]);
      ws.fx_x0[static_cast<std::size_t>(n + r)] = static_cast<float>((*in.x)[n + r]);
      ws.fx_s0[static_cast<std::size_t>(r)] = static_cast<float>(e.applied[r]);
    }
    if (ws.fx_ir >= 0) ws.fx_s0[static_cast<std::size_t>(ws.fx_ir)] = static_cast<float>(e.rewind_radius);
    for (Eigen::Index j = 0; j < e.twist.size(); ++j) {
      ws.fx_s0[static_cast<std::size_t>(ws.fx_ibl + 2 * j)] = static_cast<float>(e.motor_speed[j]);
      ws.fx_s0[static_cast<std::size_t>(ws.fx_ibl + 2 * j + 1)] = static_cast<float>(e.twist[j]);
    }
  }

  /// The step on the CUDA engine: the input checks, reference rows, start torque, diagnostics,
  /// collapse tracking and fault handling are the CPU path's own (below); sampling, rollouts,
  /// temperature, weights, update, iterations and the shift run on the device (backend/cuda/engine.cu).
  const ControlOutput& device_step(const ControlInput& in, Clock::time_point t0) {
    if (ws.drive_clamp) start_torque(in);
    mppi_cuda::StepInput si;
    si.x_measured = ws.x_measured.data();
    si.x_ref = ws.x_ref.data();
    si.v0 = ws.v0.data();
    si.u_eq = ws.u_eq_d.data();
    si.u_start = u_start.data();
    si.step = ws.step_count;
    si.search = uses_temperature_search();
    si.search_target = search_target();
    si.ess_at_lambda = remedy_active;
    const mppi_cuda::StepResult& r = engine->step(si);
    if (r.device_error) {
      safe_output(in, ControlStatus::kSolverFailed);
      out.iterations = 0;
      return finish(t0);
    }
    mppi_detail::Combined c;
    c.min = r.min_cost;
    c.mean = r.mean_cost;
    c.sum_w = r.sum_w;
    c.sum_w2 = r.sum_w2;
    c.ok = r.ok;
    for (std::size_t q = 0; q < diag.term_share.size(); ++q) diag.term_share[q] = r.parts[q];
    record_weights(c, r.temperature);
    out.iterations = r.iterations;
    ControlStatus status = r.ok ? ControlStatus::kOk : ControlStatus::kSolverFailed;
    for (int i = 0; i < ws.h - 1; ++i)
      for (int q = 0; q < ws.n; ++q) diag.controls(i, q) = r.controls[static_cast<std::size_t>(i * ws.n + q)];
    const int first = ws.settings.input_delay ? 1 : 0;
    for (int q = 0; q < ws.n; ++q) out.u[q] = diag.controls(first, q);
    if (!out.u.allFinite()) {
      safe_output(in, ControlStatus::kSolverFailed);
      status = ControlStatus::kSolverFailed;
    } else {
      have_good = true;
    }
    out.status = status;
    out.cost = diag.min_cost;
    track_collapse(remedy_active ? r.ess_at_lambda : diag.ess);
    return finish(t0);
  }
  bool have_last = false;  // out.u holds the last emitted torque (a step since reset())
  Eigen::VectorXd u_start;  // this step's start torque (double; ws.u_start in float)
  Eigen::VectorXd rate_step;        // rate_limit dt (double; ws.rate_step in float)

  /// Drive limits: the start torque of this step, and the nominal clamped along the horizon to
  /// the rate limit from it (the first control pinned under the delay), in double. Used before
  /// sampling (so that the zero-noise rollout is feasible) and after the update (which is a
  /// weighted mean of feasible sequences, so this only removes float round-off).
  void start_torque(const ControlInput& in) {
    for (int r = 0; r < ws.n; ++r) {
      const auto ur = static_cast<std::size_t>(r);
      const double u0 = have_last ? out.u[r] : in.reference[0].u_eq[r];
      u_start[r] = std::clamp(u0, ws.constants.lo[ur], ws.constants.hi[ur]);
      ws.u_start[ur] = static_cast<float>(u_start[r]);
    }
  }
  void clamp_nominal_to_drive() {
    const int n = ws.n;
    for (int r = 0; r < n; ++r) {
      const auto ur = static_cast<std::size_t>(r);
      const double d = rate_step[r];
      double prev = u_start[r];
      for (int i = 0; i < ws.h - 1; ++i) {
        const std::size_t j = static_cast<std::size_t>(i * n + r);
        const double base = ws.deviation() ? ws.u_eq_d[j] : 0.0;
        double u = base + ws.nominal[j];
        u = ws.settings.input_delay && i == 0 ? prev : std::clamp(u, prev - d, prev + d);
        u = std::clamp(u, ws.constants.lo[ur], ws.constants.hi[ur]);
        ws.nominal[j] = u - base;
        prev = u;
      }
    }
  }

  const ControlOutput& step(const ControlInput& in) {
    const auto t0 = Clock::now();
    for (auto& w : ws.scratch) w.t_sampling = w.t_rollout = w.t_update = 0.0;
    out.iterations = 0;
    if (!input_valid(in) || (observer && !observer->usable(in))) return reject(in, ControlStatus::kInvalidState, t0);
    prepare_step(in);
    if (observer) prepare_effects(in);
    if (ws.unc) mppi_detail::prepare_uncertainty(ws);  // this step's M parameter sets
    if (engine) return device_step(in, t0);
    if (ws.drive_clamp) {
      start_torque(in);
      clamp_nominal_to_drive();
    }
    ControlStatus status = ControlStatus::kOk;
    double ess_at_lambda = 0.0;
    for (int it = 0; it < ws.settings.iterations; ++it) {
      const auto iter = static_cast<std::uint32_t>(it);
      prepare_nominal();
      const bool search = uses_temperature_search();
      sample_and_roll_out(iter, !search);  // fixed temperature: block weights fused in
      double temperature = ws.settings.lambda;
      if (search) {
        const auto a = Clock::now();
        float* scratch = ws.scratch[0].weight.p;
        mppi_detail::CostSummary summary = mppi_detail::summarize_costs(ws);
        if (ws.settings.r_follows_temperature)
          temperature = mppi_detail::temperature_with_following_r(ws, summary, search_target(), scratch);
        else
          temperature = mppi_detail::temperature_for_target(ws, summary, search_target(), scratch);
        if (remedy_active && summary.finite > 0)
          ess_at_lambda = mppi_detail::ess_at(ws, ws.costs.p, static_cast<float>(summary.min), ws.settings.lambda, scratch);
        ws.scratch[0].t_update += seconds(a, Clock::now());
        pool.parallel_for(ws.nblocks, [&](int blk, int wi) {
          mppi_detail::reweight_block(ws, ws.scratch[static_cast<std::size_t>(wi)], blk, iter, summary, temperature);
        });
      }
      const auto a = Clock::now();
      const mppi_detail::Combined c = mppi_detail::combine_blocks(ws, temperature, diag.term_share);
      record_weights(c, temperature);
      const bool ok = c.ok && update_nominal(c);
      ws.scratch[0].t_update += seconds(a, Clock::now());
      out.iterations = it + 1;
      if (!ok) {
        status = ControlStatus::kSolverFailed;
        break;
      }
    }
    send_first_control(in, status);
    track_collapse(remedy_active ? ess_at_lambda : diag.ess);
    shift_and_fill();
    return finish(t0);
  }

  // ---- prepare ----
  bool input_valid(const ControlInput& in) const {
    const int n = ws.n;
    if (in.x == nullptr || in.x->size() != 2 * n || in.reference.empty()) return false;
    if (!state_is_valid(ws.model, *in.x)) return false;
    const std::size_t m = std::min<std::size_t>(in.reference.size(), static_cast<std::size_t>(ws.h));
    for (std::size_t i = 0; i < m; ++i) {
      const ReferencePoint& rp = in.reference[i];
      if (rp.T.size() != n || rp.v.size() != n || rp.u_eq.size() != n || !std::isfinite(rp.v0)) return false;
      if (!rp.T.allFinite() || !rp.v.allFinite() || !rp.u_eq.allFinite()) return false;
    }
    return true;
  }

  /// The reference per time index (padded with the last point) and the measured state.
  void prepare_step(const ControlInput& in) {
    const int n = ws.n;
    const std::size_t nref = in.reference.size();
    for (int i = 0; i < ws.h; ++i) {
      const ReferencePoint& rp = in.reference[std::min<std::size_t>(static_cast<std::size_t>(i), nref - 1)];
      for (int r = 0; r < n; ++r) {
        ws.x_ref[static_cast<std::size_t>(i * 2 * n + r)] = static_cast<float>(rp.T[r]);
        ws.x_ref[static_cast<std::size_t>(i * 2 * n + n + r)] = static_cast<float>(rp.v[r]);
        ws.u_eq[static_cast<std::size_t>(i * n + r)] = static_cast<float>(rp.u_eq[r]);
        ws.u_eq_d[static_cast<std::size_t>(i * n + r)] = rp.u_eq[r];
      }
      ws.v0[static_cast<std::size_t>(i)] = static_cast<float>(rp.v0);
    }
    for (int ch = 0; ch < 2 * n; ++ch) ws.x_measured[static_cast<std::size_t>(ch)] = static_cast<float>((*in.x)[ch]);
  }

  /// The nominal as float rows: absolute torque, control-cost coefficients and drive term.
  void prepare_nominal() {
    const int n = ws.n;
    const mppi_detail::MppiConstants& c = ws.constants;
    for (int i = 0; i < ws.h - 1; ++i)
      for (int r = 0; r < n; ++r) {
        const std::size_t j = static_cast<std::size_t>(i * n + r);
        const double nom = ws.nominal[j];
        const double u_abs = ws.deviation() ? ws.u_eq_d[j] + nom : nom;  // u_bar = nom in both
        ws.u_nominal[j] = static_cast<float>(u_abs);
        ws.ctrl_linear[j] = static_cast<float>(c.r[r] * nom);
        ws.ctrl_const[j] = static_cast<float>(0.5 * c.r[r] * nom * nom);
        ws.nominal_drive[j] = ws.roller_step[static_cast<std::size_t>(r)].r_over_j_dt * ws.u_nominal[j];
      }
    for (int i = 0; i < ws.h - 1; ++i) {
      float acc = 0.f;
      for (int r = 0; r < n; ++r) acc += ws.ctrl_const[static_cast<std::size_t>(i * n + r)];
      ws.ctrl_const_sum[static_cast<std::size_t>(i)] = acc;
    }
  }

  // ---- sample and roll out (pass 1, one task per block) ----
  void sample_and_roll_out(std::uint32_t iter, bool fused_weights) {
    const double lambda = ws.settings.lambda;
    pool.parallel_for(ws.nblocks, [&](int blk, int wi) {
      mppi_detail::BlockScratch& w = ws.scratch[static_cast<std::size_t>(wi)];
      double* parts = ws.part_sums(blk);
      for (int q = 0; q < ws.nparts; ++q) parts[q] = 0.0;
      const auto a = Clock::now();
      mppi_detail::sample_block(ws, w, blk, iter);
      const auto b = Clock::now();
      mppi_detail::rollout_block(ws, w, blk, parts);
      const auto c = Clock::now();
      w.t_sampling += seconds(a, b);
      w.t_rollout += seconds(b, c);
      if (fused_weights) {
        mppi_detail::accumulate_block(ws, w, blk, lambda);
        w.t_update += seconds(c, Clock::now());
      }
    });
  }

  // ---- temperature ----
  bool uses_temperature_search() const { return mppi_detail::uses_temperature_search(ws.settings, remedy_active); }
  double search_target() const { return mppi_detail::search_target(ws.settings); }

  // ---- weights ----
  void record_weights(const mppi_detail::Combined& c, double temperature) {
    diag.min_cost = c.min;
    diag.mean_cost = c.mean;
    diag.ess = c.ess();
    diag.temperature = temperature;
    diag.r_factor = ws.settings.r_follows_temperature ? temperature / ws.settings.lambda : 1.0;
    diag.term_share.back() *= diag.r_factor;  // the control part was summed with R at lambda
    double total_parts = 0.0;
    for (double v : diag.term_share) total_parts += v;
    for (double& v : diag.term_share) v = total_parts != 0.0 ? v / total_parts : 0.0;
  }

  // ---- update (eq. 11), clamped to the torque limits ----
  bool update_nominal(const mppi_detail::Combined& c) {
    const mppi_detail::MppiConstants& k = ws.constants;
    for (int j = 0; j < ws.nflat; ++j) {
      const auto u = static_cast<std::size_t>(j), r = static_cast<std::size_t>(j % ws.n);
      const double base = ws.deviation() ? ws.u_eq_d[u] : 0.0;
      const double u_abs = std::clamp(base + ws.nominal[u] + ws.update[u] / c.sum_w, k.lo[r], k.hi[r]);
      ws.nominal[u] = u_abs - base;
    }
    if (ws.drive_clamp) clamp_nominal_to_drive();
    return true;
  }

  // ---- send u_1, record the plan; shift and fill (Algorithm 1) ----
  void send_first_control(const ControlInput& in, ControlStatus status) {
    // The nominal is stored as clamp(u) - u_eq: adding u_eq back can land an ulp outside an
    // active limit, so the plan is clamped again (a no-op except for that round-off).
    const mppi_detail::MppiConstants& k = ws.constants;
    for (int i = 0; i < ws.h - 1; ++i)
      for (int r = 0; r < ws.n; ++r) {
        const std::size_t j = static_cast<std::size_t>(i * ws.n + r), ur = static_cast<std::size_t>(r);
        diag.controls(i, r) = std::clamp((ws.deviation() ? ws.u_eq_d[j] : 0.0) + ws.nominal[j], k.lo[ur], k.hi[ur]);
      }
    // Under the delay the first control is the one acting now (the last command): send the second.
    const int first = ws.settings.input_delay ? 1 : 0;
    for (int r = 0; r < ws.n; ++r) out.u[r] = diag.controls(first, r);
    if (!out.u.allFinite()) {
      safe_output(in, ControlStatus::kSolverFailed);
      status = ControlStatus::kSolverFailed;
    } else {
      have_good = true;  // kOk, or a failed update whose stored (finite) nominal is still used
    }
    out.status = status;
    out.cost = diag.min_cost;
  }

  void shift_and_fill() {
    const int n = ws.n, h = ws.h;
    const bool dev = ws.deviation();
    std::vector<double>& nom = ws.nominal;
    for (int i = 0; i + 1 < h - 1; ++i)
      for (int r = 0; r < n; ++r) nom[static_cast<std::size_t>(i * n + r)] = nom[static_cast<std::size_t>((i + 1) * n + r)];
    const std::size_t last = static_cast<std::size_t>((h - 2) * n);
    for (int r = 0; r < n; ++r) {
      const double ueq_end = ws.u_eq_d[static_cast<std::size_t>((h - 1) * n + r)];
      switch (ws.settings.fill) {
        case FillRule::kRepeatLast: break;
        case FillRule::kEquilibrium: nom[last + r] = dev ? 0.0 : ueq_end; break;
        case FillRule::kZero: nom[last + r] = dev ? -ueq_end : 0.0; break;
      }
    }
  }

  // ---- weight collapse: consecutive low-ESS steps, the flag, the remedy for the next step ----
  void track_collapse(double ess) {
    remedy_active = mppi_detail::track_collapse(ws.settings, ess, remedy_active, diag);
    if (diag.collapsed && out.status == ControlStatus::kOk) out.status = ControlStatus::kWeightCollapse;
  }

  // ---- faults ----
  void safe_output(const ControlInput& in, ControlStatus st) {
    out.status = st;
    diag.status = st;
    if (!have_good) {
      if (!in.reference.empty() && in.reference[0].u_eq.size() == ws.n && in.reference[0].u_eq.allFinite())
        out.u = in.reference[0].u_eq;
      else
        out.u.setZero();
    }
    for (int r = 0; r < ws.n; ++r)
      out.u[r] = std::clamp(out.u[r], ws.constants.lo[static_cast<std::size_t>(r)], ws.constants.hi[static_cast<std::size_t>(r)]);
  }
  const ControlOutput& reject(const ControlInput& in, ControlStatus st, Clock::time_point t0) {
    safe_output(in, st);
    have_last = true;
    if (observer) observer->commanded(out.u);
    out.compute_time_s = seconds(t0, Clock::now());
    diag.time_total_s = out.compute_time_s;
    ++ws.step_count;
    return out;
  }

  const ControlOutput& finish(Clock::time_point t0) {
    ++ws.step_count;
    if (observer) observer->commanded(out.u);
    have_last = true;
    diag.status = out.status;
    diag.iterations = out.iterations;
    diag.time_sampling_s = diag.time_rollout_s = diag.time_update_s = 0.0;
    for (const auto& w : ws.scratch) {
      diag.time_sampling_s += w.t_sampling;
      diag.time_rollout_s += w.t_rollout;
      diag.time_update_s += w.t_update;
    }
    out.compute_time_s = seconds(t0, Clock::now());
    diag.time_total_s = out.compute_time_s;
    return out;
  }

  void reset() {
    std::fill(ws.nominal.begin(), ws.nominal.end(), 0.0);
    if (engine) engine->reset();
    if (observer) observer->reset();
    ws.step_count = 0;
    have_good = false;
    have_last = false;
    remedy_active = false;
    diag.low_ess_run = 0;
    diag.collapsed = false;
    diag.collapsed_steps = 0;
    diag.remedy_active = false;
    out.u.setZero();
    out.status = ControlStatus::kOk;
  }
};

MppiController::MppiController(const LineModel& model, double dt, MppiSettings settings, CostSpec cost)
    : impl_(std::make_unique<Impl>(model, dt, std::move(settings), std::move(cost))) {}
MppiController::~MppiController() = default;
int MppiController::n() const { return impl_->ws.n; }
int MppiController::horizon() const { return impl_->ws.h; }
void MppiController::reset() { impl_->reset(); }
void MppiController::command_sent(const Eigen::VectorXd& u) {
  if (impl_->observer) impl_->observer->commanded(u);
}
const EffectsState* MppiController::effects_state() const {
  return impl_->observer ? &impl_->observer->state() : nullptr;
}
const ControlOutput& MppiController::step(const ControlInput& in) { return impl_->step(in); }
const MppiDiagnostics& MppiController::last_diagnostics() const { return impl_->diag; }
void MppiController::step_diagnostics(StepDiagnostics& out) const {
  out.clear();
  mppi_detail::add_step_diagnostics(impl_->diag, out);
}
const MppiSettings& MppiController::settings() const { return impl_->ws.settings; }
const Eigen::VectorXd& MppiController::r_diag() const { return impl_->ws.constants.r; }
std::span<const float> MppiController::last_costs() const {
  if (impl_->engine) impl_->engine->get_costs(impl_->ws.costs.p);  // the device's, copied on request
  return {impl_->ws.costs.p, static_cast<std::size_t>(impl_->ws.k)};
}
Eigen::MatrixXd MppiController::nominal() const {
  if (impl_->engine) impl_->engine->get_nominal(impl_->ws.nominal.data());
  const auto& ws = impl_->ws;
  Eigen::MatrixXd m(ws.h - 1, ws.n);
  for (int i = 0; i < ws.h - 1; ++i)
    for (int r = 0; r < ws.n; ++r) m(i, r) = ws.nominal[static_cast<std::size_t>(i * ws.n + r)];
  return m;
}
void MppiController::set_nominal(const Eigen::MatrixXd& nominal) {
  auto& ws = impl_->ws;
  if (nominal.rows() != ws.h - 1 || nominal.cols() != ws.n || !nominal.allFinite())
    throw ConfigError("mppi.nominal: must be a finite (H-1) x N matrix");
  for (int i = 0; i < ws.h - 1; ++i)
    for (int r = 0; r < ws.n; ++r) ws.nominal[static_cast<std::size_t>(i * ws.n + r)] = nominal(i, r);
  if (impl_->engine) impl_->engine->set_nominal(ws.nominal.data());
}

}  // namespace r2r
