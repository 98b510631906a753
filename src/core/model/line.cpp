#include "r2r/line.hpp"

#include <cmath>
#include <string>

#include "r2r/error.hpp"

namespace r2r {

LineParams LineParams::paper(int n) {
  if (n < 1) throw ConfigError("line.n = " + std::to_string(n) + ": must be >= 1");
  const auto sz = static_cast<std::size_t>(n);
  LineParams p;
  p.E.assign(sz, 200e6);   // Table 2: 200 MPa
  p.A.assign(sz, 1.2e-5);  // Table 2
  p.L.assign(sz, 1.0);
  p.R.assign(sz, 0.04);
  p.J.assign(sz, 0.95);
  p.f.assign(sz, 10.0);
  p.b.assign(sz, 1.0e-2);
  return p;
}

void LineParams::validate() const {
  const int nn = n();
  if (nn < 1) throw ConfigError("line: must have at least one span (E is empty)");
  auto check_vec = [&](const std::vector<double>& v, const char* name, bool allow_zero) {
    if (static_cast<int>(v.size()) != nn)
      throw ConfigError(std::string("line.") + name + ": has " + std::to_string(v.size()) +
                        " entries, must have N = " + std::to_string(nn));
    for (int i = 0; i < nn; ++i) {
      const std::string field = std::string("line.") + name + "[" + std::to_string(i + 1) + "]";
      if (allow_zero) check::non_negative(field, v[static_cast<std::size_t>(i)]);
      else check::positive(field, v[static_cast<std::size_t>(i)]);
    }
  };
  check_vec(E, "E", false);
  check_vec(A, "A", false);
  check_vec(L, "L", false);
  check_vec(R, "R", false);
  check_vec(J, "J", false);
  check_vec(f, "f", true);
  check_vec(b, "b", true);
  // Derived quantities the model uses (finite inputs can still overflow or underflow them).
  for (int i = 0; i < nn; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const std::string idx = "[" + std::to_string(i + 1) + "]";
    auto derived = [&](const char* key, const char* what, double v) {
      if (!std::isfinite(v) || !(v > 0.0))
        check::fail(std::string("line.") + key + idx, v, std::string(what) + " of span/roller " + std::to_string(i + 1) +
                                                             " must be finite and > 0 (the inputs overflow or underflow it)");
    };
    derived("E", "E*A", E[k] * A[k]);
    derived("R", "R/J", R[k] / J[k]);
    derived("R", "R^2/J", R[k] * R[k] / J[k]);
    derived("L", "E*A/L", E[k] * A[k] / L[k]);
    if (f[k] > 0.0) derived("f", "f/J", f[k] / J[k]);
  }
}

Eigen::VectorXd Equilibrium::x() const {
  Eigen::VectorXd out(T.size() + v.size());
  out << T, v;
  return out;
}

LineModel::LineModel(LineParams params) : p_(std::move(params)) {
  p_.validate();
  n_ = p_.n();
  gc_.resize(n_);
  bc_.resize(n_);
  ea_.resize(n_);
  for (int i = 0; i < n_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    gc_[i] = p_.R[k] / p_.J[k];
    bc_[i] = p_.b[k];
    ea_[i] = p_.E[k] * p_.A[k];
  }
}

// Eqs. (1)-(2) without the noise term; T_0 = T_{N+1} = 0, roller 0 moves at v0.
void LineModel::drift(const Eigen::Ref<const Eigen::VectorXd>& x,
                      const Eigen::Ref<const Eigen::VectorXd>& u, double v0,
                      Eigen::Ref<Eigen::VectorXd> dxdt) const {
  const int n = n_;
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double T_prev = i > 0 ? x[i - 1] : 0.0;
    const double v_prev = i > 0 ? x[n + i - 1] : v0;
    const double T = x[i];
    const double v = x[n + i];
    const double T_next = i + 1 < n ? x[i + 1] : 0.0;
    dxdt[i] = (ea_[i] * (v - v_prev) + (T_prev * v_prev - T * v)) / p_.L[k];
    dxdt[n + i] = (p_.R[k] * p_.R[k] * (T_next - T) - p_.f[k] * v + p_.R[k] * u[i]) / p_.J[k];
  }
}

Eigen::VectorXd LineModel::drift(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double v0) const {
  Eigen::VectorXd d(nx());
  drift(x, u, v0, d);
  return d;
}

// Eqs. (3)-(5): x+ = x + (f(x) + G u + B eps / sqrt(dt)) dt.
Eigen::VectorXd LineModel::step(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double v0, double dt,
                                const Eigen::VectorXd* eps) const {
  Eigen::VectorXd xn = x + dt * drift(x, u, v0);
  if (eps != nullptr) {
    const double s = std::sqrt(dt);  // (b / sqrt(dt)) * eps * dt
    for (int i = 0; i < n_; ++i) xn[n_ + i] += bc_[i] * s * (*eps)[i];
  }
  return xn;
}

