// The fast MPPI's workspace: geometry, constants and every buffer, allocated once.
#include "workspace.hpp"

#include "backend.hpp"
#include "r2r/effects_model.hpp"
#include "r2r/error.hpp"
#include "r2r/per_roller.hpp"
#include "uncertainty.hpp"

#include <cmath>
#include <cstring>
#include <numbers>
#include <new>

namespace r2r::mppi_detail {

void FloatBuffer::alloc(std::size_t count) {
  n = count;
  p = static_cast<float*>(::operator new[](std::max<std::size_t>(count, 1) * sizeof(float), std::align_val_t{64}));
  std::memset(p, 0, std::max<std::size_t>(count, 1) * sizeof(float));
}
FloatBuffer::~FloatBuffer() {
  if (p) ::operator delete[](p, std::align_val_t{64});
}

int choose_block_size(int n, int h, int k) {
  const long per_lane = (static_cast<long>(h - 1) * n + 4L * n + 8) * 4;
  int b = 256;
  while (b > 16 && per_lane * b > 768 * 1024) b /= 2;
  const int k16 = (k + 15) / 16 * 16;
  while (b > 16 && b / 2 >= k16) b /= 2;
  return b;
}

namespace {

RolloutEntry make_entry(const CostTerm* t, double weight, int n) {
  RolloutEntry e{t, static_cast<float>(weight), CostTermKind::kCustom, {}};
  const CostTermDescription d = t->describe();
  if (d.kind == CostTermKind::kQuadratic) {
    e.kind = CostTermKind::kQuadratic;
    e.q.assign(static_cast<std::size_t>(2 * n), 0.f);
    for (int c = 0; c < std::min<int>(2 * n, static_cast<int>(d.q.size())); ++c)
      e.q[static_cast<std::size_t>(c)] = static_cast<float>(d.q[static_cast<std::size_t>(c)]);
  } else if (d.kind == CostTermKind::kL1Tension) {
    e.kind = CostTermKind::kL1Tension;
  }
  return e;
}

template <class T>
void fill(std::vector<T>& v, int count, T value = T{}) {
  v.assign(static_cast<std::size_t>(count), value);
}

}  // namespace

Workspace::Workspace(const LineModel& m, double dt_, MppiSettings st, CostSpec cs)
    : model(m), dt(dt_), settings(std::move(st)), cost(std::move(cs)), constants(make_constants(model, dt, settings)),
      backend(&cpu_backend(settings.isa)) {
  cost.validate(model.n());
  substeps = settings.model_substeps;
  h_sub = dt / substeps;
  n = model.n();
  h = mppi_steps(settings);
  k = settings.samples;
  nflat = (h - 1) * n;
  group_rows = settings.normals == NormalTransform::kIcdf16 ? 8 : 4;
  groups = (nflat + group_rows - 1) / group_rows;
  block = choose_block_size(n, h, k);
  nblocks = (k + block - 1) / block;
  cost_scale = settings.cost_integration == CostIntegration::kDt ? static_cast<float>(dt) : 1.0f;

  // Cost entries: the terminal list is the stage list (times terminal_weight) unless given.
  for (const auto& e : cost.stage) stage.push_back(make_entry(e.term.get(), e.weight, n));
  terminal_uses_stage = cost.terminal.empty();
  for (const auto& e : terminal_uses_stage ? cost.stage : cost.terminal)
    terminal.push_back(make_entry(e.term.get(), e.weight * cost.terminal_weight, n));
  terminal_part0 = terminal_uses_stage ? 0 : static_cast<int>(stage.size());
  nparts = static_cast<int>(stage.size() + (terminal_uses_stage ? 0 : terminal.size())) + 1;
  sums_stride = (nflat + nparts + 7) / 8 * 8;
  // The fused pass inlines at most kMaxFused built-in terms per list; any further ones go
  // through the batched interface like user terms.
  for (auto* list : {&stage, &terminal}) {
    int fused = 0;
    for (auto& e : *list)
      if (e.kind != CostTermKind::kCustom && ++fused > kMaxFused) e.kind = CostTermKind::kCustom;
  }
  auto custom = [](const RolloutEntry& e) { return e.kind == CostTermKind::kCustom; };
  any_custom_stage = std::any_of(stage.begin(), stage.end(), custom);
  any_custom_terminal = std::any_of(terminal.begin(), terminal.end(), custom);

  const LineParams& p = model.params();
  const float fdt = static_cast<float>(h_sub);  // the dynamics' step (dt with one sub-step)
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const RollerModel rm{static_cast<float>(p.E[u] * p.A[u] / p.L[u]), static_cast<float>(1.0 / p.L[u]),
                         static_cast<float>(p.R[u] * p.R[u] / p.J[u]), static_cast<float>(p.f[u] / p.J[u]),
                         static_cast<float>(p.R[u] / p.J[u])};
    roller.push_back(rm);
    roller_step.push_back({rm.ea_over_l * fdt, rm.inv_l * fdt, rm.r2_over_j * fdt, 1.0f - rm.f_over_j * fdt,
                           rm.r_over_j * fdt});
    ctrl_quad_half.push_back(static_cast<float>(0.5 * constants.coef_is[i]));
  }
  fill(row_sigma, rows(), 0.f);
  fill(row_lo, rows(), -kInf);
  fill(row_hi, rows(), kInf);
  for (int j = 0; j < nflat; ++j) {
    const auto r = static_cast<std::size_t>(j % n), u = static_cast<std::size_t>(j);
    row_sigma[u] = static_cast<float>(constants.sigma[static_cast<Eigen::Index>(r)]);
    row_lo[u] = static_cast<float>(constants.lo[r]);
    row_hi[u] = static_cast<float>(constants.hi[r]);
  }

