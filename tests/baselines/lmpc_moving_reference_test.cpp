// The LMPC (dense and sparse paths) with references that move inside the horizon: plans against
// an independent prediction built by the test (tests/baselines/lmpc_oracle.hpp) for windows that
// cross a set-point step, an unwind-speed jump and a ramp; lmpc-l1 against Ipopt on a QP the test
// builds itself; which fallback plan a capped solve sends; and the closed loop with
// simulation.preview = true against a loop written here.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "lmpc_oracle.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/plant.hpp"
#include "r2r/simulation.hpp"
#ifdef R2R_HAVE_IPOPT
#include "qp/ipopt_qp.hpp"
#endif

namespace {

using r2r::LmpcController;
using r2r::LmpcSettings;
using r2r::ReferencePoint;

std::vector<ReferencePoint> window(const r2r::Scenario& sc, double t, int count) {
  const r2r::Reference ref = sc.reference();
  std::vector<ReferencePoint> pts;
  for (int k = 0; k < count; ++k) pts.push_back(ref.at(t + k * sc.dt));
  return pts;
}

r2r::Scenario ramp_scenario() {
  r2r::Scenario sc = r2r::paper_speed_up();
  sc.name = "ramp";
  sc.v0 = r2r::Schedule::ramp(0.5, 0.55, 0.01, 0.06);
  return sc;
}

struct Window {
  const char* name;
  r2r::Scenario sc;
  double t0;   // first point of the window
  int points;  // points given (the controller reads H + 1; fewer are padded with the last)
};

std::vector<Window> windows(int H) {
  return {{"tension_step_inside", r2r::paper_tension_step(), 0.5 - 3 * 0.01, H + 1},
          {"tension_step_at_end", r2r::paper_tension_step(), 0.5 - H * 0.01, H + 1},
          {"speed_jump_inside", r2r::paper_speed_up(), 0.5 - 2 * 0.01, H + 1},
          {"ramp_inside", ramp_scenario(), 0.5 - 1 * 0.01, H + 1},
          {"ramp_short_window", ramp_scenario(), 0.5 - 1 * 0.01, H - 2}};
}

Eigen::VectorXd perturbed(const ReferencePoint& p) {
  Eigen::VectorXd x = p.x();
  x(1) += 0.7;
  x(4) -= 1.1;
  x(8) -= 1e-4;
  return x;
}

// Steps a fresh controller with settings s once on every window, on both QP paths, and hands
// check(controller, output, oracle prediction, window points, dense?) the result.
template <class Check>
void on_every_window(LmpcSettings s, Check&& check) {
  for (const auto solver : {r2r::LmpcSolver::kDense, r2r::LmpcSolver::kSparse}) {
    s.solver = solver;
    const bool dense = solver == r2r::LmpcSolver::kDense;
    for (const Window& w : windows(s.horizon)) {
      SCOPED_TRACE(std::string(w.name) + (dense ? " dense" : " sparse"));
      const r2r::LineModel model(w.sc.line);
      LmpcController c(model, w.sc.dt, s);
      const auto pts = window(w.sc, w.t0, w.points);
      const Eigen::VectorXd x = perturbed(pts[0]);
      const r2r::ControlOutput& out = c.step({w.t0, &x, pts});
      ASSERT_EQ(out.status, r2r::ControlStatus::kOk);
      const auto pred = r2r::test::lmpc_prediction(model, w.sc.dt, x, pts, s.horizon, c.q_diag(), c.r_diag(), s.terminal_weight);
      check(c, out, pred, pts, dense);
    }
  }
}

// Quadratic LMPC without torque limits: the plan is the unconstrained minimiser, which the
// oracle computes in closed form. A one-step shift of the reference anywhere in the horizon
// (input point, tracked point or bounds) moves the plan by N m here.
TEST(LmpcMovingReference, DenseAndSparsePlansEqualTheIndependentPrediction) {
  LmpcSettings s;
  s.horizon = 6;
  s.terminal_weight = 2.0;
  s.u_min.clear();
  s.u_max.clear();
  on_every_window(s, [&](const LmpcController& c, const r2r::ControlOutput& out, const r2r::test::LmpcPrediction& pred,
                         const std::vector<ReferencePoint>& pts, bool dense) {
    const Eigen::VectorXd z = pred.unconstrained();
    const double tol = dense ? 1e-7 : 1e-3;
    double moved = 0.0;  // how far the reference moves inside the window
    for (const auto& p : pts) moved = std::max({moved, (p.T - pts[0].T).cwiseAbs().maxCoeff(), 100.0 * std::abs(p.v0 - pts[0].v0)});
    EXPECT_GT(moved, 0.1) << "the window must move";
    for (int k = 0; k < s.horizon; ++k)
      for (int i = 0; i < 6; ++i)
        EXPECT_NEAR(c.diagnostics().plan(k, i), pred.u_eq(k * 6 + i) + z(k * 6 + i), tol * (1 + std::abs(z(k * 6 + i))))
            << "k " << k << " i " << i;
    const double J = pred.quadratic_cost(z);
    EXPECT_NEAR(out.cost, J, (dense ? 1e-8 : 1e-5) * J);
  });
}

// lmpc-l1 with the torque limits: both paths against Ipopt on the L1 QP the oracle builds (its
// own Gamma, free response, slack rows and bounds), and the slacks against |e| of the sent plan.
TEST(LmpcMovingReference, L1PlansEqualIpoptOnATestBuiltQp) {
#ifdef R2R_HAVE_IPOPT
  LmpcSettings s;
  s.variant = r2r::LmpcVariant::kL1;
  s.horizon = 5;
  s.terminal_weight = 1.5;
  s.l1_regularization = 1e-3;  // strictly convex enough for three solvers to agree closely
  s.u_min = {-8.0};
  s.u_max = {30.0};
  on_every_window(s, [&](const LmpcController& c, const r2r::ControlOutput&, const r2r::test::LmpcPrediction& pred,
                         const std::vector<ReferencePoint>&, bool) {
    const double q_l1 = 100.0 * c.q_diag()(0), eps = s.l1_regularization * c.q_diag().head(6).minCoeff();
    const auto ip = r2r::test::solve_with_ipopt(pred.l1_qp(q_l1, eps, -8.0, 30.0));
    ASSERT_TRUE(ip.solved);
    const Eigen::VectorXd du = pred.du_of(c.diagnostics().plan);
    const int nu = 6 * s.horizon;
    EXPECT_LT((du - ip.x.head(nu)).cwiseAbs().maxCoeff(), 5e-3);
    // The plan's cost, computed here from its own errors, is Ipopt's optimum (to its tolerance).
    EXPECT_LE(pred.l1_cost(du, q_l1, eps), pred.l1_cost(ip.x.head(nu), q_l1, eps) + 1e-6 * std::abs(ip.objective) + 1e-6);
    EXPECT_LE(c.diagnostics().plan.maxCoeff(), 30.0);
    EXPECT_GE(c.diagnostics().plan.minCoeff(), -8.0);
  });
#else
  GTEST_SKIP() << "Ipopt was not found at configure time (scripts/install-deps.sh installs it)";
#endif
}

// A capped solve sends the cheaper (by the plan cost, recomputed here by the oracle) of its
// projected iterate and the previous plan shifted by one step: closed loops across the tension
// step with preview windows, for both paths and both variants.
TEST(LmpcCapped, SendsTheCheaperOfIterateAndShiftedPlan) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  for (const auto variant : {r2r::LmpcVariant::kQuadratic, r2r::LmpcVariant::kL1})
    for (const auto solver : {r2r::LmpcSolver::kDense, r2r::LmpcSolver::kSparse}) {
      SCOPED_TRACE(std::string(variant == r2r::LmpcVariant::kL1 ? "l1" : "quadratic") +
                   (solver == r2r::LmpcSolver::kDense ? " dense" : " sparse"));
      LmpcSettings s;
      s.variant = variant;
      s.solver = solver;
      s.u_min = {-20.0};
      s.u_max = {20.0};
      s.qp.max_iter = 2;
      s.sparse_qp.max_iter = 3;
      LmpcController c(model, sc.dt, s);
      const double q_l1 = 100.0 * c.q_diag()(0), eps = s.l1_regularization * c.q_diag().head(6).minCoeff();
      Eigen::VectorXd x = sc.initial_state();
      Eigen::MatrixXd prev;
      int iterate = 0, shifted = 0;
      for (int k = 0; k < 40; ++k) {
        const double t = 0.45 + k * sc.dt;
        const auto pts = window(sc, t, c.horizon());
        const auto& out = c.step({t, &x, pts});
        ASSERT_TRUE(out.u.allFinite());
        const auto fb = c.diagnostics().fallback;
        if (fb != r2r::LmpcFallback::kNone && prev.size() > 0) {
          const auto pred = r2r::test::lmpc_prediction(model, sc.dt, x, pts, s.horizon, c.q_diag(), c.r_diag(), s.terminal_weight);
          auto cost = [&](const Eigen::VectorXd& du) {
            return variant == r2r::LmpcVariant::kL1 ? pred.l1_cost(du, q_l1, eps) : pred.quadratic_cost(du);
          };
          Eigen::MatrixXd shift(s.horizon, 6);
          for (int j = 0; j < s.horizon; ++j) shift.row(j) = prev.row(std::min(j + 1, s.horizon - 1));
          const double j_sent = cost(pred.du_of(c.diagnostics().plan)), j_shift = cost(pred.du_of(shift));
          EXPECT_LE(j_sent, j_shift + 1e-9 * std::abs(j_shift)) << "step " << k << ": a costlier plan was sent";
          EXPECT_NEAR(out.cost, j_sent, 1e-6 * std::abs(j_sent)) << "step " << k;
          if (fb == r2r::LmpcFallback::kShiftedPlan) {
            EXPECT_LT((c.diagnostics().plan - shift).cwiseAbs().maxCoeff(), 1e-9) << "step " << k;
            ++shifted;
          } else {
            ++iterate;
          }
        }
        prev = c.diagnostics().plan;
        x = model.step(x, out.u, pts[0].v0, sc.dt);
      }
      EXPECT_GE(iterate + shifted, 5) << "the cap must bind (iterate " << iterate << ", shifted " << shifted << ")";
      // Measured when written: the capped sparse lmpc-l1 prefers the shifted plan at every step
      // here, so a rule that picks the costlier candidate fails the first check above.
    }
}

