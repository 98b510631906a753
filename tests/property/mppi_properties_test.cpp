// Properties of MPPI's weights and clamps (include/r2r/mppi.hpp, src/core/mppi/): eq. (11)'s
// weights on random costs (including inf and NaN), the sampled torques of the fast sampling phase
// within the torque limits and the rate limit, and every torque-limited controller's output within
// its limits and finite for random, also hostile (NaN, inf, huge), measured states.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <string>
#include <vector>

#include "mppi/sampling.hpp"
#include "mppi/workspace.hpp"
#include "property/property_util.hpp"
#include "r2r/controller.hpp"
#include "r2r/cost.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/mppi.hpp"
#include "util/infinity.hpp"

namespace {

using namespace r2r::prop;  // the generators of property_util.hpp (coin, int_in, uniform, ...)
using r2r::util::kInf;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// K costs: finite (spread over a random scale), with some +inf / NaN entries when `hostile`.
std::vector<double> random_costs(int k, bool hostile) {
  const double spread = log_uniform(1e-3, 1e3), offset = uniform(-1e3, 1e3);
  std::vector<double> c(static_cast<std::size_t>(k));
  for (auto& v : c) {
    v = offset + spread * uniform(0.0, 1.0);
    if (hostile && int_in(0, 9) == 0) v = coin() ? kInf : kNaN;
  }
  if (coin() && k > 1) c[static_cast<std::size_t>(int_in(0, k - 1))] = c[0];  // ties
  return c;
}

R2R_PROPERTY(PropertyMppiWeights, InUnitIntervalOneAtTheMinimumEssInOneToK, 300, ()) {
  const int k = int_in(1, 300);
  const std::vector<double> c = random_costs(k, coin());
  const double temperature = log_uniform(1e-3, 1e3);
  std::vector<double> w(c.size(), -1.0);
  const double ess = r2r::mppi_weights(c, temperature, w);
  double cmin = kInf, sw = 0.0, sw2 = 0.0;
  int finite = 0;
  for (const double v : c)
    if (std::isfinite(v)) {
      cmin = std::min(cmin, v);
      ++finite;
    }
  for (std::size_t i = 0; i < c.size(); ++i) {
    RC_ASSERT(w[i] >= 0.0);
    RC_ASSERT(w[i] <= 1.0);
    if (!std::isfinite(c[i])) RC_ASSERT(w[i] == 0.0);  // an inf or NaN cost never gets weight
    if (std::isfinite(c[i]) && c[i] == cmin) RC_ASSERT(w[i] == 1.0);  // exp(0) at the minimum
    if (std::isfinite(c[i])) RC_ASSERT(std::abs(w[i] - std::exp(-(c[i] - cmin) / temperature)) <= 1e-15);
    sw += w[i];
    sw2 += w[i] * w[i];
  }
  // A cheaper sample weighs at least as much: by increasing cost, the weights never increase.
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < c.size(); ++i)
    if (std::isfinite(c[i])) order.push_back(i);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return c[a] < c[b]; });
  for (std::size_t q = 1; q < order.size(); ++q) RC_ASSERT(w[order[q]] <= w[order[q - 1]]);
  if (finite == 0) {
    RC_ASSERT(ess == 0.0);
  } else {
    RC_ASSERT(ess >= 1.0);
    RC_ASSERT(ess <= finite * (1.0 + 1e-12));
    RC_ASSERT(std::abs(ess - sw * sw / sw2) <= 1e-12 * ess);
  }
}

R2R_PROPERTY(PropertyMppiWeights, AConstantAddedToEveryCostChangesNothing, 300, ()) {
  const int k = int_in(1, 200);
  const std::vector<double> c = random_costs(k, coin());
  const double temperature = log_uniform(1e-1, 1e3), shift = uniform(-1e3, 1e3);
  std::vector<double> c2 = c, w(c.size()), w2(c.size());
  for (auto& v : c2) v += shift;
  const double ess = r2r::mppi_weights(c, temperature, w), ess2 = r2r::mppi_weights(c2, temperature, w2);
  // Only the rounding of c + shift differs: |d(c - min)| <= 4 eps (|c| + |shift|).
  const double tol = 8 * r2r::prop::kEps * 3e3 / temperature;
  for (std::size_t i = 0; i < c.size(); ++i) RC_ASSERT(std::abs(w[i] - w2[i]) <= tol);
  RC_ASSERT(std::abs(ess - ess2) <= tol * k * k);
}

