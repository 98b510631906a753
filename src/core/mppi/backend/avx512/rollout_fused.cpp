// The fused rollout (the AVX-512 backend's rollout_nominal, backend.hpp): per time step one pass
// over the block's lanes computes the built-in stage terms, the control part of q~ (eq. 13) and
// the dynamics (eq. 10), with the states of one roller kept in registers for the next; custom terms go through the batched
// CostTerm interface. Which terms are fused comes from their declared kind (CostTerm::describe).
#include <utility>

#include "../../rollout.hpp"
#include "avx512.hpp"
#include "simd.hpp"

namespace r2r::mppi_detail::avx512 {

namespace {

__mmask16 lane_mask(int valid, int l0) {
  const int m = valid - l0;
  return m >= 16 ? static_cast<__mmask16>(0xFFFF) : (m <= 0 ? static_cast<__mmask16>(0) : static_cast<__mmask16>((1u << m) - 1u));
}

// Custom entries of `entries` through the batched interface: S += f out, parts += f out.
void add_custom_terms(const Workspace& ws, BlockScratch& w, const std::vector<RolloutEntry>& entries, CostBatch& batch,
                      int valid, int part0) {
  const int b = ws.block;
  float* __restrict sb = w.cost.p;
  float* __restrict o = w.term_out.p;
  for (std::size_t j = 0; j < entries.size(); ++j) {
    if (entries[j].kind != CostTermKind::kCustom) continue;
    entries[j].term->evaluate(batch, o);
    const __m512 f = _mm512_set1_ps(entries[j].weight * ws.cost_scale);
    float* pa = w.part_lanes + static_cast<std::size_t>(part0 + static_cast<int>(j)) * kLanes;
    __m512 acc = _mm512_load_ps(pa);
    for (int l0 = 0; l0 < b; l0 += 16) {
      const __m512 v = _mm512_mul_ps(_mm512_load_ps(o + l0), f);
      _mm512_store_ps(sb + l0, _mm512_add_ps(_mm512_load_ps(sb + l0), v));
      acc = _mm512_mask_add_ps(acc, lane_mask(valid, l0), acc, v);
    }
    _mm512_store_ps(pa, acc);
  }
}

// One fused pass over the lanes at reference index ri: the built-in terms of `entries` at x_i
// and, unless terminal, the control part of q~ (eq. 13) and the dynamics x_{i+1} = x_i + (f(x_i)
// + G (u_nom + du)) dt (eq. 10) into xb. kNfe built-in terms, so that their accumulators live
// in registers; fe lists their indices in `entries`.
template <bool kTerminal, int kNfe>
void fused_pass_n(const Workspace& ws, BlockScratch& w, const std::vector<RolloutEntry>& entries, const int* fe,
                  int part0, const float* xa, float* xb, const float* du, int ri, int valid) {
  static_assert(kNfe <= kMaxFused);
  const auto ub = static_cast<std::size_t>(ws.block);
  constexpr int nfe = kNfe;
  // Workspace fields into locals: the intrinsic stores may alias anything, so fields read in
  // the loops would otherwise be reloaded after every store.
  const int nn = ws.n, bb = ws.block;
  const auto sn = static_cast<std::size_t>(ws.n);
  const float scale = ws.cost_scale;
  const RollerStep* __restrict steps = ws.roller_step.data();
  const float* __restrict quad_half = ws.ctrl_quad_half.data();
  const float* __restrict linear = ws.ctrl_linear.data();
  const float* __restrict drive = ws.nominal_drive.data();
  const float v0r = ws.v0[static_cast<std::size_t>(ri)];
  const float const_sum = kTerminal ? 0.0f : ws.ctrl_const_sum[static_cast<std::size_t>(ri)];
  float* const control_part = w.part_lanes + static_cast<std::size_t>(ws.nparts - 1) * kLanes;
  float* const control_lanes = w.control_cost.p;  // nullptr unless r_follows_temperature
  bool is_quadratic[kMaxFused + 1] = {};
  const float* qv[kMaxFused + 1] = {};
  float weight[kMaxFused + 1] = {};
  float* part[kMaxFused + 1] = {};
  for (int e = 0; e < nfe; ++e) {
    const RolloutEntry& en = entries[static_cast<std::size_t>(fe[e])];
    is_quadratic[e] = en.kind == CostTermKind::kQuadratic;
    qv[e] = en.q.data();
    weight[e] = en.weight * scale;
    part[e] = w.part_lanes + static_cast<std::size_t>(part0 + fe[e]) * kLanes;
  }
  const float* xr = &ws.x_ref[static_cast<std::size_t>(ri) * 2 * sn];
  float* __restrict sb = w.cost.p;
  const __m512 vscale = _mm512_set1_ps(scale);
  const __m512 absmask = _mm512_castsi512_ps(_mm512_set1_epi32(0x7fffffff));
  // G lane groups of 16 per pass over the rollers, so that each roller's constants are
  // broadcast once for 16 G lanes (every lane sees the same operations whatever G).
  auto lanes = [&]<int G>(int l0) {
    __mmask16 vm[G];
    __m512 acc[G][kMaxFused + 1], ctrl[G], T[G], v[G], vp[G], tvp[G];
    for (int g = 0; g < G; ++g) {
      const std::size_t lg = static_cast<std::size_t>(l0 + 16 * g);
      vm[g] = lane_mask(valid, l0 + 16 * g);
#pragma GCC unroll 5
      for (int e = 0; e <= kMaxFused; ++e) acc[g][e] = _mm512_setzero_ps();
      ctrl[g] = _mm512_setzero_ps();
      T[g] = _mm512_load_ps(xa + lg);
      v[g] = _mm512_load_ps(xa + sn * ub + lg);
      if constexpr (!kTerminal) {
        vp[g] = _mm512_set1_ps(v0r);
        tvp[g] = _mm512_setzero_ps();
      }
    }
    for (int r = 0; r < nn; ++r) {
      const auto u = static_cast<std::size_t>(r);
      const __m512 xrT = _mm512_set1_ps(xr[u]), xrv = _mm512_set1_ps(xr[sn + u]);
      __m512 qT[kMaxFused + 1], qv2[kMaxFused + 1];
#pragma GCC unroll 4
      for (int e = 0; e < nfe; ++e)
        if (is_quadratic[e]) {
          qT[e] = _mm512_set1_ps(qv[e][u]);
          qv2[e] = _mm512_set1_ps(qv[e][sn + u]);
        }
#pragma GCC unroll 2
      for (int g = 0; g < G; ++g) {
        const std::size_t lg = static_cast<std::size_t>(l0 + 16 * g);
        // Built-in stage terms at x_i.
        const __m512 eT = _mm512_sub_ps(T[g], xrT);
        const __m512 ev = _mm512_sub_ps(v[g], xrv);
#pragma GCC unroll 4
        for (int e = 0; e < nfe; ++e) {
          if (is_quadratic[e]) {
            acc[g][e] = _mm512_fmadd_ps(_mm512_mul_ps(eT, eT), qT[e], acc[g][e]);
            acc[g][e] = _mm512_fmadd_ps(_mm512_mul_ps(ev, ev), qv2[e], acc[g][e]);
          } else {
            acc[g][e] = _mm512_add_ps(acc[g][e], _mm512_and_ps(eT, absmask));
          }
        }
        __m512 Tq, vq;
        if (r + 1 < nn) {
          Tq = _mm512_load_ps(xa + (u + 1) * ub + lg);
          vq = _mm512_load_ps(xa + (sn + u + 1) * ub + lg);
        } else {
          Tq = _mm512_setzero_ps();
          vq = _mm512_setzero_ps();
        }
        if constexpr (!kTerminal) {
          const std::size_t j = static_cast<std::size_t>(ri) * sn + u;
          const __m512 d = _mm512_load_ps(du + u * ub + lg);
          // Control part: du (1/2 coef du + R ubar); sum_r 1/2 R ubar^2 is added once below.
          ctrl[g] = _mm512_fmadd_ps(_mm512_fmadd_ps(_mm512_set1_ps(quad_half[u]), d, _mm512_set1_ps(linear[j])), d, ctrl[g]);
          const RollerStep& mc = steps[u];
          const __m512 tv = _mm512_mul_ps(T[g], v[g]);
          // T_n = T + dt (EA/L (v - v_prev) + (T_prev v_prev - T v) / L)
          __m512 Tn = _mm512_fmadd_ps(_mm512_set1_ps(mc.ea_over_l_dt), _mm512_sub_ps(v[g], vp[g]), T[g]);
          Tn = _mm512_fmadd_ps(_mm512_set1_ps(mc.dt_over_l), _mm512_sub_ps(tvp[g], tv), Tn);
          // v_n = v (1 - f/J dt) + R^2/J dt (T_next - T) + R/J dt (u_nom + du)
          __m512 vn = _mm512_fmadd_ps(v[g], _mm512_set1_ps(mc.keep), _mm512_set1_ps(drive[j]));
          vn = _mm512_fmadd_ps(_mm512_set1_ps(mc.r2_over_j_dt), _mm512_sub_ps(Tq, T[g]), vn);
          vn = _mm512_fmadd_ps(_mm512_set1_ps(mc.r_over_j_dt), d, vn);
          _mm512_store_ps(xb + u * ub + lg, Tn);
          _mm512_store_ps(xb + (sn + u) * ub + lg, vn);
          vp[g] = v[g];
          tvp[g] = tv;
        }
        T[g] = Tq;
        v[g] = vq;
      }
    }
    for (int g = 0; g < G; ++g) {
      const std::size_t lg = static_cast<std::size_t>(l0 + 16 * g);
      __m512 S = _mm512_load_ps(sb + lg);
#pragma GCC unroll 4
      for (int e = 0; e < nfe; ++e) {
        const __m512 val = _mm512_mul_ps(acc[g][e], _mm512_set1_ps(weight[e]));
        S = _mm512_add_ps(S, val);
        float* pa = part[e];
        _mm512_store_ps(pa, _mm512_mask_add_ps(_mm512_load_ps(pa), vm[g], _mm512_load_ps(pa), val));
      }
      if constexpr (!kTerminal) {
        const __m512 val = _mm512_mul_ps(_mm512_add_ps(ctrl[g], _mm512_set1_ps(const_sum)), vscale);
        S = _mm512_add_ps(S, val);
        float* pa = control_part;
        _mm512_store_ps(pa, _mm512_mask_add_ps(_mm512_load_ps(pa), vm[g], _mm512_load_ps(pa), val));
        if (control_lanes != nullptr)
          _mm512_store_ps(control_lanes + lg, _mm512_add_ps(_mm512_load_ps(control_lanes + lg), val));
      }
      _mm512_store_ps(sb + lg, S);
    }
  };
  int l0 = 0;
  for (; l0 + 32 <= bb; l0 += 32) lanes.template operator()<2>(l0);
  for (; l0 < bb; l0 += 16) lanes.template operator()<1>(l0);
}

// Dispatch on the number of built-in terms (same operations in the same order for each).
template <bool kTerminal>
void fused_pass(const Workspace& ws, BlockScratch& w, const std::vector<RolloutEntry>& entries, int part0,
                const float* xa, float* xb, const float* du, int ri, int valid) {
  int fe[kMaxFused];
  int nfe = 0;
  for (int j = 0; j < static_cast<int>(entries.size()) && nfe < kMaxFused; ++j)
    if (entries[static_cast<std::size_t>(j)].kind != CostTermKind::kCustom) fe[nfe++] = j;
  switch (nfe) {
    case 0: fused_pass_n<kTerminal, 0>(ws, w, entries, fe, part0, xa, xb, du, ri, valid); break;
    case 1: fused_pass_n<kTerminal, 1>(ws, w, entries, fe, part0, xa, xb, du, ri, valid); break;
    case 2: fused_pass_n<kTerminal, 2>(ws, w, entries, fe, part0, xa, xb, du, ri, valid); break;
    case 3: fused_pass_n<kTerminal, 3>(ws, w, entries, fe, part0, xa, xb, du, ri, valid); break;
    default: fused_pass_n<kTerminal, 4>(ws, w, entries, fe, part0, xa, xb, du, ri, valid); break;
  }
}

}  // namespace

void rollout_block_fused(const Workspace& ws, BlockScratch& w, int blk, double* part_sums) {
  const auto ub = static_cast<std::size_t>(ws.block);
  const int valid = ws.valid_lanes(blk);
  float* xa = w.x0.p;
  float* xb = w.x1.p;
  begin_block(ws, w);
  for (int q = 0; q < ws.nparts * kLanes; ++q) w.part_lanes[static_cast<std::size_t>(q)] = 0.f;
  CostBatch batch = block_batch(ws);
  for (int i = 1; i <= ws.h - 1; ++i) {
    const float* du = w.perturbation + static_cast<std::size_t>((i - 1) * ws.n) * ub;
    if (ws.any_custom_stage) {
      set_stage(ws, batch, i, xa, du);
      add_custom_terms(ws, w, ws.stage, batch, valid, 0);
    }
    fused_pass<false>(ws, w, ws.stage, 0, xa, xb, du, i - 1, valid);
    std::swap(xa, xb);
    for (int s = 1; s < ws.substeps; ++s) {  // further sub-steps of the period: dynamics only
      model_substep(ws, xa, xb, du, static_cast<std::size_t>(i - 1));
      std::swap(xa, xb);
    }
  }
  if (ws.any_custom_terminal) {
    set_terminal(ws, batch, xa);
    add_custom_terms(ws, w, ws.terminal, batch, valid, ws.terminal_part0);
  }
  fused_pass<true>(ws, w, ws.terminal, ws.terminal_part0, xa, nullptr, nullptr, ws.h - 1, valid);
  end_block(ws, w, blk, valid);
  for (int q = 0; q < ws.nparts; ++q) {
    double acc = 0.0;
    for (int l = 0; l < kLanes; ++l) acc += w.part_lanes[static_cast<std::size_t>(q * kLanes + l)];
    part_sums[q] += acc;
  }
}

}  // namespace r2r::mppi_detail::avx512
