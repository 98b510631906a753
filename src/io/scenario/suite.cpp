// Study suite files: strict reading and validation (schema in docs/study.md).
#include "r2r/io/suite.hpp"

#include "r2r/io/scenario_writer.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "r2r/error.hpp"
#include "r2r/io/input_file.hpp"
#include "r2r/io/settings_keys.hpp"
#include "r2r/io/suggest.hpp"
#include "toml/toml_reader.hpp"

namespace r2r::io {

namespace {

namespace fs = std::filesystem;

constexpr std::size_t kMaxSuiteBytes = 4u << 20;
constexpr std::int64_t kMaxSeeds = 100000;
const std::vector<std::string> kSections = {"controller", "mppi", "cost", "lmpc", "lmpc_l1", "pi"};

std::string at_line(const std::string& file, const toml::node* n) {
  if (n != nullptr && n->source().begin.line > 0) return file + ":" + std::to_string(n->source().begin.line);
  return file;
}

std::string read_text(const std::string& path) {
  // The scenario reader's rules (io::read_input_file): size cap, no blocking on a FIFO without a writer.
  return read_input_file(path, kMaxSuiteBytes, "suite file");
}

std::int64_t bounded(TableReader& r, std::string_view key, std::int64_t def, std::int64_t lo, std::int64_t hi) {
  const std::int64_t v = r.integer(key, def, lo);
  if (v > hi) r.fail(key, "must be <= " + std::to_string(hi) + " (got " + std::to_string(v) + ")");
  return v;
}

/// The array of tables `key` ([[key]]); fails unless every entry is a table.
const toml::array* table_array(const toml::table& doc, TableReader& top, const char* key) {
  const toml::node* n = top.node(key);
  if (n == nullptr) top.fail(key, "is required (at least one [[" + std::string(key) + "]] entry)");
  const auto* arr = n->as_array();
  if (arr == nullptr || arr->empty() || !arr->is_array_of_tables())
    top.fail(key, "must be an array of tables ([[" + std::string(key) + "]] entries, at least one)");
  (void)doc;
  return arr;
}

SuiteScenario read_scenario(const toml::table& t, const std::string& file, const fs::path& base, std::size_t k) {
  TableReader r(t, file, "scenario[" + std::to_string(k + 1) + "]");
  SuiteScenario s;
  s.where = at_line(file, &t);
  if (r.has("file") == r.has("generate")) r.fail("file", "each [[scenario]] needs exactly one of file or generate");
  if (r.has("file")) {
    const std::string rel = r.string("file", "", {});
    if (rel.empty()) r.fail("file", "must not be empty");
    const fs::path p = fs::path(rel).is_absolute() ? fs::path(rel) : base / rel;
    std::error_code ec;
    if (!fs::is_regular_file(p, ec)) r.fail("file", "no such scenario file: " + p.string());
    s.path = p.lexically_normal().string();
    // Optional: the same file with every drive held to one torque rate limit (the fair rerun of
    // docs/where-mppi-wins.md holds every controller to it), under its own name.
    const bool has_rate = r.has("drive_rate_limit");
    const double rate = r.number("drive_rate_limit", 0.0, Rule::kPositive);
    const std::string name = r.string("name", "", {});
    if (r.has("name"))
      if (const std::string rule = file_component_rule(name); !rule.empty()) r.fail("name", rule);
    r.finish();
    s.file = load_scenario(s.path);
    if (has_rate) {
      s.file.scenario.plant.effects.drive.rate_limit = {rate};
      try {
        s.file.scenario.validate();
      } catch (const ConfigError& e) {
        r.fail("drive_rate_limit", e.what());
      }
    }
    if (!name.empty()) s.file.scenario.name = name;
    return s;
  }
  std::optional<TableReader> g = r.table("generate");
  GeneratedLineSpec spec;
  spec.spans = static_cast<long>(bounded(*g, "spans", 0, 1, kMaxGeneratedSpans));
  if (!g->has("spans")) g->fail("spans", "is required");
  spec.event = g->string("event", "", {"tension-step", "speed-ramp"});
  if (spec.event.empty()) g->fail("event", "is required (\"tension-step\" or \"speed-ramp\")");
  spec.seed = static_cast<std::uint64_t>(g->integer("seed", 1, 0));
  g->finish();
  r.finish();
  s.generate = spec;
  s.file = generated_scenario(spec, at_line(file, t.get("generate")));
  return s;
}

SuiteRow read_row(const toml::table& t, const std::string& file, std::size_t k) {
  TableReader r(t, file, "controller[" + std::to_string(k + 1) + "]");
  SuiteRow row;
  row.where = at_line(file, &t);
  row.label = r.string("label", "", {});
  if (!r.has("label")) r.fail("label", "is required");
  if (const std::string rule = file_component_rule(row.label); !rule.empty()) r.fail("label", rule);
  row.kind = r.string("kind", "", {});
  if (!r.has("kind")) r.fail("kind", "is required");
  // The controller-kind grammar (io::parse_controller_kind: base kind and suffixes), parsed once
  // here into row.parsed; the refusal is the grammar's rule, the same as `r2r run -c` and Python's.
  if (const std::string rule = controller_kind_rule(row.kind, &row.parsed); !rule.empty())
    r.fail("kind", check::quote(row.kind, 40) + ": " + rule);
  const ControllerKind& parsed = row.parsed;
  row.description = r.string("description", "", {});
  // The flag keys: the settings schema's (the `r2r run` flags, io::run_flags), read with their rules,
  // kept as section values of the row's kind (io::flag_section_value).
  for (const RunFlag& f : run_flags()) {
    if (!r.has(f.name)) continue;
    std::string text;
    switch (f.type) {
      case RunFlag::Type::kInteger: text = std::to_string(r.integer(f.name, 0, f.min, f.max)); break;
      case RunFlag::Type::kNumber: text = check::fmt(r.number(f.name, f.positive ? Rule::kPositive : Rule::kNonNegative)); break;
      case RunFlag::Type::kBool: text = r.boolean(f.name, false) ? "true" : "false"; break;
      case RunFlag::Type::kChoice: text = r.string(f.name, "", f.choices); break;
    }
    try {
      if (auto v = flag_section_value(f, text, row.parsed, f.name)) row.values.push_back(std::move(*v));
    } catch (const ConfigError& e) {
      const std::string m = e.what();  // "name: rule (got ...)": located at the key
      r.fail(f.name, m.substr(f.name.size() + 2));
    }
  }
  row.match_amplitude = r.string("match_amplitude", "", {});
  row.calibration_seeds = static_cast<int>(bounded(r, "calibration_seeds", 3, 1, kMaxSeeds));
  row.paper_row = r.string("paper_row", "", {"lmpc", "mppi", "mppi_l1"});
  if (!row.match_amplitude.empty() && parsed.base != "lmpc" && parsed.base != "lmpc-l1")
    r.fail("match_amplitude", "calibrates the LMPC's r_scale: needs kind = \"lmpc\" or \"lmpc-l1\" (got \"" +
                                  row.kind + "\")");
  if (!row.match_amplitude.empty() && r.has("r_scale")) r.fail("r_scale", "cannot be combined with match_amplitude");
  if (std::optional<TableReader> st = r.table("sections")) {
    for (const auto& [key, node] : *t.get("sections")->as_table()) {
      const std::string section(key.str());
      if (std::find(kSections.begin(), kSections.end(), section) == kSections.end())
      {
        std::string list;
        for (const auto& name : kSections) list += (list.empty() ? "" : ", ") + name;
        st->fail(section, "unknown section (one of " + list + ")" +
                              did_you_mean(section, kSections));
      }
      std::optional<TableReader> one = st->table(section);  // checks that it is a table
      for (const auto& [name, value] : *node.as_table()) {
        const std::string entry(name.str());
        std::optional<std::string> literal = toml_literal(value);
        if (!literal) one->fail(entry, "must be a number, integer, bool, string or array (got a date or time)");
        row.sections.push_back({section, entry, std::move(*literal)});
      }
    }
  }
  r.finish();
  return row;
}

/// The source line of the scenario's `name` (or its first line).
std::string name_where(const ScenarioFile& f) {
  try {
    const toml::table doc = toml::parse(f.text, f.path);
    return at_line(f.path, doc.get("name"));
  } catch (const toml::parse_error&) {
    return f.path;
  }
}

}  // namespace

std::string file_component_rule(const std::string& name) {
  if (name.empty()) return "must not be empty (used as a file-name component)";
  if (name.size() > 64) return "must be at most 64 characters (used as a file-name component)";
  for (const char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                    c == '-' || c == '.' || c == '+';
    if (!ok) return "may hold only letters, digits, '_', '-', '.' and '+' (used as a file-name component)";
  }
  if (name.front() == '.') return "must not start with '.' (used as a file-name component)";
  if (name.find("__") != std::string::npos) return "must not contain \"__\" (the run-file separator)";
  return "";
}

ScenarioFile generated_scenario(const GeneratedLineSpec& spec, const std::string& where) {
  // The same file `r2r scenario --spans N --event E --seed S` writes (io::generated_scenario_toml).
  LineGeneratorSettings g;
  g.spans = static_cast<int>(spec.spans);
  g.event = spec.event == "speed-ramp" ? LineEvent::speed_ramp : LineEvent::tension_step;
  g.seed = spec.seed;
  const std::string name = "<generated spans=" + std::to_string(spec.spans) + " event=" + spec.event +
                           " seed=" + std::to_string(spec.seed) + ">";
  try {
    return parse_scenario(generated_scenario_toml(g), name);
  } catch (const ConfigError& e) {
    throw ConfigError(where + ": generate: " + e.what());
  }
}

ScenarioFile scenario_for_row(const ScenarioFile& file, const SuiteRow& row, const std::vector<SectionValue>& extra) {
  std::vector<SectionValue> values = row.sections;
  values.insert(values.end(), row.values.begin(), row.values.end());
  values.insert(values.end(), extra.begin(), extra.end());
  return with_section_values(file, values, "the row's keys");
}

Shard parse_shard(const std::string& text) {
  const auto fail = [&](const std::string& rule) -> Shard {
    throw ConfigError("--shard = " + check::quote(text, 40) + ": " + rule);  // one line, whatever the text
  };
  const auto slash = text.find('/');
  if (slash == std::string::npos || slash == 0 || slash + 1 == text.size()) return fail("must be I/N, e.g. 1/4");
  const auto parse = [&](const std::string& s) -> long {
    if (s.size() > 6 || !std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; }))
      fail("must be I/N with whole numbers 1 <= I <= N <= 100000");
    return std::stol(s);
  };
  const long i = parse(text.substr(0, slash)), n = parse(text.substr(slash + 1));
  if (n < 1 || n > 100000) return fail("N must be in 1..100000");
  if (i < 1 || i > n) return fail("I must be in 1..N");
  return Shard{static_cast<int>(i), static_cast<int>(n)};
}

