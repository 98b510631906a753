#pragma once
// Private to the AVX-512 backend (src/core/mppi/backend/avx512/): the intrinsic forms of the
// fast MPPI's kernels (../../kernels.hpp), 16 sample lanes per register, each bit for bit the
// lane loop it replaces where the lane loop exists (tested: noise_test.cpp, isa_test.cpp).
// Only this folder's files include it; they are compiled into r2r_mppi_avx512 (CMakeLists.txt).
#if !(defined(__AVX512F__) && defined(__AVX512DQ__))
#error "the avx512 MPPI backend needs AVX-512F/DQ enabled in the compiler flags (e.g. R2R_NATIVE on an AVX-512 CPU)"
#endif
#include <immintrin.h>

#include <cstdint>

#include "../../kernels.hpp"

namespace r2r::mppi_detail::avx512 {

/// The icdf16 coefficient rows as vpermps tables indexed by the biased exponent of x: lane j
/// holds octave (j + 2) mod 16 (x in octave o has biased exponent 126 + o, whose low 4 bits
/// are (o - 2) mod 16).
struct Icdf16Tables {
  __m512 c[kIcdf16Degree + 1];
  Icdf16Tables() {
    alignas(64) float row[16];
    for (int k = 0; k <= kIcdf16Degree; ++k) {
      for (int j = 0; j < 16; ++j) row[j] = kIcdf16Coef[k][(j + 2) & 15];
      c[k] = _mm512_load_ps(row);
    }
  }
};

/// icdf16 of 16 lanes: the low 16 bits of w (kHigh: the high 16 bits), as icdf16() does.
/// (icdf16_of_word below picks the half of flat row j = 0..7 of a call's words.)
template <bool kHigh>
inline __m512 icdf16_16(__m512i w, const Icdf16Tables& tab) {
  // m: all ones where h >= 32768 (bit 15 of h); q = (h ^ m) & 0x7FFF = min(h, 65535 - h).
  __m512i m, hv;
  if constexpr (kHigh) {
    m = _mm512_srai_epi32(w, 31);
    hv = _mm512_srli_epi32(w, 16);
  } else {
    m = _mm512_srai_epi32(_mm512_slli_epi32(w, 16), 31);
    hv = w;
  }
  const __m512i q = _mm512_ternarylogic_epi32(hv, m, _mm512_set1_epi32(0x7FFF), 0x28);  // (A ^ B) & C
  const __m512 x = _mm512_add_ps(_mm512_cvtepi32_ps(q), _mm512_set1_ps(0.5f));
  const __m512i idx = _mm512_srli_epi32(_mm512_castps_si512(x), 23);
  const __m512 t = _mm512_sub_ps(_mm512_getmant_ps(x, _MM_MANT_NORM_1_2, _MM_MANT_SIGN_zero), _mm512_set1_ps(1.5f));
  __m512 z = _mm512_permutexvar_ps(idx, tab.c[0]);
#pragma GCC unroll 8
  for (int k = 1; k <= kIcdf16Degree; ++k) z = _mm512_fmadd_ps(z, t, _mm512_permutexvar_ps(idx, tab.c[k]));
  // Negate where h >= 32768: z ^ (m & sign bit).
  return _mm512_castsi512_ps(
      _mm512_ternarylogic_epi32(_mm512_castps_si512(z), m, _mm512_set1_epi32(static_cast<int>(0x80000000u)), 0x78));  // A ^ (B & C)
}

/// The icdf16 normal of row j (0..7) of a Philox call's words x: half j % 2 of word j / 2.
template <int Q>
inline __m512 icdf16_of_word(const __m512i (&x)[4][Q], int j, int q, const Icdf16Tables& tab) {
  return j % 2 == 0 ? icdf16_16<false>(x[j / 2][q], tab) : icdf16_16<true>(x[j / 2][q], tab);
}

/// Philox4x32-10 on 16 lanes held in registers (bit-identical to Random123's philox4x32).
/// mulhilo: even lanes' 64-bit products from vpmuludq, odd lanes' from the input shifted down;
/// hi and lo words are put in place with one merge-masked pair swap each (5 ops per product).
inline void philox16(__m512i x0, __m512i x1, __m512i x2, __m512i x3, std::uint32_t k0, std::uint32_t k1,
                     __m512i& o0, __m512i& o1, __m512i& o2, __m512i& o3) {
  const __m512i m0 = _mm512_set1_epi64(kPhiloxM0), m1 = _mm512_set1_epi64(kPhiloxM1);
  std::uint32_t ka = k0, kb = k1;
#pragma GCC unroll 10
  for (int r = 0; r < kPhiloxRounds; ++r) {
    const __m512i e0 = _mm512_mul_epu32(x0, m0);
    const __m512i d0 = _mm512_mul_epu32(_mm512_srli_epi64(x0, 32), m0);
    const __m512i e1 = _mm512_mul_epu32(x2, m1);
    const __m512i d1 = _mm512_mul_epu32(_mm512_srli_epi64(x2, 32), m1);
    const __m512i hi0 = _mm512_mask_shuffle_epi32(d0, 0x5555, e0, _MM_PERM_CDAB);
    const __m512i lo0 = _mm512_mask_shuffle_epi32(e0, 0xAAAA, d0, _MM_PERM_CDAB);
    const __m512i hi1 = _mm512_mask_shuffle_epi32(d1, 0x5555, e1, _MM_PERM_CDAB);
    const __m512i lo1 = _mm512_mask_shuffle_epi32(e1, 0xAAAA, d1, _MM_PERM_CDAB);
    x0 = _mm512_ternarylogic_epi32(hi1, x1, _mm512_set1_epi32(static_cast<int>(ka)), 0x96);
    x1 = lo1;
    x2 = _mm512_ternarylogic_epi32(hi0, x3, _mm512_set1_epi32(static_cast<int>(kb)), 0x96);
    x3 = lo0;
    ka += kPhiloxW0;
    kb += kPhiloxW1;
  }
  o0 = x0;
  o1 = x1;
  o2 = x2;
  o3 = x3;
}

/// -2 ln(u), u = uniform_open0(a) in (0, 1], 16 lanes: exponent and mantissa by vgetexp/vgetmant,
/// mantissa folded to [sqrt(1/2), sqrt(2)), then the Cephes logf polynomial (~1 ulp).
inline __m512 minus2_log_open0_16(__m512i a) {
  const __m512 u = _mm512_mul_ps(_mm512_cvtepi32_ps(_mm512_add_epi32(_mm512_srli_epi32(a, 8), _mm512_set1_epi32(1))),
                                 _mm512_set1_ps(0x1.0p-24f));
  __m512 m = _mm512_getmant_ps(u, _MM_MANT_NORM_1_2, _MM_MANT_SIGN_zero);  // [1, 2)
  __m512 e = _mm512_getexp_ps(u);                                          // floor(log2 u)
  const __mmask16 big = _mm512_cmp_ps_mask(m, _mm512_set1_ps(1.41421356237309505f), _CMP_GT_OQ);
  m = _mm512_mask_mul_ps(m, big, m, _mm512_set1_ps(0.5f));
  e = _mm512_mask_add_ps(e, big, e, _mm512_set1_ps(1.0f));
  const __m512 f = _mm512_sub_ps(m, _mm512_set1_ps(1.0f));  // [sqrt(1/2) - 1, sqrt(2) - 1)
  const __m512 z = _mm512_mul_ps(f, f);
  __m512 y = _mm512_set1_ps(7.0376836292e-2f);
  y = _mm512_fmadd_ps(y, f, _mm512_set1_ps(-1.1514610310e-1f));
  y = _mm512_fmadd_ps(y, f, _mm512_set1_ps(1.1676998740e-1f));
  y = _mm512_fmadd_ps(y, f, _mm512_set1_ps(-1.2420140846e-1f));
  y = _mm512_fmadd_ps(y, f, _mm512_set1_ps(1.4249322787e-1f));
  y = _mm512_fmadd_ps(y, f, _mm512_set1_ps(-1.6668057665e-1f));
  y = _mm512_fmadd_ps(y, f, _mm512_set1_ps(2.0000714765e-1f));
  y = _mm512_fmadd_ps(y, f, _mm512_set1_ps(-2.4999993993e-1f));
  y = _mm512_fmadd_ps(y, f, _mm512_set1_ps(3.3333331174e-1f));
  y = _mm512_mul_ps(_mm512_mul_ps(y, f), z);
  y = _mm512_fmadd_ps(e, _mm512_set1_ps(-2.12194440e-4f), y);
  y = _mm512_fmadd_ps(z, _mm512_set1_ps(-0.5f), y);
  const __m512 ln = _mm512_fmadd_ps(e, _mm512_set1_ps(0.693359375f), _mm512_add_ps(f, y));
  return _mm512_mul_ps(ln, _mm512_set1_ps(-2.0f));
}

/// sqrt(y), y >= 0: vrsqrt14 (rel. error 2^-14) and one Newton step (-> ~1e-8); sqrt(0) = 0.
inline __m512 sqrt_nonneg16(__m512 y) {
  const __m512 r = _mm512_rsqrt14_ps(y);
  const __m512 yr = _mm512_mul_ps(y, r);
  const __m512 t = _mm512_fnmadd_ps(_mm512_mul_ps(yr, r), _mm512_set1_ps(0.5f), _mm512_set1_ps(1.5f));
  const __mmask16 pos = _mm512_cmp_ps_mask(y, _mm512_setzero_ps(), _CMP_GT_OQ);
  return _mm512_maskz_mul_ps(pos, yr, t);
}

/// cos(2 pi u), sin(2 pi u), u = uniform_open1(b), 16 lanes. Exact quadrant reduction on the
/// 24-bit integer: v = b >> 8 = q 2^22 + rem, q = round(v / 2^22) mod 4, |rem| <= 2^21, so
/// 2 pi u = q pi/2 + t with |t| <= pi/4; Cephes sinf/cosf polynomials on t (~1 ulp).
inline void sincos_2pi_open1_16(__m512i b, __m512& c, __m512& s) {
  const __m512i v = _mm512_srli_epi32(b, 8);
  const __m512i q = _mm512_srli_epi32(_mm512_add_epi32(v, _mm512_set1_epi32(1 << 21)), 22);  // 0..4
  const __m512i rem = _mm512_sub_epi32(v, _mm512_slli_epi32(q, 22));
  const __m512 t = _mm512_mul_ps(_mm512_cvtepi32_ps(rem), _mm512_set1_ps(6.28318530717958648f * 0x1.0p-24f));
  const __m512 z = _mm512_mul_ps(t, t);
  __m512 sp = _mm512_set1_ps(-1.9515295891e-4f);
  sp = _mm512_fmadd_ps(sp, z, _mm512_set1_ps(8.3321608736e-3f));
  sp = _mm512_fmadd_ps(sp, z, _mm512_set1_ps(-1.6666654611e-1f));
  const __m512 s0 = _mm512_fmadd_ps(_mm512_mul_ps(sp, z), t, t);
  __m512 cp = _mm512_set1_ps(2.443315711809948e-5f);
  cp = _mm512_fmadd_ps(cp, z, _mm512_set1_ps(-1.388731625493765e-3f));
  cp = _mm512_fmadd_ps(cp, z, _mm512_set1_ps(4.166664568298827e-2f));
  const __m512 c0 = _mm512_fmadd_ps(_mm512_mul_ps(cp, z), z, _mm512_fnmadd_ps(z, _mm512_set1_ps(0.5f), _mm512_set1_ps(1.0f)));
  // Quadrant q: (cos, sin) = (c0, s0), (-s0, c0), (-c0, -s0), (s0, -c0).
  const __mmask16 odd = _mm512_test_epi32_mask(q, _mm512_set1_epi32(1));
  const __m512 cc = _mm512_mask_blend_ps(odd, c0, s0);
  const __m512 ss = _mm512_mask_blend_ps(odd, s0, c0);
  const __m512i two = _mm512_set1_epi32(2);
  const __m512i csign = _mm512_slli_epi32(_mm512_and_si512(_mm512_add_epi32(q, _mm512_set1_epi32(1)), two), 30);
  const __m512i ssign = _mm512_slli_epi32(_mm512_and_si512(q, two), 30);
  c = _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(cc), csign));
  s = _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(ss), ssign));
}

