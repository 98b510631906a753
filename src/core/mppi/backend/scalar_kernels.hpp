#pragma once
// Private to r2r_core: the scalar kernels that every MPPI backend shares, written once: the CPU
// backends call them in their lane loops (kernels.hpp), the CUDA backend per thread
// (backend/cuda/sample_ops.hpp, compiled by nvcc as __host__ __device__ functions and by the host
// compiler for the tests). The float transforms of the noise (the top 24 bits of a word as a
// uniform, the Cephes logf polynomial, Newton rsqrt, Taylor sin/cos), the weights' exp (Cephes
// expf) and the ESS temperature search (::log / ::exp: libm's on the host, CUDA's on the device).
// Nothing here allocates, throws or needs CUDA's runtime.
#include <cstdint>
#include <cstring>

#if defined(__CUDACC__)
#define R2R_HD __host__ __device__ inline
#else
#include <bit>
#include <cmath>
#define R2R_HD inline
#endif

namespace r2r::mppi_detail {

// ---- bit helpers (std::bit_cast where the compiler has it; CUDA's intrinsics on the device) ----
R2R_HD std::uint32_t float_bits(float x) {
#if defined(__CUDA_ARCH__)
  return __float_as_uint(x);
#elif defined(__cpp_lib_bit_cast)
  return std::bit_cast<std::uint32_t>(x);
#else
  std::uint32_t u;
  std::memcpy(&u, &x, sizeof u);
  return u;
#endif
}
R2R_HD float bits_float(std::uint32_t u) {
#if defined(__CUDA_ARCH__)
  return __uint_as_float(u);
#elif defined(__cpp_lib_bit_cast)
  return std::bit_cast<float>(u);
#else
  float x;
  std::memcpy(&x, &u, sizeof x);
  return x;
#endif
}

// ---- the noise's float transforms ----
/// Uniform in (0, 1] from the top 24 bits (for the logarithm).
R2R_HD float uniform_open0(std::uint32_t w) { return static_cast<float>((w >> 8) + 1u) * 0x1.0p-24f; }
/// Uniform in [0, 1) from the top 24 bits (for the angle).
R2R_HD float uniform_open1(std::uint32_t w) { return static_cast<float>(w >> 8) * 0x1.0p-24f; }

/// Natural log for x in [2^-24, 1] (Cephes logf polynomial, ~1 ulp), branch-free.
R2R_HD float fast_log(float x) {
  const std::uint32_t bits = float_bits(x);
  float e = static_cast<float>(static_cast<int>(bits >> 23) - 126);
  float m = bits_float((bits & 0x007fffffu) | 0x3f000000u);  // [0.5, 1)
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
R2R_HD float fast_sqrt(float y) {
  float r = bits_float(0x5f3759dfu - (float_bits(y) >> 1));
  // Relative error of the initial guess up to 3.4e-2 -> 1.7e-3 -> 4.5e-6 -> 3e-11 (float-limited).
  r = r * (1.5f - 0.5f * y * r * r);
  r = r * (1.5f - 0.5f * y * r * r);
  r = r * (1.5f - 0.5f * y * r * r);
  return y * r;
}

/// cos(2 pi u) and sin(2 pi u) for u in [0, 1): fold to |b| <= 1/4, Taylor to degree 12/11.
R2R_HD void fast_sincos_2pi(float u, float& c, float& s) {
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

// ---- the weights ----
/// exp(x) for x <= 0 (Cephes expf); returns 0 below -87 (and for -inf).
R2R_HD float fast_exp_neg(float x) {
  const bool under = !(x >= -87.0f);  // also NaN -> 0
  x = under ? 0.0f : x;
  const float n = floorf(x * 1.44269504088896341f + 0.5f);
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
  const float scale = bits_float(static_cast<std::uint32_t>(static_cast<int>(n) + 127) << 23);
  return under ? 0.0f : p * scale;
}

// ---- the ESS temperature search ----
/// Temperature T with ESS(T) ~ target (ESS is increasing in T). `ess_of` maps a temperature to
/// the ESS; spread = a positive cost scale (mean - min). Root of f(y) = ln ESS(e^y) - ln target
/// by the Illinois variant of regula falsi on y = ln T: started at T = spread, bracketed by
/// steps of x10, x100, ... within [spread 1e-6, spread 1e6]; typically 6-12 ESS evaluations
/// (each one pass over the K costs) instead of 48 bisection halvings. Deterministic: the same
/// costs give the same sequence of evaluations. Stops when |f| < kEssTol (ESS within 1e-4
/// relative of the target) or the bracket is below 1e-7 in ln T; at most 40 evaluations.
inline constexpr double kEssTol = 1e-4;

template <class EssOf>
R2R_HD double temperature_search(double target, double spread, EssOf& ess_of) {
  if (!(spread > 0.0) || !(spread <= 1.7976931348623157e308)) return 1.0;
  const double lt = ::log(target);
  auto f = [&](double y) {
    const double e = ess_of(::exp(y));
    return (e > 0.0 ? ::log(e) : -1e300) - lt;
  };
  double a = ::log(spread * 1e-6), b = ::log(spread * 1e6);
  // First bracket around the guess ln T = ln spread (ESS(spread) is typically 5-30 % of K),
  // widened geometrically; the outer bounds are the old bisection interval.
  double y0 = ::log(spread);
  double f0 = f(y0);
  int evals = 1;
  double fa = 0.0, fb = 0.0;
  if (f0 == 0.0) return ::exp(y0);
  if (f0 > 0.0) {  // root below y0
    b = y0;
    fb = f0;
    double step = ::log(10.0), y = y0;
    for (;;) {
      y = y - step > a ? y - step : a;
      const double fy = f(y);
      ++evals;
      if (fy <= 0.0 || y <= a) {
        a = y;
        fa = fy;
        break;
      }
      b = y;
      fb = fy;
      step *= 2.0;
    }
    if (fa > 0.0) return ::exp(a);  // even the smallest temperature exceeds the target
  } else {  // root above y0
    a = y0;
    fa = f0;
    double step = ::log(10.0), y = y0;
    for (;;) {
      y = y + step < b ? y + step : b;
      const double fy = f(y);
      ++evals;
      if (fy >= 0.0 || y >= b) {
        b = y;
        fb = fy;
        break;
      }
      a = y;
      fa = fy;
      step *= 2.0;
    }
    if (fb < 0.0) return ::exp(b);  // target above the largest reachable ESS
  }
  // Illinois: regula falsi, halving the stale end's value when the same end is kept twice.
  int side = 0;
  double y = 0.5 * (a + b);
  while (evals < 40) {
    y = (fa * b - fb * a) / (fa - fb);
    if (!(y > a && y < b)) y = 0.5 * (a + b);
    const double fy = f(y);
    ++evals;
    if ((fy < 0.0 ? -fy : fy) < kEssTol || b - a < 1e-7) break;
    if ((fy < 0.0) == (fa < 0.0)) {
      a = y;
      fa = fy;
      if (side == -1) fb *= 0.5;
      side = -1;
    } else {
      b = y;
      fb = fy;
      if (side == 1) fa *= 0.5;
      side = 1;
    }
  }
  return ::exp(y);
}

}  // namespace r2r::mppi_detail
