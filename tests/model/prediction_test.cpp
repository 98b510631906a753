// The prediction model (include/r2r/prediction.hpp): the sub-stepped period map and its
// derivatives, the stability/accuracy check against a hand-derived 1-span line, auto's choice, and
// that every shipped scenario keeps the paper's one Euler step per period.
#include <gtest/gtest.h>

#include "with_flags.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <complex>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <unistd.h>

#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/prediction_config.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/prediction.hpp"
#include "r2r/simulation.hpp"

namespace {

using r2r::LineModel;
using r2r::LineParams;

// A stiff 3-span line (E A = 1 MN, short spans, light rolls): one Euler step per 10 ms period is
// unstable there (its fastest mode times dt is ~1.9) while the line itself is stable.
LineParams stiff(int n = 3) {
  LineParams p = LineParams::paper(n);
  for (int i = 0; i < n; ++i) {
    p.E[static_cast<std::size_t>(i)] = 1e6 / p.A[static_cast<std::size_t>(i)];
    p.L[static_cast<std::size_t>(i)] = 0.5;
    p.J[static_cast<std::size_t>(i)] = 0.3;
  }
  return p;
}

Eigen::VectorXd eq_state(const LineModel& m, double T, double v0) {
  const r2r::Equilibrium e = m.equilibrium(Eigen::VectorXd::Constant(m.n(), T), v0);
  return e.x();
}

TEST(Prediction, OneSubStepIsTheModelsEulerStepBitForBit) {
  const LineModel m(LineParams::paper(6));
  Eigen::VectorXd x = eq_state(m, 30.0, 0.1);
  x[2] += 2.0;
  x[8] -= 1e-3;
  const Eigen::VectorXd u = Eigen::VectorXd::LinSpaced(6, 20.0, 26.0);
  Eigen::VectorXd xn, e;
  Eigen::MatrixXd A, B, A1, B1;
  r2r::predict_period(m, x, u, 0.1, 0.01, 1, xn, &A, &B, &e);
  m.jacobians(x, 0.1, 0.01, A1, B1);
  EXPECT_EQ(xn, m.step(x, u, 0.1, 0.01));
  EXPECT_EQ(A, A1);
  EXPECT_EQ(B, B1);
  EXPECT_DOUBLE_EQ(e[0], -m.ea()[0] / m.params().L[0] * 0.01);
  EXPECT_EQ(e.tail(11).cwiseAbs().maxCoeff(), 0.0);
}

// m sub-steps: the state is m model steps of dt/m; A, B, e match central differences.
TEST(Prediction, SubSteppedMapAndItsDerivatives) {
  const LineModel m(stiff());
  Eigen::VectorXd x = eq_state(m, 30.0, 0.1);
  x[1] += 1.5;
  x[4] += 2e-3;
  const Eigen::VectorXd u = Eigen::VectorXd::Constant(3, 1.0);
  const int sub = 7;
  Eigen::VectorXd xn, e;
  Eigen::MatrixXd A, B;
  r2r::predict_period(m, x, u, 0.1, 0.01, sub, xn, &A, &B, &e);
  Eigen::VectorXd y = x;
  for (int s = 0; s < sub; ++s) y = m.step(y, u, 0.1, 0.01 / sub);
  EXPECT_LT((xn - y).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + y.cwiseAbs().maxCoeff()));
  auto F = [&](const Eigen::VectorXd& xx, const Eigen::VectorXd& uu, double v0) {
    Eigen::VectorXd out;
    r2r::predict_period(m, xx, uu, v0, 0.01, sub, out);
    return out;
  };
  for (int j = 0; j < 6; ++j) {
    const double hx = j < 3 ? 1e-4 : 1e-7;
    Eigen::VectorXd xp = x, xm = x;
    xp[j] += hx;
    xm[j] -= hx;
    const Eigen::VectorXd col = (F(xp, u, 0.1) - F(xm, u, 0.1)) / (2 * hx);
    EXPECT_LT((col - A.col(j)).cwiseAbs().maxCoeff(), 1e-6 * (1.0 + A.col(j).cwiseAbs().maxCoeff())) << "A col " << j;
  }
  for (int j = 0; j < 3; ++j) {
    Eigen::VectorXd up = u, um = u;
    up[j] += 1e-3;
    um[j] -= 1e-3;
    const Eigen::VectorXd col = (F(x, up, 0.1) - F(x, um, 0.1)) / 2e-3;
    EXPECT_LT((col - B.col(j)).cwiseAbs().maxCoeff(), 1e-8 * (1.0 + B.col(j).cwiseAbs().maxCoeff())) << "B col " << j;
  }
  const Eigen::VectorXd de = (F(x, u, 0.1 + 1e-7) - F(x, u, 0.1 - 1e-7)) / 2e-7;
  EXPECT_LT((de - e).cwiseAbs().maxCoeff(), 1e-5 * (1.0 + e.cwiseAbs().maxCoeff()));
}

