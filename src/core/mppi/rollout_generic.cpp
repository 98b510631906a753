// The generic rollout (portable backend): one loop per cost term and per model equation over the
// block's lanes; every cost term through the batched CostTerm interface.
#include <utility>

#include "lanes.hpp"
#include "rollout.hpp"

namespace r2r::mppi_detail {

/// Adds weight * term over the entries into S and the per-part sums.
void add_terms(const Workspace& ws, BlockScratch& w, const std::vector<RolloutEntry>& entries, CostBatch& batch,
               int valid, double* part_sums, int part0) {
  const int b = ws.block;
  float* __restrict sb = w.cost.p;
  float* __restrict o = w.term_out.p;
  for (std::size_t j = 0; j < entries.size(); ++j) {
    entries[j].term->evaluate(batch, o);
    const float f = entries[j].weight * ws.cost_scale;
    for (int l = 0; l < b; ++l) {
      o[l] *= f;
      sb[l] += o[l];
    }
    part_sums[part0 + static_cast<int>(j)] += lane_sum(o, valid);
  }
}

/// Control part of q~ (eq. 13) at reference index ri: 1/2 coef du^2 + (R ubar) du + 1/2 R ubar^2.
void add_control_part(const Workspace& ws, BlockScratch& w, std::size_t ri, const float* du, int valid,
                      double* part_sums) {
  const int b = ws.block, n = ws.n;
  const auto ub = static_cast<std::size_t>(b);
  float* __restrict sb = w.cost.p;
  float* __restrict o = w.term_out.p;
  for (int l = 0; l < b; ++l) o[l] = 0.f;
  for (int r = 0; r < n; ++r) {
    const std::size_t j = ri * static_cast<std::size_t>(n) + static_cast<std::size_t>(r);
    const float hc = ws.ctrl_quad_half[static_cast<std::size_t>(r)], a = ws.ctrl_linear[j], kk = ws.ctrl_const[j];
    const float* __restrict e = du + static_cast<std::size_t>(r) * ub;
    for (int l = 0; l < b; ++l) o[l] += e[l] * (hc * e[l] + a) + kk;
  }
  for (int l = 0; l < b; ++l) {
    o[l] *= ws.cost_scale;
    sb[l] += o[l];
  }
  if (w.control_cost.p != nullptr)
    for (int l = 0; l < b; ++l) w.control_cost.p[l] += o[l];
  part_sums[ws.nparts - 1] += lane_sum(o, valid);
}

/// Dynamics, eq. (10), one sub-step: x+ = x + (f(x) + G (u_nom + du)) h_sub, from xa into xb, with
/// the rollout model rm (N entries; nullptr: the nominal ws.roller, else e.g. a parameter set of
/// the uncertainty sampling).
void model_substep(const Workspace& ws, const float* xa, float* xb, const float* du, std::size_t ri,
                   const RollerModel* rm) {
  if (rm == nullptr) rm = ws.roller.data();
  const int b = ws.block, n = ws.n;
  const auto ub = static_cast<std::size_t>(b);
  const float fdt = static_cast<float>(ws.h_sub);
  const float v0 = ws.v0[ri];
  for (int sp = 0; sp < n; ++sp) {
    const auto u = static_cast<std::size_t>(sp);
    const float* __restrict T = xa + u * ub;
    const float* __restrict v = xa + (static_cast<std::size_t>(n) + u) * ub;
    float* __restrict Tn = xb + u * ub;
    const float eal = rm[u].ea_over_l, il = rm[u].inv_l;
    if (sp == 0) {
      for (int l = 0; l < b; ++l) Tn[l] = T[l] + fdt * (eal * (v[l] - v0) - il * T[l] * v[l]);
    } else {
      const float* __restrict Tp = xa + (u - 1) * ub;
      const float* __restrict vp = xa + (static_cast<std::size_t>(n) + u - 1) * ub;
      for (int l = 0; l < b; ++l) Tn[l] = T[l] + fdt * (eal * (v[l] - vp[l]) + il * (Tp[l] * vp[l] - T[l] * v[l]));
    }
  }
  for (int ro = 0; ro < n; ++ro) {
    const auto u = static_cast<std::size_t>(ro);
    const float* __restrict T = xa + u * ub;
    const float* __restrict v = xa + (static_cast<std::size_t>(n) + u) * ub;
    const float* __restrict e = du + u * ub;
    float* __restrict vn = xb + (static_cast<std::size_t>(n) + u) * ub;
    const float a = rm[u].r2_over_j, fr = rm[u].f_over_j, g = rm[u].r_over_j;
    const float un = ws.u_nominal[ri * static_cast<std::size_t>(n) + u];
    if (ro == n - 1) {
      for (int l = 0; l < b; ++l) vn[l] = v[l] + fdt * (-a * T[l] - fr * v[l] + g * (un + e[l]));
    } else {
      const float* __restrict Tq = xa + (u + 1) * ub;
      for (int l = 0; l < b; ++l) vn[l] = v[l] + fdt * (a * (Tq[l] - T[l]) - fr * v[l] + g * (un + e[l]));
    }
  }
}

void rollout_block_generic(const Workspace& ws, BlockScratch& w, int blk, double* part_sums) {
  const auto ub = static_cast<std::size_t>(ws.block);
  const int valid = ws.valid_lanes(blk);
  float* xa = w.x0.p;
  float* xb = w.x1.p;
  begin_block(ws, w);
  CostBatch batch = block_batch(ws);
  for (int i = 1; i <= ws.h - 1; ++i) {
    const std::size_t ri = static_cast<std::size_t>(i - 1);  // reference index
    const float* du = w.perturbation + static_cast<std::size_t>((i - 1) * ws.n) * ub;
    set_stage(ws, batch, i, xa, du);
    add_terms(ws, w, ws.stage, batch, valid, part_sums, 0);
    add_control_part(ws, w, ri, du, valid, part_sums);
    for (int s = 0; s < ws.substeps; ++s) {  // the torque held over the period
      model_substep(ws, xa, xb, du, ri);
      std::swap(xa, xb);
    }
  }
  // Terminal cost phi at x_H (reference[H-1]).
  set_terminal(ws, batch, xa);
  add_terms(ws, w, ws.terminal, batch, valid, part_sums, ws.terminal_part0);
  end_block(ws, w, blk, valid);
}

}  // namespace r2r::mppi_detail
