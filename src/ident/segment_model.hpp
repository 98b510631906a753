#pragma once
// Private to the identification: the residuals of one prediction segment (docs/identification.md,
// "Method"), written once as templates for doubles (fit.cpp) and ceres::Jet (solver/). No Eigen
// here: the Ceres solver is built as its own shared object with Ceres' Eigen configuration
// (solver/segment_solver.hpp says why), so the data cross as plain arrays.
#include <string>
#include <vector>

#include "r2r/ident/line_rhs.hpp"

namespace r2r::ident::detail {

/// The logged record as column-major rows x n arrays.
struct Series {
  int rows = 0, n = 0;
  const double* t = nullptr;
  const double* v0 = nullptr;
  const double* T = nullptr;
  const double* v = nullptr;
  const double* u = nullptr;
  double at(const double* m, int row, int i) const { return m[static_cast<long>(i) * rows + row]; }
};

inline double lerp(double a, double b, double tau) { return a + tau * (b - a); }

/// One sample period of y' = rate(tau, y) over `substeps` steps of hs, tau in [0, 1) the
/// position within the period (explicit Euler, or RK4 where rk4).
template <class S, class Rate>
S integrate_period(S y, const Rate& rate, double hs, int substeps, bool rk4) {
  for (int m = 0; m < substeps; ++m) {
    const double tau = static_cast<double>(m) / substeps, dtau = 1.0 / substeps;
    if (!rk4) {
      y = y + hs * rate(tau, y);
    } else {
      const S k1 = rate(tau, y);
      const S k2 = rate(tau + 0.5 * dtau, y + (0.5 * hs) * k1);
      const S k3 = rate(tau + 0.5 * dtau, y + (0.5 * hs) * k2);
      const S k4 = rate(tau + dtau, y + hs * k3);
      y = y + (hs / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
  }
  return y;
}

/// Parameter kinds; index i has 5 entries: spans' [EA, L], rollers' [J, f, R].
enum Kind { kEA = 0, kL = 1, kJ = 2, kF = 3, kR = 4, kKinds = 5 };

/// Span i's tension over h samples from row k, its own state predicted, the neighbours measured.
/// p = [EA / EA0, L / L0]. Residual j: (predicted - measured T_i at row k + j + 1) / sigma.
struct SpanSegment {
  const Series* d;
  int i, k, h, substeps;
  bool rk4;
  double sigma, ea0, l0;
  template <class S>
  bool operator()(const S* p, S* r) const {
    const S ea = ea0 * p[0], len = l0 * p[1];
    S T(d->at(d->T, k, i));
    for (int j = 0; j < h; ++j) {
      const int row = k + j;
      const double hs = (d->t[row + 1] - d->t[row]) / substeps;
      auto rate = [&](double tau, const S& Ti) {
        const double tp = i > 0 ? lerp(d->at(d->T, row, i - 1), d->at(d->T, row + 1, i - 1), tau) : 0.0;
        const double vp = i > 0 ? lerp(d->at(d->v, row, i - 1), d->at(d->v, row + 1, i - 1), tau) : d->v0[row];
        const double vi = lerp(d->at(d->v, row, i), d->at(d->v, row + 1, i), tau);
        return span_rate<S>(ea, len, S(tp), S(vp), Ti, S(vi));
      };
      T = integrate_period(T, rate, hs, substeps, rk4);
      r[j] = (T - d->at(d->T, row + 1, i)) / sigma;
    }
    return true;
  }
};

/// Roller i's speed over h samples from row k; p = [J / J0, f / f0, R / R0]; torque held per period.
struct RollerSegment {
  const Series* d;
  int i, k, h, substeps;
  bool rk4;
  double sigma, j0, f0, r0;
  template <class S>
  bool operator()(const S* p, S* r) const {
    const S inertia = j0 * p[0], friction = f0 * p[1], radius = r0 * p[2];
    const int n = d->n;
    S v(d->at(d->v, k, i));
    for (int j = 0; j < h; ++j) {
      const int row = k + j;
      const double hs = (d->t[row + 1] - d->t[row]) / substeps;
      const double u = d->at(d->u, row, i);
      auto rate = [&](double tau, const S& vi) {
        const double ti = lerp(d->at(d->T, row, i), d->at(d->T, row + 1, i), tau);
        const double tn = i + 1 < n ? lerp(d->at(d->T, row, i + 1), d->at(d->T, row + 1, i + 1), tau) : 0.0;
        return roller_rate<S>(radius, inertia, friction, S(ti), S(tn), vi, S(u));
      };
      v = integrate_period(v, rate, hs, substeps, rk4);
      r[j] = (v - d->at(d->v, row + 1, i)) / sigma;
    }
    return true;
  }
};

/// What the solver needs. prior/free: 5 entries per index i (Kind order). sigma_T/sigma_v: the
/// residual scales per span/roller. A span (roller) with no free entry contributes no residuals.
struct SolveSpec {
  Series data;
  int horizon = 1, substeps = 1;
  bool rk4 = false;
  std::vector<int> starts;
  std::vector<double> prior;
  std::vector<char> free;
  std::vector<double> sigma_T, sigma_v;
  int loss = 0;  ///< 0 none, 1 Huber, 2 Cauchy
  double loss_scale = 3.0, lo = 0.1, hi = 10.0;
  int max_iterations = 200;
};

inline SpanSegment span_segment(const SolveSpec& s, int i, int k) {
  return SpanSegment{&s.data, i, k, s.horizon, s.substeps, s.rk4, s.sigma_T[static_cast<std::size_t>(i)],
                     s.prior[static_cast<std::size_t>(5 * i + kEA)], s.prior[static_cast<std::size_t>(5 * i + kL)]};
}
inline RollerSegment roller_segment(const SolveSpec& s, int i, int k) {
  return RollerSegment{&s.data, i, k, s.horizon, s.substeps, s.rk4, s.sigma_v[static_cast<std::size_t>(i)],
                       s.prior[static_cast<std::size_t>(5 * i + kJ)], s.prior[static_cast<std::size_t>(5 * i + kF)],
                       s.prior[static_cast<std::size_t>(5 * i + kR)]};
}

struct SolveResult {
  bool converged = false;
  std::string termination_type, message;
  int iterations = 0;
  double initial_cost = 0.0, final_cost = 0.0;
  /// Free entries in order (index i, then kind), p of them; info = J^T J and cov (Ceres'
  /// covariance), p x p row-major, of the scaled parameters.
  int p = 0;
  std::vector<double> info, cov;
  bool cov_ok = false;
};

}  // namespace r2r::ident::detail
