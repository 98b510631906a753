// One meaning of `horizon` (issue 17): control moves everywhere (files, flags, MppiSettings,
// LmpcSettings, Python); Algorithm 1's H = moves + 1 comes from mppi_steps() only. These tests fail
// when the + 1 is missing or added twice anywhere on the way from a file or a flag to the plan.
#include <gtest/gtest.h>

#include "with_flags.hpp"
#include <sys/wait.h>

#include <cstdio>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/mppi_config.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "two_span_scenario.hpp"

namespace r2r {
namespace {

io::ScenarioFile scenario(const std::string& extra) { return r2r_test::two_span_scenario(extra, "h.toml"); }

ReferencePoint hold_point(const LineModel& m) {
  const Equilibrium e = m.equilibrium(Eigen::Vector2d(30.0, 20.0), 0.01);
  ReferencePoint p;
  p.v0 = 0.01;
  p.T = e.T;
  p.v = e.v;
  p.u_eq = e.u;
  return p;
}

// Hand count for 8 moves: x_{1|t} (measured) .. x_{9|t}, controls u_{1|t} .. u_{8|t}: 9 points,
// 8 plan rows, for both MPPI implementations and for every horizon tried; the LMPC with the same
// number of moves asks for the same number of reference points.
TEST(Horizon, MppiPlanHasMovesRowsAndMovesPlusOnePoints) {
  const LineModel model(LineParams::paper(2));
  const ReferencePoint p = hold_point(model);
  for (const int moves : {1, 2, 5, 8}) {
    MppiSettings s;
    s.samples = 32;
    s.horizon = moves;
    EXPECT_EQ(mppi_steps(s), moves + 1);
    MppiController fast(model, 0.01, s, CostSpec::quadratic(Eigen::VectorXd::Ones(4)));
    MppiReferenceController oracle(model, 0.01, s, CostSpec::quadratic(Eigen::VectorXd::Ones(4)));
    EXPECT_EQ(fast.horizon(), moves + 1) << moves;
    EXPECT_EQ(oracle.horizon(), moves + 1) << moves;
    EXPECT_EQ(fast.nominal().rows(), moves) << moves;
    EXPECT_EQ(oracle.nominal().rows(), moves) << moves;
    const std::vector<ReferencePoint> window(static_cast<std::size_t>(fast.horizon()), p);
    Eigen::VectorXd x(4);
    x << p.T, p.v;
    x[0] += 1.0;
    fast.reset();
    fast.step({0.0, &x, window});
    EXPECT_EQ(fast.last_diagnostics().controls.rows(), moves) << moves;
    if (moves >= 2) {
      LmpcSettings l;
      l.horizon = moves;
      const LmpcController lmpc(model, 0.01, l);
      EXPECT_EQ(lmpc.horizon(), fast.horizon()) << moves;  // the same moves, the same reference points
    }
  }
  // The default: 8 moves, H = 9 (the paper's).
  EXPECT_EQ(MppiSettings{}.horizon, 8);
  EXPECT_EQ(mppi_steps(MppiSettings{}), 9);
}

// A file without [mppi] horizon gets MppiSettings{}'s moves; the key, the override and the struct
// count the same moves.
TEST(Horizon, FileKeyOverrideAndStructAgree) {
  EXPECT_EQ(io::make_mppi_settings(scenario("")).horizon, MppiSettings{}.horizon);
  EXPECT_EQ(io::make_mppi_settings(scenario("[mppi]\nsamples = 64\n")).horizon, MppiSettings{}.horizon);
  const auto c = io::make_controller("mppi", scenario("[mppi]\nsamples = 64\n"));
  EXPECT_EQ(c->horizon(), mppi_steps(MppiSettings{}));
  EXPECT_EQ(dynamic_cast<const MppiController&>(*c).nominal().rows(), MppiSettings{}.horizon);

  const io::ScenarioFile keyed = scenario("[mppi]\nsamples = 64\nhorizon = 6\n");
  EXPECT_EQ(io::make_mppi_settings(keyed).horizon, 6);
  const MppiSettings by_flag =
      dynamic_cast<const MppiController&>(*io::make_controller("mppi", r2r_test::with_flags(scenario(""), {{"horizon", "6"}}))).settings();
  EXPECT_EQ(by_flag.horizon, 6);
  EXPECT_EQ(io::make_controller("mppi", keyed)->horizon(), 7);
  EXPECT_EQ(io::make_controller("mppi", keyed)->horizon(), io::make_controller("lmpc", scenario("[lmpc]\nhorizon = 6\n"))->horizon());
}

// The rules count moves: the struct takes >= 1 (H >= 2), >= 2 with input_delay; the file key
// keeps its rule (>= 2, as every controller's).
TEST(Horizon, RulesCountMoves) {
  const LineModel model(LineParams::paper(2));
  MppiSettings s;
  s.samples = 16;
  s.horizon = 0;
  EXPECT_THROW(s.validate(2), ConfigError);
  s.horizon = 1;
  EXPECT_NO_THROW(s.validate(2));
  s.input_delay = true;
  try {
    s.validate(2);
    ADD_FAILURE() << "input_delay with one move accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("mppi.horizon"), std::string::npos) << e.what();
  }
  s.horizon = 2;
  EXPECT_NO_THROW(s.validate(2));
  EXPECT_THROW((void)io::make_mppi_settings(scenario("[mppi]\nhorizon = 1\n")), ConfigError);
}

// `r2r bench --horizon 3` runs 3 moves: it prints Algorithm 1's H = 4.
TEST(Horizon, BenchPrintsMovesPlusOne) {
  const std::string cmd = std::string(R2R_CLI_PATH) + " bench -k 16 --horizon 3 -n 2 --steps 2 --warmup 0 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[4096];
  std::size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, got);
  const int st = pclose(p);
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << out;
  EXPECT_NE(out.find("K=16 H=4 N=2"), std::string::npos) << out;
}

}  // namespace
}  // namespace r2r
