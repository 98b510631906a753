// The sampling phase: Philox -> Box-Muller -> scale -> clamp, straight into the block's
// L1/L2-resident perturbation buffer (AVX-512: 16 lanes in registers; portable: lane loops).
#include "sampling.hpp"

#include <algorithm>

#include "kernels.hpp"

namespace r2r::mppi_detail::inline R2R_MPPI_ISA {  // compiled once per ISA path (isa.hpp)

namespace {

#if defined(R2R_MPPI_AVX512)
// The block's lanes in chunks of 64 (four interleaved Philox calls), then 16, skipping the 16-lane
// groups `need` marks unused (need may be null): do_lanes.operator()<Q>(l0) per chunk.
template <class F>
void for_lane_chunks(int b, const std::uint8_t* need, F& do_lanes) {
  int l0 = 0;
  for (; l0 + 64 <= b; l0 += 64) {
    if (need != nullptr && (need[l0 / 16] | need[l0 / 16 + 1] | need[l0 / 16 + 2] | need[l0 / 16 + 3]) == 0) continue;
    do_lanes.template operator()<4>(l0);
  }
  for (; l0 < b; l0 += 16) {
    if (need != nullptr && need[l0 / 16] == 0) continue;
    do_lanes.template operator()<1>(l0);
  }
}
#endif

template <bool kLimits>
void sample_block_impl(const Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, const std::uint8_t* need) {
  const int b = ws.block, groups = ws.groups;
  const auto ub = static_cast<std::size_t>(b);
  const std::uint64_t seed = ws.settings.seed;
  const std::uint32_t k0 = static_cast<std::uint32_t>(seed), k1 = static_cast<std::uint32_t>(seed >> 32);
  const std::uint32_t base = static_cast<std::uint32_t>(blk) * static_cast<std::uint32_t>(b);
  const std::uint32_t step_count = ws.step_count;
#if defined(R2R_MPPI_AVX512)
  const __m512i iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512i vi = _mm512_set1_epi32(static_cast<int>(iteration)), vs = _mm512_set1_epi32(static_cast<int>(step_count));
  if (ws.group_rows == 8) {  // icdf16: 8 rows per Philox call, each word's two 16-bit halves
    const Icdf16Tables tab;
    for (int g = 0; g < groups; ++g) {
      float* dst = w.perturbation + static_cast<std::size_t>(g) * 8 * ub;
      const float* sg = &ws.row_sigma[static_cast<std::size_t>(g) * 8];
      const float* un = &ws.u_nominal[static_cast<std::size_t>(g) * 8];
      const float* lo = &ws.row_lo[static_cast<std::size_t>(g) * 8];
      const float* hi = &ws.row_hi[static_cast<std::size_t>(g) * 8];
      const __m512i vg = _mm512_set1_epi32(g);
      auto do_lanes = [&]<int Q>(int l0) {
        __m512i c0[Q], x[4][Q];
        for (int q = 0; q < Q; ++q)
          c0[q] = _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(base + static_cast<std::uint32_t>(l0 + 16 * q))), iota);
        philox_words16xq<Q>(c0, vg, vi, vs, k0, k1, x);
        for (int q = 0; q < Q; ++q)
#pragma GCC unroll 8
          for (int j = 0; j < 8; ++j) {
            const __m512 v = clamped_du16<true>(icdf16_of_word<Q>(x, j, q, tab), _mm512_set1_ps(sg[j]), _mm512_set1_ps(un[j]),
                                                _mm512_set1_ps(lo[j]), _mm512_set1_ps(hi[j]), kLimits);
            _mm512_store_ps(dst + static_cast<std::size_t>(j) * ub + static_cast<std::size_t>(l0 + 16 * q), v);
          }
      };
      for_lane_chunks(b, need, do_lanes);
    }
    return;
  }
  for (int g = 0; g < groups; ++g) {
    float* dst = w.perturbation + static_cast<std::size_t>(g) * 4 * ub;
    const std::size_t j0 = static_cast<std::size_t>(g) * 4;
    __m512 sg[4], un[4], lo[4], hi[4];
    for (int j = 0; j < 4; ++j) {
      sg[j] = _mm512_set1_ps(ws.row_sigma[j0 + static_cast<std::size_t>(j)]);
      un[j] = _mm512_set1_ps(ws.u_nominal[j0 + static_cast<std::size_t>(j)]);
      lo[j] = _mm512_set1_ps(ws.row_lo[j0 + static_cast<std::size_t>(j)]);
      hi[j] = _mm512_set1_ps(ws.row_hi[j0 + static_cast<std::size_t>(j)]);
    }
    const __m512i vg = _mm512_set1_epi32(g);
    // Lanes [l0, l0 + 16 Q): Q interleaved Philox calls and 2Q Box-Muller transforms.
    auto do_lanes = [&]<int Q>(int l0) {
      __m512i c0[Q];
      for (int q = 0; q < Q; ++q)
        c0[q] = _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(base + static_cast<std::uint32_t>(l0 + 16 * q))), iota);
      __m512 z[4][Q];
      philox_normals16xq<Q>(c0, vg, vi, vs, k0, k1, z);
      for (int j = 0; j < 4; ++j)
        for (int q = 0; q < Q; ++q) {
          const __m512 v = clamped_du16<false>(z[j][q], sg[j], un[j], lo[j], hi[j], kLimits);
          _mm512_store_ps(dst + static_cast<std::size_t>(j) * ub + static_cast<std::size_t>(l0 + 16 * q), v);
        }
    };
    for_lane_chunks(b, need, do_lanes);
  }