// One span, hand derivation: J_c = [[-v/L, (EA - T)/L], [-R^2/J, -f/J]] has the eigenvalues
// tr/2 +- sqrt(tr^2/4 - det); the period map's radius is max |1 + h lambda|^m.
TEST(Prediction, CheckMatchesTheHandEigenvaluesOfOneSpan) {
  const LineModel m(stiff(1));
  const Eigen::VectorXd x = eq_state(m, 30.0, 0.1);
  const LineParams& p = m.params();
  const double a = -x[1] / p.L[0], b = (m.ea()[0] - x[0]) / p.L[0], c = -p.R[0] * p.R[0] / p.J[0], d = -p.f[0] / p.J[0];
  const std::complex<double> tr = a + d, det = a * d - b * c;
  const std::complex<double> root = std::sqrt(tr * tr / 4.0 - det);
  const std::complex<double> l1 = tr / 2.0 + root, l2 = tr / 2.0 - root;
  for (int sub : {1, 4, 16}) {
    const r2r::PredictionCheck k = r2r::check_prediction(m, x, 0.1, 0.01, sub);
    const double h = 0.01 / sub;
    const double rho = std::max(std::pow(std::abs(1.0 + h * l1), sub), std::pow(std::abs(1.0 + h * l2), sub));
    EXPECT_NEAR(k.spectral_radius, rho, 1e-10 * rho) << sub;
    EXPECT_NEAR(k.fastest_mode, std::max(std::abs(l1), std::abs(l2)), 1e-9 * std::abs(l1));
    const double err = std::max(std::abs(std::pow(1.0 + h * l1, sub) - std::exp(l1 * 0.01)),
                                std::abs(std::pow(1.0 + h * l2, sub) - std::exp(l2 * 0.01)));
    EXPECT_NEAR(k.mode_error, err, 1e-10 + 1e-8 * err) << sub;
  }
  EXPECT_THROW(r2r::check_prediction(m, x, 0.1, 0.01, 0), r2r::ConfigError);
  EXPECT_THROW(r2r::check_prediction(m, x, 0.1, 0.01, r2r::kMaxModelSubsteps + 1), r2r::ConfigError);
}

TEST(Prediction, AutoKeepsThePaperLineAndSubStepsAStiffOne) {
  const LineModel paper(LineParams::paper(6));
  const r2r::PredictionCheck kp = r2r::choose_prediction_substeps(paper, eq_state(paper, 30.0, 0.01), 0.01, 0.01);
  EXPECT_EQ(kp.substeps, 1);
  EXPECT_LE(kp.spectral_radius, 1.0);
  const LineModel st(stiff());
  const Eigen::VectorXd x = eq_state(st, 30.0, 0.1);
  EXPECT_GT(r2r::check_prediction(st, x, 0.1, 0.01, 1).spectral_radius, 1.0);  // one Euler step: unstable
  const r2r::PredictionCheck k = r2r::choose_prediction_substeps(st, x, 0.1, 0.01);
  EXPECT_GT(k.substeps, 1);
  EXPECT_LE(k.spectral_radius, 1.0);
  EXPECT_LE(k.mode_error, r2r::kModeErrorTolerance);
  // The smallest such count: one fewer is unstable or inaccurate.
  const r2r::PredictionCheck less = r2r::check_prediction(st, x, 0.1, 0.01, k.substeps - 1);
  EXPECT_TRUE(less.spectral_radius > 1.0 || less.mode_error > r2r::kModeErrorTolerance);
}

// Above kDenseCheckSpans: Gershgorin's bound is at least the true fastest mode, and the power
// iteration's radius is the dense one's within a few per cent.
TEST(Prediction, LargeLinesUseBoundsThatHoldTheDenseValues) {
  const int n = r2r::kDenseCheckSpans + 1;
  const LineModel m(LineParams::paper(n));
  const Eigen::VectorXd x = eq_state(m, 30.0, 0.1);
  const r2r::PredictionCheck k = r2r::check_prediction(m, x, 0.1, 0.01, 1);
  Eigen::MatrixXd A, B;
  m.jacobians(x, 0.1, 1.0, A, B);  // I + J_c
  const Eigen::EigenSolver<Eigen::MatrixXd> ec(A - Eigen::MatrixXd::Identity(2 * n, 2 * n), false);
  double fastest = 0.0, rho = 0.0;
  for (const auto& lam : ec.eigenvalues()) {
    fastest = std::max(fastest, std::abs(lam));
    rho = std::max(rho, std::abs(1.0 + 0.01 * lam));
  }
  EXPECT_NEAR(k.spectral_radius, rho, 0.03);
  EXPECT_GE(k.fastest_mode, fastest * (1.0 - 1e-9));
}

