// The oracle: Algorithm 1 in plain scalar double precision, one sample at a time, on the same
// noise (mppi_normal) as the fast controller. Written for clarity, not speed.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "model/plant_effects.hpp"
#include "common.hpp"
#include "r2r/diagnostics.hpp"
#include "r2r/effects_model.hpp"
#include "r2r/error.hpp"
#include "r2r/mppi.hpp"
#include "util/clock.hpp"

namespace r2r {

struct MppiReferenceController::Impl {
  LineModel model;
  double dt;
  MppiSettings s;
  CostSpec cost;
  mppi_detail::MppiConstants c;
  int n, h, k;
  std::vector<double> nom;  // (H-1) x N stored nominal
  std::vector<double> costs;
  std::vector<double> control_costs;  // the control part of each S (r_follows_temperature)
  bool remedy_active = false;         // on_collapse remedy applies to the next step
  std::uint32_t step_count = 0;
  bool have_good = false;
  ControlOutput out;
  MppiDiagnostics diag;
  // Line effects (settings.effects): the rollouts are the plant's own equations (EffectsPlant,
  // explicit Euler with the rollout's sub-steps, no noise), from the reconstructed hidden state.
  bool fx = false;
  std::unique_ptr<detail::EffectsPlant> fplant;
  std::unique_ptr<EffectsObserver> observer;
  Eigen::VectorXd z0, ua0;  // the rollouts' start (extended state, applied torque)
  // The parameter uncertainty (settings.uncertainty_*): this step's M parameter sets; the
  // rollout model uses *rollout_params while set (the nominal line otherwise).
  bool unc = false;
  std::vector<LineParams> unc_sets;
  const LineParams* rollout_params = nullptr;

  Impl(const LineModel& m, double dt_, MppiSettings st, CostSpec cs)
      : model(m), dt(dt_), s(std::move(st)), cost(std::move(cs)), c(mppi_detail::make_constants(model, dt, s)) {
    cost.validate(model.n());
    n = model.n();
    h = mppi_steps(s);
    k = s.samples;
    nom.assign(static_cast<std::size_t>((h - 1) * n), 0.0);
    costs.assign(static_cast<std::size_t>(k), 0.0);
    control_costs.assign(static_cast<std::size_t>(k), 0.0);
    out.u = Eigen::VectorXd::Zero(n);
    diag.controls = Eigen::MatrixXd::Zero(h - 1, n);
    fx = rollout_effects_any(s.effects);
    if (fx) {
      fplant = std::make_unique<detail::EffectsPlant>(model, rollout_effects(s.effects), false, s.model_substeps, false, 0);
      observer = std::make_unique<EffectsObserver>(model.params(), s.effects, dt, s.effects_oracle);
    }
    unc = s.uncertainty_on();
    if (unc && fx)
      throw ConfigError("mppi.parameter_samples: the uncertainty sampling (uncertainty_* > 0) does not compose with the "
                        "line effects in the rollouts (mppi+effects); use one or the other");
  }

  /// The rollouts' start with the effects: z = [T^v, v, (R), (w_m, d) per backlash roller].
  void prepare_effects(const ControlInput& in) {
    const EffectsState& e = observer->update(in);
    z0 = fplant->extended();
    z0.setZero();
    for (int r = 0; r < n; ++r) {
      z0[r] = s.effects.slack.enabled ? e.tension[r] : (*in.x)[r];
      z0[n + r] = (*in.x)[n + r];
    }
    int q = 2 * n;
    if (s.effects.rewind.enabled) z0[q++] = e.rewind_radius;
    for (Eigen::Index j = 0; j < e.twist.size(); ++j) {
      z0[q++] = e.motor_speed[j];
      z0[q++] = e.twist[j];
    }
    ua0 = e.applied;
  }
  /// The physical state of z (slack: T = max(0, T^v)).
  void physical(const Eigen::VectorXd& z, std::vector<double>& x) const {
    for (int r = 0; r < n; ++r) {
      x[static_cast<std::size_t>(r)] = s.effects.slack.enabled ? std::max(0.0, z[r]) : z[r];
      x[static_cast<std::size_t>(n + r)] = z[n + r];
    }
  }