// The ESS grows with the temperature (the Renyi-2 entropy of the Gibbs weights increases with T),
// the property the ESS temperature search relies on.
R2R_PROPERTY(PropertyMppiWeights, EssGrowsWithTheTemperature, 300, ()) {
  const int k = int_in(1, 200);
  const std::vector<double> c = random_costs(k, false);
  const double t1 = log_uniform(1e-3, 1e3), t2 = t1 * log_uniform(1.0001, 100.0);
  std::vector<double> w(c.size());
  const double e1 = r2r::mppi_weights(c, t1, w), e2 = r2r::mppi_weights(c, t2, w);
  RC_ASSERT(e2 >= e1 * (1.0 - 1e-12));
}

// ---- the fast sampling phase: u_nom + du within [u_min, u_max] and the rate limit ----

r2r::MppiSettings random_limited_settings(int n, int k, int h) {
  r2r::MppiSettings s;
  s.samples = k;
  s.horizon = h - 1;  // h = Algorithm 1's H
  s.seed = static_cast<std::uint64_t>(int_in(1, 1 << 30));
  s.normals = coin() ? r2r::NormalTransform::kBoxMuller : r2r::NormalTransform::kIcdf16;
  const bool per_roller = coin();
  for (int r = 0; r < (per_roller ? n : 1); ++r) {
    const double lo = uniform(-60.0, 10.0);
    s.u_min.push_back(lo);
    s.u_max.push_back(lo + log_uniform(1e-2, 100.0));
  }
  if (coin()) s.exploration_std = {log_uniform(1e-2, 200.0)};  // large: most samples hit a limit
  return s;
}

/// Float slack of u_nom + (clamp(u_nom + du) - u_nom): a few ulps of the operands.
float float_tol(float a, float b, float c) { return 4.0f * 1.2e-7f * (std::abs(a) + std::abs(b) + std::abs(c) + 1e-3f); }

R2R_PROPERTY(PropertyMppiSampling, SampledTorquesStayWithinTheLimits, 150, ()) {
  const int n = int_in(1, 4), k = int_in(1, 300), h = int_in(2, 6);
  const r2r::LineModel model(r2r::LineParams::paper(n));
  const r2r::MppiSettings s = random_limited_settings(n, k, h);
  r2r::mppi_detail::Workspace ws(model, 0.01, s, r2r::CostSpec::quadratic(Eigen::VectorXd::Ones(2 * n)));
  RC_ASSERT(ws.constants.has_limits);
  // The nominal anywhere within the limits (the controller keeps it there), or on a limit.
  for (int j = 0; j < ws.nflat; ++j) {
    const float lo = ws.row_lo[static_cast<std::size_t>(j)], hi = ws.row_hi[static_cast<std::size_t>(j)];
    const int where = int_in(0, 3);
    ws.u_nominal[static_cast<std::size_t>(j)] =
        where == 0 ? lo : where == 1 ? hi : std::clamp(lo + (hi - lo) * static_cast<float>(uniform(0, 1)), lo, hi);
  }
  ws.step_count = static_cast<std::uint32_t>(int_in(0, 1000));
  const bool rate = coin();
  std::vector<float> d(static_cast<std::size_t>(n));
  if (rate) {
    ws.drive_clamp = true;
    ws.rate_step.resize(static_cast<std::size_t>(n));
    ws.u_start.resize(static_cast<std::size_t>(n));
    for (int r = 0; r < n; ++r) {
      const auto ur = static_cast<std::size_t>(r);
      d[ur] = static_cast<float>(log_uniform(1e-3, 10.0));
      ws.rate_step[ur] = d[ur];
      const float lo = ws.row_lo[ur], hi = ws.row_hi[ur];
      ws.u_start[ur] = std::clamp(lo + (hi - lo) * static_cast<float>(uniform(0, 1)), lo, hi);  // within the limits
    }
    // The controller clamps the nominal along the horizon to the rate limit before sampling; the
    // sampling's own clamp must hold whatever the nominal.
  }
  const std::uint32_t iteration = static_cast<std::uint32_t>(int_in(0, 3));
  auto& w = ws.scratch[0];
  const auto ub = static_cast<std::size_t>(ws.block);
  for (int blk = 0; blk < ws.nblocks; ++blk) {
    r2r::mppi_detail::sample_block(ws, w, blk, iteration);
    for (int l = 0; l < ws.valid_lanes(blk); ++l) {
      for (int j = 0; j < ws.nflat; ++j) {
        const auto uj = static_cast<std::size_t>(j);
        const float un = ws.u_nominal[uj], lo = ws.row_lo[uj], hi = ws.row_hi[uj];
        const float du = w.perturbation[uj * ub + static_cast<std::size_t>(l)];
        RC_ASSERT(std::isfinite(du));
        const float u = un + du;
        const float tol = float_tol(un, lo, hi);
        RC_ASSERT(u >= lo - tol);
        RC_ASSERT(u <= hi + tol);
        if (rate) {
          const int r = j % n;
          const float prev = j < n ? ws.u_start[static_cast<std::size_t>(r)]
                                   : ws.u_nominal[uj - static_cast<std::size_t>(n)] +
                                         w.perturbation[(uj - static_cast<std::size_t>(n)) * ub + static_cast<std::size_t>(l)];
          RC_ASSERT(std::abs(u - prev) <= d[static_cast<std::size_t>(r)] + 2 * tol);
        }
      }
    }
  }
}

