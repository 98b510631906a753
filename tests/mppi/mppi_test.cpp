// MPPI controller tests: hand-derived eq. (13) costs, weights and update (11) on tiny cases,
// the clamped-perturbation rule, fast vs reference on the same noise, bitwise thread-count
// invariance, faults, validation, batched cost terms.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "mppi_test_util.hpp"
#include "r2r/cost.hpp"
#include "r2r/error.hpp"
#include "r2r/mppi.hpp"
#include "mppi/workspace.hpp"

namespace r2r {
namespace {

using test::constant_reference;
using test::eq_point;

// ---------------------------------------------------------------------------------------------
// A one-roller line (Table 2 values) with a hand-computable single-control problem (H = 2).
struct TinyCase {
  LineModel model{LineParams::paper(1)};
  double dt = 0.01;
  ReferencePoint ref;
  Eigen::VectorXd x;  // measured state
  double qT = 2.0, qv = 1e4;
  TinyCase() {
    Eigen::VectorXd t(1);
    t << 30.0;
    ref = eq_point(model, t, 0.01);
    x = Eigen::VectorXd(2);
    x << 31.0, ref.v[0] + 2e-4;
  }
  double q(double T, double v) const {
    return qT * (T - ref.T[0]) * (T - ref.T[0]) + qv * (v - ref.v[0]) * (v - ref.v[0]);
  }
  CostSpec cost(double terminal_weight) const {
    Eigen::VectorXd qd(2);
    qd << qT, qv;
    CostSpec c = CostSpec::quadratic(qd);
    c.terminal_weight = terminal_weight;
    return c;
  }
  // x2 of eq. (10) for applied torque u (one roller, T_0 = T_2 = 0).
  void step(double u, double& T2, double& v2) const {
    const LineParams& p = model.params();
    const double T = x[0], v = x[1];
    T2 = T + dt * (p.E[0] * p.A[0] / p.L[0] * (v - ref.v0) - T * v / p.L[0]);
    v2 = v + dt * (p.R[0] * p.R[0] / p.J[0] * (0.0 - T) - p.f[0] / p.J[0] * v + p.R[0] / p.J[0] * u);
  }
};

struct HandResult {
  std::vector<double> S, du;
  double update = 0.0;  // sum w du / sum w
};

// Eqs. (10), (12), (13) and (11) by hand for H = 2 (one control u_1, phi at x_2):
//   du_k = clamp(u_nom + sigma eps_k) - u_nom,  sigma = sqrt(nu) D / sqrt(dt),  D = b J / R
//   S_k  = scale [q(x_1) + (1 - 1/nu)/2 R du^2 + ubar R du + 1/2 R ubar^2] + scale w_phi q(x_2)
//   R    = lambda (R_r / (J b))^2 (eq. 8); scale = dt or 1; ubar = u_nom - u_eq or u_nom.
HandResult hand(const TinyCase& tc, int K, double nu, double lambda, double ubar, bool deviation, double scale,
                double w_phi, double lo, double hi, std::uint64_t seed) {
  const LineParams& p = tc.model.params();
  const double g = p.R[0] / p.J[0], D = p.b[0] / g, R = lambda * g * g / (p.b[0] * p.b[0]);
  const double sigma = std::sqrt(nu) * D / std::sqrt(tc.dt);
  const double u_nom = deviation ? tc.ref.u_eq[0] + ubar : ubar;
  HandResult h;
  for (int k = 0; k < K; ++k) {
    const double e = sigma * mppi_normal(seed, 0, 0, static_cast<std::uint32_t>(k), 0);
    const double du = std::clamp(u_nom + e, lo, hi) - u_nom;
    double T2, v2;
    tc.step(u_nom + du, T2, v2);
    const double S = scale * (tc.q(tc.x[0], tc.x[1]) + 0.5 * (1.0 - 1.0 / nu) * R * du * du + ubar * R * du +
                              0.5 * R * ubar * ubar) +
                     scale * w_phi * tc.q(T2, v2);
    h.S.push_back(S);
    h.du.push_back(du);
  }
  double m = h.S[0];
  for (double s : h.S) m = std::min(m, s);
  double sw = 0.0, swe = 0.0;
  for (int k = 0; k < K; ++k) {
    const double w = std::exp(-(h.S[static_cast<std::size_t>(k)] - m) / lambda);
    sw += w;
    swe += w * h.du[static_cast<std::size_t>(k)];
  }
  h.update = swe / sw;
  return h;
}

struct TinyVariant {
  const char* name;
  CostIntegration integ;
  ControlCostReference ref;
  double nu, lambda, w_phi, ubar;
  bool limits;
};

class MppiTiny : public ::testing::TestWithParam<TinyVariant> {};

TEST_P(MppiTiny, CostsWeightsAndUpdateMatchHandDerivation) {
  const TinyVariant v = GetParam();
  TinyCase tc;
  MppiSettings s;
  s.samples = 37;  // not a multiple of the block: padded lanes must not count
  s.horizon = 1;  // one control move: H = 2
  s.nu = v.nu;
  s.lambda = v.lambda;
  s.seed = 99;
  s.cost_integration = v.integ;
  s.control_cost = v.ref;
  const bool dev = v.ref == ControlCostReference::kDeviation;
  double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
  if (v.limits) {
    // A window of +-0.7 N m around u_eq: most samples (sigma >= 2.4 N m) are clamped.
    lo = tc.ref.u_eq[0] - 0.7;
    hi = tc.ref.u_eq[0] + 0.7;
    s.u_min = {lo};
    s.u_max = {hi};
  }
  const double scale = v.integ == CostIntegration::kDt ? tc.dt : 1.0;
  const HandResult h = hand(tc, s.samples, v.nu, v.lambda, v.ubar, dev, scale, v.w_phi, lo, hi, s.seed);
  const double u_nom_abs = dev ? tc.ref.u_eq[0] + v.ubar : v.ubar;
  const double expected_u = std::clamp(u_nom_abs + h.update, lo, hi);

  const auto refs = constant_reference(tc.ref, 2);
  ControlInput in;
  in.x = &tc.x;
  in.reference = refs;
  Eigen::MatrixXd nom0(1, 1);
  nom0 << v.ubar;

  MppiController fast(tc.model, tc.dt, s, tc.cost(v.w_phi));
  fast.set_nominal(nom0);
  const ControlOutput& of = fast.step(in);
  ASSERT_EQ(of.status, ControlStatus::kOk);
  const auto S = fast.last_costs();
  ASSERT_EQ(S.size(), h.S.size());
  for (std::size_t k = 0; k < S.size(); ++k)
    EXPECT_NEAR(S[k], h.S[k], 2e-5 * std::abs(h.S[k]) + 1e-5) << v.name << " k=" << k;
  EXPECT_NEAR(of.u[0], expected_u, 2e-4 * (1.0 + std::abs(h.update))) << v.name;

  MppiReferenceController refc(tc.model, tc.dt, s, tc.cost(v.w_phi));
  refc.set_nominal(nom0);
  const ControlOutput& orr = refc.step(in);
  for (std::size_t k = 0; k < S.size(); ++k) EXPECT_NEAR(refc.last_costs()[k], h.S[k], 1e-9 * std::abs(h.S[k])) << k;
  EXPECT_NEAR(orr.u[0], expected_u, 1e-9 * (1.0 + std::abs(expected_u))) << v.name;
  if (v.limits) {
    int clamped = 0;
    for (double d : h.du) clamped += std::abs(u_nom_abs + d - hi) < 1e-12 || std::abs(u_nom_abs + d - lo) < 1e-12;
    EXPECT_GT(clamped, 0);
    EXPECT_GE(of.u[0], lo);
    EXPECT_LE(of.u[0], hi);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Variants, MppiTiny,
    ::testing::Values(TinyVariant{"dt_dev", CostIntegration::kDt, ControlCostReference::kDeviation, 1.0, 1.0, 1.0, 0.0, false},
                      TinyVariant{"dt_dev_nu2", CostIntegration::kDt, ControlCostReference::kDeviation, 2.0, 1.0, 3.0, 0.5, false},
                      TinyVariant{"literal_dev", CostIntegration::kLiteral, ControlCostReference::kDeviation, 1.5, 50.0, 1.0, -0.3, false},
                      TinyVariant{"dt_abs", CostIntegration::kDt, ControlCostReference::kAbsolute, 1.0, 2.0, 1.0, 1.6, false},
                      TinyVariant{"dt_dev_clamped", CostIntegration::kDt, ControlCostReference::kDeviation, 1.0, 1.0, 1.0, 0.5, true},
                      TinyVariant{"dt_abs_clamped", CostIntegration::kDt, ControlCostReference::kAbsolute, 2.0, 1.0, 2.0, 1.6, true}),
    [](const auto& p) { return std::string(p.param.name); });

TEST(MppiWeights, HandValues) {
  // S = {3, 1, 2}, lambda = 1: w = {e^-2, 1, e^-1}; ESS = (1 + e^-1 + e^-2)^2 / (1 + e^-2 + e^-4).
  const std::vector<double> S = {3.0, 1.0, 2.0};
  std::vector<double> w(3);
  const double ess = mppi_weights(S, 1.0, w);
  EXPECT_NEAR(w[0], std::exp(-2.0), 1e-15);
  EXPECT_DOUBLE_EQ(w[1], 1.0);
  EXPECT_NEAR(w[2], std::exp(-1.0), 1e-15);
  const double a = 1 + std::exp(-1.0) + std::exp(-2.0), b = 1 + std::exp(-2.0) + std::exp(-4.0);
  EXPECT_NEAR(ess, a * a / b, 1e-12);
  // Temperature 2 halves the exponents; an infinite cost gets weight 0.
  const std::vector<double> S2 = {1.0, 5.0, std::numeric_limits<double>::infinity()};
  EXPECT_NEAR(mppi_weights(S2, 2.0, w), (1 + std::exp(-2.0)) * (1 + std::exp(-2.0)) / (1 + std::exp(-4.0)), 1e-12);
  EXPECT_NEAR(w[1], std::exp(-2.0), 1e-15);
  EXPECT_EQ(w[2], 0.0);
  // Subtracting the minimum keeps huge costs finite: S = {1e6, 1e6 + 1}.
  const std::vector<double> S3 = {1e6, 1e6 + 1.0};
  mppi_weights(S3, 1.0, w);
  EXPECT_DOUBLE_EQ(w[0], 1.0);
  EXPECT_NEAR(w[1], std::exp(-1.0), 1e-9);
}

// ---------------------------------------------------------------------------------------------
// The paper's six-span line, away from equilibrium.
struct PaperCase {
  LineModel model{LineParams::paper(6)};
  double dt = 0.01;
  ReferencePoint ref;
  Eigen::VectorXd x;
  PaperCase() {
    ref = eq_point(model, test::paper_tensions(), 0.01);
    x = Eigen::VectorXd(12);
    x.head(6) = ref.T;
    x.tail(6) = ref.v;
    x[2] += 3.0;   // T_3 3 N high
    x[7] -= 2e-4;  // v_2 slow
  }
  CostSpec cost(bool l1 = false) const {
    const Eigen::VectorXd q = bryson_q(6, 30.0, 3e5, 0.01, 1.0);
    return l1 ? CostSpec::quadratic_l1(q, q[0]) : CostSpec::quadratic(q);
  }
};

struct CompareVariant {
  const char* name;
  CostIntegration integ;
  ControlCostReference ref;
  double nu, target_ess;
  int iterations;
  bool limits, l1;
  FillRule fill;
  NormalTransform normals = NormalTransform::kBoxMuller;
  int substeps = 1;  ///< prediction model sub-steps (include/r2r/prediction.hpp)
};

class MppiFastVsReference : public ::testing::TestWithParam<CompareVariant> {};

TEST_P(MppiFastVsReference, SameNoiseSameResult) {
  const CompareVariant v = GetParam();
  PaperCase pc;
  MppiSettings s;
  s.samples = 700;
  s.horizon = 5;  // H = 6
  s.nu = v.nu;
  s.seed = 5;
  s.iterations = v.iterations;
  s.target_ess = v.target_ess;
  s.cost_integration = v.integ;
  s.control_cost = v.ref;
  s.fill = v.fill;
  s.normals = v.normals;
  s.model_substeps = v.substeps;
  if (v.limits) {
    s.u_min = {-5.0};
    s.u_max = {5.0};
  }
  if (v.integ == CostIntegration::kLiteral) s.lambda = 200.0;  // keep the weights non-degenerate
  // A constant window, and one that moves inside the horizon: span 3's set-point steps from 20 N
  // to 28 N at the fourth point while the unwind speed ramps (each point its own equilibrium).
  for (const bool moving : {false, true}) {
  MppiController fast(pc.model, pc.dt, s, pc.cost(v.l1));
  MppiReferenceController oracle(pc.model, pc.dt, s, pc.cost(v.l1));
  std::vector<ReferencePoint> refs = constant_reference(pc.ref, mppi_steps(s));
  if (moving)
    for (int i = 0; i < mppi_steps(s); ++i) {
      Eigen::VectorXd t = test::paper_tensions();
      if (i >= 3) t[2] = 28.0;
      refs[static_cast<std::size_t>(i)] = eq_point(pc.model, t, 0.01 + 0.002 * i, 0.01 * i);
    }
  ControlInput in;
  in.x = &pc.x;
  in.reference = refs;
  SCOPED_TRACE(moving ? "moving reference" : "constant reference");
  for (int step = 0; step < 3; ++step) {
    // Both start each step from the oracle's nominal, so every step compares the same problem
    // (otherwise the float error of one update, ~1e-4 N m, feeds the next step's costs).
    fast.set_nominal(oracle.nominal());
    const Eigen::VectorXd uf = fast.step(in).u;
    const Eigen::VectorXd ur = oracle.step(in).u;
    ASSERT_EQ(fast.last_diagnostics().status, ControlStatus::kOk);
    const auto Sf = fast.last_costs();
    const auto& Sr = oracle.last_costs();
    for (std::size_t k = 0; k < Sf.size(); ++k)
      ASSERT_NEAR(Sf[k], Sr[k], 1e-4 * std::abs(Sr[k]) + 1e-4) << v.name << " step " << step << " k " << k;
    for (int r = 0; r < 6; ++r) EXPECT_NEAR(uf[r], ur[r], 2e-3 * (1.0 + std::abs(ur[r]))) << v.name << " step " << step << " r " << r;
    EXPECT_NEAR(fast.last_diagnostics().ess, oracle.last_diagnostics().ess, 1e-3 * oracle.last_diagnostics().ess + 1e-3);
    EXPECT_NEAR(fast.last_diagnostics().min_cost, oracle.last_diagnostics().min_cost,
                1e-4 * std::abs(oracle.last_diagnostics().min_cost));
    if (v.target_ess > 0.0) {
      EXPECT_NEAR(fast.last_diagnostics().ess, v.target_ess, 0.02 * v.target_ess);
    }
    if (v.limits) {
      EXPECT_LE(uf.cwiseAbs().maxCoeff(), 5.0 + 1e-12);
    }
    EXPECT_LT((fast.nominal() - oracle.nominal()).cwiseAbs().maxCoeff(), 5e-3);
  }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Variants, MppiFastVsReference,
    ::testing::Values(
        CompareVariant{"paper_defaults", CostIntegration::kDt, ControlCostReference::kDeviation, 1.0, 0.0, 1, false, false, FillRule::kRepeatLast},
        // Three Euler sub-steps per period in the rollout model (fused path: its pass, then two
        // dynamics-only sub-steps; generic path: three) against the oracle's sub-stepped model.
        CompareVariant{"model_substeps_3", CostIntegration::kDt, ControlCostReference::kDeviation, 1.0, 0.0, 2, false, true,
                       FillRule::kRepeatLast, NormalTransform::kBoxMuller, 3},
        CompareVariant{"l1_nu2_iter2", CostIntegration::kDt, ControlCostReference::kDeviation, 2.0, 0.0, 2, false, true, FillRule::kEquilibrium},
        CompareVariant{"target_ess", CostIntegration::kDt, ControlCostReference::kDeviation, 1.0, 60.0, 1, false, false, FillRule::kRepeatLast},
        CompareVariant{"limits_absolute", CostIntegration::kDt, ControlCostReference::kAbsolute, 1.0, 0.0, 1, true, false, FillRule::kZero},
        CompareVariant{"literal", CostIntegration::kLiteral, ControlCostReference::kDeviation, 1.0, 0.0, 1, false, false, FillRule::kZero},
        // The icdf16 normals (8 rows per Philox call): the fused path, the ESS path's regeneration
        // (target_ess) and the clamp, each against the oracle's exact quantiles.
        CompareVariant{"icdf16", CostIntegration::kDt, ControlCostReference::kDeviation, 1.0, 0.0, 2, false, true, FillRule::kRepeatLast,
                       NormalTransform::kIcdf16},
        CompareVariant{"icdf16_target_ess", CostIntegration::kDt, ControlCostReference::kDeviation, 1.0, 60.0, 1, false, false,
                       FillRule::kRepeatLast, NormalTransform::kIcdf16},
        CompareVariant{"icdf16_limits", CostIntegration::kDt, ControlCostReference::kAbsolute, 1.0, 0.0, 1, true, false, FillRule::kZero,
                       NormalTransform::kIcdf16}),
    [](const auto& p) { return std::string(p.param.name); });

TEST(Mppi, BitwiseIdenticalForAnyThreadCount) {
  PaperCase pc;
  std::vector<std::vector<double>> outs;
  std::vector<std::vector<float>> costs;
  for (int threads : {1, 2, 3}) {
    for (double ess : {0.0, 100.0}) {
      MppiSettings s;
      s.samples = 3001;
      s.horizon = 8;  // H = 9
      s.threads = threads;
      s.normals = ess > 0.0 ? NormalTransform::kIcdf16 : NormalTransform::kBoxMuller;  // both streams
      s.iterations = 2;
      s.target_ess = ess;
      MppiController c(pc.model, pc.dt, s, pc.cost(true));
      const auto refs = constant_reference(pc.ref, 9);
      ControlInput in;
      in.x = &pc.x;
      in.reference = refs;
      std::vector<double> o;
      for (int step = 0; step < 4; ++step) {
        const ControlOutput& out = c.step(in);
        o.insert(o.end(), out.u.data(), out.u.data() + 6);
        o.push_back(c.last_diagnostics().ess);
      }
      outs.push_back(o);
      costs.emplace_back(c.last_costs().begin(), c.last_costs().end());
    }
  }
  for (std::size_t i = 2; i < outs.size(); ++i) {
    ASSERT_EQ(outs[i].size(), outs[i % 2].size());
    EXPECT_EQ(0, std::memcmp(outs[i].data(), outs[i % 2].data(), outs[i].size() * sizeof(double))) << "config " << i;
    EXPECT_EQ(0, std::memcmp(costs[i].data(), costs[i % 2].data(), costs[i].size() * sizeof(float))) << "config " << i;
  }
}

TEST(Mppi, SeedAndStepChangeTheNoise) {
  PaperCase pc;
  MppiSettings s;
  s.samples = 256;
  s.horizon = 3;  // H = 4
  const auto refs = constant_reference(pc.ref, 4);
  ControlInput in;
  in.x = &pc.x;
  in.reference = refs;
  MppiController a(pc.model, pc.dt, s, pc.cost());
  s.seed = 2;
  MppiController b(pc.model, pc.dt, s, pc.cost());
  const Eigen::VectorXd ua = a.step(in).u, ub = b.step(in).u;
  EXPECT_GT((ua - ub).cwiseAbs().maxCoeff(), 1e-6);
  // reset() restarts the stream: the first step repeats exactly.
  a.reset();
  EXPECT_EQ(a.step(in).u, ua);
}

TEST(Mppi, InvalidStateGivesSafeFiniteControl) {
  PaperCase pc;
  MppiSettings s;
  s.samples = 128;
  s.horizon = 3;  // H = 4
  MppiController c(pc.model, pc.dt, s, pc.cost());
  const auto refs = constant_reference(pc.ref, 4);
  ControlInput in;
  in.reference = refs;
  Eigen::VectorXd bad = pc.x;
  bad[3] = std::numeric_limits<double>::quiet_NaN();
  in.x = &bad;
  // No good step yet: the equilibrium torque of reference[0].
  const ControlOutput& o1 = c.step(in);
  EXPECT_EQ(o1.status, ControlStatus::kInvalidState);
  EXPECT_EQ(c.last_diagnostics().status, ControlStatus::kInvalidState);
  EXPECT_TRUE(o1.u.allFinite());
  EXPECT_EQ(o1.u, pc.ref.u_eq);
  in.x = &pc.x;
  const Eigen::VectorXd good = c.step(in).u;
  EXPECT_EQ(c.last_diagnostics().status, ControlStatus::kOk);
  // After a good step: the last good control, for NaN, inf and out-of-range states.
  for (double badval : {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::quiet_NaN(), 1e9}) {
    bad = pc.x;
    bad[0] = badval;  // 1e9 N >= E A = 2400 N: out of range
    in.x = &bad;
    const ControlOutput& o = c.step(in);
    EXPECT_EQ(o.status, ControlStatus::kInvalidState) << badval;
    EXPECT_EQ(o.u, good) << badval;
  }
  in.x = nullptr;
  EXPECT_EQ(c.step(in).status, ControlStatus::kInvalidState);
  in.x = &pc.x;
  in.reference = {};
  EXPECT_EQ(c.step(in).status, ControlStatus::kInvalidState);
  EXPECT_TRUE(c.step(in).u.allFinite());
}

TEST(Mppi, ShortReferenceIsPaddedWithItsLastPoint) {
  PaperCase pc;
  MppiSettings s;
  s.samples = 300;
  s.horizon = 4;  // H = 5
  // Two distinct points (span 3 steps by 6 N, v0 rises) given; the full window repeats the last.
  Eigen::VectorXd t2 = test::paper_tensions();
  t2[2] += 6.0;
  const ReferencePoint second = eq_point(pc.model, t2, 0.012, 0.01);
  const std::vector<ReferencePoint> two = {pc.ref, second};
  std::vector<ReferencePoint> full(5, second), first_padded(5, pc.ref);
  full[0] = pc.ref;
  first_padded[1] = second;  // padded with the first point instead
  ControlInput in;
  in.x = &pc.x;
  auto fast_u = [&](const std::vector<ReferencePoint>& r) {
    MppiController c(pc.model, pc.dt, s, pc.cost());
    in.reference = r;
    return Eigen::VectorXd(c.step(in).u);
  };
  auto oracle_u = [&](const std::vector<ReferencePoint>& r) {
    MppiReferenceController c(pc.model, pc.dt, s, pc.cost());
    in.reference = r;
    return Eigen::VectorXd(c.step(in).u);
  };
  EXPECT_EQ(fast_u(two), fast_u(full));
  EXPECT_EQ(oracle_u(two), oracle_u(full));
  // The padding rule matters here: repeating the first point (or stopping) changes the control.
  EXPECT_GT((fast_u(two) - fast_u(first_padded)).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_GT((oracle_u(two) - oracle_u(first_padded)).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Mppi, DiagnosticsAreConsistent) {
  PaperCase pc;
  MppiSettings s;
  s.samples = 2000;
  MppiController c(pc.model, pc.dt, s, pc.cost(true));
  const auto refs = constant_reference(pc.ref, 9);
  ControlInput in;
  in.x = &pc.x;
  in.reference = refs;
  const ControlOutput& o = c.step(in);
  const MppiDiagnostics& d = c.last_diagnostics();
  EXPECT_EQ(d.controls.rows(), 8);
  EXPECT_EQ(d.controls.cols(), 6);
  for (int r = 0; r < 6; ++r) EXPECT_EQ(d.controls(0, r), o.u[r]);
  EXPECT_GE(d.ess, 1.0);
  EXPECT_LE(d.ess, 2000.0);
  EXPECT_LE(d.min_cost, d.mean_cost);
  ASSERT_EQ(d.term_names.size(), 3u);
  EXPECT_EQ(d.term_names[0], "quadratic");
  EXPECT_EQ(d.term_names[1], "l1_tension");
  EXPECT_EQ(d.term_names[2], "control");
  double total = 0.0;
  for (double v : d.term_share) total += v;
  EXPECT_NEAR(total, 1.0, 1e-12);
  EXPECT_GT(d.term_share[0], 0.0);
  EXPECT_GT(d.time_rollout_s, 0.0);
  EXPECT_GT(d.time_sampling_s, 0.0);
  // One thread: the phases are sub-intervals of the step's wall time.
  EXPECT_GE(d.time_total_s, d.time_rollout_s + d.time_sampling_s);
  EXPECT_EQ(d.time_total_s, o.compute_time_s);
  EXPECT_EQ(d.temperature, 1.0);
  // Deviation mode with a constant reference: after shifting, the stored nominal is the plan
  // minus u_eq, moved one step (the last repeated).
  const Eigen::MatrixXd nom = c.nominal();
  for (int i = 0; i < 7; ++i)
    for (int r = 0; r < 6; ++r) EXPECT_NEAR(nom(i, r), d.controls(i + 1, r) - pc.ref.u_eq[r], 1e-9);
  for (int r = 0; r < 6; ++r) EXPECT_NEAR(nom(7, r), d.controls(7, r) - pc.ref.u_eq[r], 1e-9);
}

TEST(Mppi, DeviationNominalFollowsAReferenceChange) {
  // With the nominal stored as a deviation from u_eq, a new set-point moves the plan at once:
  // a zero-noise-effect check: nominal zero, the output is near the new u_eq, not the old.
  PaperCase pc;
  MppiSettings s;
  s.samples = 64;
  s.horizon = 2;  // H = 3
  s.exploration_std = {1e-6};  // no exploration: the update is ~0
  MppiController c(pc.model, pc.dt, s, pc.cost());
  Eigen::VectorXd t2 = test::paper_tensions();
  t2[2] = 44.0;
  const ReferencePoint r2 = eq_point(pc.model, t2, 0.01);
  const auto refs = constant_reference(r2, 3);
  ControlInput in;
  in.x = &pc.x;
  in.reference = refs;
  const ControlOutput& o = c.step(in);
  for (int r = 0; r < 6; ++r) EXPECT_NEAR(o.u[r], r2.u_eq[r], 1e-4);
}

TEST(Mppi, ConstructionValidatesSettings) {
  const LineModel m(LineParams::paper(2));
  const CostSpec cost = CostSpec::quadratic(Eigen::VectorXd::Ones(4));
  auto expect_error = [&](auto mutate, const std::string& field) {
    MppiSettings s;
    s.samples = 64;
    mutate(s);
    try {
      MppiController c(m, 0.01, s, cost);
      ADD_FAILURE() << "no error for " << field;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  expect_error([](MppiSettings& s) { s.samples = 0; }, "mppi.samples");
  expect_error([](MppiSettings& s) { s.horizon = 0; }, "mppi.horizon");
  expect_error([](MppiSettings& s) { s.lambda = 0.0; }, "mppi.lambda");
  expect_error([](MppiSettings& s) { s.nu = -1.0; }, "mppi.nu");
  expect_error([](MppiSettings& s) { s.threads = 0; }, "mppi.threads");
  expect_error([](MppiSettings& s) { s.iterations = 0; }, "mppi.iterations");
  expect_error([](MppiSettings& s) { s.target_ess = 1000.0; }, "mppi.target_ess");
  expect_error([](MppiSettings& s) { s.u_min = {1.0}; s.u_max = {0.0}; }, "mppi.u_max");
  expect_error([](MppiSettings& s) { s.u_min = {1.0}; }, "mppi.u_max");
  expect_error([](MppiSettings& s) { s.u_min = {1, 2, 3}; s.u_max = {4, 5, 6}; }, "mppi.u_min");
  expect_error([](MppiSettings& s) { s.exploration_std = {0.0}; }, "mppi.exploration_std");
  EXPECT_THROW(MppiController(m, 0.0, MppiSettings{}, cost), ConfigError);
  CostSpec bad = cost;
  bad.stage[0].weight = -1.0;
  EXPECT_THROW(MppiController(m, 0.01, MppiSettings{}, bad), ConfigError);
}

// A user-defined term that counts its calls: one per block per time step, never per sample.
class CountingTerm final : public CostTerm {
 public:
  std::string name() const override { return "counting"; }
  void evaluate(const CostBatch& b, float* out) const override {
    calls.fetch_add(1);
    for (int s = 0; s < b.count; ++s) out[s] = b.T(0)[s];  // cost = T_1
  }
  mutable std::atomic<int> calls{0};
};

TEST(Mppi, UserTermsAreCalledOncePerBlockAndTimeStep) {
  PaperCase pc;
  auto term = std::make_shared<CountingTerm>();
  CostSpec cost = pc.cost();
  cost.add(term, 0.5);
  MppiSettings s;
  s.samples = 1000;
  s.horizon = 8;  // H = 9
  s.threads = 2;
  MppiController c(pc.model, pc.dt, s, cost);
  const auto refs = constant_reference(pc.ref, 9);
  ControlInput in;
  in.x = &pc.x;
  in.reference = refs;
  c.step(in);
  const int block = mppi_detail::choose_block_size(6, 9, 1000);
  const int blocks = (1000 + block - 1) / block;
  EXPECT_EQ(term->calls.load(), blocks * 9);  // H - 1 stages + phi (the stage cost at x_H)
  EXPECT_EQ(c.last_diagnostics().term_names[1], "counting");
  EXPECT_GT(c.last_diagnostics().term_share[1], 0.0);
}

TEST(Mppi, REquation8OnThePaperLine) {
  // R = lambda (R_r / (J b))^2 = (0.04 / (0.95 * 0.01))^2 = 17.7285 for lambda = 1.
  PaperCase pc;
  MppiSettings s;
  s.samples = 16;
  MppiController c(pc.model, pc.dt, s, pc.cost());
  for (int r = 0; r < 6; ++r) EXPECT_NEAR(c.r_diag()[r], std::pow(0.04 / 0.0095, 2), 1e-9);
  EXPECT_NEAR(c.r_diag()[0], 17.73, 0.01);
}

}  // namespace
}  // namespace r2r
