// The ESS path's regeneration of the weighted sums from the nonzero-weight samples (the AVX-512
// backend's regenerate_weighted_sums, backend.hpp; avx512.hpp says how).
#include "../../lanes.hpp"
#include "avx512.hpp"
#include "simd.hpp"

namespace r2r::mppi_detail::avx512 {

namespace {

// Sum over the compacted samples idx[0..padded) of w du, per flat row of every group, from the
// regenerated noise (kRows = 4: Box-Muller, 8: icdf16), into swe.
template <int kRows>
void regenerate_groups(const Workspace& ws, const std::uint32_t* idx, const float* wc, int padded, std::uint32_t iteration,
                       double* swe) {
  const int groups = ws.groups, nflat = ws.nflat;
  const bool has_limits = ws.constants.has_limits;
  const std::uint64_t seed = ws.settings.seed;
  const std::uint32_t k0 = static_cast<std::uint32_t>(seed), k1 = static_cast<std::uint32_t>(seed >> 32);
  const __m512i vi = _mm512_set1_epi32(static_cast<int>(iteration)), vs = _mm512_set1_epi32(static_cast<int>(ws.step_count));
  [[maybe_unused]] const Icdf16Tables tab;
  for (int g = 0; g < groups; ++g) {
    const std::size_t j0 = static_cast<std::size_t>(g) * kRows;
    __m512 sg[kRows], un[kRows], lo[kRows], hi[kRows], acc[kRows];
    for (int j = 0; j < kRows; ++j) {
      sg[j] = _mm512_set1_ps(ws.row_sigma[j0 + static_cast<std::size_t>(j)]);
      un[j] = _mm512_set1_ps(ws.u_nominal[j0 + static_cast<std::size_t>(j)]);
      lo[j] = _mm512_set1_ps(ws.row_lo[j0 + static_cast<std::size_t>(j)]);
      hi[j] = _mm512_set1_ps(ws.row_hi[j0 + static_cast<std::size_t>(j)]);
      acc[j] = _mm512_setzero_ps();
    }
    const __m512i vg = _mm512_set1_epi32(g);
    auto do_lanes = [&]<int Q>(int q0) {
      __m512i c0[Q];
      for (int q = 0; q < Q; ++q) c0[q] = _mm512_loadu_si512(idx + q0 + 16 * q);
      __m512 z[kRows][Q];
      if constexpr (kRows == 4) {
        philox_normals16xq<Q>(c0, vg, vi, vs, k0, k1, z);
      } else {
        __m512i x[4][Q];
        philox_words16xq<Q>(c0, vg, vi, vs, k0, k1, x);
        for (int q = 0; q < Q; ++q)
          for (int j = 0; j < 8; ++j) z[j][q] = icdf16_of_word<Q>(x, j, q, tab);
      }
      for (int q = 0; q < Q; ++q) {
        const __m512 wq = _mm512_loadu_ps(wc + q0 + 16 * q);
        for (int j = 0; j < kRows; ++j) {
          const __m512 v = clamped_du16<kRows == 8>(z[j][q], sg[j], un[j], lo[j], hi[j], has_limits);
          acc[j] = _mm512_fmadd_ps(wq, v, acc[j]);
        }
      }
    };
    int q0 = 0;
    for (; q0 + 64 <= padded; q0 += 64) do_lanes.template operator()<4>(q0);
    for (; q0 < padded; q0 += 16) do_lanes.template operator()<1>(q0);
    for (int j = 0; j < kRows; ++j) {
      const int flat = g * kRows + j;
      if (flat < nflat) {
        alignas(64) float lanes[16];
        _mm512_store_ps(lanes, acc[j]);
        double t = 0.0;
        for (int l = 0; l < 16; ++l) t += lanes[l];
        swe[flat] = t;
      }
    }
  }
}

}  // namespace

void regenerate_weighted_sums(Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, double ref_min,
                              BlockRecord& rec) {
  const int b = ws.block;
  const std::uint32_t base = static_cast<std::uint32_t>(blk) * static_cast<std::uint32_t>(b);
  const float* __restrict wt = w.weight.p;
  auto* idx = reinterpret_cast<std::uint32_t*>(w.term_out.p);  // B lanes of scratch (reused)
  float* wc = w.cost.p;                                          // compacted weights
  const __m512i iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  int cnt = 0;
  for (int l0 = 0; l0 < b; l0 += 16) {
    const __m512 wv = _mm512_load_ps(wt + l0);
    const __mmask16 nz = _mm512_cmp_ps_mask(wv, _mm512_setzero_ps(), _CMP_GT_OQ);
    const __m512i lanes = _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(base) + l0), iota);
    _mm512_mask_compressstoreu_epi32(idx + cnt, nz, lanes);
    _mm512_mask_compressstoreu_ps(wc + cnt, nz, wv);
    cnt += __builtin_popcount(static_cast<unsigned>(nz));
  }
  const int padded = (cnt + 15) / 16 * 16;
  for (int q = cnt; q < padded; ++q) {
    idx[q] = base;  // any valid counter; weight 0
    wc[q] = 0.0f;
  }
  rec.reference_min = ref_min;
  rec.sum_w = lane_sum(wt, b);
  rec.sum_w2 = lane_dot(wt, wt, b);
  double* swe = ws.sums(blk);
  if (ws.group_rows == 8)
    regenerate_groups<8>(ws, idx, wc, padded, iteration, swe);
  else
    regenerate_groups<4>(ws, idx, wc, padded, iteration, swe);
}

}  // namespace r2r::mppi_detail::avx512
