#pragma once
// Private to r2r_core: the per-sample work of the CUDA MPPI backend as __host__ __device__
// functions. The kernels (engine.cu) call them per thread; the host tests
// (tests/mppi/cuda_sample_ops_test.cpp) call the same functions compiled by the host compiler and
// compare them with the CPU path (kernels.hpp, the fast and the oracle controller). Nothing here
// allocates, throws or touches CUDA's runtime API, so this header builds with or without nvcc.
//
//  * noise: Philox4x32-10 through Random123 (the CPU path's counters, (k, g, iteration, step),
//    key = seed), then the CPU's float transforms (Box-Muller with the Cephes logf polynomial,
//    Newton rsqrt and the Taylor sin/cos: the very functions, ../scalar_kernels.hpp; icdf16 by the
//    octave polynomials);
//  * the clamped perturbation of a flat row (torque limits; the rate limit / input delay along
//    the sequence);
//  * one rollout of a sample: every built-in cost term (quadratic, l1_tension, band, band_count,
//    limits), the control part of q~ (eq. 13), explicit Euler on eq. (10), phi at x_H;
//  * the weight of one sample (fast_exp_neg) and the ESS temperature search (temperature_search,
//    which common.hpp's temperature_for_ess is), both the CPU's functions (../scalar_kernels.hpp).
#include <Random123/philox.h>

#include <cstdint>
#include <cstring>

#include "../scalar_kernels.hpp"  // R2R_HD; the float transforms, the weights' exp, the ESS search

