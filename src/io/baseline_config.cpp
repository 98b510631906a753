// [lmpc], [lmpc_l1] and [pi] sections of scenario files (docs/baselines.md).
#include "r2r/io/baseline_config.hpp"

#include <optional>

#include "r2r/error.hpp"
#include "r2r/io/limits.hpp"
#include "toml_reader.hpp"

namespace r2r::io {

namespace {

// Reads a per-roller key (a number or an array of n numbers) only if present.
void per_roller(TableReader& r, const char* key, int n, Rule rule, std::vector<double>& out) {
  if (r.has(key)) out = r.numbers(key, n, 0.0, rule);
}

void read_lmpc_table(TableReader& r, int n, bool l1_keys, LmpcSettings& s) {
  s.horizon = static_cast<int>(r.integer("horizon", s.horizon, 2, limits::kMaxHorizon));
  if (r.has("q_tension") || r.has("q_speed")) {
    const auto def = s.q.empty() ? LmpcSettings::default_q(n) : s.q;
    const auto qt = r.numbers("q_tension", n, def[0], Rule::kPositive);
    const auto qv = r.numbers("q_speed", n, def[static_cast<std::size_t>(n)], Rule::kPositive);
    s.q.assign(static_cast<std::size_t>(2 * n), 0.0);
    for (int i = 0; i < n; ++i) {
      s.q[static_cast<std::size_t>(i)] = qt[static_cast<std::size_t>(i)];
      s.q[static_cast<std::size_t>(n + i)] = qv[static_cast<std::size_t>(i)];
    }
  }
  s.terminal_weight = r.number("terminal_weight", s.terminal_weight, Rule::kPositive);
  per_roller(r, "du_max", n, Rule::kPositive, s.du_max);
  s.r_weight = r.number("r_weight", s.r_weight, Rule::kPositive);
  s.r_scale = r.number("r_scale", s.r_scale, Rule::kPositive);
  per_roller(r, "u_min", n, Rule::kAny, s.u_min);
  per_roller(r, "u_max", n, Rule::kAny, s.u_max);
  if (!r.boolean("torque_limits", true)) {
    s.u_min.clear();
    s.u_max.clear();
  }
  s.warm_start = r.boolean("warm_start", s.warm_start);
  const std::string solver = r.string("solver", to_string(s.solver), {"auto", "dense", "sparse"});
  s.solver = solver == "dense" ? LmpcSolver::kDense : solver == "sparse" ? LmpcSolver::kSparse : LmpcSolver::kAuto;
  s.sparse_qp.max_iter = static_cast<int>(r.integer("sparse_qp_max_iter", s.sparse_qp.max_iter, 1, limits::kMaxQpIterations));
  s.time_limit_s = r.number("time_limit_s", s.time_limit_s, Rule::kNonNegative);
  s.qp.max_iter = static_cast<int>(r.integer("qp_max_iter", s.qp.max_iter, 1, limits::kMaxQpIterations));
  s.qp.feasibility_tol = r.number("qp_feasibility_tol", s.qp.feasibility_tol, Rule::kPositive);
  if (l1_keys) {
    s.q_l1 = r.number("q_l1", s.q_l1, Rule::kNonNegative);
    s.l1_regularization = r.number("l1_regularization", s.l1_regularization, Rule::kPositive);
  }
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

LmpcSettings lmpc_from_doc(const toml::table& doc, const std::string& file, int n, LmpcVariant variant) {
  LmpcSettings s;
  s.variant = variant;
  TableReader root(doc, file, "");
  if (auto t = root.table("lmpc")) read_lmpc_table(*t, n, false, s);
  if (variant == LmpcVariant::kL1)
    if (auto t = root.table("lmpc_l1")) read_lmpc_table(*t, n, true, s);
  validate_in(s, n, doc, file);
  return s;
}

PiSettings pi_from_doc(const toml::table& doc, const std::string& file, int n) {
  PiSettings s;
  TableReader root(doc, file, "");
  if (auto t = root.table("pi")) {
    TableReader& r = *t;
    per_roller(r, "kp", n, Rule::kNonNegative, s.kp);
    per_roller(r, "ki", n, Rule::kNonNegative, s.ki);
    per_roller(r, "kv", n, Rule::kNonNegative, s.kv);
    per_roller(r, "u_min", n, Rule::kAny, s.u_min);
    per_roller(r, "u_max", n, Rule::kAny, s.u_max);
    if (!r.boolean("torque_limits", true)) {
      s.u_min.clear();
      s.u_max.clear();
    }
    const std::string aw = r.string("anti_windup", to_string(s.anti_windup), {"clamping", "back-calculation"});
    s.anti_windup = aw == "clamping" ? AntiWindup::kClamping : AntiWindup::kBackCalculation;
    s.tracking_time = r.number("tracking_time", s.tracking_time, Rule::kNonNegative);
    s.feed_forward = r.boolean("feed_forward", s.feed_forward);
    r.finish();
  }
  validate_in(s, n, doc, file);
  return s;
}

const toml::table& document_of(const ScenarioFile& file) {
  if (!file.document) throw ConfigError(file.path + ": no parsed document (scenario not loaded from TOML)");
  return *static_cast<const toml::table*>(file.document.get());
}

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
  return lmpc_from_doc(document_of(file), file.path, file.scenario.line.n(), variant);
}

PiSettings read_pi_settings(const ScenarioFile& file) {
  return pi_from_doc(document_of(file), file.path, file.scenario.line.n());
}

LmpcSettings parse_lmpc_settings(const std::string& toml_text, const std::string& name, int n, LmpcVariant variant) {
  const toml::table doc = parse_text(toml_text, name);
  return lmpc_from_doc(doc, name, n, variant);
}

std::vector<std::string> baseline_controller_kinds() { return {"lmpc", "lmpc-l1", "pi"}; }

std::unique_ptr<Controller> make_baseline_controller(const std::string& kind, const ScenarioFile& file,
                                                     std::optional<double> r_scale, std::optional<long> horizon) {
  const LineModel model(file.scenario.line);
  const double dt = file.scenario.dt;
  if (kind == "lmpc" || kind == "lmpc-l1") {
    LmpcSettings s = read_lmpc_settings(file, kind == "lmpc" ? LmpcVariant::kQuadratic : LmpcVariant::kL1);
    if (r_scale) s.r_scale = *r_scale;
    if (horizon) {
      check::at_least("--horizon", *horizon, 2L);
      s.horizon = static_cast<int>(*horizon);
    }
    return std::make_unique<LmpcController>(model, dt, s);
  }
  if (kind == "pi") return std::make_unique<PiController>(model, dt, read_pi_settings(file));
  return nullptr;
}

PiSettings parse_pi_settings(const std::string& toml_text, const std::string& name, int n) {
  const toml::table doc = parse_text(toml_text, name);
  return pi_from_doc(doc, name, n);
}

}  // namespace r2r::io
