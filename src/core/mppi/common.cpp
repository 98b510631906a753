// Shared pieces of the two MPPI implementations: settings validation, the noise stream, weights.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "backend.hpp"
#include "common.hpp"
#include "kernels.hpp"
#include "uncertainty.hpp"
#include "backend/cuda/engine.hpp"
#include "r2r/diagnostics.hpp"
#include "r2r/error.hpp"
#include "r2r/mppi.hpp"
#include "r2r/prediction.hpp"


namespace r2r {

const char* to_string(CostIntegration v) { return v == CostIntegration::kDt ? "dt" : "literal"; }
const char* to_string(ControlCostReference v) {
  return v == ControlCostReference::kDeviation ? "deviation" : "absolute";
}
const char* to_string(CollapseRemedy v) { return v == CollapseRemedy::kNone ? "none" : "ess_temperature"; }
const char* to_string(MppiBackend v) { return v == MppiBackend::kCpu ? "cpu" : "cuda"; }
const char* to_string(NormalTransform v) { return v == NormalTransform::kBoxMuller ? "box_muller" : "icdf16"; }
const char* to_string(FillRule v) {
  switch (v) {
    case FillRule::kRepeatLast: return "repeat_last";
    case FillRule::kEquilibrium: return "equilibrium";
    case FillRule::kZero: return "zero";
  }
  return "?";
}

namespace {
void check_per_roller(const std::string& field, const std::vector<double>& v, int n) {
  if (v.empty()) return;
  if (static_cast<int>(v.size()) != 1 && static_cast<int>(v.size()) != n)
    check::fail(field + ".size", static_cast<double>(v.size()), "must be 0, 1 or N = " + std::to_string(n));
  for (std::size_t i = 0; i < v.size(); ++i) check::finite(field + "[" + std::to_string(i + 1) + "]", v[i]);
}
double per_roller(const std::vector<double>& v, int r) { return v.size() == 1 ? v[0] : v[static_cast<std::size_t>(r)]; }
}  // namespace

void MppiSettings::validate(int n) const {
  check::at_least("mppi.samples", static_cast<long>(samples), 1L);
  check::at_least("mppi.horizon", static_cast<long>(horizon), 1L);  // control moves (H = mppi_steps() >= 2)
  check::positive("mppi.lambda", lambda);
  check::positive("mppi.nu", nu);
  check::at_least("mppi.iterations", static_cast<long>(iterations), 1L);
  check::in_range("mppi.threads", static_cast<double>(threads), 1.0, static_cast<double>(kMaxThreads));
  check::non_negative("mppi.target_ess", target_ess);
  if (target_ess > static_cast<double>(samples))
    check::fail("mppi.target_ess", target_ess, "must be <= samples = " + std::to_string(samples));
  if (target_ess > 0.0 && target_ess < 1.0) check::fail("mppi.target_ess", target_ess, "must be 0 (off) or >= 1");
  check_per_roller("mppi.u_min", u_min, n);
  check_per_roller("mppi.u_max", u_max, n);
  if (u_min.empty() != u_max.empty())
    check::fail("mppi.u_max.size", static_cast<double>(u_max.size()), "u_min and u_max must be given together");
  if (!u_min.empty()) {
    for (int r = 0; r < n; ++r)
      if (!(per_roller(u_min, r) < per_roller(u_max, r)))
        check::fail("mppi.u_max[" + std::to_string(r + 1) + "]", per_roller(u_max, r),
                    "must be > u_min = " + check::fmt(per_roller(u_min, r)));
  }
  check_per_roller("mppi.exploration_std", exploration_std, n);
  for (std::size_t i = 0; i < exploration_std.size(); ++i)
    check::positive("mppi.exploration_std[" + std::to_string(i + 1) + "]", exploration_std[i]);
  if (r_follows_temperature && !(target_ess > 0.0))
    check::fail("mppi.r_follows_temperature", 1.0, "needs target_ess > 0 (without it the temperature is lambda)");
  if (!(collapse_ess >= 1.0) || !std::isfinite(collapse_ess)) check::fail("mppi.collapse_ess", collapse_ess, "must be >= 1");
  check::at_least("mppi.collapse_steps", static_cast<long>(collapse_steps), 1L);
  if (on_collapse != CollapseRemedy::kNone && target_ess > 0.0)
    check::fail("mppi.on_collapse", 1.0, "needs target_ess = 0 (with target_ess the temperature is already searched)");
  if (on_collapse != CollapseRemedy::kNone &&
      (!(collapse_target_ess >= 1.0) || collapse_target_ess > static_cast<double>(samples)))
    check::fail("mppi.collapse_target_ess", collapse_target_ess, "must be in [1, samples = " + std::to_string(samples) + "]");
  check_per_roller("mppi.rate_limit", rate_limit, n);
  for (std::size_t i = 0; i < rate_limit.size(); ++i) check::positive("mppi.rate_limit[" + std::to_string(i + 1) + "]", rate_limit[i]);
  check::in_range("mppi.model_substeps", static_cast<double>(model_substeps), 1.0, static_cast<double>(kMaxModelSubsteps));
  if (input_delay && horizon < 2) check::fail("mppi.horizon", horizon, "must be >= 2 control moves with input_delay (the first control is fixed)");
  if (backend == MppiBackend::kCpu && static_cast<long long>(samples) * mppi_steps(*this) * n > 4'000'000'000LL)
    check::fail("mppi.samples", samples, "samples * (horizon + 1) * N must be <= 4e9");
  // The CUDA backend never stores K x (H-1) N values; its largest buffer, the per-block weighted
  // sums, is about K H N / 32 bytes of device memory.
  if (backend == MppiBackend::kCuda && static_cast<long long>(samples) * mppi_steps(*this) * n > 100'000'000'000LL)
    check::fail("mppi.samples", samples, "samples * (horizon + 1) * N must be <= 1e11 with backend = \"cuda\"");
  mppi_detail::validate_uncertainty(*this, n);  // uncertainty.cpp
  if (backend == MppiBackend::kCpu) (void)mppi_detail::cpu_backend(isa);  // throws where isa cannot run here
  if (backend == MppiBackend::kCuda) {
    if (!mppi_cuda_compiled())
      throw ConfigError("mppi.backend = \"cuda\": this build has no CUDA backend (configure with -DR2R_CUDA=ON where "
                        "nvcc is installed); use backend = \"cpu\"");
    if (r_follows_temperature)
      check::fail("mppi.r_follows_temperature", 1.0, "is not implemented by backend = \"cuda\" (use backend = \"cpu\")");
    if (model_substeps > 1)
      check::fail("mppi.model_substeps", model_substeps,
                  "must be 1 with backend = \"cuda\" (its rollout takes one Euler step per period; use backend = \"cpu\")");
    if (n > mppi_cuda::kMaxRollers)
      check::fail("mppi.backend", static_cast<double>(n),
                  "\"cuda\" rolls out at most " + std::to_string(mppi_cuda::kMaxRollers) + " rollers (use backend = \"cpu\")");
  }
}

bool mppi_cuda_compiled() {
#if defined(R2R_HAVE_CUDA)
  return true;
#else
  return false;
#endif
}

int mppi_cuda_devices(std::string* why) { return mppi_cuda::cuda_device_count(why); }
std::string mppi_cuda_device_name() { return mppi_cuda::cuda_device_name(); }

namespace mppi_detail {

MppiConstants make_constants(const LineModel& model, double dt, const MppiSettings& s) {
  check::positive("dt", dt);
  s.validate(model.n());
  const int n = model.n();
  MppiConstants c;
  c.n = n;
  c.r.resize(n);
  c.sigma.resize(n);
  c.coef_is.resize(n);
  c.lo.assign(static_cast<std::size_t>(n), -std::numeric_limits<double>::infinity());
  c.hi.assign(static_cast<std::size_t>(n), std::numeric_limits<double>::infinity());
  c.has_limits = !s.u_min.empty();
  const LineParams& p = model.params();
  for (int i = 0; i < n; ++i) {
    const double g = model.g_c()[i], b = model.b_c()[i];
    check::positive("line.b[" + std::to_string(i + 1) + "]", b);  // MPPI needs noise on every channel
    c.r[i] = s.lambda * (g / b) * (g / b);  // eq. (8), diagonal
    const double d = b / g;                 // D = G_c^-1 B_c
    c.sigma[i] = s.exploration_std.empty() ? std::sqrt(s.nu) * d / std::sqrt(dt) : per_roller(s.exploration_std, i);
    // Importance-sampling quadratic coefficient of eq. (13), generalised: R - lambda / (sigma^2 dt).
    // With sigma^2 = nu D^2 / dt this is (1 - 1/nu) R.
    c.coef_is[i] = s.exploration_std.empty() ? (1.0 - 1.0 / s.nu) * c.r[i]
                                             : c.r[i] - s.lambda / (c.sigma[i] * c.sigma[i] * dt);
    if (c.has_limits) {
      c.lo[static_cast<std::size_t>(i)] = per_roller(s.u_min, i);
      c.hi[static_cast<std::size_t>(i)] = per_roller(s.u_max, i);
    }
    (void)p;
  }
  return c;
}

}  // namespace mppi_detail

namespace mppi_detail {

double normal_quantile(double p) {
  // Phi(z) = erfc(-z / sqrt 2) / 2 is increasing: bisection on [-40, 40] to the double's resolution.
  double lo = -40.0, hi = 40.0;
  for (int it = 0; it < 200 && hi - lo > 1e-16 * (1.0 + std::abs(lo)); ++it) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::numbers::sqrt2) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double icdf16_exact(std::uint32_t h) {
  // The 32768 quantiles of the lower half, computed once (h and 65535 - h are mirror images).
  static const std::vector<double> lower = [] {
    std::vector<double> z(32768);
    for (std::size_t q = 0; q < z.size(); ++q) z[q] = normal_quantile((static_cast<double>(q) + 0.5) / 65536.0);
    return z;
  }();
  h &= 0xFFFFu;
  return h < 32768u ? lower[h] : -lower[65535u - h];
}

}  // namespace mppi_detail

double mppi_normal(std::uint64_t seed, std::uint32_t step, std::uint32_t iteration, std::uint32_t sample,
                   std::uint32_t flat_index, NormalTransform normals) {
  const std::uint32_t per_call = normals == NormalTransform::kIcdf16 ? 8u : 4u;
  const std::uint32_t ctr[4] = {sample, flat_index / per_call, iteration, step};
  std::uint32_t out[4];
  mppi_detail::philox_scalar(ctr, static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32), out);
  if (normals == NormalTransform::kIcdf16) {
    const std::uint32_t j = flat_index % 8u;
    return mppi_detail::icdf16_exact(out[j / 2u] >> (16u * (j % 2u)));
  }
  const std::uint32_t j = flat_index % 4u;
  const std::uint32_t a = j < 2 ? out[0] : out[2];
  const std::uint32_t b = j < 2 ? out[1] : out[3];
  const double rad = std::sqrt(-2.0 * std::log(mppi_detail::uniform_open0_d(a)));
  const double th = 2.0 * std::numbers::pi * mppi_detail::uniform_open1_d(b);
  return (j % 2u == 0) ? rad * std::cos(th) : rad * std::sin(th);
}

double mppi_weights(std::span<const double> costs, double temperature, std::span<double> weights) {
  double m = std::numeric_limits<double>::infinity();
  for (double s : costs)
    if (s < m) m = s;
  double sw = 0.0, sw2 = 0.0;
  for (std::size_t k = 0; k < costs.size(); ++k) {
    const double w = (std::isfinite(m) && costs[k] < std::numeric_limits<double>::infinity())
                         ? std::exp(-(costs[k] - m) / temperature)
                         : 0.0;
    if (k < weights.size()) weights[k] = w;
    sw += w;
    sw2 += w * w;
  }
  return sw2 > 0.0 ? sw * sw / sw2 : 0.0;
}

}  // namespace r2r

namespace r2r::mppi_detail {

void add_step_diagnostics(const MppiDiagnostics& d, StepDiagnostics& out) {
  out.add("iterations", d.iterations);
  out.add("ess", d.ess);
  out.add("temperature", d.temperature);
  out.add("r_factor", d.r_factor);
  out.add("min_cost", d.min_cost);
  out.add("mean_cost", d.mean_cost);
  out.add("low_ess_run", d.low_ess_run);
  out.add("collapsed", d.collapsed ? 1.0 : 0.0);
  out.add("collapsed_steps", static_cast<double>(d.collapsed_steps));
  out.add("remedy_active", d.remedy_active ? 1.0 : 0.0);
  out.add("time_sampling_s", d.time_sampling_s);
  out.add("time_rollout_s", d.time_rollout_s);
  out.add("time_update_s", d.time_update_s);
  out.add("time_total_s", d.time_total_s);
}

}  // namespace r2r::mppi_detail
