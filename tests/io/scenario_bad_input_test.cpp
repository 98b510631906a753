// Bad-input corpus for scenario files (issue 2, "Bad input"): every malformed or inconsistent
// scenario gets one r2r::ConfigError whose message names the file, the line where it is known,
// the key and the rule. Each case is a small TOML text parsed with r2r::io::parse_scenario; the
// expected substrings are read off the text (line numbers counted by hand from the raw strings).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "r2r/error.hpp"
#include "r2r/io/scenario_file.hpp"

namespace {

constexpr const char* kFile = "bad.toml";

// Returns the ConfigError message (or records a failure if parsing succeeded / threw something else).
std::string error_of(const std::string& text, const std::string& name = kFile) {
  try {
    (void)r2r::io::parse_scenario(text, name);
  } catch (const r2r::ConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected r2r::ConfigError, got another exception: " << e.what();
    return "";
  }
  ADD_FAILURE() << "expected r2r::ConfigError for:\n" << text;
  return "";
}

// Asserts the message contains every piece (file, "file:line:", key, rule).
void expect_error(const std::string& text, const std::vector<std::string>& pieces) {
  const std::string msg = error_of(text);
  for (const auto& p : pieces) EXPECT_NE(msg.find(p), std::string::npos) << "missing '" << p << "' in: " << msg;
  // Every message starts with the file name.
  EXPECT_EQ(msg.rfind(kFile, 0), 0u) << msg;
}

// A valid scenario; line numbers of each key are fixed (1-based):
//  1 [line]            5 duration = 3.0     9 tension = 30
//  2 n = 6             6 [plant]
//  3 [simulation]      7 [reference]
//  4 dt = 0.01         8 v0 = 0.01
std::string base(const std::string& line_extra = "", const std::string& sim_extra = "",
                 const std::string& plant_extra = "", const std::string& ref_extra = "") {
  return "[line]\nn = 6\n" + line_extra + "[simulation]\ndt = 0.01\nduration = 3.0\n" + sim_extra +
         "[plant]\n" + plant_extra + "[reference]\nv0 = 0.01\ntension = 30\n" + ref_extra;
}

TEST(ScenarioBadInput, BaseIsValid) {
  // Guard for the corpus: the unmodified base parses, so every failure below is due to the edit.
  EXPECT_NO_THROW((void)r2r::io::parse_scenario(base(), kFile));
}

TEST(ScenarioBadInput, TomlSyntaxError) {
  // Unterminated table header on line 3.
  expect_error("[line]\nn = 6\n[simulation\ndt = 0.01\n", {"bad.toml:3:", "TOML syntax error"});
  // Missing value on line 2.
  expect_error("[line]\nn =\n", {"bad.toml:2:", "TOML syntax error"});
  // A duplicated key is a syntax error in TOML (line 3).
  expect_error("[line]\nn = 6\nn = 5\n", {"bad.toml:3:", "TOML syntax error"});
}

TEST(ScenarioBadInput, UnknownKeyTopLevel) {
  expect_error("colour = \"red\"\n" + base(), {"bad.toml:1:", "colour", "unknown key"});
  // An unknown section is an unknown key too (line 10 after the 9-line base).
  expect_error(base() + "[simulaton]\ndt = 0.02\n", {"bad.toml:10:", "simulaton", "unknown key"});
}

TEST(ScenarioBadInput, UnknownKeyInLine) {
  expect_error(base("Jj = 1.0\n"), {"bad.toml:3:", "line.Jj", "unknown key"});
}

TEST(ScenarioBadInput, UnknownKeyInSimulation) {
  expect_error(base("", "dtt = 0.01\n"), {"bad.toml:6:", "simulation.dtt", "unknown key"});
}

TEST(ScenarioBadInput, UnknownKeyInPlant) {
  expect_error(base("", "", "integrater = \"rk4\"\n"), {"bad.toml:7:", "plant.integrater", "unknown key"});
}

TEST(ScenarioBadInput, UnknownKeyInPlantLine) {
  // [plant.line] after the base: header on line 10, the key on line 11.
  expect_error(base() + "[plant.line]\nJJ = 1.0\n", {"bad.toml:11:", "plant.line.JJ", "unknown key"});
}

TEST(ScenarioBadInput, UnknownKeyInReference) {
  expect_error(base("", "", "", "v00 = 0.02\n"), {"bad.toml:10:", "reference.v00", "unknown key"});
}

TEST(ScenarioBadInput, UnknownKeyInScheduleTable) {
  const std::string text =
      "[reference]\n"
      "v0 = { step_at = 0.5, from = 0.01, to = 0.1, too = 3 }\n"
      "tension = 30\n";
  expect_error(text, {"bad.toml:2:", "reference.v0.too", "unknown key"});
  const std::string text2 =
      "[reference]\n"
      "v0 = 0.01\n"
      "tension = [30, 30, { times = [0, 1], values = [30, 40], value = 2 }, 30, 30, 30]\n";
  expect_error(text2, {"bad.toml:3:", "reference.tension.value", "unknown key"});
}

TEST(ScenarioBadInput, UnknownKeyInInitial) {
  expect_error(base() + "[initial]\nstate = \"equilibrium\"\nTT = 1\n", {"bad.toml:12:", "initial.TT", "unknown key"});
}

TEST(ScenarioBadInput, WrongTypeStringForNumber) {
  // dt on line 4 of the base; replace its value by a string.
  std::string text = base();
  text.replace(text.find("dt = 0.01"), 9, "dt = \"0.01\"");
  expect_error(text, {"bad.toml:4:", "simulation.dt", "must be a number", "a string"});
  // A per-span key given as a string.
  expect_error(base("L = \"one metre\"\n"), {"bad.toml:3:", "line.L", "must be a number", "a string"});
  // A string inside an array.
  expect_error(base("R = [0.04, 0.04, \"x\", 0.04, 0.04, 0.04]\n"),
               {"bad.toml:3:", "line.R", "entry 3", "must be a number", "a string"});
  // A string as a tension set-point.
  std::string t2 = base();
  t2.replace(t2.find("tension = 30"), 12, "tension = \"30\"");
  expect_error(t2, {"bad.toml:9:", "reference.tension", "must be a number or a schedule table"});
}

TEST(ScenarioBadInput, WrongTypeTableForNumber) {
  expect_error(base("J = { value = 0.95 }\n"), {"bad.toml:3:", "line.J", "a table"});
  std::string text = base();
  text.replace(text.find("duration = 3.0"), 14, "duration = { s = 3 }");
  expect_error(text, {"bad.toml:5:", "simulation.duration", "must be a number", "a table"});
  // A float where an integer is required.
  std::string t3 = base();
  t3.replace(t3.find("n = 6"), 5, "n = 6.0");
  expect_error(t3, {"bad.toml:2:", "line.n", "must be an integer"});
  // A section given as a number.
  expect_error("simulation = 3\n[reference]\nv0 = 0.01\ntension = 30\n",
               {"bad.toml:1:", "simulation", "must be a table"});
  // Every settings section read through the one section reader, [cost], [mppi] and [controller]
  // included (they were ignored when not a table).
  for (const char* section : {"controller", "cost", "mppi", "lmpc", "lmpc_l1", "pi", "quality", "estimator"})
    expect_error(std::string(section) + " = 3\n" + base(), {"bad.toml:1:", section, "must be a table (got an integer)"});
}

TEST(ScenarioBadInput, WrongArrayLength) {
  // Per-span array of 5 for N = 6.
  expect_error(base("J = [0.95, 0.95, 0.95, 0.95, 0.95]\n"), {"bad.toml:3:", "line.J", "must have 6 entries", "got 5"});
  expect_error(base("E = [1e8, 1e8, 1e8, 1e8, 1e8, 1e8, 1e8]\n"), {"bad.toml:3:", "line.E", "must have 6 entries", "got 7"});
  std::string text = base();
  text.replace(text.find("tension = 30"), 12, "tension = [30, 30, 30, 30, 30]");
  expect_error(text, {"bad.toml:9:", "reference.tension", "must have 6 entries", "got 5"});
}

TEST(ScenarioBadInput, NonPositiveMassLengthInertia) {
  // J, L, R, E, A must be > 0: zero and negative both rejected, scalar and array entry.
  for (const char* key : {"J", "L", "R", "E", "A"}) {
    SCOPED_TRACE(key);
    const std::string k = key;
    expect_error(base(k + " = 0\n"), {"bad.toml:3:", "line." + k, "must be > 0", "got 0"});
    expect_error(base(k + " = -1.5\n"), {"bad.toml:3:", "line." + k, "must be > 0", "got -1.5"});
    expect_error(base(k + " = [1, 1, 1, 1, -2, 1]\n"), {"bad.toml:3:", "line." + k, "entry 5", "must be > 0", "got -2"});
  }
  expect_error(base("EA = 0\n"), {"bad.toml:3:", "line.EA", "must be > 0"});
  // Also in [plant.line] (the mismatched plant), line 11.
  expect_error(base() + "[plant.line]\nJ = -0.95\n", {"bad.toml:11:", "plant.line.J", "must be > 0"});
  // Non-finite values.
  expect_error(base("L = inf\n"), {"bad.toml:3:", "line.L", "must be finite"});
  expect_error(base("R = nan\n"), {"bad.toml:3:", "line.R", "must be finite"});
}

TEST(ScenarioBadInput, NegativeNoiseAndFriction) {
  expect_error(base("b = -0.01\n"), {"bad.toml:3:", "line.b", "must be >= 0", "got -0.01"});
  expect_error(base("b = [0.01, 0.01, 0.01, 0.01, 0.01, -1]\n"), {"bad.toml:3:", "line.b", "entry 6", "must be >= 0"});
  expect_error(base("f = -10\n"), {"bad.toml:3:", "line.f", "must be >= 0"});
}

TEST(ScenarioBadInput, DtNotPositive) {
  for (const char* v : {"0", "-0.01", "0.0"}) {
    SCOPED_TRACE(v);
    std::string text = base();
    text.replace(text.find("dt = 0.01"), 9, std::string("dt = ") + v);
    expect_error(text, {"bad.toml:4:", "simulation.dt", "must be > 0"});
  }
}

TEST(ScenarioBadInput, DurationShorterThanDt) {
  std::string text = base();
  text.replace(text.find("duration = 3.0"), 14, "duration = 0.005");
  expect_error(text, {"bad.toml:5:", "simulation.duration", "must be >= dt"});
  std::string t2 = base();
  t2.replace(t2.find("duration = 3.0"), 14, "duration = -1");
  expect_error(t2, {"bad.toml:5:", "simulation.duration", "must be > 0"});
}

TEST(ScenarioBadInput, TooManySteps) {
  // dt tiny: duration/dt = 3e300 steps cannot be simulated; rejected up front instead of crashing.
  std::string text = base();
  text.replace(text.find("dt = 0.01"), 9, "dt = 1e-300");
  expect_error(text, {"bad.toml:5:", "simulation.duration", "steps, must be <="});
}

TEST(ScenarioBadInput, SetPointBeyondEA) {
  // Table 2: E*A = 200e6 Pa * 1.2e-5 m^2 = 2400 N; 2400 itself is not physical (T < E*A).
  std::string text = base();
  text.replace(text.find("tension = 30"), 12, "tension = [30, 30, 2400, 30, 30, 30]");
  expect_error(text, {"bad.toml:9:", "reference.tension[3]", "must be < E*A", "span 3"});
  // With EA given directly (EA = 100 N) a 150 N set-point is beyond it.
  std::string t2 = base("EA = 100\n");
  t2.replace(t2.find("tension = 30"), 12, "tension = 150");
  expect_error(t2, {"bad.toml:10:", "reference.tension[1]", "must be < E*A", "span 1"});
}

TEST(ScenarioBadInput, SetPointBeyondEAInScheduleBreakpoint) {
  // Only the second breakpoint (t = 2 s, within the 3 s run) of a {times, values} schedule is bad.
  std::string text = base();
  text.replace(text.find("tension = 30"), 12,
               "tension = [30, { times = [0, 2], values = [30, 2500] }, 30, 30, 30, 30]");
  expect_error(text, {"bad.toml:9:", "reference.tension[2]", "must be < E*A", "span 2"});
  // And the 'to' of a step.
  std::string t2 = base();
  t2.replace(t2.find("tension = 30"), 12, "tension = { step_at = 1, from = 30, to = 1e4 }");
  expect_error(t2, {"bad.toml:9:", "reference.tension[1]", "must be < E*A"});
}

TEST(ScenarioBadInput, NegativeTension) {
  std::string text = base();
  text.replace(text.find("tension = 30"), 12, "tension = [30, 30, 30, -1, 30, 30]");
  expect_error(text, {"bad.toml:9:", "reference.tension[4]", "must be >= 0"});
  std::string t2 = base();
  t2.replace(t2.find("tension = 30"), 12, "tension = { step_at = 0.5, from = 30, to = -5 }");
  expect_error(t2, {"bad.toml:9:", "reference.tension[1]", "must be >= 0"});
}

TEST(ScenarioBadInput, NegativeV0) {
  std::string text = base();
  text.replace(text.find("v0 = 0.01"), 9, "v0 = -0.01");
  expect_error(text, {"bad.toml:8:", "reference.v0", "must be >= 0"});
  std::string t2 = base();
  t2.replace(t2.find("v0 = 0.01"), 9, "v0 = { times = [0, 1, 2], values = [0.01, 0.05, -0.02] }");
  expect_error(t2, {"bad.toml:8:", "reference.v0", "must be >= 0"});
}

TEST(ScenarioBadInput, MissingReference) {
  expect_error("[line]\nn = 6\n", {"bad.toml", "reference", "is required"});
}

TEST(ScenarioBadInput, DecreasingScheduleTimes) {
  std::string text = base();
  text.replace(text.find("v0 = 0.01"), 9, "v0 = { times = [0, 1, 0.5], values = [0.01, 0.02, 0.03] }");
  expect_error(text, {"bad.toml:8:", "reference.v0.times[3]", "non-decreasing"});
  std::string t2 = base();
  t2.replace(t2.find("tension = 30"), 12,
             "tension = [30, 30, 30, 30, 30, { times = [1, 0], values = [30, 31] }]");
  expect_error(t2, {"bad.toml:9:", "reference.tension[6].times[2]", "non-decreasing"});
}

TEST(ScenarioBadInput, ScheduleTableIncomplete) {
  std::string text = base();
  text.replace(text.find("v0 = 0.01"), 9, "v0 = { times = [0, 1] }");
  expect_error(text, {"bad.toml:8:", "reference.v0", "needs both 'times' and 'values'"});
  std::string t2 = base();
  t2.replace(t2.find("v0 = 0.01"), 9, "v0 = { times = [0, 1], values = [0.01] }");
  expect_error(t2, {"bad.toml:8:", "reference.v0", "same length"});
  std::string t3 = base();
  t3.replace(t3.find("v0 = 0.01"), 9, "v0 = { step_at = 0.5, from = 0.01 }");
  expect_error(t3, {"bad.toml:8:", "reference.v0.to", "is required"});
  std::string t4 = base();
  t4.replace(t4.find("v0 = 0.01"), 9, "v0 = { times = [], values = [] }");
  expect_error(t4, {"bad.toml:8:", "reference.v0", "at least one point"});
}

TEST(ScenarioBadInput, InitialStateWrongLength) {
  // [initial] header on line 10, T on line 11, v on line 12.
  expect_error(base() + "[initial]\nT = [30, 30, 30]\nv = 0.01\n", {"bad.toml:11:", "initial.T", "must have 6 entries", "got 3"});
  expect_error(base() + "[initial]\nT = 30\nv = [0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01]\n",
               {"bad.toml:12:", "initial.v", "must have 6 entries", "got 7"});
  // Only one half of the state given.
  expect_error(base() + "[initial]\nT = 30\n", {"bad.toml:", "initial.v", "is required"});
  // A negative initial tension.
  expect_error(base() + "[initial]\nT = -1\nv = 0.01\n", {"bad.toml:11:", "initial.T", "must be >= 0"});
  // A bad mode.
  expect_error(base() + "[initial]\nstate = \"settled\"\n", {"bad.toml:11:", "initial.state", "must be one of"});
}

TEST(ScenarioBadInput, BadPlantOptions) {
  expect_error(base("", "", "integrator = \"rk5\"\n"), {"bad.toml:7:", "plant.integrator", "must be one of", "\"rk4\""});
  expect_error(base("", "", "substeps = 0\n"), {"bad.toml:7:", "plant.substeps", "must be >= 1"});
  expect_error(base("", "", "noise = \"yes\"\n"), {"bad.toml:7:", "plant.noise", "true or false"});
  expect_error(base("", "seed = -1\n"), {"bad.toml:6:", "simulation.seed", "must be >= 0"});
}

TEST(ScenarioBadInput, BadLineCount) {
  std::string text = base();
  text.replace(text.find("n = 6"), 5, "n = 0");
  expect_error(text, {"bad.toml:2:", "line.n", "must be >= 1"});
}

TEST(ScenarioBadInput, EAAndEBothGiven) {
  expect_error(base("EA = 2400\nE = 2e8\n"), {"bad.toml:3:", "line.EA", "not both"});
}

TEST(ScenarioBadInput, MissingFile) {
  const std::string path = (std::filesystem::temp_directory_path() / "r2r-no-such-dir" / "nope.toml").string();
  try {
    (void)r2r::io::load_scenario(path);
    ADD_FAILURE() << "expected ConfigError";
  } catch (const r2r::ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind(path, 0), 0u) << msg;
    EXPECT_NE(msg.find("cannot open"), std::string::npos) << msg;
  }
}

TEST(ScenarioBadInput, DirectoryInsteadOfFile) {
  const auto dir = std::filesystem::temp_directory_path() / ("r2r-io-dir-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  try {
    (void)r2r::io::load_scenario(dir.string());
    ADD_FAILURE() << "expected ConfigError";
  } catch (const r2r::ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind(dir.string(), 0), 0u) << msg;
    EXPECT_NE(msg.find("is a directory"), std::string::npos) << msg;
  }
  std::filesystem::remove_all(dir);
}

TEST(ScenarioBadInput, FileErrorsNameThePath) {
  // A real file with an error on line 3: the message starts with the path given.
  const auto dir = std::filesystem::temp_directory_path() / ("r2r-io-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "scenario.toml").string();
  {
    std::ofstream out(path);
    out << "[line]\nn = 6\nJ = -1\n[reference]\nv0 = 0.01\ntension = 30\n";
  }
  try {
    (void)r2r::io::load_scenario(path);
    ADD_FAILURE() << "expected ConfigError";
  } catch (const r2r::ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind(path + ":3:", 0), 0u) << msg;
    EXPECT_NE(msg.find("line.J: must be > 0 (got -1)"), std::string::npos) << msg;
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