  // Eq. (3)-(4) without the noise term, with control u (the rollout model, eq. 10): the period in
  // s.model_substeps Euler sub-steps, u held.
  void model_step(std::vector<double>& x, const std::vector<double>& u, double v0) const {
    for (int s_i = 0; s_i < s.model_substeps; ++s_i) model_substep(x, u, v0, dt / s.model_substeps);
  }
  void model_substep(std::vector<double>& x, const std::vector<double>& u, double v0, double hs) const {
    const LineParams& p = rollout_params != nullptr ? *rollout_params : model.params();
    std::vector<double> xn(x.size());
    for (int i = 0; i < n; ++i) {
      const auto a = static_cast<std::size_t>(i);
      const double vprev = i == 0 ? v0 : x[static_cast<std::size_t>(n + i - 1)];
      const double tprev = i == 0 ? 0.0 : x[a - 1];
      const double T = x[a], v = x[static_cast<std::size_t>(n + i)];
      const double tnext = i == n - 1 ? 0.0 : x[a + 1];
      xn[a] = T + hs * (p.E[a] * p.A[a] / p.L[a] * (v - vprev) + (tprev * vprev - T * v) / p.L[a]);
      xn[static_cast<std::size_t>(n + i)] =
          v + hs * (p.R[a] * p.R[a] / p.J[a] * (tnext - T) - p.f[a] / p.J[a] * v + p.R[a] / p.J[a] * u[a]);
    }
    x = xn;
  }

  double state_cost(const std::vector<CostEntry>& entries, double mult, const std::vector<double>& x,
                    const ReferencePoint& rp, const double* du, const double* u_nom, int i, bool terminal) const {
    std::vector<double> xr(static_cast<std::size_t>(2 * n));
    for (int r = 0; r < n; ++r) {
      xr[static_cast<std::size_t>(r)] = rp.T[r];
      xr[static_cast<std::size_t>(n + r)] = rp.v[r];
    }
    std::vector<double> ueq(rp.u_eq.data(), rp.u_eq.data() + n);
    double q = 0.0;
    for (const auto& e : entries)
      q += e.weight * mult * e.term->evaluate_reference(n, x.data(), xr.data(), du, u_nom, ueq.data(), i, terminal, dt);
    return q;
  }

