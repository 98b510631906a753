// [mppi] and [cost] sections of a scenario file -> MppiSettings / CostSpec.
#include <gtest/gtest.h>

#include <string>

#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/mppi_config.hpp"
#include "r2r/io/scenario_file.hpp"
#include "two_span_scenario.hpp"

namespace r2r::io {
namespace {

void read(const std::string& extra, MppiSettings& s, CostSpec& c) {
  const ScenarioFile f = r2r_test::two_span_scenario(extra, "test.toml");
  read_mppi_config(f, s, c);
}

// The run seed (`r2r run --seed S`, a study's seed) keys the sampling unless the file fixes [mppi]
// seed; without a run seed the file's or MppiSettings' own seed is used.
TEST(MppiConfig, TheRunSeedKeysTheSamplingUnlessTheFileGivesASeed) {
  const ScenarioFile plain = r2r_test::two_span_scenario("", "plain.toml");
  const ScenarioFile fixed = r2r_test::two_span_scenario("[mppi]\nseed = 9\n", "fixed.toml");
  EXPECT_EQ(make_mppi_settings(plain).seed, MppiSettings{}.seed);
  EXPECT_EQ(make_mppi_settings(with_run_seed(plain, 3)).seed, 3 * 0x9E3779B97F4A7C15ull + 1);
  EXPECT_EQ(make_mppi_settings(fixed).seed, 9u);
  EXPECT_EQ(make_mppi_settings(with_run_seed(fixed, 3)).seed, 9u);
}

TEST(MppiConfig, ReadsEveryKey) {
  MppiSettings s;
  CostSpec c;
  read(R"(
[mppi]
samples = 500
horizon = 5
lambda = 2.0
nu = 1.5
iterations = 2
seed = 9
threads = 2
cost_integration = "literal"
control_cost = "absolute"
fill = "zero"
u_min = -10
u_max = [10, 12]
target_ess = 50
exploration_std = [1.0, 2.0]
r_follows_temperature = true
collapse_ess = 2.5
collapse_steps = 7
collapse_target_ess = 40
normals = "icdf16"
[cost]
tension_max = 10
tension_weight = 100
velocity_max = 0.1
velocity_weight = 1
l1 = true
q_l1_factor = 3
band = 0.5
band_weight = 7
t_min = 5
t_max = 60
limits_weight = 1e5
terminal_weight = 2
)", s, c);
  EXPECT_EQ(s.samples, 500);
  EXPECT_EQ(s.horizon, 5);  // horizon = 5 control moves
  EXPECT_EQ(mppi_steps(s), 6);  // Algorithm 1's H = 6 (docs/mppi.md)
  EXPECT_EQ(s.lambda, 2.0);
  EXPECT_EQ(s.nu, 1.5);
  EXPECT_EQ(s.iterations, 2);
  EXPECT_EQ(s.seed, 9u);
  EXPECT_EQ(s.threads, 2);
  EXPECT_EQ(s.cost_integration, CostIntegration::kLiteral);
  EXPECT_EQ(s.control_cost, ControlCostReference::kAbsolute);
  EXPECT_EQ(s.fill, FillRule::kZero);
  EXPECT_EQ(s.u_min, (std::vector<double>{-10, -10}));
  EXPECT_EQ(s.u_max, (std::vector<double>{10, 12}));
  EXPECT_EQ(s.target_ess, 50.0);
  EXPECT_EQ(s.exploration_std, (std::vector<double>{1.0, 2.0}));
  EXPECT_TRUE(s.r_follows_temperature);
  EXPECT_EQ(s.collapse_ess, 2.5);
  EXPECT_EQ(s.collapse_steps, 7);
  EXPECT_EQ(s.collapse_target_ess, 40.0);
  EXPECT_EQ(s.normals, NormalTransform::kIcdf16);
  ASSERT_EQ(c.stage.size(), 4u);  // quadratic, l1, band, limits
  const auto* q = dynamic_cast<const QuadraticTracking*>(c.stage[0].term.get());
  ASSERT_NE(q, nullptr);
  EXPECT_DOUBLE_EQ(q->q()[0], 100.0 / 100.0);  // Bryson: 100 / 10^2
  EXPECT_DOUBLE_EQ(q->q()[3], 1.0 / 0.01);     // 1 / 0.1^2
  EXPECT_DOUBLE_EQ(c.stage[1].weight, 3.0);    // 3 * Q_11
  EXPECT_EQ(c.stage[2].term->name(), "band");
  EXPECT_DOUBLE_EQ(c.stage[2].weight, 7.0);
  EXPECT_EQ(c.stage[3].term->name(), "limits");
  EXPECT_DOUBLE_EQ(c.stage[3].weight, 1e5);
  EXPECT_DOUBLE_EQ(c.terminal_weight, 2.0);
}

TEST(MppiConfig, DefaultsAndErrors) {
  MppiSettings s;
  CostSpec c;
  read("", s, c);
  EXPECT_EQ(s.samples, 30000);
  EXPECT_FALSE(s.r_follows_temperature);  // the paper rows: R stays at lambda
  EXPECT_EQ(s.on_collapse, CollapseRemedy::kNone);
  EXPECT_EQ(s.normals, NormalTransform::kBoxMuller);  // the paper rows' stream
  ASSERT_EQ(c.stage.size(), 1u);
  const auto* q = dynamic_cast<const QuadraticTracking*>(c.stage[0].term.get());
  ASSERT_NE(q, nullptr);
  EXPECT_NEAR(q->q()[0], 3e5 / 900.0, 1e-9);
  EXPECT_NEAR(q->q()[2], 1e4, 1e-6);
  auto expect_error = [](const std::string& extra, const std::string& what) {
    MppiSettings s2;
    CostSpec c2;
    try {
      read(extra, s2, c2);
      ADD_FAILURE() << "no error for " << extra;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_error("[mppi]\nsamples = 0\n", "mppi.samples");
  expect_error("[mppi]\nsampels = 10\n", "sampels");
  expect_error("[mppi]\nfill = \"last\"\n", "mppi.fill");
  expect_error("[controller]\ntorque_limits = false\n[mppi]\nu_min = 1\n", "mppi.u_max");
  expect_error("[mppi]\nu_min = 1\nu_max = 0\n", "u_max");
  expect_error("[mppi]\nr_follows_temperature = true\n", "mppi.r_follows_temperature");  // needs target_ess
  expect_error("[mppi]\nr_follows_temperature = 1\n", "r_follows_temperature");
  expect_error("[mppi]\non_collapse = \"retry\"\n", "on_collapse");
  expect_error("[mppi]\nnormals = \"ziggurat\"\n", "mppi.normals");
  expect_error("[mppi]\non_collapse = \"ess_temperature\"\ntarget_ess = 10\n", "mppi.on_collapse");
  expect_error("[mppi]\ncollapse_ess = 0.5\n", "mppi.collapse_ess");
  expect_error("[cost]\ntension_max = -1\n", "cost.tension_max");
  expect_error("[cost]\nfoo = 1\n", "foo");
}

}  // namespace
}  // namespace r2r::io
