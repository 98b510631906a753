// The portable backend's sampling kernels (backend.hpp): Philox words of the whole block, then the
// normal transform and the clamp as lane loops (vectorised by the compiler for its target).
#include <algorithm>

#include "../../kernels.hpp"
#include "portable.hpp"

namespace r2r::mppi_detail::portable {

namespace {

template <bool kLimits>
void sample_noise_impl(const Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, const std::uint8_t* need) {
  const int b = ws.block, groups = ws.groups;
  const auto ub = static_cast<std::size_t>(b);
  const std::uint64_t seed = ws.settings.seed;
  const std::uint32_t k0 = static_cast<std::uint32_t>(seed), k1 = static_cast<std::uint32_t>(seed >> 32);
  const std::uint32_t base = static_cast<std::uint32_t>(blk) * static_cast<std::uint32_t>(b);
  const std::uint32_t step_count = ws.step_count;
  (void)need;
  for (int l = 0; l < b; ++l) w.counter[static_cast<std::size_t>(l)] = base + static_cast<std::uint32_t>(l);
  const bool icdf = ws.group_rows == 8;
  for (int g = 0; g < groups; ++g) {
    mppi_detail::philox_lanes(w.counter.data(), b, static_cast<std::uint32_t>(g), iteration, step_count, k0, k1, w.word0.data(),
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
}

}  // namespace

void sample_noise(const Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, const std::uint8_t* need) {
  if (ws.constants.has_limits) sample_noise_impl<true>(ws, w, blk, iteration, need);
  else sample_noise_impl<false>(ws, w, blk, iteration, need);
}

void mppi_normals_fast(std::uint64_t seed, std::uint32_t step, std::uint32_t iteration, std::uint32_t sample0,
                       int count, std::uint32_t g, float* out) {
  const auto k0 = static_cast<std::uint32_t>(seed), k1 = static_cast<std::uint32_t>(seed >> 32);
  constexpr int kChunk = 64;
  std::uint32_t c0[kChunk], w0[kChunk], w1[kChunk], w2[kChunk], w3[kChunk];
  for (int base = 0; base < count; base += kChunk) {
    const int m = std::min(kChunk, count - base);
    for (int s = 0; s < m; ++s) c0[s] = sample0 + static_cast<std::uint32_t>(base + s);
    mppi_detail::philox_lanes(c0, m, g, iteration, step, k0, k1, w0, w1, w2, w3);
    box_muller_lanes(w0, w1, m, out + 0 * count + base, out + 1 * count + base);
    box_muller_lanes(w2, w3, m, out + 2 * count + base, out + 3 * count + base);
  }
}

void icdf16_words16(const std::uint32_t* w, bool high, float* z) {
  for (int l = 0; l < 16; ++l) z[l] = icdf16(high ? w[l] >> 16 : w[l]);
}

void box_muller_words16(const std::uint32_t* a, const std::uint32_t* b, float* zc, float* zs) {
  box_muller_lanes(a, b, 16, zc, zs);
}

void philox_lanes(const std::uint32_t* c0, int count, std::uint32_t c1, std::uint32_t c2, std::uint32_t c3,
                  std::uint32_t k0, std::uint32_t k1, std::uint32_t* o0, std::uint32_t* o1, std::uint32_t* o2,
                  std::uint32_t* o3) {
  mppi_detail::philox_lanes(c0, count, c1, c2, c3, k0, k1, o0, o1, o2, o3);
}

}  // namespace r2r::mppi_detail::portable