  setup_effects();
  // The parameter uncertainty (off by default; uncertainty.cpp, rollout_uncertain.cpp).
  unc = settings.uncertainty_on();
  if (unc) {
    if (fx)
      throw ConfigError("mppi.parameter_samples: the uncertainty sampling (uncertainty_* > 0) does not compose with the "
                        "line effects in the rollouts (mppi+effects); use one or the other");
    unc_m = settings.parameter_samples;
    unc_tail = cvar_tail_count(settings.cvar_alpha, unc_m);
    unc_roller.assign(static_cast<std::size_t>(unc_m * n), roller.front());
  }
  fill(x_ref, h * 2 * n, 0.f);
  fill(u_eq, h * n, 0.f);
  fill(u_eq_d, h * n, 0.0);
  fill(v0, h, 0.f);
  fill(x_measured, 2 * n, 0.f);
  fill(nominal, nflat, 0.0);
  fill(u_nominal, rows(), 0.f);
  fill(ctrl_linear, nflat, 0.f);
  fill(ctrl_const, nflat, 0.f);
  fill(ctrl_const_sum, h, 0.f);
  fill(nominal_drive, nflat, 0.f);

  costs.alloc(static_cast<std::size_t>(nblocks) * static_cast<std::size_t>(block));
  if (settings.r_follows_temperature) {
    control_costs.alloc(static_cast<std::size_t>(nblocks) * static_cast<std::size_t>(block));
    tempered_costs.alloc(static_cast<std::size_t>(nblocks) * static_cast<std::size_t>(block));
  }
  scratch.resize(static_cast<std::size_t>(settings.threads));
  const auto ub = static_cast<std::size_t>(block);
  for (auto& w : scratch) {
    w.x0.alloc(2 * static_cast<std::size_t>(n) * ub);
    w.x1.alloc(2 * static_cast<std::size_t>(n) * ub);
    w.perturbation.alloc(static_cast<std::size_t>(rows()) * ub);
    w.cost.alloc(ub);
    w.term_out.alloc(ub);
    w.weight.alloc(ub);
    w.part_lanes.alloc(static_cast<std::size_t>(nparts) * kLanes);
    w.sum_lanes.alloc(static_cast<std::size_t>(nflat + 2) * kLanes);
    if (settings.r_follows_temperature) w.control_cost.alloc(ub);
    for (auto* v : {&w.counter, &w.word0, &w.word1, &w.word2, &w.word3}) v->assign(ub, 0u);
    w.group_needed.assign(ub / kLanes, 1u);
    if (fx) {
      w.fxa.alloc(static_cast<std::size_t>(nfx) * ub);
      w.fxb.alloc(static_cast<std::size_t>(nfx) * ub);
      if (fx_slack) w.x_phys.alloc(2 * static_cast<std::size_t>(n) * ub);
    }
    if (unc) {
      w.unc_costs.alloc(static_cast<std::size_t>(unc_m) * ub);
      w.unc_parts.assign(static_cast<std::size_t>(nparts), 0.0);
    }
  }
  records.resize(static_cast<std::size_t>(nblocks));
  fill(block_sums, nblocks * sums_stride, 0.0);
  fill(update, nflat, 0.0);
}

