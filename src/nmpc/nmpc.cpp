// NMPC reference with Ipopt, multiple shooting (see include/r2r/nmpc.hpp).
#include "r2r/nmpc.hpp"

#include <coin/IpIpoptApplication.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <coin/IpTNLP.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>

#include "r2r/diagnostics.hpp"
#include "r2r/error.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/prediction.hpp"

namespace r2r {

namespace {
constexpr double kBig = 1e19;  // Ipopt's infinity
using Ipopt::Index;
using Ipopt::Number;

Eigen::VectorXd expand(const std::vector<double>& v, int n, double def) {
  Eigen::VectorXd out(n);
  for (int i = 0; i < n; ++i) out(i) = v.empty() ? def : (v.size() == 1 ? v[0] : v[static_cast<std::size_t>(i)]);
  return out;
}

// The multiple-shooting problem. Variables: u_k at k*n (k = 0..H-1), x_k at nu + (k-1)*nx (k = 1..H).
// Constraints: c_k = x_{k+1} - F(x_k, u_k, v0_k), rows k*nx.., k = 0..H-1 (x_0 = measured).
class NmpcTnlp final : public Ipopt::TNLP {
 public:
  NmpcTnlp(const LineModel& model, double dt, int H, Eigen::VectorXd q, Eigen::VectorXd r, Eigen::VectorXd umin,
           Eigen::VectorXd umax, double wH, int substeps)
      : model_(model), dt_(dt), substeps_(substeps), n_(model.n()), nx_(2 * model.n()), H_(H), nu_(model.n() * H),
        nvar_(model.n() * H + 2 * model.n() * H), ncon_(2 * model.n() * H), q_(std::move(q)), r_(std::move(r)),
        umin_(std::move(umin)), umax_(std::move(umax)), wH_(wH) {
    x0.setZero(nx_);
    xref.setZero(nx_, H + 1);
    ueq.setZero(n_, H + 1);
    v0.assign(static_cast<std::size_t>(H + 1), 0.0);
    w.setZero(nvar_);
    lam.setZero(ncon_);
    zl.setZero(nvar_);
    zu.setZero(nvar_);
  }
  // Data of the current step.
  Eigen::VectorXd x0;
  Eigen::MatrixXd xref, ueq;  // columns k = 0..H
  std::vector<double> v0;
  // Warm start in, solution out.
  bool warm = false;
  Eigen::VectorXd w, lam, zl, zu;
  double objective = 0.0;

