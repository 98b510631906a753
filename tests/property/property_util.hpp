#pragma once
// Property-based tests (RapidCheck): the shared driver and generators.
//
// R2R_PROPERTY(Suite, Name, cases, (args)) { ... } defines a GoogleTest that checks a RapidCheck
// property with a fixed number of cases and a fixed seed (derived from the test's name), so that
// every run, in CI or here, draws the same cases. RC_PARAMS still applies where it names a key
// (seed, max_success, max_size, max_discard_ratio, noshrink; not reproduce):
// RC_PARAMS="seed=123 max_success=5000" explores other cases; a failure prints the seed, the shrunk
// counterexample and the property's RC_LOG lines. (RapidCheck may print "Using configuration:
// seed=..." once: its global default, which these tests do not use.)
//
// Generators are used inside the property body (`*rc::gen::...`): uniform() and log_uniform()
// draw doubles from a grid of 10^6 points (they shrink towards the lower end).
#include <gtest/gtest.h>
#include <rapidcheck.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "r2r/line.hpp"

namespace r2r::prop {

inline std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (const char c : s) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ull;
  }
  return h;
}

/// RapidCheck's default listener loads its global configuration, which draws and announces a
/// random seed nobody uses here; this one listens to nothing.
class QuietListener final : public rc::detail::TestListener {
 public:
  void onTestCaseFinished(const rc::detail::CaseDescription&) override {}
  void onShrinkTried(const rc::detail::CaseDescription&, bool) override {}
  void onTestFinished(const rc::detail::TestMetadata&, const rc::detail::TestResult&) override {}
};

template <class Testable>
void check(Testable&& testable, int cases) {
  using namespace rc::detail;
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  TestMetadata md;
  md.id = std::string(info->test_suite_name()) + "/" + info->name();
  md.description = info->name();
  // RC_PARAMS read here (not through rc::detail::configuration(), see QuietListener).
  const char* env = std::getenv("RC_PARAMS");
  const std::string rc_params = env != nullptr ? env : "";
  TestParams params = configFromString(rc_params).testParams;
  if (rc_params.find("seed") == std::string::npos) params.seed = fnv1a(md.id);
  if (rc_params.find("max_success") == std::string::npos) params.maxSuccess = cases;
  QuietListener listener;
  const TestResult result = checkTestable(std::forward<Testable>(testable), md, params, listener);
  if (result.template is<SuccessResult>()) {
    if (!result.template get<SuccessResult>().distribution.empty()) {  // RC_TAG / RC_CLASSIFY counts
      printResultMessage(result, std::cout);
      std::cout << std::endl;
    }
  } else {
    std::ostringstream ss;
    printResultMessage(result, ss);
    FAIL() << ss.str() << "\n(seed " << params.seed << ", " << params.maxSuccess
           << " cases; RC_PARAMS=\"seed=...\" picks another seed)";
  }
}

/// An integer in [lo, hi) drawn uniformly whatever RapidCheck's size (gen::inRange scales its
/// range with the size, which would draw only the low end in the first cases); shrinks towards lo.
template <class T>
T draw(T lo, T hi_exclusive) {
  return *rc::gen::resize(100, rc::gen::inRange<T>(lo, hi_exclusive));
}
/// A double in [lo, hi] on a grid of 10^6 steps.
inline double uniform(double lo, double hi) {
  const auto k = draw<std::int64_t>(0, 1000001);
  return lo + (hi - lo) * (static_cast<double>(k) / 1e6);
}
/// A double in [lo, hi] (lo > 0), uniform in log.
inline double log_uniform(double lo, double hi) { return lo * std::pow(hi / lo, uniform(0.0, 1.0)); }
inline int int_in(int lo, int hi_inclusive) { return draw<int>(lo, hi_inclusive + 1); }
inline bool coin() { return draw<int>(0, 2) == 1; }

/// A valid line of n spans with per-span/per-roller parameters spread over decades.
inline LineParams random_line(int n) {
  LineParams p;
  for (int i = 0; i < n; ++i) {
    p.E.push_back(log_uniform(1e7, 1e10));
    p.A.push_back(log_uniform(1e-6, 1e-4));
    p.L.push_back(uniform(0.2, 5.0));
    p.R.push_back(uniform(0.02, 0.3));
    p.J.push_back(log_uniform(0.05, 5.0));
    p.f.push_back(coin() ? uniform(0.0, 30.0) : 0.0);
    p.b.push_back(uniform(0.0, 0.05));
  }
  return p;
}

/// Tension set-points that give a physical eq. (15) equilibrium on any line from random_line:
/// T_i = frac_i min_j E_j A_j with frac_i <= 5 %, so every ratio of eq. (15) lies in (0.95, 1.06).
inline Eigen::VectorXd random_setpoints(const LineModel& m) {
  Eigen::VectorXd T(m.n());
  const double ea = m.ea().minCoeff();
  for (int i = 0; i < m.n(); ++i) T[i] = uniform(0.0, 0.05) * ea;
  return T;
}

constexpr double kEps = 2.220446049250313e-16;

}  // namespace r2r::prop

#define R2R_PROPERTY(Suite, Name, Cases, ArgList)                              \
  void r2r_property_##Suite##_##Name ArgList;                                  \
  TEST(Suite, Name) { ::r2r::prop::check(&r2r_property_##Suite##_##Name, Cases); } \
  void r2r_property_##Suite##_##Name ArgList
