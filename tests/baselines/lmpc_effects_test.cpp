// "lmpc+effects" (issue 19 item 3, LmpcSettings::effects, src/core/mpc/lmpc_effects.cpp): the drive's
// current-loop lag as extra linear states of the LMPC, checked against the plant's lag over one
// period and in the limit tau -> 0; the kind equal to lmpc / lmpc+drive bit for bit where no
// model effect is on; closed loops on real-drive-limits and real-rewind (finite, in-limit torques,
// every QP solved); and the lag state's gain on real-drive-limits against the plain LMPC.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "model/plant_effects.hpp"
#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/metrics.hpp"
#include "r2r/simulation.hpp"

namespace r2r {
namespace {

io::ScenarioFile load(const std::string& name) {
  return io::load_scenario(std::string(R2R_SOURCE_DIR) + "/scenarios/" + name);
}
io::ScenarioFile short_file(const std::string& name, int steps) {
  io::ScenarioFile f = load(name);
  f.scenario.duration = steps * f.scenario.dt;
  return f;
}

struct LagSetup {
  Scenario sc = paper_tension_step();
  LineModel model{sc.line};
  ReferencePoint ref = sc.reference().at(0.0);
  Eigen::VectorXd xe;
  std::vector<ReferencePoint> refs;
  LagSetup() {
    xe.resize(2 * model.n());
    xe << ref.T, ref.v;
    refs.assign(20, ref);
  }
  /// Linearised about ref after one step from x (the equilibrium if null).
  std::unique_ptr<LmpcController> controller(double tau, const Eigen::VectorXd* x = nullptr) const {
    LmpcSettings s;
    s.solver = LmpcSolver::kDense;
    if (tau > 0.0) s.effects.drive.lag = {tau};
    auto c = std::make_unique<LmpcController>(model, sc.dt, s);
    c->step({0.0, x ? x : &xe, refs});
    return c;
  }
};

// One period from the equilibrium state with the drive's torque u_a(0) != u_eq and a command u:
// the augmented model's prediction against EffectsPlant (Euler, one sub-step: the controller's
// model exactly, so only the linearisation could differ, and the torque enters linearly). The lag
// row by hand: u_a+ = u + (u_a - u) exp(-dt/tau).
TEST(LmpcEffects, LagModelMatchesThePlantOverOnePeriod) {
  const LagSetup k;
  const int n = k.model.n();
  const double tau = 0.02, dt = k.sc.dt, a = std::exp(-dt / tau);
  const auto c = k.controller(tau);
  const Eigen::MatrixXd& A = c->prediction_a();
  const Eigen::MatrixXd& B = c->prediction_b();
  ASSERT_EQ(A.rows(), 3 * n);
  ASSERT_EQ(B.rows(), 3 * n);
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(A(2 * n + i, 2 * n + i), a, 1e-15);
    EXPECT_NEAR(B(2 * n + i, i), 1.0 - a, 1e-15);
  }
  Eigen::VectorXd d0(n), du(n);
  for (int i = 0; i < n; ++i) {
    d0(i) = 3.0 - 1.1 * i;  // u_a(0) - u_eq [N m]
    du(i) = -2.0 + 0.7 * i;  // u - u_eq
  }
  LineEffects fx;
  fx.drive.lag = {tau};
  detail::EffectsPlant plant(k.model, fx, false, 1, false, 1);
  plant.reset(k.xe);
  plant.set_extended(k.xe, k.ref.u_eq + d0);
  plant.advance(k.ref.u_eq + du, k.ref.v0, dt, 0);
  Eigen::VectorXd z0 = Eigen::VectorXd::Zero(3 * n);
  z0.tail(n) = d0;
  const Eigen::VectorXd pred = A * z0 + B * du;
  for (int i = 0; i < n; ++i) {
    const double hand = du(i) + (d0(i) - du(i)) * a;
    EXPECT_NEAR(pred(2 * n + i), hand, 1e-12) << "lag state of roller " << i + 1;
    EXPECT_NEAR(plant.applied()(i) - k.ref.u_eq(i), hand, 1e-12) << "the plant's applied torque, roller " << i + 1;
  }
  const Eigen::VectorXd dx = plant.state() - k.xe;
  EXPECT_LT((pred.head(2 * n) - dx).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + dx.cwiseAbs().maxCoeff()));
  EXPECT_GT(dx.tail(n).cwiseAbs().maxCoeff(), 1e-6);  // the torque moved the speeds
  // Without the lag state (the plain model driven by u directly) the speeds would be off by the
  // lag's share a (u_a(0) - u).
  const auto plain = k.controller(0.0);
  const Eigen::VectorXd pred_plain = plain->prediction_b() * du;
  EXPECT_GT((pred_plain - dx).tail(n).cwiseAbs().maxCoeff(), 1e3 * (pred.head(2 * n) - dx).cwiseAbs().maxCoeff() + 1e-9);
}

