// The settings schema (src/io/settings_keys.cpp): the docs' key tables are the schema's, and the
// newcomer traps of issue 9 stay gone — one name, one rule and one default per idea across
// [cost], [controller], [mppi], [lmpc], [lmpc_l1], [pi] and the one controller factory.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/io/baseline_config.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/mppi_config.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/settings_keys.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/pi.hpp"

namespace r2r::io {
namespace {

// f must throw a ConfigError whose message contains `piece`; `what` names the case otherwise.
void expect_config_error(const std::function<void()>& f, const std::string& piece, const std::string& what) {
  try {
    f();
    ADD_FAILURE() << "accepted: " << what;
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(piece), std::string::npos) << e.what();
  }
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Every section's table appears exactly once in docs/ between its markers and equals `r2r keys`.
TEST(SettingsSchema, DocsTablesAreTheSchema) {
  std::vector<std::string> docs;
  for (const char* d : {"mppi.md", "baselines.md", "scenarios.md"}) docs.push_back(slurp(std::string(R2R_SOURCE_DIR) + "/docs/" + d));
  for (const std::string& section : settings_sections()) {
    const std::string open = "<!-- keys:" + section + ":";
    int found = 0;
    for (const std::string& text : docs) {
      for (std::size_t p = text.find(open); p != std::string::npos; p = text.find(open, p + 1)) {
        ++found;
        const std::size_t begin = text.find("-->\n", p) + 4;
        const std::size_t end = text.find("<!-- /keys -->", begin);
        ASSERT_NE(end, std::string::npos) << section;
        EXPECT_EQ(text.substr(begin, end - begin), settings_keys_markdown(section))
            << "docs table of [" << section << "] differs from the schema: run scripts/update_key_tables.py";
      }
    }
    EXPECT_EQ(found, 1) << "[" << section << "] table in docs/";
  }
  EXPECT_THROW((void)settings_keys_markdown("mpc"), ConfigError);
}

const char* kBase = "[line]\nn = 3\n[reference]\nv0 = 0.01\ntension = [30, 20, 25]\n";

ScenarioFile scenario(const std::string& extra) { return parse_scenario(std::string(kBase) + extra, "s.toml"); }

template <class C>
const C& as(const std::unique_ptr<Controller>& c) {
  const auto* p = dynamic_cast<const C*>(c.get());
  if (!p) throw std::logic_error("wrong controller type");
  return *p;
}

double l1_weight(const CostSpec& cost) {
  for (const auto& e : cost.stage)
    if (dynamic_cast<const L1Tension*>(e.term.get()) != nullptr) return e.weight;
  return -1.0;
}

// A per-roller setting (1 or N entries) as the value every roller gets; NaN if they differ.
double every_roller(const std::vector<double>& v) {
  if (v.empty()) return -1.0;
  for (double x : v)
    if (x != v[0]) return std::nan("");
  return v[0];
}

// Trap: [lmpc] q_speed vs [cost] q_velocity. One name; the old one still read, with a warning
// that names the file, the line, the old and the new key.
TEST(SettingsSchema, DeprecatedSpellingIsReadWithAWarning) {
  std::vector<std::string> warnings;
  set_warning_sink([&](const std::string& w) { warnings.push_back(w); });
  const ScenarioFile f = scenario("[lmpc]\nq_tension = 5\nq_speed = 7\n");
  set_warning_sink(nullptr);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("s.toml:8:"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("lmpc.q_speed"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("lmpc.q_velocity"), std::string::npos) << warnings[0];
  const LmpcSettings s = read_lmpc_settings(f);
  EXPECT_EQ(s.q[3], 7.0);
  EXPECT_EQ(s.q[0], 5.0);
  expect_config_error([] { (void)scenario("[lmpc]\nq_speed = 7\nq_velocity = 7\n"); }, "lmpc.q_speed", "both spellings");
}

// Trap: q_tension >= 0 in [cost] and > 0 in [lmpc]. One rule (> 0), in every section.
TEST(SettingsSchema, OneRuleForQ) {
  for (const char* extra : {"[cost]\nq_tension = 0\n", "[lmpc]\nq_tension = 0\n", "[lmpc_l1]\nq_velocity = 0\n",
                            "[cost]\nvelocity_weight = 0\n"}) {
    expect_config_error([&] { (void)scenario(extra); }, "must be > 0", extra);
  }
}

// Q read once from [cost] and shared by MPPI and the LMPCs (no MPPI cost cast back into Q).
TEST(SettingsSchema, TrackingWeightsAreSharedFromCost) {
  const ScenarioFile f = scenario("[cost]\nq_tension = [7, 8, 9]\nq_velocity = 11\nq_l1 = 13\n");
  ControllerOverrides l1;
  l1.cost = "quadratic+l1";
  const auto mppi = make_controller("mppi", f, l1);
  const auto lmpc = make_controller("lmpc", f);
  const auto lmpc_l1 = make_controller("lmpc-l1", f);
  EXPECT_EQ(mppi->name(), "mppi");
  const Eigen::VectorXd& q = as<LmpcController>(lmpc).q_diag();
  EXPECT_EQ(q[0], 7.0);
  EXPECT_EQ(q[2], 9.0);
  EXPECT_EQ(q[3], 11.0);
  EXPECT_EQ(as<LmpcController>(lmpc_l1).q_diag(), q);
  EXPECT_EQ(as<LmpcController>(lmpc_l1).settings().q_l1, 13.0);
  MppiSettings ms;
  CostSpec cost;
  read_mppi_config(f, ms, cost, l1);
  const auto* qt = dynamic_cast<const QuadraticTracking*>(cost.stage[0].term.get());
  ASSERT_NE(qt, nullptr);
  EXPECT_EQ(qt->q(), q);
  EXPECT_EQ(l1_weight(cost), 13.0);
}

// Trap: [cost] q_l1_factor defaulted to 1 while LmpcSettings::q_l1 = 0 meant 100 Q_11. One rule
// (q_L1 = q_l1 or q_l1_factor * Q_11) and one default (100, the paper's) for MPPI and lmpc-l1.
TEST(SettingsSchema, OneDefaultForQL1) {
  for (const std::string& extra : {std::string(), std::string("[cost]\nq_l1_factor = 3\n")}) {
    const ScenarioFile f = scenario(extra);
    ControllerOverrides l1;
    l1.cost = "quadratic+l1";
    MppiSettings ms;
    CostSpec cost;
    read_mppi_config(f, ms, cost, l1);
    const auto lmpc_l1 = make_controller("lmpc-l1", f);
    const double q11 = as<LmpcController>(lmpc_l1).q_diag()[0];
    const double factor = extra.empty() ? 100.0 : 3.0;
    EXPECT_DOUBLE_EQ(l1_weight(cost), factor * q11) << extra;
    EXPECT_EQ(as<LmpcController>(lmpc_l1).settings().q_l1, l1_weight(cost)) << extra;
  }
  // The C++ default of lmpc-l1 (q_l1 = 0: 100 Q_11) is the same as the file default.
  EXPECT_DOUBLE_EQ(default_mppi_cost(3, true).stage[1].weight, 100.0 * LmpcSettings::default_q(3)[0]);
}

// Trap: MPPI had no torque limits by default, LMPC and PI +/-50 N m. One default ([controller]).
TEST(SettingsSchema, OneTorqueLimitDefault) {
  // u_max of mppi, lmpc, lmpc-l1, pi (-1: none).
  auto limits = [](const ScenarioFile& f) {
    return std::vector<double>{every_roller(make_mppi_settings(f).u_max), every_roller(read_lmpc_settings(f).u_max),
                               every_roller(read_lmpc_settings(f, LmpcVariant::kL1).u_max),
                               every_roller(read_pi_settings(f).u_max)};
  };
  EXPECT_EQ(limits(scenario("")), std::vector<double>(4, 50.0));
  EXPECT_EQ(limits(scenario("[controller]\nu_min = -20\nu_max = 20\n")), std::vector<double>(4, 20.0));
  EXPECT_EQ(limits(scenario("[controller]\ntorque_limits = false\n")), std::vector<double>(4, -1.0));
  // A section overrides the shared value for its controller only.
  EXPECT_EQ(limits(scenario("[pi]\nu_max = 30\n")), (std::vector<double>{50.0, 50.0, 50.0, 30.0}));
  expect_config_error([] { (void)scenario("[controller]\nu_min = 5\nu_max = 5\n"); }, "controller.u_max", "empty interval");
}

// Trap: MPPI horizon = 9 meant 8 moves, LMPC horizon = 9 meant 9. One meaning: control moves.
TEST(SettingsSchema, OneHorizonMeaning) {
  for (const std::string& extra : {std::string(), std::string("[mppi]\nhorizon = 5\n[lmpc]\nhorizon = 5\n")}) {
    const ScenarioFile f = scenario(extra);
    const auto mppi = make_controller("mppi", f);
    const auto lmpc = make_controller("lmpc", f);
    const long moves = extra.empty() ? 9 : 5;
    EXPECT_EQ(as<MppiController>(mppi).nominal().rows(), moves) << extra;  // H-1 controls
    EXPECT_EQ(as<LmpcController>(lmpc).settings().horizon, moves) << extra;
  }
  ControllerOverrides o;
  o.horizon = 4;
  const ScenarioFile f = scenario("");
  EXPECT_EQ(as<MppiController>(make_controller("mppi", f, o)).nominal().rows(), 4);
  EXPECT_EQ(as<LmpcController>(make_controller("lmpc", f, o)).settings().horizon, 4);
}

// Trap: lmpc-l1 / [lmpc_l1] / lmpc_l1 and the paper's lmpc vs lmpc_same_q: the wrong name says the right one.
TEST(SettingsSchema, ControllerNamesPointToTheRightOne) {
  const ScenarioFile f = scenario("");
  for (const auto& kh : std::vector<std::pair<std::string, std::string>>{{"lmpc_l1", "lmpc-l1"}, {"lmpc_same_q", "-c lmpc"}}) {
    expect_config_error([&] { (void)make_controller(kh.first, f); }, kh.second, kh.first);
  }
}

// One factory: NMPC is built by make_controller where Ipopt was found, mirroring the LMPC.
TEST(SettingsSchema, NmpcFromTheOneFactory) {
  const auto kinds = controller_kinds();
  if (std::find(kinds.begin(), kinds.end(), "nmpc") == kinds.end()) GTEST_SKIP() << "built without Ipopt";
  ControllerOverrides o;
  o.horizon = 4;
  const auto c = make_controller("nmpc", scenario(""), o);
  EXPECT_EQ(c->name(), "nmpc");
  EXPECT_EQ(c->horizon(), make_controller("lmpc", scenario(""), o)->horizon());
}

// The overrides come from the schema: a flag per key with one, checked by the key's rule.
TEST(SettingsSchema, OverridesFollowTheKeyRules) {
  std::vector<std::string> names;
  for (const RunFlag& f : run_flags()) names.push_back(f.name);
  for (const char* n : {"samples", "horizon", "lambda", "nu", "iterations", "threads", "target_ess", "r_scale",
                        "r_follows_temperature", "on_collapse", "cost"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  ControllerOverrides o;
  for (const RunFlag& f : run_flags()) {
    if (f.name == "lambda") {
      EXPECT_THROW(set_override(o, f, "0", "--lambda"), ConfigError);
      set_override(o, f, "2.5", "--lambda");
      EXPECT_EQ(o.lambda, 2.5);
    }
    if (f.name == "horizon") {
      EXPECT_THROW(set_override(o, f, "1", "--horizon"), ConfigError);
      set_override(o, f, "7", "--horizon");
      EXPECT_EQ(o.horizon, 7L);
    }
    if (f.name == "cost") {
      EXPECT_THROW(set_override(o, f, "l1", "--cost"), ConfigError);
    }
  }
}

}  // namespace
}  // namespace r2r::io

namespace r2r::io {
namespace {

// The reader and the table agree: every key the table documents is read by its section's reader
// (a key documented but not read fails as "unknown key"), here at its documented default or, where
// the default is words, at a valid value.
TEST(SettingsSchema, EveryDocumentedKeyIsRead) {
  const std::map<std::string, std::string> words = {
      {"cost.q_tension", "333.3"},      {"cost.q_velocity", "1e4"},         {"cost.q_l1", "5000"},
      {"cost.band", "0.5"},             {"cost.t_max", "100"},              {"mppi.u_min", "-50"},
      {"mppi.u_max", "50"},             {"mppi.exploration_std", "1.0"},    {"lmpc.q_tension", "333"},
      {"lmpc.q_velocity", "1e4"},       {"lmpc.du_max", "0.2"},             {"lmpc.u_min", "-50"},
      {"lmpc.u_max", "50"},             {"lmpc_l1.q_tension", "333"},       {"lmpc_l1.q_velocity", "1e4"},
      {"lmpc_l1.du_max", "0.2"},        {"lmpc_l1.u_min", "-50"},           {"lmpc_l1.u_max", "50"},
      {"lmpc_l1.q_l1", "5000"},         {"pi.u_min", "-50"},                {"pi.u_max", "50"},
      {"quality.t_max", "100"},         {"estimator.tension_sigma", "0.05"}, {"estimator.speed_sigma", "1e-4"},
      {"effects.rewind.radius", "0.05"}, {"effects.backlash.rollers", "[2]"}};
  int checked = 0;
  for (const std::string& section : settings_sections()) {
    std::istringstream rows(settings_keys_markdown(section));
    std::string row;
    std::getline(rows, row);
    std::getline(rows, row);  // header and rule
    while (std::getline(rows, row)) {
      // | `key` | type and rule | default | ...
      std::vector<std::string> cells;
      for (std::size_t p = 1, q; (q = row.find(" | ", p)) != std::string::npos || p < row.size(); p = q + 3) {
        if (q == std::string::npos) q = row.size();
        cells.push_back(row.substr(p, q - p));
        if (q == row.size()) break;
      }
      ASSERT_GE(cells.size(), 3u) << row;
      const std::string key = cells[0].substr(2, cells[0].size() - 3);  // " `key`" -> key
      std::string value = cells[2];
      if (value.size() > 2 && value.front() == '`') value = value.substr(1, value.size() - 2);
      if (const auto w = words.find(section + "." + key); w != words.end()) value = w->second;
      std::string text = "[" + section + "]\n" + key + " = " + value + "\n";
      if (section == "effects.backlash" && key != "rollers") text += "rollers = [2]\n";
      SCOPED_TRACE(text);
      EXPECT_NO_THROW((void)scenario(text));
      ++checked;
    }
  }
  EXPECT_GT(checked, 90);
}

}  // namespace
}  // namespace r2r::io
