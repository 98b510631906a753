// The settings schema's machinery (schema.hpp): the markdown tables (`r2r keys`), the overrides
// (`r2r run` flags, suite rows, Python keywords) and the deprecation warnings. The tables
// themselves are in settings_keys.cpp.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <stdexcept>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <string>

#include "settings/cost_config.hpp"
#include "r2r/error.hpp"
#include "r2r/io/limits.hpp"
#include "r2r/io/section_values.hpp"
#include "r2r/io/settings_keys.hpp"
#include "settings/schema.hpp"

namespace r2r::io {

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
    const std::string flag = !k.flag.on ? "" : "`" + flag_of(k.flag.name.empty() ? k.key : k.flag.name) + "`";
    out += "| `" + std::string(k.key) + "` | " + type + " | " + def + " | " + std::string(k.unit) + " | " + flag + " | " + doc + " |\n";
  }
  return out;
}

namespace {
// Every settings section with its key table's markdown: the one list settings_sections() and
// settings_keys_markdown() read (a section cannot be in one and missing from the other).
// A key that is a flag: the flag, its section and key, and the key's value for each of the flag's
// own words (none: the flag's text is the value).
struct FlagKey {
  RunFlag flag;
  std::string section, key;
  std::vector<std::string> words;
};
struct SectionTable {
  const char* name;
  std::string (*markdown)();
  std::vector<std::string> (*keys)();
  std::vector<FlagKey> (*flags)();  ///< the keys that are flags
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
template <class S>
std::vector<FlagKey> flags_of(const std::vector<Key<S>>& (*keys)(), const char* section);
#define R2R_SECTION(name, table) \
  {name, [] { return rows_of(table); }, [] { return names_of(table); }, [] { return flags_of(table, name); }}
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

// ---- flags ------------------------------------------------------------------------------------

namespace {
std::string flag_name(std::string_view key, const Flag& f) { return std::string(f.name.empty() ? key : f.name); }

template <class S>
std::vector<FlagKey> flags_of(const std::vector<Key<S>>& (*keys)(), const char* section) {
  std::vector<FlagKey> out;
  for (const Key<S>& k : keys()) {
    if (!k.flag.on) continue;
    FlagKey fk;
    RunFlag& f = fk.flag;
    f.name = flag_name(k.key, k.flag);
    f.flag = flag_of(f.name);
    f.doc = std::string(k.flag.doc.empty() ? k.doc : k.flag.doc);
    fk.section = section;
    fk.key = std::string(k.key);
    f.min = k.min;
    f.max = k.max;
    f.positive = k.rule == Rule::kPositive;
    bool scalar = true;
    std::visit(
        [&](auto&& field) {
          using F = std::decay_t<decltype(field)>;
          if constexpr (std::is_same_v<F, int& (*)(S&)> || std::is_same_v<F, std::uint64_t& (*)(S&)>) f.type = RunFlag::Type::kInteger;
          else if constexpr (std::is_same_v<F, bool& (*)(S&)>) f.type = RunFlag::Type::kBool;
          else if constexpr (std::is_same_v<F, double& (*)(S&)>) f.type = RunFlag::Type::kNumber;
          else if constexpr (std::is_same_v<F, Choice<S>>) {
            f.type = RunFlag::Type::kChoice;
            f.choices = split_options(field.options);
          } else scalar = false;  // monostate (read by hand) or per-roller numbers
        },
        k.field.v);
    if (!scalar)
      throw std::logic_error("settings table [" + std::string(section) + "] " + std::string(k.key) + ": a flag needs a scalar field");
    if (!k.flag.words.empty()) {  // the flag's own words, each one value of the key (--cost quadratic+l1: l1 = true)
      f.type = RunFlag::Type::kChoice;
      f.choices.clear();
      for (const std::string& w : split_options(k.flag.words)) {
        f.choices.push_back(w.substr(0, w.find('=')));
        fk.words.push_back(w.substr(w.find('=') + 1));
      }
    }
    out.push_back(std::move(fk));
  }
  return out;
}

/// Every key that is a flag, per controller section: MPPI's and the LMPCs' first (the order of
/// `r2r run --help`), then the other controller sections.
const std::vector<FlagKey>& flag_keys() {
  static const std::vector<FlagKey> all = [] {
    std::vector<std::string> order = {"mppi", "lmpc", "lmpc_l1"};
    for (const std::string& s : controller_sections())
      if (std::find(order.begin(), order.end(), s) == order.end()) order.push_back(s);
    std::vector<FlagKey> out;
    for (const std::string& s : order)
      for (const SectionTable& t : kSectionTables)
        if (s == t.name)
          for (FlagKey& f : t.flags()) out.push_back(std::move(f));
    return out;
  }();
  return all;
}

// The flag's text checked with its rule, as a TOML literal of its key.
std::string flag_toml_value(const FlagKey& fk, const std::string& text, const std::string& where) {
  const RunFlag& f = fk.flag;
  auto bad = [&](const std::string& rule) -> std::string {
    throw ConfigError(where + ": " + rule + " (got " + check::quote(text, 40) + ")");
  };
  switch (f.type) {
    case RunFlag::Type::kInteger: {
      std::int64_t v = 0;
      const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
      if (r.ec != std::errc() || r.ptr != text.data() + text.size() || v < f.min || v > f.max)
        return bad("must be an integer in [" + std::to_string(f.min) + ", " + std::to_string(f.max) + "]");
      return std::to_string(v);
    }
    case RunFlag::Type::kNumber: {
      double v = 0;
      const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
      if (r.ec != std::errc() || r.ptr != text.data() + text.size() || !std::isfinite(v)) return bad("must be a finite number");
      if (!keeps_rule(v, f.positive ? Rule::kPositive : Rule::kNonNegative)) return bad(f.positive ? "must be > 0" : "must be >= 0");
      return check::fmt(v);  // the shortest text that reads back exactly; valid TOML
    }
    case RunFlag::Type::kBool:
      if (text != "true" && text != "false") return bad("must be true or false");
      return text;
    case RunFlag::Type::kChoice: break;
  }
  std::string list;
  for (std::size_t i = 0; i < f.choices.size(); ++i) {
    if (f.choices[i] == text) return fk.words.empty() ? "\"" + text + "\"" : fk.words[i];
    list += (list.empty() ? "\"" : ", \"") + f.choices[i] + "\"";
  }
  return bad("must be one of " + list);
}
}  // namespace

const std::vector<RunFlag>& run_flags() {
  static const std::vector<RunFlag> flags = [] {
    std::vector<RunFlag> out;
    for (const FlagKey& k : flag_keys()) {
      auto same = std::find_if(out.begin(), out.end(), [&](const RunFlag& f) { return f.name == k.flag.name; });
      if (same != out.end()) {
        same->doc += ", [" + k.section + "]";
        continue;
      }
      out.push_back(k.flag);
      out.back().doc += " (overrides " + k.key + " of [" + k.section + "]";
    }
    for (RunFlag& f : out) f.doc += ")";
    return out;
  }();
  return flags;
}

std::vector<std::pair<std::string, std::string>> flag_keys_of(std::string_view name) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const FlagKey& k : flag_keys())
    if (k.flag.name == name) out.emplace_back(k.section, k.key);
  return out;
}

