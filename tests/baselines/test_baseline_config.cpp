// [lmpc], [lmpc_l1] and [pi] sections: values read, overrides, defaults, and errors that name
// the file, line and key.
#include <gtest/gtest.h>

#include <string>

#include "r2r/error.hpp"
#include "r2r/io/baseline_config.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"

namespace {

std::string error_of(const std::string& text, bool pi = false) {
  try {
    if (pi) r2r::io::parse_pi_settings(text, "cfg.toml", 6);
    else r2r::io::parse_lmpc_settings(text, "cfg.toml", 6, r2r::LmpcVariant::kL1);
  } catch (const r2r::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(BaselineConfig, LmpcKeysAndL1Overrides) {
  const std::string text = R"(
[lmpc]
horizon = 12
q_tension = 100.0
q_velocity = [1, 2, 3, 4, 5, 6]
terminal_weight = 2.5
du_max = 0.5
r_scale = 10
u_min = -30
u_max = 40
warm_start = false

[lmpc_l1]
horizon = 7
q_l1 = 250.0
)";
  const auto q = r2r::io::parse_lmpc_settings(text, "cfg.toml", 6, r2r::LmpcVariant::kQuadratic);
  EXPECT_EQ(q.variant, r2r::LmpcVariant::kQuadratic);
  EXPECT_EQ(q.horizon, 12);
  ASSERT_EQ(q.q.size(), 12u);
  EXPECT_EQ(q.q[0], 100.0);
  EXPECT_EQ(q.q[6], 1.0);
  EXPECT_EQ(q.q[11], 6.0);
  EXPECT_EQ(q.terminal_weight, 2.5);
  EXPECT_EQ(q.du_max, std::vector<double>(6, 0.5));
  EXPECT_EQ(q.r_scale, 10.0);
  EXPECT_EQ(q.u_min, std::vector<double>(6, -30.0));
  EXPECT_EQ(q.u_max, std::vector<double>(6, 40.0));
  EXPECT_FALSE(q.warm_start);
  EXPECT_EQ(q.q_l1, 0.0);  // [lmpc_l1] is not read for the quadratic variant (nor [cost]'s q_L1)
  const auto l1 = r2r::io::parse_lmpc_settings(text, "cfg.toml", 6, r2r::LmpcVariant::kL1);
  EXPECT_EQ(l1.variant, r2r::LmpcVariant::kL1);
  EXPECT_EQ(l1.horizon, 7);       // overridden
  EXPECT_EQ(l1.r_scale, 10.0);    // inherited from [lmpc]
  EXPECT_EQ(l1.q_l1, 250.0);
}

TEST(BaselineConfig, DefaultsWithoutSectionsAndTorqueLimitsOff) {
  const auto d = r2r::io::parse_lmpc_settings("", "cfg.toml", 6);
  EXPECT_EQ(d.horizon, 9);
  EXPECT_EQ(d.q, r2r::LmpcSettings::default_q(6));  // [cost]'s defaults: the same Bryson Q
  EXPECT_EQ(d.u_max, std::vector<double>{50.0});
  const auto off = r2r::io::parse_lmpc_settings("[lmpc]\ntorque_limits = false\n", "cfg.toml", 6);
  EXPECT_TRUE(off.u_min.empty());
  EXPECT_TRUE(off.u_max.empty());
  const auto p = r2r::io::parse_pi_settings("[pi]\nkp = 3\nki = [1,2,3,4,5,6]\nanti_windup = \"clamping\"\n", "c", 6);
  EXPECT_EQ(p.kp, std::vector<double>(6, 3.0));
  EXPECT_EQ(p.ki[5], 6.0);
  EXPECT_EQ(p.anti_windup, r2r::AntiWindup::kClamping);
  EXPECT_EQ(p.kv, std::vector<double>{2000.0});  // default kept
}

TEST(BaselineConfig, ErrorsNameFileLineAndKey) {
  std::string e = error_of("[lmpc]\nhorizon = 9\nhorizn = 3\n");
  EXPECT_NE(e.find("cfg.toml:3"), std::string::npos) << e;
  EXPECT_NE(e.find("lmpc.horizn"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
  e = error_of("[lmpc]\nhorizon = 1\n");
  EXPECT_NE(e.find("lmpc.horizon"), std::string::npos) << e;
  e = error_of("[lmpc]\nq_tension = [1, 2]\n");
  EXPECT_NE(e.find("lmpc.q_tension"), std::string::npos) << e;
  e = error_of("[lmpc]\nr_scale = -1\n");
  EXPECT_NE(e.find("lmpc.r_scale"), std::string::npos) << e;
  e = error_of("[lmpc]\nq_l1 = 5\n");  // an [lmpc_l1] key in [lmpc]
  EXPECT_NE(e.find("lmpc.q_l1"), std::string::npos) << e;
  e = error_of("[lmpc]\nu_min = 10\nu_max = 5\n");  // infeasible bounds, found by validate()
  EXPECT_NE(e.find("cfg.toml"), std::string::npos) << e;
  EXPECT_NE(e.find("lmpc.u_min[1]"), std::string::npos) << e;  // 1-based, as the docs say
  EXPECT_NE(e.find("cfg.toml:2:"), std::string::npos) << e;    // the line of u_min
  e = error_of("[lmpc_l1]\nhorizon = \"nine\"\n");
  EXPECT_NE(e.find("lmpc_l1.horizon"), std::string::npos) << e;
  e = error_of("[pi]\nanti_windup = \"none\"\n", true);
  EXPECT_NE(e.find("pi.anti_windup"), std::string::npos) << e;
  e = error_of("[pi]\nkp = -2\n", true);
  EXPECT_NE(e.find("pi.kp"), std::string::npos) << e;
  e = error_of("[pi]\nkp = 1\nkpp = 2\n", true);
  EXPECT_NE(e.find("pi.kpp"), std::string::npos) << e;
  e = error_of("[pi\n", true);
  EXPECT_NE(e.find("cfg.toml:1"), std::string::npos) << e;
}

TEST(BaselineConfig, ShippedScenariosReadWithDefaults) {
  for (const char* name : {"paper-tension-step.toml", "paper-speed-up.toml"}) {
    const auto f = r2r::io::load_scenario(std::string(R2R_SOURCE_DIR) + "/scenarios/" + name);
    const auto l = r2r::io::read_lmpc_settings(f, r2r::LmpcVariant::kL1);
    EXPECT_EQ(l.variant, r2r::LmpcVariant::kL1);
    EXPECT_GE(l.horizon, 2);
    const auto p = r2r::io::read_pi_settings(f);
    EXPECT_FALSE(p.kp.empty());
  }
}

}  // namespace

namespace {

// The one factory (io::make_controller) builds the baselines from the same sections.
TEST(BaselineConfig, FactoryBuildsTheBaselines) {
  const auto f = r2r::io::load_scenario(std::string(R2R_SOURCE_DIR) + "/scenarios/paper-tension-step.toml");
  for (const std::string kind : {"lmpc", "lmpc-l1", "pi"}) {
    const auto c = r2r::io::make_controller(kind, f);
    ASSERT_NE(c, nullptr) << kind;
    EXPECT_EQ(c->name(), kind);
  }
  r2r::io::ControllerOverrides o;
  o.r_scale = 2.0;
  o.horizon = 5;
  const auto c = r2r::io::make_controller("lmpc", f, o);
  auto* l = dynamic_cast<r2r::LmpcController*>(c.get());
  ASSERT_NE(l, nullptr);
  EXPECT_EQ(l->settings().horizon, 5);
  EXPECT_EQ(l->settings().r_scale, 2.0);
  o = {};
  o.r_scale = -1.0;
  EXPECT_THROW(r2r::io::make_controller("lmpc", f, o), r2r::ConfigError);
  o = {};
  o.horizon = 1;
  EXPECT_THROW(r2r::io::make_controller("lmpc-l1", f, o), r2r::ConfigError);
}

}  // namespace
