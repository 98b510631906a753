// The weights phase: eq. (11) weights per block, the block's weighted sums, the ESS temperature
// search and the serial combination of the block records (log-sum-exp rescaling, in double).
#include "weights.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "kernels.hpp"
#include "lanes.hpp"
#include "regenerate.hpp"
#include "sampling.hpp"

namespace r2r::mppi_detail::inline R2R_MPPI_ISA {  // compiled once per ISA path (isa.hpp)

#if defined(R2R_MPPI_AVX512)
namespace {
/// 16 x 16 floats in registers transposed: r[j] lane l becomes r[l] lane j.
inline void transpose16(__m512 (&r)[16]) {
  __m512 t[16], u[16];
  for (int i = 0; i < 8; ++i) {
    t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
  }
  for (int i = 0; i < 4; ++i) {  // per 128-bit chunk: column 4 chunk + k of rows 4i..4i+3 into u[4i + k]
    u[4 * i + 0] = _mm512_shuffle_ps(t[4 * i], t[4 * i + 2], 0x44);
    u[4 * i + 1] = _mm512_shuffle_ps(t[4 * i], t[4 * i + 2], 0xEE);
    u[4 * i + 2] = _mm512_shuffle_ps(t[4 * i + 1], t[4 * i + 3], 0x44);
    u[4 * i + 3] = _mm512_shuffle_ps(t[4 * i + 1], t[4 * i + 3], 0xEE);
  }
  for (int k = 0; k < 4; ++k) {  // 4 x 4 transpose of 128-bit chunks among u[k], u[4 + k], u[8 + k], u[12 + k]
    const __m512 v0 = _mm512_shuffle_f32x4(u[k], u[4 + k], 0x44), v1 = _mm512_shuffle_f32x4(u[k], u[4 + k], 0xEE);
    const __m512 v2 = _mm512_shuffle_f32x4(u[8 + k], u[12 + k], 0x44), v3 = _mm512_shuffle_f32x4(u[8 + k], u[12 + k], 0xEE);
    r[k] = _mm512_shuffle_f32x4(v0, v2, 0x88);
    r[4 + k] = _mm512_shuffle_f32x4(v0, v2, 0xDD);
    r[8 + k] = _mm512_shuffle_f32x4(v1, v3, 0x88);
    r[12 + k] = _mm512_shuffle_f32x4(v1, v3, 0xDD);
  }
}

/// swe[j] = the sum over lanes l in order (in double) of the 16 float lane partials
/// sum_s w[s + l] x_j[s + l], x_j = rows + j stride: the same values as lane_dot_partials and
/// the lane-order double sum per row, but 16 rows at a time (independent FMA chains, one load of
/// w for 16 rows) and the partials transposed in registers so that the double sums run 8 rows
/// per instruction.
void weighted_row_sums16(const float* __restrict wt, const float* __restrict rows, std::size_t stride, int nrows,
                         double* __restrict swe) {
  for (int j0 = 0; j0 < nrows; j0 += 16) {
    const int m = std::min(16, nrows - j0);
    const float* x[16];
    for (int r = 0; r < 16; ++r) x[r] = rows + static_cast<std::size_t>(j0 + std::min(r, m - 1)) * stride;
    __m512 acc[16];
    for (int r = 0; r < 16; ++r) acc[r] = _mm512_setzero_ps();
    for (std::size_t s = 0; s < stride; s += 16) {
      const __m512 wv = _mm512_load_ps(wt + s);
#pragma GCC unroll 16
      for (int r = 0; r < 16; ++r) acc[r] = _mm512_fmadd_ps(wv, _mm512_load_ps(x[r] + s), acc[r]);
    }
    transpose16(acc);
    __m512d lo = _mm512_setzero_pd(), hi = _mm512_setzero_pd();
    for (int l = 0; l < 16; ++l) {
      lo = _mm512_add_pd(lo, _mm512_cvtps_pd(_mm512_castps512_ps256(acc[l])));
      hi = _mm512_add_pd(hi, _mm512_cvtps_pd(_mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(acc[l]), 1))));
    }
    alignas(64) double out[16];
    _mm512_store_pd(out, lo);
    _mm512_store_pd(out + 8, hi);
    for (int r = 0; r < m; ++r) swe[j0 + r] = out[r];
  }
}
}  // namespace
#endif

