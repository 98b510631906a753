#pragma once
// Private to r2r_core: the vectorisable kernels of the fast MPPI (Philox4x32-10, Box-Muller with
// float polynomial log/sin/cos, exp). Written as plain loops over sample lanes that GCC/Clang
// vectorise with the project's -O3 -march=native (no -ffast-math needed: no libm calls). Every
// CPU backend (backend.hpp) and the shared phase code use them; the AVX-512 backend's intrinsic
// forms of the same kernels are in backend/avx512/simd.hpp.
#include <bit>
#include <cmath>
#include <cstdint>

#include "icdf16_table.hpp"

namespace r2r::mppi_detail {


inline constexpr std::uint32_t kPhiloxM0 = 0xD2511F53u;
inline constexpr std::uint32_t kPhiloxM1 = 0xCD9E8D57u;
inline constexpr std::uint32_t kPhiloxW0 = 0x9E3779B9u;
inline constexpr std::uint32_t kPhiloxW1 = 0xBB67AE85u;
inline constexpr int kPhiloxRounds = 10;

/// Uniform in (0, 1] from the top 24 bits (for the logarithm).
inline float uniform_open0(std::uint32_t w) { return static_cast<float>((w >> 8) + 1u) * 0x1.0p-24f; }
/// Uniform in [0, 1) from the top 24 bits (for the angle).
inline float uniform_open1(std::uint32_t w) { return static_cast<float>(w >> 8) * 0x1.0p-24f; }
inline double uniform_open0_d(std::uint32_t w) { return static_cast<double>((w >> 8) + 1u) * 0x1.0p-24; }
inline double uniform_open1_d(std::uint32_t w) { return static_cast<double>(w >> 8) * 0x1.0p-24; }

/// Natural log for x in [2^-24, 1] (Cephes logf polynomial, ~1 ulp), branch-free.
inline float fast_log(float x) {
  const std::uint32_t bits = std::bit_cast<std::uint32_t>(x);
  float e = static_cast<float>(static_cast<int>(bits >> 23) - 126);
  float m = std::bit_cast<float>((bits & 0x007fffffu) | 0x3f000000u);  // [0.5, 1)
  const bool small = m < 0.707106781186547524f;
  e = small ? e - 1.0f : e;
  m = small ? m + m - 1.0f : m - 1.0f;
  const float z = m * m;
  float y = 7.0376836292e-2f;
  y = y * m - 1.1514610310e-1f;
  y = y * m + 1.1676998740e-1f;
  y = y * m - 1.2420140846e-1f;
  y = y * m + 1.4249322787e-1f;
  y = y * m - 1.6668057665e-1f;
  y = y * m + 2.0000714765e-1f;
  y = y * m - 2.4999993993e-1f;
  y = y * m + 3.3333331174e-1f;
  y = y * m * z;
  y += -2.12194440e-4f * e;
  y += -0.5f * z;
  return m + y + 0.693359375f * e;
}

/// sqrt(y) for y >= 0 via three Newton steps on the reciprocal square root (vectorises without
/// -fno-math-errno). Relative error ~1e-7; sqrt(0) = 0.
inline float fast_sqrt(float y) {
  float r = std::bit_cast<float>(0x5f3759dfu - (std::bit_cast<std::uint32_t>(y) >> 1));
  // Relative error of the initial guess up to 3.4e-2 -> 1.7e-3 -> 4.5e-6 -> 3e-11 (float-limited).
  r = r * (1.5f - 0.5f * y * r * r);
  r = r * (1.5f - 0.5f * y * r * r);
  r = r * (1.5f - 0.5f * y * r * r);
  return y * r;
}

/// cos(2 pi u) and sin(2 pi u) for u in [0, 1): fold to |b| <= 1/4, Taylor to degree 12/11.
inline void fast_sincos_2pi(float u, float& c, float& s) {
  float a = u - 0.5f;  // cos(2 pi u) = -cos(2 pi a), sin(2 pi u) = -sin(2 pi a)
  const bool hi = a > 0.25f, lo = a < -0.25f;
  const float b = hi ? 0.5f - a : (lo ? -0.5f - a : a);  // sin(2 pi b) = sin(2 pi a)
  const float sign_c = (hi || lo) ? 1.0f : -1.0f;         // cos(2 pi u) = sign_c cos(2 pi b)
  const float t = b * 6.28318530717958648f;
  const float t2 = t * t;
  float sp = -2.5052108385e-8f;  // -1/11!
  sp = sp * t2 + 2.7557319224e-6f;
  sp = sp * t2 - 1.9841269841e-4f;
  sp = sp * t2 + 8.3333333333e-3f;
  sp = sp * t2 - 1.6666666667e-1f;
  sp = sp * t2 + 1.0f;
  float cp = 2.0876756988e-9f;  // 1/12!
  cp = cp * t2 - 2.7557319224e-7f;
  cp = cp * t2 + 2.4801587302e-5f;
  cp = cp * t2 - 1.3888888889e-3f;
  cp = cp * t2 + 4.1666666667e-2f;
  cp = cp * t2 - 0.5f;
  cp = cp * t2 + 1.0f;
  s = -(t * sp);
  c = sign_c * cp;
}

/// exp(x) for x <= 0 (Cephes expf); returns 0 below -87 (and for -inf).
inline float fast_exp_neg(float x) {
  const bool under = !(x >= -87.0f);  // also NaN -> 0
  x = under ? 0.0f : x;
  const float n = std::floor(x * 1.44269504088896341f + 0.5f);
  float r = x - n * 0.693359375f;
  r = r - n * -2.12194440e-4f;
  const float z = r * r;
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * z + r + 1.0f;
  const float scale = std::bit_cast<float>(static_cast<std::uint32_t>(static_cast<int>(n) + 127) << 23);
  return under ? 0.0f : p * scale;
}

/// The icdf16 normal of the low 16 bits h of w: Phi^-1((h + 1/2) / 65536) by the octave
/// polynomials of icdf16_table.hpp (within 1.5e-6 of the exact quantile; exactly odd:
/// icdf16(65535 - h) = -icdf16(h)). q = min(h, 65535 - h), x = q + 1/2 in octave
/// o = bit length of 2q + 1, minus 1, t = x / 2^(o-1) - 3/2.
inline float icdf16(std::uint32_t w) {
  const std::uint32_t h = w & 0xFFFFu;
  const bool upper = (h & 0x8000u) != 0;  // p > 1/2: the mirror image
  const std::uint32_t q = upper ? 65535u - h : h;
  const int o = 31 - std::countl_zero(2u * q + 1u);
  const float x = static_cast<float>(q) + 0.5f;
  const float t = x * std::bit_cast<float>(static_cast<std::uint32_t>(128 - o) << 23) - 1.5f;  // x 2^(1-o) exactly
  float z = kIcdf16Coef[0][o];
  for (int k = 1; k <= kIcdf16Degree; ++k) z = z * t + kIcdf16Coef[k][o];
  return upper ? -z : z;
}

/// Philox4x32-10 on `count` lanes: counters (c0[s], c1, c2, c3), key (k0, k1); out[w][s].
/// Bit-identical to Random123's philox4x32 (tested).
inline void philox_lanes(const std::uint32_t* __restrict c0, int count, std::uint32_t c1, std::uint32_t c2,
                         std::uint32_t c3, std::uint32_t k0, std::uint32_t k1, std::uint32_t* __restrict o0,
                         std::uint32_t* __restrict o1, std::uint32_t* __restrict o2,
                         std::uint32_t* __restrict o3) {
  int s = 0;
  for (; s < count; ++s) {
    std::uint32_t x0 = c0[s], x1 = c1, x2 = c2, x3 = c3;
    std::uint32_t ka = k0, kb = k1;
    for (int r = 0; r < kPhiloxRounds; ++r) {
      const std::uint64_t p0 = static_cast<std::uint64_t>(kPhiloxM0) * x0;
      const std::uint64_t p1 = static_cast<std::uint64_t>(kPhiloxM1) * x2;
      const std::uint32_t hi0 = static_cast<std::uint32_t>(p0 >> 32), lo0 = static_cast<std::uint32_t>(p0);
      const std::uint32_t hi1 = static_cast<std::uint32_t>(p1 >> 32), lo1 = static_cast<std::uint32_t>(p1);
      x0 = hi1 ^ x1 ^ ka;
      x1 = lo1;
      x2 = hi0 ^ x3 ^ kb;
      x3 = lo0;
      ka += kPhiloxW0;
      kb += kPhiloxW1;
    }
    o0[s] = x0;
    o1[s] = x1;
    o2[s] = x2;
    o3[s] = x3;
  }
}

/// Box-Muller of word pairs: z_cos[s] = sqrt(-2 ln u1) cos(2 pi u2), z_sin[s] = ... sin(...),
/// u1 = uniform_open0(a[s]), u2 = uniform_open1(b[s]).
inline void box_muller_lanes(const std::uint32_t* __restrict a, const std::uint32_t* __restrict b, int count,
                             float* __restrict z_cos, float* __restrict z_sin) {
  for (int s = 0; s < count; ++s) {
    const float rad = fast_sqrt(-2.0f * fast_log(uniform_open0(a[s])));
    float c, sn;
    fast_sincos_2pi(uniform_open1(b[s]), c, sn);
    z_cos[s] = rad * c;
    z_sin[s] = rad * sn;
  }
}

/// Scalar double reference of one Philox4x32-10 call.
inline void philox_scalar(const std::uint32_t ctr[4], std::uint32_t k0, std::uint32_t k1, std::uint32_t out[4]) {
  philox_lanes(&ctr[0], 1, ctr[1], ctr[2], ctr[3], k0, k1, &out[0], &out[1], &out[2], &out[3]);
}

}  // namespace r2r::mppi_detail