  int nu() const { return nu_; }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac, Index& nnz_h, IndexStyleEnum& style) override {
    n = nvar_;
    m = ncon_;
    nnz_jac = H_ * nx_ + H_ * nx_ * n_ + (H_ - 1) * nx_ * nx_;
    nnz_h = nvar_ + (H_ - 1) * n_;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index, Number* xl, Number* xu, Index, Number* gl, Number* gu) override {
    for (int k = 0; k < H_; ++k)
      for (int i = 0; i < n_; ++i) {
        xl[k * n_ + i] = std::isinf(umin_(i)) ? -kBig : umin_(i);
        xu[k * n_ + i] = std::isinf(umax_(i)) ? kBig : umax_(i);
      }
    for (int j = nu_; j < nvar_; ++j) {
      xl[j] = -kBig;
      xu[j] = kBig;
    }
    for (int j = 0; j < ncon_; ++j) gl[j] = gu[j] = 0.0;
    return true;
  }
  bool get_starting_point(Index, bool init_x, Number* x, bool init_z, Number* z_l, Number* z_u, Index, bool init_lambda,
                          Number* lambda) override {
    if (init_x) Eigen::Map<Eigen::VectorXd>(x, nvar_) = w;
    if (init_z) {
      Eigen::Map<Eigen::VectorXd>(z_l, nvar_) = zl;
      Eigen::Map<Eigen::VectorXd>(z_u, nvar_) = zu;
    }
    if (init_lambda) Eigen::Map<Eigen::VectorXd>(lambda, ncon_) = lam;
    return true;
  }
  bool eval_f(Index, const Number* x, bool, Number& f) override {
    f = 0.0;
    for (int k = 0; k < H_; ++k)
      for (int i = 0; i < n_; ++i) {
        const double du = x[k * n_ + i] - ueq(i, k);
        f += 0.5 * r_(i) * du * du;
      }
    for (int k = 1; k <= H_; ++k) {
      const double wk = k == H_ ? wH_ : 1.0;
      for (int a = 0; a < nx_; ++a) {
        const double e = x[xi(k) + a] - xref(a, k);
        f += wk * q_(a) * e * e;
      }
    }
    return true;
  }
  bool eval_grad_f(Index, const Number* x, bool, Number* g) override {
    for (int k = 0; k < H_; ++k)
      for (int i = 0; i < n_; ++i) g[k * n_ + i] = r_(i) * (x[k * n_ + i] - ueq(i, k));
    for (int k = 1; k <= H_; ++k) {
      const double wk = k == H_ ? wH_ : 1.0;
      for (int a = 0; a < nx_; ++a) g[xi(k) + a] = 2.0 * wk * q_(a) * (x[xi(k) + a] - xref(a, k));
    }
    return true;
  }
  bool eval_g(Index, const Number* x, bool, Index, Number* g) override {
    Eigen::VectorXd xk(nx_), uk(n_), d(nx_);
    for (int k = 0; k < H_; ++k) {
      xk = k == 0 ? x0 : Eigen::Map<const Eigen::VectorXd>(x + xi(k), nx_).eval();
      uk = Eigen::Map<const Eigen::VectorXd>(x + k * n_, n_);
      if (substeps_ > 1) {  // the sub-stepped period map (include/r2r/prediction.hpp)
        predict_period(model_, xk, uk, v0[static_cast<std::size_t>(k)], dt_, substeps_, d);
        for (int a = 0; a < nx_; ++a) g[k * nx_ + a] = x[xi(k + 1) + a] - d(a);
        continue;
      }
      model_.drift(xk, uk, v0[static_cast<std::size_t>(k)], d);  // eq. (5) without noise
      for (int a = 0; a < nx_; ++a) g[k * nx_ + a] = x[xi(k + 1) + a] - (xk(a) + dt_ * d(a));
    }
    return true;
  }
  bool eval_jac_g(Index, const Number* x, bool, Index, Index, Index* iRow, Index* jCol, Number* values) override {
    Index e = 0;
    Eigen::MatrixXd A, B;
    Eigen::VectorXd xk(nx_);
    for (int k = 0; k < H_; ++k) {
      if (values != nullptr) {
        xk = k == 0 ? x0 : Eigen::Map<const Eigen::VectorXd>(x + xi(k), nx_).eval();
        if (substeps_ > 1) {
          const Eigen::VectorXd uk = Eigen::Map<const Eigen::VectorXd>(x + k * n_, n_);
          Eigen::VectorXd xn;
          predict_period(model_, xk, uk, v0[static_cast<std::size_t>(k)], dt_, substeps_, xn, &A, &B);
        } else {
          model_.jacobians(xk, v0[static_cast<std::size_t>(k)], dt_, A, B);
        }
      }
      for (int a = 0; a < nx_; ++a, ++e) {  // d c_k / d x_{k+1} = I
        if (values == nullptr) iRow[e] = k * nx_ + a, jCol[e] = xi(k + 1) + a;
        else values[e] = 1.0;
      }
      for (int a = 0; a < nx_; ++a)
        for (int b = 0; b < n_; ++b, ++e) {  // d c_k / d u_k = -B
          if (values == nullptr) iRow[e] = k * nx_ + a, jCol[e] = k * n_ + b;
          else values[e] = -B(a, b);
        }
      if (k >= 1)
        for (int a = 0; a < nx_; ++a)
          for (int b = 0; b < nx_; ++b, ++e) {  // d c_k / d x_k = -A
            if (values == nullptr) iRow[e] = k * nx_ + a, jCol[e] = xi(k) + b;
            else values[e] = -A(a, b);
          }
    }
    return true;
  }
  // Lagrangian Hessian: the cost's diagonal plus, from -F's bilinear terms of eq. (3) in x_k
  // (k >= 1), d2 c_{k,i} / dT_i dv_i = +dt/L_i and d2 c_{k,i} / dT_{i-1} dv_{i-1} = -dt/L_i.
  bool eval_h(Index, const Number*, bool, Number obj_factor, Index, const Number* lambda, bool, Index, Index* iRow,
              Index* jCol, Number* values) override {
    if (values == nullptr) {
      Index e = 0;
      for (int j = 0; j < nvar_; ++j, ++e) iRow[e] = jCol[e] = j;
      for (int k = 1; k < H_; ++k)
        for (int j = 0; j < n_; ++j, ++e) iRow[e] = xi(k) + n_ + j, jCol[e] = xi(k) + j;
      return true;
    }
    Index e = 0;
    for (int k = 0; k < H_; ++k)
      for (int i = 0; i < n_; ++i, ++e) values[e] = obj_factor * r_(i);
    for (int k = 1; k <= H_; ++k)
      for (int a = 0; a < nx_; ++a, ++e) values[e] = obj_factor * 2.0 * (k == H_ ? wH_ : 1.0) * q_(a);
    const auto& L = model_.params().L;
    for (int k = 1; k < H_; ++k)
      for (int j = 0; j < n_; ++j, ++e) {
        double h = lambda[k * nx_ + j] * dt_ / L[static_cast<std::size_t>(j)];
        if (j + 1 < n_) h -= lambda[k * nx_ + j + 1] * dt_ / L[static_cast<std::size_t>(j + 1)];
        values[e] = h;
      }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Index, const Number* x, const Number* z_l, const Number* z_u, Index,
                         const Number*, const Number* lambda, Number obj, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    w = Eigen::Map<const Eigen::VectorXd>(x, nvar_);
    zl = Eigen::Map<const Eigen::VectorXd>(z_l, nvar_);
    zu = Eigen::Map<const Eigen::VectorXd>(z_u, nvar_);
    lam = Eigen::Map<const Eigen::VectorXd>(lambda, ncon_);
    objective = obj;
  }