const RunFlag* find_run_flag(std::string_view name) {
  for (const RunFlag& f : run_flags())
    if (f.name == name) return &f;
  return nullptr;
}

std::optional<SectionValue> flag_section_value(const RunFlag& f, const std::string& text, const ControllerKind& kind,
                                               const std::string& where) {
  std::vector<std::string> found;
  for (const FlagKey& k : flag_keys())
    if (k.flag.name == f.name) found.push_back(k.section);
  if (found.empty()) throw std::logic_error("flag_section_value: " + f.name + " is not a flag of the key tables");
  const std::string section = section_for_kind(found, kind);
  // The text is checked with the rule whatever the kind: with the kind's section's key, or the
  // first section's where the kind reads none of them (`-c pi --horizon 9`: no value).
  const std::string& checked = section.empty() ? found[0] : section;
  for (const FlagKey& k : flag_keys())
    if (k.flag.name == f.name && k.section == checked) {
      std::string value = flag_toml_value(k, text, where);
      if (section.empty()) return std::nullopt;
      return SectionValue{section, k.key, std::move(value)};
    }
  return std::nullopt;
}

// ---- the tables' numeric rules against the core validate()s --------------------------------------

namespace {
template <class S>
void boundaries_of(const std::vector<Key<S>>& keys, const std::string& section, int n,
                   const std::map<std::string, std::string>& context, S defaults, void (*validate)(const S&, int),
                   std::vector<KeyBoundary>& out) {
  // The struct as the section's reader makes it from `lines` (the table's rules applied).
  auto read = [&](const std::string& lines, S& s) {
    const toml::table t = toml::parse(lines, section);
    TableReader r(t, section, section);
    read_keys(r, keys, n, s);
  };
  for (const Key<S>& k : keys) {
    struct Try {
      std::string text;
      double value;
      bool inside;
    };
    std::vector<Try> tries;
    std::visit(
        [&](auto&& f) {
          using F = std::decay_t<decltype(f)>;
          if constexpr (std::is_same_v<F, int& (*)(S&)> || std::is_same_v<F, std::uint64_t& (*)(S&)>) {
            if (!(std::is_same_v<F, std::uint64_t& (*)(S&)> && k.min == 0))
              tries.push_back({std::to_string(k.min - 1), static_cast<double>(k.min - 1), false});
            tries.push_back({std::to_string(k.min), static_cast<double>(k.min), true});
            if (k.max != INT32_MAX) {
              tries.push_back({std::to_string(k.max), static_cast<double>(k.max), true});
              tries.push_back({k.max == INT64_MAX ? std::string("9223372036854775808") : std::to_string(k.max + 1),
                               static_cast<double>(k.max) + 1.0, false});
            }
          } else if constexpr (std::is_same_v<F, double& (*)(S&)> || std::is_same_v<F, std::vector<double>& (*)(S&)>) {
            if (k.rule == Rule::kPositive) tries = {{"0", 0.0, false}, {"1e-300", 1e-300, true}};
            if (k.rule == Rule::kNonNegative) tries = {{"-1e-300", -1e-300, false}, {"0", 0.0, true}};
          }
        },
        k.field.v);
    if (tries.empty()) continue;  // no numeric rule in the table
    const auto ctx = context.find(std::string(k.key));
    const std::string lines = ctx == context.end() ? std::string() : ctx->second + "\n";
    S base = defaults;
    read(lines, base);
    for (const Try& t : tries) {
      KeyBoundary b;
      b.section = section;
      b.key = std::string(k.key);
      b.value = t.text;
      b.inside = t.inside;
      try {
        S s = defaults;
        read(lines + std::string(k.key) + " = " + t.text + "\n", s);
      } catch (const ConfigError& e) {
        b.reader = e.what();
      } catch (const toml::parse_error& e) {
        b.reader = std::string("not a TOML value: ") + std::string(e.description());
      }
      S s = base;
      std::visit(
          [&](auto&& f) {
            using F = std::decay_t<decltype(f)>;
            if constexpr (std::is_same_v<F, int& (*)(S&)>) f(s) = static_cast<int>(t.value);
            else if constexpr (std::is_same_v<F, std::uint64_t& (*)(S&)>) f(s) = static_cast<std::uint64_t>(t.value);
            else if constexpr (std::is_same_v<F, double& (*)(S&)>) f(s) = t.value;
            else if constexpr (std::is_same_v<F, std::vector<double>& (*)(S&)>) f(s) = {t.value};
          },
          k.field.v);
      try {
        validate(s, n);
      } catch (const std::exception& e) {
        b.core = e.what();
        if (b.core.empty()) b.core = "refused";
      }
      out.push_back(std::move(b));
    }
  }
}
}  // namespace

