// The CUDA engine's configuration from the CPU controller's workspace (engine.hpp): the same
// float rows, roller constants and cost entries the CPU rollouts use, as plain arrays.
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>

#include "../../icdf16_table.hpp"
#include "../../workspace.hpp"
#include "engine.hpp"
#include "r2r/cost.hpp"
#include "r2r/error.hpp"

namespace r2r::mppi_cuda {

namespace {

/// The device form of one cost entry; throws ConfigError for a term the device cannot evaluate.
Term device_term(const mppi_detail::RolloutEntry& e, int n, std::vector<float>& q_pool, const std::string& where) {
  Term t;
  t.weight = e.weight;
  const CostTerm* term = e.term;
  const CostTermDescription d = term->describe();
  if (d.kind == CostTermKind::kQuadratic) {
    t.kind = kTermQuadratic;
    t.q_offset = static_cast<int>(q_pool.size());
    for (int c = 0; c < 2 * n; ++c)
      q_pool.push_back(c < static_cast<int>(d.q.size()) ? static_cast<float>(d.q[static_cast<std::size_t>(c)]) : 0.0f);
  } else if (d.kind == CostTermKind::kL1Tension) {
    t.kind = kTermL1;
  } else if (const auto* band = dynamic_cast<const TensionBand*>(term)) {
    if (!band->band().uniform_newtons())
      throw ConfigError("mppi.backend: \"cuda\" evaluates a band of one width in N; " + where + " band is " +
                        band->band().text() + " (use backend = \"cpu\")");
    t.kind = band->counts() ? kTermBandCount : kTermBand;
    t.a = static_cast<float>(band->band().width[0]);
  } else if (const auto* lim = dynamic_cast<const TensionLimits*>(term)) {
    t.kind = kTermLimits;
    t.a = static_cast<float>(lim->t_min());
    t.b = static_cast<float>(lim->t_max());
  } else {
    throw ConfigError("mppi.backend: \"cuda\" evaluates only the built-in cost terms (quadratic, l1_tension, band, "
                      "band_count, limits); " + where + " term '" + term->name() +
                      "' is a custom term (use backend = \"cpu\")");
  }
  return t;
}

}  // namespace

EngineConfig make_engine_config(const mppi_detail::Workspace& ws) {
  const MppiSettings& s = ws.settings;
  if (s.r_follows_temperature)
    throw ConfigError("mppi.backend: \"cuda\" does not implement r_follows_temperature (use backend = \"cpu\")");
  if (ws.n > kMaxRollers)
    throw ConfigError("mppi.backend: \"cuda\" rolls out at most " + std::to_string(kMaxRollers) + " rollers (N = " +
                      std::to_string(ws.n) + "; use backend = \"cpu\")");
  const std::size_t nstage = ws.cost.stage.size();
  const std::size_t nterm = ws.terminal_uses_stage ? ws.cost.stage.size() : ws.cost.terminal.size();
  if (nstage > static_cast<std::size_t>(kMaxTerms) || nterm > static_cast<std::size_t>(kMaxTerms))
    throw ConfigError("mppi.backend: \"cuda\" takes at most " + std::to_string(kMaxTerms) +
                      " cost entries per list (use backend = \"cpu\")");

  EngineConfig c;
  Problem& p = c.problem;
  p.n = ws.n;
  p.h = ws.h;
  p.k = ws.k;
  p.nflat = ws.nflat;
  p.group_rows = ws.group_rows;
  p.rows = ws.rows();
  p.key0 = static_cast<std::uint32_t>(s.seed);
  p.key1 = static_cast<std::uint32_t>(s.seed >> 32);
  p.dt = static_cast<float>(ws.dt);
  p.cost_scale = ws.cost_scale;
  p.has_limits = ws.constants.has_limits ? 1 : 0;
  p.drive_clamp = (!s.rate_limit.empty() || s.input_delay) ? 1 : 0;
  p.input_delay = s.input_delay ? 1 : 0;
  p.icdf16 = s.normals == NormalTransform::kIcdf16 ? 1 : 0;
  // The entries as the workspace holds them (terminal weights include terminal_weight), by their
  // original terms (the workspace may have demoted a fifth built-in term to kCustom).
  p.nstage = static_cast<int>(ws.stage.size());
  p.nterminal = static_cast<int>(ws.terminal.size());
  p.terminal_part0 = ws.terminal_part0;
  p.nparts = ws.nparts;
  for (std::size_t e = 0; e < ws.stage.size(); ++e)
    p.stage[e] = device_term(ws.stage[e], ws.n, c.q, "stage");
  for (std::size_t e = 0; e < ws.terminal.size(); ++e)
    p.terminal[e] = device_term(ws.terminal[e], ws.n, c.q, "terminal");

  for (const auto& rm : ws.roller) c.roller.push_back({rm.ea_over_l, rm.inv_l, rm.r2_over_j, rm.f_over_j, rm.r_over_j});
  c.quad_half = ws.ctrl_quad_half;
  c.row_sigma = ws.row_sigma;
  c.row_lo = ws.row_lo;
  c.row_hi = ws.row_hi;
  c.rate_step.assign(static_cast<std::size_t>(ws.n), mppi_detail::kInf);
  c.rate_step_d.assign(static_cast<std::size_t>(ws.n), std::numeric_limits<double>::infinity());
  if (!s.rate_limit.empty())
    for (int r = 0; r < ws.n; ++r) {
      const double rl = s.rate_limit.size() == 1 ? s.rate_limit[0] : s.rate_limit[static_cast<std::size_t>(r)];
      c.rate_step_d[static_cast<std::size_t>(r)] = rl * ws.dt;
      c.rate_step[static_cast<std::size_t>(r)] = static_cast<float>(rl * ws.dt);
    }
  if (c.q.empty()) c.q.push_back(0.0f);
  for (int r = 0; r < ws.n; ++r) {
    c.r_diag.push_back(ws.constants.r[r]);
    c.lo.push_back(ws.constants.lo[static_cast<std::size_t>(r)]);
    c.hi.push_back(ws.constants.hi[static_cast<std::size_t>(r)]);
  }
  c.iterations = s.iterations;
  c.lambda = s.lambda;
  c.deviation = ws.deviation();
  c.fill = s.fill == FillRule::kRepeatLast ? 0 : (s.fill == FillRule::kEquilibrium ? 1 : 2);
  const char* g = std::getenv("R2R_CUDA_GRAPH");
  c.use_graph = !(g != nullptr && std::strcmp(g, "0") == 0);
  return c;
}

Problem host_problem(const EngineConfig& c) {
  Problem p = c.problem;
  p.roller = c.roller.data();
  p.quad_half = c.quad_half.data();
  p.row_sigma = c.row_sigma.data();
  p.row_lo = c.row_lo.data();
  p.row_hi = c.row_hi.data();
  p.rate_step = c.rate_step.data();
  p.q = c.q.data();
  p.icdf16_coef = &mppi_detail::kIcdf16Coef[0][0];
  return p;
}

}  // namespace r2r::mppi_cuda