// ---- every controller with torque limits, on random and hostile measured states ----

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string list(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + num(v[i]);
  return s + "]";
}

double hostile_value(double nominal) {
  switch (int_in(0, 9)) {
    case 0: return kNaN;
    case 1: return kInf;
    case 2: return -kInf;
    case 3: return 1e300;
    case 4: return -1e300;
    case 5: return 0.0;
    case 6: return 5e-324;
    default: return nominal * uniform(0.5, 1.5);
  }
}

R2R_PROPERTY(PropertyControllers, TorqueStaysWithinLimitsAndFiniteForAnyMeasuredState, 60, ()) {
  const int n = int_in(1, 3);
  std::vector<double> lo, hi, tension;
  for (int i = 0; i < n; ++i) {
    // Limits anywhere, also excluding the equilibrium torques (about 1.3 N m here) so that the
    // controllers must clamp even their safe fallbacks.
    lo.push_back(uniform(-20.0, 5.0));
    hi.push_back(lo.back() + log_uniform(0.05, 40.0));
    tension.push_back(uniform(10.0, 50.0));
  }
  const std::string toml = "name = \"p\"\n[line]\nn = " + std::to_string(n) +
                           "\n[simulation]\ndt = 0.01\nduration = 0.1\nevent_time = 0.0\n[reference]\nv0 = 0.01\ntension = " + list(tension) +
                           "\n[controller]\nu_min = " + list(lo) + "\nu_max = " + list(hi) +
                           "\n[mppi]\nsamples = 64\nhorizon = 3\n[lmpc]\nhorizon = 3\n[lmpc_l1]\nhorizon = 3\n[pi]\n";
  const r2r::io::ScenarioFile file = r2r::io::parse_scenario(toml, "property.toml");
  const r2r::Reference ref = file.scenario.reference();
  std::vector<r2r::ReferencePoint> window(10, ref.at(0.0));
  const Eigen::VectorXd x_eq = ref.at(0.0).x();
  for (const std::string kind : {"mppi", "lmpc", "lmpc-l1", "pi"}) {
    auto c = r2r::io::make_controller(kind, r2r::io::with_run_seed(file, static_cast<std::uint64_t>(int_in(1, 1000))));
    c->reset();
    for (int step = 0; step < 3; ++step) {
      Eigen::VectorXd x = x_eq;
      const int mode = int_in(0, 2);  // 0: near the equilibrium, 1: one hostile entry, 2: all hostile
      if (mode == 1) {
        const int j = int_in(0, 2 * n - 1);
        x[j] = hostile_value(x[j]);
      } else if (mode == 2) {
        for (int j = 0; j < 2 * n; ++j) x[j] = hostile_value(x[j]);
      } else {
        for (int j = 0; j < 2 * n; ++j) x[j] *= uniform(0.8, 1.2);
      }
      r2r::ControlInput in;
      in.t = 0.01 * step;
      in.x = &x;
      in.reference = window;
      const r2r::ControlOutput& out = c->step(in);
      RC_ASSERT(out.u.size() == n);
      for (int i = 0; i < n; ++i) {
        const auto ui = static_cast<std::size_t>(i);
        RC_LOG() << std::setprecision(17) << kind << " step " << step << " status " << r2r::to_string(out.status)
                 << " u" << i + 1 << " = " << out.u[i] << " limits [" << lo[ui] << ", " << hi[ui] << "]\n";
        RC_ASSERT(std::isfinite(out.u[i]));
        // Exactly within: no round-off slack (u_eq + (clamp(u) - u_eq) once landed an ulp outside).
        RC_ASSERT(out.u[i] >= lo[ui]);
        RC_ASSERT(out.u[i] <= hi[ui]);
      }
      if (!r2r::state_is_valid(r2r::LineModel(file.scenario.line), x))
        RC_ASSERT(out.status == r2r::ControlStatus::kInvalidState);
    }
  }
}

