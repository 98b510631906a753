// The MPPI noise stream: Philox bit-exactness against Random123, the fast float normal generator
// against the double one, its moments, and the fast math kernels.
#include <gtest/gtest.h>

#include <Random123/philox.h>

#include <atomic>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <thread>
#include <vector>

#include "mppi/backend.hpp"
#include "mppi/common.hpp"
#include "mppi/kernels.hpp"
#include "mppi/sampling.hpp"
#include "util/thread_pool.hpp"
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
    mppi_detail::mppi_normals_fast(42, 5, 1, 100, count, g, z.data());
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
  mppi_detail::mppi_normals_fast(7, 0, 0, 0, count, 0, z.data());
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

// ---- icdf16: Phi^-1((h + 1/2) / 65536) of 16-bit words ----

TEST(MppiNoise, NormalQuantileOracleInvertsErfc) {
  // The oracle itself: known quantiles, and Phi(quantile(p)) = p (erfc, independent of bisection).
  EXPECT_NEAR(mppi_detail::normal_quantile(0.975), 1.959963984540054, 1e-13);
  EXPECT_NEAR(mppi_detail::normal_quantile(0.5), 0.0, 1e-15);
  EXPECT_NEAR(mppi_detail::normal_quantile(0.158655253931457), -1.0, 1e-12);
  for (double p : {1e-300, 7.62939453125e-06, 1e-3, 0.3, 0.999, 1.0 - 1e-12}) {
    const double z = mppi_detail::normal_quantile(p);
    EXPECT_NEAR(0.5 * std::erfc(-z / std::numbers::sqrt2), p, 1e-14 * (1.0 + p / 1e-3)) << p;
  }
}

TEST(MppiNoise, Icdf16WithinItsBoundOfTheExactQuantile) {
  // Every one of the 65536 values, scalar and vector kernels: within 2e-6 of the exact quantile
  // (the fit's bound is 1.5e-6), exactly odd (h and 65535 - h), and non-decreasing in h.
  std::vector<float> vec(65536);
  for (std::uint32_t h0 = 0; h0 < 65536; h0 += 16) {
    std::uint32_t lo[16], hi[16];
    for (std::uint32_t l = 0; l < 16; ++l) {
      lo[l] = 0xABCD0000u | (h0 + l);      // junk in the other half must not matter
      hi[l] = ((h0 + l) << 16) | 0x1234u;
    }
    float zl[16], zh[16];
    mppi_detail::icdf16_words16(lo, false, zl);
    mppi_detail::icdf16_words16(hi, true, zh);
    for (std::uint32_t l = 0; l < 16; ++l) {
      ASSERT_EQ(zl[l], zh[l]) << h0 + l;
      vec[h0 + l] = zl[l];
    }
  }
  double worst = 0.0;
  for (std::uint32_t h = 0; h < 65536; ++h) {
    const double exact = mppi_detail::icdf16_exact(h);
    const float scalar = mppi_detail::icdf16(h);
    worst = std::max(worst, std::abs(vec[h] - exact));
    ASSERT_NEAR(vec[h], exact, 2e-6) << "vector kernel, h = " << h;
    ASSERT_NEAR(scalar, exact, 2e-6) << "scalar kernel, h = " << h;
    ASSERT_EQ(vec[h], -vec[65535 - h]) << h;
    if (h > 0) {
      ASSERT_GE(vec[h], vec[h - 1]) << h;
    }
  }
  EXPECT_GT(worst, 0.0);  // a polynomial, not the table itself
  EXPECT_NEAR(vec[65535], 4.32492, 1e-4);  // the largest value: Phi^-1(1 - 2^-17)
}

TEST(MppiNoise, Icdf16DistributionMoments) {
  // The 65536 equally likely values: mean exactly 0 (odd), variance 1 - 2.7e-4 (the mass beyond
  // 4.33 sigma is folded into the outermost values), kurtosis close to 3.
  double m2 = 0.0, m4 = 0.0, m1 = 0.0;
  for (std::uint32_t h = 0; h < 65536; ++h) {
    const double z = mppi_detail::icdf16(h);
    m1 += z;
    m2 += z * z;
    m4 += z * z * z * z;
  }
  m1 /= 65536.0;
  m2 /= 65536.0;
  m4 /= 65536.0;
  EXPECT_EQ(m1, 0.0);
  EXPECT_NEAR(m2, 1.0, 5e-4);
  EXPECT_LT(m2, 1.0);
  EXPECT_NEAR(m4, 3.0, 1e-2);
}

