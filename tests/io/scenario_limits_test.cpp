// Issue 8 items 4, 5, 7 and the UTF-8 note, issue 9's "every section validated at load": 64-bit
// integers are range-checked (never wrapped), derived quantities that overflow are refused like
// the state would be, sizes and implied memory are bounded up front, inputs are read with a size
// cap, invalid UTF-8 never reaches toml++, every known controller section is checked when the
// scenario loads, and validation is linear in N.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/io/input_file.hpp"
#include "r2r/io/scenario_file.hpp"

namespace {

constexpr const char* kLimitsFile = "lim.toml";

std::string limits_error_of(const std::string& text) {
  try {
    (void)r2r::io::parse_scenario(text, kLimitsFile);
  } catch (const r2r::ConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected r2r::ConfigError, got: " << e.what();
    return "";
  }
  ADD_FAILURE() << "expected r2r::ConfigError for:\n" << text;
  return "";
}

void expect_limits_error(const std::string& text, const std::vector<std::string>& pieces) {
  SCOPED_TRACE(text);
  const std::string msg = limits_error_of(text);
  for (const auto& p : pieces) EXPECT_NE(msg.find(p), std::string::npos) << "missing '" << p << "' in: " << msg;
  EXPECT_EQ(msg.rfind(kLimitsFile, 0), 0u) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos) << "one line: " << msg;
}

//  1 [line]  2 n = 6  3 <line_extra...>  then [simulation] ... [reference] ... <tail>
std::string limits_base(const std::string& line_extra = "", const std::string& tail = "", const std::string& ref = "tension = 30\n") {
  return "[line]\nn = 6\n" + line_extra + "[simulation]\ndt = 0.01\nduration = 3.0\n[plant]\n[reference]\nv0 = 0.01\n" +
         ref + tail;
}

TEST(ScenarioLimits, BaseIsValid) { EXPECT_NO_THROW((void)r2r::io::parse_scenario(limits_base(), kLimitsFile)); }

// ---- 64-bit integers: n = 2^32 + 1 used to run a 1-span line ----------------------------------
TEST(ScenarioLimits, IntegersAbove32BitsAreRangeCheckedNotWrapped) {
  expect_limits_error("[line]\nn = 4294967297\n[reference]\n", {"lim.toml:2:", "line.n", "must be <= 10000", "4294967297"});
  expect_limits_error("[plant]\nsubsteps = 4294967297\n[reference]\n", {"lim.toml:2:", "plant.substeps", "must be <= 10000"});
  for (const char* key : {"samples", "horizon", "iterations", "threads"})
    expect_limits_error(limits_base("", std::string("[mppi]\n") + key + " = 4294967297\n"),
                 {"lim.toml:11:", std::string("mppi.") + key, "must be <="});
  expect_limits_error(limits_base("", "[lmpc]\nhorizon = 4294967298\n"), {"lim.toml:11:", "lmpc.horizon", "must be <= 10000"});
  expect_limits_error(limits_base("", "[lmpc]\nqp_max_iter = 4294967297\n"), {"lim.toml:11:", "lmpc.qp_max_iter", "must be <= 1000000"});
  expect_limits_error(limits_base("", "[lmpc_l1]\nhorizon = 2147483648\n"), {"lim.toml:11:", "lmpc_l1.horizon"});
}

// ---- bounded work -------------------------------------------------------------------------
TEST(ScenarioLimits, SizesAndImpliedMemoryAreRefusedUpFrontWithTheFigure) {
  expect_limits_error("[line]\nn = 1000000000\n[reference]\n", {"line.n", "must be <= 10000"});
  // 300 steps x 10 000 substeps x 6 rollers = 1.8e7 is fine; 3e5 steps x 10 000 x 6 is not.
  expect_limits_error("[simulation]\ndt = 0.01\nduration = 3000\n[plant]\nsubsteps = 10000\n[reference]\n",
               {"lim.toml:5:", "plant.substeps", "plant updates, must be <= 1e+10"});
  // 1e7 steps of N = 6: ~11 GB of trajectory and CSV.
  expect_limits_error("[simulation]\ndt = 0.001\nduration = 10000\n[reference]\n",
               {"lim.toml:3:", "simulation.duration", "MB for its trajectory", "must be <= 4295 MB"});
  // An LMPC horizon of a few thousand needs gigabytes: refused at load, with the figure.
  expect_limits_error(limits_base("", "[lmpc]\nhorizon = 3000\n"), {"lim.toml:11:", "lmpc.horizon", "needs about", "MB"});
  expect_limits_error(limits_base("", "[lmpc_l1]\nhorizon = 2000\n"), {"lim.toml:11:", "lmpc_l1.horizon", "LMPC-L1", "MB"});
  // A horizon the machine can hold is fine.
  EXPECT_NO_THROW((void)r2r::io::parse_scenario(limits_base("", "[lmpc]\nhorizon = 200\n"), kLimitsFile));
}

