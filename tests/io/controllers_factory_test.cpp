// The controller factory: one Q for every controller, overrides, unknown kinds.
#include <gtest/gtest.h>

#include "with_flags.hpp"

#include <fstream>
#include <sstream>

#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"

namespace r2r::io {
namespace {

std::string shipped(const char* name) {
  std::ifstream in(std::string(R2R_SOURCE_DIR) + "/scenarios/" + name);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(ControllerFactory, LmpcTakesTheStateWeightsOfCost) {
  // [cost] tension_weight = 3e5, tension_max = 30 -> Q_T = 3e5 / 900; velocity 1 / 0.01^2 = 1e4.
  const ScenarioFile f = parse_scenario(shipped("paper-tension-step.toml"), "ts.toml");
  auto c = make_controller("lmpc", f);
  const auto* lmpc = dynamic_cast<const LmpcController*>(c.get());
  ASSERT_NE(lmpc, nullptr);
  EXPECT_NEAR(lmpc->q_diag()[0], 3e5 / 900.0, 1e-9);
  EXPECT_NEAR(lmpc->q_diag()[6], 1e4, 1e-6);
  // The exact-L1 LMPC gets q_L1 = q_l1_factor (100) * Q_11 from [cost]; its R matches MPPI's eq. (8).
  auto c1 = make_controller("lmpc-l1", f);
  auto m = make_controller("mppi", r2r_test::with_flags(f, {{"samples", "64"}}));
  const auto* lmpc_l1 = dynamic_cast<const LmpcController*>(c1.get());
  const auto* mppi = dynamic_cast<const MppiController*>(m.get());
  ASSERT_NE(lmpc_l1, nullptr);
  ASSERT_NE(mppi, nullptr);
  EXPECT_NEAR(lmpc_l1->q_diag()[0], 3e5 / 900.0, 1e-9);
  EXPECT_NEAR(lmpc->r_diag()[0], mppi->r_diag()[0], 1e-9 * mppi->r_diag()[0]);
}

TEST(ControllerFactory, LmpcOwnWeightsWin) {
  const ScenarioFile f =
      parse_scenario(shipped("paper-tension-step.toml") + "\n[lmpc]\nq_tension = 50.0\nq_velocity = 2.0\n", "ts.toml");
  auto c = make_controller("lmpc", f);
  const auto* lmpc = dynamic_cast<const LmpcController*>(c.get());
  ASSERT_NE(lmpc, nullptr);
  EXPECT_DOUBLE_EQ(lmpc->q_diag()[0], 50.0);
  EXPECT_DOUBLE_EQ(lmpc->q_diag()[6], 2.0);
}

TEST(ControllerFactory, OverridesAndUnknownKind) {
  const ScenarioFile f = parse_scenario(shipped("paper-speed-up.toml"), "su.toml");
  auto c = make_controller("mppi", r2r_test::with_flags(f, {{"samples", "128"}, {"horizon", "5"}, {"iterations", "2"}, {"target_ess", "40"}}));
  const auto* mppi = dynamic_cast<const MppiController*>(c.get());
  ASSERT_NE(mppi, nullptr);
  EXPECT_EQ(mppi->settings().samples, 128);
  EXPECT_EQ(mppi->settings().horizon, 5);  // --horizon 5 = 5 control moves
  EXPECT_EQ(mppi_steps(mppi->settings()), 6);  // Algorithm 1's H = 6
  EXPECT_EQ(mppi->horizon(), 6);
  EXPECT_EQ(mppi->nominal().rows(), 5);
  EXPECT_EQ(mppi->settings().iterations, 2);
  EXPECT_DOUBLE_EQ(mppi->settings().target_ess, 40.0);
  try {
    (void)make_controller("mpc", f);
    FAIL() << "unknown kind accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown controller"), std::string::npos) << e.what();
  }
  // A bad [lmpc] value fails when the scenario loads (every section is validated at load, whichever
  // controller runs), naming file, line and key.
  try {
    (void)parse_scenario(shipped("paper-speed-up.toml") + "\n[lmpc]\nhorizon = 1\n", "bad.toml");
    FAIL() << "bad [lmpc] accepted at load";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.toml:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("lmpc.horizon"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace r2r::io
