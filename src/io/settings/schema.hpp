#pragma once
// Private to r2r_io: the settings schema. One table per settings struct (settings_keys.cpp): each
// entry is a TOML key with its field, rule, unit, default (read from the struct's own default),
// command-line flag and one doc line. The section readers (mppi_config.cpp, baseline_config.cpp,
// cost_config.cpp), the `r2r run` flags, the Python overrides and the key tables in docs/ (`r2r keys`)
// all come from these tables (docs/scenarios.md, "Settings schema").
#include <cstdint>
#include <optional>
#include <type_traits>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "r2r/estimator.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/line_effects.hpp"
#include "r2r/line_layout.hpp"
#include "r2r/quality.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/pi.hpp"
#include "r2r/simulation.hpp"
#include "toml/toml_reader.hpp"

namespace r2r::io {

/// An enum field read as one of a list of strings.
template <class S>
struct Choice {
  std::string (*get)(const S&);
  void (*set)(S&, const std::string&);
  std::string_view options;  ///< "a|b|c": one spelling per value, the same as Python's enum names
  std::string_view deprecated = {};  ///< "old>new|...": old spellings, still read (with a warning)
};

/// Where a key's value goes. monostate: the section's reader reads this key itself (rules that
/// join two keys, or a value that is transformed); the entry still documents it.
template <class S>
using Field = std::variant<std::monostate, double& (*)(S&), int& (*)(S&), std::uint64_t& (*)(S&), bool& (*)(S&),
                           std::vector<double>& (*)(S&), Choice<S>>;

/// Whether (and how) a key is also a controller flag: `r2r run --<key>` (with '-' for '_'), a suite
/// row's key and a Python keyword, all named after the key unless `name` says otherwise. A flag is
/// applied as a section value of this key (io::flag_section_value), read by the section's reader.
struct Flag {
  bool on = false;
  std::string_view name = {};   ///< the flag's name where it is not the key's ("cost" for [cost] l1)
  std::string_view words = {};  ///< "word=toml|...": the flag's own values, each a value of the key
  std::string_view doc = {};    ///< the flag's help where it is not the key's doc
};
inline constexpr Flag kFlag{true};

/// A variant member with a default (a plain `Field<S> field{}` trips GCC 12-14, PR "nothrow_spec_p").
template <class V>
struct Slot {
  V v;
  Slot() noexcept {}
  template <class T>
  Slot(T t) noexcept : v(t) {}  // NOLINT: implicit, for designated initializers
};

template <class S>
struct Key {
  std::string_view key;
  Slot<Field<S>> field = {};
  Rule rule = Rule::kAny;                        ///< numbers and per-roller entries
  std::int64_t min = 0, max = INT32_MAX;         ///< integers
  std::string_view unit = {}, doc = {};
  Flag flag = {};                                ///< the key as a flag (kFlag), or not (default)
  std::string_view old_key = {};                 ///< deprecated spelling, still read (with a warning)
  std::string_view default_text = {};            ///< the default in words, where the struct's value needs them
  std::string_view rule_text = {};               ///< the rule in words (monostate fields, joint rules)
};

/// Accessor of a settings field: R2R_FIELD(MppiSettings, lambda).
#define R2R_FIELD(S, member) +[](S& s) -> auto& { return s.member; }

/// "a|b" -> {"a", "b"}.
std::vector<std::string> split_options(std::string_view options);

/// "file:line: warning: section.old is deprecated, use section.new ..." on the warning sink
/// (stderr unless set_warning_sink), once per message.
void warn_deprecated(const TableReader& r, std::string_view old_key, std::string_view new_key);

/// "file:line: warning: section.key = \"old\" is deprecated, use \"new\" ..." (once per message).
void warn_deprecated_value(const TableReader& r, std::string_view key, std::string_view old_value, std::string_view new_value);

/// Reads a Choice entry that is present: one of its options, or a deprecated spelling (warned, then mapped).
template <class S>
std::string read_choice(TableReader& r, std::string_view name, const Choice<S>& c, const S& s) {
  std::vector<std::string> accepted = split_options(c.options);
  std::vector<std::pair<std::string, std::string>> old;
  if (!c.deprecated.empty())
    for (const std::string& pair : split_options(c.deprecated)) {
      const std::size_t gt = pair.find('>');
      old.emplace_back(pair.substr(0, gt), pair.substr(gt + 1));
    }
  for (const auto& [from, to] : old) accepted.push_back(from);
  std::string v = r.string(name, c.get(s), accepted);
  for (std::size_t i = 0; i < old.size(); ++i)
    if (v == old[i].first) {
      warn_deprecated_value(r, name, v, old[i].second);
      return old[i].second;
    }
  return v;
}

/// The key to read for entry `k` of table `r`: its name, or its deprecated spelling (warned) when
/// only that is present; both present is an error.
template <class S>
std::string_view key_in(TableReader& r, const Key<S>& k) {
  if (k.old_key.empty() || !r.has(k.old_key)) return k.key;
  if (r.has(k.key)) r.fail(k.old_key, "is the deprecated spelling of " + r.field(k.key) + ", give only one of them");
  warn_deprecated(r, k.old_key, k.key);
  return k.old_key;
}

/// Reads every entry with a field; entries without one are left to the caller (n = rollers).
template <class S>
void read_keys(TableReader& r, const std::vector<Key<S>>& keys, int n, S& s) {
  for (const Key<S>& k : keys) {
    const std::string_view name = key_in(r, k);
    r.known(k.key);  // finish()'s "did you mean" knows every key of the table
    if (!r.has(name)) continue;
    std::visit(
        [&](auto&& f) {
          using F = std::decay_t<decltype(f)>;
          if constexpr (std::is_same_v<F, double& (*)(S&)>) f(s) = r.number(name, f(s), k.rule);
          else if constexpr (std::is_same_v<F, int& (*)(S&)>) f(s) = static_cast<int>(r.integer(name, f(s), k.min, k.max));
          else if constexpr (std::is_same_v<F, std::uint64_t& (*)(S&)>)
            f(s) = static_cast<std::uint64_t>(r.integer(name, static_cast<std::int64_t>(f(s)), k.min, k.max));
          else if constexpr (std::is_same_v<F, bool& (*)(S&)>) f(s) = r.boolean(name, f(s));
          else if constexpr (std::is_same_v<F, std::vector<double>& (*)(S&)>) f(s) = r.numbers(name, n, 0.0, k.rule);
          else if constexpr (std::is_same_v<F, Choice<S>>) f.set(s, read_choice(r, name, f, s));
        },
        k.field.v);
  }
}

/// The "type and rule" words of entry k, as in the docs' table (its rule_text, else from its field
/// and rule); *default_words and *old_values, when given, get its default in words (from
/// `defaults`, a default-constructed struct) and the note on its deprecated spellings.
template <class S>
std::string type_and_rule(const Key<S>& k, S defaults, std::string* default_words = nullptr,
                          std::string* old_values = nullptr);

/// The markdown rows of a table (key, rule, default, unit, flag, meaning); `defaults` is a
/// default-constructed struct.
template <class S>
std::string markdown_rows(const std::vector<Key<S>>& keys, S defaults);

// The tables (settings_keys.cpp). The [cost] and [controller] structs are private to r2r_io.
struct CostSettings;
struct SharedSettings;
const std::vector<Key<MppiSettings>>& mppi_keys();
const std::vector<Key<LmpcSettings>>& lmpc_keys();     ///< [lmpc]
const std::vector<Key<LmpcSettings>>& lmpc_l1_keys();  ///< [lmpc_l1]: [lmpc]'s and its own
const std::vector<Key<PiSettings>>& pi_keys();
const std::vector<Key<CostSettings>>& cost_keys();
const std::vector<Key<SharedSettings>>& shared_keys();  ///< [controller]
const std::vector<Key<QualitySettings>>& quality_keys();
const std::vector<Key<EstimatorSettings>>& estimator_keys();
const std::vector<Key<SlackSettings>>& slack_keys();              ///< [effects.slack]
const std::vector<Key<DriveSettings>>& drive_keys();              ///< [effects.drive]
const std::vector<Key<MeasurementSettings>>& measurement_keys();  ///< [effects.measurement]
const std::vector<Key<RewindSettings>>& rewind_keys();            ///< [effects.rewind]
const std::vector<Key<BacklashSettings>>& backlash_keys();        ///< [effects.backlash]
const std::vector<Key<DancerSettings>>& dancer_keys();            ///< [layout.dancer]
const std::vector<Key<UnwindSettings>>& unwind_keys();            ///< [layout.unwind]
const std::vector<Key<RewindLoopSettings>>& rewind_loop_keys();   ///< [layout.rewind]
const std::vector<Key<LeadRollSettings>>& lead_keys();            ///< [layout.lead]
// The scenario's own sections (scenario_keys.cpp).
const std::vector<Key<LineParams>>& line_keys();      ///< [line] and [plant.line]
const std::vector<Key<Scenario>>& simulation_keys();  ///< [simulation]
const std::vector<Key<PlantOptions>>& plant_keys();   ///< [plant]
const std::vector<Key<Scenario>>& reference_keys();   ///< [reference] (schedules: read by hand)
const std::vector<Key<Scenario>>& initial_keys();     ///< [initial] (read by hand)

}  // namespace r2r::io
