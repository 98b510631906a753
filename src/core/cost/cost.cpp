// Built-in MPPI cost terms (eqs. 14.A, 14.B and two non-differentiable web-line terms).
#include "r2r/cost.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "r2r/error.hpp"

namespace r2r {

double CostTerm::evaluate_reference(int n, const double* x, const double* x_ref, const double* du,
                                    const double* u_nom, const double* u_eq, int time_index, bool terminal,
                                    double dt) const {
  // One sample in a 16-lane batch (stride 16), in float.
  std::vector<float> xs(static_cast<std::size_t>(2 * n) * 16, 0.f), xr(static_cast<std::size_t>(2 * n));
  std::vector<float> d(static_cast<std::size_t>(n) * 16, 0.f), un(static_cast<std::size_t>(n)),
      ue(static_cast<std::size_t>(n));
  for (int c = 0; c < 2 * n; ++c) {
    xs[static_cast<std::size_t>(c) * 16] = static_cast<float>(x[c]);
    xr[static_cast<std::size_t>(c)] = static_cast<float>(x_ref[c]);
  }
  for (int r = 0; r < n; ++r) {
    if (du) d[static_cast<std::size_t>(r) * 16] = static_cast<float>(du[r]);
    if (u_nom) un[static_cast<std::size_t>(r)] = static_cast<float>(u_nom[r]);
    if (u_eq) ue[static_cast<std::size_t>(r)] = static_cast<float>(u_eq[r]);
  }
  CostBatch b;
  b.n = n;
  b.count = 1;
  b.stride = 16;
  b.time_index = time_index;
  b.terminal = terminal;
  b.dt = dt;
  b.x = xs.data();
  b.x_ref = xr.data();
  b.du = du ? d.data() : nullptr;
  b.u_nom = u_nom ? un.data() : nullptr;
  b.u_eq = u_eq ? ue.data() : nullptr;
  float out[16] = {};
  evaluate(b, out);
  return out[0];
}

CostSpec& CostSpec::add(std::shared_ptr<const CostTerm> term, double weight) {
  stage.push_back({std::move(term), weight});
  return *this;
}
CostSpec& CostSpec::add_terminal(std::shared_ptr<const CostTerm> term, double weight) {
  terminal.push_back({std::move(term), weight});
  return *this;
}

void CostSpec::validate(int n) const {
  (void)n;
  auto check_list = [](const std::vector<CostEntry>& v, const char* what) {
    for (std::size_t j = 0; j < v.size(); ++j) {
      const std::string f = std::string("cost.") + what + "[" + std::to_string(j + 1) + "]";
      if (!v[j].term) throw ConfigError(f + ": term is null");
      check::non_negative(f + ".weight", v[j].weight);
    }
  };
  check_list(stage, "stage");
  check_list(terminal, "terminal");
  check::non_negative("cost.terminal_weight", terminal_weight);
}

CostSpec CostSpec::quadratic(const Eigen::VectorXd& q_diag) {
  CostSpec c;
  c.add(std::make_shared<QuadraticTracking>(q_diag));
  return c;
}

CostSpec CostSpec::quadratic_l1(const Eigen::VectorXd& q_diag, double q_l1) {
  check::non_negative("cost.q_l1", q_l1);
  CostSpec c = quadratic(q_diag);
  c.add(std::make_shared<L1Tension>(), q_l1);
  return c;
}

// ---- 14.A ----
QuadraticTracking::QuadraticTracking(Eigen::VectorXd q_diag) : q_(std::move(q_diag)) {
  for (Eigen::Index i = 0; i < q_.size(); ++i) check::non_negative("cost.Q[" + std::to_string(i + 1) + "]", q_[i]);
  for (Eigen::Index i = 0; i < q_.size(); ++i) qf_.push_back(static_cast<float>(q_[i]));
}

CostTermDescription QuadraticTracking::describe() const {
  return {CostTermKind::kQuadratic, std::vector<double>(q_.data(), q_.data() + q_.size())};
}

void QuadraticTracking::evaluate(const CostBatch& b, float* out) const {
  const int count = b.count;
  float* __restrict o = out;
  for (int s = 0; s < count; ++s) o[s] = 0.f;
  const int nc = std::min<int>(2 * b.n, static_cast<int>(qf_.size()));
  for (int c = 0; c < nc; ++c) {
    const float q = qf_[static_cast<std::size_t>(c)];
    if (q == 0.f) continue;
    const float xr = b.x_ref[c];
    const float* __restrict x = b.x + static_cast<long>(c) * b.stride;
    for (int s = 0; s < count; ++s) {
      const float e = x[s] - xr;
      o[s] += q * e * e;
    }
  }
}

double QuadraticTracking::evaluate_reference(int n, const double* x, const double* x_ref, const double*,
                                             const double*, const double*, int, bool, double) const {
  double acc = 0.0;
  for (int c = 0; c < std::min<int>(2 * n, static_cast<int>(q_.size())); ++c) {
    const double e = x[c] - x_ref[c];
    acc += q_[c] * e * e;
  }
  return acc;
}

// ---- 14.B (L1 part) ----
void L1Tension::evaluate(const CostBatch& b, float* out) const {
  const int count = b.count;
  float* __restrict o = out;
  for (int s = 0; s < count; ++s) o[s] = 0.f;
  for (int i = 0; i < b.n; ++i) {
    const float tr = b.x_ref[i];
    const float* __restrict t = b.T(i);
    for (int s = 0; s < count; ++s) o[s] += std::fabs(t[s] - tr);
  }
}

double L1Tension::evaluate_reference(int n, const double* x, const double* x_ref, const double*, const double*,
                                     const double*, int, bool, double) const {
  double acc = 0.0;
  for (int i = 0; i < n; ++i) acc += std::fabs(x[i] - x_ref[i]);
  return acc;
}

// ---- tolerance band ----
TensionBand::TensionBand(double band, bool count) : band_{{band}, false}, count_(count) {
  check::non_negative("cost.band", band);
}

TensionBand::TensionBand(ToleranceBand band, bool count) : band_(std::move(band)), count_(count) {
  band_.validate("cost.band", 0);
}

void TensionBand::evaluate(const CostBatch& b, float* out) const {
  if (band_.width.size() != 1 && static_cast<int>(band_.width.size()) != b.n)
    throw ConfigError("cost.band: has " + std::to_string(band_.width.size()) + " entries, must have 1 or N = " +
                      std::to_string(b.n));
  const int count = b.count;
  float* __restrict o = out;
  for (int s = 0; s < count; ++s) o[s] = 0.f;
  for (int i = 0; i < b.n; ++i) {
    const float tr = b.x_ref[i];
    const float band = static_cast<float>(band_.half_width(i, static_cast<double>(tr)));
    const float* __restrict t = b.T(i);
    if (count_) {
      for (int s = 0; s < count; ++s) o[s] += std::fabs(t[s] - tr) > band ? 1.f : 0.f;
    } else {
      for (int s = 0; s < count; ++s) {
        const float e = std::fabs(t[s] - tr) - band;
        o[s] += e > 0.f ? e : 0.f;
      }
    }
  }
}

double TensionBand::evaluate_reference(int n, const double* x, const double* x_ref, const double*, const double*,
                                       const double*, int, bool, double) const {
  double acc = 0.0;
  for (int i = 0; i < n; ++i) {
    const double e = std::fabs(x[i] - x_ref[i]);
    const double w = band_.half_width(i, x_ref[i]);
    acc += count_ ? (e > w ? 1.0 : 0.0) : std::max(0.0, e - w);
  }
  return acc;
}

// ---- hard limits ----
TensionLimits::TensionLimits(double t_min, double t_max) : t_min_(t_min), t_max_(t_max) {
  check::finite("cost.t_min", t_min);
  check::finite("cost.t_max", t_max);
  if (!(t_min < t_max)) check::fail("cost.t_max", t_max, "must be > t_min = " + check::fmt(t_min));
}

void TensionLimits::evaluate(const CostBatch& b, float* out) const {
  const int count = b.count;
  float* __restrict o = out;
  const float lo = static_cast<float>(t_min_), hi = static_cast<float>(t_max_);
  for (int s = 0; s < count; ++s) o[s] = 0.f;
  for (int i = 0; i < b.n; ++i) {
    const float* __restrict t = b.T(i);
    for (int s = 0; s < count; ++s) o[s] += (t[s] < lo || t[s] > hi) ? 1.f : 0.f;
  }
}

double TensionLimits::evaluate_reference(int n, const double* x, const double*, const double*, const double*,
                                         const double*, int, bool, double) const {
  double acc = 0.0;
  for (int i = 0; i < n; ++i) acc += (x[i] < t_min_ || x[i] > t_max_) ? 1.0 : 0.0;
  return acc;
}

// ---- Bryson's rule ----
Eigen::VectorXd bryson_q(const Eigen::VectorXd& x_max, const Eigen::VectorXd& w) {
  if (x_max.size() != w.size())
    check::fail("bryson.w.size", static_cast<double>(w.size()), "must equal x_max.size = " + std::to_string(x_max.size()));
  Eigen::VectorXd q(x_max.size());
  for (Eigen::Index i = 0; i < x_max.size(); ++i) {
    check::positive("bryson.x_max[" + std::to_string(i + 1) + "]", x_max[i]);
    check::non_negative("bryson.w[" + std::to_string(i + 1) + "]", w[i]);
    q[i] = w[i] / (x_max[i] * x_max[i]);
  }
  return q;
}

Eigen::VectorXd bryson_q(int n, double t_max, double w_t, double v_max, double w_v) {
  Eigen::VectorXd xm(2 * n), w(2 * n);
  xm.head(n).setConstant(t_max);
  xm.tail(n).setConstant(v_max);
  w.head(n).setConstant(w_t);
  w.tail(n).setConstant(w_v);
  return bryson_q(xm, w);
}

}  // namespace r2r