// The LMPC on the stiff line: with the auto count it settles; with one Euler step per period its
// model is unstable and the io layer refuses it (below). Noise off, 1.5 s.
TEST(Prediction, LmpcWithSubStepsSettlesOnAStiffLine) {
  r2r::Scenario sc;
  sc.line = stiff();
  sc.tension = {r2r::Schedule(30.0), r2r::Schedule::step(0.3, 30.0, 36.0), r2r::Schedule(30.0)};
  sc.v0 = r2r::Schedule(0.1);
  sc.duration = 1.5;
  sc.event_time = 0.3;
  sc.plant.noise = false;
  sc.plant.integrator = r2r::Integrator::kRk4;
  sc.plant.substeps = 10;
  const LineModel m(sc.line);
  const auto x = sc.initial_state();
  const int sub = r2r::choose_prediction_substeps(m, x, 0.1, sc.dt).substeps;
  auto run = [&](int substeps) {
    r2r::LmpcSettings s;
    s.model_substeps = substeps;
    r2r::LmpcController c(m, sc.dt, s);
    const r2r::Trajectory tr = r2r::run_closed_loop(sc, c);
    const int last = tr.steps() - 1;
    return (tr.x.row(last).head(3) - tr.x_ref.row(last).head(3)).cwiseAbs().maxCoeff();
  };
  EXPECT_LT(run(sub), 0.5);       // settled within the band
  EXPECT_FALSE(run(1) < 0.5);     // one step per period: the unstable model does not (or diverges)
}

TEST(Prediction, EveryShippedScenarioKeepsOneEulerStepPerPeriod) {
  int seen = 0;
  for (const auto& e : std::filesystem::directory_iterator(std::string(R2R_SOURCE_DIR) + "/scenarios")) {
    if (e.path().extension() != ".toml") continue;
    const r2r::io::ScenarioFile f = r2r::io::load_scenario(e.path().string());
    const r2r::io::PredictionModelChoice c = r2r::io::prediction_model(f);
    EXPECT_EQ(c.substeps, 1) << e.path();
    EXPECT_TRUE(c.automatic);
    ++seen;
  }
  EXPECT_GE(seen, 10);
}

// The scenario key and the flag: an explicit count that is unstable on the line is refused with
// its numbers and the count auto would take; bad values name the key; +kf's filter follows.
TEST(Prediction, ScenarioKeyFlagAndRefusal) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("r2r_prediction_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string base =
      "[line]\nn = 3\nEA = 1.0e6\nL = 0.5\nJ = 0.3\n[simulation]\nduration = 0.2\nevent_time = 0.1\n"
      "[plant]\nintegrator = \"rk4\"\nsubsteps = 10\n[reference]\nv0 = 0.1\ntension = 30\n";
  auto write = [&](const std::string& name, const std::string& extra) {
    const std::string p = (dir / name).string();
    std::ofstream(p) << base << extra;
    return p;
  };
  auto error_of = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const r2r::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const r2r::io::ScenarioFile one = r2r::io::load_scenario(write("one.toml", "[controller]\nmodel_substeps = 1\n"));
  const std::string msg = error_of([&] { (void)r2r::io::make_controller("lmpc", one); });
  EXPECT_NE(msg.find("one.toml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("controller.model_substeps = 1"), std::string::npos) << msg;
  EXPECT_NE(msg.find("unstable"), std::string::npos) << msg;
  EXPECT_NE(msg.find("(auto) would take"), std::string::npos) << msg;
  // PI has no model: the key does not concern it.
  EXPECT_EQ(error_of([&] { (void)r2r::io::make_controller("pi", one); }), "");
  // The flag wins over the file.
  const r2r::io::ScenarioFile o = r2r_test::with_flags(one, {{"model_substeps", "40"}});
  const r2r::io::PredictionModelChoice c = r2r::io::prediction_model(o);
  EXPECT_EQ(c.substeps, 40);
  EXPECT_FALSE(c.automatic);
  for (const std::string kind : {"lmpc", "mppi", "lmpc+kf", "pi+kf"})
    EXPECT_EQ(error_of([&] { (void)r2r::io::make_controller(kind, o); }), "") << kind;
  // Auto on the same line: a count > 1, and the controllers get it.
  const r2r::io::ScenarioFile autof = r2r::io::load_scenario(write("auto.toml", ""));
  EXPECT_GT(r2r::io::prediction_model(autof).substeps, 1);
  const auto lmpc = r2r::io::make_controller("lmpc", autof);
  EXPECT_EQ(dynamic_cast<const r2r::LmpcController&>(*lmpc).settings().model_substeps,
            r2r::io::prediction_model(autof).substeps);
  for (const std::string bad : {"-1", "1001", "\"x\"", "2.5"}) {
    const std::string p = write("bad.toml", "[controller]\nmodel_substeps = " + bad + "\n");
    const std::string m = error_of([&] { (void)r2r::io::make_controller("lmpc", r2r::io::load_scenario(p)); });
    EXPECT_NE(m.find("controller.model_substeps"), std::string::npos) << bad << ": " << m;
  }
  fs::remove_all(dir);
}

// The CUDA backend's rollout has one Euler step per period: sub-steps with it are refused by
// name (a build without the CUDA backend refuses the backend itself first).
TEST(Prediction, CudaBackendRefusesSubSteps) {
  r2r::MppiSettings s;
  s.backend = r2r::MppiBackend::kCuda;
  s.model_substeps = 2;
  std::string msg;
  try {
    s.validate(6);
  } catch (const r2r::ConfigError& e) {
    msg = e.what();
  }
  EXPECT_NE(msg.find(r2r::mppi_cuda_compiled() ? "mppi.model_substeps" : "mppi.backend"), std::string::npos) << msg;
}

}  // namespace
