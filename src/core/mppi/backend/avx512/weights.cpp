// The AVX-512 backend's weights kernels (backend.hpp): the weights, the ESS and the weighted row
// sums on 16 lanes in registers.
#include <algorithm>

#include "avx512.hpp"
#include "simd.hpp"

namespace r2r::mppi_detail::avx512 {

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

void weighted_row_sums(const float* wt, const float* rows, std::size_t stride, int nrows, double* swe, float* lanes) {
  (void)lanes;
  weighted_row_sums16(wt, rows, stride, nrows, swe);
}

void block_weights(const Workspace& ws, BlockScratch& w, int blk, float ref_min, float inv_t) {
  const int b = ws.block;
  const float* __restrict sb = ws.block_costs(blk);
  float* __restrict wt = w.weight.p;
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
}

double ess_at(const Workspace& ws, const float* costs, float m, double t, float* __restrict scratch) {
  const long total = static_cast<long>(ws.nblocks) * ws.block;
  double sw = 0.0, sw2 = 0.0;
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
  return sw2 > 0.0 ? sw * sw / sw2 : 0.0;
}

}  // namespace r2r::mppi_detail::avx512
