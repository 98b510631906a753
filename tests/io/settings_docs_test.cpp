// The settings schema (src/io/settings/settings_keys.cpp): the docs' key tables are the schema's, and the
// newcomer traps of issue 9 stay gone — one name, one rule and one default per idea across
// [cost], [controller], [mppi], [lmpc], [lmpc_l1], [pi] and the one controller factory.
#include <gtest/gtest.h>

#include "with_flags.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/io/baseline_config.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/estimator_config.hpp"
#include "r2r/io/mppi_config.hpp"
#include "r2r/io/quality_config.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/section_values.hpp"
#include "r2r/io/settings_keys.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/pi.hpp"
#include "r2r/quality.hpp"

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

// One spelling per enum value, the same in files and in Python (FillRule.repeat_last,
// AntiWindup.back_calculation); the old file spellings are still read, with a warning naming the
// file, the line, the old and the new value.
TEST(SettingsSchema, OldEnumSpellingsAreReadWithAWarning) {
  std::vector<std::string> warnings;
  set_warning_sink([&](const std::string& w) { warnings.push_back(w); });
  const ScenarioFile f = scenario("[mppi]\nfill = \"repeat\"\n[pi]\nanti_windup = \"back-calculation\"\n");
  const ScenarioFile g = scenario("[mppi]\nfill = \"repeat_last\"\n[pi]\nanti_windup = \"clamping\"\n");
  set_warning_sink(nullptr);
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(warnings[0].find("s.toml:7:"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("mppi.fill = \"repeat\" is deprecated, use \"repeat_last\""), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[1].find("pi.anti_windup = \"back-calculation\" is deprecated, use \"back_calculation\""),
            std::string::npos)
      << warnings[1];
  EXPECT_EQ(make_mppi_settings(f).fill, FillRule::kRepeatLast);
  EXPECT_EQ(read_pi_settings(f).anti_windup, AntiWindup::kBackCalculation);
  EXPECT_EQ(make_mppi_settings(g).fill, FillRule::kRepeatLast);
  EXPECT_EQ(read_pi_settings(g).anti_windup, AntiWindup::kClamping);
  EXPECT_EQ(std::string(to_string(FillRule::kRepeatLast)), "repeat_last");
  EXPECT_EQ(std::string(to_string(AntiWindup::kBackCalculation)), "back_calculation");
  expect_config_error([] { (void)scenario("[mppi]\nfill = \"repeated\"\n"); }, "mppi.fill", "\"repeat_last\"");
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
  const ScenarioFile l1 = r2r_test::with_flags(f, {{"cost", "quadratic+l1"}});
  const auto mppi = make_controller("mppi", l1);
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
  read_mppi_config(l1, ms, cost);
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
    MppiSettings ms;
    CostSpec cost;
    read_mppi_config(r2r_test::with_flags(f, {{"cost", "quadratic+l1"}}), ms, cost);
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
// Defaults: MPPI 8 moves (MppiSettings{}, every shipped scenario), LMPC 9 (the paper's).
TEST(SettingsSchema, OneHorizonMeaning) {
  for (const std::string& extra : {std::string(), std::string("[mppi]\nhorizon = 5\n[lmpc]\nhorizon = 5\n")}) {
    const ScenarioFile f = scenario(extra);
    const auto mppi = make_controller("mppi", f);
    const auto lmpc = make_controller("lmpc", f);
    const long mppi_moves = extra.empty() ? MppiSettings{}.horizon : 5, lmpc_moves = extra.empty() ? LmpcSettings{}.horizon : 5;
    EXPECT_EQ(as<MppiController>(mppi).nominal().rows(), mppi_moves) << extra;  // H-1 controls
    EXPECT_EQ(as<MppiController>(mppi).settings().horizon, mppi_moves) << extra;
    EXPECT_EQ(as<LmpcController>(lmpc).settings().horizon, lmpc_moves) << extra;
  }
  // --horizon 4: [mppi] horizon for mppi, [lmpc] for lmpc, [lmpc_l1] for lmpc-l1; 4 moves each.
  const ScenarioFile f = scenario("");
  EXPECT_EQ(as<MppiController>(make_controller("mppi", r2r_test::with_flags(f, {{"horizon", "4"}}, "mppi"))).nominal().rows(), 4);
  EXPECT_EQ(as<LmpcController>(make_controller("lmpc", r2r_test::with_flags(f, {{"horizon", "4"}}, "lmpc"))).settings().horizon, 4);
  EXPECT_EQ(as<LmpcController>(make_controller("lmpc-l1", r2r_test::with_flags(f, {{"horizon", "4"}}, "lmpc-l1"))).settings().horizon, 4);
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
  const auto c = make_controller("nmpc", r2r_test::with_flags(scenario(""), {{"horizon", "4"}}, "nmpc"));
  EXPECT_EQ(c->name(), "nmpc");
  EXPECT_EQ(c->horizon(), make_controller("lmpc", r2r_test::with_flags(scenario(""), {{"horizon", "4"}}, "lmpc"))->horizon());
}

// The overrides come from the schema: a flag per key with one, checked by the key's rule.
TEST(SettingsSchema, OverridesFollowTheKeyRules) {
  std::vector<std::string> names;
  for (const RunFlag& f : run_flags()) names.push_back(f.name);
  for (const char* n : {"samples", "horizon", "lambda", "nu", "iterations", "threads", "target_ess", "r_scale",
                        "r_follows_temperature", "on_collapse", "cost"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  auto text = [](const std::optional<SectionValue>& v) { return v ? v->section + "." + v->key + " = " + v->toml_value : "none"; };
  for (const RunFlag& f : run_flags()) {
    if (f.name == "lambda") {
      expect_config_error([&] { (void)flag_section_value(f, "0", parse_controller_kind("mppi"), "--lambda"); }, "--lambda: must be > 0", "lambda 0");
      expect_config_error([&] { (void)flag_section_value(f, "nan", parse_controller_kind("pi"), "--lambda"); }, "finite", "lambda nan");
      EXPECT_EQ(text(flag_section_value(f, "2.5", parse_controller_kind("mppi"), "--lambda")), "mppi.lambda = 2.5");
    }
    if (f.name == "horizon") {
      expect_config_error([&] { (void)flag_section_value(f, "1", parse_controller_kind("lmpc"), "--horizon"); }, "integer in [2, 10000]", "horizon 1");
      // One rule (section_for_kind) says where it lands for each kind.
      EXPECT_EQ(text(flag_section_value(f, "7", parse_controller_kind("mppi+kf"), "--horizon")), "mppi.horizon = 7");
      EXPECT_EQ(text(flag_section_value(f, "7", parse_controller_kind("lmpc"), "--horizon")), "lmpc.horizon = 7");
      EXPECT_EQ(text(flag_section_value(f, "7", parse_controller_kind("lmpc-l1+drive"), "--horizon")), "lmpc_l1.horizon = 7");
      EXPECT_EQ(text(flag_section_value(f, "7", ControllerKind{.base = "nmpc"}, "--horizon")), "lmpc.horizon = 7");
      EXPECT_EQ(text(flag_section_value(f, "7", parse_controller_kind("pi"), "--horizon")), "none");  // pi has no horizon: not applied
    }
    if (f.name == "cost") {
      expect_config_error([&] { (void)flag_section_value(f, "l1", parse_controller_kind("mppi"), "--cost"); }, "must be one of", "cost l1");
      EXPECT_EQ(text(flag_section_value(f, "quadratic+l1", parse_controller_kind("mppi"), "--cost")), "cost.l1 = true");
      EXPECT_EQ(text(flag_section_value(f, "quadratic", parse_controller_kind("mppi"), "--cost")), "cost.l1 = false");
    }
  }
}

}  // namespace
}  // namespace r2r::io

namespace r2r::io {
namespace {

// ---- Every documented key reaches its settings struct ----------------------------------------------
//
// For every row of every key table (`r2r keys SECTION`, the docs' tables) the table below names a
// valid value other than the default and where that value must land: a probe of the parsed
// settings (the public readers and structs) and the value it must read. Each key is set alone in
// its section (with `context`, the keys it needs, in both files): the probe must read `want` with
// the key and something else without it. A key that is accepted and ignored, read into the wrong
// field or dropped by a reader fails here; a new key without a row here fails too.

using Values = std::vector<double>;
using Probe = std::function<Values(const ScenarioFile&)>;

struct KeyCase {
  std::string value;           // TOML text of the value
  Probe probe;                 // what the readers made of the file
  Values want;                 // what the probe must read with the key set
  std::string context = {};    // lines both files have in the section
  bool section_in_base = true; // false: the file without the key has no such section
  std::string refused = {};    // non-empty: the reader refuses the value with this text (a missing optional
                               // backend; a key whose rule needs another key)
  std::string base = {};       // the rest of the file, for the sections kBase has ([line], [reference])
};

Values cat(std::initializer_list<Values> parts) {
  Values out;
  for (const Values& v : parts) out.insert(out.end(), v.begin(), v.end());
  return out;
}
Values of(const Eigen::VectorXd& v) { return Values(v.data(), v.data() + v.size()); }
template <class E>
Values enum_value(E e) {
  return {static_cast<double>(static_cast<int>(e))};
}
Values flag(bool b) { return {b ? 1.0 : 0.0}; }
Values repeat(double v, int times) { return Values(static_cast<std::size_t>(times), v); }

MppiSettings mppi_of(const ScenarioFile& f) {
  MppiSettings s;
  CostSpec c;
  read_mppi_config(f, s, c);
  return s;
}
CostSpec cost_of(const ScenarioFile& f, bool l1 = false) {
  MppiSettings s;
  CostSpec c;
  read_mppi_config(l1 ? r2r_test::with_flags(f, {{"cost", "quadratic+l1"}}) : f, s, c);
  return c;
}
LmpcSettings lmpc_of(const ScenarioFile& f) { return read_lmpc_settings(f); }
LmpcSettings lmpc_l1_of(const ScenarioFile& f) { return read_lmpc_settings(f, LmpcVariant::kL1); }
const LineEffects& effects_of(const ScenarioFile& f) { return f.scenario.plant.effects; }

// The term of an MPPI cost named `name` ("band", "band_count", "limits", ...); nullptr if none.
const CostEntry* term_named(const CostSpec& c, const std::string& name) {
  for (const auto& e : c.stage)
    if (e.term->name() == name) return &e;
  return nullptr;
}
// The term's unweighted cost at tensions T (speeds at 0.01) against the reference tensions Tref.
double term_at(const CostEntry* e, const Values& T, const Values& Tref) {
  if (e == nullptr) return -1.0;
  const int n = static_cast<int>(T.size());
  Values x(T), xr(Tref);
  x.resize(2 * T.size(), 0.01);
  xr.resize(2 * T.size(), 0.01);
  const Values zero(T.size(), 0.0);
  return e->term->evaluate_reference(n, x.data(), xr.data(), zero.data(), zero.data(), zero.data(), 0, false, 0.01);
}

// The torque limits of the four controllers a [controller] key reaches, one side.
Values all_limits(const ScenarioFile& f, bool upper) {
  const auto side = [&](const std::vector<double>& lo, const std::vector<double>& hi) { return upper ? hi : lo; };
  const MppiSettings m = mppi_of(f);
  const LmpcSettings l = lmpc_of(f), l1 = lmpc_l1_of(f);
  const PiSettings pi = read_pi_settings(f);
  return cat({side(m.u_min, m.u_max), side(l.u_min, l.u_max), side(l1.u_min, l1.u_max), side(pi.u_min, pi.u_max)});
}
Values limit_sizes(const ScenarioFile& f) {
  const MppiSettings m = mppi_of(f);
  const LmpcSettings l = lmpc_of(f), l1 = lmpc_l1_of(f);
  const PiSettings pi = read_pi_settings(f);
  return {double(m.u_min.size() + m.u_max.size()), double(l.u_min.size() + l.u_max.size()),
          double(l1.u_min.size() + l1.u_max.size()), double(pi.u_min.size() + pi.u_max.size())};
}
// Q as every controller gets it: the LMPCs' Q and MPPI's quadratic term.
Values shared_q(const ScenarioFile& f) {
  const CostSpec c = cost_of(f);
  const auto* qt = dynamic_cast<const QuadraticTracking*>(c.stage.at(0).term.get());
  return cat({lmpc_of(f).q, lmpc_l1_of(f).q, qt ? of(qt->q()) : Values{}});
}
// q_L1 as lmpc-l1 and MPPI (with the L1 term) get it.
Values shared_q_l1(const ScenarioFile& f) {
  const CostSpec c = cost_of(f, true);
  const auto* e = term_named(c, "l1_tension");
  return {lmpc_l1_of(f).q_l1, e ? e->weight : -1.0};
}

// The rows of one LMPC section ([lmpc] or [lmpc_l1]), read by `get`.
void add_lmpc_cases(std::map<std::string, KeyCase>& t, const std::string& sec, LmpcSettings (*get)(const ScenarioFile&)) {
  const Probe q = [get](const ScenarioFile& f) { return get(f).q; };
  t[sec + ".horizon"] = {"5", [get](const ScenarioFile& f) { return Values{double(get(f).horizon)}; }, {5}};
  t[sec + ".q_tension"] = {"[7, 8, 9]", q, {7, 8, 9, 1e4, 1e4, 1e4}};
  t[sec + ".q_velocity"] = {"[11, 12, 13]", q, {3e5 / 900, 3e5 / 900, 3e5 / 900, 11, 12, 13}};
  t[sec + ".terminal_weight"] = {"2.5", [get](const ScenarioFile& f) { return Values{get(f).terminal_weight}; }, {2.5}};
  t[sec + ".du_max"] = {"[0.1, 0.2, 0.3]", [get](const ScenarioFile& f) { return get(f).du_max; }, {0.1, 0.2, 0.3}};
  t[sec + ".r_weight"] = {"3", [get](const ScenarioFile& f) { return Values{get(f).r_weight}; }, {3}};
  t[sec + ".r_scale"] = {"4", [get](const ScenarioFile& f) { return Values{get(f).r_scale}; }, {4}};
  t[sec + ".u_min"] = {"[-10, -11, -12]", [get](const ScenarioFile& f) { return cat({get(f).u_min, get(f).u_max}); },
                       {-10, -11, -12, 50}};
  t[sec + ".u_max"] = {"[10, 11, 12]", [get](const ScenarioFile& f) { return cat({get(f).u_min, get(f).u_max}); },
                       {-50, 10, 11, 12}};
  t[sec + ".torque_limits"] = {"false", [get](const ScenarioFile& f) { return Values{double(get(f).u_min.size() + get(f).u_max.size())}; },
                               {0}};
  t[sec + ".warm_start"] = {"false", [get](const ScenarioFile& f) { return flag(get(f).warm_start); }, {0}};
  t[sec + ".solver"] = {"\"dense\"", [get](const ScenarioFile& f) { return enum_value(get(f).solver); }, enum_value(LmpcSolver::kDense)};
  t[sec + ".sparse_qp_max_iter"] = {"77", [get](const ScenarioFile& f) { return Values{double(get(f).sparse_qp.max_iter)}; }, {77}};
  t[sec + ".time_limit_s"] = {"0.5", [get](const ScenarioFile& f) { return Values{get(f).time_limit_s}; }, {0.5}};
  t[sec + ".qp_max_iter"] = {"88", [get](const ScenarioFile& f) { return Values{double(get(f).qp.max_iter)}; }, {88}};
  t[sec + ".qp_feasibility_tol"] = {"1e-7", [get](const ScenarioFile& f) { return Values{get(f).qp.feasibility_tol}; }, {1e-7}};
}

std::map<std::string, KeyCase> key_cases() {
  std::map<std::string, KeyCase> t;
  const double qt = 3e5 / 900.0;  // the default Q_T: Bryson with 30 N, weight 3e5
  // [controller]: every controller's limits.
  t["controller.u_min"] = {"[-20, -21, -22]", [](const ScenarioFile& f) { return all_limits(f, false); },
                           cat({{-20, -21, -22}, {-20, -21, -22}, {-20, -21, -22}, {-20, -21, -22}})};
  t["controller.u_max"] = {"[20, 21, 22]", [](const ScenarioFile& f) { return all_limits(f, true); },
                           cat({{20, 21, 22}, {20, 21, 22}, {20, 21, 22}, {20, 21, 22}})};
  t["controller.torque_limits"] = {"false", limit_sizes, {0, 0, 0, 0}};
  // The prediction model's sub-steps reach every model-based controller the factory builds.
  t["controller.model_substeps"] = {"2",
                                    [](const ScenarioFile& f) {
                                      return Values{double(as<MppiController>(make_controller("mppi", f)).settings().model_substeps),
                                                    double(as<LmpcController>(make_controller("lmpc", f)).settings().model_substeps),
                                                    double(as<LmpcController>(make_controller("lmpc-l1", f)).settings().model_substeps)};
                                    },
                                    {2, 2, 2}};
  // [cost]: Q = weight / max^2 (Bryson), shared by MPPI and both LMPCs; the MPPI terms.
  t["cost.tension_max"] = {"20", shared_q, cat({repeat(3e5 / 400, 3), repeat(1e4, 3), repeat(3e5 / 400, 3), repeat(1e4, 3),
                                                repeat(3e5 / 400, 3), repeat(1e4, 3)})};
  t["cost.tension_weight"] = {"1e5", shared_q, cat({repeat(1e5 / 900, 3), repeat(1e4, 3), repeat(1e5 / 900, 3), repeat(1e4, 3),
                                                    repeat(1e5 / 900, 3), repeat(1e4, 3)})};
  t["cost.velocity_max"] = {"0.02", shared_q, cat({repeat(qt, 3), repeat(1 / 0.0004, 3), repeat(qt, 3), repeat(1 / 0.0004, 3),
                                                   repeat(qt, 3), repeat(1 / 0.0004, 3)})};
  t["cost.velocity_weight"] = {"4", shared_q, cat({repeat(qt, 3), repeat(4e4, 3), repeat(qt, 3), repeat(4e4, 3), repeat(qt, 3),
                                                   repeat(4e4, 3)})};
  t["cost.q_tension"] = {"[7, 8, 9]", shared_q, cat({{7, 8, 9}, repeat(1e4, 3), {7, 8, 9}, repeat(1e4, 3), {7, 8, 9}, repeat(1e4, 3)})};
  t["cost.q_velocity"] = {"[11, 12, 13]", shared_q,
                          cat({repeat(qt, 3), {11, 12, 13}, repeat(qt, 3), {11, 12, 13}, repeat(qt, 3), {11, 12, 13}})};
  t["cost.l1"] = {"true", [](const ScenarioFile& f) { return flag(term_named(cost_of(f), "l1_tension") != nullptr); }, {1}};
  t["cost.q_l1"] = {"500", shared_q_l1, {500, 500}};
  t["cost.q_l1_factor"] = {"3", shared_q_l1, {3 * qt, 3 * qt}};
  // The band term: max(0, |e| - band) per span; count = true counts the spans outside.
  const Probe band = [](const ScenarioFile& f) {
    const CostSpec c = cost_of(f);
    const auto* e = term_named(c, "band");
    return Values{term_at(e, {32, 20, 24}, {30, 20, 25}), e ? e->weight : -1.0};
  };
  t["cost.band"] = {"0.7", band, {(2 - 0.7) + (1 - 0.7), 1}};
  t["cost.band_weight"] = {"3", band, {(2 - 0.7) + (1 - 0.7), 3}, "band = 0.7\n"};
  t["cost.band_count"] = {"true", [](const ScenarioFile& f) {
                            const CostSpec c = cost_of(f);
                            return Values{term_at(term_named(c, "band_count"), {32, 20, 24}, {30, 20, 25})};
                          },
                          {2}, "band = 0.7\n"};
  // The limits term: the number of spans below t_min or above t_max.
  const Probe limits = [](const ScenarioFile& f) {
    const CostSpec c = cost_of(f);
    const auto* e = term_named(c, "limits");
    return Values{term_at(e, {4.9, 5.1, 30}, {30, 20, 25}), term_at(e, {99.9, 100.1, 30}, {30, 20, 25}), e ? e->weight : -1.0};
  };
  t["cost.t_min"] = {"5", limits, {1, 0, 1e4}};
  t["cost.t_max"] = {"100", limits, {0, 1, 1e4}};
  t["cost.limits_weight"] = {"7", limits, {1, 0, 7}, "t_min = 5\n"};
  t["cost.terminal_weight"] = {"2.5", [](const ScenarioFile& f) { return Values{cost_of(f).terminal_weight}; }, {2.5}};
  // [mppi]: horizon counts control moves (Algorithm 1's H = mppi_steps() = moves + 1).
  auto m = [](auto get) { return [get](const ScenarioFile& f) { return get(mppi_of(f)); }; };
  t["mppi.samples"] = {"1234", m([](const MppiSettings& s) { return Values{double(s.samples)}; }), {1234}};
  t["mppi.horizon"] = {"5", m([](const MppiSettings& s) { return Values{double(s.horizon), double(mppi_steps(s))}; }), {5, 6}};
  t["mppi.lambda"] = {"2.5", m([](const MppiSettings& s) { return Values{s.lambda}; }), {2.5}};
  t["mppi.nu"] = {"0.5", m([](const MppiSettings& s) { return Values{s.nu}; }), {0.5}};
  t["mppi.iterations"] = {"3", m([](const MppiSettings& s) { return Values{double(s.iterations)}; }), {3}};
  t["mppi.seed"] = {"99", m([](const MppiSettings& s) { return Values{double(s.seed)}; }), {99}};
  t["mppi.threads"] = {"2", m([](const MppiSettings& s) { return Values{double(s.threads)}; }), {2}};
  t["mppi.normals"] = {"\"icdf16\"", m([](const MppiSettings& s) { return enum_value(s.normals); }), enum_value(NormalTransform::kIcdf16)};
  // The CUDA backend: read where built (compile only without a GPU), refused clearly where not.
  t["mppi.backend"] = {"\"cuda\"", m([](const MppiSettings& s) { return enum_value(s.backend); }), enum_value(MppiBackend::kCuda)};
  if (!mppi_cuda_compiled()) t["mppi.backend"].refused = "this build has no CUDA backend";
  // The CPU ISA path: "portable" is built everywhere (auto/avx512 depend on the build and the CPU).
  t["mppi.isa"] = {"\"portable\"", m([](const MppiSettings& s) { return enum_value(s.isa); }), enum_value(MppiIsa::kPortable)};
  t["mppi.cost_integration"] = {"\"literal\"", m([](const MppiSettings& s) { return enum_value(s.cost_integration); }),
                                enum_value(CostIntegration::kLiteral)};
  t["mppi.control_cost"] = {"\"absolute\"", m([](const MppiSettings& s) { return enum_value(s.control_cost); }),
                            enum_value(ControlCostReference::kAbsolute)};
  t["mppi.fill"] = {"\"equilibrium\"", m([](const MppiSettings& s) { return enum_value(s.fill); }), enum_value(FillRule::kEquilibrium)};
  t["mppi.u_min"] = {"[-10, -11, -12]", m([](const MppiSettings& s) { return cat({s.u_min, s.u_max}); }), {-10, -11, -12, 50}};
  t["mppi.u_max"] = {"[10, 11, 12]", m([](const MppiSettings& s) { return cat({s.u_min, s.u_max}); }), {-50, 10, 11, 12}};
  t["mppi.torque_limits"] = {"false", m([](const MppiSettings& s) { return Values{double(s.u_min.size() + s.u_max.size())}; }), {0}};
  t["mppi.target_ess"] = {"50", m([](const MppiSettings& s) { return Values{s.target_ess}; }), {50}};
  t["mppi.exploration_std"] = {"[0.5, 0.6, 0.7]", m([](const MppiSettings& s) { return s.exploration_std; }), {0.5, 0.6, 0.7}};
  t["mppi.r_follows_temperature"] = {"true", m([](const MppiSettings& s) { return flag(s.r_follows_temperature); }), {1},
                                     "target_ess = 50\n"};
  t["mppi.collapse_ess"] = {"2.5", m([](const MppiSettings& s) { return Values{s.collapse_ess}; }), {2.5}};
  t["mppi.collapse_steps"] = {"7", m([](const MppiSettings& s) { return Values{double(s.collapse_steps)}; }), {7}};
  t["mppi.on_collapse"] = {"\"ess_temperature\"", m([](const MppiSettings& s) { return enum_value(s.on_collapse); }),
                           enum_value(CollapseRemedy::kEssTemperature)};
  t["mppi.collapse_target_ess"] = {"200", m([](const MppiSettings& s) { return Values{s.collapse_target_ess}; }), {200}};
  // The parameter uncertainty in the rollouts (off unless an uncertainty_* entry is > 0).
  t["mppi.uncertainty_ea"] = {"[0.1, 0.2, 0.05]", m([](const MppiSettings& s) { return cat({s.uncertainty_ea, flag(s.uncertainty_on())}); }),
                              {0.1, 0.2, 0.05, 1}};
  t["mppi.uncertainty_f"] = {"0.3", m([](const MppiSettings& s) { return cat({s.uncertainty_f, flag(s.uncertainty_on())}); }), {0.3, 0.3, 0.3, 1}};
  t["mppi.uncertainty_j"] = {"[0.01, 0.02, 0.03]", m([](const MppiSettings& s) { return s.uncertainty_j; }), {0.01, 0.02, 0.03}};
  t["mppi.uncertainty_distribution"] = {"\"uniform\"", m([](const MppiSettings& s) { return enum_value(s.uncertainty_distribution); }),
                                        enum_value(UncertaintyDistribution::kUniform)};
  t["mppi.parameter_samples"] = {"6", m([](const MppiSettings& s) { return Values{double(s.parameter_samples)}; }), {6},
                                 "uncertainty_ea = 0.1\n"};
  t["mppi.risk"] = {"\"cvar\"", m([](const MppiSettings& s) { return enum_value(s.risk); }), enum_value(UncertaintyRisk::kCvar)};
  t["mppi.cvar_alpha"] = {"0.6", m([](const MppiSettings& s) { return Values{s.cvar_alpha}; }), {0.6}};
  // [lmpc] reaches lmpc (and, under [lmpc_l1], lmpc-l1); [lmpc_l1] reaches lmpc-l1.
  add_lmpc_cases(t, "lmpc", lmpc_of);
  add_lmpc_cases(t, "lmpc_l1", lmpc_l1_of);
  t["lmpc_l1.q_l1"] = {"500", [](const ScenarioFile& f) { return Values{lmpc_l1_of(f).q_l1}; }, {500}};
  t["lmpc_l1.l1_regularization"] = {"1e-5", [](const ScenarioFile& f) { return Values{lmpc_l1_of(f).l1_regularization}; }, {1e-5}};
  // [pi].
  auto p = [](auto get) { return [get](const ScenarioFile& f) { return get(read_pi_settings(f)); }; };
  t["pi.kp"] = {"[1, 2, 3]", p([](const PiSettings& s) { return s.kp; }), {1, 2, 3}};
  t["pi.ki"] = {"[4, 5, 6]", p([](const PiSettings& s) { return s.ki; }), {4, 5, 6}};
  t["pi.kv"] = {"[7, 8, 9]", p([](const PiSettings& s) { return s.kv; }), {7, 8, 9}};
  t["pi.u_min"] = {"[-10, -11, -12]", p([](const PiSettings& s) { return cat({s.u_min, s.u_max}); }), {-10, -11, -12, 50}};
  t["pi.u_max"] = {"[10, 11, 12]", p([](const PiSettings& s) { return cat({s.u_min, s.u_max}); }), {-50, 10, 11, 12}};
  t["pi.torque_limits"] = {"false", p([](const PiSettings& s) { return Values{double(s.u_min.size() + s.u_max.size())}; }), {0}};
  t["pi.anti_windup"] = {"\"clamping\"", p([](const PiSettings& s) { return enum_value(s.anti_windup); }), enum_value(AntiWindup::kClamping)};
  t["pi.tracking_time"] = {"0.3", p([](const PiSettings& s) { return Values{s.tracking_time}; }), {0.3}};
  t["pi.feed_forward"] = {"false", p([](const PiSettings& s) { return flag(s.feed_forward); }), {0}};
  // [quality].
  auto q = [](auto get) { return [get](const ScenarioFile& f) { return get(read_quality_settings(f)); }; };
  t["quality.criterion"] = {"\"band\"", q([](const QualitySettings& s) { return enum_value(s.criterion); }), enum_value(Criterion::kBand)};
  t["quality.band"] = {"[0.7, 0.8, 0.9]", q([](const QualitySettings& s) { return s.band.width; }), {0.7, 0.8, 0.9}};
  t["quality.band_unit"] = {"\"%\"", q([](const QualitySettings& s) { return flag(s.band.percent); }), {1}};
  t["quality.t_min"] = {"5", q([](const QualitySettings& s) { return Values{s.t_min}; }), {5}};
  t["quality.t_max"] = {"60", q([](const QualitySettings& s) { return Values{s.t_max}; }), {60}};
  t["quality.p"] = {"4", q([](const QualitySettings& s) { return Values{double(s.p)}; }), {4}};
  t["quality.scale"] = {"2", q([](const QualitySettings& s) { return Values{s.scale}; }), {2}};
  t["quality.weight"] = {"10", q([](const QualitySettings& s) { return Values{s.weight}; }), {10}};
  t["quality.lmpc_dead_zone"] = {"true", q([](const QualitySettings& s) { return flag(s.lmpc_dead_zone); }), {1}};
  t["quality.lmpc_exact"] = {"true", q([](const QualitySettings& s) { return flag(s.lmpc_exact); }), {1}, "criterion = \"limits\"\n"};
  // [estimator].
  auto e = [](auto get) { return [get](const ScenarioFile& f) { return get(read_estimator_settings(f)); }; };
  t["estimator.tension_sigma"] = {"[0.1, 0.2, 0.3]", e([](const EstimatorSettings& s) { return s.tension_sigma; }), {0.1, 0.2, 0.3}};
  t["estimator.speed_sigma"] = {"[2e-4, 3e-4, 4e-4]", e([](const EstimatorSettings& s) { return s.speed_sigma; }), {2e-4, 3e-4, 4e-4}};
  t["estimator.tension_process_sigma"] = {"0.2", e([](const EstimatorSettings& s) { return Values{s.tension_process_sigma}; }), {0.2}};
  t["estimator.speed_process_scale"] = {"2", e([](const EstimatorSettings& s) { return Values{s.speed_process_scale}; }), {2}};
  t["estimator.disturbance_sigma"] = {"0.3", e([](const EstimatorSettings& s) { return Values{s.disturbance_sigma}; }), {0.3}};
  t["estimator.offset_sigma"] = {"2e-5", e([](const EstimatorSettings& s) { return Values{s.offset_sigma}; }), {2e-5}};
  t["estimator.output_offset"] = {"false", e([](const EstimatorSettings& s) { return flag(s.output_offset); }), {0}};
  // [effects.*]: the plant's LineEffects. A section given is on unless enabled = false.
  t["effects.slack.enabled"] = {"false", [](const ScenarioFile& f) { return flag(effects_of(f).slack.enabled); }, {0}};
  t["effects.drive.rate_limit"] = {"[10, 20, 30]", [](const ScenarioFile& f) { return effects_of(f).drive.rate_limit; }, {10, 20, 30}};
  t["effects.drive.lag"] = {"[0.01, 0.02, 0.03]", [](const ScenarioFile& f) { return effects_of(f).drive.lag; }, {0.01, 0.02, 0.03}};
  t["effects.drive.delay"] = {"true", [](const ScenarioFile& f) { return flag(effects_of(f).drive.delay); }, {1}};
  t["effects.measurement.tension_sigma"] = {"[0.1, 0.2, 0.3]", [](const ScenarioFile& f) { return effects_of(f).measurement.tension_sigma; },
                                            {0.1, 0.2, 0.3}};
  t["effects.measurement.encoder_counts"] = {"[1024, 2048, 4096]",
                                             [](const ScenarioFile& f) { return effects_of(f).measurement.encoder_counts; },
                                             {1024, 2048, 4096}};
  auto rw = [](auto get) { return [get](const ScenarioFile& f) { return get(effects_of(f).rewind); }; };
  t["effects.rewind.enabled"] = {"false", rw([](const RewindSettings& s) { return flag(s.enabled); }), {0}};
  t["effects.rewind.thickness"] = {"2e-4", rw([](const RewindSettings& s) { return Values{s.thickness}; }), {2e-4}};
  t["effects.rewind.density"] = {"1000", rw([](const RewindSettings& s) { return Values{s.density}; }), {1000}};
  t["effects.rewind.width"] = {"0.2", rw([](const RewindSettings& s) { return Values{s.width}; }), {0.2}};
  t["effects.rewind.core_radius"] = {"0.03", rw([](const RewindSettings& s) { return Values{s.core_radius, s.radius}; }), {0.03, 0.03}};
  t["effects.rewind.core_inertia"] = {"0.5", rw([](const RewindSettings& s) { return Values{s.core_inertia}; }), {0.5}};
  t["effects.rewind.radius"] = {"0.06", rw([](const RewindSettings& s) { return Values{s.core_radius, s.radius}; }), {0.04, 0.06}};
  auto bl = [](auto get) { return [get](const ScenarioFile& f) { return get(effects_of(f).backlash); }; };
  t["effects.backlash.rollers"] = {"[1, 3]", bl([](const BacklashSettings& s) { return Values(s.rollers.begin(), s.rollers.end()); }),
                                   {1, 3}, "", false};
  t["effects.backlash.gap"] = {"0.01", bl([](const BacklashSettings& s) { return Values{s.gap}; }), {0.01}, "rollers = [2]\n"};
  t["effects.backlash.stiffness"] = {"2000", bl([](const BacklashSettings& s) { return Values{s.stiffness}; }), {2000}, "rollers = [2]\n"};
  t["effects.backlash.damping"] = {"7", bl([](const BacklashSettings& s) { return Values{s.damping}; }), {7}, "rollers = [2]\n"};
  t["effects.backlash.motor_fraction"] = {"0.2", bl([](const BacklashSettings& s) { return Values{s.motor_fraction}; }), {0.2},
                                          "rollers = [2]\n"};
  t["effects.backlash.motor_encoder"] = {"true", bl([](const BacklashSettings& s) { return flag(s.motor_encoder); }), {1},
                                         "rollers = [2]\n"};
  // [layout.*]: the plant's LineLayout (docs/model.md "Line layouts").
  auto dn = [](auto get) { return [get](const ScenarioFile& f) { return get(f.scenario.plant.layout.dancer); }; };
  const char* span2 = "span = 2\n";
  t["layout.dancer.span"] = {"2", dn([](const DancerSettings& s) { return Values{double(s.span), s.load}; }), {2, 40}, "", false};
  t["layout.dancer.mass"] = {"7", dn([](const DancerSettings& s) { return Values{s.mass}; }), {7}, span2};
  t["layout.dancer.damping"] = {"90", dn([](const DancerSettings& s) { return Values{s.damping}; }), {90}, span2};
  t["layout.dancer.stiffness"] = {"300", dn([](const DancerSettings& s) { return Values{s.stiffness}; }), {300}, span2};
  t["layout.dancer.load"] = {"50", dn([](const DancerSettings& s) { return Values{s.load}; }), {50}, span2};
  t["layout.dancer.travel"] = {"0.1", dn([](const DancerSettings& s) { return Values{s.travel}; }), {0.1}, span2};
  t["layout.dancer.position"] = {"0.01", dn([](const DancerSettings& s) { return Values{s.position}; }), {0.01}, span2};
  auto uw = [](auto get) { return [get](const ScenarioFile& f) { return get(f.scenario.plant.layout.unwind); }; };
  t["layout.unwind.enabled"] = {"false", uw([](const UnwindSettings& s) { return flag(s.enabled); }), {0}};
  t["layout.unwind.radius"] = {"0.3", uw([](const UnwindSettings& s) { return Values{s.radius}; }), {0.3}};
  t["layout.unwind.core_radius"] = {"0.05", uw([](const UnwindSettings& s) { return Values{s.core_radius}; }), {0.05}};
  t["layout.unwind.core_inertia"] = {"0.2", uw([](const UnwindSettings& s) { return Values{s.core_inertia}; }), {0.2}};
  t["layout.unwind.thickness"] = {"3e-4", uw([](const UnwindSettings& s) { return Values{s.thickness}; }), {3e-4}};
  t["layout.unwind.density"] = {"900", uw([](const UnwindSettings& s) { return Values{s.density}; }), {900}};
  t["layout.unwind.width"] = {"0.3", uw([](const UnwindSettings& s) { return Values{s.width}; }), {0.3}};
  t["layout.unwind.friction"] = {"3", uw([](const UnwindSettings& s) { return Values{s.friction}; }), {3}};
  t["layout.unwind.bandwidth"] = {"35", uw([](const UnwindSettings& s) { return Values{s.bandwidth}; }), {35}};
  t["layout.unwind.damping_ratio"] = {"0.9", uw([](const UnwindSettings& s) { return Values{s.damping_ratio}; }), {0.9}};
  t["layout.unwind.integral_time"] = {"2", uw([](const UnwindSettings& s) { return Values{s.integral_time}; }), {2}};
  t["layout.unwind.torque_max"] = {"30", uw([](const UnwindSettings& s) { return Values{s.torque_max}; }), {30}};
  auto rl = [](auto get) { return [get](const ScenarioFile& f) { return get(f.scenario.plant.layout.rewind); }; };
  t["layout.rewind.enabled"] = {"false", rl([](const RewindLoopSettings& s) { return flag(s.enabled); }), {0}};
  t["layout.rewind.bandwidth"] = {"35", rl([](const RewindLoopSettings& s) { return Values{s.bandwidth}; }), {35}};
  t["layout.rewind.damping_ratio"] = {"0.9", rl([](const RewindLoopSettings& s) { return Values{s.damping_ratio}; }), {0.9}};
  t["layout.rewind.integral_time"] = {"2", rl([](const RewindLoopSettings& s) { return Values{s.integral_time}; }), {2}};
  t["layout.rewind.torque_max"] = {"30", rl([](const RewindLoopSettings& s) { return Values{s.torque_max}; }), {30}};
  auto ld = [](auto get) { return [get](const ScenarioFile& f) { return get(f.scenario.plant.layout.lead); }; };
  t["layout.lead.roller"] = {"2", ld([](const LeadRollSettings& s) { return Values{double(s.roller)}; }), {2}, "", false};
  t["layout.lead.bandwidth"] = {"35", ld([](const LeadRollSettings& s) { return Values{s.bandwidth}; }), {35}, "roller = 1\n"};
  t["layout.lead.torque_max"] = {"30", ld([](const LeadRollSettings& s) { return Values{s.torque_max}; }), {30}, "roller = 1\n"};
  // The scenario's own sections: [line] and [reference] replace kBase's (base: the rest of the file).
  const std::string ref3 = "[reference]\nv0 = 0.01\ntension = 30\n", line3 = "[line]\nn = 3\n";
  auto ln = [](auto get) { return [get](const ScenarioFile& f) { return get(f.scenario.line); }; };
  const char* n3 = "n = 3\n";
  t["line.n"] = {"4", ln([](const LineParams& lp) { return Values{double(lp.n())}; }), {4}, "", true, "", ref3};
  t["line.E"] = {"3e8", ln([](const LineParams& lp) { return lp.E; }), repeat(3e8, 3), n3, true, "", ref3};
  t["line.A"] = {"2e-5", ln([](const LineParams& lp) { return lp.A; }), repeat(2e-5, 3), n3, true, "", ref3};
  t["line.EA"] = {"3000", ln([](const LineParams& lp) { return cat({lp.E, lp.A}); }), cat({repeat(3000, 3), repeat(1, 3)}), n3,
                  true, "", ref3};
  t["line.L"] = {"1.5", ln([](const LineParams& lp) { return lp.L; }), repeat(1.5, 3), n3, true, "", ref3};
  t["line.R"] = {"0.05", ln([](const LineParams& lp) { return lp.R; }), repeat(0.05, 3), n3, true, "", ref3};
  t["line.J"] = {"[1.1, 1.2, 1.3]", ln([](const LineParams& lp) { return lp.J; }), {1.1, 1.2, 1.3}, n3, true, "", ref3};
  t["line.f"] = {"5", ln([](const LineParams& lp) { return lp.f; }), repeat(5, 3), n3, true, "", ref3};
  t["line.b"] = {"0.02", ln([](const LineParams& lp) { return lp.b; }), repeat(0.02, 3), n3, true, "", ref3};
  auto sm = [](auto get) { return [get](const ScenarioFile& f) { return get(f.scenario); }; };
  t["simulation.dt"] = {"0.02", sm([](const Scenario& s) { return Values{s.dt}; }), {0.02}};
  t["simulation.duration"] = {"4", sm([](const Scenario& s) { return Values{s.duration}; }), {4}};
  t["simulation.event_time"] = {"0.7", sm([](const Scenario& s) { return Values{s.event_time}; }), {0.7}};
  t["simulation.seed"] = {"9", sm([](const Scenario& s) { return Values{double(s.plant.seed)}; }), {9}};
  t["simulation.preview"] = {"true", sm([](const Scenario& s) { return flag(s.preview); }), {1}};
  auto pl = [](auto get) { return [get](const ScenarioFile& f) { return get(f.scenario.plant); }; };
  t["plant.integrator"] = {"\"rk4\"", pl([](const PlantOptions& o) { return enum_value(o.integrator); }),
                           enum_value(Integrator::kRk4)};
  t["plant.substeps"] = {"4", pl([](const PlantOptions& o) { return Values{double(o.substeps)}; }), {4}};
  t["plant.noise"] = {"false", pl([](const PlantOptions& o) { return flag(o.noise); }), {0}};
  t["plant.line"] = {"{ J = 1.2 }", pl([](const PlantOptions& o) { return o.params ? o.params->J : Values{-1}; }),
                     repeat(1.2, 3)};
  t["reference.v0"] = {"0.02", sm([](const Scenario& s) { return Values{s.v0.at(0)}; }), {0.02}, "", true, "", line3};
  t["reference.tension"] = {"[31, 20, 25]", sm([](const Scenario& s) {
                              Values v;
                              for (const Schedule& x : s.tension) v.push_back(x.at(0));
                              return v;
                            }),
                            {31, 20, 25}, "", true, "", line3};
  auto x0 = sm([](const Scenario& s) { return s.x0 ? of(*s.x0) : Values{-1}; });
  t["initial.state"] = {"\"given\"", x0, {}, "", true, "is required when the initial state is given"};
  t["initial.T"] = {"[30, 20, 25]", x0, {30, 20, 25, 0.01, 0.02, 0.03}, "v = [0.01, 0.02, 0.03]\n"};
  t["initial.v"] = {"[0.01, 0.02, 0.03]", x0, {30, 20, 25, 0.01, 0.02, 0.03}, "T = [30, 20, 25]\n"};
  return t;
}

bool same_values(const Values& a, const Values& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (!(std::abs(a[i] - b[i]) <= 1e-12 * std::max(1.0, std::abs(b[i])))) return false;
  return true;
}
std::string text_of(const Values& v) {
  std::ostringstream s;
  s.precision(12);
  s << "{";
  for (std::size_t i = 0; i < v.size(); ++i) s << (i ? ", " : "") << v[i];
  return s.str() + "}";
}
// The probe's reading of a file, or "error: ..." if a reader refused it.
ScenarioFile file_of(const KeyCase& c, const std::string& text) {
  return c.base.empty() ? scenario(text) : parse_scenario(c.base + text, "s.toml");
}
std::string reading(const KeyCase& c, const std::string& text) {
  try {
    return text_of(c.probe(file_of(c, text)));
  } catch (const std::exception& e) {
    return std::string("error: ") + e.what();
  }
}

// The keys of a section's table (`r2r keys SECTION`, the docs' table).
std::vector<std::string> table_keys(const std::string& section) {
  std::vector<std::string> keys;
  std::istringstream rows(settings_keys_markdown(section));
  std::string row;
  std::getline(rows, row);
  std::getline(rows, row);  // header and rule
  while (std::getline(rows, row)) {
    const std::size_t a = row.find('`'), b = row.find('`', a + 1);  // | `key` | ...
    if (a == std::string::npos || b == std::string::npos) {
      ADD_FAILURE() << "row without a key: " << row;
      continue;
    }
    keys.push_back(row.substr(a + 1, b - a - 1));
  }
  return keys;
}

// The flag's text for a key's TOML value: the flag word whose value it is (--cost quadratic+l1 for
// [cost] l1 = true), a choice without its quotes, else the text itself.
std::string flag_text_of(const RunFlag& rf, const std::string& kind, const std::string& toml_value) {
  if (rf.type != RunFlag::Type::kChoice) return toml_value;
  for (const std::string& word : rf.choices) {
    const std::optional<SectionValue> v = flag_section_value(rf, word, parse_controller_kind(kind), rf.flag);
    if (v && v->toml_value == toml_value) return word;
  }
  ADD_FAILURE() << rf.flag << ": no word of the flag gives " << toml_value;
  return toml_value;
}
// A kind that reads the section (the flag of a key several sections have lands in the kind's own).
std::string kind_reading(const std::string& section) {
  return section == "lmpc" ? "lmpc" : section == "lmpc_l1" ? "lmpc-l1" : section == "pi" ? "pi" : "mppi";
}

TEST(SettingsSchema, EveryDocumentedKeyIsRead) {
  const std::map<std::string, KeyCase> cases = key_cases();
  std::set<std::string> documented, as_flag;
  int set_outside = 0;
  for (const std::string& section : settings_sections())
    for (const std::string& key : table_keys(section)) {
      const std::string name = section + "." + key;
      documented.insert(name);
      const auto it = cases.find(name);
      if (it == cases.end()) {
        ADD_FAILURE() << name << " is documented but has no case here: add the value and where it must land";
        continue;
      }
      const KeyCase& c = it->second;
      const std::string head = "[" + section + "]\n" + c.context;
      const std::string with = head + key + " = " + c.value + "\n";
      const std::string without = c.section_in_base ? head : "";
      SCOPED_TRACE(with);
      // The flag of this key, if it is one (its `flag` column): `r2r run --<flag>`, a suite row's key,
      // a Python keyword.
      const RunFlag* key_flag = nullptr;
      for (const RunFlag& rf : run_flags())
        for (const auto& [fs, fk] : flag_keys_of(rf.name))
          if (fs == section && fk == key) key_flag = &rf;
      if (!c.refused.empty()) {
        EXPECT_NE(reading(c, with).find(c.refused), std::string::npos) << name << ": " << reading(c, with);
        if (key_flag) as_flag.insert(name);  // refused as a key (a missing backend): its flag too (EveryRunFlagReachesItsSettings)
        continue;
      }
      EXPECT_EQ(reading(c, with), text_of(c.want)) << name << " does not reach its setting";
      EXPECT_NE(reading(c, without), text_of(c.want)) << name << ": the value is the default: the case cannot see it ignored";
      // A controller-section key set from outside the file (`r2r run --set`, Python keywords and
      // sections=, suite rows: io::with_section_values) lands where the file's key lands.
      const auto& ctrl = controller_sections();
      if (std::find(ctrl.begin(), ctrl.end(), section) != ctrl.end()) {
        try {
          const ScenarioFile set = with_section_values(file_of(c, without), {{section, key, c.value}}, "--set");
          EXPECT_TRUE(same_values(c.probe(set), c.want)) << name << " set from outside the file: " << text_of(c.probe(set));
          ++set_outside;
        } catch (const std::exception& e) {
          ADD_FAILURE() << name << " set from outside the file: " << e.what();
        }
      }
      // A key that is a flag is reachable as that flag, for a kind that reads its section, and
      // lands in the same setting.
      if (key_flag) {
        as_flag.insert(name);
        try {
          const std::string kind = kind_reading(section);
          const std::optional<SectionValue> v =
              flag_section_value(*key_flag, flag_text_of(*key_flag, kind, c.value), parse_controller_kind(kind), key_flag->flag);
          ASSERT_TRUE(v.has_value()) << name << ": " << key_flag->flag << " does not apply to " << kind;
          EXPECT_EQ(v->section + "." + v->key, name) << key_flag->flag << " for " << kind;
          const ScenarioFile set = with_section_values(file_of(c, without), {*v}, key_flag->flag);
          EXPECT_TRUE(same_values(c.probe(set), c.want)) << name << " set by " << key_flag->flag << ": " << text_of(c.probe(set));
        } catch (const std::exception& e) {
          ADD_FAILURE() << name << " set by its flag " << key_flag->flag << ": " << e.what();
        }
      }
      try {
        EXPECT_TRUE(same_values(c.probe(file_of(c, with)), c.want)) << name;
      } catch (const std::exception& e) {
        ADD_FAILURE() << name << ": " << e.what();
      }
    }
  for (const auto& [name, c] : cases) EXPECT_TRUE(documented.count(name)) << name << " has a case but is not in the key tables";
  EXPECT_GT(documented.size(), 100u);
  EXPECT_GT(set_outside, 60);
  // Every key with a flag was walked as a flag too (none is missing from the tables' walk).
  std::size_t flag_keys = 0;
  for (const RunFlag& rf : run_flags())
    for (const auto& [fs, fk] : flag_keys_of(rf.name)) {
      ++flag_keys;
      EXPECT_TRUE(as_flag.count(fs + "." + fk)) << rf.flag << " sets " << fs << "." << fk << ", which the walk did not reach";
    }
  EXPECT_EQ(as_flag.size(), flag_keys);
  EXPECT_GE(flag_keys, 17u);  // 11 of [mppi], 2 each of [lmpc] and [lmpc_l1], [controller] model_substeps, [cost] l1
}

// Every `r2r run` flag (also a suite row key and a Python keyword) reaches the settings of the
// controllers it names: a section value of the kind's section (flag_section_value), read by the
// readers (MPPI) or the factory (LMPCs).
TEST(SettingsSchema, EveryRunFlagReachesItsSettings) {
  using FileFor = std::function<ScenarioFile(const std::string& kind)>;  // the file a kind sees
  struct FlagCase {
    std::string text;
    std::function<Values(const FileFor&)> probe;
    Values want;
    std::string file = {};  // sections the scenario needs for this flag
  };
  auto m = [](auto get) { return [get](const FileFor& f) { return get(mppi_of(f("mppi"))); }; };
  auto lmpcs = [](auto get) {
    return [get](const FileFor& f) {
      return cat({get(as<LmpcController>(make_controller("lmpc", f("lmpc"))).settings()),
                  get(as<LmpcController>(make_controller("lmpc-l1", f("lmpc-l1"))).settings())});
    };
  };
  const std::map<std::string, FlagCase> cases = {
      {"samples", {"1234", m([](const MppiSettings& s) { return Values{double(s.samples)}; }), {1234}}},
      {"horizon",
       {"5",
        [](const FileFor& f) {
          return cat({{double(mppi_of(f("mppi")).horizon)},
                      {double(as<LmpcController>(make_controller("lmpc", f("lmpc"))).settings().horizon)},
                      {double(as<LmpcController>(make_controller("lmpc-l1", f("lmpc-l1"))).settings().horizon)}});
        },
        {5, 5, 5}}},
      {"lambda", {"2.5", m([](const MppiSettings& s) { return Values{s.lambda}; }), {2.5}}},
      {"nu", {"0.5", m([](const MppiSettings& s) { return Values{s.nu}; }), {0.5}}},
      {"iterations", {"3", m([](const MppiSettings& s) { return Values{double(s.iterations)}; }), {3}}},
      {"threads", {"2", m([](const MppiSettings& s) { return Values{double(s.threads)}; }), {2}}},
      {"normals", {"icdf16", m([](const MppiSettings& s) { return enum_value(s.normals); }), enum_value(NormalTransform::kIcdf16)}},
      {"backend",
       {"cuda",
        [](const FileFor& f) {
          try {
            return enum_value(mppi_of(f("mppi")).backend);
          } catch (const ConfigError& e) {  // a build without the CUDA backend refuses it
            return Values{std::string(e.what()).find("no CUDA backend") != std::string::npos ? -1.0 : -2.0};
          }
        },
        mppi_cuda_compiled() ? enum_value(MppiBackend::kCuda) : Values{-1.0}}},
      {"target_ess", {"70", m([](const MppiSettings& s) { return Values{s.target_ess}; }), {70}}},
      {"r_follows_temperature",
       {"true", m([](const MppiSettings& s) { return flag(s.r_follows_temperature); }), {1}, "[mppi]\ntarget_ess = 50\n"}},
      {"on_collapse",
       {"ess_temperature", m([](const MppiSettings& s) { return enum_value(s.on_collapse); }), enum_value(CollapseRemedy::kEssTemperature)}},
      {"r_scale", {"4", lmpcs([](const LmpcSettings& s) { return Values{s.r_scale}; }), {4, 4}}},
      {"model_substeps",
       {"3",
        [](const FileFor& f) {
          return Values{double(as<MppiController>(make_controller("mppi", f("mppi"))).settings().model_substeps),
                        double(as<LmpcController>(make_controller("lmpc", f("lmpc"))).settings().model_substeps),
                        double(as<LmpcController>(make_controller("lmpc-l1", f("lmpc-l1"))).settings().model_substeps)};
        },
        {3, 3, 3}}},
      {"cost",
       {"quadratic+l1",
        [](const FileFor& f) {
          MppiSettings s;
          CostSpec c;
          read_mppi_config(f("mppi"), s, c);
          return flag(term_named(c, "l1_tension") != nullptr);
        },
        {1}}},
  };
  std::set<std::string> flags;
  for (const RunFlag& rf : run_flags()) {
    flags.insert(rf.name);
    const auto it = cases.find(rf.name);
    if (it == cases.end()) {
      ADD_FAILURE() << rf.flag << " has no case here";
      continue;
    }
    SCOPED_TRACE(rf.flag + " " + it->second.text);
    const ScenarioFile base = scenario(it->second.file);
    const FileFor with = [&](const std::string& kind) {
      const std::optional<SectionValue> v = flag_section_value(rf, it->second.text, parse_controller_kind(kind), rf.flag);
      EXPECT_TRUE(v.has_value()) << rf.flag << " does not apply to " << kind;
      return v ? with_section_values(base, {*v}, rf.flag) : base;
    };
    const FileFor without = [&](const std::string&) { return base; };
    EXPECT_EQ(text_of(it->second.probe(with)), text_of(it->second.want)) << rf.flag << " does not reach its setting";
    EXPECT_NE(text_of(it->second.probe(without)), text_of(it->second.want)) << rf.flag << ": the value is the default";
  }
  for (const auto& [name, c] : cases) EXPECT_TRUE(flags.count(name)) << name << " has a case but is no flag";
}

}  // namespace
}  // namespace r2r::io