// The line effects of the rollouts (issue 19; the rollout itself is effects_rollout.cpp).
void Workspace::setup_effects() {
  const LineEffects& e = settings.effects;
  fx = rollout_effects_any(e);
  if (!fx) return;
  e.validate(model.params(), dt);
  if (settings.backend == MppiBackend::kCuda)
    throw ConfigError("mppi.backend = \"cuda\": the rollouts with line effects (mppi+effects) run on the CPU only; use backend = \"cpu\"");
  const LineParams& p = model.params();
  fx_slack = e.slack.enabled;
  nfx = n;
  if (e.rewind.enabled) fx_ir = nfx++;
  bl_slot.assign(static_cast<std::size_t>(n), -1);
  bl_jm.assign(static_cast<std::size_t>(n), 0.f);
  bl_jl.assign(static_cast<std::size_t>(n), 0.f);
  if (e.backlash.enabled()) {
    fx_ibl = nfx;
    for (std::size_t j = 0; j < e.backlash.rollers.size(); ++j) {
      const auto i = static_cast<std::size_t>(e.backlash.rollers[j] - 1);
      bl_slot[i] = static_cast<int>(j);
      bl_jm[i] = static_cast<float>(e.backlash.motor_fraction * p.J[i]);
      bl_jl[i] = static_cast<float>(p.J[i] - e.backlash.motor_fraction * p.J[i]);
    }
    nfx += 2 * static_cast<int>(e.backlash.rollers.size());
    bl_gap = static_cast<float>(e.backlash.gap);
    bl_k = static_cast<float>(e.backlash.stiffness);
    bl_c = static_cast<float>(e.backlash.damping);
  }
  lag_alpha.assign(static_cast<std::size_t>(n), 0.f);
  fx_r.assign(static_cast<std::size_t>(n), 0.f);
  fx_f.assign(static_cast<std::size_t>(n), 0.f);
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double tau = per_roller_value(e.drive.lag, i);
    if (tau > 0.0) lag_alpha[u] = static_cast<float>(-std::expm1(-h_sub / tau));
    fx_r[u] = static_cast<float>(p.R[u]);
    fx_f[u] = static_cast<float>(p.f[u]);
  }
  if (e.rewind.enabled) {
    const RewindSettings& w = e.rewind;
    rw_th = static_cast<float>(w.thickness);
    rw_jc = static_cast<float>(w.core_inertia);
    rw_c4 = static_cast<float>(0.5 * std::numbers::pi * w.density * w.width);
    rw_rc4 = static_cast<float>(std::pow(w.core_radius, 4));
    rw_jd = static_cast<float>(2.0 * std::numbers::pi * w.density * w.width);
  }
  fx_x0.assign(static_cast<std::size_t>(2 * n), 0.f);
  fx_s0.assign(static_cast<std::size_t>(nfx), 0.f);
}

}  // namespace r2r::mppi_detail