TEST(MppiNoise, Icdf16StreamLayoutIsTheDocumentedOne) {
  // mppi_normal(..., kIcdf16): flat index f = 8 g + j is half j % 2 (0: low) of word j / 2 of
  // Philox4x32-10 at counter (k, g, iteration, step), key = seed (Random123 itself here).
  r123::Philox4x32 rng;
  const std::uint64_t seed = 0x0123456789abcdefull;
  for (std::uint32_t f = 0; f < 40; ++f) {
    const std::uint32_t k = 17 + 3 * f, it = f % 3, step = 1000 + f;
    r123::Philox4x32::ctr_type c = {{k, f / 8, it, step}};
    r123::Philox4x32::key_type key = {{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32)}};
    const auto w = rng(c, key);
    const std::uint32_t j = f % 8;
    const std::uint32_t h = (w.v[j / 2] >> (16 * (j % 2))) & 0xFFFFu;
    EXPECT_EQ(mppi_normal(seed, step, it, k, f, NormalTransform::kIcdf16), mppi_detail::icdf16_exact(h)) << f;
  }
  // And the default stream is untouched by the new argument.
  EXPECT_EQ(mppi_normal(seed, 3, 1, 5, 9), mppi_normal(seed, 3, 1, 5, 9, NormalTransform::kBoxMuller));
  EXPECT_NE(mppi_normal(seed, 3, 1, 5, 9), mppi_normal(seed, 3, 1, 5, 9, NormalTransform::kIcdf16));
}