// Parse + validation CPU time [s] of a line of n spans, each with its own step time (n breakpoints).
double cpu_seconds_to_load(int n) {
  std::string tension = "tension = [";
  for (int i = 0; i < n; ++i)
    tension += (i ? ", " : "") + std::string("{ step_at = ") + std::to_string(0.5 + i * 1e-4) + ", from = 20, to = 30 }";
  tension += "]\n";
  const std::string text = "[line]\nn = " + std::to_string(n) + "\n[simulation]\nduration = 1.0\n[reference]\n" + tension;
  const std::clock_t c0 = std::clock();
  EXPECT_NO_THROW((void)r2r::io::parse_scenario(text, kLimitsFile));
  return static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
}

TEST(ScenarioLimits, ValidationIsLinearInN) {
  // N = 4000 with a distinct step time on every span took seconds (O(N^2): every breakpoint
  // evaluated the whole line, building strings). CPU time, and a ratio, so load does not matter:
  // 4x the spans must cost well under 16x (quadratic).
  const double t1 = std::max(cpu_seconds_to_load(1000), 1e-3);
  const double t4 = cpu_seconds_to_load(4000);
  EXPECT_LT(t4, 2.0) << "N = 4000 took " << t4 << " s of CPU";
  EXPECT_LT(t4 / t1, 9.0) << "N = 1000: " << t1 << " s, N = 4000: " << t4 << " s";
}

// ---- derived quantities ---------------------------------------------------------------------
TEST(ScenarioLimits, DerivedQuantitiesThatOverflowAreRefused) {
  expect_limits_error(limits_base("E = 1e300\nA = 1e300\n"), {"lim.toml:3:", "line.E[1]", "E*A", "must be finite and > 0"});
  expect_limits_error(limits_base("E = 1e-300\nA = 1e-300\n"), {"line.E[1]", "E*A"});  // underflows to 0
  expect_limits_error(limits_base("R = 1e200\nJ = 1e-200\n"), {"line.R[1]", "R/J"});
  expect_limits_error(limits_base("f = 1e308\nJ = 1e-10\n"), {"line.f[1]", "f/J"});
  // v0 near 1e308: the equilibrium speeds are not physical.
  expect_limits_error(limits_base("", "", "tension = 30\n").replace(limits_base().find("v0 = 0.01"), 9, "v0 = 1e307"),
               {"lim.toml:8:", "reference.v0", "must be < 1000 m/s"});
  // A set-point just below E*A = 2400 N gives ~1e7 m/s: rejected like [initial] would be.
  expect_limits_error(limits_base("", "", "tension = 2399.999998\n"), {"lim.toml:9:", "reference.tension[1]", "equilibrium speed v1",
                                                          "too close to E*A"});
  // Speeds fine but the friction torque f v / R overflows.
  expect_limits_error(limits_base("f = 1e306\nR = 1e-5\n"), {"reference.tension[1]", "equilibrium torque"});
}

TEST(ScenarioLimits, EquilibriumTorquesOutsideTheTorqueLimitsAreWarned) {
  // Roller 6 holds f v_6 / R + R T_6 = 10 * 0.06 / 0.04 + 0.04 * 2000 = 95 N m at equilibrium
  // (v = 2400 / (2400 - 2000) * 0.01 = 0.06 m/s), beyond the default +/-50 N m; rollers 1-5 hold 15 N m.
  const auto f = r2r::io::parse_scenario(limits_base("", "", "tension = 2000\n"), kLimitsFile);
  // One default for every controller (the [controller] torque limits, +/-50 N m): MPPI too.
  for (const char* kind : {"pi", "lmpc", "lmpc-l1", "mppi"}) {
    const auto w = r2r::io::reference_torque_warnings(kind, f);
    ASSERT_EQ(w.size(), 1u) << kind;
    EXPECT_NE(w[0].find("roller 6"), std::string::npos) << w[0];
    EXPECT_NE(w[0].find("is 95 N m, outside"), std::string::npos) << w[0];
  }
  const auto off = r2r::io::parse_scenario(limits_base("", "[controller]\ntorque_limits = false\n", "tension = 2000\n"), kLimitsFile);
  for (const char* kind : {"pi", "lmpc", "lmpc-l1", "mppi"}) EXPECT_TRUE(r2r::io::reference_torque_warnings(kind, off).empty()) << kind;
  EXPECT_TRUE(r2r::io::reference_torque_warnings("pi", r2r::io::parse_scenario(limits_base(), kLimitsFile)).empty());
}

TEST(ScenarioLimits, BrysonWeightsThatOverflowNameTheKey) {
  expect_limits_error(limits_base("", "[cost]\ntension_max = 1e-200\n"), {"lim.toml:11:", "cost.tension_max", "must be finite"});
}