/// Box-Muller of 16 word pairs in registers: zc = sqrt(-2 ln u1) cos(2 pi u2), zs = ... sin.
inline void box_muller16(__m512i a, __m512i b, __m512& zc, __m512& zs) {
  const __m512 rad = sqrt_nonneg16(minus2_log_open0_16(a));
  __m512 c, s;
  sincos_2pi_open1_16(b, c, s);
  zc = _mm512_mul_ps(rad, c);
  zs = _mm512_mul_ps(rad, s);
}
/// Q independent 16-lane Philox4x32-10 calls, interleaved round by round so that the CPU
/// overlaps their dependency chains (one call alone is latency-bound: ~6 cycles per round).
/// x[w][q]: word w of call q (in: counters, out: results). Same result as Q philox16 calls.
template <int Q>
inline void philox16xq(__m512i (&x)[4][Q], std::uint32_t k0, std::uint32_t k1) {
  const __m512i m0 = _mm512_set1_epi64(kPhiloxM0), m1 = _mm512_set1_epi64(kPhiloxM1);
  std::uint32_t ka = k0, kb = k1;
#pragma GCC unroll 10
  for (int r = 0; r < kPhiloxRounds; ++r) {
    const __m512i va = _mm512_set1_epi32(static_cast<int>(ka)), vb = _mm512_set1_epi32(static_cast<int>(kb));
#pragma GCC unroll 8
    for (int q = 0; q < Q; ++q) {
      const __m512i e0 = _mm512_mul_epu32(x[0][q], m0);
      const __m512i d0 = _mm512_mul_epu32(_mm512_srli_epi64(x[0][q], 32), m0);
      const __m512i e1 = _mm512_mul_epu32(x[2][q], m1);
      const __m512i d1 = _mm512_mul_epu32(_mm512_srli_epi64(x[2][q], 32), m1);
      const __m512i hi0 = _mm512_mask_shuffle_epi32(d0, 0x5555, e0, _MM_PERM_CDAB);
      const __m512i lo0 = _mm512_mask_shuffle_epi32(e0, 0xAAAA, d0, _MM_PERM_CDAB);
      const __m512i hi1 = _mm512_mask_shuffle_epi32(d1, 0x5555, e1, _MM_PERM_CDAB);
      const __m512i lo1 = _mm512_mask_shuffle_epi32(e1, 0xAAAA, d1, _MM_PERM_CDAB);
      x[0][q] = _mm512_ternarylogic_epi32(hi1, x[1][q], va, 0x96);
      x[1][q] = lo1;
      x[2][q] = _mm512_ternarylogic_epi32(hi0, x[3][q], vb, 0x96);
      x[3][q] = lo0;
    }
    ka += kPhiloxW0;
    kb += kPhiloxW1;
  }
}