#else
  (void)need;
  for (int l = 0; l < b; ++l) w.counter[static_cast<std::size_t>(l)] = base + static_cast<std::uint32_t>(l);
  const bool icdf = ws.group_rows == 8;
  for (int g = 0; g < groups; ++g) {
    philox_lanes(w.counter.data(), b, static_cast<std::uint32_t>(g), iteration, step_count, k0, k1, w.word0.data(),
                 w.word1.data(), w.word2.data(), w.word3.data());
    float* dst = w.perturbation + static_cast<std::size_t>(g) * static_cast<std::size_t>(ws.group_rows) * ub;
    if (icdf) {
      const std::uint32_t* words[4] = {w.word0.data(), w.word1.data(), w.word2.data(), w.word3.data()};
      for (int j = 0; j < 8; ++j) {
        const std::uint32_t* wd = words[j / 2];
        const int shift = 16 * (j % 2);
        float* e = dst + static_cast<std::size_t>(j) * ub;
        for (int l = 0; l < b; ++l) e[l] = icdf16(wd[l] >> shift);
      }
    } else {
      box_muller_lanes(w.word0.data(), w.word1.data(), b, dst, dst + ub);
      box_muller_lanes(w.word2.data(), w.word3.data(), b, dst + 2 * ub, dst + 3 * ub);
    }
  }
  for (int j = 0; j < ws.rows(); ++j) {
    float* __restrict e = w.perturbation + static_cast<std::size_t>(j) * ub;
    const float sg = ws.row_sigma[static_cast<std::size_t>(j)];
    if constexpr (kLimits) {
      const float un = ws.u_nominal[static_cast<std::size_t>(j)];
      const float lo = ws.row_lo[static_cast<std::size_t>(j)], hi = ws.row_hi[static_cast<std::size_t>(j)];
      for (int l = 0; l < b; ++l) {
        float v = un + sg * e[l];
        v = v < lo ? lo : v;
        v = v > hi ? hi : v;
        e[l] = v - un;
      }
    } else {
      for (int l = 0; l < b; ++l) e[l] = sg * e[l];
    }
  }
#endif
}

// Drive limits (MppiSettings::rate_limit / input_delay): along each lane's sequence, in time
// order, u_i = clamp(u_nom,i + du_i, u_{i-1} - r dt, u_{i-1} + r dt) with u_0 = ws.u_start, and the
// first control pinned to u_start under the delay; du_i is replaced by u_i - u_nom,i. The input
// is already within the torque limits and so is u_start, so the result stays within them (it lies
// between u_{i-1} and the limited sample). Rows of rollers without a limit are left untouched.
void drive_clamp_block(const Workspace& ws, BlockScratch& w) {
  const int n = ws.n, b = ws.block;
  const auto ub = static_cast<std::size_t>(b);
  const bool delay = ws.settings.input_delay;
  for (int r = 0; r < n; ++r) {
    const float d = ws.rate_step[static_cast<std::size_t>(r)];
    const bool limited = d < kInf;
    for (int i = 0; i < ws.h - 1; ++i) {
      const bool pin = delay && i == 0;
      if (!limited && !pin) continue;
      const std::size_t j = static_cast<std::size_t>(i * n + r);
      float* __restrict e = w.perturbation + j * ub;
      const float un = ws.u_nominal[j];
      if (pin) {
        const float du0 = ws.u_start[static_cast<std::size_t>(r)] - un;
        for (int l = 0; l < b; ++l) e[l] = du0;
      } else if (i == 0) {
        const float u0 = ws.u_start[static_cast<std::size_t>(r)];
        for (int l = 0; l < b; ++l) e[l] = std::clamp(un + e[l], u0 - d, u0 + d) - un;
      } else {
        const float* __restrict ep = w.perturbation + (j - static_cast<std::size_t>(n)) * ub;
        const float unp = ws.u_nominal[j - static_cast<std::size_t>(n)];
        for (int l = 0; l < b; ++l) {
          const float prev = unp + ep[l];
          e[l] = std::clamp(un + e[l], prev - d, prev + d) - un;
        }
      }
    }
  }
}

}  // namespace