Suite load_suite(const std::string& path) {
  const std::string text = read_text(path);
  toml::table doc;
  try {
    doc = toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << path << ":" << e.source().begin.line << ":" << e.source().begin.column << ": TOML syntax error: "
       << e.description();
    throw ConfigError(os.str());
  }
  Suite s;
  s.path = path;
  const fs::path base = fs::path(path).parent_path();
  TableReader top(doc, path, "");
  std::optional<TableReader> head = top.table("suite");
  if (!head) top.fail("suite", "is required ([suite] with name, seeds, ...)");
  s.name = head->string("name", "", {});
  if (!head->has("name")) head->fail("name", "is required");
  if (const std::string rule = file_component_rule(s.name); !rule.empty()) head->fail("name", rule);
  s.title = head->string("title", s.name, {});
  s.seeds = static_cast<int>(bounded(*head, "seeds", 10, 1, kMaxSeeds));
  s.layout = head->string("layout", "plain", {"plain", "paper", "wins"});
  s.plots = head->string("plots", "none", {"none", "paper"});
  s.baseline = head->string("baseline", "", {});

  const toml::array* scen = table_array(doc, top, "scenario");
  for (std::size_t k = 0; k < scen->size(); ++k)
    s.scenarios.push_back(read_scenario(*scen->get(k)->as_table(), path, base, k));
  const toml::array* rows = table_array(doc, top, "controller");
  for (std::size_t k = 0; k < rows->size(); ++k) s.rows.push_back(read_row(*rows->get(k)->as_table(), path, k));
  top.finish();
  head->finish();

  std::set<std::string> names, labels;
  for (const auto& sc : s.scenarios) {
    const std::string& nm = sc.file.scenario.name;
    if (const std::string rule = file_component_rule(nm); !rule.empty())
      throw ConfigError(name_where(sc.file) + ": name: " + rule + " (got \"" + nm.substr(0, 64) + "\")");
    if (!names.insert(nm).second)
      throw ConfigError(sc.where + ": scenario: two scenarios are named \"" + nm + "\", names must be unique");
  }
  for (const auto& r : s.rows)
    if (!labels.insert(r.label).second)
      throw ConfigError(r.where + ": label: \"" + r.label + "\" is used by two rows, labels must be unique");
  for (const auto& r : s.rows) {
    if (r.match_amplitude.empty()) continue;
    const auto it = std::find_if(s.rows.begin(), s.rows.end(), [&](const SuiteRow& o) { return o.label == r.match_amplitude; });
    if (it == s.rows.end())
      throw ConfigError(r.where + ": match_amplitude: no row is labelled \"" + r.match_amplitude + "\"");
    if (!it->match_amplitude.empty())
      throw ConfigError(r.where + ": match_amplitude: row \"" + it->label + "\" is itself calibrated, must name an "
                        "uncalibrated row");
  }
  if (!s.baseline.empty() && !labels.count(s.baseline))
    head->fail("baseline", "no row is labelled \"" + s.baseline + "\"");
  return s;
}

}  // namespace r2r::io
