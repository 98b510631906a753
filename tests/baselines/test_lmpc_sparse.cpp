// The LMPC's sparse QP path against the dense (condensed) one: the same plans on the paper line and
// a generated heterogeneous line, for lmpc and lmpc-l1; kAuto's choice; the fallback at a cap.
#include <gtest/gtest.h>

#include <vector>

#include "r2r/error.hpp"
#include "r2r/line_generator.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/simulation.hpp"

namespace {

using r2r::LmpcController;
using r2r::LmpcSettings;

// Runs both paths side by side for `steps` steps on the noiseless model (the dense controller's
// torque drives the plant) and returns the largest torque difference over all plans.
double max_plan_difference(const r2r::Scenario& sc, r2r::LmpcVariant v, int steps, int* sparse_iters = nullptr) {
  const r2r::LineModel model(sc.line);
  LmpcSettings s;
  s.variant = v;
  s.u_min = {-20.0};
  s.u_max = {20.0};
  s.solver = r2r::LmpcSolver::kDense;
  LmpcController dense(model, sc.dt, s);
  s.solver = r2r::LmpcSolver::kSparse;
  LmpcController sparse(model, sc.dt, s);
  EXPECT_FALSE(dense.sparse());
  EXPECT_TRUE(sparse.sparse());
  const r2r::Reference ref = sc.reference();
  Eigen::VectorXd x = sc.initial_state();
  double worst = 0.0;
  for (int k = 0; k < steps; ++k) {
    const double t = sc.event_time + k * sc.dt;  // after the event: a transient
    std::vector<r2r::ReferencePoint> refs;
    for (int j = 0; j < dense.horizon(); ++j) refs.push_back(ref.at(t));
    const auto& od = dense.step({t, &x, refs});
    const Eigen::VectorXd u = od.u;
    const auto& os = sparse.step({t, &x, refs});
    EXPECT_EQ(os.status, r2r::ControlStatus::kOk) << k;
    EXPECT_EQ(od.status, r2r::ControlStatus::kOk) << k;
    worst = std::max(worst, (dense.diagnostics().plan - sparse.diagnostics().plan).cwiseAbs().maxCoeff());
    if (sparse_iters) *sparse_iters = std::max(*sparse_iters, sparse.diagnostics().qp_iterations);
    x = model.step(x, u, refs[0].v0, sc.dt);
  }
  return worst;
}

// Quadratic: plans agree to 1e-3 N m. lmpc-l1: the slack regularisation (1e-6 Q_11) leaves the L1
// QP nearly degenerate, so the plans of two exact methods agree to ~1e-2 N m (of tens of N m).
TEST(LmpcSparse, SamePlansAsDenseOnPaperLine) {
  EXPECT_LT(max_plan_difference(r2r::paper_tension_step(), r2r::LmpcVariant::kQuadratic, 30), 1e-3);
  EXPECT_LT(max_plan_difference(r2r::paper_speed_up(), r2r::LmpcVariant::kL1, 30), 2e-2);
}

TEST(LmpcSparse, SamePlansAsDenseOnGeneratedLine) {
  r2r::LineGeneratorSettings g;
  g.spans = 13;
  g.seed = 4;
  int iters = 0;
  EXPECT_LT(max_plan_difference(r2r::generate_line(g), r2r::LmpcVariant::kL1, 15, &iters), 2e-2);
  EXPECT_LE(iters, LmpcSettings{}.sparse_qp.max_iter);
  g.event = r2r::LineEvent::speed_ramp;
  EXPECT_LT(max_plan_difference(r2r::generate_line(g), r2r::LmpcVariant::kQuadratic, 15), 1e-3);
}

TEST(LmpcSparse, AutoPicksByLineSizeAndPaperLineStaysDense) {
  EXPECT_FALSE(LmpcController::auto_uses_sparse(r2r::LmpcVariant::kQuadratic, 6));
  EXPECT_FALSE(LmpcController::auto_uses_sparse(r2r::LmpcVariant::kL1, 6));
  EXPECT_TRUE(LmpcController::auto_uses_sparse(r2r::LmpcVariant::kL1, 100));
  EXPECT_TRUE(LmpcController::auto_uses_sparse(r2r::LmpcVariant::kQuadratic, 200));
  const r2r::LineModel model(r2r::LineParams::paper(100));
  LmpcSettings s;
  s.variant = r2r::LmpcVariant::kL1;
  const LmpcController c(model, 0.01, s);
  EXPECT_TRUE(c.sparse());
  EXPECT_THROW((void)c.solver(), std::logic_error);
}

// A sub-stepped prediction model couples spans beyond neighbours: auto keeps such a line on the
// dense path (found by r2r tune on 1 MN lines at 12+ spans, where auto picks 9 sub-steps), and an
// explicit sparse request is refused with the key and the remedy instead of a logic_error.
TEST(LmpcSparse, SubsteppedModelStaysDenseOrIsRefused) {
  const r2r::LineModel model(r2r::LineParams::paper(12));
  LmpcSettings s;
  s.variant = r2r::LmpcVariant::kL1;
  s.model_substeps = 3;
  const LmpcController c(model, 0.01, s);
  EXPECT_FALSE(c.sparse());
  s.model_substeps = 1;
  EXPECT_TRUE(LmpcController(model, 0.01, s).sparse());
  s.model_substeps = 3;
  s.solver = r2r::LmpcSolver::kSparse;
  try {
    (void)LmpcController(model, 0.01, s);
    FAIL() << "sparse with model_substeps = 3 was accepted";
  } catch (const r2r::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("lmpc.solver"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("model_substeps = 3"), std::string::npos) << e.what();
  }
}

// The sparse path's primal-dual warm start (the shifted previous solution) against cold starts in
// the same closed loop: the same plans to tolerance, fewer interior-point iterations (measured when
// written: lmpc-l1 230 vs 449 over 24 steps, lmpc 153 vs 170).
TEST(LmpcSparse, WarmStartGivesTheColdPlanInFewerIterations) {
  r2r::LineGeneratorSettings g;
  g.spans = 12;
  g.seed = 2;
  const r2r::Scenario sc = r2r::generate_line(g);
  const r2r::LineModel model(sc.line);
  for (const auto v : {r2r::LmpcVariant::kL1, r2r::LmpcVariant::kQuadratic}) {
    LmpcSettings s;
    s.variant = v;
    s.solver = r2r::LmpcSolver::kSparse;
    s.u_min = {-20.0};
    s.u_max = {20.0};
    LmpcController warm(model, sc.dt, s);
    s.warm_start = false;
    LmpcController cold(model, sc.dt, s);
    const r2r::Reference ref = sc.reference();
    Eigen::VectorXd x = sc.initial_state();
    long warm_iters = 0, cold_iters = 0;
    double worst = 0.0;
    for (int k = 0; k < 25; ++k) {
      const double t = sc.event_time + k * sc.dt;
      std::vector<r2r::ReferencePoint> refs(static_cast<std::size_t>(warm.horizon()), ref.at(t));
      const Eigen::VectorXd u = warm.step({t, &x, refs}).u;
      const auto& oc = cold.step({t, &x, refs});
      ASSERT_EQ(oc.status, r2r::ControlStatus::kOk) << k;
      ASSERT_EQ(warm.diagnostics().qp_status, r2r::qp::QpStatus::kSolved) << k;
      worst = std::max(worst, (warm.diagnostics().plan - cold.diagnostics().plan).cwiseAbs().maxCoeff());
      if (k > 0) {
        warm_iters += warm.diagnostics().qp_iterations;
        cold_iters += cold.diagnostics().qp_iterations;
      }
      x = model.step(x, u, refs[0].v0, sc.dt);
    }
    // Two exact solutions of the same QP (lmpc-l1 is nearly degenerate: see SamePlansAsDense*).
    EXPECT_LT(worst, v == r2r::LmpcVariant::kL1 ? 2e-2 : 1e-3);
    // lmpc-l1 (about 18 iterations per step cold): about half; lmpc (about 7 cold): fewer.
    EXPECT_LT(static_cast<double>(warm_iters), (v == r2r::LmpcVariant::kL1 ? 0.7 : 0.97) * static_cast<double>(cold_iters))
        << "warm " << warm_iters << " vs cold " << cold_iters;
  }
}

TEST(LmpcSparse, IterationCapUsesDefinedFallbackDeterministically) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  for (const auto solver : {r2r::LmpcSolver::kDense, r2r::LmpcSolver::kSparse}) {
    LmpcSettings s;
    s.variant = r2r::LmpcVariant::kL1;
    s.solver = solver;
    s.qp.max_iter = 3;
    s.sparse_qp.max_iter = 3;
    LmpcController a(model, sc.dt, s), b(model, sc.dt, s);
    const r2r::Trajectory ta = r2r::run_closed_loop(sc, a);
    const r2r::Trajectory tb = r2r::run_closed_loop(sc, b);
    EXPECT_EQ(ta.u, tb.u) << "capped runs are deterministic";
    EXPECT_TRUE(ta.u.allFinite());
    int capped = 0;
    for (const auto st : ta.status) capped += st == r2r::ControlStatus::kMaxIterations;
    EXPECT_GT(capped, 0);
    EXPECT_NE(a.diagnostics().fallback == r2r::LmpcFallback::kNone, a.diagnostics().qp_status != r2r::qp::QpStatus::kSolved);
    EXPECT_LE(ta.u.cwiseAbs().maxCoeff(), 50.0);
  }
}

}  // namespace
