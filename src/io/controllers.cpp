#include "r2r/io/controllers.hpp"

#include "r2r/cost.hpp"
#include "r2r/error.hpp"
#include "r2r/io/baseline_config.hpp"
#include "r2r/io/estimator_config.hpp"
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

}  // namespace

std::vector<std::string> controller_kinds() { return {"mppi", "lmpc", "lmpc-l1", "pi", "ff"}; }

std::unique_ptr<Controller> make_controller(const std::string& kind, const ScenarioFile& file,
                                            const ControllerOverrides& o) {
  // "<kind>+kf": the controller acting on a Kalman estimate (estimator_config.hpp).
  if (kind.size() > 3 && kind.ends_with("+kf"))
    return with_estimator(make_controller(kind.substr(0, kind.size() - 3), file, o), file);
  const LineModel model(file.scenario.line);
  const double dt = file.scenario.dt;
  if (kind == "ff") return std::make_unique<FeedForward>(model.n());
  if (kind == "mppi") {
    MppiSettings s;
    CostSpec cost;
    mppi_config(file, o, s, cost);
    add_quality_cost(file, cost);  // [quality]: the criterion's term (quality_config.hpp)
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
    if (!own_q && q.size() == model.nx()) s.q.assign(q.data(), q.data() + q.size());
    if (l1 && !section_has(file, "lmpc", "q_l1") && !section_has(file, "lmpc_l1", "q_l1") && q_l1 > 0) s.q_l1 = q_l1;
    if (o.r_scale) s.r_scale = *o.r_scale;
    // [quality] criterion = "band" with lmpc_dead_zone = true: lmpc-l1 gets the dead-zone L1.
    if (l1) {
      const QualitySettings qs = read_quality_settings(file);
      if (qs.criterion == Criterion::kBand && qs.lmpc_dead_zone) s.l1_band = qs.band;
    }
    if (o.horizon) s.horizon = static_cast<int>(*o.horizon);
    return std::make_unique<LmpcController>(model, dt, s);
  }
  if (kind == "pi") return std::make_unique<PiController>(model, dt, read_pi_settings(file));
  std::string list;
  for (const auto& k : controller_kinds()) list += (list.empty() ? "" : ", ") + k;
  throw ConfigError("--controller = " + kind + ": unknown controller (one of " + list + ")");
}

}  // namespace r2r::io