void LineModel::jacobians(const Eigen::VectorXd& x, double v0, double dt, Eigen::MatrixXd& A,
                          Eigen::MatrixXd& B) const {
  const int n = n_;
  A.setIdentity(2 * n, 2 * n);
  B.setZero(2 * n, n);
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double L = p_.L[k];
    const double T = x[i];
    const double v = x[n + i];
    // dT_i/dt = (EA (v_i - v_{i-1}) + T_{i-1} v_{i-1} - T_i v_i) / L_i
    A(i, i) += dt * (-v / L);
    A(i, n + i) += dt * (ea_[i] - T) / L;
    if (i > 0) {
      A(i, i - 1) += dt * x[n + i - 1] / L;
      A(i, n + i - 1) += dt * (-ea_[i] + x[i - 1]) / L;
    }
    // dv_i/dt = (R^2 (T_{i+1} - T_i) - f v_i + R u_i) / J
    const double R = p_.R[k], J = p_.J[k];
    A(n + i, i) += dt * (-R * R / J);
    if (i + 1 < n) A(n + i, i + 1) += dt * (R * R / J);
    A(n + i, n + i) += dt * (-p_.f[k] / J);
    B(n + i, i) = dt * R / J;
  }
  (void)v0;  // v0 enters only through the affine term
}

Eigen::VectorXd LineModel::equilibrium_torque(const Eigen::VectorXd& T, const Eigen::VectorXd& v) const {
  Eigen::VectorXd u(n_);
  equilibrium_torque(T, v, u);
  return u;
}

void LineModel::equilibrium_torque(const Eigen::Ref<const Eigen::VectorXd>& T, const Eigen::Ref<const Eigen::VectorXd>& v,
                                   Eigen::Ref<Eigen::VectorXd> u) const {
  for (int i = 0; i < n_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double T_next = i + 1 < n_ ? T[i + 1] : 0.0;
    u[i] = p_.f[k] * v[i] / p_.R[k] + p_.R[k] * (T[i] - T_next);
  }
}

// Eq. (15) generalised to per-span E_i A_i: v_i = (E_iA_i - T_{i-1}) / (E_iA_i - T_i) v_{i-1}.
Equilibrium LineModel::equilibrium(const Eigen::VectorXd& T_ref, double v0) const {
  if (T_ref.size() != n_)
    throw ConfigError("reference.tension: has " + std::to_string(T_ref.size()) +
                      " entries, must have N = " + std::to_string(n_));
  check::non_negative("reference.v0", v0);
  if (!(v0 < kMaxSpeed)) check::fail("reference.v0", v0, "must be < " + check::fmt(kMaxSpeed) + " m/s (the speed bound of a state)");
  for (int i = 0; i < n_; ++i) {
    if (std::isfinite(T_ref[i]) && T_ref[i] >= 0.0 && T_ref[i] < ea_[i]) continue;  // no strings on the good path
    const std::string field = "reference.tension[" + std::to_string(i + 1) + "]";
    check::non_negative(field, T_ref[i]);
    check::fail(field, T_ref[i], "must be < E*A = " + check::fmt(ea_[i]) + " N of span " + std::to_string(i + 1));
  }
  Equilibrium eq;
  eq.T = T_ref;
  eq.v.resize(n_);
  double v_prev = v0;
  for (int i = 0; i < n_; ++i) {
    const double T_prev = i > 0 ? T_ref[i - 1] : 0.0;
    eq.v[i] = (ea_[i] - T_prev) / (ea_[i] - T_ref[i]) * v_prev;
    v_prev = eq.v[i];
    // The same rule as a state (state_is_valid): a set-point just below E*A would ask for
    // absurd speeds.
    if (!std::isfinite(eq.v[i]) || !(std::abs(eq.v[i]) < kMaxSpeed))
      check::fail("reference.tension[" + std::to_string(i + 1) + "]", T_ref[i],
                  "gives the equilibrium speed v" + std::to_string(i + 1) + " = " + check::fmt(eq.v[i]) +
                      " m/s (eq. 15), must be finite with |v| < " + check::fmt(kMaxSpeed) +
                      " m/s; the set-point is too close to E*A = " + check::fmt(ea_[i]) + " N");
  }
  eq.u = equilibrium_torque(eq.T, eq.v);
  for (int i = 0; i < n_; ++i)
    if (!std::isfinite(eq.u[i]))
      check::fail("reference.tension[" + std::to_string(i + 1) + "]", T_ref[i],
                  "gives a non-finite equilibrium torque u" + std::to_string(i + 1) + " = " + check::fmt(eq.u[i]) +
                      " N m (f v / R + R (T_i - T_i+1) overflows)");
  return eq;
}

}  // namespace r2r