 private:
  int xi(int k) const { return nu_ + (k - 1) * nx_; }  // first index of x_k, k >= 1
  const LineModel& model_;
  double dt_;
  int substeps_;  // prediction model sub-steps (1: eq. 5, exact Hessian)
  int n_, nx_, H_, nu_, nvar_, ncon_;
  Eigen::VectorXd q_, r_, umin_, umax_;
  double wH_;
};
}  // namespace

void NmpcSettings::validate(int n) const {
  // The LMPC's rules (same meaning), reported under "nmpc.".
  LmpcSettings l;
  l.horizon = horizon;
  l.q = q;
  l.terminal_weight = terminal_weight;
  l.du_max = du_max;
  l.r_weight = r_weight;
  l.r_scale = r_scale;
  l.u_min = u_min;
  l.u_max = u_max;
  try {
    l.validate(n);
  } catch (const ConfigError& e) {
    std::string msg = e.what();
    if (msg.rfind("lmpc.", 0) == 0) msg = "nmpc." + msg.substr(5);
    throw ConfigError(msg);
  }
  check::at_least("nmpc.max_iter", static_cast<long>(max_iter), 1L);
  check::in_range("nmpc.model_substeps", static_cast<double>(model_substeps), 1.0, static_cast<double>(kMaxModelSubsteps));
  check::non_negative("nmpc.time_limit_s", time_limit_s);
  check::positive("nmpc.tol", tol);
}

struct NmpcController::Impl {
  LineModel model;
  double dt;
  NmpcSettings s;
  int n, H;
  Eigen::VectorXd umin, umax;
  Ipopt::SmartPtr<NmpcTnlp> nlp;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  Eigen::MatrixXd plan;
  bool have_plan = false;
  int status = 0;
  ControlOutput out;
  Impl(const LineModel& m, double dt_, NmpcSettings st) : model(m), dt(dt_), s(std::move(st)), n(m.n()), H(s.horizon) {}
};

namespace {
// Ipopt's linear solver MUMPS keeps process-wide state and is not thread-safe (two solves at once
// crash). Every use of Ipopt in this file (construction, each solve, destruction) holds this mutex.
std::mutex& ipopt_mutex() {
  static std::mutex mu;
  return mu;
}
}  // namespace