namespace r2r::mppi_cuda {

inline constexpr int kMaxTerms = 8;                    ///< cost entries per list (stage, terminal)
inline constexpr int kMaxParts = 2 * kMaxTerms + 1;    ///< stage + terminal entries + control
inline constexpr int kMaxRollers = 256;                ///< N the backend rolls out (thread-local state)
inline constexpr float kInfF = __builtin_huge_valf();

/// The built-in cost terms the device evaluates (CostTerm subclasses of r2r/cost.hpp).
enum TermKind : int { kTermQuadratic = 0, kTermL1 = 1, kTermBand = 2, kTermBandCount = 3, kTermLimits = 4 };

struct Term {
  int kind = kTermQuadratic;
  float weight = 0.0f;  ///< entry weight (terminal entries: times terminal_weight); not times dt
  int q_offset = 0;     ///< kTermQuadratic: offset of its 2N weights in Problem::q
  float a = 0.0f;       ///< band (band terms) or t_min (limits)
  float b = 0.0f;       ///< t_max (limits)
};

/// Per roller: the float rollout model of eq. (10) (the CPU's RollerModel).
struct Roller {
  float ea_over_l, inv_l, r2_over_j, f_over_j, r_over_j;
};

/// Everything constant per controller, as plain values and pointers (host or device memory).
struct Problem {
  int n = 0, h = 0, k = 0;    ///< rollers, horizon H, samples K
  int nflat = 0;              ///< (H-1) N
  int group_rows = 4;         ///< flat rows per Philox call: 4 (Box-Muller) or 8 (icdf16)
  int rows = 0;               ///< nflat padded to whole groups
  std::uint32_t key0 = 0, key1 = 0;  ///< Philox key (seed low, high)
  float dt = 0.01f;           ///< model step [s]
  float cost_scale = 1.0f;    ///< dt (CostIntegration::kDt) or 1
  int has_limits = 0;         ///< torque limits: clamp the samples
  int drive_clamp = 0;        ///< rate limit or input delay along each sequence
  int input_delay = 0;        ///< first control pinned to u_start
  int icdf16 = 0;             ///< NormalTransform::kIcdf16
  int nstage = 0, nterminal = 0, terminal_part0 = 0, nparts = 1;
  Term stage[kMaxTerms] = {};
  Term terminal[kMaxTerms] = {};
  const Roller* roller = nullptr;     ///< n
  const float* quad_half = nullptr;   ///< n: 1/2 importance-sampling coefficient
  const float* row_sigma = nullptr;   ///< rows
  const float* row_lo = nullptr;      ///< rows
  const float* row_hi = nullptr;      ///< rows
  const float* rate_step = nullptr;   ///< n: rate_limit dt (+inf where none)
  const float* q = nullptr;           ///< quadratic weights, 2N per quadratic term
  const float* icdf16_coef = nullptr; ///< (degree + 1) x 16 octave coefficients (icdf16_table.hpp)
};

/// What one iteration's rollouts read (per step: the reference and the state; per iteration:
/// the nominal sequence as float rows).
struct StepView {
  const float* x_measured = nullptr;  ///< 2N
  const float* x_ref = nullptr;       ///< H x 2N
  const float* v0 = nullptr;          ///< H
  const float* u_start = nullptr;     ///< N (drive clamp)
  const float* u_nominal = nullptr;   ///< rows: absolute nominal torque per flat row
  const float* ctrl_linear = nullptr; ///< nflat: R ubar
  const float* ctrl_const = nullptr;  ///< nflat: 1/2 R ubar^2
  std::uint32_t step = 0, iteration = 0;
};

// ---- bit helpers (no countl_zero in device code) ----
using mppi_detail::bits_float;
using mppi_detail::float_bits;
/// Index of the highest set bit of x > 0.
R2R_HD int bit_length_minus1(std::uint32_t x) {
#if defined(__CUDA_ARCH__)
  return 31 - __clz(static_cast<int>(x));
#else
  return 31 - __builtin_clz(x);
#endif
}

// ---- noise ----
/// One Philox4x32-10 call of the MPPI stream: counter (sample, g, iteration, step), key.
R2R_HD void philox_words(std::uint32_t sample, std::uint32_t g, std::uint32_t iteration, std::uint32_t step,
                         std::uint32_t key0, std::uint32_t key1, std::uint32_t out[4]) {
  const r123::Philox4x32::ctr_type c = {{sample, g, iteration, step}};
  const r123::Philox4x32::key_type kk = {{key0, key1}};
  const r123::Philox4x32::ctr_type r = r123::Philox4x32()(c, kk);
  out[0] = r[0];
  out[1] = r[1];
  out[2] = r[2];
  out[3] = r[3];
}

/// Box-Muller of one word pair: zc = sqrt(-2 ln u1) cos(2 pi u2), zs = ... sin, with
/// u1 = ((a >> 8) + 1) 2^-24 in (0, 1], u2 = (b >> 8) 2^-24 in [0, 1).
R2R_HD void box_muller(std::uint32_t a, std::uint32_t b, float& zc, float& zs) {
  const float rad = mppi_detail::fast_sqrt(-2.0f * mppi_detail::fast_log(mppi_detail::uniform_open0(a)));
  float c, s;
  mppi_detail::fast_sincos_2pi(mppi_detail::uniform_open1(b), c, s);
  zc = rad * c;
  zs = rad * s;
}

/// icdf16 normal of the low 16 bits of w: Phi^-1((h + 1/2) / 65536) by the octave polynomials
/// (coef = kIcdf16Coef, (degree + 1) rows of 16; the CPU's icdf16).
R2R_HD float icdf16_normal(std::uint32_t w, const float* coef, int degree = 6) {
  const std::uint32_t h = w & 0xFFFFu;
  const bool upper = (h & 0x8000u) != 0;
  const std::uint32_t q = upper ? 65535u - h : h;
  const int o = bit_length_minus1(2u * q + 1u);
  const float x = static_cast<float>(q) + 0.5f;
  const float t = x * bits_float(static_cast<std::uint32_t>(128 - o) << 23) - 1.5f;
  float z = coef[o];
  for (int k = 1; k <= degree; ++k) z = z * t + coef[k * 16 + o];
  return upper ? -z : z;
}

/// The group_rows normals of Philox group g of sample k (flat rows g R .. g R + R - 1).
R2R_HD void group_normals(const Problem& p, std::uint32_t k, std::uint32_t g, std::uint32_t iteration,
                          std::uint32_t step, float z[8]) {
  std::uint32_t w[4];
  philox_words(k, g, iteration, step, p.key0, p.key1, w);
  if (p.icdf16) {
    for (int j = 0; j < 8; ++j) z[j] = icdf16_normal(w[j / 2] >> (16 * (j % 2)), p.icdf16_coef);
  } else {
    box_muller(w[0], w[1], z[0], z[1]);
    box_muller(w[2], w[3], z[2], z[3]);
  }
}

/// The perturbation of flat row j from its normal z, clamped to the torque limits:
/// clamp(u_nom + sigma z, lo, hi) - u_nom (sigma z without limits).
R2R_HD float limited_du(const Problem& p, int j, float z, float u_nom) {
  const float sg = p.row_sigma[j];
  if (!p.has_limits) return sg * z;
  float v = u_nom + sg * z;
  const float lo = p.row_lo[j], hi = p.row_hi[j];
  v = v < lo ? lo : v;
  v = v > hi ? hi : v;
  return v - u_nom;
}

R2R_HD float clampf_hd(float x, float lo, float hi) { return x < lo ? lo : (hi < x ? hi : x); }

/// The drive clamp of roller r at time i (0-based) of one sequence (the CPU's drive_clamp_block):
/// du (already within the torque limits) becomes u_i - u_nom with u_i = clamp(u_nom + du,
/// u_{i-1} - d, u_{i-1} + d), u_{-1} = u_start; pinned to u_start at i = 0 under the delay.
/// prev_du / prev_un: the previous row's final du and nominal (ignored at i = 0).
R2R_HD float drive_du(const Problem& p, const StepView& s, int i, int r, float du, float un, float prev_du,
                      float prev_un) {
  const float d = p.rate_step[r];
  const bool pin = p.input_delay && i == 0;
  if (!(d < kInfF) && !pin) return du;
  if (pin) return s.u_start[r] - un;
  if (i == 0) {
    const float u0 = s.u_start[r];
    return clampf_hd(un + du, u0 - d, u0 + d) - un;
  }
  const float prev = prev_un + prev_du;
  return clampf_hd(un + du, prev - d, prev + d) - un;
}

// ---- cost terms ----
/// One built-in term (unweighted) at state (T, v) against reference xr (2N).
R2R_HD float term_value(const Problem& p, const Term& t, const float* T, const float* v, const float* xr) {
  const int n = p.n;
  float acc = 0.0f;
  switch (t.kind) {
    case kTermQuadratic: {
      const float* q = p.q + t.q_offset;
      // Channel order of QuadraticTracking::evaluate: the tensions, then the speeds.
      for (int r = 0; r < n; ++r) {
        const float e = T[r] - xr[r];
        acc += q[r] * e * e;
      }
      for (int r = 0; r < n; ++r) {
        const float e = v[r] - xr[n + r];
        acc += q[n + r] * e * e;
      }
      break;
    }
    case kTermL1:
      for (int r = 0; r < n; ++r) acc += fabsf(T[r] - xr[r]);
      break;
    case kTermBand:
      for (int r = 0; r < n; ++r) {
        const float e = fabsf(T[r] - xr[r]) - t.a;
        acc += e > 0.0f ? e : 0.0f;
      }
      break;
    case kTermBandCount:
      for (int r = 0; r < n; ++r) acc += fabsf(T[r] - xr[r]) > t.a ? 1.0f : 0.0f;
      break;
    default:  // kTermLimits
      for (int r = 0; r < n; ++r) acc += (T[r] < t.a || T[r] > t.b) ? 1.0f : 0.0f;
      break;
  }
  return acc;
}

/// The path cost S of sample k (eqs. 10, 12, 13) with the states in T, v (N each) and the
/// previous row's du in prev_du (N; drive clamp): stage terms at x_i and the control part of q~
/// for i = 1..H-1, the dynamics, phi at x_H. parts (nullable, p.nparts): each cost part of S.
/// Non-finite S is returned as +inf (no weight), as the CPU's end_block.
R2R_HD float rollout_sample(const Problem& p, const StepView& s, std::uint32_t k, float* T, float* v,
                            float* prev_du, float* parts) {
  const int n = p.n;
  for (int r = 0; r < n; ++r) {
    T[r] = s.x_measured[r];
    v[r] = s.x_measured[n + r];
    prev_du[r] = 0.0f;
  }
  float part[kMaxParts];
  for (int q = 0; q < p.nparts; ++q) part[q] = 0.0f;
  float S = 0.0f;
  float z[8];
  int have_group = -1;
  for (int i = 0; i < p.h - 1; ++i) {
    const float* xr = s.x_ref + static_cast<long>(i) * 2 * n;
    for (int e = 0; e < p.nstage; ++e) {
      const float val = term_value(p, p.stage[e], T, v, xr) * (p.stage[e].weight * p.cost_scale);
      S += val;
      part[e] += val;
    }
    // Control part, the noise and the dynamics, roller by roller.
    float ctrl = 0.0f;
    const float v0 = s.v0[i];
    float Tp = 0.0f, vp = v0;  // the previous roller's old state (v_prev of span 1 is v0)
    for (int r = 0; r < n; ++r) {
      const int j = i * n + r;
      const int g = j / p.group_rows;
      if (g != have_group) {
        group_normals(p, k, static_cast<std::uint32_t>(g), s.iteration, s.step, z);
        have_group = g;
      }
      const float un = s.u_nominal[j];
      float du = limited_du(p, j, z[j - g * p.group_rows], un);
      if (p.drive_clamp) {
        du = drive_du(p, s, i, r, du, un, prev_du[r], i > 0 ? s.u_nominal[j - n] : 0.0f);
        prev_du[r] = du;
      }
      ctrl += du * (p.quad_half[r] * du + s.ctrl_linear[j]) + s.ctrl_const[j];
      const Roller& m = p.roller[r];
      const float To = T[r], vo = v[r];
      const float Tq = r + 1 < n ? T[r + 1] : 0.0f;
      const float tension_flow = r == 0 ? -m.inv_l * To * vo : m.inv_l * (Tp * vp - To * vo);
      T[r] = To + p.dt * (m.ea_over_l * (vo - vp) + tension_flow);
      const float pull = r + 1 < n ? m.r2_over_j * (Tq - To) : -m.r2_over_j * To;
      v[r] = vo + p.dt * (pull - m.f_over_j * vo + m.r_over_j * (un + du));
      Tp = To;
      vp = vo;
    }
    const float cval = ctrl * p.cost_scale;
    S += cval;
    part[p.nparts - 1] += cval;
  }
  const float* xr = s.x_ref + static_cast<long>(p.h - 1) * 2 * n;
  for (int e = 0; e < p.nterminal; ++e) {
    const float val = term_value(p, p.terminal[e], T, v, xr) * (p.terminal[e].weight * p.cost_scale);
    S += val;
    part[p.terminal_part0 + e] += val;
  }
  if (parts != nullptr)
    for (int q = 0; q < p.nparts; ++q) parts[q] = part[q];
  return S == S ? S : kInfF;
}

/// The perturbation du of flat row j = i N + r of sample k as the rollout applied it (limits and,
/// with the drive clamp, the sequence of roller r up to time i): for the update's weighted sums.
/// Without the drive clamp one Philox call; with it, the sequence of roller r from time 0.
R2R_HD float applied_du(const Problem& p, const StepView& s, std::uint32_t k, int i, int r) {
  const int n = p.n;
  float z[8];
  if (!p.drive_clamp) {
    const int j = i * n + r, g = j / p.group_rows;
    group_normals(p, k, static_cast<std::uint32_t>(g), s.iteration, s.step, z);
    return limited_du(p, j, z[j - g * p.group_rows], s.u_nominal[j]);
  }
  float prev_du = 0.0f, du = 0.0f;
  for (int t = 0; t <= i; ++t) {
    const int j = t * n + r, g = j / p.group_rows;
    group_normals(p, k, static_cast<std::uint32_t>(g), s.iteration, s.step, z);
    const float un = s.u_nominal[j];
    du = limited_du(p, j, z[j - g * p.group_rows], un);
    du = drive_du(p, s, t, r, du, un, prev_du, t > 0 ? s.u_nominal[j - n] : 0.0f);
    prev_du = du;
  }
  return du;
}

// ---- weights ----
/// exp(x) for x <= 0 (the CPU's fast_exp_neg, Cephes expf); 0 below -87, for -inf and NaN.
R2R_HD float exp_neg(float x) { return mppi_detail::fast_exp_neg(x); }

/// Eq. (11) weight of one sample relative to the minimum m at 1/T = inv_t (0 for S = +inf).
R2R_HD float sample_weight(float cost, float m, float inv_t) { return exp_neg(-(cost - m) * inv_t); }

/// The ESS search's cut (the CPU's reweight_block): weights of samples with S > m + 27.63 T
/// (below 1e-12 of the best) are exactly 0.
R2R_HD float cut_weight(float w, float cost, float m, float temperature) {
  return cost > m + 27.631021f * temperature ? 0.0f : w;
}

// ---- nominal rows (the CPU controller's prepare_nominal, per flat row) ----
/// u_bar -> the float rows of one flat row j: absolute torque, R u_bar, 1/2 R u_bar^2.
R2R_HD void nominal_row(double nominal, double u_eq, double r_ii, bool deviation, float& u_abs, float& lin,
                        float& cst) {
  const double u = deviation ? u_eq + nominal : nominal;
  u_abs = static_cast<float>(u);
  lin = static_cast<float>(r_ii * nominal);
  cst = static_cast<float>(0.5 * r_ii * nominal * nominal);
}

/// std::clamp for doubles (also in device code).
R2R_HD double clampd_hd(double x, double lo, double hi) { return x < lo ? lo : (hi < x ? hi : x); }

/// The stored nominal of roller r (flat rows i N + r, i < H-1; deviations from u_eq when
/// deviation) clamped along the horizon to |u_i - u_{i-1}| <= rate_step from u_{-1} = u_start
/// (u_0 = u_start under the delay), then to [lo, hi]: the CPU controller's clamp_nominal_to_drive.
R2R_HD void clamp_nominal_roller(int n, int h, int r, double* nominal, const double* u_eq, bool deviation,
                                 double u_start, double rate_step, double lo, double hi, bool input_delay) {
  double prev = u_start;
  for (int i = 0; i < h - 1; ++i) {
    const int j = i * n + r;
    const double base = deviation ? u_eq[j] : 0.0;
    double u = base + nominal[j];
    u = input_delay && i == 0 ? prev : clampd_hd(u, prev - rate_step, prev + rate_step);
    u = clampd_hd(u, lo, hi);
    nominal[j] = u - base;
    prev = u;
  }
}

// ---- the ESS temperature search: the CPU's (scalar_kernels.hpp); in a kernel every thread of
// the block runs it with the same values (ess_of is a block reduction) ----
using mppi_detail::temperature_search;

}  // namespace r2r::mppi_cuda