/// Q independent Box-Muller transforms of 16 word pairs each, interleaved step by step (the
/// same operations per lane as box_muller16, so bit-identical to it).
template <int Q>
inline void box_muller16xq(const __m512i (&a)[Q], const __m512i (&b)[Q], __m512 (&zc)[Q], __m512 (&zs)[Q]) {
  __m512 f[Q], e[Q], y[Q], z[Q];
#pragma GCC unroll 8
  for (int q = 0; q < Q; ++q) {
    const __m512 u = _mm512_mul_ps(
        _mm512_cvtepi32_ps(_mm512_add_epi32(_mm512_srli_epi32(a[q], 8), _mm512_set1_epi32(1))), _mm512_set1_ps(0x1.0p-24f));
    __m512 m = _mm512_getmant_ps(u, _MM_MANT_NORM_1_2, _MM_MANT_SIGN_zero);
    e[q] = _mm512_getexp_ps(u);
    const __mmask16 big = _mm512_cmp_ps_mask(m, _mm512_set1_ps(1.41421356237309505f), _CMP_GT_OQ);
    m = _mm512_mask_mul_ps(m, big, m, _mm512_set1_ps(0.5f));
    e[q] = _mm512_mask_add_ps(e[q], big, e[q], _mm512_set1_ps(1.0f));
    f[q] = _mm512_sub_ps(m, _mm512_set1_ps(1.0f));
    // ln(1 + f) = 2 atanh(s), s = f / (2 + f), |s| <= 0.1716: 1/(2 + f) by vrcp14 and one
    // Newton step (rel. error ~1e-8); then y = -2 ln u = -4 s (1 + s^2/3 + s^4/5 + s^6/7)
    // - 2 e ln 2 (the next term, s^8/9, is < 1e-7 relative).
    const __m512 d = _mm512_add_ps(f[q], _mm512_set1_ps(2.0f));
    __m512 r = _mm512_rcp14_ps(d);
    r = _mm512_mul_ps(r, _mm512_fnmadd_ps(d, r, _mm512_set1_ps(2.0f)));
    y[q] = _mm512_mul_ps(f[q], _mm512_mul_ps(r, _mm512_set1_ps(-4.0f)));  // -4 s
    const __m512 s2 = _mm512_mul_ps(y[q], y[q]);                         // 16 s^2
    z[q] = _mm512_fmadd_ps(s2, _mm512_set1_ps(1.0f / (7.0f * 4096.0f)), _mm512_set1_ps(1.0f / (5.0f * 256.0f)));
    z[q] = _mm512_fmadd_ps(z[q], s2, _mm512_set1_ps(1.0f / (3.0f * 16.0f)));
    z[q] = _mm512_mul_ps(z[q], s2);  // s^2/3 + s^4/5 + s^6/7
  }
  __m512 rad[Q];
#pragma GCC unroll 8
  for (int q = 0; q < Q; ++q) {
    const __m512 yy = _mm512_fmadd_ps(y[q], z[q], y[q]);
    rad[q] = sqrt_nonneg16(_mm512_fmadd_ps(e[q], _mm512_set1_ps(-1.38629436111989061f), yy));
  }
#pragma GCC unroll 8
  for (int q = 0; q < Q; ++q) {
    __m512 c, sn;
    sincos_2pi_open1_16(b[q], c, sn);
    zc[q] = _mm512_mul_ps(rad[q], c);
    zs[q] = _mm512_mul_ps(rad[q], sn);
  }
}