// tau -> 0: a = w = 0, so the augmented model's 2N block equals the plain model's and the lag
// states feed nothing.
TEST(LmpcEffects, LagToZeroGivesThePlainModel) {
  const LagSetup k;
  const int n = k.model.n();
  Eigen::VectorXd x = k.xe;
  x[1] -= 8.0;  // span 2 slack by 8 N: the plan moves
  x[3] += 4.0;
  const auto fast = k.controller(1e-9, &x);
  const auto plain = k.controller(0.0, &x);
  ASSERT_EQ(fast->prediction_a().rows(), 3 * n);
  ASSERT_EQ(plain->prediction_a().rows(), 2 * n);
  EXPECT_EQ(Eigen::MatrixXd(fast->prediction_a().topLeftCorner(2 * n, 2 * n)), plain->prediction_a());
  EXPECT_EQ(Eigen::MatrixXd(fast->prediction_b().topRows(2 * n)), plain->prediction_b());
  EXPECT_EQ(fast->prediction_a().topRightCorner(2 * n, n).cwiseAbs().maxCoeff(), 0.0);
  // The same QP up to the summation order of the larger products: the same plan to round-off.
  const Eigen::MatrixXd& pf = fast->diagnostics().plan;
  const Eigen::MatrixXd& pp = plain->diagnostics().plan;
  ASSERT_EQ(pf.rows(), pp.rows());
  EXPECT_GT((pp.rowwise() - k.ref.u_eq.transpose()).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT((pf - pp).cwiseAbs().maxCoeff(), 1e-9 * (1.0 + pp.cwiseAbs().maxCoeff()));
}

TEST(LmpcEffects, SparsePathRefusesNamingTheOption) {
  const LagSetup k;
  LmpcSettings s;
  s.solver = LmpcSolver::kSparse;
  s.effects.drive.lag = {0.02};
  try {
    LmpcController c(k.model, k.sc.dt, s);
    FAIL() << "the sparse path must refuse the lag states";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("lmpc.effects"), std::string::npos) << e.what();
  }
}

// With no effect the LMPC models (no lag, no rewind roll), +effects is lmpc (paper) or lmpc+drive
// (rate limit and delay only) bit for bit.
TEST(LmpcEffects, NoModelEffectIsLmpcBitForBit) {
  const io::ScenarioFile paper = short_file("paper-tension-step.toml", 80);
  for (const char* base : {"lmpc", "lmpc-l1"}) {
    const Trajectory a = run_closed_loop(paper.scenario, *io::make_controller(base, paper));
    const Trajectory b = run_closed_loop(paper.scenario, *io::make_controller(std::string(base) + "+effects", paper));
    EXPECT_EQ(a.u, b.u) << base;
    EXPECT_EQ(a.x, b.x) << base;
  }
  const io::ScenarioFile drive = short_file("real-drive-rate-delay.toml", 80);
  const Trajectory c = run_closed_loop(drive.scenario, *io::make_controller("lmpc+drive", drive));
  const Trajectory d = run_closed_loop(drive.scenario, *io::make_controller("lmpc+effects", drive));
  EXPECT_EQ(c.u, d.u);
  EXPECT_EQ(c.x, d.x);
}

TEST(LmpcEffects, SettingsItBuilds) {
  const io::ScenarioFile f = short_file("real-drive-limits.toml", 5);
  auto c = io::make_controller("lmpc+effects", f);
  const auto* l = dynamic_cast<const LmpcController*>(c.get());
  ASSERT_NE(l, nullptr);
  EXPECT_TRUE(l->settings().effects_model_any());
  EXPECT_TRUE(l->settings().input_delay);
  EXPECT_FALSE(l->settings().rate_limit.empty());
  auto p = io::make_controller("lmpc", f);
  EXPECT_FALSE(dynamic_cast<const LmpcController*>(p.get())->settings().effects_model_any());
}

void expect_clean(const Trajectory& tr, const Controller& c, const std::string& what) {
  ASSERT_TRUE(tr.u.allFinite()) << what;
  ASSERT_TRUE(tr.x.allFinite()) << what;
  const TorqueBounds lim = c.torque_limits();
  ASSERT_FALSE(lim.hi.empty()) << what;
  for (Eigen::Index i = 0; i < tr.u.cols(); ++i) {
    const auto k = static_cast<std::size_t>(lim.hi.size() == 1 ? 0 : i);
    EXPECT_LE(tr.u.col(i).maxCoeff(), lim.hi[k]) << what << " roller " << i + 1;
    EXPECT_GE(tr.u.col(i).minCoeff(), lim.lo[k]) << what << " roller " << i + 1;
  }
  int not_ok = 0;
  for (const ControlStatus s : tr.status) not_ok += s == ControlStatus::kOk ? 0 : 1;
  EXPECT_EQ(not_ok, 0) << what << ": steps whose QP was not solved";
}

