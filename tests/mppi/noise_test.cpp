// The MPPI noise stream: Philox bit-exactness against Random123, the fast float normal generator
// against the double one, its moments, and the fast math kernels.
#include <gtest/gtest.h>

#include <Random123/philox.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "../../src/core/mppi_kernels.hpp"
#include "r2r/mppi.hpp"

namespace r2r {
namespace {

TEST(MppiNoise, PhiloxLanesMatchRandom123BitForBit) {
  r123::Philox4x32 rng;
  for (std::uint32_t k = 0; k < 64; ++k) {
    r123::Philox4x32::ctr_type c = {{k * 2654435761u, 7u + k, 0xdeadbeefu ^ k, k * k}};
    r123::Philox4x32::key_type key = {{0x12345678u + k, 0x9abcdef0u}};
    const auto ref = rng(c, key);
    const std::uint32_t ctr[4] = {c.v[0], c.v[1], c.v[2], c.v[3]};
    std::uint32_t out[4];
    mppi_detail::philox_scalar(ctr, key.v[0], key.v[1], out);
    for (int j = 0; j < 4; ++j) EXPECT_EQ(out[j], ref.v[j]) << "k=" << k << " word " << j;
  }
}

TEST(MppiNoise, FastFloatNormalsMatchDoubleBoxMuller) {
  // Same Philox words; float polynomials vs std::log/cos/sin in double. Error budget: a few
  // float ulps of the radius (<= 5.8) and the angle -> ~1e-6 absolute.
  const int count = 1000;
  std::vector<float> z(4 * count);
  for (std::uint32_t g : {0u, 3u, 11u}) {
    mppi_normals_fast(42, 5, 1, 100, count, g, z.data());
    for (int s = 0; s < count; ++s)
      for (int j = 0; j < 4; ++j) {
        const double ref = mppi_normal(42, 5, 1, 100u + static_cast<std::uint32_t>(s), 4 * g + static_cast<std::uint32_t>(j));
        ASSERT_NEAR(z[static_cast<std::size_t>(j * count + s)], ref, 3e-6 * (1.0 + std::abs(ref))) << s << " " << j;
      }
  }
}

TEST(MppiNoise, FastNormalMomentsAndTails) {
  // 2^20 draws: mean 0 +- 5 sigma/sqrt(n) = 0.005; var 1 +- 5 sqrt(2/n) = 0.007; skew 0 +- 0.012;
  // kurtosis 3 +- 5 sqrt(24/n) = 0.024; P(|z| > 2) = 0.0455 +- 0.001; P(|z| > 3) = 0.0027 +- 0.0003.
  const int count = 1 << 18;
  std::vector<float> z(4 * static_cast<std::size_t>(count));
  mppi_normals_fast(7, 0, 0, 0, count, 0, z.data());
  double m1 = 0, m2 = 0, m3 = 0, m4 = 0;
  long out2 = 0, out3 = 0;
  for (float v : z) {
    m1 += v;
    m2 += v * v;
    m3 += v * v * v;
    m4 += static_cast<double>(v) * v * v * v;
    out2 += std::abs(v) > 2.0f;
    out3 += std::abs(v) > 3.0f;
  }
  const double n = static_cast<double>(z.size());
  m1 /= n;
  m2 /= n;
  m3 /= n;
  m4 /= n;
  EXPECT_NEAR(m1, 0.0, 0.005);
  EXPECT_NEAR(m2, 1.0, 0.007);
  EXPECT_NEAR(m3, 0.0, 0.012);
  EXPECT_NEAR(m4, 3.0, 0.024);
  EXPECT_NEAR(out2 / n, 0.0455, 0.001);
  EXPECT_NEAR(out3 / n, 0.0027, 0.0003);
}

TEST(MppiNoise, DistinctCountersGiveIndependentStreams) {
  // Correlation between the streams of two different steps (and two iterations) is ~0 +- 5/sqrt(n).
  const int count = 1 << 16;
  std::vector<float> a(4 * count), b(4 * count), c(4 * count);
  mppi_normals_fast(7, 0, 0, 0, count, 0, a.data());
  mppi_normals_fast(7, 1, 0, 0, count, 0, b.data());
  mppi_normals_fast(7, 0, 1, 0, count, 0, c.data());
  double ab = 0, ac = 0, within = 0;
  for (int i = 0; i < 4 * count; ++i) {
    ab += a[i] * b[i];
    ac += a[i] * c[i];
  }
  for (int s = 0; s < count; ++s) within += a[s] * a[count + s];  // cos/sin pair of one draw
  const double tol = 5.0 / std::sqrt(4.0 * count);
  EXPECT_NEAR(ab / (4.0 * count), 0.0, tol);
  EXPECT_NEAR(ac / (4.0 * count), 0.0, tol);
  EXPECT_NEAR(within / count, 0.0, 5.0 / std::sqrt(count));
}

TEST(MppiKernels, FastMathAgainstLibm) {
  for (float x = 0x1.0p-24f; x <= 1.0f; x *= 1.37f) {
    EXPECT_NEAR(mppi_detail::fast_log(x), std::log(static_cast<double>(x)), 2e-7 * (1.0 + std::abs(std::log(x))));
  }
  EXPECT_FLOAT_EQ(mppi_detail::fast_log(1.0f), 0.0f);
  for (float y : {0.0f, 1e-6f, 0.5f, 1.0f, 2.0f, 33.0f})
    EXPECT_NEAR(mppi_detail::fast_sqrt(y), std::sqrt(static_cast<double>(y)), 2e-7 * (1.0 + std::sqrt(y)));
  for (int i = 0; i < 1000; ++i) {
    const float u = static_cast<float>(i) / 1000.0f;
    float c, s;
    mppi_detail::fast_sincos_2pi(u, c, s);
    EXPECT_NEAR(c, std::cos(2.0 * std::numbers::pi * u), 4e-7);
    EXPECT_NEAR(s, std::sin(2.0 * std::numbers::pi * u), 4e-7);
  }
  for (float x = -86.0f; x <= 0.0f; x += 0.37f)
    EXPECT_NEAR(mppi_detail::fast_exp_neg(x) / std::exp(static_cast<double>(x)), 1.0, 3e-7);
  EXPECT_EQ(mppi_detail::fast_exp_neg(-1000.0f), 0.0f);
  EXPECT_EQ(mppi_detail::fast_exp_neg(-INFINITY), 0.0f);
  EXPECT_EQ(mppi_detail::fast_exp_neg(0.0f), 1.0f);
}

}  // namespace
}  // namespace r2r
