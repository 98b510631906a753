// The ESS path's regeneration of the weighted sums from the nonzero-weight samples (AVX-512).
#include "regenerate.hpp"

#include "kernels.hpp"
#include "lanes.hpp"

#if defined(R2R_MPPI_AVX512)
namespace r2r::mppi_detail {

void regenerate_weighted_sums(Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, double ref_min,
                              BlockRecord& rec) {
  const int b = ws.block, groups = ws.groups, nflat = ws.nflat;
  const bool has_limits = ws.constants.has_limits;
  const std::uint64_t seed = ws.settings.seed;
  const std::uint32_t k0 = static_cast<std::uint32_t>(seed), k1 = static_cast<std::uint32_t>(seed >> 32);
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
  const __m512i vi = _mm512_set1_epi32(static_cast<int>(iteration)), vs = _mm512_set1_epi32(static_cast<int>(ws.step_count));
  for (int g = 0; g < groups; ++g) {
    const std::size_t j0 = static_cast<std::size_t>(g) * 4;
    __m512 sg[4], un[4], lo[4], hi[4], acc[4];
    for (int j = 0; j < 4; ++j) {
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
      __m512 z[4][Q];
      philox_normals16xq<Q>(c0, vg, vi, vs, k0, k1, z);
      for (int q = 0; q < Q; ++q) {
        const __m512 wq = _mm512_loadu_ps(wc + q0 + 16 * q);
        for (int j = 0; j < 4; ++j) {
          __m512 v;
          if (has_limits) {
            v = _mm512_add_ps(un[j], _mm512_mul_ps(sg[j], z[j][q]));
            v = _mm512_min_ps(_mm512_max_ps(v, lo[j]), hi[j]);
            v = _mm512_sub_ps(v, un[j]);
          } else {
            v = _mm512_mul_ps(sg[j], z[j][q]);
          }
          acc[j] = _mm512_fmadd_ps(wq, v, acc[j]);
        }
      }
    };
    int q0 = 0;
    for (; q0 + 64 <= padded; q0 += 64) do_lanes.template operator()<4>(q0);
    for (; q0 < padded; q0 += 16) do_lanes.template operator()<1>(q0);
    for (int j = 0; j < 4; ++j) {
      const int flat = g * 4 + j;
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

}  // namespace r2r::mppi_detail
#endif
