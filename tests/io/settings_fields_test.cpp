// The public view of the key tables (include/r2r/io/settings_fields.hpp), which the Python settings
// classes walk: every key of a table is in its struct's view unless its reader reads it by hand
// (a short, named list), each view entry is a documented key (`r2r keys`, the docs' tables), and its
// set keeps the table's rule and type. That each attribute's value reaches the struct the way the
// file's key does is tests/python/test_settings_classes.py's (through make_controller).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/estimator.hpp"
#include "r2r/io/controller_settings.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/scenario_tables.hpp"
#include "r2r/io/settings_fields.hpp"
#include "r2r/io/settings_keys.hpp"
#include "r2r/line_effects.hpp"
#include "r2r/line_layout.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/pi.hpp"
#include "r2r/plant.hpp"
#include "r2r/quality.hpp"
#include "r2r/simulation.hpp"

namespace r2r::io {
namespace {

// Keys their section's reader reads by hand (no field in the struct: a [controller] fallback, two
// keys filling one field, a count or a table, an optional number, a rule joining two keys, a
// default from another section). Python binds the struct fields behind them by hand
// (tests/python/test_settings_classes.py and test_scenario_views.py check each is an attribute
// whose value lands where the file's key does). [reference] and [initial] (schedules and states,
// read by hand) have no struct of their own: kScenarioTables below walks them.
const std::map<std::string, std::set<std::string>> kHandRead = {
    {"mppi", {"u_min", "u_max", "torque_limits"}},
    {"lmpc", {"q_tension", "q_velocity", "u_min", "u_max", "torque_limits"}},
    {"lmpc_l1", {"q_tension", "q_velocity", "u_min", "u_max", "torque_limits"}},
    {"pi", {"u_min", "u_max", "torque_limits"}},
    {"line", {"n", "EA"}},
    {"plant", {"line"}},
    {"simulation", {}},
    {"controller", {}},
    {"cost", {"q_l1", "band", "t_min", "t_max"}},
    {"quality", {"t_max"}},
    {"estimator", {}},
    {"effects.slack", {}},
    {"effects.drive", {}},
    {"effects.measurement", {}},
    {"effects.rewind", {"radius"}},
    {"effects.backlash", {"rollers"}},
    {"layout.dancer", {"load"}},
    {"layout.unwind", {"radius"}},
    {"layout.rewind", {}},
    {"layout.lead", {}},
};
// Sections with no struct view ([reference], [initial]: every key read by hand into Scenario::v0,
// tension and x0; Python's sc.reference / sc.initial write a key as the file's TOML and read it with
// io::read_reference_initial, tests/python/test_reference_initial.py). With no settings_fields to
// walk, the walk proves each key by its value: one case per key of the section's table (a new key
// fails ScenarioTablesHaveACasePerKey until it has one), whose table text the file's reader reads
// into the Scenario differently from the scenario without it, and read_reference_initial (what the
// Python setters use) reads onto that scenario to the same Scenario.
struct TableCase {
  std::string section, key;
  std::string table;  ///< the section's table text with the key
};
const std::vector<TableCase> kScenarioTables = {
    {"reference", "v0", "v0 = { times = [0.0, 0.5], values = [0.01, 0.2] }"},
    {"reference", "tension", "tension = [31.0, { step_at = 0.5, from = 30.0, to = 40.0 }, 33.0]"},
    {"initial", "state", "state = \"given\"\nT = [30.0, 30.0, 30.0]\nv = [0.01, 0.01, 0.01]"},
    {"initial", "T", "T = [31.0, 32.0, 33.0]\nv = [0.01, 0.01, 0.01]"},
    {"initial", "v", "T = [30.0, 30.0, 30.0]\nv = [0.02, 0.03, 0.04]"},
};
// The sections walked by their cases (no struct view): [reference], [initial].
std::set<std::string> cased_sections() {
  std::set<std::string> out;
  for (const TableCase& c : kScenarioTables) out.insert(c.section);
  return out;
}

const char* kTablesBase =
    "[line]\nn = 3\n[simulation]\nduration = 1.0\n[reference]\nv0 = 0.01\ntension = 30.0\n";

bool same_schedule(const Schedule& a, const Schedule& b) { return a.times() == b.times() && a.values() == b.values(); }
bool same_tables(const Scenario& a, const Scenario& b) {
  if (!same_schedule(a.v0, b.v0) || a.tension.size() != b.tension.size() || a.x0.has_value() != b.x0.has_value())
    return false;
  for (std::size_t i = 0; i < a.tension.size(); ++i)
    if (!same_schedule(a.tension[i], b.tension[i])) return false;
  return !a.x0 || *a.x0 == *b.x0;
}

template <class S>
std::set<std::string> view_keys(const std::string& section) {
  std::set<std::string> keys;
  for (const SettingsField<S>& f : settings_fields<S>())
    if (f.section == section) keys.insert(f.key);
  return keys;
}

// The table's keys of `section` = the view's (of that section) plus the hand-read ones, and every
// view entry is a row of the section's documented table.
template <class S>
void expect_view_is_the_table(const std::vector<std::string>& sections) {
  std::set<std::string> documented_sections;
  for (const std::string& section : sections) {
    SCOPED_TRACE(section);
    const std::vector<std::string> table = settings_section_keys(section);
    std::set<std::string> expected;
    for (const std::string& k : table)
      if (!kHandRead.at(section).count(k)) expected.insert(k);
    std::set<std::string> got = view_keys<S>(section);
    if (section == "lmpc_l1")  // [lmpc_l1]'s table repeats [lmpc]'s keys; the view names them by [lmpc]
      for (const std::string& k : view_keys<S>("lmpc")) got.insert(k);
    EXPECT_EQ(got, expected) << "a key without a field must be bound by hand in Python and listed in kHandRead";
    for (const std::string& k : kHandRead.at(section))
      EXPECT_NE(std::find(table.begin(), table.end(), k), table.end()) << section << "." << k << " is no longer in the table";
    documented_sections.insert(section);
  }
  for (const SettingsField<S>& f : settings_fields<S>()) {
    EXPECT_TRUE(documented_sections.count(f.section)) << f.section << "." << f.key;
    EXPECT_FALSE(f.rule.empty()) << f.key;
    EXPECT_EQ(f.rule.find('`'), std::string::npos) << f.key << ": " << f.rule;
    EXPECT_TRUE(f.get && f.set) << f.key;
  }
}

TEST(SettingsFields, EveryKeyOfTheTablesIsInTheView) {
  expect_view_is_the_table<MppiSettings>({"mppi"});
  expect_view_is_the_table<LmpcSettings>({"lmpc", "lmpc_l1"});
  expect_view_is_the_table<PiSettings>({"pi"});
  expect_view_is_the_table<LineParams>({"line"});
  expect_view_is_the_table<PlantOptions>({"plant"});
  expect_view_is_the_table<Scenario>({"simulation"});
  expect_view_is_the_table<SharedSettings>({"controller"});
  expect_view_is_the_table<CostSettings>({"cost"});
  expect_view_is_the_table<QualitySettings>({"quality"});
  expect_view_is_the_table<EstimatorSettings>({"estimator"});
  expect_view_is_the_table<SlackSettings>({"effects.slack"});
  expect_view_is_the_table<DriveSettings>({"effects.drive"});
  expect_view_is_the_table<MeasurementSettings>({"effects.measurement"});
  expect_view_is_the_table<RewindSettings>({"effects.rewind"});
  expect_view_is_the_table<BacklashSettings>({"effects.backlash"});
  expect_view_is_the_table<DancerSettings>({"layout.dancer"});
  expect_view_is_the_table<UnwindSettings>({"layout.unwind"});
  expect_view_is_the_table<RewindLoopSettings>({"layout.rewind"});
  expect_view_is_the_table<LeadRollSettings>({"layout.lead"});
  EXPECT_GT(settings_fields<MppiSettings>().size(), 25u);
}

// Every section with a key table (settings_sections(), the list `r2r keys` and the docs walk) is
// one of the views above or a named section with no struct: a new section fails here until it has
// a view (and so a Python class and scenario attributes) or is listed.
TEST(SettingsFields, EverySectionWithATableHasAView) {
  const std::vector<std::string> sections = settings_sections();
  for (const std::string& section : sections)
    EXPECT_TRUE(kHandRead.count(section) || cased_sections().count(section))
        << "[" << section << "] has a key table but no settings_fields view nor kScenarioTables cases in this test (and so no Python attributes)";
  for (const auto& [section, keys] : kHandRead)
    EXPECT_NE(std::find(sections.begin(), sections.end(), section), sections.end()) << section << " has no table any more";
  EXPECT_EQ(sections.size(), kHandRead.size() + cased_sections().size());
}

TEST(SettingsFields, ScenarioTablesHaveACasePerKey) {
  EXPECT_EQ(cased_sections(), (std::set<std::string>{"reference", "initial"}));
  for (const std::string& section : cased_sections()) {
    SCOPED_TRACE(section);
    const std::vector<std::string> table = settings_section_keys(section);
    std::set<std::string> cased;
    for (const TableCase& c : kScenarioTables)
      if (c.section == section) cased.insert(c.key);
    EXPECT_EQ(cased, std::set<std::string>(table.begin(), table.end())) << "a key of [" << section << "] without a case";
  }
}

TEST(SettingsFields, ScenarioTableKeysAreReadByTheFileAndThePythonReader) {
  const Scenario base = parse_scenario(kTablesBase, "base.toml").scenario;
  for (const TableCase& c : kScenarioTables) {
    SCOPED_TRACE(c.section + "." + c.key);
    const std::string text = std::string(kTablesBase) + (c.section == "reference" ? "" : "[initial]\n" + c.table + "\n");
    std::string file_text = text;
    if (c.section == "reference") {  // the base's [reference] with the key replaced
      file_text = "[line]\nn = 3\n[simulation]\nduration = 1.0\n[reference]\n" + c.table +
                  (c.key == "v0" ? "\ntension = 30.0\n" : "\nv0 = 0.01\n");
    }
    const Scenario from_file = parse_scenario(file_text, "case.toml").scenario;
    EXPECT_FALSE(same_tables(from_file, base)) << "the key's value did not reach the Scenario";
    Scenario from_python = base;
    read_reference_initial("[" + c.section + "]\n" + c.table + "\n", "Scenario." + c.section + "." + c.key, from_python);
    EXPECT_TRUE(same_tables(from_python, from_file));
  }
  // [initial] state is read: "given" needs T and v, a misspelling is refused; "equilibrium" drops a
  // given state in read_reference_initial (the Python setter's whole-table write).
  Scenario sc = base;
  EXPECT_THROW(read_reference_initial("[initial]\nstate = \"given\"\n", "w", sc), ConfigError);
  EXPECT_THROW(parse_scenario(std::string(kTablesBase) + "[initial]\nstate = \"given\"\n", "f.toml"), ConfigError);
  EXPECT_THROW(parse_scenario(std::string(kTablesBase) + "[initial]\nstate = \"gvien\"\n", "f.toml"), ConfigError);
  read_reference_initial("[initial]\nT = 31.0\nv = 0.01\n", "w", sc);
  ASSERT_TRUE(sc.x0.has_value());
  EXPECT_EQ((*sc.x0)[0], 31.0);
  read_reference_initial("[initial]\nstate = \"equilibrium\"\n", "w", sc);
  EXPECT_FALSE(sc.x0.has_value());
  // A value the file refuses is refused, naming where and the key; another table is refused.
  try {
    read_reference_initial("[reference]\nv0 = { times = [1.0, 0.5], values = [0.01, 0.02] }\n", "Scenario.reference.v0", sc);
    ADD_FAILURE() << "a decreasing time was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("Scenario.reference.v0"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("non-decreasing"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_reference_initial("[line]\nn = 4\n", "w", sc), ConfigError);
}

// The message of a refused set: where, the value, the rule and the table's key.
template <class S>
std::string refusal(const SettingsField<S>& f, const FieldValue& v) {
  S s;
  try {
    f.set(s, v, "Probe." + f.key);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// A value of the field's type that breaks its rule (none for bools; none for numbers with no sign rule).
template <class S>
std::optional<FieldValue> rule_breaker(const SettingsField<S>& f) {
  switch (f.type) {
    case FieldType::kNumber: return FieldValue{std::nan("")};
    case FieldType::kNumbers: return FieldValue{std::vector<double>{1.0, INFINITY}};
    case FieldType::kInteger: return FieldValue{std::int64_t{-1} - (std::int64_t{1} << 40)};
    case FieldType::kChoice: return FieldValue{std::string("no-such-spelling")};
    case FieldType::kBool: return std::nullopt;
  }
  return std::nullopt;
}

// A value of another type than the field's.
template <class S>
FieldValue wrong_type(const SettingsField<S>& f) {
  switch (f.type) {
    case FieldType::kNumber:
    case FieldType::kNumbers:
    case FieldType::kInteger: return FieldValue{std::string("fast")};
    case FieldType::kBool: return FieldValue{1.0};
    case FieldType::kChoice: return FieldValue{2.0};
  }
  return FieldValue{};
}

template <class S>
void expect_sets_keep_the_rules() {
  for (const SettingsField<S>& f : settings_fields<S>()) {
    SCOPED_TRACE(f.section + "." + f.key);
    const std::string name = f.section + "." + f.key;
    // Its own value, read back, is accepted and changes nothing.
    S s, t;
    f.set(t, f.get(s), "Probe." + f.key);
    EXPECT_EQ(field_value_text(f.get(t)), field_value_text(f.get(s)));
    const std::string typed = refusal(f, wrong_type(f));
    EXPECT_NE(typed.find("Probe." + f.key + " = "), std::string::npos) << typed;
    EXPECT_NE(typed.find("wrong type, must be " + f.rule), std::string::npos) << typed;
    EXPECT_NE(typed.find("(the rule of " + name + ")"), std::string::npos) << typed;
    if (const auto bad = rule_breaker(f)) {
      const std::string ruled = refusal(f, *bad);
      EXPECT_NE(ruled.find(": must be " + f.rule + " (the rule of " + name + ")"), std::string::npos) << ruled;
    }
  }
}

TEST(SettingsFields, SetKeepsTheTablesRuleAndType) {
  expect_sets_keep_the_rules<MppiSettings>();
  expect_sets_keep_the_rules<LmpcSettings>();
  expect_sets_keep_the_rules<PiSettings>();
  expect_sets_keep_the_rules<LineParams>();
  expect_sets_keep_the_rules<PlantOptions>();
  expect_sets_keep_the_rules<Scenario>();
  expect_sets_keep_the_rules<SharedSettings>();
  expect_sets_keep_the_rules<CostSettings>();
  expect_sets_keep_the_rules<QualitySettings>();
  expect_sets_keep_the_rules<EstimatorSettings>();
  expect_sets_keep_the_rules<SlackSettings>();
  expect_sets_keep_the_rules<DriveSettings>();
  expect_sets_keep_the_rules<MeasurementSettings>();
  expect_sets_keep_the_rules<RewindSettings>();
  expect_sets_keep_the_rules<BacklashSettings>();
  expect_sets_keep_the_rules<DancerSettings>();
  expect_sets_keep_the_rules<UnwindSettings>();
  expect_sets_keep_the_rules<RewindLoopSettings>();
  expect_sets_keep_the_rules<LeadRollSettings>();
}

template <class S>
const SettingsField<S>& field(const std::string& key) {
  for (const SettingsField<S>& f : settings_fields<S>())
    if (f.key == key) return f;
  throw std::runtime_error("no field " + key);
}

TEST(SettingsFields, SetWritesTheFieldOfItsKey) {
  MppiSettings m;
  field<MppiSettings>("samples").set(m, FieldValue{std::int64_t{4096}}, "w");
  field<MppiSettings>("lambda").set(m, FieldValue{std::int64_t{3}}, "w");  // an integer is a number too
  field<MppiSettings>("exploration_std").set(m, FieldValue{0.25}, "w");     // one number is one entry
  field<MppiSettings>("on_collapse").set(m, FieldValue{std::string("ess_temperature")}, "w");
  field<MppiSettings>("r_follows_temperature").set(m, FieldValue{true}, "w");
  EXPECT_EQ(m.samples, 4096);
  EXPECT_EQ(m.lambda, 3.0);
  EXPECT_EQ(m.exploration_std, std::vector<double>{0.25});
  EXPECT_EQ(m.on_collapse, CollapseRemedy::kEssTemperature);
  EXPECT_TRUE(m.r_follows_temperature);
  LmpcSettings l;
  field<LmpcSettings>("qp_max_iter").set(l, FieldValue{std::int64_t{77}}, "w");
  field<LmpcSettings>("solver").set(l, FieldValue{std::string("sparse")}, "w");
  field<LmpcSettings>("q_l1").set(l, FieldValue{0.0}, "w");  // the struct's default (0 = [cost]'s) is accepted
  EXPECT_EQ(l.qp.max_iter, 77);
  EXPECT_EQ(l.solver, LmpcSolver::kSparse);
  EXPECT_EQ(field<LmpcSettings>("q_l1").section, "lmpc_l1");
  EXPECT_EQ(field<LmpcSettings>("horizon").section, "lmpc");
  EXPECT_THROW(field<LmpcSettings>("q_l1").set(l, FieldValue{-1.0}, "w"), ConfigError);
  EXPECT_THROW(field<MppiSettings>("samples").set(m, FieldValue{2.5}, "w"), ConfigError);  // not an integer
  EXPECT_THROW(field<MppiSettings>("samples").set(m, FieldValue{std::int64_t{0}}, "w"), ConfigError);
  EXPECT_THROW(field<MppiSettings>("threads").set(m, FieldValue{std::int64_t{257}}, "w"), ConfigError);  // above its max
  EXPECT_EQ(m.samples, 4096);  // a refused set changes nothing
  DancerSettings d;
  field<DancerSettings>("span").set(d, FieldValue{std::int64_t{2}}, "w");
  field<DancerSettings>("travel").set(d, FieldValue{0.03}, "w");
  EXPECT_EQ(d.span, 2);
  EXPECT_EQ(d.travel, 0.03);
  EXPECT_EQ(field<DancerSettings>("span").section, "layout.dancer");
  QualitySettings q;
  field<QualitySettings>("band_unit").set(q, FieldValue{std::string("%")}, "w");
  field<QualitySettings>("band").set(q, FieldValue{std::vector<double>{1.0, 2.0}}, "w");
  EXPECT_TRUE(q.band.percent);
  EXPECT_EQ(q.band.width, (std::vector<double>{1.0, 2.0}));
  CostSettings c;
  field<CostSettings>("q_tension").set(c, FieldValue{std::vector<double>{5.0}}, "w");
  EXPECT_EQ(c.q_tension, std::vector<double>{5.0});
  EXPECT_THROW(field<CostSettings>("tension_max").set(c, FieldValue{0.0}, "w"), ConfigError);  // > 0
}

TEST(SettingsFields, TomlLiteralsReadBackAsTheValue) {
  EXPECT_EQ(field_value_toml(FieldValue{0.1}, "w"), "0.1");
  EXPECT_EQ(field_value_toml(FieldValue{3.0}, "w"), "3.0");
  EXPECT_EQ(field_value_toml(FieldValue{1e-5}, "w"), "1e-05");
  EXPECT_EQ(field_value_toml(FieldValue{std::int64_t{-7}}, "w"), "-7");
  EXPECT_EQ(field_value_toml(FieldValue{true}, "w"), "true");
  EXPECT_EQ(field_value_toml(FieldValue{std::vector<double>{1.0, 2.5}}, "w"), "[1.0, 2.5]");
  EXPECT_EQ(field_value_toml(FieldValue{std::vector<double>{0.25}}, "w"), "0.25");  // one number for every roller
  EXPECT_EQ(field_value_toml(FieldValue{std::string("a\"b")}, "w"), "\"a\\\"b\"");
  EXPECT_THROW(field_value_toml(FieldValue{INFINITY}, "w"), ConfigError);
  EXPECT_THROW(field_value_toml(FieldValue{std::string("a\nb")}, "w"), ConfigError);
}

}  // namespace
}  // namespace r2r::io