void weighted_row_sums_reference(const float* wt, const float* rows, std::size_t stride, int nrows, double* swe,
                                 float* lanes) {
  const int b = static_cast<int>(stride);
  for (int j = 0; j < nrows; ++j)
    lane_dot_partials(wt, rows + static_cast<std::size_t>(j) * stride, b, lanes + static_cast<std::size_t>(j) * kLanes);
  for (int j = 0; j < nrows; ++j) swe[j] = 0.0;
  for (int l = 0; l < kLanes; ++l)
    for (int j = 0; j < nrows; ++j) swe[j] += static_cast<double>(lanes[static_cast<std::size_t>(j) * kLanes + static_cast<std::size_t>(l)]);
}

void weighted_row_sums(const float* wt, const float* rows, std::size_t stride, int nrows, double* swe, float* lanes) {
#if defined(R2R_MPPI_AVX512)
  (void)lanes;
  weighted_row_sums16(wt, rows, stride, nrows, swe);
#else
  weighted_row_sums_reference(wt, rows, stride, nrows, swe, lanes);
#endif
}

namespace {

// Plain statistics of the block's costs (finite count and sum).
void block_stats(const Workspace& ws, int blk, BlockRecord& rec) {
  const int b = ws.block;
  const float* __restrict sb = ws.block_costs(blk);
  float acc[kLanes] = {};
  float cnt[kLanes] = {};
  for (int s0 = 0; s0 < b; s0 += kLanes)
    for (int l = 0; l < kLanes; ++l) {
      const float x = sb[s0 + l];
      const bool fin = x < kInf;
      acc[l] += fin ? x : 0.f;
      cnt[l] += fin ? 1.f : 0.f;
    }
  rec.sum_cost = 0.0;
  rec.finite = 0;
  for (int l = 0; l < kLanes; ++l) {
    rec.sum_cost += acc[l];
    rec.finite += static_cast<long>(cnt[l]);
  }
}

/// Weights w = exp(-(S - ref_min) / T) of the block into w.weight (float).
void block_weights(const Workspace& ws, BlockScratch& w, int blk, float ref_min, float inv_t) {
  const int b = ws.block;
  const float* __restrict sb = ws.block_costs(blk);
  float* __restrict wt = w.weight.p;
#if defined(R2R_MPPI_AVX512)
  // fast_exp_neg(-(S - ref_min) inv_t) on 16 lanes with the same operations (and the same
  // contractions GCC makes in the scalar loop): bitwise the same weights.
  const __m512 vm = _mm512_set1_ps(ref_min), vit = _mm512_set1_ps(inv_t);
  const __m512 sign = _mm512_castsi512_ps(_mm512_set1_epi32(static_cast<int>(0x80000000u)));
  for (int l0 = 0; l0 < b; l0 += 16) {
    __m512 x = _mm512_mul_ps(_mm512_xor_ps(_mm512_sub_ps(_mm512_load_ps(sb + l0), vm), sign), vit);
    const __mmask16 ok = _mm512_cmp_ps_mask(x, _mm512_set1_ps(-87.0f), _CMP_GE_OQ);
    x = _mm512_maskz_mov_ps(ok, x);
    const __m512 nn = _mm512_roundscale_ps(_mm512_fmadd_ps(x, _mm512_set1_ps(1.44269504088896341f), _mm512_set1_ps(0.5f)),
                                           _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
    __m512 r = _mm512_fnmadd_ps(nn, _mm512_set1_ps(0.693359375f), x);
    r = _mm512_fmadd_ps(nn, _mm512_set1_ps(2.12194440e-4f), r);
    const __m512 z = _mm512_mul_ps(r, r);
    __m512 p = _mm512_fmadd_ps(r, _mm512_set1_ps(1.9875691500e-4f), _mm512_set1_ps(1.3981999507e-3f));
    p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(8.3334519073e-3f));
    p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(4.1665795894e-2f));
    p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.6666665459e-1f));
    p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(5.0000001201e-1f));
    p = _mm512_add_ps(_mm512_fmadd_ps(p, z, r), _mm512_set1_ps(1.0f));
    const __m512 scale = _mm512_castsi512_ps(
        _mm512_slli_epi32(_mm512_add_epi32(_mm512_cvttps_epi32(nn), _mm512_set1_epi32(127)), 23));
    _mm512_store_ps(wt + l0, _mm512_maskz_mul_ps(ok, p, scale));
  }
