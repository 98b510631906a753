#pragma once
// Private to r2r_core: the vectorisable kernels of the fast MPPI (Philox4x32-10, Box-Muller with
// float polynomial log/sin/cos, exp). Written as plain loops over sample lanes that GCC/Clang
// vectorise with the project's -O3 -march=native (no -ffast-math needed: no libm calls); the scalar
// transforms are backend/scalar_kernels.hpp's, which the CUDA backend shares. Every
// CPU backend (backend.hpp) and the shared phase code use them; the AVX-512 backend's intrinsic
// forms of the same kernels are in backend/avx512/simd.hpp.
#include <bit>
#include <cmath>
#include <cstdint>

#include "backend/scalar_kernels.hpp"  // fast_log, fast_sqrt, fast_sincos_2pi, fast_exp_neg
#include "icdf16_table.hpp"

namespace r2r::mppi_detail {

inline constexpr std::uint32_t kPhiloxM0 = 0xD2511F53u;
inline constexpr std::uint32_t kPhiloxM1 = 0xCD9E8D57u;
inline constexpr std::uint32_t kPhiloxW0 = 0x9E3779B9u;
inline constexpr std::uint32_t kPhiloxW1 = 0xBB67AE85u;
inline constexpr int kPhiloxRounds = 10;

/// The double forms of scalar_kernels.hpp's uniform_open0 / uniform_open1 (the oracle's stream).
inline double uniform_open0_d(std::uint32_t w) { return static_cast<double>((w >> 8) + 1u) * 0x1.0p-24; }
inline double uniform_open1_d(std::uint32_t w) { return static_cast<double>(w >> 8) * 0x1.0p-24; }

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
