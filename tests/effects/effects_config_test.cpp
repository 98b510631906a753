// [effects], [quality] and [estimator] in scenario files: parsed values, bad input naming
// file:line, key and rule, and every new scenario running with every controller kind.
#include <gtest/gtest.h>

#include "with_flags.hpp"

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/estimator.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/estimator_config.hpp"
#include "r2r/io/quality_config.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"

namespace {

const std::string kHead = "[reference]\nv0 = 0.01\ntension = 30.0\n";  // lines 1-3

std::string error_of(const std::string& text) {
  try {
    const auto f = r2r::io::parse_scenario(text, "fx.toml");
    (void)r2r::io::read_quality_settings(f);
    (void)r2r::io::read_estimator_settings(f);
  } catch (const r2r::ConfigError& e) {
    return e.what();
  }
  return "";
}

void expect_error(const std::string& body, const std::vector<std::string>& pieces) {
  const std::string msg = error_of(kHead + body);
  ASSERT_FALSE(msg.empty()) << "no error for:\n" << body;
  EXPECT_EQ(msg.rfind("fx.toml", 0), 0u) << msg;
  for (const auto& p : pieces) EXPECT_NE(msg.find(p), std::string::npos) << "missing '" << p << "' in: " << msg;
}

TEST(EffectsConfig, ReadsEverySection) {
  const auto f = r2r::io::parse_scenario(kHead +
                                             "[effects.slack]\n"
                                             "[effects.drive]\nrate_limit = 10.0\nlag = [0.01, 0.02, 0, 0, 0, 0]\ndelay = true\n"
                                             "[effects.measurement]\ntension_sigma = 0.2\nencoder_counts = 4096\n"
                                             "[effects.rewind]\nthickness = 1e-4\nradius = 0.05\n"
                                             "[effects.backlash]\nrollers = [2, 3]\ngap = 0.01\n"
                                             "[quality]\ncriterion = \"limits\"\nt_min = 5\nt_max = 50\nweight = 10\n"
                                             "[estimator]\ndisturbance_sigma = 0.1\n",
                                         "fx.toml");
  const r2r::LineEffects& fx = f.scenario.plant.effects;
  EXPECT_TRUE(fx.slack.enabled);
  EXPECT_EQ(fx.drive.rate_limit.size(), 6u);
  EXPECT_DOUBLE_EQ(fx.drive.lag[1], 0.02);
  EXPECT_TRUE(fx.drive.delay);
  EXPECT_DOUBLE_EQ(fx.measurement.encoder_counts[5], 4096.0);
  EXPECT_TRUE(fx.rewind.enabled);
  EXPECT_DOUBLE_EQ(fx.rewind.radius, 0.05);
  EXPECT_EQ(fx.backlash.rollers, (std::vector<int>{2, 3}));
  const r2r::QualitySettings q = r2r::io::read_quality_settings(f);
  EXPECT_EQ(q.criterion, r2r::Criterion::kLimits);
  EXPECT_DOUBLE_EQ(q.t_max, 50.0);
  const r2r::EstimatorSettings es = r2r::io::read_estimator_settings(f);
  EXPECT_DOUBLE_EQ(es.disturbance_sigma, 0.1);
  EXPECT_DOUBLE_EQ(es.tension_sigma[0], 0.2);  // from the load cells' datasheet sigma
  // The paper scenarios have no effects.
  const auto paper = r2r::io::load_scenario(std::string(R2R_SOURCE_DIR) + "/scenarios/paper-tension-step.toml");
  EXPECT_FALSE(paper.scenario.plant.effects.any());
}

TEST(EffectsConfig, BadInputNamesFileLineKeyAndRule) {
  expect_error("[effects.drive]\nlag = -0.1\n", {"fx.toml:5", "effects.drive.lag", ">= 0"});
  expect_error("[effects.drive]\nlag = [0.1, 0.2]\n", {"fx.toml:5", "effects.drive.lag", "6 entries"});
  expect_error("[effects.drive]\nlagg = 0.1\n", {"fx.toml:5", "lagg", "unknown"});
  expect_error("[effects.measurement]\nencoder_counts = 8\n", {"fx.toml:5", "effects.measurement.encoder_counts", ">= 16"});
  expect_error("[effects.rewind]\ncore_radius = 0.05\nradius = 0.04\n", {"fx.toml:6", "effects.rewind.radius", ">= core_radius"});
  expect_error("[effects.rewind]\nthickness = 0\n", {"fx.toml:5", "effects.rewind.thickness", "> 0"});
  expect_error("[effects.backlash]\nrollers = [7]\n", {"fx.toml:5", "effects.backlash.rollers", "1..N"});
  expect_error("[effects.backlash]\ngap = 0.1\n", {"effects.backlash.rollers", "required"});
  expect_error("[effects.backlash]\nrollers = [1]\nmotor_fraction = 1.5\n", {"fx.toml:6", "effects.backlash.motor_fraction", "(0, 1)"});
  expect_error("[effects.slack]\nenabled = 1\n", {"fx.toml:5", "effects.slack.enabled"});
  expect_error("[effects]\nfoo = 1\n", {"fx.toml:5", "effects.foo", "unknown"});
  expect_error("[quality]\ncriterion = \"median\"\n", {"fx.toml:5", "quality.criterion"});
  expect_error("[quality]\nt_min = 10\nt_max = 5\n", {"fx.toml:6", "quality.t_max", "> t_min"});
  expect_error("[quality]\np = 40\n", {"fx.toml:5", "quality.p", "<= 32"});
  expect_error("[estimator]\ndisturbance_sigma = 0\n", {"fx.toml:5", "estimator.disturbance_sigma", "> 0"});
  expect_error("[estimator]\nbogus = 0\n", {"fx.toml:5", "estimator.bogus", "unknown"});
  expect_error("[quality]\ncriterion = \"band\"\nlmpc_exact = true\n", {"fx.toml:6", "quality.lmpc_exact", "\"limits\" or \"max\""});
  expect_error("[quality]\ncriterion = \"max\"\nlmpc_exact = 1\n", {"fx.toml:6", "quality.lmpc_exact"});
}

// "+drive" kinds hand [effects.drive]'s rate limit and delay to lmpc, lmpc-l1 and mppi; [quality]
// lmpc_exact hands the criterion's exact form to the LMPCs. Refusals name the kind and the rule.
TEST(EffectsConfig, DriveKindsAndExactCriterionReachTheControllers) {
  const auto f = r2r::io::parse_scenario(kHead + "[effects.drive]\nrate_limit = [10, 10, 10, 10, 10, 0]\ndelay = true\n"
                                                 "[quality]\ncriterion = \"limits\"\nt_min = 19\nt_max = 45\nlmpc_exact = true\n",
                                         "fx.toml");
  for (const char* kind : {"lmpc+drive", "lmpc-l1+drive"}) {
    auto c = r2r::io::make_controller(kind, f);
    const auto* l = dynamic_cast<const r2r::LmpcController*>(c.get());
    ASSERT_NE(l, nullptr) << kind;
    EXPECT_EQ(l->settings().rate_limit, (std::vector<double>{10, 10, 10, 10, 10, 1e30}));
    EXPECT_TRUE(l->settings().input_delay);
    EXPECT_GT(l->settings().limit_weight, 0.0);
    EXPECT_DOUBLE_EQ(l->settings().t_max, 45.0);
  }
  auto m = r2r::io::make_controller("mppi+drive", r2r_test::with_flags(f, {{"samples", "64"}}));
  const auto* mp = dynamic_cast<const r2r::MppiController*>(m.get());
  ASSERT_NE(mp, nullptr);
  EXPECT_TRUE(mp->settings().input_delay);
  EXPECT_EQ(mp->settings().rate_limit.size(), 6u);
  auto plain = r2r::io::make_controller("lmpc", f);
  EXPECT_TRUE(dynamic_cast<const r2r::LmpcController*>(plain.get())->settings().rate_limit.empty());
  auto err = [&](const std::string& kind, const r2r::io::ScenarioFile& file) -> std::string {
    try {
      (void)r2r::io::make_controller(kind, file);
    } catch (const r2r::ConfigError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(err("pi+drive", f).find("'+drive' needs lmpc, lmpc-l1 or mppi"), std::string::npos);
  const auto none = r2r::io::parse_scenario(kHead, "fx.toml");
  EXPECT_NE(err("lmpc+drive", none).find("no [effects.drive] rate_limit or delay"), std::string::npos);
}

// `r2r run` on each new scenario works for every controller: each builds from the file and runs
// (shortened to 5 steps, MPPI with few samples) with finite torques.
TEST(EffectsConfig, EveryNewScenarioRunsWithEveryController) {
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(std::string(R2R_SOURCE_DIR) + "/scenarios")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("real-", 0) != 0 && name.rfind("criterion-", 0) != 0) continue;
    ++files;
    r2r::io::ScenarioFile f = r2r::io::load_scenario(e.path().string());
    f.scenario.duration = 5 * f.scenario.dt;
    f.scenario.event_time = 0.0;
    f = r2r_test::with_flags(f, {{"samples", "64"}});
    std::vector<std::string> kinds = {"pi", "ff", "lmpc", "lmpc-l1", "mppi", "lmpc+kf", "lmpc-l1+kf", "mppi+kf", "pi+kf"};
    if (f.scenario.plant.effects.drive.enabled())
      for (const char* k : {"lmpc+drive", "lmpc-l1+drive", "mppi+drive", "lmpc+drive+kf"}) kinds.push_back(k);
    for (const std::string& kind : kinds) {
      auto c = r2r::io::make_controller(kind, f);
      const r2r::Trajectory tr = r2r::run_closed_loop(f.scenario, *c);
      ASSERT_EQ(tr.steps(), 5) << name << " " << kind;
      EXPECT_TRUE(tr.u.allFinite()) << name << " " << kind;
    }
  }
  EXPECT_GE(files, 9);
}

}  // namespace