std::vector<KeyBoundary> key_boundaries(const std::string& section, int n, const std::map<std::string, std::string>& context) {
  std::vector<KeyBoundary> out;
  if (section == "mppi")
    boundaries_of<MppiSettings>(mppi_keys(), section, n, context, {}, [](const MppiSettings& s, int m) { s.validate(m); }, out);
  else if (section == "lmpc" || section == "lmpc_l1") {
    LmpcSettings d;
    if (section == "lmpc_l1") d.variant = LmpcVariant::kL1;
    boundaries_of<LmpcSettings>(section == "lmpc" ? lmpc_keys() : lmpc_l1_keys(), section, n, context, d,
                                [](const LmpcSettings& s, int m) { s.validate(m); }, out);
  } else if (section == "pi")
    boundaries_of<PiSettings>(pi_keys(), section, n, context, {}, [](const PiSettings& s, int m) { s.validate(m); }, out);
  else if (section == "quality")
    boundaries_of<QualitySettings>(quality_keys(), section, n, context, {}, [](const QualitySettings& s, int) { s.validate(); }, out);
  else if (section == "estimator")
    boundaries_of<EstimatorSettings>(estimator_keys(), section, n, context, {},
                                     [](const EstimatorSettings& s, int m) { s.validate(m); }, out);
  else
    throw ConfigError("section = " + check::quote(section, 40) +
                      ": has no core validate() (one of mppi, lmpc, lmpc_l1, pi, quality, estimator)");
  return out;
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
