// The weights phase's row sums: the backend's kernel (16 rows at a time on AVX-512, partials
// transposed in registers) against the plain per-row lane loops, bit for bit.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "mppi/weights.hpp"
#include "mppi/workspace.hpp"

namespace r2r::mppi_detail {
namespace {

TEST(MppiWeightedRowSums, BitwiseTheReferenceForAnyRowCount) {
  std::mt19937 gen(7);
  std::normal_distribution<float> z(0.0f, 1.0f);
  std::exponential_distribution<float> e(3.0f);
  for (const int stride : {16, 64, 256}) {
    for (const int nrows : {1, 5, 15, 16, 17, 48, 803}) {
      FloatBuffer w, rows, lanes;
      w.alloc(static_cast<std::size_t>(stride));
      rows.alloc(static_cast<std::size_t>(stride) * static_cast<std::size_t>(nrows));
      lanes.alloc(static_cast<std::size_t>(nrows) * 16);
      for (int s = 0; s < stride; ++s) w.p[s] = s % 7 == 0 ? 0.0f : std::exp(-e(gen));
      for (std::size_t q = 0; q < rows.n; ++q) rows.p[q] = 40.0f * z(gen);
      std::vector<double> fast(static_cast<std::size_t>(nrows) + 1, -1.0), ref(static_cast<std::size_t>(nrows) + 1, -1.0);
      weighted_row_sums(w.p, rows.p, static_cast<std::size_t>(stride), nrows, fast.data(), lanes.p);
      weighted_row_sums_reference(w.p, rows.p, static_cast<std::size_t>(stride), nrows, ref.data(), lanes.p);
      for (int j = 0; j < nrows; ++j) {
        ASSERT_EQ(std::memcmp(&fast[static_cast<std::size_t>(j)], &ref[static_cast<std::size_t>(j)], sizeof(double)), 0)
            << "stride " << stride << " rows " << nrows << " row " << j << ": " << fast[static_cast<std::size_t>(j)]
            << " vs " << ref[static_cast<std::size_t>(j)];
      }
      EXPECT_EQ(fast.back(), -1.0) << "wrote past nrows";  // the tail tile stores only its own rows
      // And the value is the weighted sum (to float rounding), not merely the same wrong number.
      double direct = 0.0;
      for (int s = 0; s < stride; ++s) direct += static_cast<double>(w.p[s]) * rows.p[static_cast<std::size_t>(nrows - 1) * static_cast<std::size_t>(stride) + static_cast<std::size_t>(s)];
      EXPECT_NEAR(fast[static_cast<std::size_t>(nrows - 1)], direct, 1e-4 * (1.0 + std::abs(direct)));
    }
  }
}

}  // namespace
}  // namespace r2r::mppi_detail
