// Line model tests: eqs. (1)-(6) and (15).
#include <gtest/gtest.h>

#include <cmath>

#include "r2r/error.hpp"
#include "r2r/line.hpp"
#include "r2r/plant.hpp"
#include "r2r/simulation.hpp"

namespace r2r {
namespace {

Eigen::VectorXd vec(std::initializer_list<double> v) {
  Eigen::VectorXd out(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double d : v) out[i++] = d;
  return out;
}

// The equilibrium of eq. (15) is a fixed point of the noiseless discrete model (to round-off),
// for the initial and the final set-points of both paper scenarios.
TEST(LineModel, EquilibriumIsFixedPointOfBothPaperScenarios) {
  for (const Scenario& sc : {paper_tension_step(), paper_speed_up()}) {
    const Reference ref = sc.reference();
    for (double t : {0.0, 2.9}) {
      const ReferencePoint rp = ref.at(t);
      const LineModel model(sc.line);
      const Eigen::VectorXd x = rp.x();
      const Eigen::VectorXd xn = model.step(x, rp.u_eq, rp.v0, sc.dt);
      for (int i = 0; i < model.n(); ++i) {
        EXPECT_NEAR(xn[i], x[i], 1e-12 * std::abs(x[i])) << sc.name << " t=" << t << " T" << i + 1;
        EXPECT_NEAR(xn[6 + i], x[6 + i], 1e-15) << sc.name << " t=" << t << " v" << i + 1;
      }
      const Eigen::VectorXd d = model.drift(x, rp.u_eq, rp.v0);
      EXPECT_LT(d.head(6).cwiseAbs().maxCoeff(), 1e-9);
    }
  }
}

// Eq. (15) by hand for span 1 of the tension-step scenario: v1 = EA/(EA - T1) v0,
// EA = 200e6 * 1.2e-5 = 2400 N -> v1 = 2400/2372 * 0.01; torque u1 = f v1/R + R (T1 - T2).
TEST(LineModel, Eq15ByHand) {
  const LineModel model(LineParams::paper(6));
  const Eigen::VectorXd T = vec({28, 36, 20, 40, 24, 32});
  const Equilibrium eq = model.equilibrium(T, 0.01);
  const double v1 = 2400.0 / (2400.0 - 28.0) * 0.01;
  EXPECT_NEAR(eq.v[0], v1, 1e-15);
  const double v2 = (2400.0 - 28.0) / (2400.0 - 36.0) * v1;
  EXPECT_NEAR(eq.v[1], v2, 1e-15);
  EXPECT_NEAR(eq.u[0], 10.0 * v1 / 0.04 + 0.04 * (28.0 - 36.0), 1e-12);
  // Last roller: T_{N+1} = 0.
  EXPECT_NEAR(eq.u[5], 10.0 * eq.v[5] / 0.04 + 0.04 * 32.0, 1e-12);
}

// One Euler step of eqs. (3)-(4) by hand on a 2-span line, with noise eps.
TEST(LineModel, HandDerivedEulerStep) {
  LineParams p = LineParams::paper(2);
  p.L = {2.0, 0.5};
  p.J = {1.0, 2.0};
  p.R = {0.1, 0.2};
  p.f = {3.0, 4.0};
  p.b = {0.5, 0.25};
  p.E = {1000.0, 2000.0};
  p.A = {1.0, 1.0};
  const LineModel m(p);
  const Eigen::VectorXd x = vec({10, 20, 1.0, 1.5});  // T1, T2, v1, v2
  const Eigen::VectorXd u = vec({2.0, -1.0});
  const Eigen::VectorXd eps = vec({1.0, -2.0});
  const double v0 = 0.8, dt = 0.01;
  // dT1 = (EA1 (v1 - v0) + T0 v0 - T1 v1)/L1 = (1000*0.2 + 0 - 10*1.0)/2 = 95
  // dT2 = (2000*(1.5 - 1.0) + 10*1.0 - 20*1.5)/0.5 = (1000 + 10 - 30)/0.5 = 1960
  // dv1 = (0.01*(20 - 10) - 3*1.0 + 0.1*2)/1 = 0.1 - 3 + 0.2 = -2.7
  // dv2 = (0.04*(0 - 20) - 4*1.5 + 0.2*(-1))/2 = (-0.8 - 6 - 0.2)/2 = -3.5
  // noise: b_i sqrt(dt) eps_i = 0.5*0.1*1 = 0.05; 0.25*0.1*(-2) = -0.05
  const Eigen::VectorXd xn = m.step(x, u, v0, dt, &eps);
  EXPECT_NEAR(xn[0], 10 + 95 * dt, 1e-12);
  EXPECT_NEAR(xn[1], 20 + 1960 * dt, 1e-12);
  EXPECT_NEAR(xn[2], 1.0 - 2.7 * dt + 0.05, 1e-12);
  EXPECT_NEAR(xn[3], 1.5 - 3.5 * dt - 0.05, 1e-12);
}

// Analytic Jacobians against central finite differences at random (non-equilibrium) points.
TEST(LineModel, JacobiansMatchFiniteDifferences) {
  LineParams p = LineParams::paper(4);
  p.L = {1.0, 0.7, 1.3, 0.9};
  p.J = {0.95, 0.5, 1.2, 0.8};
  p.E = {200e6, 150e6, 250e6, 180e6};
  const LineModel m(p);
  const Eigen::VectorXd x = vec({25, 33, 41, 29, 0.02, 0.021, 0.019, 0.0205});
  const Eigen::VectorXd u = vec({2, 3, 1.5, 4});
  const double v0 = 0.018, dt = 0.01;
  Eigen::MatrixXd A, B;
  m.jacobians(x, v0, dt, A, B);
  for (int j = 0; j < m.nx(); ++j) {
    const double h = 1e-6 * std::max(1.0, std::abs(x[j]));
    Eigen::VectorXd xp = x, xm = x;
    xp[j] += h;
    xm[j] -= h;
    const Eigen::VectorXd col = (m.step(xp, u, v0, dt) - m.step(xm, u, v0, dt)) / (2 * h);
    for (int i = 0; i < m.nx(); ++i) EXPECT_NEAR(A(i, j), col[i], 1e-6 * std::max(1.0, std::abs(col[i]))) << i << "," << j;
  }
  for (int j = 0; j < m.n(); ++j) {
    Eigen::VectorXd up = u, um = u;
    up[j] += 1e-4;
    um[j] -= 1e-4;
    const Eigen::VectorXd col = (m.step(x, up, v0, dt) - m.step(x, um, v0, dt)) / 2e-4;
    for (int i = 0; i < m.nx(); ++i) EXPECT_NEAR(B(i, j), col[i], 1e-9) << i << "," << j;
  }
}

TEST(LineModel, RejectsUnphysicalParametersAndSetPoints) {
  LineParams p = LineParams::paper(3);
  p.J[1] = -1.0;
  try {
    LineModel m(p);
    FAIL() << "negative inertia accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("line.J[2]"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("> 0"), std::string::npos) << e.what();
  }
  p = LineParams::paper(3);
  p.b[0] = -0.1;
  EXPECT_THROW(LineModel{p}, ConfigError);
  p = LineParams::paper(3);
  p.L.pop_back();
  EXPECT_THROW(LineModel{p}, ConfigError);
  const LineModel m(LineParams::paper(3));
  try {
    (void)m.equilibrium(vec({30, 2400, 30}), 0.01);
    FAIL() << "T >= EA accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("reference.tension[2]"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)m.equilibrium(vec({30, -1, 30}), 0.01), ConfigError);
  EXPECT_THROW((void)m.equilibrium(vec({30, 30, 30}), -0.01), ConfigError);
  EXPECT_THROW((void)m.equilibrium(vec({30, NAN, 30}), 0.01), ConfigError);
}

TEST(Schedule, PiecewiseLinearWithJumps) {
  const Schedule s({0.0, 1.0, 1.0, 2.0}, {0.0, 10.0, 20.0, 30.0});
  EXPECT_DOUBLE_EQ(s.at(-1.0), 0.0);
  EXPECT_DOUBLE_EQ(s.at(0.5), 5.0);
  EXPECT_DOUBLE_EQ(s.at(0.999999), 9.99999);
  EXPECT_DOUBLE_EQ(s.at(1.0), 20.0);  // the later value holds from the jump time on
  EXPECT_DOUBLE_EQ(s.at(1.5), 25.0);
  EXPECT_DOUBLE_EQ(s.at(5.0), 30.0);
  const Schedule st = Schedule::step(0.5, 20, 44);
  EXPECT_DOUBLE_EQ(st.at(0.49), 20.0);
  EXPECT_DOUBLE_EQ(st.at(0.5), 44.0);
  EXPECT_THROW(Schedule({1.0, 0.5}, {1.0, 2.0}), ConfigError);
  EXPECT_THROW(Schedule({1.0}, {1.0, 2.0}), ConfigError);
  EXPECT_THROW(Schedule({0.0}, {NAN}), ConfigError);
}

// Sub-stepped plant converges to the continuous (noiseless) solution as the step shrinks: Euler's
// error falls ~linearly with the sub-step, and RK4 (4th order) is far closer. The reference
// solution is RK4 with 2000 sub-steps per period.
TEST(Plant, SubSteppingConvergesToContinuousSolution) {
  Scenario sc = paper_tension_step();
  const LineModel model(sc.line);
  const Eigen::VectorXd x0 = sc.reference().at(0.0).x();
  const Eigen::VectorXd u = sc.reference().at(1.0).u_eq;  // torques for the stepped set-point
  auto run = [&](Integrator integ, int m) {
    PlantOptions o;
    o.noise = false;
    o.integrator = integ;
    o.substeps = m;
    Plant plant(sc.line, o);
    plant.reset(x0);
    for (int k = 0; k < 50; ++k) plant.advance(u, 0.01, 0.01);
    return Eigen::VectorXd(plant.state());
  };
  const Eigen::VectorXd exact = run(Integrator::kRk4, 2000);
  const double e1 = (run(Integrator::kEuler, 1) - exact).norm();
  const double e4 = (run(Integrator::kEuler, 4) - exact).norm();
  const double e16 = (run(Integrator::kEuler, 16) - exact).norm();
  EXPECT_GT(e1, 0.0);
  EXPECT_LT(e4, e1 * 0.35);   // first order: ~1/4
  EXPECT_LT(e16, e4 * 0.35);
  const double r4 = (run(Integrator::kRk4, 4) - exact).norm();
  EXPECT_LT(r4, e16 * 1e-2);
}

TEST(Plant, EulerOneSubstepIsExactlyTheDiscreteModel) {
  Scenario sc = paper_speed_up();
  const LineModel model(sc.line);
  PlantOptions o;
  o.seed = 42;
  Plant plant(sc.line, o);
  Eigen::VectorXd x = sc.reference().at(0.0).x();
  plant.reset(x);
  const Eigen::VectorXd u = sc.reference().at(1.0).u_eq;
  for (int k = 0; k < 20; ++k) {
    Eigen::VectorXd eps(6);
    for (int i = 0; i < 6; ++i) eps[i] = philox_normal(42, 0, static_cast<std::uint32_t>(k), 0, static_cast<std::uint32_t>(i));
    x = model.step(x, u, 0.1, 0.01, &eps);
    plant.advance(u, 0.1, 0.01);
  }
  EXPECT_LT((plant.state() - x).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Plant, SameSeedSameTrajectoryDifferentSeedDifferent) {
  Scenario a = paper_tension_step();
  a.plant.seed = 7;
  Scenario b = a;
  Scenario c = a;
  c.plant.seed = 8;
  const Trajectory ta = simulate_open_loop(a), tb = simulate_open_loop(b), tc = simulate_open_loop(c);
  EXPECT_EQ((ta.x - tb.x).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT((ta.x - tc.x).cwiseAbs().maxCoeff(), 1e-6);
}

// The Philox normals: sample mean ~0 and variance ~1 over 200k draws (5-sigma bounds).
TEST(Plant, PhiloxNormalMoments) {
  const int n = 200000;
  double s = 0, s2 = 0, s4 = 0;
  for (int k = 0; k < n; ++k) {
    const double z = philox_normal(3, 0, static_cast<std::uint32_t>(k), 1, 2);
    s += z;
    s2 += z * z;
    s4 += z * z * z * z;
  }
  const double mean = s / n, var = s2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(var, 1.0, 5.0 * std::sqrt(2.0 / n));
  EXPECT_NEAR(s4 / n, 3.0, 5.0 * std::sqrt(96.0 / n));
}

// Noise variance per period is b^2 dt whatever the number of sub-steps: with zero drift
// (f = 0 and a stiff-free single-roller line) the speed's spread after many periods matches.
TEST(Plant, SubstepNoiseScaling) {
  LineParams p = LineParams::paper(1);
  p.f = {0.0};
  p.R = {1e-6};  // decouple the speed from the tension
  p.b = {0.1};
  for (int m : {1, 5}) {
    double s2 = 0;
    const int runs = 4000;
    for (int r = 0; r < runs; ++r) {
      PlantOptions o;
      o.substeps = m;
      o.seed = static_cast<std::uint64_t>(r + 1);
      Plant plant(p, o);
      Eigen::VectorXd x(2);
      x << 0.0, 0.0;
      plant.reset(x);
      for (int k = 0; k < 10; ++k) plant.advance(Eigen::VectorXd::Zero(1), 0.0, 0.01);
      s2 += plant.state()[1] * plant.state()[1];
    }
    // Var = b^2 * 10 dt = 0.01 * 0.1 = 1e-3; relative standard error sqrt(2/4000) ~ 2.2%.
    EXPECT_NEAR(s2 / runs, 1e-3, 1e-3 * 0.12) << "substeps=" << m;
  }
}

}  // namespace
}  // namespace r2r