NmpcController::NmpcController(const LineModel& model, double dt, NmpcSettings settings) {
  check::positive("nmpc.dt", dt);
  settings.validate(model.n());
  const std::lock_guard<std::mutex> lock(ipopt_mutex());
  // Built in a local so that, if a step below throws, Ipopt is destroyed while the lock is held.
  auto impl = std::make_unique<Impl>(model, dt, std::move(settings));
  Impl& m = *impl;
  const int n = m.n;
  const auto qv = m.s.q.empty() ? LmpcSettings::default_q(n) : m.s.q;
  Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(qv.data(), 2 * n), r(n);
  for (int i = 0; i < n; ++i) {
    const double dm = m.s.du_max.empty() ? model.b_c()(i) / model.g_c()(i) : expand(m.s.du_max, n, 1.0)(i);
    r(i) = m.s.r_scale * m.s.r_weight / (dm * dm);
  }
  const double inf = std::numeric_limits<double>::infinity();
  m.umin = m.s.u_min.empty() ? Eigen::VectorXd::Constant(n, -inf) : expand(m.s.u_min, n, 0.0);
  m.umax = m.s.u_max.empty() ? Eigen::VectorXd::Constant(n, inf) : expand(m.s.u_max, n, 0.0);
  m.nlp = new NmpcTnlp(m.model, dt, m.H, q, r, m.umin, m.umax, m.s.terminal_weight, m.s.model_substeps);
  m.app = IpoptApplicationFactory();
  m.app->Options()->SetIntegerValue("print_level", 0);
  m.app->Options()->SetStringValue("sb", "yes");
  m.app->Options()->SetNumericValue("tol", m.s.tol);
  m.app->Options()->SetIntegerValue("max_iter", m.s.max_iter);
  if (m.s.time_limit_s > 0) m.app->Options()->SetNumericValue("max_cpu_time", m.s.time_limit_s);
  // The exact Lagrangian Hessian (eval_h) is the one-Euler-step model's; with sub-steps Ipopt
  // builds a quasi-Newton (L-BFGS) approximation instead.
  if (m.s.model_substeps > 1) m.app->Options()->SetStringValue("hessian_approximation", "limited-memory");
  if (m.app->Initialize() != Ipopt::Solve_Succeeded) throw ConfigError("nmpc: Ipopt failed to initialise");
  m.plan.setZero(m.H, n);
  m.out.u.setZero(n);
  impl_ = std::move(impl);
}

NmpcController::~NmpcController() {
  const std::lock_guard<std::mutex> lock(ipopt_mutex());
  impl_.reset();
}
int NmpcController::n() const { return impl_->n; }
int NmpcController::horizon() const { return impl_->H + 1; }
void NmpcController::step_diagnostics(StepDiagnostics& out) const {
  out.clear();
  out.add("ipopt_status", impl_->status);
}
int NmpcController::last_ipopt_status() const { return impl_->status; }
const Eigen::MatrixXd& NmpcController::plan() const { return impl_->plan; }
TorqueBounds NmpcController::torque_limits() const { return {impl_->s.u_min, impl_->s.u_max}; }

void NmpcController::reset() {
  impl_->have_plan = false;
  impl_->nlp->warm = false;
  impl_->out = ControlOutput{};
  impl_->out.u.setZero(impl_->n);
}