/// The applied perturbation of 16 lanes from their normals z: du = clamp(u_nom + sigma z, lo, hi)
/// - u_nom with torque limits, sigma z without. kFma: u_nom + sigma z as one FMA (the icdf16
/// stream) or a multiply, then an add (the Box-Muller stream: its values, bit for bit, since it began).
template <bool kFma>
inline __m512 clamped_du16(__m512 z, __m512 sg, __m512 un, __m512 lo, __m512 hi, bool limits) {
  if (!limits) return _mm512_mul_ps(sg, z);
  const __m512 u = kFma ? _mm512_fmadd_ps(sg, z, un) : _mm512_add_ps(un, _mm512_mul_ps(sg, z));
  return _mm512_sub_ps(_mm512_min_ps(_mm512_max_ps(u, lo), hi), un);
}

/// The Philox words of Q x 16 lanes of the MPPI stream: counters (c0[q], g, i, s), key (k0, k1).
template <int Q>
inline void philox_words16xq(const __m512i (&c0)[Q], __m512i vg, __m512i vi, __m512i vs, std::uint32_t k0,
                             std::uint32_t k1, __m512i (&x)[4][Q]) {
  for (int q = 0; q < Q; ++q) {
    x[0][q] = c0[q];
    x[1][q] = vg;
    x[2][q] = vi;
    x[3][q] = vs;
  }
  philox16xq<Q>(x, k0, k1);
}

/// 4 x Q x 16 normals of the MPPI stream: Philox counters (c0[q], g, i, s) -> words -> two
/// Box-Muller transforms per call; z[j][q] holds the normals of flat index 4 g + j.
template <int Q>
inline void philox_normals16xq(const __m512i (&c0)[Q], __m512i vg, __m512i vi, __m512i vs, std::uint32_t k0,
                               std::uint32_t k1, __m512 (&z)[4][Q]) {
  __m512i x[4][Q];
  philox_words16xq<Q>(c0, vg, vi, vs, k0, k1, x);
  box_muller16xq<Q>(x[0], x[1], z[0], z[1]);
  box_muller16xq<Q>(x[2], x[3], z[2], z[3]);
}

}  // namespace r2r::mppi_detail::avx512
