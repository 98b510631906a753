// The public view of the key tables (include/r2r/io/settings_fields.hpp): for each settings struct
// with one, the entries of its tables that have a field, with their rule in the docs' words and a
// typed get/set that keeps the table's rule. Built once from the tables (settings_keys.cpp,
// scenario_keys.cpp); nothing here names a key.
#include "r2r/io/settings_fields.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>
#include <optional>
#include <string>
#include <type_traits>

#include "r2r/error.hpp"
#include "r2r/estimator.hpp"
#include "r2r/io/controller_settings.hpp"
#include "r2r/line_effects.hpp"
#include "r2r/line_layout.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/pi.hpp"
#include "r2r/plant.hpp"
#include "r2r/quality.hpp"
#include "r2r/simulation.hpp"
#include "settings/schema.hpp"

namespace r2r::io {

std::string field_value_text(const FieldValue& v) {
  return std::visit(
      [](auto&& x) -> std::string {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, double>) return check::fmt(x);
        else if constexpr (std::is_same_v<T, std::int64_t>) return std::to_string(x);
        else if constexpr (std::is_same_v<T, bool>) return x ? "true" : "false";
        else if constexpr (std::is_same_v<T, std::string>) return check::quote(x, 60);
        else {
          std::string s;
          for (std::size_t i = 0; i < x.size() && i < 8; ++i) s += (i ? ", " : "") + check::fmt(x[i]);
          return "[" + s + (x.size() > 8 ? ", ...]" : "]");
        }
      },
      v);
}

namespace {

std::string toml_number(double x, const std::string& where) {
  if (!std::isfinite(x)) throw ConfigError(where + " = " + check::fmt(x) + ": must be a finite number");
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);  // shortest text that reads back as x
  std::string s(buf, r.ptr);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

}  // namespace

std::string field_value_toml(const FieldValue& v, const std::string& where) {
  return std::visit(
      [&](auto&& x) -> std::string {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, double>) return toml_number(x, where);
        else if constexpr (std::is_same_v<T, std::int64_t>) return std::to_string(x);
        else if constexpr (std::is_same_v<T, bool>) return x ? "true" : "false";
        else if constexpr (std::is_same_v<T, std::string>) {
          std::string out = "\"";
          for (char c : x) {
            if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
              throw ConfigError(where + " = " + check::quote(x, 60) + ": control characters are not allowed");
            if (c == '"' || c == '\\') out += '\\';
            out += c;
          }
          return out + "\"";
        } else {
          if (x.size() == 1) return toml_number(x[0], where);  // one entry: the files' one value for every roller
          std::string out = "[";
          for (std::size_t i = 0; i < x.size(); ++i) out += (i ? ", " : "") + toml_number(x[i], where);
          return out + "]";
        }
      },
      v);
}

