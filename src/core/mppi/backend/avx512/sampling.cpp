// The AVX-512 backend's sampling kernels (backend.hpp): Philox, the normal transform, scale and
// clamp on 16 lanes in registers, four interleaved Philox calls at a time.
#include <algorithm>

#include "avx512.hpp"
#include "simd.hpp"

namespace r2r::mppi_detail::avx512 {

namespace {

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

template <bool kLimits>
void sample_noise_impl(const Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, const std::uint8_t* need) {
  const int b = ws.block, groups = ws.groups;
  const auto ub = static_cast<std::size_t>(b);
  const std::uint64_t seed = ws.settings.seed;
  const std::uint32_t k0 = static_cast<std::uint32_t>(seed), k1 = static_cast<std::uint32_t>(seed >> 32);
  const std::uint32_t base = static_cast<std::uint32_t>(blk) * static_cast<std::uint32_t>(b);
  const std::uint32_t step_count = ws.step_count;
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
}

}  // namespace

void sample_noise(const Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, const std::uint8_t* need) {
  if (ws.constants.has_limits) sample_noise_impl<true>(ws, w, blk, iteration, need);
  else sample_noise_impl<false>(ws, w, blk, iteration, need);
}

void mppi_normals_fast(std::uint64_t seed, std::uint32_t step, std::uint32_t iteration, std::uint32_t sample0,
                       int count, std::uint32_t g, float* out) {
  const auto k0 = static_cast<std::uint32_t>(seed), k1 = static_cast<std::uint32_t>(seed >> 32);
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
}

void icdf16_words16(const std::uint32_t* w, bool high, float* z) {
  const Icdf16Tables tab;
  const __m512i v = _mm512_loadu_si512(w);
  _mm512_storeu_ps(z, high ? icdf16_16<true>(v, tab) : icdf16_16<false>(v, tab));
}

#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ < 13
// GCC bug 105593 again (see CMakeLists.txt), here as -Wuninitialized: a single 16-lane call
// inlined on its own; the target-wide flag covers only the -Wmaybe-uninitialized form.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#define R2R_POP_DIAGNOSTIC 1
#endif
void box_muller_words16(const std::uint32_t* a, const std::uint32_t* b, float* zc, float* zs) {
  __m512i va[1] = {_mm512_loadu_si512(a)}, vb[1] = {_mm512_loadu_si512(b)};
  __m512 c[1], s[1];
  box_muller16xq<1>(va, vb, c, s);
  _mm512_storeu_ps(zc, c[0]);
  _mm512_storeu_ps(zs, s[0]);
}
#if defined(R2R_POP_DIAGNOSTIC)
#pragma GCC diagnostic pop
#undef R2R_POP_DIAGNOSTIC
#endif

void philox_lanes(const std::uint32_t* c0, int count, std::uint32_t c1, std::uint32_t c2, std::uint32_t c3,
                  std::uint32_t k0, std::uint32_t k1, std::uint32_t* o0, std::uint32_t* o1, std::uint32_t* o2,
                  std::uint32_t* o3) {
  int s = 0;
  {
    const __m512i v1 = _mm512_set1_epi32(static_cast<int>(c1)), v2 = _mm512_set1_epi32(static_cast<int>(c2));
    const __m512i v3 = _mm512_set1_epi32(static_cast<int>(c3));
    for (; s + 16 <= count; s += 16) {
      __m512i x0, x1, x2, x3;
      philox16(_mm512_loadu_si512(c0 + s), v1, v2, v3, k0, k1, x0, x1, x2, x3);
      _mm512_storeu_si512(o0 + s, x0);
      _mm512_storeu_si512(o1 + s, x1);
      _mm512_storeu_si512(o2 + s, x2);
      _mm512_storeu_si512(o3 + s, x3);
    }
  }
  // The tail lanes: the lane loop (the same words).
  mppi_detail::philox_lanes(c0 + s, count - s, c1, c2, c3, k0, k1, o0 + s, o1 + s, o2 + s, o3 + s);
}

}  // namespace r2r::mppi_detail::avx512