// The whole real-drive-limits run (3 s) and 5 s of real-rewind, both variants.
TEST(LmpcEffects, ClosedLoopsFiniteInLimitsEveryQpSolved) {
  const io::ScenarioFile drive = load("real-drive-limits.toml");
  const io::ScenarioFile rewind = short_file("real-rewind.toml", 500);
  for (const char* kind : {"lmpc+effects", "lmpc-l1+effects"})
    for (const io::ScenarioFile* f : {&drive, &rewind}) {
      auto c = io::make_controller(kind, *f);
      const Trajectory tr = run_closed_loop(f->scenario, *c);
      expect_clean(tr, *c, std::string(kind) + " on " + f->scenario.name);
    }
}

// On real-drive-limits the lag state must pay: lower mean IAE than the plain LMPC (which plans
// with none of the drive) and than lmpc+drive (rate limit and delay, no lag).
TEST(LmpcEffects, LagPaysOnRealDriveLimits) {
  const io::ScenarioFile drive = load("real-drive-limits.toml");
  double iae[3] = {};
  const char* kinds[3] = {"lmpc", "lmpc+drive", "lmpc+effects"};
  for (int j = 0; j < 3; ++j) {
    auto c = io::make_controller(kinds[j], drive);
    iae[j] = compute_metrics(run_closed_loop(drive.scenario, *c), drive.scenario).mean_iae;
  }
  std::printf("real-drive-limits mean IAE [N s]: lmpc %.4g, lmpc+drive %.4g, lmpc+effects %.4g\n", iae[0], iae[1], iae[2]);
  RecordProperty("iae_lmpc", std::to_string(iae[0]));
  RecordProperty("iae_lmpc_drive", std::to_string(iae[1]));
  RecordProperty("iae_lmpc_effects", std::to_string(iae[2]));
  EXPECT_LT(iae[2], iae[0]);
  EXPECT_LT(iae[2], iae[1]);
}

// The rewind model: the controller re-linearises as the measured radius grows, and the roll's
// equilibrium torque follows R (f v/R + R T_N): on 20 s of winding the IAE is below the plain
// LMPC's, which keeps the core radius.
TEST(LmpcEffects, RewindModelFollowsTheRadius) {
  const io::ScenarioFile f = short_file("real-rewind.toml", 2000);
  double iae[2] = {};
  const char* kinds[2] = {"lmpc", "lmpc+effects"};
  for (int j = 0; j < 2; ++j) {
    auto c = io::make_controller(kinds[j], f);
    iae[j] = compute_metrics(run_closed_loop(f.scenario, *c), f.scenario).mean_iae;
  }
  std::printf("real-rewind (20 s) mean IAE [N s]: lmpc %.4g, lmpc+effects %.4g\n", iae[0], iae[1]);
  EXPECT_LT(iae[1], iae[0]);
  // One step at a grown radius: the model's last roller has R and J(R).
  auto c = io::make_controller("lmpc+effects", f);
  auto* l = dynamic_cast<LmpcController*>(c.get());
  ASSERT_NE(l, nullptr);
  const Reference ref = f.scenario.reference();
  std::vector<ReferencePoint> refs;
  for (int k = 0; k < l->horizon(); ++k) refs.push_back(ref.at(k * f.scenario.dt));
  const int n = f.scenario.line.n();
  Eigen::VectorXd x(2 * n);
  x << refs[0].T, refs[0].v;
  ControlInput in{0.0, &x, refs, 0.06};
  l->step(in);
  const Eigen::MatrixXd B06 = l->prediction_b();
  in.rewind_radius = 0.08;
  l->step(in);
  EXPECT_TRUE(l->diagnostics().relinearized);
  const RewindSettings& rw = f.scenario.plant.effects.rewind;
  auto jr = [&](double r) {
    return rw.core_inertia + 0.5 * 3.14159265358979323846 * rw.density * rw.width * (std::pow(r, 4) - std::pow(rw.core_radius, 4));
  };
  const double dt = f.scenario.dt;
  EXPECT_NEAR(B06(2 * n - 1, n - 1), dt * 0.06 / jr(0.06), 1e-15);
  EXPECT_NEAR(l->prediction_b()(2 * n - 1, n - 1), dt * 0.08 / jr(0.08), 1e-15);
}

}  // namespace
}  // namespace r2r