namespace {

bool keeps(double x, Rule r) { return std::isfinite(x) && keeps_rule(x, r); }

/// A number given as a FieldValue: a double, or an integer (exactly representable or not, as a
/// TOML reader would take `3` for a number key); nullopt for any other type.
std::optional<double> number_of(const FieldValue& v) {
  if (const auto* d = std::get_if<double>(&v)) return *d;
  if (const auto* i = std::get_if<std::int64_t>(&v)) return static_cast<double>(*i);
  return std::nullopt;
}

template <class S>
SettingsField<S> view_of(const Key<S>& k, const std::string& section, const S& defaults) {
  using Type = FieldType;
  SettingsField<S> f;
  f.key = std::string(k.key);
  f.section = section;
  f.doc = std::string(k.doc);
  f.unit = std::string(k.unit);
  f.rule = type_and_rule(k, defaults);
  f.rule.erase(std::remove(f.rule.begin(), f.rule.end(), '`'), f.rule.end());  // markdown code marks
  std::visit(
      [&](auto&& m) {
        using F = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<F, double& (*)(S&)>) f.type = Type::kNumber;
        else if constexpr (std::is_same_v<F, int& (*)(S&)> || std::is_same_v<F, std::uint64_t& (*)(S&)>) f.type = Type::kInteger;
        else if constexpr (std::is_same_v<F, bool& (*)(S&)>) f.type = Type::kBool;
        else if constexpr (std::is_same_v<F, std::vector<double>& (*)(S&)>) f.type = Type::kNumbers;
        else if constexpr (std::is_same_v<F, Choice<S>>) {
          f.type = Type::kChoice;
          f.choices = split_options(m.options);
          if (k.rule_text.empty()) f.rule = "one of " + f.rule;
        }
      },
      k.field.v);
  const Slot<Field<S>> field = k.field;
  // The accessors take S& (the readers write through them); get only reads.
  f.get = [field](const S& s) -> FieldValue {
    S& m = const_cast<S&>(s);
    return std::visit(
        [&](auto&& a) -> FieldValue {
          using F = std::decay_t<decltype(a)>;
          if constexpr (std::is_same_v<F, std::monostate>) return FieldValue{};
          else if constexpr (std::is_same_v<F, Choice<S>>) return a.get(s);
          else if constexpr (std::is_same_v<F, int& (*)(S&)> || std::is_same_v<F, std::uint64_t& (*)(S&)>)
            return static_cast<std::int64_t>(a(m));
          else return a(m);
        },
        field.v);
  };
  const std::string rule = f.rule, name = section + "." + f.key;
  const std::int64_t lo = k.min, hi = k.max;
  const Rule number_rule = k.rule;
  f.set = [field, rule, name, lo, hi, number_rule, defaults](S& s, const FieldValue& v, const std::string& where) {
    auto bad = [&](bool type) {
      throw ConfigError(where + " = " + field_value_text(v) + ": " + (type ? "wrong type, " : "") + "must be " + rule +
                        " (the rule of " + name + ")");
    };
    S d = defaults;
    std::visit(
        [&](auto&& a) {
          using F = std::decay_t<decltype(a)>;
          if constexpr (std::is_same_v<F, double& (*)(S&)>) {
            const auto x = number_of(v);
            if (!x) bad(true);
            if (!(*x == a(d)) && !keeps(*x, number_rule)) bad(false);
            a(s) = *x;
          } else if constexpr (std::is_same_v<F, int& (*)(S&)> || std::is_same_v<F, std::uint64_t& (*)(S&)>) {
            const auto* i = std::get_if<std::int64_t>(&v);
            if (!i) bad(true);
            if (*i != static_cast<std::int64_t>(a(d)) && (*i < lo || *i > hi)) bad(false);
            a(s) = static_cast<std::remove_reference_t<decltype(a(s))>>(*i);
          } else if constexpr (std::is_same_v<F, bool& (*)(S&)>) {
            const auto* b = std::get_if<bool>(&v);
            if (!b) bad(true);
            a(s) = *b;
          } else if constexpr (std::is_same_v<F, std::vector<double>& (*)(S&)>) {
            std::vector<double> x;
            if (const auto* list = std::get_if<std::vector<double>>(&v)) x = *list;
            else if (const auto one = number_of(v)) x = {*one};
            else bad(true);
            if (x != a(d))
              for (std::size_t i = 0; i < x.size(); ++i)
                if (!keeps(x[i], number_rule))  // the entry, 1-based as in the files' messages
                  throw ConfigError(where + "[" + std::to_string(i + 1) + "] = " + check::fmt(x[i]) + ": must be " + rule +
                                    " (the rule of " + name + ")");
            a(s) = std::move(x);
          } else if constexpr (std::is_same_v<F, Choice<S>>) {
            const auto* text = std::get_if<std::string>(&v);
            if (!text) bad(true);
            const auto options = split_options(a.options);
            if (std::find(options.begin(), options.end(), *text) == options.end()) bad(false);
            a.set(s, *text);
          }
        },
        field.v);
  };
  return f;
}

template <class S>
std::vector<SettingsField<S>> views(const std::vector<Key<S>>& keys, const S& defaults,
                                    const std::function<std::string(std::string_view)>& section_of) {
  std::vector<SettingsField<S>> out;
  for (const Key<S>& k : keys)
    if (!std::holds_alternative<std::monostate>(k.field.v)) out.push_back(view_of(k, section_of(k.key), defaults));
  return out;
}

