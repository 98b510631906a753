// [lmpc], [lmpc_l1] and [pi] sections of scenario files (docs/baselines.md).
#include "r2r/io/baseline_config.hpp"

#include <optional>

#include "settings/cost_config.hpp"
#include "r2r/error.hpp"
#include "settings/schema.hpp"

namespace r2r::io {

namespace {

void read_lmpc_table(TableReader& r, int n, bool l1_keys, LmpcSettings& s) {
  const auto& keys = l1_keys ? lmpc_l1_keys() : lmpc_keys();
  read_keys(r, keys, n, s);
  // This controller's own Q entries, over [cost]'s.
  for (const Key<LmpcSettings>& k : keys) {
    if (k.key != "q_tension" && k.key != "q_velocity") continue;
    const std::string_view name = key_in(r, k);
    if (!r.has(name)) continue;
    const auto v = r.numbers(name, n, 0.0, Rule::kPositive);
    const std::size_t off = k.key == "q_tension" ? 0 : static_cast<std::size_t>(n);
    for (std::size_t i = 0; i < v.size(); ++i) s.q[off + i] = v[i];
  }
  read_torque_limits(r, n, s.u_min, s.u_max);
  r.finish();
}

// Runs the settings' own validation with the file and the key's line in the message.
template <class S>
void validate_in(const S& s, int n, const toml::table& doc, const std::string& file) {
  try {
    s.validate(n);
  } catch (const ConfigError& e) {
    throw_located(doc, file, e.what());
  }
}

}  // namespace

LmpcSettings lmpc_from_doc(const toml::table& doc, const std::string& file, int n, LmpcVariant variant) {
  LmpcSettings s;
  s.variant = variant;
  const TrackingWeights w = tracking_weights(read_cost_settings(doc, file, n), n);
  s.q.assign(w.q.data(), w.q.data() + w.q.size());
  if (variant == LmpcVariant::kL1) s.q_l1 = w.q_l1;
  shared_torque_limits(read_shared_settings(doc, file, n), s.u_min, s.u_max);
  if (auto t = section_reader(doc, file, "lmpc")) read_lmpc_table(*t, n, false, s);
  if (variant == LmpcVariant::kL1)
    if (auto t = section_reader(doc, file, "lmpc_l1")) read_lmpc_table(*t, n, true, s);
  validate_in(s, n, doc, file);
  return s;
}

PiSettings pi_from_doc(const toml::table& doc, const std::string& file, int n) {
  PiSettings s;
  shared_torque_limits(read_shared_settings(doc, file, n), s.u_min, s.u_max);
  if (auto t = section_reader(doc, file, "pi")) {
    read_keys(*t, pi_keys(), n, s);
    read_torque_limits(*t, n, s.u_min, s.u_max);
    t->finish();
  }
  validate_in(s, n, doc, file);
  return s;
}

namespace {

toml::table parse_text(const std::string& text, const std::string& name) {
  try {
    return toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw ConfigError(name + ":" + std::to_string(b.line) + ": " + std::string(e.description()));
  }
}

}  // namespace

LmpcSettings read_lmpc_settings(const ScenarioFile& file, LmpcVariant variant) {
  const ControllerSettings& c = controller_settings(file);
  return variant == LmpcVariant::kL1 ? c.lmpc_l1 : c.lmpc;
}

PiSettings read_pi_settings(const ScenarioFile& file) { return controller_settings(file).pi; }

LmpcSettings parse_lmpc_settings(const std::string& toml_text, const std::string& name, int n, LmpcVariant variant) {
  const toml::table doc = parse_text(toml_text, name);
  return lmpc_from_doc(doc, name, n, variant);
}

PiSettings parse_pi_settings(const std::string& toml_text, const std::string& name, int n) {
  const toml::table doc = parse_text(toml_text, name);
  return pi_from_doc(doc, name, n);
}

}  // namespace r2r::io