  const ControlOutput& step(const ControlInput& in) {
    const auto t0 = util::Clock::now();
    bool valid = in.x && in.x->size() == 2 * n && !in.reference.empty() && state_is_valid(model, *in.x) &&
                 (!observer || observer->usable(in));
    if (!valid) {
      out.status = ControlStatus::kInvalidState;
      if (!have_good) {
        if (!in.reference.empty() && in.reference[0].u_eq.size() == n && in.reference[0].u_eq.allFinite())
          out.u = in.reference[0].u_eq;
        else
          out.u.setZero();
      }
      for (int r = 0; r < n; ++r) out.u[r] = std::clamp(out.u[r], c.lo[static_cast<std::size_t>(r)], c.hi[static_cast<std::size_t>(r)]);
      diag.status = out.status;
      ++step_count;
      if (observer) observer->commanded(out.u);
      return out;
    }
    auto ref = [&](int i) -> const ReferencePoint& {
      return in.reference[std::min<std::size_t>(static_cast<std::size_t>(i), in.reference.size() - 1)];
    };
    if (fx) prepare_effects(in);
    if (unc) {
      unc_sets.clear();
      for (int m = 0; m < s.parameter_samples; ++m) unc_sets.push_back(mppi_parameter_set(s, model.params(), step_count, m));
    }
    const bool dev = s.control_cost == ControlCostReference::kDeviation;
    const double scale = s.cost_integration == CostIntegration::kDt ? dt : 1.0;
    ControlStatus status = ControlStatus::kOk;
    std::vector<double> du(static_cast<std::size_t>((h - 1) * n));
    std::vector<double> sum_we(du.size());
    double ess_at_lambda = 0.0;
    for (int it = 0; it < s.iterations; ++it) {
      // Absolute nominal and control-cost reference per (i, r).
      std::vector<double> ua(du.size()), ub(du.size());
      for (int i = 0; i < h - 1; ++i)
        for (int r = 0; r < n; ++r) {
          const auto j = static_cast<std::size_t>(i * n + r);
          ua[j] = (dev ? ref(i).u_eq[r] : 0.0) + nom[j];
          ub[j] = nom[j];
        }
      auto perturbation = [&](int kk, std::vector<double>& d) {
        for (int j = 0; j < (h - 1) * n; ++j) {
          const int r = j % n;
          const double e = c.sigma[r] * mppi_normal(s.seed, step_count, static_cast<std::uint32_t>(it),
                                                      static_cast<std::uint32_t>(kk), static_cast<std::uint32_t>(j), s.normals);
          const double v = std::clamp(ua[static_cast<std::size_t>(j)] + e, c.lo[static_cast<std::size_t>(r)],
                                      c.hi[static_cast<std::size_t>(r)]);
          d[static_cast<std::size_t>(j)] = c.has_limits ? v - ua[static_cast<std::size_t>(j)] : e;
        }
      };
      std::vector<double> parts(diag.term_share.size(), 0.0);
      for (int kk = 0; kk < k; ++kk) {
        perturbation(kk, du);
        double C = 0.0;
        auto path_cost = [&]() {
        std::vector<double> x(in.x->data(), in.x->data() + 2 * n);
        Eigen::VectorXd z = z0, u_applied = ua0;  // (ua: the nominal above)
        if (fx) physical(z, x);
        double S = 0.0;
        C = 0.0;
        for (int i = 1; i <= h - 1; ++i) {
          const ReferencePoint& rp = ref(i - 1);
          const double* d = &du[static_cast<std::size_t>((i - 1) * n)];
          const double* un = &ua[static_cast<std::size_t>((i - 1) * n)];
          double q = state_cost(cost.stage, 1.0, x, rp, d, un, i, false);
          // Eq. (13): q + (1 - 1/nu)/2 du^T R du + ubar^T R du + 1/2 ubar^T R ubar (diagonal R).
          double qc = 0.0;
          for (int r = 0; r < n; ++r) {
            const double ubar = ub[static_cast<std::size_t>((i - 1) * n + r)];
            qc += 0.5 * c.coef_is[r] * d[r] * d[r] + c.r[r] * ubar * d[r] + 0.5 * c.r[r] * ubar * ubar;
          }
          S += (q + qc) * scale;
          C += qc * scale;
          std::vector<double> u(static_cast<std::size_t>(n));
          for (int r = 0; r < n; ++r) u[static_cast<std::size_t>(r)] = un[r] + d[r];
          if (fx) {
            fplant->set_extended(z, u_applied);
            fplant->advance(Eigen::Map<const Eigen::VectorXd>(u.data(), n), rp.v0, dt, 0);
            z = fplant->extended();
            u_applied = fplant->applied();
            physical(z, x);
          } else {
            model_step(x, u, rp.v0);
          }
        }
        const auto& term = cost.terminal.empty() ? cost.stage : cost.terminal;
        S += state_cost(term, cost.terminal_weight, x, ref(h - 1), nullptr, nullptr, h, true) * scale;
        return S;
        };
        double S = 0.0;
        if (unc) {  // every parameter set; S = their mean or CVaR (the control part C is the same in each)
          std::vector<double> sm(unc_sets.size());
          for (std::size_t m = 0; m < unc_sets.size(); ++m) {
            rollout_params = &unc_sets[m];
            sm[m] = path_cost();
          }
          rollout_params = nullptr;
          S = mppi_risk(s, sm);
        } else {
          S = path_cost();
        }
        costs[static_cast<std::size_t>(kk)] = std::isnan(S) ? std::numeric_limits<double>::infinity() : S;
        control_costs[static_cast<std::size_t>(kk)] = C;
      }
      double temperature = s.lambda;
      std::vector<double> w(static_cast<std::size_t>(k));
      if (mppi_detail::uses_temperature_search(s, remedy_active)) {
        double m = std::numeric_limits<double>::infinity(), sum = 0.0;
        long cnt = 0;
        for (double v : costs)
          if (std::isfinite(v)) {
            m = std::min(m, v);
            sum += v;
            ++cnt;
          }
        const double target = mppi_detail::search_target(s), spread = cnt > 0 ? sum / static_cast<double>(cnt) - m : 0.0;
        if (cnt > 0 && s.r_follows_temperature) {
          // R = T G^T (B B^T)^-1 G: the costs at temperature T are S + (T / lambda - 1) C.
          const std::vector<double> base = costs;
          auto temper = [&](double tmp) {
            for (int kk = 0; kk < k; ++kk) {
              const auto u = static_cast<std::size_t>(kk);
              const double v = std::isfinite(base[u]) ? base[u] + (tmp / s.lambda - 1.0) * control_costs[u]
                                                      : std::numeric_limits<double>::infinity();
              costs[u] = std::isnan(v) ? std::numeric_limits<double>::infinity() : v;
            }
          };
          temperature = mppi_detail::temperature_for_ess(target, spread, [&](double tmp) {
            temper(tmp);
            return mppi_weights(costs, tmp, w);
          });
          temper(temperature);
        } else if (cnt > 0) {
          temperature = mppi_detail::temperature_for_ess(target, spread,
                                                         [&](double tmp) { return mppi_weights(costs, tmp, w); });
        }
        if (remedy_active) ess_at_lambda = mppi_weights(costs, s.lambda, w);
      }
      const double ess = mppi_weights(costs, temperature, w);
      double sw = 0.0, m = std::numeric_limits<double>::infinity(), sum = 0.0;
      long cnt = 0;
      std::fill(sum_we.begin(), sum_we.end(), 0.0);
      for (int kk = 0; kk < k; ++kk) {
        const double wk = w[static_cast<std::size_t>(kk)];
        if (std::isfinite(costs[static_cast<std::size_t>(kk)])) {
          m = std::min(m, costs[static_cast<std::size_t>(kk)]);
          sum += costs[static_cast<std::size_t>(kk)];
          ++cnt;
        }
        if (wk == 0.0) continue;
        perturbation(kk, du);
        sw += wk;
        for (std::size_t j = 0; j < du.size(); ++j) sum_we[j] += wk * du[j];
      }
      diag.min_cost = m;
      diag.mean_cost = cnt > 0 ? sum / static_cast<double>(cnt) : std::numeric_limits<double>::infinity();
      diag.ess = ess;
      diag.temperature = temperature;
      diag.r_factor = s.r_follows_temperature ? temperature / s.lambda : 1.0;
      if (!(sw > 0.0)) {
        status = ControlStatus::kSolverFailed;
        break;
      }
      // Update (11), clamped to the torque limits.
      for (int j = 0; j < (h - 1) * n; ++j) {
        const int r = j % n;
        const double base = dev ? ref(j / n).u_eq[r] : 0.0;
        const double u = std::clamp(base + nom[static_cast<std::size_t>(j)] + sum_we[static_cast<std::size_t>(j)] / sw,
                                    c.lo[static_cast<std::size_t>(r)], c.hi[static_cast<std::size_t>(r)]);
        nom[static_cast<std::size_t>(j)] = u - base;
      }
      out.iterations = it + 1;
    }
    for (int i = 0; i < h - 1; ++i)
      for (int r = 0; r < n; ++r)  // clamped again: u_eq + (clamp(u) - u_eq) can round past a limit
        diag.controls(i, r) = std::clamp((dev ? ref(i).u_eq[r] : 0.0) + nom[static_cast<std::size_t>(i * n + r)],
                                         c.lo[static_cast<std::size_t>(r)], c.hi[static_cast<std::size_t>(r)]);
    for (int r = 0; r < n; ++r) out.u[r] = diag.controls(0, r);
    have_good = true;
    out.status = status;
    out.cost = diag.min_cost;
    for (int i = 0; i + 1 < h - 1; ++i)
      for (int r = 0; r < n; ++r) nom[static_cast<std::size_t>(i * n + r)] = nom[static_cast<std::size_t>((i + 1) * n + r)];
    const auto last = static_cast<std::size_t>((h - 2) * n);
    for (int r = 0; r < n; ++r) {
      const double ueq_end = ref(h - 1).u_eq[r];
      if (s.fill == FillRule::kEquilibrium) nom[last + static_cast<std::size_t>(r)] = dev ? 0.0 : ueq_end;
      if (s.fill == FillRule::kZero) nom[last + static_cast<std::size_t>(r)] = dev ? -ueq_end : 0.0;
    }
    remedy_active = mppi_detail::track_collapse(s, remedy_active ? ess_at_lambda : diag.ess, remedy_active, diag);
    if (diag.collapsed && status == ControlStatus::kOk) status = out.status = ControlStatus::kWeightCollapse;
    ++step_count;
    diag.status = status;
    diag.iterations = out.iterations;
    if (observer) observer->commanded(out.u);
    out.compute_time_s = util::seconds_since(t0);
    diag.time_total_s = out.compute_time_s;
    return out;
  }
};

MppiReferenceController::MppiReferenceController(const LineModel& model, double dt, MppiSettings settings,
                                                 CostSpec cost)
    : impl_((settings.rate_limit.empty() && !settings.input_delay)
                ? std::make_unique<Impl>(model, dt, std::move(settings), std::move(cost))
                : throw ConfigError("mppi.rate_limit / mppi.input_delay: not supported by the reference controller (MppiController only)")) {}
MppiReferenceController::~MppiReferenceController() = default;
int MppiReferenceController::n() const { return impl_->n; }
int MppiReferenceController::horizon() const { return impl_->h; }
void MppiReferenceController::reset() {
  std::fill(impl_->nom.begin(), impl_->nom.end(), 0.0);
  impl_->step_count = 0;
  impl_->have_good = false;
  impl_->remedy_active = false;
  impl_->diag.low_ess_run = 0;
  impl_->diag.collapsed = false;
  impl_->diag.collapsed_steps = 0;
  impl_->out.u.setZero();
  if (impl_->observer) impl_->observer->reset();
}
const ControlOutput& MppiReferenceController::step(const ControlInput& in) { return impl_->step(in); }
void MppiReferenceController::command_sent(const Eigen::VectorXd& u) {
  if (impl_->observer) impl_->observer->commanded(u);
}
const EffectsState* MppiReferenceController::effects_state() const {
  return impl_->observer ? &impl_->observer->state() : nullptr;
}
const MppiDiagnostics& MppiReferenceController::last_diagnostics() const { return impl_->diag; }
void MppiReferenceController::step_diagnostics(StepDiagnostics& out) const {
  out.clear();
  mppi_detail::add_step_diagnostics(impl_->diag, out);
}
const std::vector<double>& MppiReferenceController::last_costs() const { return impl_->costs; }
Eigen::MatrixXd MppiReferenceController::nominal() const {
  Eigen::MatrixXd m(impl_->h - 1, impl_->n);
  for (int i = 0; i < impl_->h - 1; ++i)
    for (int r = 0; r < impl_->n; ++r) m(i, r) = impl_->nom[static_cast<std::size_t>(i * impl_->n + r)];
  return m;
}
void MppiReferenceController::set_nominal(const Eigen::MatrixXd& nominal) {
  if (nominal.rows() != impl_->h - 1 || nominal.cols() != impl_->n || !nominal.allFinite())
    throw ConfigError("mppi.nominal: must be a finite (H-1) x N matrix");
  for (int i = 0; i < impl_->h - 1; ++i)
    for (int r = 0; r < impl_->n; ++r) impl_->nom[static_cast<std::size_t>(i * impl_->n + r)] = nominal(i, r);
}

}  // namespace r2r
