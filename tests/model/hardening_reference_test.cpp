// Issue 18 item 9: Reference::validate is linear when the fast set-point bound fails (no O(N) pass
// per breakpoint), and decides and names exactly what checking at(t) at every breakpoint would.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/reference.hpp"
#include "model/reference_check.hpp"

namespace {

using namespace r2r;

// Alternating E (E*A = 2400 N and 1200 N): the telescoped bound multiplies the per-span worst
// factors (about 1.01 per pair) to e^50 over 10 000 spans, so the fast path fails although every
// set-point is fine.
LineParams alternating(int n) {
  LineParams p = LineParams::paper(n);
  for (int i = 1; i < n; i += 2) p.E[static_cast<std::size_t>(i)] = 100e6;
  return p;
}

// The old slow path, written out: at(t) at every distinct breakpoint time in [0, t_end] (and 0 and
// t_end) in increasing order; "" when all pass, else the first message.
std::string oracle(const Reference& ref, double t_end) {
  std::vector<double> times{0.0, t_end};
  for (const auto& s : ref.tension()) times.insert(times.end(), s.times().begin(), s.times().end());
  times.insert(times.end(), ref.v0().times().begin(), ref.v0().times().end());
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end()), times.end());
  for (double t : times) {
    if (t < 0.0 || t > t_end) continue;
    try {
      (void)ref.at(t);
    } catch (const ConfigError& e) {
      return e.what();
    }
  }
  return "";
}

std::string validated(const Reference& ref, double t_end) {
  try {
    ref.validate(t_end);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(HardeningReference, LargeScheduleIsCheckedInLinearWork) {
  const int n = 10000;
  const int stepped = 8000;  // 8000 steps: 16 000 breakpoints at 8000 distinct times
  std::vector<Schedule> tension(static_cast<std::size_t>(n), Schedule(30.0));
  std::size_t breakpoints = static_cast<std::size_t>(n - stepped);
  for (int k = 0; k < stepped; ++k) {
    tension[static_cast<std::size_t>((k * 7919) % n)] = Schedule::step(0.1 + 1e-4 * k, 20.0, 44.0);
    breakpoints += 2;
  }
  const Reference ref(LineModel(alternating(n)), tension, Schedule(0.05));
  detail::reference_check_work() = 0;
  EXPECT_EQ(validated(ref, 3.0), "");
  const auto work = detail::reference_check_work();
  EXPECT_GT(work, 0u) << "the fast bound must fail here (the slow path is what is tested)";
  // N leaves once, then each changed schedule updates two leaves: linear in N + breakpoints (the
  // old scan evaluated N spans at each of the 8000 times: 8e7).
  EXPECT_LE(work, 3u * (static_cast<std::uint64_t>(n) + breakpoints)) << work;

  // A bad set-point at the last breakpoint: the same message as at(t) there, after a linear scan.
  std::vector<Schedule> bad = tension;
  bad[5] = Schedule({0.0, 2.5}, {30.0, 1199.99});  // span 6 (E*A = 1200 N): v > 1e3 m/s at t = 2.5
  const Reference bref(LineModel(alternating(n)), bad, Schedule(0.05));
  detail::reference_check_work() = 0;
  std::string expected;
  try {
    (void)bref.at(2.5);
  } catch (const ConfigError& e) {
    expected = e.what();
  }
  ASSERT_FALSE(expected.empty());
  EXPECT_EQ(validated(bref, 3.0), expected);
  // The ramp of span 6 is re-evaluated at every time it spans (two leaves each), nothing else.
  EXPECT_LE(detail::reference_check_work(), 3u * (static_cast<std::uint64_t>(n) + 3 * breakpoints));
}

// Random small lines near the speed bound, with steps, ramps and v0 schedules: the same outcome and
// the same message as the plain scan over every breakpoint time.
TEST(HardeningReference, SameOutcomeAndMessageAsCheckingEveryBreakpoint) {
  std::mt19937_64 g(18);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  int failed = 0, slow = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    SCOPED_TRACE(trial);
    const int n = 1 + static_cast<int>(g() % 6);
    LineParams p = LineParams::paper(n);
    for (auto& e : p.E) e = 200e6 * (0.2 + u01(g));
    Eigen::VectorXd ea(n);
    for (int i = 0; i < n; ++i) ea[i] = p.E[static_cast<std::size_t>(i)] * p.A[static_cast<std::size_t>(i)];
    auto tension_value = [&](int i) {
      // Mostly moderate, sometimes close to E*A (large speeds) or to the next span's E*A.
      const double r = u01(g);
      const double top = i + 1 < n ? std::min(ea[i], ea[i + 1]) : ea[i];
      if (r < 0.7) return 0.5 * top * u01(g);
      return std::min(ea[i] * (1.0 - 1e-12), top * (1.0 - std::pow(10.0, -3.0 * u01(g) - 0.5)));
    };
    std::vector<Schedule> tension;
    for (int i = 0; i < n; ++i) {
      const int pts = 1 + static_cast<int>(g() % 4);
      std::vector<double> ts, vs;
      double t = -0.2 + 0.4 * u01(g);
      for (int k = 0; k < pts; ++k) {
        if (u01(g) < 0.7) t += 0.5 * u01(g);  // else a repeated time: a jump
        ts.push_back(t);
        vs.push_back(tension_value(i));
      }
      tension.emplace_back(ts, vs);
    }
    const double v0_top = u01(g) < 0.5 ? 1.0 : 0.01;
    Schedule v0 = u01(g) < 0.5 ? Schedule(v0_top * u01(g)) : Schedule::ramp(0.3, 0.9, 0.01, v0_top * 3.0 * u01(g));
    const Reference ref(LineModel(p), tension, v0);
    const double t_end = 0.5 + 1.5 * u01(g);
    detail::reference_check_work() = 0;
    const std::string got = validated(ref, t_end);
    if (detail::reference_check_work() > 0) ++slow;
    EXPECT_EQ(got, oracle(ref, t_end));
    if (!got.empty()) ++failed;
  }
  // The cases exercise both outcomes and the slow path.
  EXPECT_GT(failed, 100);
  EXPECT_GT(slow, 300);
  EXPECT_LT(failed, 2900);
}

}  // namespace