#else
  for (int l = 0; l < b; ++l) wt[l] = fast_exp_neg(-(sb[l] - ref_min) * inv_t);
#endif
}

/// The weighted sums of the block (weights in w.weight, perturbations in w.perturbation).
void weighted_sums(Workspace& ws, BlockScratch& w, int blk, double ref_min, BlockRecord& rec) {
  const int b = ws.block, nflat = ws.nflat;
  const auto ub = static_cast<std::size_t>(b);
  const float* __restrict wt = w.weight.p;
  rec.reference_min = ref_min;
  // Same values as lane_sum / lane_dot per row (b is a multiple of kLanes): every row's 16 float
  // lane partials, then their double sum in lane order (on AVX-512 16 rows at a time).
  float* __restrict ra = w.sum_lanes.p;
  double* swe = ws.sums(blk);
  weighted_row_sums(wt, w.perturbation.p, ub, nflat, swe, ra);
  lane_sum_partials(wt, b, ra + static_cast<std::size_t>(nflat) * kLanes);
  lane_dot_partials(wt, wt, b, ra + static_cast<std::size_t>(nflat + 1) * kLanes);
  double tot_sw = 0.0, tot_sw2 = 0.0;
  for (int l = 0; l < kLanes; ++l) {
    tot_sw += static_cast<double>(ra[static_cast<std::size_t>(nflat) * kLanes + static_cast<std::size_t>(l)]);
    tot_sw2 += static_cast<double>(ra[static_cast<std::size_t>(nflat + 1) * kLanes + static_cast<std::size_t>(l)]);
  }
  rec.sum_w = tot_sw;
  rec.sum_w2 = tot_sw2;
}

void no_weight(BlockRecord& rec) {
  rec.reference_min = std::numeric_limits<double>::infinity();
  rec.sum_w = rec.sum_w2 = 0.0;
}

}  // namespace

void accumulate_block(Workspace& ws, BlockScratch& w, int blk, double temperature) {
  BlockRecord& rec = ws.records[static_cast<std::size_t>(blk)];
  block_stats(ws, blk, rec);
  const float mb = lane_min(ws.block_costs(blk), ws.block);
  if (!(mb < kInf)) return no_weight(rec);  // no finite cost in this block
  block_weights(ws, w, blk, mb, static_cast<float>(1.0 / temperature));
  weighted_sums(ws, w, blk, mb, rec);
}

CostSummary summarize_costs(Workspace& ws) {
  CostSummary s;
  s.min = std::numeric_limits<double>::infinity();
  double sum = 0.0;
  for (int blk = 0; blk < ws.nblocks; ++blk) {
    BlockRecord& rec = ws.records[static_cast<std::size_t>(blk)];
    block_stats(ws, blk, rec);
    sum += rec.sum_cost;
    s.finite += rec.finite;
    if (rec.finite > 0) s.min = std::min<double>(s.min, lane_min(ws.block_costs(blk), ws.block));
  }
  s.mean = s.finite > 0 ? sum / static_cast<double>(s.finite) : std::numeric_limits<double>::infinity();
  return s;
}

