// The uncertainty sampling (MppiSettings::uncertainty_*; docs/mppi.md "Sampling the parameter
// uncertainty"): the rules of its keys, the parameter draws (shared by the fast MPPI and the
// oracle) and the risk measure over a perturbation's M path costs.
#include "uncertainty.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "kernels.hpp"
#include "r2r/error.hpp"
#include "workspace.hpp"

namespace r2r {

const char* to_string(UncertaintyDistribution v) { return v == UncertaintyDistribution::kNormal ? "normal" : "uniform"; }
const char* to_string(UncertaintyRisk v) { return v == UncertaintyRisk::kMean ? "mean" : "cvar"; }

bool MppiSettings::uncertainty_on() const {
  for (const auto* v : {&uncertainty_ea, &uncertainty_f, &uncertainty_j})
    for (double x : *v)
      if (x > 0.0) return true;
  return false;
}

namespace {

double spread_of(const std::vector<double>& v, int r) {
  if (v.empty()) return 0.0;
  return v.size() == 1 ? v[0] : v[static_cast<std::size_t>(r)];
}

}  // namespace

namespace mppi_detail {
double parameter_factor(const MppiSettings& s, std::uint32_t step, int m, int q, int n) {
  const double spread = spread_of(q < n ? s.uncertainty_ea : q < 2 * n ? s.uncertainty_f : s.uncertainty_j, q % n);
  if (!(spread > 0.0)) return 1.0;
  const auto k0 = static_cast<std::uint32_t>(s.seed), k1 = static_cast<std::uint32_t>(s.seed >> 32);
  std::uint32_t out[4];
  if (s.uncertainty_distribution == UncertaintyDistribution::kUniform) {
    const std::uint32_t ctr[4] = {static_cast<std::uint32_t>(m), static_cast<std::uint32_t>(q), 0xFFFFFFFFu, step};
    mppi_detail::philox_scalar(ctr, k0, k1, out);
    // u in (0, 1] -> [-1, 1): the half-width's factor.
    return 1.0 + spread * (2.0 * mppi_detail::uniform_open0_d(out[0]) - 1.0);
  }
  // Truncated normal by rejection: the Box-Muller pair of each Philox call, the first normal
  // within +-3 taken; the tries count down the third counter word from 0xFFFFFFFF.
  for (std::uint32_t attempt = 0; attempt < 64; ++attempt) {
    const std::uint32_t ctr[4] = {static_cast<std::uint32_t>(m), static_cast<std::uint32_t>(q), 0xFFFFFFFFu - attempt, step};
    mppi_detail::philox_scalar(ctr, k0, k1, out);
    for (int pair = 0; pair < 2; ++pair) {
      const double rad = std::sqrt(-2.0 * std::log(mppi_detail::uniform_open0_d(out[2 * pair])));
      const double th = 2.0 * std::numbers::pi * mppi_detail::uniform_open1_d(out[2 * pair + 1]);
      for (double z : {rad * std::cos(th), rad * std::sin(th)})
        if (std::abs(z) <= 3.0) return 1.0 + spread * z;
    }
  }
  return 1.0;  // unreachable in practice (probability ~1e-300)
}
}  // namespace mppi_detail

LineParams mppi_parameter_set(const MppiSettings& s, const LineParams& nominal, std::uint32_t step, int m) {
  LineParams p = nominal;
  const int n = nominal.n();
  for (int r = 0; r < n; ++r) {
    const auto u = static_cast<std::size_t>(r);
    p.E[u] = nominal.E[u] * mppi_detail::parameter_factor(s, step, m, r, n);
    p.f[u] = nominal.f[u] * mppi_detail::parameter_factor(s, step, m, n + r, n);
    p.J[u] = nominal.J[u] * mppi_detail::parameter_factor(s, step, m, 2 * n + r, n);
  }
  return p;
}

double mppi_risk(const MppiSettings& s, std::span<double> costs) {
  const double inf = std::numeric_limits<double>::infinity();
  for (double& c : costs)
    if (!(c < inf)) c = inf;  // NaN and +inf
  if (s.risk == UncertaintyRisk::kMean) {
    double sum = 0.0;
    for (double c : costs) sum += c;
    return sum / static_cast<double>(costs.size());
  }
  const int tail = mppi_detail::cvar_tail_count(s.cvar_alpha, static_cast<int>(costs.size()));
  std::partial_sort(costs.begin(), costs.begin() + tail, costs.end(), std::greater<double>());
  double sum = 0.0;
  for (int j = 0; j < tail; ++j) sum += costs[static_cast<std::size_t>(j)];
  return sum / static_cast<double>(tail);
}

namespace mppi_detail {

int cvar_tail_count(double alpha, int m) {
  const double x = (1.0 - alpha) * static_cast<double>(m);
  return std::clamp(static_cast<int>(std::ceil(x - 1e-9)), 1, m);
}

void validate_uncertainty(const MppiSettings& s, int n) {
  const bool normal = s.uncertainty_distribution == UncertaintyDistribution::kNormal;
  // normal: the factor reaches 1 - 3 sigma; uniform: 1 - h. Either must stay > 0 (E A, J and f > 0).
  const double bound = normal ? 1.0 / 3.0 : 1.0;
  const std::string rule = normal ? "must be in [0, 1/3) (distribution = \"normal\" truncated at 3 sigma: E A, f and J stay > 0)"
                                  : "must be in [0, 1) (distribution = \"uniform\": E A, f and J stay > 0)";
  for (const auto& [name, v] : {std::pair<const char*, const std::vector<double>*>{"uncertainty_ea", &s.uncertainty_ea},
                                {"uncertainty_f", &s.uncertainty_f}, {"uncertainty_j", &s.uncertainty_j}}) {
    const std::string field = std::string("mppi.") + name;
    if (v->empty()) continue;
    if (static_cast<int>(v->size()) != 1 && static_cast<int>(v->size()) != n)
      check::fail(field + ".size", static_cast<double>(v->size()), "must be 0, 1 or N = " + std::to_string(n));
    for (std::size_t i = 0; i < v->size(); ++i) {
      const double x = (*v)[i];
      if (!(x >= 0.0 && x < bound)) check::fail(field + "[" + std::to_string(i + 1) + "]", x, rule);
    }
  }
  if (s.parameter_samples < 1 || s.parameter_samples > kMaxParameterSamples)
    check::fail("mppi.parameter_samples", s.parameter_samples, "must be in [1, " + std::to_string(kMaxParameterSamples) + "]");
  if (!(s.cvar_alpha > 0.0 && s.cvar_alpha < 1.0)) check::fail("mppi.cvar_alpha", s.cvar_alpha, "must be in (0, 1)");
  if (!s.uncertainty_on()) {
    if (s.parameter_samples > 1)
      check::fail("mppi.parameter_samples", s.parameter_samples,
                  "must be 1 unless an uncertainty_ea / uncertainty_f / uncertainty_j entry is > 0");
    return;
  }
  // The rollout work is M K (H-1) N lane-steps per iteration: the same bound as samples alone.
  if (static_cast<long long>(s.parameter_samples) * s.samples * mppi_steps(s) * n > 4'000'000'000LL)
    check::fail("mppi.parameter_samples", s.parameter_samples, "parameter_samples * samples * (horizon + 1) * N must be <= 4e9");
  if (s.backend == MppiBackend::kCuda)
    check::fail("mppi.parameter_samples", s.parameter_samples,
                "the uncertainty sampling runs on backend = \"cpu\" only (uncertainty_* > 0 with backend = \"cuda\")");
}

void prepare_uncertainty(Workspace& ws) {
  const int n = ws.n;
  for (int m = 0; m < ws.unc_m; ++m) {
    // mppi_parameter_set's values without its allocation (step() allocates nothing).
    const LineParams& p = ws.model.params();
    for (int i = 0; i < n; ++i) {
      const auto u = static_cast<std::size_t>(i);
      const double E = p.E[u] * parameter_factor(ws.settings, ws.step_count, m, i, n);
      const double f = p.f[u] * parameter_factor(ws.settings, ws.step_count, m, n + i, n);
      const double J = p.J[u] * parameter_factor(ws.settings, ws.step_count, m, 2 * n + i, n);
      ws.unc_roller[static_cast<std::size_t>(m * n + i)] = {
          static_cast<float>(E * p.A[u] / p.L[u]), static_cast<float>(1.0 / p.L[u]),
          static_cast<float>(p.R[u] * p.R[u] / J), static_cast<float>(f / J), static_cast<float>(p.R[u] / J)};
    }
  }
}

}  // namespace mppi_detail
}  // namespace r2r
