// The settings schema's machinery (schema.hpp): the markdown tables (`r2r keys`), the overrides
// (`r2r run` flags, suite rows, Python keywords) and the deprecation warnings. The tables
// themselves are in settings_keys.cpp.
#include <cmath>
#include <iostream>
#include <mutex>
#include <set>
#include <string>

#include "settings/cost_config.hpp"
#include "r2r/error.hpp"
#include "r2r/io/limits.hpp"
#include "r2r/io/settings_keys.hpp"
#include "settings/schema.hpp"

namespace r2r::io {

using O = ControllerOverrides;

std::vector<std::string> split_options(std::string_view options) {
  std::vector<std::string> out;
  for (std::size_t p = 0; p <= options.size();) {
    const std::size_t e = std::min(options.find('|', p), options.size());
    out.emplace_back(options.substr(p, e - p));
    p = e + 1;
  }
  return out;
}

// ---- markdown -----------------------------------------------------------------------------------

namespace {
std::string flag_of(std::string_view key) {
  std::string f = "--" + std::string(key);
  for (char& c : f)
    if (c == '_') c = '-';
  return f;
}

std::string rule_words(Rule r) { return r == Rule::kPositive ? " > 0" : r == Rule::kNonNegative ? " >= 0" : ""; }

std::string numbers_text(const std::vector<double>& v) {
  if (v.empty()) return "none";
  std::string s;
  for (double x : v) s += (s.empty() ? "" : ", ") + check::fmt(x);
  return v.size() == 1 ? s : "[" + s + "]";
}
}  // namespace

template <class S>
std::string type_and_rule(const Key<S>& k, S d, std::string* default_words, std::string* old_values) {
  std::string type, def, old;
  std::visit(
      [&](auto&& f) {
        using F = std::decay_t<decltype(f)>;
        if constexpr (std::is_same_v<F, double& (*)(S&)>) type = "number" + rule_words(k.rule), def = check::fmt(f(d));
        else if constexpr (std::is_same_v<F, int& (*)(S&)> || std::is_same_v<F, std::uint64_t& (*)(S&)>) {
          type = k.max == INT32_MAX ? "integer >= " + std::to_string(k.min)
                                    : "integer in [" + std::to_string(k.min) + ", " + std::to_string(k.max) + "]";
          def = std::to_string(f(d));
        } else if constexpr (std::is_same_v<F, bool& (*)(S&)>) type = "true or false", def = f(d) ? "true" : "false";
        else if constexpr (std::is_same_v<F, std::vector<double>& (*)(S&)>) {
          type = "number or N numbers" + (k.rule == Rule::kAny ? std::string() : "," + rule_words(k.rule));
          def = numbers_text(f(d));
        } else if constexpr (std::is_same_v<F, Choice<S>>) {
          for (const auto& o : split_options(f.options)) type += (type.empty() ? "" : ", ") + ("`\"" + o + "\"`");
          def = "`\"" + f.get(d) + "\"`";
          if (!f.deprecated.empty())
            for (const auto& pair : split_options(f.deprecated))
              old += " (`\"" + pair.substr(0, pair.find('>')) + "\"`: deprecated spelling of `\"" +
                     pair.substr(pair.find('>') + 1) + "\"`, read with a warning)";
        }
      },
      k.field.v);
  if (type.empty() && k.max != INT32_MAX)  // a key read by hand with an integer range (line.n)
    type = "integer in [" + std::to_string(k.min) + ", " + std::to_string(k.max) + "]";
  if (!k.rule_text.empty()) type = k.rule_text;
  if (!k.default_text.empty()) def = k.default_text;
  if (default_words) *default_words = def;
  if (old_values) *old_values = old;
  return type;
}

template <class S>
std::string markdown_rows(const std::vector<Key<S>>& keys, S d) {
  std::string out = "| key | type and rule | default | unit | flag | meaning |\n|---|---|---|---|---|---|\n";
  for (const Key<S>& k : keys) {
    std::string def, old_values;
    const std::string type = type_and_rule(k, d, &def, &old_values);
    std::string doc(k.doc);
    if (!k.old_key.empty()) doc += " (`" + std::string(k.old_key) + "`: deprecated spelling, read with a warning)";
    doc += old_values;
    const std::string flag = std::holds_alternative<std::monostate>(k.flag.v) ? "" : "`" + flag_of(k.key) + "`";
    out += "| `" + std::string(k.key) + "` | " + type + " | " + def + " | " + std::string(k.unit) + " | " + flag + " | " + doc + " |\n";
  }
  return out;
}

namespace {
// Every settings section with its key table's markdown: the one list settings_sections() and
// settings_keys_markdown() read (a section cannot be in one and missing from the other).
struct SectionTable {
  const char* name;
  std::string (*markdown)();
  std::vector<std::string> (*keys)();
};
template <class S>
S defaults_of() {
  return S{};
}
template <>
LineParams defaults_of<LineParams>() {
  return LineParams::paper(1);  // Table 2 (LineParams{} has no spans)
}
template <class S>
std::string rows_of(const std::vector<Key<S>>& (*keys)()) {
  return markdown_rows(keys(), defaults_of<S>());
}
template <class S>
std::vector<std::string> names_of(const std::vector<Key<S>>& (*keys)()) {
  std::vector<std::string> out;
  for (const Key<S>& k : keys()) out.emplace_back(k.key);
  return out;
}
#define R2R_SECTION(name, table) {name, [] { return rows_of(table); }, [] { return names_of(table); }}
const SectionTable kSectionTables[] = {
    R2R_SECTION("line", line_keys),
    R2R_SECTION("simulation", simulation_keys),
    R2R_SECTION("plant", plant_keys),
    R2R_SECTION("reference", reference_keys),
    R2R_SECTION("initial", initial_keys),
    R2R_SECTION("controller", shared_keys),
    R2R_SECTION("cost", cost_keys),
    R2R_SECTION("mppi", mppi_keys),
    R2R_SECTION("lmpc", lmpc_keys),
    R2R_SECTION("lmpc_l1", lmpc_l1_keys),
    R2R_SECTION("pi", pi_keys),
    R2R_SECTION("quality", quality_keys),
    R2R_SECTION("estimator", estimator_keys),
    R2R_SECTION("effects.slack", slack_keys),
    R2R_SECTION("effects.drive", drive_keys),
    R2R_SECTION("effects.measurement", measurement_keys),
    R2R_SECTION("effects.rewind", rewind_keys),
    R2R_SECTION("effects.backlash", backlash_keys),
    R2R_SECTION("layout.dancer", dancer_keys),
    R2R_SECTION("layout.unwind", unwind_keys),
    R2R_SECTION("layout.rewind", rewind_loop_keys),
    R2R_SECTION("layout.lead", lead_keys),
};
#undef R2R_SECTION
}  // namespace

std::vector<std::string> settings_sections() {
  std::vector<std::string> out;
  for (const SectionTable& t : kSectionTables) out.emplace_back(t.name);
  return out;
}

std::vector<std::string> settings_section_keys(const std::string& section) {
  for (const SectionTable& t : kSectionTables)
    if (section == t.name) return t.keys();
  throw ConfigError("section = " + check::quote(section, 40) + ": has no key table");
}

std::string settings_keys_markdown(const std::string& section) {
  for (const SectionTable& t : kSectionTables)
    if (section == t.name) return t.markdown();
  std::string list;
  for (const auto& s : settings_sections()) list += (list.empty() ? "" : ", ") + s;
  throw ConfigError("section = " + check::quote(section, 40) + ": has no key table (one of " + list + ")");
}

// ---- overrides ----------------------------------------------------------------------------------

namespace {
template <class S>
void add_flags(std::vector<RunFlag>& out, const std::vector<Key<S>>& keys, const char* section) {
  for (const Key<S>& k : keys) {
    if (std::holds_alternative<std::monostate>(k.flag.v)) continue;
    const std::string name(k.key);
    bool seen = false;
    for (RunFlag& f : out)
      if (f.name == name) {
        f.doc += std::string(", [") + section + "]";
        seen = true;
      }
    if (seen) continue;
    RunFlag f;
    f.name = name;
    f.flag = flag_of(k.key);
    f.doc = std::string(k.doc) + " (overrides " + name + " of [" + section + "]";
    f.min = k.min;
    f.max = k.max;
    f.positive = k.rule == Rule::kPositive;
    std::visit(
        [&](auto&& m) {
          using M = std::decay_t<decltype(m)>;
          if constexpr (!std::is_same_v<M, std::monostate>) f.member = m;
          if constexpr (std::is_same_v<M, std::optional<long> O::*>) f.type = RunFlag::Type::kInteger;
          if constexpr (std::is_same_v<M, std::optional<bool> O::*>) f.type = RunFlag::Type::kBool;
          if constexpr (std::is_same_v<M, std::optional<std::string> O::*>) f.type = RunFlag::Type::kChoice;
        },
        k.flag.v);
    if (const auto* c = std::get_if<Choice<S>>(&k.field.v)) f.choices = split_options(c->options);
    out.push_back(std::move(f));
  }
}
}  // namespace

const std::vector<RunFlag>& run_flags() {
  static const std::vector<RunFlag> flags = [] {
    std::vector<RunFlag> out;
    add_flags(out, mppi_keys(), "mppi");
    add_flags(out, lmpc_keys(), "lmpc");
    add_flags(out, shared_keys(), "controller");
    RunFlag cost;
    cost.name = "cost";
    cost.flag = "--cost";
    cost.doc = "MPPI cost: \"quadratic\" (14.A) or \"quadratic+l1\" (14.B) (overrides l1 of [cost]";
    cost.type = RunFlag::Type::kChoice;
    cost.choices = {"quadratic", "quadratic+l1"};
    cost.member = &O::cost;
    out.push_back(cost);
    for (RunFlag& f : out) f.doc += ")";
    return out;
  }();
  return flags;
}

void set_override(ControllerOverrides& o, const RunFlag& f, const std::string& text, const std::string& where) {
  auto bad = [&](const std::string& rule) { throw ConfigError(where + ": " + rule + " (got " + check::quote(text, 40) + ")"); };
  std::visit(
      [&](auto&& m) {
        using M = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<M, std::optional<long> O::*>) {
          std::size_t used = 0;
          long long v = 0;
          try {
            v = std::stoll(text, &used);
          } catch (const std::exception&) {
            used = 0;
          }
          if (used == 0 || used != text.size() || v < f.min || v > f.max)
            bad("must be an integer in [" + std::to_string(f.min) + ", " + std::to_string(f.max) + "]");
          o.*m = static_cast<long>(v);
        } else if constexpr (std::is_same_v<M, std::optional<double> O::*>) {
          std::size_t used = 0;
          double v = 0;
          try {
            v = std::stod(text, &used);
          } catch (const std::exception&) {
            used = 0;
          }
          if (used == 0 || used != text.size() || !std::isfinite(v)) bad("must be a finite number");
          if (f.positive ? !(v > 0) : !(v >= 0)) bad(f.positive ? "must be > 0" : "must be >= 0");
          o.*m = v;
        } else if constexpr (std::is_same_v<M, std::optional<bool> O::*>) {
          if (text != "true" && text != "false") bad("must be true or false");
          o.*m = text == "true";
        } else {
          std::string list;
          bool ok = false;
          for (const auto& c : f.choices) {
            ok = ok || c == text;
            list += (list.empty() ? "\"" : ", \"") + c + "\"";
          }
          if (!ok) bad("must be one of " + list);
          o.*m = text;
        }
      },
      f.member);
}