void sample_block(const Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, const std::uint8_t* need) {
  if (ws.constants.has_limits) sample_block_impl<true>(ws, w, blk, iteration, need);
  else sample_block_impl<false>(ws, w, blk, iteration, need);
  if (ws.drive_clamp) drive_clamp_block(ws, w);
}

void mppi_normals_fast(std::uint64_t seed, std::uint32_t step, std::uint32_t iteration, std::uint32_t sample0,
                       int count, std::uint32_t g, float* out) {
  const auto k0 = static_cast<std::uint32_t>(seed), k1 = static_cast<std::uint32_t>(seed >> 32);
#if defined(R2R_MPPI_AVX512)
  const __m512i iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512i vg = _mm512_set1_epi32(static_cast<int>(g)), vi = _mm512_set1_epi32(static_cast<int>(iteration));
  const __m512i vs = _mm512_set1_epi32(static_cast<int>(step));
  alignas(64) float tmp[4][16];
  for (int base = 0; base < count; base += 16) {
    const __m512i c0 = _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(sample0 + static_cast<std::uint32_t>(base))), iota);
    __m512i w0, w1, w2, w3;
    philox16(c0, vg, vi, vs, k0, k1, w0, w1, w2, w3);
    __m512 z0, z1, z2, z3;
    box_muller16(w0, w1, z0, z1);
    box_muller16(w2, w3, z2, z3);
    _mm512_store_ps(tmp[0], z0);
    _mm512_store_ps(tmp[1], z1);
    _mm512_store_ps(tmp[2], z2);
    _mm512_store_ps(tmp[3], z3);
    const int m = std::min(16, count - base);
    for (int j = 0; j < 4; ++j)
      for (int s = 0; s < m; ++s)
        out[static_cast<std::size_t>(j) * static_cast<std::size_t>(count) + static_cast<std::size_t>(base + s)] = tmp[j][s];
  }
#else
  constexpr int kChunk = 64;
  std::uint32_t c0[kChunk], w0[kChunk], w1[kChunk], w2[kChunk], w3[kChunk];
  for (int base = 0; base < count; base += kChunk) {
    const int m = std::min(kChunk, count - base);
    for (int s = 0; s < m; ++s) c0[s] = sample0 + static_cast<std::uint32_t>(base + s);
    philox_lanes(c0, m, g, iteration, step, k0, k1, w0, w1, w2, w3);
    box_muller_lanes(w0, w1, m, out + 0 * count + base, out + 1 * count + base);
    box_muller_lanes(w2, w3, m, out + 2 * count + base, out + 3 * count + base);
  }
#endif
}

void icdf16_words16(const std::uint32_t* w, bool high, float* z) {
#if defined(R2R_MPPI_AVX512)
  const Icdf16Tables tab;
  const __m512i v = _mm512_loadu_si512(w);
  _mm512_storeu_ps(z, high ? icdf16_16<true>(v, tab) : icdf16_16<false>(v, tab));
#else
  for (int l = 0; l < 16; ++l) z[l] = icdf16(high ? w[l] >> 16 : w[l]);
#endif
}

#if defined(R2R_MPPI_AVX512) && defined(__GNUC__) && !defined(__clang__) && __GNUC__ < 13
// GCC bug 105593 again (see CMakeLists.txt), here as -Wuninitialized: a single 16-lane call
// inlined on its own; the target-wide flag covers only the -Wmaybe-uninitialized form.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#define R2R_POP_DIAGNOSTIC 1
#endif
void box_muller_words16(const std::uint32_t* a, const std::uint32_t* b, float* zc, float* zs) {
#if defined(R2R_MPPI_AVX512)
  __m512i va[1] = {_mm512_loadu_si512(a)}, vb[1] = {_mm512_loadu_si512(b)};
  __m512 c[1], s[1];
  box_muller16xq<1>(va, vb, c, s);
  _mm512_storeu_ps(zc, c[0]);
  _mm512_storeu_ps(zs, s[0]);
#else
  box_muller_lanes(a, b, 16, zc, zs);
#endif
}
#if defined(R2R_POP_DIAGNOSTIC)
#pragma GCC diagnostic pop
#undef R2R_POP_DIAGNOSTIC
#endif

}  // namespace r2r::mppi_detail