const ControlOutput& NmpcController::step(const ControlInput& in) {
  Impl& m = *impl_;
  // Waiting for the lock is not compute time: the clock starts once it is held.
  const std::lock_guard<std::mutex> lock(ipopt_mutex());
  const auto t0 = std::chrono::steady_clock::now();
  const int n = m.n, H = m.H, nx = 2 * n, nu = n * H;
  NmpcTnlp& p = *m.nlp;
  auto safe = [&]() {
    if (m.have_plan) m.out.u = m.plan.row(1).transpose();
    else if (!in.reference.empty() && in.reference[0].u_eq.size() == n && in.reference[0].u_eq.allFinite())
      m.out.u = in.reference[0].u_eq;
    m.out.u = m.out.u.cwiseMax(m.umin).cwiseMin(m.umax);
    if (!m.out.u.allFinite()) m.out.u.setZero();
  };
  m.out.iterations = 0;
  if (in.x == nullptr || in.reference.empty() || !state_is_valid(m.model, *in.x)) {
    m.out.status = ControlStatus::kInvalidState;
    safe();
  } else {
    try {
      p.x0 = *in.x;
      for (int k = 0; k <= H; ++k) {
        const ReferencePoint& rk = in.reference[static_cast<std::size_t>(std::min<int>(k, static_cast<int>(in.reference.size()) - 1))];
        p.xref.col(k).head(n) = rk.T;
        p.xref.col(k).tail(n) = rk.v;
        p.ueq.col(k) = rk.u_eq;
        p.v0[static_cast<std::size_t>(k)] = rk.v0;
      }
      if (p.warm) {
        // Shift the previous solution (primal, bound and constraint multipliers) by one step.
        for (int k = 0; k + 1 < H; ++k) {
          p.w.segment(k * n, n) = p.w.segment((k + 1) * n, n);
          p.zl.segment(k * n, n) = p.zl.segment((k + 1) * n, n);
          p.zu.segment(k * n, n) = p.zu.segment((k + 1) * n, n);
          p.w.segment(nu + k * nx, nx) = p.w.segment(nu + (k + 1) * nx, nx);
          p.lam.segment(k * nx, nx) = p.lam.segment((k + 1) * nx, nx);
        }
        m.app->Options()->SetStringValue("warm_start_init_point", "yes");
      } else {
        // Cold start: equilibrium torques, states simulated forward with them.
        Eigen::VectorXd x = p.x0, d(nx);
        for (int k = 0; k < H; ++k) {
          const Eigen::VectorXd u = p.ueq.col(k).cwiseMax(m.umin).cwiseMin(m.umax);
          p.w.segment(k * n, n) = u;
          m.model.drift(x, u, p.v0[static_cast<std::size_t>(k)], d);
          x += m.dt * d;
          p.w.segment(nu + k * nx, nx) = x;
        }
        p.lam.setZero();
        m.app->Options()->SetStringValue("warm_start_init_point", "no");
      }
      const Ipopt::ApplicationReturnStatus st = m.app->OptimizeTNLP(Ipopt::GetRawPtr(m.nlp));
      m.status = static_cast<int>(st);
      const bool ok = st == Ipopt::Solve_Succeeded || st == Ipopt::Solved_To_Acceptable_Level;
      const bool iter = st == Ipopt::Maximum_Iterations_Exceeded ||
                        st == Ipopt::Maximum_CpuTime_Exceeded;
      if (Ipopt::IsValid(m.app->Statistics())) m.out.iterations = m.app->Statistics()->IterationCount();
      if ((ok || iter) && p.w.allFinite()) {
        for (int k = 0; k < H; ++k) m.plan.row(k) = p.w.segment(k * n, n).cwiseMax(m.umin).cwiseMin(m.umax).transpose();
        m.out.u = m.plan.row(0).transpose();
        m.out.cost = p.objective;
        m.out.status = ok ? ControlStatus::kOk : ControlStatus::kMaxIterations;
        m.have_plan = true;
        p.warm = true;
      } else {
        m.out.status = ControlStatus::kSolverFailed;
        p.warm = false;
        safe();
      }
    } catch (...) {
      m.out.status = ControlStatus::kSolverFailed;
      p.warm = false;
      safe();
    }
  }
  m.out.compute_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return m.out;
}

NmpcSettings nmpc_settings_like(const LmpcController& l) {
  NmpcSettings ns;
  ns.horizon = l.settings().horizon;
  ns.q.assign(l.q_diag().data(), l.q_diag().data() + l.q_diag().size());
  ns.terminal_weight = l.settings().terminal_weight;
  ns.du_max = l.settings().du_max;
  ns.r_weight = l.settings().r_weight;
  ns.r_scale = l.settings().r_scale;
  ns.u_min = l.settings().u_min;
  ns.u_max = l.settings().u_max;
  ns.model_substeps = l.settings().model_substeps;
  return ns;
}

}  // namespace r2r