// The scalar oracle MPPI too (not reachable through the factory), with hostile nominals as well.
R2R_PROPERTY(PropertyControllers, ReferenceMppiTorqueStaysWithinLimits, 60, ()) {
  const int n = int_in(1, 3);
  const r2r::LineModel model(r2r::LineParams::paper(n));
  r2r::MppiSettings s = random_limited_settings(n, int_in(1, 40), int_in(2, 4));
  r2r::MppiReferenceController c(model, 0.01, s, r2r::CostSpec::quadratic(Eigen::VectorXd::Ones(2 * n)));
  Eigen::VectorXd T(n);
  for (int i = 0; i < n; ++i) T[i] = uniform(10.0, 50.0);
  const r2r::Equilibrium e = model.equilibrium(T, 0.01);
  r2r::ReferencePoint p;
  p.v0 = 0.01;
  p.T = e.T;
  p.v = e.v;
  p.u_eq = e.u;
  std::vector<r2r::ReferencePoint> window(static_cast<std::size_t>(r2r::mppi_steps(s)), p);
  c.reset();
  if (coin()) {
    Eigen::MatrixXd nom(s.horizon, n);
    for (int i = 0; i < nom.size(); ++i) nom.data()[i] = uniform(-1e3, 1e3);
    c.set_nominal(nom);
  }
  for (int step = 0; step < 3; ++step) {
    Eigen::VectorXd x = e.x();
    if (coin())
      for (int j = 0; j < 2 * n; ++j) x[j] = hostile_value(x[j]);
    r2r::ControlInput in;
    in.x = &x;
    in.reference = window;
    const auto& out = c.step(in);
    for (int i = 0; i < n; ++i) {
      const double lo = s.u_min.size() == 1 ? s.u_min[0] : s.u_min[static_cast<std::size_t>(i)];
      const double hi = s.u_max.size() == 1 ? s.u_max[0] : s.u_max[static_cast<std::size_t>(i)];
      RC_LOG() << std::setprecision(17) << "step " << step << " u" << i + 1 << " = " << out.u[i] << " limits [" << lo
               << ", " << hi << "]\n";
      RC_ASSERT(std::isfinite(out.u[i]));
      RC_ASSERT(out.u[i] >= lo);  // exactly, as above
      RC_ASSERT(out.u[i] <= hi);
    }
    const Eigen::MatrixXd& controls = c.last_diagnostics().controls;
    RC_ASSERT(controls.allFinite());
  }
}

}  // namespace