double ess_at(const Workspace& ws, const float* costs, float m, double t, float* __restrict scratch) {
  const long total = static_cast<long>(ws.nblocks) * ws.block;
  double sw = 0.0, sw2 = 0.0;
#if defined(R2R_MPPI_AVX512)
  (void)scratch;
  // exp(-(S - m)/T) = 2^x, x = -(S - m) log2(e) / T: 2^(x - n) by its degree-6 Taylor polynomial
  // (rel. error < 2e-7 on [-1/2, 1/2]), scaled by 2^n with vscalef; x is clamped at -200 (weight 0).
  const __m512 mv = _mm512_set1_ps(m), sc = _mm512_set1_ps(static_cast<float>(-1.4426950408889634 / t));
  const __m512 lo = _mm512_set1_ps(-200.0f);
  for (long q0 = 0; q0 < total; q0 += 1024) {
    __m512 a1 = _mm512_setzero_ps(), a2 = _mm512_setzero_ps();
    const long q1 = std::min(total, q0 + 1024);
    for (long q = q0; q < q1; q += 16) {
      __m512 x = _mm512_mul_ps(_mm512_sub_ps(_mm512_load_ps(costs + static_cast<std::size_t>(q)), mv), sc);
      x = _mm512_max_ps(x, lo);  // also +inf costs: -inf -> -200; NaN never stored
      const __m512 nn = _mm512_roundscale_ps(x, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
      const __m512 f = _mm512_sub_ps(x, nn);  // [-0.5, 0.5]
      __m512 p = _mm512_set1_ps(1.5403530393e-04f);
      p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(1.3333558146e-03f));
      p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(9.6181291076e-03f));
      p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(5.5504108665e-02f));
      p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(2.4022650696e-01f));
      p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(6.9314718056e-01f));
      p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(1.0f));
      const __m512 w = _mm512_scalef_ps(p, nn);
      a1 = _mm512_add_ps(a1, w);
      a2 = _mm512_fmadd_ps(w, w, a2);
    }
    sw += static_cast<double>(_mm512_reduce_add_ps(a1));
    sw2 += static_cast<double>(_mm512_reduce_add_ps(a2));
  }
#else
  const int b = ws.block;
  const float it_f = static_cast<float>(1.0 / t);
  for (long q0 = 0; q0 < total; q0 += b) {
    const float* __restrict sb = costs + static_cast<std::size_t>(q0);
    for (int l = 0; l < b; ++l) scratch[l] = fast_exp_neg(-(sb[l] - m) * it_f);
    sw += lane_sum(scratch, b);
    sw2 += lane_dot(scratch, scratch, b);
  }
#endif
  return sw2 > 0.0 ? sw * sw / sw2 : 0.0;
}

double temperature_for_target(const Workspace& ws, const CostSummary& summary, double target, float* scratch) {
  if (summary.finite == 0) return ws.settings.lambda;
  const float mf = static_cast<float>(summary.min);
  auto ess_of = [&](double t) { return ess_at(ws, ws.costs.p, mf, t, scratch); };
  return temperature_for_ess(target, summary.mean - summary.min, ess_of);
}

double temperature_with_following_r(Workspace& ws, CostSummary& summary, double target, float* scratch) {
  const double lambda = ws.settings.lambda;
  if (summary.finite == 0) return lambda;
  const auto total = static_cast<std::size_t>(ws.nblocks) * static_cast<std::size_t>(ws.block);
  const float* __restrict s = ws.costs.p;
  const float* __restrict c = ws.control_costs.p;
  float* __restrict adj = ws.tempered_costs.p;
  auto temper = [&](double t) {  // the costs at R(t) into adj; returns their minimum
    const float f = static_cast<float>(t / lambda - 1.0);
    float m = kInf;
    for (std::size_t q = 0; q < total; ++q) {
      float v = s[q] < kInf ? s[q] + f * c[q] : kInf;
      v = v < kInf ? v : kInf;  // NaN -> +inf (no weight)
      adj[q] = v;
      m = v < m ? v : m;
    }
    return m;
  };
  auto ess_of = [&](double t) {
    const float m = temper(t);
    return m < kInf ? ess_at(ws, adj, m, t, scratch) : 0.0;
  };
  const double t = temperature_for_ess(target, summary.mean - summary.min, ess_of);
  temper(t);
  std::memcpy(ws.costs.p, adj, total * sizeof(float));
  summary = summarize_costs(ws);
  return t;
}