// The closed-loop cost of the fallback rule: on the paper's tension step with the cap binding at
// most steps, the capped dense LMPC tracks nearly as well as the converged one (the projected
// iterate is close to the optimum) and far better than sending the costlier of the two plans,
// which costs an order of magnitude in IAE (issue 24: 7.4 -> 80).
TEST(LmpcCapped, CappedClosedLoopTracksLikeTheConvergedOne) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  auto iae = [&](int max_iter) {
    LmpcSettings s;
    s.variant = r2r::LmpcVariant::kL1;
    s.solver = r2r::LmpcSolver::kDense;
    if (max_iter > 0) s.qp.max_iter = max_iter;
    LmpcController c(model, sc.dt, s);
    const r2r::Trajectory tr = r2r::run_closed_loop(sc, c);
    double sum = 0.0;
    int capped = 0;
    for (int k = 0; k < tr.x.rows(); ++k) {
      capped += tr.status[static_cast<std::size_t>(k)] == r2r::ControlStatus::kMaxIterations;
      for (int i = 0; i < 6; ++i) sum += std::abs(tr.x(k, i) - tr.x_ref(k, i)) * sc.dt;
    }
    return std::pair{sum, capped};
  };
  const auto [converged, none] = iae(0);
  const auto [capped, n_capped] = iae(3);
  EXPECT_EQ(none, 0);
  EXPECT_GT(n_capped, 20);
  // Measured when written: IAE 2.67 converged, 7.37 capped (2.8x); the costlier-plan rule: ~80.
  EXPECT_LT(capped, 4.0 * converged);
}

