// [mppi] and [cost] sections of a scenario file -> MppiSettings and CostSpec (docs/mppi.md).
#include "r2r/io/mppi_config.hpp"

#include <cmath>
#include <memory>
#include <string>

#include "r2r/error.hpp"
#include "r2r/io/limits.hpp"
#include "toml_reader.hpp"

namespace r2r::io {

namespace {
constexpr double kTensionMax = 30.0;    // [N]
constexpr double kTensionWeight = 3e5;
constexpr double kVelocityMax = 0.01;   // [m/s]
constexpr double kVelocityWeight = 1.0;
}  // namespace

CostSpec default_mppi_cost(int n, bool l1, double l1_factor) {
  const Eigen::VectorXd q = bryson_q(n, kTensionMax, kTensionWeight, kVelocityMax, kVelocityWeight);
  return l1 ? CostSpec::quadratic_l1(q, l1_factor * q[0]) : CostSpec::quadratic(q);
}

void read_mppi_config(TableReader* m, TableReader* c, const LineModel& model, MppiSettings& s, CostSpec& cost,
                      std::optional<bool> l1_override) {
  const int n = model.n();
  if (m) {
    s.samples = static_cast<int>(m->integer("samples", s.samples, 1, limits::kMaxSamples));
    s.horizon = static_cast<int>(m->integer("horizon", s.horizon, 2, limits::kMaxHorizon));
    s.lambda = m->number("lambda", s.lambda, Rule::kPositive);
    s.nu = m->number("nu", s.nu, Rule::kPositive);
    s.iterations = static_cast<int>(m->integer("iterations", s.iterations, 1, limits::kMaxIterations));
    s.seed = static_cast<std::uint64_t>(m->integer("seed", static_cast<std::int64_t>(s.seed), 0, limits::kMaxSeed));
    s.threads = static_cast<int>(m->integer("threads", s.threads, 1, limits::kMaxThreads));
    const std::string ci = m->string("cost_integration", to_string(s.cost_integration), {"dt", "literal"});
    s.cost_integration = ci == "dt" ? CostIntegration::kDt : CostIntegration::kLiteral;
    const std::string cc = m->string("control_cost", to_string(s.control_cost), {"deviation", "absolute"});
    s.control_cost = cc == "deviation" ? ControlCostReference::kDeviation : ControlCostReference::kAbsolute;
    const std::string fill = m->string("fill", to_string(s.fill), {"repeat", "equilibrium", "zero"});
    s.fill = fill == "repeat" ? FillRule::kRepeatLast : fill == "equilibrium" ? FillRule::kEquilibrium : FillRule::kZero;
    if (m->has("u_min") != m->has("u_max")) m->fail(m->has("u_min") ? "u_max" : "u_min", "u_min and u_max must be given together");
    if (m->has("u_min")) {
      s.u_min = m->numbers("u_min", n, 0.0);
      s.u_max = m->numbers("u_max", n, 0.0);
      for (int r = 0; r < n; ++r)
        if (!(s.u_min[static_cast<std::size_t>(r)] < s.u_max[static_cast<std::size_t>(r)]))
          m->fail("u_max", "must be > u_min for every roller (roller " + std::to_string(r + 1) + ")");
    }
    s.target_ess = m->number("target_ess", s.target_ess, Rule::kNonNegative);
    if (m->has("exploration_std")) s.exploration_std = m->numbers("exploration_std", n, 0.0, Rule::kPositive);
    s.r_follows_temperature = m->boolean("r_follows_temperature", s.r_follows_temperature);
    s.collapse_ess = m->number("collapse_ess", s.collapse_ess, Rule::kPositive);
    s.collapse_steps = static_cast<int>(m->integer("collapse_steps", s.collapse_steps, 1));
    const std::string oc = m->string("on_collapse", to_string(s.on_collapse), {"none", "ess_temperature"});
    s.on_collapse = oc == "none" ? CollapseRemedy::kNone : CollapseRemedy::kEssTemperature;
    s.collapse_target_ess = m->number("collapse_target_ess", s.collapse_target_ess, Rule::kPositive);
    m->finish();
  }
  try {
    s.validate(n);
  } catch (const ConfigError& e) {
    throw ConfigError((m ? m->file() + ": " : std::string()) + e.what());
  }

  // [cost]
  Eigen::VectorXd q(2 * n);
  bool l1 = false;
  double l1_weight = 0.0;
  CostSpec out;
  if (c) {
    const double t_max = c->number("tension_max", kTensionMax, Rule::kPositive);
    const double w_t = c->number("tension_weight", kTensionWeight, Rule::kNonNegative);
    const double v_max = c->number("velocity_max", kVelocityMax, Rule::kPositive);
    const double w_v = c->number("velocity_weight", kVelocityWeight, Rule::kNonNegative);
    q = bryson_q(n, t_max, w_t, v_max, w_v);
    if (!std::isfinite(q[0])) c->fail("tension_max", "gives Q_T = tension_weight / tension_max^2 = " + check::fmt(q[0]) + ", must be finite");
    if (!std::isfinite(q[n])) c->fail("velocity_max", "gives Q_v = velocity_weight / velocity_max^2 = " + check::fmt(q[n]) + ", must be finite");
    if (c->has("q_tension")) {
      const auto v = c->numbers("q_tension", n, 0.0, Rule::kNonNegative);
      for (int i = 0; i < n; ++i) q[i] = v[static_cast<std::size_t>(i)];
    }
    if (c->has("q_velocity")) {
      const auto v = c->numbers("q_velocity", n, 0.0, Rule::kNonNegative);
      for (int i = 0; i < n; ++i) q[n + i] = v[static_cast<std::size_t>(i)];
    }
    l1 = c->boolean("l1", false);
    const double factor = c->number("q_l1_factor", 1.0, Rule::kNonNegative);
    l1_weight = c->has("q_l1") ? c->number("q_l1", Rule::kNonNegative) : factor * q[0];
    if (l1_override) l1 = *l1_override;
    out.add(std::make_shared<QuadraticTracking>(q));
    if (l1) out.add(std::make_shared<L1Tension>(), l1_weight);
    if (c->has("band")) {
      const double band = c->number("band", Rule::kNonNegative);
      const bool count = c->boolean("band_count", false);
      out.add(std::make_shared<TensionBand>(band, count), c->number("band_weight", 1.0, Rule::kNonNegative));
    }
    if (c->has("t_min") || c->has("t_max")) {
      const double lo = c->number("t_min", 0.0);
      const double hi = c->number("t_max", model.ea().minCoeff());
      if (!(lo < hi)) c->fail("t_max", "must be > t_min");
      out.add(std::make_shared<TensionLimits>(lo, hi), c->number("limits_weight", 1e4, Rule::kNonNegative));
    }
    out.terminal_weight = c->number("terminal_weight", 1.0, Rule::kNonNegative);
    c->finish();
  } else {
    out = default_mppi_cost(n, l1_override.value_or(false));
  }
  cost = std::move(out);
}

}  // namespace r2r::io
