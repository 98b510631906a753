// MPPI sampling the line's parameter uncertainty (issue 19, item 4; MppiSettings::uncertainty_*):
// off is bit for bit the plain MPPI; the fast float rollout equals the double oracle on the same
// noise and the same parameter draws; the draws' bounds and determinism; the risk measure; the
// rules of the keys.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "mppi_test_util.hpp"
#include "r2r/cost.hpp"
#include "r2r/error.hpp"
#include "r2r/io/mppi_config.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/mppi.hpp"
#include "two_span_scenario.hpp"

namespace r2r {
namespace {

using test::constant_reference;
using test::eq_point;

struct UncertaintyProblem {
  LineModel model{LineParams::paper(6)};
  ReferencePoint ref = eq_point(model, test::paper_tensions(), 0.01);
  Eigen::VectorXd x;
  Eigen::VectorXd q = bryson_q(6, 30.0, 3e5, 0.01, 1.0);
  std::vector<ReferencePoint> refs;
  UncertaintyProblem(int h) {
    x.resize(12);
    x.head(6) = ref.T;
    x.tail(6) = ref.v;
    x[2] += 3.0;  // a tension error, so that the model matters
    x[7] -= 2e-4;
    refs = constant_reference(ref, h);
  }
  ControlInput input() const {
    ControlInput in;
    in.x = &x;
    in.reference = refs;
    return in;
  }
};

MppiSettings base_settings() {
  MppiSettings s;
  s.samples = 300;
  s.horizon = 5;  // H = 6
  s.seed = 11;
  return s;
}

// Off (every spread 0) the risk keys change nothing: the costs and torques are bit for bit the
// default MPPI's, over several steps.
TEST(MppiUncertainty, OffIsBitForBit) {
  const UncertaintyProblem p(6);
  MppiSettings a = base_settings();
  MppiSettings b = a;
  b.risk = UncertaintyRisk::kCvar;
  b.cvar_alpha = 0.5;
  b.uncertainty_distribution = UncertaintyDistribution::kUniform;
  b.uncertainty_ea = {0.0};
  b.uncertainty_j = {0, 0, 0, 0, 0, 0};
  ASSERT_FALSE(b.uncertainty_on());
  MppiController fa(p.model, 0.01, a, CostSpec::quadratic(p.q));
  MppiController fb(p.model, 0.01, b, CostSpec::quadratic(p.q));
  const ControlInput in = p.input();
  for (int step = 0; step < 3; ++step) {
    const Eigen::VectorXd ua = fa.step(in).u;
    const Eigen::VectorXd ub = fb.step(in).u;
    for (int r = 0; r < 6; ++r) EXPECT_EQ(ua[r], ub[r]);
    const auto ca = fa.last_costs(), cb = fb.last_costs();
    for (std::size_t k = 0; k < ca.size(); ++k) ASSERT_EQ(ca[k], cb[k]) << k;
  }
}

struct UncVariant {
  const char* name;
  UncertaintyDistribution dist;
  UncertaintyRisk risk;
  int m;
};

class MppiUncertaintyFastVsOracle : public ::testing::TestWithParam<UncVariant> {};

// The stated float tolerance (as for the line effects): each S_k within 2e-4 relative (+1e-4)
// of the oracle's, the emitted torque within 5e-3 (1 + |u|) N m, over three steps from the
// oracle's nominal.
TEST_P(MppiUncertaintyFastVsOracle, SameNoiseSameDrawsSameResult) {
  const UncVariant v = GetParam();
  const UncertaintyProblem p(6);
  MppiSettings s = base_settings();
  s.uncertainty_distribution = v.dist;
  s.uncertainty_ea = {0.2, 0.1, 0.25, 0.05, 0.15, 0.2};
  if (v.dist == UncertaintyDistribution::kNormal) s.uncertainty_ea = {0.07, 0.03, 0.08, 0.02, 0.05, 0.07};
  s.uncertainty_f = {0.1};
  s.uncertainty_j = {0.05};
  s.parameter_samples = v.m;
  s.risk = v.risk;
  s.cvar_alpha = 0.7;
  const CostSpec cost = CostSpec::quadratic_l1(p.q, p.q[0]);
  MppiController fast(p.model, 0.01, s, cost);
  MppiReferenceController oracle(p.model, 0.01, s, cost);
  const ControlInput in = p.input();
  test::expect_fast_matches_oracle(fast, oracle, in, v.name);
}

INSTANTIATE_TEST_SUITE_P(Uncertainty, MppiUncertaintyFastVsOracle,
                         ::testing::Values(UncVariant{"normal_mean", UncertaintyDistribution::kNormal, UncertaintyRisk::kMean, 4},
                                           UncVariant{"uniform_mean", UncertaintyDistribution::kUniform, UncertaintyRisk::kMean, 3},
                                           UncVariant{"uniform_cvar", UncertaintyDistribution::kUniform, UncertaintyRisk::kCvar, 5},
                                           UncVariant{"normal_cvar_m1", UncertaintyDistribution::kNormal, UncertaintyRisk::kCvar, 1}),
                         [](const auto& p) { return std::string(p.param.name); });

// The uncertainty changes the costs (the oracle test above would also pass if both sides ignored
// it), the risk measure orders them (CVaR >= mean for the same draws), and M = 1 is one drawn
// model, not the nominal.
TEST(MppiUncertainty, ChangesTheCostsAndCvarIsAtLeastTheMean) {
  const UncertaintyProblem p(6);
  MppiSettings plain = base_settings();
  MppiSettings mean = plain;
  mean.uncertainty_ea = {0.2};
  mean.uncertainty_distribution = UncertaintyDistribution::kUniform;
  mean.parameter_samples = 6;
  MppiSettings cvar = mean;
  cvar.risk = UncertaintyRisk::kCvar;
  MppiSettings one = mean;
  one.parameter_samples = 1;
  const CostSpec cost = CostSpec::quadratic(p.q);
  MppiReferenceController a(p.model, 0.01, plain, cost), b(p.model, 0.01, mean, cost), c(p.model, 0.01, cvar, cost),
      d(p.model, 0.01, one, cost);
  const ControlInput in = p.input();
  a.step(in);
  b.step(in);
  c.step(in);
  d.step(in);
  double diff_mean = 0.0, diff_one = 0.0;
  for (std::size_t k = 0; k < a.last_costs().size(); ++k) {
    diff_mean = std::max(diff_mean, std::abs(a.last_costs()[k] - b.last_costs()[k]));
    diff_one = std::max(diff_one, std::abs(a.last_costs()[k] - d.last_costs()[k]));
    EXPECT_GE(c.last_costs()[k], b.last_costs()[k] * (1 - 1e-12)) << k;
  }
  EXPECT_GT(diff_mean, 1e-6);
  EXPECT_GT(diff_one, 1e-6);
}

// A run is determined by config + seed: any thread count gives the same bits.
TEST(MppiUncertainty, ThreadCountDoesNotMatter) {
  const UncertaintyProblem p(6);
  MppiSettings s = base_settings();
  s.samples = 1000;
  s.uncertainty_ea = {0.1};
  s.uncertainty_j = {0.05};
  s.parameter_samples = 4;
  s.risk = UncertaintyRisk::kCvar;
  MppiSettings s3 = s;
  s3.threads = 3;
  MppiController a(p.model, 0.01, s, CostSpec::quadratic(p.q)), b(p.model, 0.01, s3, CostSpec::quadratic(p.q));
  const ControlInput in = p.input();
  for (int step = 0; step < 3; ++step) {
    const Eigen::VectorXd ua = a.step(in).u, ub = b.step(in).u;
    for (int r = 0; r < 6; ++r) EXPECT_EQ(ua[r], ub[r]);
  }
}

// The draws: within the stated bounds, centred on the nominal with the stated spread, different
// per set and per step, the same for the same (seed, step, m).
TEST(MppiUncertainty, DrawsHaveTheStatedDistribution) {
  const LineParams nom = LineParams::paper(6);
  for (const auto dist : {UncertaintyDistribution::kNormal, UncertaintyDistribution::kUniform}) {
    MppiSettings s;
    s.seed = 5;
    s.uncertainty_distribution = dist;
    const double spread = dist == UncertaintyDistribution::kNormal ? 0.1 : 0.2;
    s.uncertainty_ea = {spread};
    s.uncertainty_j = {spread};
    const double bound = dist == UncertaintyDistribution::kNormal ? 3 * spread : spread;
    const double expected_std = dist == UncertaintyDistribution::kNormal ? spread : spread / std::sqrt(3.0);
    double sum = 0.0, sum2 = 0.0;
    long count = 0;
    for (std::uint32_t step = 0; step < 400; ++step)
      for (int m = 0; m < 4; ++m) {
        const LineParams d = mppi_parameter_set(s, nom, step, m);
        for (int r = 0; r < 6; ++r) {
          const auto u = static_cast<std::size_t>(r);
          for (double fct : {d.E[u] / nom.E[u], d.J[u] / nom.J[u]}) {
            ASSERT_LE(std::abs(fct - 1.0), bound + 1e-12);
            sum += fct - 1.0;
            sum2 += (fct - 1.0) * (fct - 1.0);
            ++count;
          }
          EXPECT_EQ(d.f[u], nom.f[u]);  // no spread given: the nominal
          EXPECT_EQ(d.A[u], nom.A[u]);
        }
      }
    const double mean = sum / count, sd = std::sqrt(sum2 / count - mean * mean);
    EXPECT_NEAR(mean, 0.0, 4 * expected_std / std::sqrt(double(count)));
    // Truncation at 3 sigma removes 0.27 % of the mass: the std is 1.3 % below sigma.
    EXPECT_NEAR(sd, expected_std * (dist == UncertaintyDistribution::kNormal ? 0.987 : 1.0), 0.05 * expected_std);
    const LineParams a = mppi_parameter_set(s, nom, 7, 0), b = mppi_parameter_set(s, nom, 7, 0);
    const LineParams c = mppi_parameter_set(s, nom, 7, 1), d = mppi_parameter_set(s, nom, 8, 0);
    EXPECT_EQ(a.E, b.E);
    EXPECT_NE(a.E, c.E);
    EXPECT_NE(a.E, d.E);
    MppiSettings other = s;
    other.seed = 6;
    EXPECT_NE(mppi_parameter_set(other, nom, 7, 0).E, a.E);
  }
}

TEST(MppiUncertainty, RiskMeasure) {
  MppiSettings s;
  std::vector<double> c = {4.0, 1.0, 3.0, 2.0};
  double mean = 0.0;
  for (double v : c) mean += v / 4.0;
  std::vector<double> w = c;
  EXPECT_DOUBLE_EQ(mppi_risk(s, w), mean);
  s.risk = UncertaintyRisk::kCvar;
  s.cvar_alpha = 0.5;  // the worst ceil(0.5 * 4) = 2
  std::vector<double> sorted = c;
  std::sort(sorted.rbegin(), sorted.rend());
  w = c;
  EXPECT_DOUBLE_EQ(mppi_risk(s, w), (sorted[0] + sorted[1]) / 2);
  s.cvar_alpha = 0.9;  // ceil(0.4) = 1: the worst
  w = c;
  EXPECT_DOUBLE_EQ(mppi_risk(s, w), sorted[0]);
  std::vector<double> bad = {1.0, std::nan("")};
  EXPECT_EQ(mppi_risk(s, bad), std::numeric_limits<double>::infinity());
  s.risk = UncertaintyRisk::kMean;
  bad = {1.0, std::nan("")};
  EXPECT_EQ(mppi_risk(s, bad), std::numeric_limits<double>::infinity());
}

void expect_refused(const MppiSettings& s, const std::string& field) {
  try {
    s.validate(6);
    ADD_FAILURE() << "accepted; expected an error naming " << field;
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(MppiUncertainty, ImpossibleValuesAreRefused) {
  const MppiSettings ok = [] {
    MppiSettings s;
    s.uncertainty_ea = {0.1};
    s.parameter_samples = 4;
    return s;
  }();
  EXPECT_NO_THROW(ok.validate(6));
  auto with = [&](auto f) {
    MppiSettings s = ok;
    f(s);
    return s;
  };
  expect_refused(with([](MppiSettings& s) { s.uncertainty_ea = {-0.1}; }), "mppi.uncertainty_ea[1]");
  expect_refused(with([](MppiSettings& s) { s.uncertainty_j = {0.1, 0.1, 0.34, 0.1, 0.1, 0.1}; }), "mppi.uncertainty_j[3]");
  expect_refused(with([](MppiSettings& s) { s.uncertainty_f = {0.1, 0.2}; }), "mppi.uncertainty_f.size");
  expect_refused(with([](MppiSettings& s) {
                   s.uncertainty_distribution = UncertaintyDistribution::kUniform;
                   s.uncertainty_ea = {1.0};
                 }),
                 "mppi.uncertainty_ea[1]");
  EXPECT_NO_THROW(with([](MppiSettings& s) {
                    s.uncertainty_distribution = UncertaintyDistribution::kUniform;
                    s.uncertainty_ea = {0.9};
                  }).validate(6));
  expect_refused(with([](MppiSettings& s) { s.uncertainty_ea = {std::nan("")}; }), "mppi.uncertainty_ea[1]");
  expect_refused(with([](MppiSettings& s) { s.parameter_samples = 0; }), "mppi.parameter_samples");
  expect_refused(with([](MppiSettings& s) { s.parameter_samples = 65; }), "mppi.parameter_samples");
  expect_refused(with([](MppiSettings& s) { s.cvar_alpha = 0.0; }), "mppi.cvar_alpha");
  expect_refused(with([](MppiSettings& s) { s.cvar_alpha = 1.0; }), "mppi.cvar_alpha");
  expect_refused(with([](MppiSettings& s) {
                   s.samples = 40'000'000;
                   s.parameter_samples = 64;
                 }),
                 "mppi.parameter_samples");
  expect_refused(with([](MppiSettings& s) { s.uncertainty_ea.clear(); }), "mppi.parameter_samples");  // M > 1, nothing drawn
  // The line effects in the rollouts do not compose with it: refused at construction.
  const UncertaintyProblem p(6);
  MppiSettings fx = ok;
  fx.effects.drive.lag = {0.02};
  try {
    MppiController c(p.model, 0.01, fx, CostSpec::quadratic(p.q));
    ADD_FAILURE() << "mppi+effects with the uncertainty accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("mppi.parameter_samples"), std::string::npos) << e.what();
  }
  EXPECT_THROW(MppiReferenceController(p.model, 0.01, fx, CostSpec::quadratic(p.q)), ConfigError);
}

TEST(MppiUncertainty, ScenarioKeysAreReadAndCheckedWithTheFile) {
  const std::string base = "[mppi]\n";
  MppiSettings s;
  CostSpec c;
  io::read_mppi_config(r2r_test::two_span_scenario(base + "uncertainty_ea = [0.1, 0.2]\nuncertainty_distribution = "
                                                          "\"uniform\"\nparameter_samples = 8\nrisk = \"cvar\"\n"
                                                          "cvar_alpha = 0.8\n",
                                                   "u.toml"),
                       s, c);
  EXPECT_EQ(s.uncertainty_ea, (std::vector<double>{0.1, 0.2}));
  EXPECT_EQ(s.parameter_samples, 8);
  EXPECT_EQ(s.risk, UncertaintyRisk::kCvar);
  EXPECT_EQ(s.uncertainty_distribution, UncertaintyDistribution::kUniform);
  EXPECT_DOUBLE_EQ(s.cvar_alpha, 0.8);
  for (const auto& [text, field] : std::vector<std::pair<std::string, std::string>>{
           {"uncertainty_ea = 0.4\n", "mppi.uncertainty_ea"},
           {"uncertainty_j = -0.1\n", "mppi.uncertainty_j"},
           {"uncertainty_ea = 0.1\nparameter_samples = 0\n", "mppi.parameter_samples"},
           {"uncertainty_ea = 0.1\ncvar_alpha = 1.5\n", "mppi.cvar_alpha"},
           {"risk = \"worst\"\n", "mppi.risk"}}) {
    try {
      MppiSettings t;
      io::read_mppi_config(r2r_test::two_span_scenario(base + text, "u.toml"), t, c);
      ADD_FAILURE() << text << " accepted";
    } catch (const ConfigError& e) {
      const std::string w = e.what();
      EXPECT_NE(w.find(field), std::string::npos) << w;
      EXPECT_NE(w.find("u.toml"), std::string::npos) << w;
    }
  }
}

}  // namespace
}  // namespace r2r
