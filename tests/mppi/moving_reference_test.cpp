// MPPI with references that move inside the horizon (a tension step and an unwind-speed ramp):
// eq. (13) costs, weights and the update (11) derived by hand for a three-span line, with the
// rollout dynamics taken from LineModel::step (eqs. 3-5 as the plant library codes them, not the
// oracle's own model), against both the double-precision oracle and the fast controller; and the
// padding rule of a short reference with distinct points.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "mppi_test_util.hpp"
#include "r2r/cost.hpp"
#include "r2r/mppi.hpp"

namespace r2r {
namespace {

using test::eq_point;

constexpr int kN = 3;

Eigen::VectorXd tensions(double t3) {
  Eigen::VectorXd t(kN);
  t << 28.0, 36.0, t3;
  return t;
}

// H points: a step of span 3's set-point from 20 N to 30 N at index `step_at`, and the unwind
// speed ramping from 0.010 m/s by `ramp` per point (each point is its own equilibrium).
std::vector<ReferencePoint> moving_reference(const LineModel& model, int h, int step_at, double ramp) {
  std::vector<ReferencePoint> refs;
  for (int i = 0; i < h; ++i) refs.push_back(eq_point(model, tensions(i >= step_at ? 30.0 : 20.0), 0.010 + ramp * i, 0.01 * i));
  return refs;
}

struct Hand {
  std::vector<double> S;   // cost of each sample
  Eigen::VectorXd u;       // the applied first torque after the update
};

// Algorithm 1, one iteration, written from the paper for N rollers and a reference that moves:
//   u_nom(i) = u_eq(ref_i) + nominal(i)           (deviation form)  or nominal(i) (absolute)
//   du_k(i)  = clamp(u_nom(i) + sigma eps_k(i)) - u_nom(i)
//   x_{i+1}  = LineModel::step(x_i, u_nom(i) + du_k(i), v0(ref_i))
//   S_k      = dt sum_i [ q(x_i, ref_i) + sum_r (1 - 1/nu)/2 R du^2 + ubar R du + 1/2 R ubar^2 ]
//              + dt w_phi q(x_H, ref_{H-1})
//   u        = clamp(u_nom(0) + sum_k w_k du_k(0) / sum_k w_k),  w_k = exp(-(S_k - min S) / lambda).
Hand hand(const LineModel& model, double dt, const MppiSettings& s, const Eigen::VectorXd& qdiag, double w_phi,
          const Eigen::MatrixXd& nominal, const Eigen::VectorXd& x0, const std::vector<ReferencePoint>& refs,
          const std::vector<double>& lo, const std::vector<double>& hi) {
  const LineParams& p = model.params();
  const int n = model.n(), H = mppi_steps(s);
  const bool dev = s.control_cost == ControlCostReference::kDeviation;
  auto ref = [&](int i) -> const ReferencePoint& { return refs[static_cast<std::size_t>(std::min<int>(i, static_cast<int>(refs.size()) - 1))]; };
  auto q = [&](const Eigen::VectorXd& x, const ReferencePoint& rp) {
    double v = 0.0;
    for (int r = 0; r < n; ++r)
      v += qdiag[r] * (x[r] - rp.T[r]) * (x[r] - rp.T[r]) + qdiag[n + r] * (x[n + r] - rp.v[r]) * (x[n + r] - rp.v[r]);
    return v;
  };
  std::vector<double> R(static_cast<std::size_t>(n)), sigma(static_cast<std::size_t>(n));
  for (int r = 0; r < n; ++r) {
    const double g = p.R[static_cast<std::size_t>(r)] / p.J[static_cast<std::size_t>(r)];
    const double b = p.b[static_cast<std::size_t>(r)];
    R[static_cast<std::size_t>(r)] = s.lambda * g * g / (b * b);
    sigma[static_cast<std::size_t>(r)] = std::sqrt(s.nu) * (b / g) / std::sqrt(dt);
  }
  Hand h;
  std::vector<Eigen::MatrixXd> dus;
  for (int k = 0; k < s.samples; ++k) {
    Eigen::MatrixXd du(H - 1, n);
    Eigen::VectorXd x = x0;
    double S = 0.0;
    for (int i = 0; i < H - 1; ++i) {
      Eigen::VectorXd u(n);
      double qc = 0.0;
      for (int r = 0; r < n; ++r) {
        const double un = (dev ? ref(i).u_eq[r] : 0.0) + nominal(i, r);
        const double e = sigma[static_cast<std::size_t>(r)] *
                         mppi_normal(s.seed, 0, 0, static_cast<std::uint32_t>(k), static_cast<std::uint32_t>(i * n + r));
        du(i, r) = std::clamp(un + e, lo[static_cast<std::size_t>(r)], hi[static_cast<std::size_t>(r)]) - un;
        u[r] = un + du(i, r);
        const double ubar = nominal(i, r), Rr = R[static_cast<std::size_t>(r)];
        qc += 0.5 * (1.0 - 1.0 / s.nu) * Rr * du(i, r) * du(i, r) + ubar * Rr * du(i, r) + 0.5 * Rr * ubar * ubar;
      }
      S += dt * (q(x, ref(i)) + qc);
      x = model.step(x, u, ref(i).v0, dt);
    }
    S += dt * w_phi * q(x, ref(H - 1));
    h.S.push_back(S);
    dus.push_back(du);
  }
  const double m = *std::min_element(h.S.begin(), h.S.end());
  double sw = 0.0;
  Eigen::VectorXd swe = Eigen::VectorXd::Zero(n);
  for (int k = 0; k < s.samples; ++k) {
    const double w = std::exp(-(h.S[static_cast<std::size_t>(k)] - m) / s.lambda);
    sw += w;
    swe += w * dus[static_cast<std::size_t>(k)].row(0).transpose();
  }
  h.u.resize(n);
  for (int r = 0; r < n; ++r)
    h.u[r] = std::clamp((dev ? ref(0).u_eq[r] : 0.0) + nominal(0, r) + swe[r] / sw, lo[static_cast<std::size_t>(r)],
                        hi[static_cast<std::size_t>(r)]);
  return h;
}

struct MovingVariant {
  const char* name;
  int step_at;  // index of the set-point step inside the window (>= H: none)
  double ramp;  // unwind speed change per point [m/s]
  ControlCostReference control;
  bool limits;
  int ref_points;  // points given (< H: padded with the last)
};

class MppiMovingReference : public ::testing::TestWithParam<MovingVariant> {};

TEST_P(MppiMovingReference, CostsAndUpdateMatchHandDerivationWithLineModelStep) {
  const MovingVariant v = GetParam();
  const LineModel model(LineParams::paper(kN));
  const double dt = 0.01;
  MppiSettings s;
  s.samples = 37;  // not a multiple of the block
  s.horizon = 4;   // four control moves: H = 5
  s.seed = 17;
  s.lambda = 4.0;  // keeps several samples weighted (the update then depends on every cost)
  s.control_cost = v.control;
  const auto refs_full = moving_reference(model, mppi_steps(s), v.step_at, v.ramp);
  std::vector<ReferencePoint> refs(refs_full.begin(), refs_full.begin() + v.ref_points);
  std::vector<double> lo(kN, -std::numeric_limits<double>::infinity()), hi(kN, std::numeric_limits<double>::infinity());
  if (v.limits) {
    // A window of +-1 N m around the first point's equilibrium torques: many samples are clamped.
    for (int r = 0; r < kN; ++r) {
      lo[static_cast<std::size_t>(r)] = refs[0].u_eq[r] - 1.0;
      hi[static_cast<std::size_t>(r)] = refs[0].u_eq[r] + 1.0;
    }
    s.u_min = lo;
    s.u_max = hi;
  }
  Eigen::VectorXd x(2 * kN);
  x << refs[0].T[0] + 1.5, refs[0].T[1] - 2.0, refs[0].T[2] + 0.5, refs[0].v[0] - 1e-4, refs[0].v[1] + 2e-4, refs[0].v[2];
  Eigen::MatrixXd nominal(s.horizon, kN);
  for (int i = 0; i < s.horizon; ++i)
    for (int r = 0; r < kN; ++r) nominal(i, r) = 0.2 * (i + 1) - 0.15 * r;
  if (v.control == ControlCostReference::kAbsolute)
    for (int i = 0; i < s.horizon; ++i) nominal.row(i) += refs[0].u_eq.transpose();
  Eigen::VectorXd qd(2 * kN);
  qd << 2.0, 3.0, 1.5, 1e4, 2e4, 5e3;
  CostSpec cost = CostSpec::quadratic(qd);
  cost.terminal_weight = 2.5;
  const Hand h = hand(model, dt, s, qd, cost.terminal_weight, nominal, x, refs, lo, hi);

  ControlInput in;
  in.x = &x;
  in.reference = refs;
  MppiReferenceController oracle(model, dt, s, cost);
  oracle.set_nominal(nominal);
  const ControlOutput& orr = oracle.step(in);
  ASSERT_EQ(orr.status, ControlStatus::kOk) << v.name;
  ASSERT_EQ(oracle.last_costs().size(), h.S.size());
  for (std::size_t k = 0; k < h.S.size(); ++k)
    ASSERT_NEAR(oracle.last_costs()[k], h.S[k], 1e-9 * std::abs(h.S[k])) << v.name << " oracle k=" << k;
  for (int r = 0; r < kN; ++r) EXPECT_NEAR(orr.u[r], h.u[r], 1e-9 * (1.0 + std::abs(h.u[r]))) << v.name << " oracle r=" << r;

  MppiController fast(model, dt, s, cost);
  fast.set_nominal(nominal);
  const ControlOutput& of = fast.step(in);
  ASSERT_EQ(of.status, ControlStatus::kOk) << v.name;
  const auto Sf = fast.last_costs();
  ASSERT_EQ(Sf.size(), h.S.size());
  for (std::size_t k = 0; k < h.S.size(); ++k)
    ASSERT_NEAR(Sf[k], h.S[k], 3e-5 * std::abs(h.S[k]) + 1e-5) << v.name << " fast k=" << k;
  for (int r = 0; r < kN; ++r) EXPECT_NEAR(of.u[r], h.u[r], 2e-3 * (1.0 + std::abs(h.u[r]))) << v.name << " fast r=" << r;
  if (v.limits)
    for (int r = 0; r < kN; ++r) {
      EXPECT_GE(of.u[r], lo[static_cast<std::size_t>(r)]);
      EXPECT_LE(of.u[r], hi[static_cast<std::size_t>(r)]);
    }
}

INSTANTIATE_TEST_SUITE_P(
    Windows, MppiMovingReference,
    ::testing::Values(MovingVariant{"step_mid", 2, 0.0, ControlCostReference::kDeviation, false, 5},
                      MovingVariant{"step_at_1", 1, 0.0, ControlCostReference::kDeviation, false, 5},
                      MovingVariant{"step_last", 4, 0.0, ControlCostReference::kDeviation, false, 5},
                      MovingVariant{"ramp", 99, 0.004, ControlCostReference::kDeviation, false, 5},
                      MovingVariant{"step_and_ramp_clamped", 3, 0.003, ControlCostReference::kDeviation, true, 5},
                      MovingVariant{"step_absolute", 2, 0.002, ControlCostReference::kAbsolute, false, 5},
                      MovingVariant{"short_padded", 1, 0.004, ControlCostReference::kDeviation, false, 3}),
    [](const auto& p) { return std::string(p.param.name); });

}  // namespace
}  // namespace r2r