TEST(MppiNoise, DistinctCountersGiveIndependentStreams) {
  // Correlation between the streams of two different steps (and two iterations) is ~0 +- 5/sqrt(n).
  const int count = 1 << 16;
  std::vector<float> a(4 * count), b(4 * count), c(4 * count);
  mppi_detail::mppi_normals_fast(7, 0, 0, 0, count, 0, a.data());
  mppi_detail::mppi_normals_fast(7, 1, 0, 0, count, 0, b.data());
  mppi_detail::mppi_normals_fast(7, 0, 1, 0, count, 0, c.data());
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


TEST(MppiNoise, PhiloxVectorLanesMatchRandom123BitForBit) {
  // 37 lanes: two 16-lane vector calls (AVX-512 builds) and a scalar tail of 5.
  r123::Philox4x32 rng;
  const int count = 37;
  std::vector<std::uint32_t> c0(count), o0(count), o1(count), o2(count), o3(count);
  for (int s = 0; s < count; ++s) c0[static_cast<std::size_t>(s)] = 0xfffffff0u + static_cast<std::uint32_t>(s) * 977u;
  // The ISA path's own kernel (isa = auto's path: avx512, or portable in the portable ctest runs).
  mppi_detail::default_cpu_backend().philox_lanes(c0.data(), count, 11u, 3u, 0x80000001u, 0xdeadbeefu, 0x01234567u,
                                                  o0.data(), o1.data(), o2.data(), o3.data());
  for (int s = 0; s < count; ++s) {
    const auto u = static_cast<std::size_t>(s);
    const auto ref = rng({{c0[u], 11u, 3u, 0x80000001u}}, {{0xdeadbeefu, 0x01234567u}});
    EXPECT_EQ(o0[u], ref.v[0]) << s;
    EXPECT_EQ(o1[u], ref.v[1]) << s;
    EXPECT_EQ(o2[u], ref.v[2]) << s;
    EXPECT_EQ(o3[u], ref.v[3]) << s;
  }
}

TEST(MppiKernels, BoxMullerEdgeWordsAgainstDouble) {
  // Words at the ends of the uniform ranges and at the sincos quadrant boundaries
  // (b >> 8 = m 2^22 +- 2^21 switches the quadrant); a = ~0 gives u1 = 1, radius exactly 0.
  const std::uint32_t as[16] = {0xffffffffu, 0u, 0xffu, 0x7fffffffu, 0x80000000u, 0xffffff00u, 0x12345678u, 0x100u,
                                0xfffffeffu, 0x3fffffffu, 0xc0000000u, 0x000001ffu, 0xdeadbeefu, 0x55555555u, 0xaaaaaaaau, 0x1u};
  const std::uint32_t bs[16] = {0u, 0xffffffffu, 0x20000000u, 0x1fffffffu, 0x40000000u, 0x60000000u, 0x5fffff00u, 0xa0000000u,
                                0x9fffffffu, 0xe0000000u, 0xdfffffffu, 0x80000000u, 0xffffff00u, 0x00000100u, 0x3fffff00u, 0xc0000100u};
  // The backend's kernel: the vector form on AVX-512, the lane loop on portable.
  float c[16], s[16];
  mppi_detail::box_muller_words16(as, bs, c, s);
  for (int l = 0; l < 16; ++l) {
    const double rad = std::sqrt(-2.0 * std::log(mppi_detail::uniform_open0_d(as[l])));
    const double th = 2.0 * std::numbers::pi * mppi_detail::uniform_open1_d(bs[l]);
    EXPECT_NEAR(c[l], rad * std::cos(th), 1e-6 * (1.0 + rad)) << l;
    EXPECT_NEAR(s[l], rad * std::sin(th), 1e-6 * (1.0 + rad)) << l;
  }
  EXPECT_EQ(c[0], 0.0f);
  EXPECT_EQ(s[0], 0.0f);
}

TEST(MppiWeights, TemperatureSearchHitsTheClosedFormOnTwoCostLevels) {
  // n1 = 10 samples at cost 0, n2 = 990 at cost D = 5: with x = exp(-D/T), ESS = (n1 + n2 x)^2 /
  // (n1 + n2 x^2). ESS = E <=> (n2^2 - E n2) x^2 + 2 n1 n2 x + (n1^2 - E n1) = 0, so for E = 100
  // x = (-19800 + sqrt(19800^2 + 4 * 881100 * 900)) / (2 * 881100) = 0.0226418 and T = -D / ln x.
  std::vector<double> costs(1000, 5.0);
  for (int i = 0; i < 10; ++i) costs[static_cast<std::size_t>(i * 97)] = 0.0;
  std::vector<double> w(costs.size());
  int evals = 0;
  const double t = mppi_detail::temperature_for_ess(100.0, 4.95, [&](double tmp) {
    ++evals;
    return mppi_weights(costs, tmp, w);
  });
  const double x = (-19800.0 + std::sqrt(19800.0 * 19800.0 + 4.0 * 881100.0 * 900.0)) / (2.0 * 881100.0);
  EXPECT_NEAR(t, -5.0 / std::log(x), 2e-4 * t);
  EXPECT_NEAR(mppi_weights(costs, t, w), 100.0, 100.0 * mppi_detail::kEssTol * 1.01);
  EXPECT_LE(evals, 20);  // the old bisection needed 48
}

TEST(ThreadPool, EveryTaskRunsExactlyOnceOnValidWorkers) {
  for (int threads : {1, 2, 3}) {
    ThreadPool pool(threads);
    std::vector<std::atomic<int>> hits(200);
    std::atomic<int> bad_worker{0};
    for (int call = 0; call < 300; ++call) {
      const int tasks = 1 + (call * 37) % 200;
      for (auto& h : hits) h.store(0);
      pool.parallel_for(tasks, [&](int task, int worker) {
        hits[static_cast<std::size_t>(task)].fetch_add(1);
        if (worker < 0 || worker >= threads) bad_worker.fetch_add(1);
      });
      for (int t = 0; t < 200; ++t) ASSERT_EQ(hits[static_cast<std::size_t>(t)].load(), t < tasks ? 1 : 0) << threads << " " << call;
    }
    EXPECT_EQ(bad_worker.load(), 0);
  }
}

// parallel_for_background (run_experiment's use): the tasks on the background workers only, in
// index order per claim, while the calling thread runs its own loop; an exception of that loop
// comes back after every task has finished.
TEST(ThreadPool, BackgroundTasksRunOnWorkersWhileTheCallerRunsItsLoop) {
  const std::thread::id caller = std::this_thread::get_id();
  for (int threads : {1, 2, 3}) {
    ThreadPool pool(threads);
    for (int call = 0; call < 50; ++call) {
      const int tasks = call % 7;
      std::vector<std::atomic<int>> hits(8);
      std::atomic<int> bad_worker{0}, finished{0};
      bool foreground_on_caller = false;
      pool.parallel_for_background(
          tasks,
          [&](int task, int worker) {
            hits[static_cast<std::size_t>(task)].fetch_add(1);
            if (threads > 1 ? (worker < 1 || worker >= threads) : worker != 0) bad_worker.fetch_add(1);
            finished.fetch_add(1);
          },
          [&] { foreground_on_caller = std::this_thread::get_id() == caller; });
      EXPECT_TRUE(foreground_on_caller);
      EXPECT_EQ(finished.load(), tasks);
      for (int t = 0; t < 8; ++t) ASSERT_EQ(hits[static_cast<std::size_t>(t)].load(), t < tasks ? 1 : 0) << threads << " " << call;
      EXPECT_EQ(bad_worker.load(), 0);
    }
    std::atomic<int> finished{0};
    EXPECT_THROW(pool.parallel_for_background(
                     20, [&](int, int) { finished.fetch_add(1); }, [] { throw std::runtime_error("foreground"); }),
                 std::runtime_error);
    EXPECT_EQ(finished.load(), 20) << threads;  // not abandoned: every task ran before the rethrow
    pool.parallel_for(5, [&](int, int) { finished.fetch_add(1); });  // the pool still works
    EXPECT_EQ(finished.load(), 25);
  }
}

}  // namespace
}  // namespace r2r
