// Controllers that know the drive (LmpcSettings / MppiSettings rate_limit and input_delay): the
// MPPI sample clamp against a double-precision sequential clamp of the same noise, the LMPC's rate
// rows and delayed first move, closed-loop constraint satisfaction, finite torques, limit cases.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "mppi/sampling.hpp"
#include "mppi/weights.hpp"
#include "mppi/workspace.hpp"
#include "r2r/cost.hpp"
#include "r2r/error.hpp"
#include "r2r/estimator.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/simulation.hpp"

namespace {

using r2r::LmpcController;
using r2r::LmpcSettings;

// The largest |u_k - u_{k-1}| over a run's commands, u_{-1} = the reference's first equilibrium torque.
double max_rate_step(const r2r::Trajectory& tr, const Eigen::VectorXd& u_start) {
  double m = (tr.u.row(0).transpose() - u_start).cwiseAbs().maxCoeff();
  for (int k = 1; k < tr.steps(); ++k) m = std::max(m, (tr.u.row(k) - tr.u.row(k - 1)).cwiseAbs().maxCoeff());
  return m;
}

Eigen::VectorXd start_torque(const r2r::Scenario& sc) { return sc.reference().at(0.0).u_eq; }

// The reference point's state (T, v) with span 3's tension raised by dt3 [N].
Eigen::VectorXd state_off_reference(const r2r::ReferencePoint& ref, double dt3) {
  Eigen::VectorXd x(ref.T.size() + ref.v.size());
  x << ref.T, ref.v;
  x[2] += dt3;
  return x;
}

// The workspace of the sampling-level tests: the paper's uniform 6-roller line, K = 64, H = 6,
// +-50 N m, a quadratic Bryson cost and a nominal that differs per flat row.
struct SmallWorkspace {
  explicit SmallWorkspace(double target_ess = 0.0)
      : model(r2r::LineParams::paper(6)),
        ws(model, 0.01, settings(target_ess), r2r::CostSpec::quadratic(r2r::bryson_q(6, 30.0, 3e5, 0.01, 1.0))) {
    for (int j = 0; j < ws.nflat; ++j) ws.u_nominal[static_cast<std::size_t>(j)] = 1.0f + 0.3f * static_cast<float>(j % 7);
  }
  static r2r::MppiSettings settings(double target_ess) {
    r2r::MppiSettings s;
    s.samples = 64;
    s.horizon = 5;  // H = 6
    s.u_min = {-50.0};
    s.u_max = {50.0};
    s.target_ess = target_ess;
    return s;
  }
  r2r::LineModel model;
  r2r::mppi_detail::Workspace ws;
};

TEST(DriveAware, MppiSampleClampMatchesASequentialClampOfTheSameNoise) {
  SmallWorkspace sw;
  r2r::mppi_detail::Workspace& ws = sw.ws;
  const int n = ws.n, hm1 = ws.h - 1;
  const auto ub = static_cast<std::size_t>(ws.block);
  auto& w = ws.scratch[0];
  r2r::mppi_detail::sample_block(ws, w, 0, 0);
  std::vector<float> raw(w.perturbation.p, w.perturbation.p + static_cast<std::size_t>(hm1 * n) * ub);
  for (bool delay : {false, true}) {
    ws.drive_clamp = true;
    ws.settings.input_delay = delay;
    ws.rate_step.assign(static_cast<std::size_t>(n), 0.1f);  // 10 N m/s x 10 ms
    ws.rate_step[5] = r2r::mppi_detail::kInf;                 // roller 6 without a limit
    ws.u_start.assign(static_cast<std::size_t>(n), 1.2f);
    r2r::mppi_detail::sample_block(ws, w, 0, 0);
    int changed = 0;
    for (int l = 0; l < ws.valid_lanes(0); ++l)
      for (int r = 0; r < n; ++r) {
        double prev = 1.2;
        for (int i = 0; i < hm1; ++i) {
          const std::size_t j = static_cast<std::size_t>(i * n + r);
          const double un = ws.u_nominal[j];
          const double u_raw = un + raw[j * ub + static_cast<std::size_t>(l)];
          const double d = r == 5 ? INFINITY : 0.1;
          const double want = delay && i == 0 ? 1.2 : std::clamp(u_raw, prev - d, prev + d);
          const double got = un + w.perturbation[j * ub + static_cast<std::size_t>(l)];
          ASSERT_TRUE(std::isfinite(got));
          ASSERT_NEAR(got, want, 2e-5) << "lane " << l << " roller " << r << " step " << i;
          if (std::abs(want - u_raw) > 1e-3) ++changed;
          if (r == 5 && !(delay && i == 0)) {
            ASSERT_EQ(w.perturbation[j * ub + static_cast<std::size_t>(l)], raw[j * ub + static_cast<std::size_t>(l)]);
          }
          prev = got;
        }
      }
    EXPECT_GT(changed, 100);  // the clamp binds on most lanes (sigma ~ 1 N m >> 0.1 N m)
  }
}

// The ESS path's second pass (target_ess) sums w du over the same drive-clamped perturbations the
// rollouts used, not over the raw noise: its weighted sums equal a direct sum over sample_block's
// clamped output with the weights it computed.
TEST(DriveAware, MppiEssPassSumsTheClampedPerturbations) {
  SmallWorkspace sw(20.0);
  r2r::mppi_detail::Workspace& ws = sw.ws;
  const int n = ws.n, nflat = ws.nflat;
  const auto ub = static_cast<std::size_t>(ws.block);
  ws.drive_clamp = true;
  ws.rate_step.assign(static_cast<std::size_t>(n), 0.1f);
  ws.u_start.assign(static_cast<std::size_t>(n), 1.2f);
  for (int l = 0; l < ws.block; ++l) ws.costs.p[l] = 10.0f + 0.25f * static_cast<float>((l * 37) % 64);
  auto& w = ws.scratch[0];
  r2r::mppi_detail::sample_block(ws, w, 0, 0);
  const std::vector<float> clamped(w.perturbation.p, w.perturbation.p + static_cast<std::size_t>(nflat) * ub);
  const r2r::mppi_detail::CostSummary summary = r2r::mppi_detail::summarize_costs(ws);
  r2r::mppi_detail::reweight_block(ws, w, 0, 0, summary, 2.0);
  const double* sums = ws.sums(0);
  for (int j = 0; j < nflat; ++j) {
    double direct = 0.0;
    for (int l = 0; l < ws.valid_lanes(0); ++l)
      direct += static_cast<double>(w.weight.p[l]) * clamped[static_cast<std::size_t>(j) * ub + static_cast<std::size_t>(l)];
    ASSERT_NEAR(sums[j], direct, 1e-5 * (1.0 + std::abs(direct))) << "flat row " << j;
  }
}

TEST(DriveAware, MppiClosedLoopKeepsTheRateLimitAndTheDelayedFirstMove) {
  r2r::Scenario sc = r2r::paper_tension_step();
  sc.duration = 0.8;
  const r2r::LineModel model(sc.line);
  const Eigen::VectorXd q = r2r::bryson_q(6, 30.0, 3e5, 0.01, 1.0);
  r2r::MppiSettings s;
  s.samples = 256;
  s.u_min = {-50.0};
  s.u_max = {50.0};
  s.rate_limit = {10.0};
  r2r::MppiController c(model, sc.dt, s, r2r::CostSpec::quadratic(q));
  const r2r::Trajectory tr = r2r::run_closed_loop(sc, c);
  ASSERT_TRUE(tr.u.allFinite());
  EXPECT_LE(max_rate_step(tr, start_torque(sc)), 0.1 + 1e-9);
  r2r::MppiSettings free = s;
  free.rate_limit.clear();
  r2r::MppiController cf(model, sc.dt, free, r2r::CostSpec::quadratic(q));
  EXPECT_GT(max_rate_step(r2r::run_closed_loop(sc, cf), start_torque(sc)), 0.5);  // the limit binds
  // Delay: each step's plan starts with the torque emitted one step before.
  s.input_delay = true;
  r2r::MppiController cd(model, sc.dt, s, r2r::CostSpec::quadratic(q));
  cd.reset();
  const auto ref = sc.reference().at(0.0);
  std::vector<r2r::ReferencePoint> refs(static_cast<std::size_t>(cd.horizon()), ref);
  Eigen::VectorXd x = state_off_reference(ref, 3.0);
  Eigen::VectorXd prev = ref.u_eq;
  for (int k = 0; k < 5; ++k) {
    const r2r::ControlOutput& o = cd.step({0.01 * k, &x, refs});
    ASSERT_TRUE(o.u.allFinite());
    const Eigen::MatrixXd plan = cd.last_diagnostics().controls;
    EXPECT_LT((plan.row(0).transpose() - prev).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((o.u - plan.row(1).transpose()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LE((o.u - prev).cwiseAbs().maxCoeff(), 0.1 + 1e-9);
    prev = o.u;
  }
  r2r::MppiSettings bad = s;
  bad.horizon = 1;  // input_delay needs 2 moves
  EXPECT_THROW({ r2r::MppiController b(model, sc.dt, bad, r2r::CostSpec::quadratic(q)); }, r2r::ConfigError);
  bad = s;
  bad.rate_limit = {0.0};
  EXPECT_THROW({ r2r::MppiController b(model, sc.dt, bad, r2r::CostSpec::quadratic(q)); }, r2r::ConfigError);
  EXPECT_THROW({ r2r::MppiReferenceController b(model, sc.dt, s, r2r::CostSpec::quadratic(q)); }, r2r::ConfigError);
}

TEST(DriveAware, LmpcRateRowsHoldInClosedLoopAndAHugeLimitIsTheFreeLmpc) {
  r2r::Scenario sc = r2r::paper_tension_step();
  sc.duration = 1.0;
  const r2r::LineModel model(sc.line);
  for (auto variant : {r2r::LmpcVariant::kQuadratic, r2r::LmpcVariant::kL1}) {
    LmpcSettings s;
    s.variant = variant;
    s.solver = r2r::LmpcSolver::kDense;
    LmpcSettings lim = s;
    lim.rate_limit = {10.0};
    LmpcSettings huge = s;
    huge.rate_limit = {1e9};
    LmpcController c_free(model, sc.dt, s), c_lim(model, sc.dt, lim), c_huge(model, sc.dt, huge);
    const r2r::Trajectory tf = r2r::run_closed_loop(sc, c_free);
    const r2r::Trajectory tl = r2r::run_closed_loop(sc, c_lim);
    const r2r::Trajectory th = r2r::run_closed_loop(sc, c_huge);
    ASSERT_TRUE(tl.u.allFinite());
    EXPECT_LE(max_rate_step(tl, start_torque(sc)), 0.1 + 1e-9);
    EXPECT_GT(max_rate_step(tf, start_torque(sc)), 0.5);                // it binds
    EXPECT_LT((tf.u - th.u).cwiseAbs().maxCoeff(), 1e-6);               // limit case
    for (auto st : tl.status) EXPECT_EQ(st, r2r::ControlStatus::kOk);  // the QP stays feasible
  }
}

// Hand case: a rate limit of ~0 pins the whole plan to the start torque; the delayed first move is
// the last command (lb = ub) and the controller emits move 1.
TEST(DriveAware, LmpcTinyRateLimitAndDelayedFirstMoveByHand) {
  r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  const auto ref = sc.reference().at(0.0);
  Eigen::VectorXd x = state_off_reference(ref, 3.0);
  LmpcSettings s;
  s.variant = r2r::LmpcVariant::kL1;
  s.rate_limit = {1e-9};
  LmpcController c(model, sc.dt, s);
  std::vector<r2r::ReferencePoint> refs(static_cast<std::size_t>(c.horizon()), ref);
  const r2r::ControlOutput& o = c.step({0.0, &x, refs});
  for (int k = 0; k < s.horizon; ++k)
    EXPECT_LT((c.diagnostics().plan.row(k).transpose() - ref.u_eq).cwiseAbs().maxCoeff(), 1e-7 * (k + 1));
  EXPECT_LT((o.u - ref.u_eq).cwiseAbs().maxCoeff(), 1e-8);
  LmpcSettings d;
  d.input_delay = true;
  d.rate_limit = {10.0};
  LmpcController cd(model, sc.dt, d);
  Eigen::VectorXd prev = ref.u_eq;
  for (int k = 0; k < 5; ++k) {
    const r2r::ControlOutput& od = cd.step({0.01 * k, &x, refs});
    ASSERT_EQ(od.status, r2r::ControlStatus::kOk);
    const Eigen::MatrixXd& plan = cd.diagnostics().plan;
    EXPECT_LT((plan.row(0).transpose() - prev).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((od.u - plan.row(1).transpose()).cwiseAbs().maxCoeff(), 1e-12);
    for (int j = 1; j < d.horizon; ++j) EXPECT_LE((plan.row(j) - plan.row(j - 1)).cwiseAbs().maxCoeff(), 0.1 + 1e-7);
    prev = od.u;
  }
  // The sparse path refuses what it does not build; auto keeps the dense path.
  LmpcSettings sp = d;
  sp.solver = r2r::LmpcSolver::kSparse;
  EXPECT_THROW({ LmpcController b(model, sc.dt, sp); }, r2r::ConfigError);
  LmpcSettings bad;
  bad.rate_limit = {-1.0};
  EXPECT_THROW({ LmpcController b(model, sc.dt, bad); }, r2r::ConfigError);
}

// A constant torque, for the estimator's time update.
class Constant final : public r2r::Controller {
 public:
  explicit Constant(Eigen::VectorXd u) { out_.u = std::move(u); }
  std::string name() const override { return "const"; }
  int n() const override { return static_cast<int>(out_.u.size()); }
  int horizon() const override { return 1; }
  void reset() override {}
  const r2r::ControlOutput& step(const r2r::ControlInput&) override { return out_; }

 private:
  r2r::ControlOutput out_;
};

// With input_delay the filter's first time update uses the drive's history (the equilibrium
// torque), not the command just emitted; without it, the command.
TEST(DriveAware, DelayAwareEstimatorPredictsWithThePreviousCommand) {
  r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  const auto ref = sc.reference().at(0.0);
  Eigen::VectorXd y = state_off_reference(ref, 1.0);
  const Eigen::VectorXd cmd = ref.u_eq.array() + 2.0;
  std::vector<r2r::ReferencePoint> refs(1, ref);
  for (bool delay : {false, true}) {
    r2r::EstimatorSettings es;
    es.input_delay = delay;
    r2r::EstimatingController ec(std::make_unique<Constant>(cmd), model, sc.dt, ref, es);
    ec.reset();
    (void)ec.step({0.0, &y, refs});
    const Eigen::VectorXd want = model.step(y, delay ? ref.u_eq : cmd, ref.v0, sc.dt);
    EXPECT_LT((ec.filter()->x_hat() - want).cwiseAbs().maxCoeff(), 1e-9) << "delay " << delay;
  }
}

}  // namespace