// simulation.preview = true: the controller sees the schedule's future at every step. The
// expectation is a closed loop written here (its own plant, its own windows from Reference::at),
// and the physics: with preview the LMPC moves before the step at 0.5 s, without it it does not.
TEST(ClosedLoopPreview, FeedsTheSchedulesFutureAndActsBeforeTheStep) {
  r2r::Scenario sc = r2r::paper_tension_step();
  sc.duration = 0.7;
  sc.plant.noise = false;
  const r2r::LineModel model(sc.line);
  LmpcSettings s;
  s.horizon = 8;
  for (const bool preview : {true, false}) {
    SCOPED_TRACE(preview ? "preview" : "no preview");
    sc.preview = preview;
    LmpcController c(model, sc.dt, s), mine(model, sc.dt, s);
    const r2r::Trajectory tr = r2r::run_closed_loop(sc, c);
    r2r::Plant plant(sc.line, sc.plant);
    plant.reset(sc.initial_state());
    const r2r::Reference ref = sc.reference();
    Eigen::MatrixXd u(sc.steps(), 6);
    for (int k = 0; k < sc.steps(); ++k) {
      const double t = k * sc.dt;
      std::vector<ReferencePoint> w;
      for (int i = 0; i < mine.horizon(); ++i) {
        ReferencePoint p = ref.at((preview ? k + i : k) * sc.dt);
        p.t = (k + i) * sc.dt;
        w.push_back(p);
      }
      Eigen::VectorXd x = plant.measured();
      u.row(k) = mine.step({t, &x, w}).u.transpose();
      plant.advance(u.row(k).transpose(), ref.at(t).v0, sc.dt);
    }
    EXPECT_EQ(tr.u, u);
    // Before the step (t < 0.5 - H dt nothing is in view either way): the torques leave the
    // equilibrium only when the step is previewed.
    const Eigen::VectorXd ueq = ref.at(0.0).u_eq;
    const int k_before = static_cast<int>(std::lround(0.49 / sc.dt));
    const double early = (u.row(k_before).transpose() - ueq).cwiseAbs().maxCoeff();
    const double far = (u.row(static_cast<int>(std::lround(0.3 / sc.dt))).transpose() - ueq).cwiseAbs().maxCoeff();
    EXPECT_LT(far, 1e-6);
    if (preview)
      EXPECT_GT(early, 0.1);
    else
      EXPECT_LT(early, 1e-6);
  }
}

}  // namespace