void reweight_block(Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, const CostSummary& summary,
                    double temperature) {
  using Clock = std::chrono::steady_clock;
  BlockRecord& rec = ws.records[static_cast<std::size_t>(blk)];
  const auto a = Clock::now();
  if (rec.finite == 0) return no_weight(rec);
  const double gm = summary.min;
  const float mf = static_cast<float>(gm);
  block_weights(ws, w, blk, mf, static_cast<float>(1.0 / temperature));
  // Weights below e^-27.6 = 1e-12 (of the best sample's 1) are set to exactly 0: all K of them
  // together change sum w by < 3e-8 relative (below float rounding), and their perturbations
  // need not be regenerated.
  const int b = ws.block;
  {
    const float* __restrict sb = ws.block_costs(blk);
    const float cut = mf + 27.631021f * static_cast<float>(temperature);
    float* __restrict wt = w.weight.p;
    for (int l = 0; l < b; ++l) wt[l] = sb[l] > cut ? 0.0f : wt[l];
  }
  bool any = false;
  for (int l0 = 0; l0 < b; l0 += kLanes) {
    bool nz = false;
    for (int l = 0; l < kLanes; ++l) nz |= w.weight[static_cast<std::size_t>(l0 + l)] != 0.0f;
    w.group_needed[static_cast<std::size_t>(l0 / kLanes)] = nz ? 1u : 0u;
    any = any || nz;
  }
  if (!any) {
    rec.reference_min = gm;
    rec.sum_w = rec.sum_w2 = 0.0;
    double* swe = ws.sums(blk);
    for (int j = 0; j < ws.nflat; ++j) swe[j] = 0.0;
    w.t_update += seconds(a, Clock::now());
    return;
  }
  const auto b2 = Clock::now();
#if defined(R2R_MPPI_AVX512)
  // The regeneration computes du from the noise alone; the drive clamp (a sequential clamp along
  // each sample's horizon) needs the whole sequence, so with drive limits the block is re-sampled
  // through sample_block, which applies it, as on the portable backend.
  if (!ws.drive_clamp) {
    regenerate_weighted_sums(ws, w, blk, iteration, gm, rec);
    w.t_sampling += seconds(b2, Clock::now());
    w.t_update += seconds(a, b2);
    return;
  }
#endif
  sample_block(ws, w, blk, iteration, w.group_needed.data());
  const auto c2 = Clock::now();
  weighted_sums(ws, w, blk, gm, rec);
  w.t_sampling += seconds(b2, c2);
  w.t_update += seconds(a, b2) + seconds(c2, Clock::now());
}

Combined combine_blocks(Workspace& ws, double temperature, std::span<double> part_sums) {
  Combined c;
  c.min = std::numeric_limits<double>::infinity();
  for (const auto& rec : ws.records) c.min = std::min(c.min, rec.reference_min);
  double sum_cost = 0.0;
  long finite = 0;
  std::fill(ws.update.begin(), ws.update.end(), 0.0);
  std::fill(part_sums.begin(), part_sums.end(), 0.0);
  for (int blk = 0; blk < ws.nblocks; ++blk) {
    const BlockRecord& rec = ws.records[static_cast<std::size_t>(blk)];
    const double* swe = ws.sums(blk);
    sum_cost += rec.sum_cost;
    finite += rec.finite;
    for (int q = 0; q < ws.nparts; ++q) part_sums[static_cast<std::size_t>(q)] += swe[ws.nflat + q];
    if (!std::isfinite(rec.reference_min) || rec.sum_w == 0.0) continue;
    const double f = std::exp(-(rec.reference_min - c.min) / temperature);
    c.sum_w += rec.sum_w * f;
    c.sum_w2 += rec.sum_w2 * f * f;
    for (int j = 0; j < ws.nflat; ++j) ws.update[static_cast<std::size_t>(j)] += swe[j] * f;
  }
  c.ok = std::isfinite(c.min) && c.sum_w > 0.0 && std::isfinite(c.sum_w);
  for (int j = 0; c.ok && j < ws.nflat; ++j) c.ok = std::isfinite(ws.update[static_cast<std::size_t>(j)]);
  c.mean = finite > 0 ? sum_cost / static_cast<double>(finite) : std::numeric_limits<double>::infinity();
  return c;
}

}  // namespace r2r::mppi_detail
