// The rollout with the line effects (issue 19; docs/mppi.md "Rollouts with the line effects"):
// the plant's own equations (src/core/model/plant_effects.cpp, EffectsPlant::derivative) in float,
// explicit Euler per sub-step, over the block's lanes:
//   lag        per sub-step u_a += (1 - e^{-h/tau}) (u - u_a), then the step with u_a (the plant's order)
//   slack      the tension rows hold the virtual tension T^v; T = max(0, T^v) in the transport terms,
//              the roller equations and the costs
//   rewind     per lane R' = h_w v / (2 pi R), J(R) = J_core + 1/2 pi rho w (R^4 - R_core^4), the
//              roll's speed equation with J' w
//   backlash   per lane (w_m, d) and the shaft torque k dz(d) + c (w_m - w_l), never pulling
// The rate limit and the delay are in the samples (MppiSettings::rate_limit / input_delay).
// Used by both backends when an effect is on (the fused kernel holds none and falls back here).
#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

#include "r2r/effects_model.hpp"
#include "r2r/error.hpp"
#include "rollout.hpp"

namespace r2r::mppi_detail {

namespace {

constexpr float kTwoPiF = static_cast<float>(2.0 * std::numbers::pi);

inline float shaft_torque(float gap, float k, float c, float d, float dd) {
  // backlash_shaft_torque (plant_effects.cpp) in float.
  if (d > gap) return std::max(0.f, k * (d - gap) + c * dd);
  if (d < -gap) return std::min(0.f, k * (d + gap) + c * dd);
  return 0.f;
}

/// One explicit-Euler sub-step with the effects: from (xa, fa) into (xb, fb); u = u_nom + du.
void effects_substep(const Workspace& ws, const float* xa, float* xb, const float* fa, float* fb, const float* du,
                     std::size_t ri) {
  const int b = ws.block, n = ws.n;
  const auto ub = static_cast<std::size_t>(b), un = static_cast<std::size_t>(n);
  const float h = static_cast<float>(ws.h_sub);
  const float v0 = ws.v0[ri];
  const bool slack = ws.fx_slack;
  auto phys = [slack](float t) { return slack ? std::max(0.f, t) : t; };
  // The drive's lag first (the plant's order): the applied torque rows of fb.
  for (int r = 0; r < n; ++r) {
    const auto u = static_cast<std::size_t>(r);
    const float uc = ws.u_nominal[ri * un + u], al = ws.lag_alpha[u];
    const float* __restrict e = du + u * ub;
    const float* __restrict ua = fa + u * ub;
    float* __restrict ub_ = fb + u * ub;
    if (al > 0.f)
      for (int l = 0; l < b; ++l) ub_[l] = ua[l] + al * ((uc + e[l]) - ua[l]);
    else
      for (int l = 0; l < b; ++l) ub_[l] = uc + e[l];
  }
  // Eq. (1) with the physical tensions in the transport terms (the virtual tension integrates).
  for (int sp = 0; sp < n; ++sp) {
    const auto u = static_cast<std::size_t>(sp);
    const float* __restrict T = xa + u * ub;
    const float* __restrict v = xa + (un + u) * ub;
    float* __restrict Tn = xb + u * ub;
    const float eal = ws.roller[u].ea_over_l, il = ws.roller[u].inv_l;
    if (sp == 0) {
      for (int l = 0; l < b; ++l) Tn[l] = T[l] + h * (eal * (v[l] - v0) - il * phys(T[l]) * v[l]);
    } else {
      const float* __restrict Tp = xa + (u - 1) * ub;
      const float* __restrict vp = xa + (un + u - 1) * ub;
      for (int l = 0; l < b; ++l)
        Tn[l] = T[l] + h * (eal * (v[l] - vp[l]) + il * (phys(Tp[l]) * vp[l] - phys(T[l]) * v[l]));
    }
  }
  // Eq. (2) per roller: plain, the rewind roll, or a backlash roller.
  for (int ro = 0; ro < n; ++ro) {
    const auto u = static_cast<std::size_t>(ro);
    const float* __restrict T = xa + u * ub;
    const float* __restrict Tq = ro + 1 < n ? xa + (u + 1) * ub : nullptr;
    const float* __restrict v = xa + (un + u) * ub;
    const float* __restrict ua = fb + u * ub;  // the applied torque of this sub-step
    float* __restrict vn = xb + (un + u) * ub;
    const int slot = ws.bl_slot[u];
    if (ro == n - 1 && ws.fx_ir >= 0) {
      const float* __restrict ra = fa + static_cast<std::size_t>(ws.fx_ir) * ub;
      float* __restrict rb = fb + static_cast<std::size_t>(ws.fx_ir) * ub;
      const float f = ws.fx_f[u];
      for (int l = 0; l < b; ++l) {
        const float r = ra[l], r2 = r * r;
        const float rdot = ws.rw_th * v[l] / (kTwoPiF * r);
        const float jr = ws.rw_jc + ws.rw_c4 * (r2 * r2 - ws.rw_rc4);
        const float jdot = ws.rw_jd * r2 * r * rdot;
        const float dT = -phys(T[l]);
        vn[l] = v[l] + h * ((r2 * dT - f * v[l] + r * ua[l] - jdot * v[l]) / jr + v[l] * rdot / r);
        rb[l] = r + h * rdot;
      }
    } else if (slot >= 0) {
      const std::size_t iw = static_cast<std::size_t>(ws.fx_ibl + 2 * slot), id = iw + 1;
      const float* __restrict wm = fa + iw * ub;
      const float* __restrict d = fa + id * ub;
      float* __restrict wmn = fb + iw * ub;
      float* __restrict dn = fb + id * ub;
      const float r = ws.fx_r[u], f = ws.fx_f[u], jm = ws.bl_jm[u], jl = ws.bl_jl[u];
      for (int l = 0; l < b; ++l) {
        const float dT = (Tq ? phys(Tq[l]) : 0.f) - phys(T[l]);
        const float wl = v[l] / r;
        const float ts = shaft_torque(ws.bl_gap, ws.bl_k, ws.bl_c, d[l], wm[l] - wl);
        vn[l] = v[l] + h * ((r * r * dT - f * v[l] + r * ts) / jl);
        wmn[l] = wm[l] + h * ((ua[l] - ts) / jm);
        dn[l] = d[l] + h * (wm[l] - wl);
      }
    } else {
      const RollerModel& rm = ws.roller[u];
      const float a = rm.r2_over_j, fr = rm.f_over_j, g = rm.r_over_j;
      for (int l = 0; l < b; ++l) {
        const float dT = (Tq ? phys(Tq[l]) : 0.f) - phys(T[l]);
        vn[l] = v[l] + h * (a * dT - fr * v[l] + g * ua[l]);
      }
    }
  }
}

/// The physical state the costs see (slack: T = max(0, T^v)); x itself otherwise.
const float* cost_view(const Workspace& ws, BlockScratch& w, const float* x) {
  if (!ws.fx_slack) return x;
  const auto ub = static_cast<std::size_t>(ws.block), un = static_cast<std::size_t>(ws.n);
  float* __restrict o = w.x_phys.p;
  for (std::size_t j = 0; j < un * ub; ++j) o[j] = std::max(0.f, x[j]);
  std::copy(x + un * ub, x + 2 * un * ub, o + un * ub);
  return o;
}

}  // namespace

void rollout_block_effects(const Workspace& ws, BlockScratch& w, int blk, double* part_sums) {
  const int b = ws.block;
  const auto ub = static_cast<std::size_t>(b);
  const int valid = ws.valid_lanes(blk);
  float* xa = w.x0.p;
  float* xb = w.x1.p;
  float* fa = w.fxa.p;
  float* fb = w.fxb.p;
  begin_block(ws, w);
  // The start state with the virtual tensions, and the effects' start state, in every lane.
  for (int ch = 0; ch < 2 * ws.n; ++ch) {
    const float v = ws.fx_x0[static_cast<std::size_t>(ch)];
    float* __restrict d = xa + static_cast<std::size_t>(ch) * ub;
    for (int l = 0; l < b; ++l) d[l] = v;
  }
  for (int q = 0; q < ws.nfx; ++q) {
    const float v = ws.fx_s0[static_cast<std::size_t>(q)];
    float* __restrict d = fa + static_cast<std::size_t>(q) * ub;
    float* __restrict e = fb + static_cast<std::size_t>(q) * ub;
    for (int l = 0; l < b; ++l) d[l] = e[l] = v;
  }
  CostBatch batch = block_batch(ws);
  for (int i = 1; i <= ws.h - 1; ++i) {
    const std::size_t ri = static_cast<std::size_t>(i - 1);
    const float* du = w.perturbation + static_cast<std::size_t>((i - 1) * ws.n) * ub;
    set_stage(ws, batch, i, cost_view(ws, w, xa), du);
    add_terms(ws, w, ws.stage, batch, valid, part_sums, 0);
    add_control_part(ws, w, ri, du, valid, part_sums);
    for (int s = 0; s < ws.substeps; ++s) {
      effects_substep(ws, xa, xb, fa, fb, du, ri);
      std::swap(xa, xb);
      std::swap(fa, fb);
    }
  }
  set_terminal(ws, batch, cost_view(ws, w, xa));
  add_terms(ws, w, ws.terminal, batch, valid, part_sums, ws.terminal_part0);
  end_block(ws, w, blk, valid);
}

}  // namespace r2r::mppi_detail