// The tables of each struct with a view, and the section each key is documented in.
std::vector<SettingsField<MppiSettings>> build(const MppiSettings* /*tag*/) {
  return views(mppi_keys(), MppiSettings{}, [](std::string_view) { return std::string("mppi"); });
}
std::vector<SettingsField<LmpcSettings>> build(const LmpcSettings* /*tag*/) {
  // [lmpc_l1]'s table is [lmpc]'s and its own keys; each key is named by the first table that has it.
  return views(lmpc_l1_keys(), LmpcSettings{}, [](std::string_view key) {
    for (const auto& k : lmpc_keys())
      if (k.key == key) return std::string("lmpc");
    return std::string("lmpc_l1");
  });
}
std::vector<SettingsField<PiSettings>> build(const PiSettings* /*tag*/) {
  return views(pi_keys(), PiSettings{}, [](std::string_view) { return std::string("pi"); });
}
std::vector<SettingsField<LineParams>> build(const LineParams* /*tag*/) {
  return views(line_keys(), LineParams{}, [](std::string_view) { return std::string("line"); });
}
std::vector<SettingsField<PlantOptions>> build(const PlantOptions* /*tag*/) {
  return views(plant_keys(), PlantOptions{}, [](std::string_view) { return std::string("plant"); });
}

std::vector<SettingsField<Scenario>> build(const Scenario* /*tag*/) {
  return views(simulation_keys(), Scenario{}, [](std::string_view) { return std::string("simulation"); });
}

// The structs of one section each: its table, named by the section.
#define R2R_ONE_SECTION(S, table, name) \
  std::vector<SettingsField<S>> build(const S* /*tag*/) {                                     \
    return views(table(), S{}, [](std::string_view) { return std::string(name); });           \
  }
R2R_ONE_SECTION(SharedSettings, shared_keys, "controller")
R2R_ONE_SECTION(CostSettings, cost_keys, "cost")
R2R_ONE_SECTION(QualitySettings, quality_keys, "quality")
R2R_ONE_SECTION(EstimatorSettings, estimator_keys, "estimator")
R2R_ONE_SECTION(SlackSettings, slack_keys, "effects.slack")
R2R_ONE_SECTION(DriveSettings, drive_keys, "effects.drive")
R2R_ONE_SECTION(MeasurementSettings, measurement_keys, "effects.measurement")
R2R_ONE_SECTION(RewindSettings, rewind_keys, "effects.rewind")
R2R_ONE_SECTION(BacklashSettings, backlash_keys, "effects.backlash")
R2R_ONE_SECTION(DancerSettings, dancer_keys, "layout.dancer")
R2R_ONE_SECTION(UnwindSettings, unwind_keys, "layout.unwind")
R2R_ONE_SECTION(RewindLoopSettings, rewind_loop_keys, "layout.rewind")
R2R_ONE_SECTION(LeadRollSettings, lead_keys, "layout.lead")
#undef R2R_ONE_SECTION

}  // namespace

template <class S>
const std::vector<SettingsField<S>>& settings_fields() {
  static const std::vector<SettingsField<S>> fields = build(static_cast<const S*>(nullptr));
  return fields;
}

template const std::vector<SettingsField<MppiSettings>>& settings_fields<MppiSettings>();
template const std::vector<SettingsField<LmpcSettings>>& settings_fields<LmpcSettings>();
template const std::vector<SettingsField<PiSettings>>& settings_fields<PiSettings>();
template const std::vector<SettingsField<LineParams>>& settings_fields<LineParams>();
template const std::vector<SettingsField<PlantOptions>>& settings_fields<PlantOptions>();
template const std::vector<SettingsField<Scenario>>& settings_fields<Scenario>();
template const std::vector<SettingsField<SharedSettings>>& settings_fields<SharedSettings>();
template const std::vector<SettingsField<CostSettings>>& settings_fields<CostSettings>();
template const std::vector<SettingsField<QualitySettings>>& settings_fields<QualitySettings>();
template const std::vector<SettingsField<EstimatorSettings>>& settings_fields<EstimatorSettings>();
template const std::vector<SettingsField<SlackSettings>>& settings_fields<SlackSettings>();
template const std::vector<SettingsField<DriveSettings>>& settings_fields<DriveSettings>();
template const std::vector<SettingsField<MeasurementSettings>>& settings_fields<MeasurementSettings>();
template const std::vector<SettingsField<RewindSettings>>& settings_fields<RewindSettings>();
template const std::vector<SettingsField<BacklashSettings>>& settings_fields<BacklashSettings>();
template const std::vector<SettingsField<DancerSettings>>& settings_fields<DancerSettings>();
template const std::vector<SettingsField<UnwindSettings>>& settings_fields<UnwindSettings>();
template const std::vector<SettingsField<RewindLoopSettings>>& settings_fields<RewindLoopSettings>();
template const std::vector<SettingsField<LeadRollSettings>>& settings_fields<LeadRollSettings>();

}  // namespace r2r::io