// ---- every known section validated at load (issue 9) -----------------------------------------
TEST(ScenarioLimits, EveryControllerSectionIsValidatedAtLoad) {
  expect_limits_error(limits_base("", "[mppi]\nsampels = 10\n"), {"lim.toml:11:", "mppi.sampels", "unknown key"});
  expect_limits_error(limits_base("", "[cost]\nq_tensoin = 1\n"), {"lim.toml:11:", "cost.q_tensoin", "unknown key"});
  expect_limits_error(limits_base("", "[lmpc]\nhorizn = 9\n"), {"lim.toml:11:", "lmpc.horizn", "unknown key"});
  expect_limits_error(limits_base("", "[lmpc_l1]\nq_l2 = 9\n"), {"lim.toml:11:", "lmpc_l1.q_l2", "unknown key"});
  expect_limits_error(limits_base("", "[pi]\nkq = 1\n"), {"lim.toml:11:", "pi.kq", "unknown key"});
  expect_limits_error(limits_base("", "[paper]\nanything = 1\n"), {"lim.toml:11:", "paper.anything", "unknown key"});
  // Rules too, not only names; and core rules get the file and line (1-based indices).
  expect_limits_error(limits_base("", "[mppi]\nlambda = -1\n"), {"lim.toml:11:", "mppi.lambda", "must be > 0"});
  expect_limits_error(limits_base("", "[pi]\nkp = [1, 1, -1, 1, 1, 1]\n"), {"lim.toml:11:", "pi.kp", "entry 3", ">= 0"});
  expect_limits_error(limits_base("", "[lmpc]\nu_min = [0, 0, 60, 0, 0, 0]\nu_max = 50\n"), {"lim.toml:", "lmpc.u_min[3]"});
  // An empty [paper] is still accepted (reserved).
  EXPECT_NO_THROW((void)r2r::io::parse_scenario(limits_base("", "[paper]\n"), kLimitsFile));
}

// ---- bounded, valid input text ------------------------------------------------------------
TEST(ScenarioLimits, InvalidUtf8IsRejectedBeforeParsing) {
  for (const std::string& bad : {std::string("\xC0\xAF"), std::string("\xED\xA0\x80"), std::string("\xF4\x90\x80\x80"),
                                std::string("\xE2\x82"), std::string("\xFF")}) {
    SCOPED_TRACE(bad.size());
    const std::string msg = limits_error_of(limits_base() + "# comment " + bad + "\n");
    EXPECT_NE(msg.find("lim.toml:10:11:"), std::string::npos) << msg;
    EXPECT_NE(msg.find("UTF-8"), std::string::npos) << msg;
  }
  EXPECT_NO_THROW((void)r2r::io::parse_scenario("description = \"web \xC2\xB5m \xE2\x82\xAC \xF0\x9F\x99\x82\"\n" + limits_base(), kLimitsFile));
  EXPECT_NE(limits_error_of(limits_base() + std::string("# a\0b\n", 6)).find("NUL"), std::string::npos);
}

TEST(ScenarioLimits, Utf8ValidatorAgreesWithTheDefinition) {
  using r2r::io::find_invalid_utf8;
  EXPECT_FALSE(find_invalid_utf8("plain ascii\n"));
  EXPECT_FALSE(find_invalid_utf8("\xF0\x90\x80\x80 \xF4\x8F\xBF\xBF \xEF\xBF\xBF \xE0\xA0\x80"));  // edges of the ranges
  const auto e = find_invalid_utf8("ab\ncd\xE0\x9F\x80");  // overlong 3-byte form
  ASSERT_TRUE(e);
  EXPECT_EQ(e->line, 2u);
  EXPECT_EQ(e->column, 3u);
}

TEST(ScenarioLimits, QuotedUserTextIsEscapedAndCut) {
  // A 5000-character string with control characters, and a key with an escape in it.
  const std::string junk = std::string(2500, 'a') + "\\n\\u001b[31m" + std::string(2500, 'b');
  std::string msg;
  msg = limits_error_of(limits_base().replace(limits_base().find("[plant]\n"), 8, "[plant]\nintegrator = \"" + junk + "\"\n"));
  EXPECT_NE(msg.find("plant.integrator"), std::string::npos) << msg;
  EXPECT_LT(msg.size(), 400u) << msg;
  EXPECT_EQ(msg.find('\x1b'), std::string::npos) << "raw escape character in: " << msg;
  EXPECT_NE(msg.find("..."), std::string::npos) << msg;
  msg = limits_error_of(limits_base() + "\"key\\u0007bell\" = 1\n");
  EXPECT_EQ(msg.find('\x07'), std::string::npos) << msg;
  EXPECT_NE(msg.find("\\x07"), std::string::npos) << msg;
  EXPECT_NE(msg.find("unknown key"), std::string::npos) << msg;
}

TEST(ScenarioLimits, InputFilesAreReadWithASizeCap) {
  const auto t0 = std::chrono::steady_clock::now();
  try {
    (void)r2r::io::load_scenario("/dev/zero");
    ADD_FAILURE() << "/dev/zero was accepted";
  } catch (const r2r::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("larger than the limit"), std::string::npos) << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);
  EXPECT_THROW((void)r2r::io::read_input_file("/dev/zero", 1000, "test file"), r2r::ConfigError);
  try {
    (void)r2r::io::read_torque_csv("/dev/zero", 6);
    ADD_FAILURE() << "/dev/zero accepted as a torque CSV";
  } catch (const r2r::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("larger than the limit"), std::string::npos) << e.what();
  }
}

}  // namespace
