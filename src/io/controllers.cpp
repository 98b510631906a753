#include "r2r/io/controllers.hpp"

#include "drive_limits.hpp"

#include <algorithm>
#include <cmath>

#include "r2r/cost.hpp"
#include "r2r/error.hpp"
#include "r2r/io/baseline_config.hpp"
#include "r2r/io/estimator_config.hpp"
#include "r2r/io/limits.hpp"
#include "r2r/io/mppi_config.hpp"
#include "r2r/io/quality_config.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/pi.hpp"
#include "toml_reader.hpp"

namespace r2r::io {

namespace {

/// Equilibrium-torque feed-forward (no feedback): the open-loop baseline.
class FeedForward final : public Controller {
 public:
  explicit FeedForward(int n) { out_.u.setZero(n); }
  std::string name() const override { return "ff"; }
  int horizon() const override { return 1; }
  void reset() override {}
  const ControlOutput& step(const ControlInput& in) override {
    out_.u = in.reference[0].u_eq;
    out_.status = ControlStatus::kOk;
    return out_;
  }

 private:
  ControlOutput out_;
};

const toml::table& document(const ScenarioFile& f) {
  if (!f.document) throw ConfigError(f.path + ": scenario document missing (load it with load_scenario)");
  return *static_cast<const toml::table*>(f.document.get());
}

bool section_has(const ScenarioFile& f, const char* section, const char* key) {
  const auto* t = document(f)[section].as_table();
  return t != nullptr && t->contains(key);
}

/// The MPPI settings and cost of a scenario ([mppi], [cost]) with the command-line overrides.
void mppi_config(const ScenarioFile& f, const ControllerOverrides& o, MppiSettings& s, CostSpec& cost) {
  const toml::table& doc = document(f);
  std::optional<TableReader> m, c;
  if (const auto* t = doc["mppi"].as_table()) m.emplace(*t, f.path, "mppi");
  if (const auto* t = doc["cost"].as_table()) c.emplace(*t, f.path, "cost");
  std::optional<bool> l1;
  if (o.cost) l1 = *o.cost == "quadratic+l1";
  const LineModel model(f.scenario.line);
  read_mppi_config(m ? &*m : nullptr, c ? &*c : nullptr, model, s, cost, l1);
  if (o.samples) s.samples = static_cast<int>(*o.samples);
  if (o.horizon) s.horizon = static_cast<int>(*o.horizon);
  if (o.threads) s.threads = static_cast<int>(*o.threads);
  if (o.iterations) s.iterations = static_cast<int>(*o.iterations);
  if (o.lambda) s.lambda = *o.lambda;
  if (o.nu) s.nu = *o.nu;
  if (o.target_ess) s.target_ess = *o.target_ess;
  if (o.r_follows_temperature) s.r_follows_temperature = *o.r_follows_temperature;
  if (o.on_collapse) s.on_collapse = *o.on_collapse == "none" ? CollapseRemedy::kNone : CollapseRemedy::kEssTemperature;
  // The run seed keys the controller's sampling unless [mppi] fixes its own seed.
  if (o.seed && !section_has(f, "mppi", "seed")) s.seed = *o.seed * 0x9E3779B97F4A7C15ull + 1;
  s.validate(model.n());
}

/// Q diagonal and L1 weight of an MPPI cost (the terms read from [cost]).
void cost_weights(const CostSpec& cost, Eigen::VectorXd& q, double& q_l1) {
  q_l1 = 0.0;
  for (const auto& e : cost.stage) {
    if (const auto* quad = dynamic_cast<const QuadraticTracking*>(e.term.get())) q = e.weight * quad->q();
    if (dynamic_cast<const L1Tension*>(e.term.get()) != nullptr) q_l1 = e.weight;
  }
}

std::string mb(double bytes) { return check::fmt(std::ceil(bytes / 1e6)) + " MB"; }

}  // namespace

// Upper bound of the MPPI workspace [bytes]: per-block records of the (H-1) N plan at the
// smallest block (16 rollouts) plus each worker's block of at most 256 rollouts (8 float buffers).
double mppi_workspace_bytes(const MppiSettings& s, int n) {
  const double flat = static_cast<double>(s.horizon - 1) * n;
  return 8.0 * std::ceil(s.samples / 16.0) * (flat + 8.0) + s.threads * 256.0 * (flat + 4.0 * n + 8.0) * 4.0 * 8.0;
}

namespace {

/// The dense LMPC QP and condensing matrices [bytes]: five nz x nz matrices (Hessian, factors),
/// the constraint matrix and its transpose (m x nz), the prediction blocks (2 x 2N x N H).
double lmpc_bytes(const LmpcSettings& s, int n) {
  const double nz = (s.variant == LmpcVariant::kL1 ? 2.0 : 1.0) * n * s.horizon;
  const double m = s.variant == LmpcVariant::kL1 ? 2.0 * n * s.horizon : 0.0;
  return 8.0 * (5.0 * nz * nz + 2.0 * m * nz + 4.0 * n * n * s.horizon);
}

// At load only the sections the file has are checked for memory (the defaults of a controller
// that is never built must not refuse a large line); make_controller checks the one it builds.
void check_memory(const ScenarioFile& f, const char* section, const char* key, const std::string& what, double bytes) {
  if (bytes <= limits::kMaxMemoryBytes) return;
  if (!document(f)[section].as_table()) return;
  std::string where = f.path;
  if (const auto* t = document(f)[section].as_table()) {
    const toml::node* n = t->get(key);
    const auto line = (n ? n->source() : t->source()).begin.line;
    if (line > 0) where += ":" + std::to_string(line);
  }
  throw ConfigError(where + ": " + section + "." + key + ": " + what + " needs about " + mb(bytes) +
                    ", must be <= " + mb(limits::kMaxMemoryBytes) + " (io::limits::kMaxMemoryBytes)");
}

void validate_sections(const ScenarioFile& file);

}  // namespace

void validate_controller_sections(const ScenarioFile& file) {
  try {
    validate_sections(file);
  } catch (const ConfigError& e) {
    throw_located(document(file), file.path, e.what());
  }
}

namespace {
void validate_sections(const ScenarioFile& file) {
  const int n = file.scenario.line.n();
  MppiSettings ms;
  CostSpec cost;
  mppi_config(file, {}, ms, cost);
  check_memory(file, "mppi", "samples", "MPPI with K = " + std::to_string(ms.samples) + ", H = " +
                                            std::to_string(ms.horizon) + ", N = " + std::to_string(n),
               mppi_workspace_bytes(ms, n));
  for (const LmpcVariant v : {LmpcVariant::kQuadratic, LmpcVariant::kL1}) {
    const LmpcSettings ls = read_lmpc_settings(file, v);
    check_memory(file, v == LmpcVariant::kL1 && section_has(file, "lmpc_l1", "horizon") ? "lmpc_l1" : "lmpc",
                 "horizon",
                 std::string(v == LmpcVariant::kL1 ? "LMPC-L1" : "LMPC") + " with H = " + std::to_string(ls.horizon) +
                     ", N = " + std::to_string(n),
                 lmpc_bytes(ls, n));
  }
  (void)read_pi_settings(file);
  (void)read_estimator_settings(file);
  (void)read_quality_settings(file);
}
}  // namespace

void check_controller_memory(const std::string& kind, const ScenarioFile& file, const ControllerOverrides& o) {
  const int n = file.scenario.line.n();
  if (kind == "mppi") {
    MppiSettings ms;
    CostSpec cost;
    mppi_config(file, o, ms, cost);
    const double bytes = mppi_workspace_bytes(ms, n);
    if (bytes > limits::kMaxMemoryBytes)
      throw ConfigError("--samples/--horizon/--threads: MPPI with K = " + std::to_string(ms.samples) + ", H = " +
                        std::to_string(ms.horizon) + ", N = " + std::to_string(n) + " needs about " + mb(bytes) +
                        ", must be <= " + mb(limits::kMaxMemoryBytes));
  }
  if (kind == "lmpc" || kind == "lmpc-l1" || kind == "nmpc") {
    LmpcSettings ls = read_lmpc_settings(file, kind == "lmpc-l1" ? LmpcVariant::kL1 : LmpcVariant::kQuadratic);
    if (o.horizon) ls.horizon = static_cast<int>(*o.horizon);
    const double bytes = lmpc_bytes(ls, n);
    if (bytes > limits::kMaxMemoryBytes)
      throw ConfigError("--horizon: " + kind + " with H = " + std::to_string(ls.horizon) + ", N = " +
                        std::to_string(n) + " needs about " + mb(bytes) + ", must be <= " + mb(limits::kMaxMemoryBytes));
  }
}

MppiSettings make_mppi_settings(const ScenarioFile& file) {
  MppiSettings s;
  CostSpec cost;
  mppi_config(file, {}, s, cost);
  return s;
}

std::vector<std::string> controller_kinds() { return {"mppi", "lmpc", "lmpc-l1", "pi", "ff"}; }

namespace {
std::unique_ptr<Controller> build(const std::string& kind, const ScenarioFile& file, const ControllerOverrides& o,
                                  bool knows_drive = false);
std::unique_ptr<Controller> build_located(const std::string& kind, const ScenarioFile& file,
                                          const ControllerOverrides& o, bool knows_drive);
}  // namespace

std::unique_ptr<Controller> make_controller(const std::string& kind, const ScenarioFile& file,
                                            const ControllerOverrides& o) {
  // "<kind>+kf": the controller acting on a Kalman estimate (estimator_config.hpp).
  if (kind.size() > 3 && kind.ends_with("+kf"))
    return with_estimator(make_controller(kind.substr(0, kind.size() - 3), file, o), file);
  // "<kind>+drive": lmpc, lmpc-l1 or mppi planning with the scenario's [effects.drive] rate limits
  // and delay (drive_limits.hpp, docs/where-mppi-wins.md).
  const bool knows_drive = kind.size() > 6 && kind.ends_with("+drive");
  const std::string base = knows_drive ? kind.substr(0, kind.size() - 6) : kind;
  if (knows_drive && base != "lmpc" && base != "lmpc-l1" && base != "mppi")
    throw ConfigError("--controller = " + check::quote(kind, 40) + ": '+drive' needs lmpc, lmpc-l1 or mppi (a model-based controller)");
  if (knows_drive) return build_located(base, file, o, true);
  const std::vector<std::string> kinds = controller_kinds();
  if (std::find(kinds.begin(), kinds.end(), kind) == kinds.end()) {
    std::string list;
    for (const auto& k : kinds) list += (list.empty() ? "" : ", ") + k;
    throw ConfigError("--controller = " + check::quote(kind, 40) + ": unknown controller (one of " + list + ")");
  }
  return build_located(kind, file, o, false);
}

namespace {
std::unique_ptr<Controller> build_located(const std::string& kind, const ScenarioFile& file, const ControllerOverrides& o,
                                          bool knows_drive) {
  try {
    return build(kind, file, o, knows_drive);
  } catch (const ConfigError& e) {
    // Core validation (constructors, settings) names the key; add the file and line.
    if (std::string(e.what()).rfind("--", 0) == 0) throw;  // a command-line flag
    throw_located(document(file), file.path, e.what());
  }
}

std::unique_ptr<Controller> build(const std::string& kind, const ScenarioFile& file, const ControllerOverrides& o,
                                  bool knows_drive) {
  check_controller_memory(kind, file, o);
  const DriveLimits drive = knows_drive ? drive_limits_for(kind, file) : DriveLimits{};
  const LineModel model(file.scenario.line);
  const double dt = file.scenario.dt;
  if (kind == "ff") return std::make_unique<FeedForward>(model.n());
  if (kind == "mppi") {
    MppiSettings s;
    CostSpec cost;
    mppi_config(file, o, s, cost);
    add_quality_cost(file, cost);  // [quality]: the criterion's term (quality_config.hpp)
    s.rate_limit = drive.rate_limit;
    s.input_delay = drive.delay;
    return std::make_unique<MppiController>(model, dt, s, cost);
  }
  if (kind == "lmpc" || kind == "lmpc-l1") {
    const bool l1 = kind == "lmpc-l1";
    LmpcSettings s = read_lmpc_settings(file, l1 ? LmpcVariant::kL1 : LmpcVariant::kQuadratic);
    // One Q for every controller (paper, 5.1): unless [lmpc] sets its own, the LMPC takes the state
    // weights of [cost], and lmpc-l1 the L1 weight of [cost] (as MPPI with --cost quadratic+l1).
    MppiSettings ms;
    CostSpec cost;
    ControllerOverrides co;
    co.cost = "quadratic+l1";
    mppi_config(file, co, ms, cost);
    Eigen::VectorXd q;
    double q_l1 = 0.0;
    cost_weights(cost, q, q_l1);
    const bool own_q = section_has(file, "lmpc", "q_tension") || section_has(file, "lmpc", "q_speed") ||
                       section_has(file, "lmpc_l1", "q_tension") || section_has(file, "lmpc_l1", "q_speed");
    if (!own_q && q.size() == model.nx()) {
      s.q.assign(q.data(), q.data() + q.size());
      // The LMPC's Q must be positive definite; name the [cost] key it came from.
      for (int i = 0; i < model.nx(); ++i)
        if (!(q[i] > 0.0))
          throw_located(document(file), file.path,
                        std::string(i < model.n() ? "cost.q_tension" : "cost.q_velocity") + ": entry " +
                            std::to_string(i % model.n() + 1) + " = " + check::fmt(q[i]) + ": must be > 0 for " + kind +
                            " (its Q must be positive definite; [lmpc] q_tension/q_speed can set its own)");
    }
    if (l1 && !section_has(file, "lmpc", "q_l1") && !section_has(file, "lmpc_l1", "q_l1") && q_l1 > 0) s.q_l1 = q_l1;
    if (o.r_scale) s.r_scale = *o.r_scale;
    // [quality] criterion = "band" with lmpc_dead_zone = true: lmpc-l1 gets the dead-zone L1.
    if (l1) {
      const QualitySettings qs = read_quality_settings(file);
      if (qs.criterion == Criterion::kBand && qs.lmpc_dead_zone) s.l1_band = qs.band;
    }
    if (o.horizon) s.horizon = static_cast<int>(*o.horizon);
    s.rate_limit = drive.rate_limit;
    s.input_delay = drive.delay;
    apply_exact_criterion(read_quality_settings(file), q_l1, s, model.n());
    return std::make_unique<LmpcController>(model, dt, s);
  }
  if (kind == "pi") return std::make_unique<PiController>(model, dt, read_pi_settings(file));
  return nullptr;
}
}  // namespace

}  // namespace r2r::io