// ---- warnings -----------------------------------------------------------------------------------

namespace {
std::mutex g_warn_mutex;
std::function<void(const std::string&)> g_sink;
std::set<std::string> g_warned;
}  // namespace

void set_warning_sink(std::function<void(const std::string&)> sink) {
  std::lock_guard<std::mutex> lock(g_warn_mutex);
  g_sink = std::move(sink);
  g_warned.clear();
}

namespace {
void warn_once(const std::string& msg) {
  std::lock_guard<std::mutex> lock(g_warn_mutex);
  if (!g_warned.insert(msg).second) return;
  if (g_sink) g_sink(msg);
  else std::cerr << "r2r: " << msg << "\n";
}
}  // namespace

void warn_deprecated_value(const TableReader& r, std::string_view key, std::string_view old_value, std::string_view new_value) {
  warn_once(r.location(key) + ": warning: " + r.field(key) + " = \"" + std::string(old_value) + "\" is deprecated, use \"" +
            std::string(new_value) + "\" (the old spelling is read until the next release)");
}

void warn_deprecated(const TableReader& r, std::string_view old_key, std::string_view new_key) {
  warn_once(r.location(old_key) + ": warning: " + r.field(old_key) + " is deprecated, use " + r.field(new_key) +
            " (the old spelling is read until the next release)");
}

// type_and_rule for the structs with a public field view (settings_fields.cpp).
template std::string type_and_rule(const Key<MppiSettings>&, MppiSettings, std::string*, std::string*);
template std::string type_and_rule(const Key<LmpcSettings>&, LmpcSettings, std::string*, std::string*);
template std::string type_and_rule(const Key<PiSettings>&, PiSettings, std::string*, std::string*);
template std::string type_and_rule(const Key<LineParams>&, LineParams, std::string*, std::string*);
template std::string type_and_rule(const Key<PlantOptions>&, PlantOptions, std::string*, std::string*);
template std::string type_and_rule(const Key<Scenario>&, Scenario, std::string*, std::string*);

}  // namespace r2r::io
