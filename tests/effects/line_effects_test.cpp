// Line effects (include/r2r/line_effects.hpp, docs/model.md "Line effects"): each against a hand
// derivation and a limit case.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include "model/plant_effects.hpp"
#include "r2r/error.hpp"
#include "r2r/plant.hpp"
#include "r2r/simulation.hpp"

namespace {

using r2r::LineEffects;
using r2r::LineModel;
using r2r::LineParams;
using r2r::detail::EffectsPlant;

Eigen::VectorXd equilibrium_state(const LineModel& m, double T, double v0) {
  return m.equilibrium(Eigen::VectorXd::Constant(m.n(), T), v0).x();
}

// The paper's line, coded here from eqs. (1)-(2) (docs/model.md) with nothing of LineModel: spans
// i = 1..N between roller i-1 and roller i, T_0 = T_{N+1} = 0, v_0 = the unwind speed.
struct PaperLine {
  std::vector<double> E, A, L, R, J, f, b;
  int n() const { return static_cast<int>(E.size()); }
  // dx/dt of eqs. (1)-(2) without the noise, x = [T_1..T_N, v_1..v_N].
  std::vector<double> rhs(const std::vector<double>& x, const std::vector<double>& u, double v0) const {
    const int N = n();
    std::vector<double> d(2 * static_cast<std::size_t>(N));
    auto T = [&](int i) { return i >= 1 && i <= N ? x[static_cast<std::size_t>(i - 1)] : 0.0; };
    auto v = [&](int i) { return i == 0 ? v0 : x[static_cast<std::size_t>(N + i - 1)]; };
    for (int i = 1; i <= N; ++i) {
      const std::size_t k = static_cast<std::size_t>(i - 1);
      d[k] = (E[k] * A[k] * (v(i) - v(i - 1)) + T(i - 1) * v(i - 1) - T(i) * v(i)) / L[k];          // (1)
      d[static_cast<std::size_t>(N) + k] = (R[k] * R[k] * (T(i + 1) - T(i)) - f[k] * v(i) + R[k] * u[k]) / J[k];  // (2)
    }
    return d;
  }
};

std::vector<double> axpy(const std::vector<double>& x, double a, const std::vector<double>& y) {
  std::vector<double> out(x);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] += a * y[i];
  return out;
}

// One control period of the plant as docs/model.md states it: m sub-steps h = dt / m of forward
// Euler (eq. 5 for m = 1) or classic RK4 on the drift, each followed by v_i += b_i sqrt(h) eps with
// eps the Philox draw of (step k, sub-step j, roller i).
std::vector<double> paper_period(const PaperLine& line, std::vector<double> x, const std::vector<double>& u, double v0,
                                 double dt, int m, bool rk4, bool noise, std::uint64_t seed, long k) {
  const double h = dt / m;
  const int N = line.n();
  for (int j = 0; j < m; ++j) {
    const std::vector<double> k1 = line.rhs(x, u, v0);
    if (!rk4) {
      x = axpy(x, h, k1);
    } else {
      const std::vector<double> k2 = line.rhs(axpy(x, h / 2, k1), u, v0);
      const std::vector<double> k3 = line.rhs(axpy(x, h / 2, k2), u, v0);
      const std::vector<double> k4 = line.rhs(axpy(x, h, k3), u, v0);
      for (std::size_t i = 0; i < x.size(); ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
    if (noise)
      for (int i = 0; i < N; ++i)
        x[static_cast<std::size_t>(N + i)] +=
            line.b[static_cast<std::size_t>(i)] * std::sqrt(h) *
            r2r::philox_normal(seed, 0u, static_cast<std::uint32_t>(k), static_cast<std::uint32_t>(j), static_cast<std::uint32_t>(i));
  }
  return x;
}

// With every effect off (the default) the plant is the paper's line: eq. (5) for Euler with one
// sub-step, RK4 with sub-steps otherwise, noise or not. Compared over 30 periods with a line whose
// spans and rollers all differ, from a state far from equilibrium, under torques and an unwind speed
// that change every period, against the integration above.
TEST(LineEffects, OffByDefaultAndThePlantIsThePapersEq5) {
  LineEffects fx;
  EXPECT_FALSE(fx.any());
  const PaperLine line{{200e6, 150e6, 260e6, 180e6}, {1.2e-5, 1.5e-5, 1.0e-5, 1.3e-5}, {1.0, 0.7, 1.4, 0.9},
                       {0.04, 0.05, 0.035, 0.045},   {0.95, 0.7, 1.2, 0.8},            {10.0, 7.0, 12.0, 9.0},
                       {0.01, 0.02, 0.005, 0.015}};
  LineParams params;
  params.E = line.E, params.A = line.A, params.L = line.L, params.R = line.R, params.J = line.J, params.f = line.f,
  params.b = line.b;
  const int N = line.n();
  const double dt = 0.01;
  // Tensions 5..40 N off their equilibria (and not ordered), speeds that disagree with each other.
  const std::vector<double> x0 = {28.0, 11.0, 40.0, 5.0, 0.012, 0.009, 0.016, 0.011};
  auto torque = [&](int k) {
    std::vector<double> u(static_cast<std::size_t>(N));
    for (int i = 0; i < N; ++i) u[static_cast<std::size_t>(i)] = 0.6 + 0.9 * std::sin(0.3 * k + i) - 0.4 * i;
    return u;
  };
  auto unwind = [](int k) { return 0.01 + 0.002 * std::cos(0.2 * k); };
  struct Case {
    r2r::Integrator integrator;
    int substeps;
    bool noise;
  };
  for (const Case c : {Case{r2r::Integrator::kEuler, 1, true}, Case{r2r::Integrator::kEuler, 3, false},
                       Case{r2r::Integrator::kRk4, 1, false}, Case{r2r::Integrator::kRk4, 4, true}}) {
    SCOPED_TRACE(::testing::Message() << (c.integrator == r2r::Integrator::kRk4 ? "rk4" : "euler") << " m = " << c.substeps
                                      << (c.noise ? " noise" : " no noise"));
    r2r::PlantOptions o;
    o.seed = 7;
    o.integrator = c.integrator;
    o.substeps = c.substeps;
    o.noise = c.noise;
    r2r::Plant p(params, o);
    p.reset(Eigen::Map<const Eigen::VectorXd>(x0.data(), 2 * N));
    EXPECT_EQ(&p.state(), &p.measured());  // no measurement model: the controllers see the state
    EXPECT_EQ(p.rewind_radius(), 0.0);
    std::vector<double> x = x0;
    double moved = 0.0;
    for (int k = 0; k < 30; ++k) {
      const std::vector<double> u = torque(k);
      p.advance(Eigen::Map<const Eigen::VectorXd>(u.data(), N), unwind(k), dt);
      x = paper_period(line, x, u, unwind(k), dt, c.substeps, c.integrator == r2r::Integrator::kRk4, c.noise, o.seed, k);
      ASSERT_EQ(p.state().size(), 2 * N);
      for (int i = 0; i < 2 * N; ++i) {
        const double want = x[static_cast<std::size_t>(i)];
        // Round-off only: 1e-11 of a tension (N) or of a speed's scale (0.01 m/s).
        const double tol = i < N ? 1e-11 * (1.0 + std::abs(want)) : 1e-13;
        ASSERT_NEAR(p.state()[i], want, tol) << "period " << k << ", " << (i < N ? "T_" : "v_") << (i % N + 1);
      }
      for (int i = 0; i < N; ++i) moved = std::max(moved, std::abs(x[static_cast<std::size_t>(i)] - x0[static_cast<std::size_t>(i)]));
    }
    EXPECT_GT(moved, 1.0) << "the tensions hardly moved: the comparison says little";
  }
}

// Limit case: with every effect "on" but inactive (slack on, tensions stay positive; an encoder-free
// measurement with sigma 0 is "off"), the effects integrator equals LineModel::drift to round-off.
TEST(LineEffects, SlackOnButTautEqualsThePaperDrift) {
  const LineModel m(LineParams::paper(4));
  LineEffects fx;
  fx.slack.enabled = true;
  EffectsPlant ep(m, fx, false, 1, false, 1);
  Eigen::VectorXd x = equilibrium_state(m, 25.0, 0.02);
  x[1] += 3.0;
  x[m.n() + 2] += 0.004;
  const Eigen::VectorXd u = Eigen::VectorXd::Constant(m.n(), 1.7);
  Eigen::VectorXd dz, ref(m.nx());
  ep.derivative(x, u, 0.02, dz);
  m.drift(x, u, 0.02, ref);
  for (int i = 0; i < m.nx(); ++i) EXPECT_NEAR(dz[i], ref[i], 1e-12 * (1.0 + std::abs(ref[i]))) << i;
}

// Hand derivation: a slack span (virtual tension < 0) transmits no force, and its virtual tension
// moves at EA (v_i - v_{i-1}) / L: the slack length -T^v L / EA changes at v_{i-1} - v_i.
TEST(LineEffects, SlackSpanCarriesNoForceAndAccumulatesLength) {
  const LineModel m(LineParams::paper(2));
  LineEffects fx;
  fx.slack.enabled = true;
  EffectsPlant ep(m, fx, false, 1, false, 1);
  Eigen::VectorXd z(4);
  z << -12.0, 20.0, 0.011, 0.013;  // span 1 slack, span 2 taut
  const Eigen::VectorXd u = Eigen::VectorXd::Constant(2, 0.5);
  Eigen::VectorXd dz;
  const double v0 = 0.012, EA = m.ea()[0], L = 1.0, R = 0.04, J = 0.95, f = 10.0;
  ep.derivative(z, u, v0, dz);
  EXPECT_NEAR(dz[0], EA * (0.011 - v0) / L, 1e-12);                           // T_0 v0 = T_1+ v1 = 0
  EXPECT_NEAR(dz[1], (EA * (0.013 - 0.011) + 0.0 * 0.011 - 20.0 * 0.013) / L, 1e-12);  // incoming strain 0
  EXPECT_NEAR(dz[2], (R * R * (20.0 - 0.0) - f * 0.011 + R * 0.5) / J, 1e-12);  // T_1 = 0 on roller 1
}

// Start-up from slack, one span: roller 1 at rest (u = 0 holds v = 0 at zero tension) while the
// unwind runs at 0.01 m/s opens v0 * 0.1 s = 1 mm of slack; then the torque holding 0.02 m/s
// accelerates it. Tension stays exactly 0 until integral (v_1 - v0) dt since then = 1 mm.
TEST(LineEffects, SlackIsTakenUpBeforeTensionBuilds) {
  r2r::Scenario sc;
  sc.line = LineParams::paper(1);
  sc.tension = {r2r::Schedule(10.0)};
  sc.v0 = r2r::Schedule(0.01);
  sc.dt = 0.001;
  sc.duration = 0.5;
  sc.event_time = 0.0;  // the metrics window must hold a sample (Scenario::validate)
  sc.plant.noise = false;
  sc.plant.effects.slack.enabled = true;
  Eigen::VectorXd x0(2);
  x0 << 0.0, 0.0;
  sc.x0 = x0;
  const double R = 0.04, f = 10.0, v1 = 0.02, slack = 0.01 * 0.1;
  const auto torque = [&](double t) { return Eigen::VectorXd::Constant(1, t < 0.1 - 1e-9 ? 0.0 : f * v1 / R); };
  const r2r::Trajectory tr = r2r::simulate_open_loop(sc, torque);
  for (int k = 0; k <= 100; ++k) {
    EXPECT_EQ(tr.x(k, 0), 0.0) << k;  // physical tension: no compression
    EXPECT_EQ(tr.x(k, 1), 0.0) << k;
  }
  double taken = 0.0;
  int first_tension = -1;
  for (int k = 100; k < tr.steps(); ++k) {
    if (tr.x(k, 0) > 0.0) {
      first_tension = k;
      break;
    }
    taken += (tr.x(k, 1) - 0.01) * sc.dt;
  }
  ASSERT_GT(first_tension, 100) << "tension never built";
  // Euler: the virtual tension is exactly EA * (sum of (v - v0) dt); the crossing step adds < 1e-5 m.
  EXPECT_GE(taken, slack - 1e-12);
  EXPECT_LT(taken, slack + 1.1e-5);
  // Limit case: without the slack model the span would have gone into compression instead.
  sc.plant.effects.slack.enabled = false;
  const r2r::Trajectory nos = r2r::simulate_open_loop(sc, torque);
  EXPECT_NEAR(nos.x(100, 0), -2400.0 * slack, 0.1);  // -EA * slack / L, less the roller's creep
  EXPECT_LT(nos.x(100, 0), 0.0);
}

TEST(LineEffects, DriveRateLimitLagAndDelayByHand) {
  const LineModel m(LineParams::paper(2));
  const Eigen::VectorXd x0 = equilibrium_state(m, 30.0, 0.01);
  const Eigen::VectorXd ueq = m.equilibrium_torque(x0.head(2), x0.tail(2));
  const Eigen::VectorXd cmd = ueq + Eigen::VectorXd::Constant(2, 10.0);
  {
    LineEffects fx;
    fx.drive.rate_limit = {5.0};  // [N m/s]
    EffectsPlant ep(m, fx, false, 1, false, 1);
    ep.reset(x0);
    EXPECT_NEAR((ep.applied() - ueq).norm(), 0.0, 1e-12);  // history = holding torque
    ep.advance(cmd, 0.01, 0.01, 0);
    for (int i = 0; i < 2; ++i) EXPECT_NEAR(ep.applied()[i], ueq[i] + 0.05, 1e-12);
    ep.advance(cmd, 0.01, 0.01, 1);
    for (int i = 0; i < 2; ++i) EXPECT_NEAR(ep.applied()[i], ueq[i] + 0.10, 1e-12);
  }
  {
    LineEffects fx;
    fx.drive.lag = {0.02, 0.0};  // roller 2 without lag (limit case tau = 0: the command)
    EffectsPlant ep(m, fx, false, 4, false, 1);
    ep.reset(x0);
    ep.advance(cmd, 0.01, 0.01, 0);
    EXPECT_NEAR(ep.applied()[0], ueq[0] + 10.0 * (1.0 - std::exp(-0.01 / 0.02)), 1e-9);
    EXPECT_NEAR(ep.applied()[1], cmd[1], 1e-12);
  }
  {
    LineEffects fx;
    fx.drive.delay = true;
    EffectsPlant ep(m, fx, false, 1, false, 1);
    ep.reset(x0);
    ep.advance(cmd, 0.01, 0.01, 0);
    EXPECT_NEAR((ep.applied() - ueq).norm(), 0.0, 1e-12);
    ep.advance(ueq, 0.01, 0.01, 1);
    EXPECT_NEAR((ep.applied() - cmd).norm(), 0.0, 1e-12);
  }
}

TEST(LineEffects, LoadCellNoiseHasItsSigmaAndMetricsSeeTheTrueState) {
  r2r::Scenario sc;
  sc.line = LineParams::paper(2);
  sc.tension.assign(2, r2r::Schedule(30.0));
  sc.duration = 20.0;
  sc.plant.noise = false;
  sc.plant.effects.measurement.tension_sigma = {0.3, 0.0};
  r2r::Plant p(sc.line, sc.plant);
  const Eigen::VectorXd x0 = sc.initial_state();
  p.reset(x0);
  const Eigen::VectorXd u = LineModel(sc.line).equilibrium_torque(x0.head(2), x0.tail(2));
  double s1 = 0.0, s2 = 0.0;
  const int steps = 2000;
  for (int k = 0; k < steps; ++k) {
    p.advance(u, 0.01, 0.01);
    EXPECT_NEAR(p.state()[0], x0[0], 1e-9);  // the true state stays at equilibrium
    const double e = p.measured()[0] - p.state()[0];
    s1 += e;
    s2 += e * e;
    EXPECT_EQ(p.measured()[1], p.state()[1]);  // sigma 0: exact
  }
  const double mean = s1 / steps, sd = std::sqrt(s2 / steps - mean * mean);
  EXPECT_NEAR(mean, 0.0, 4.0 * 0.3 / std::sqrt(steps));
  EXPECT_NEAR(sd, 0.3, 0.03);
}

// Encoder: at a constant true speed the measured speed is a whole number of quanta
// q = 2 pi R / (counts dt), and the counts add up to the travelled angle (mean = true speed).
TEST(LineEffects, EncoderQuantisesTheSpeedByHand) {
  r2r::Scenario sc;
  sc.line = LineParams::paper(1);
  sc.tension = {r2r::Schedule(30.0)};
  sc.plant.noise = false;
  sc.plant.effects.measurement.encoder_counts = {1024.0};
  r2r::Plant p(sc.line, sc.plant);
  const Eigen::VectorXd x0 = sc.initial_state();
  p.reset(x0);
  EXPECT_EQ(p.measured()[1], x0[1]);  // first sample, no history: exact
  const Eigen::VectorXd u = LineModel(sc.line).equilibrium_torque(x0.head(1), x0.tail(1));
  const double q = 2.0 * std::numbers::pi * 0.04 / (1024.0 * 0.01);
  double sum = 0.0;
  const int steps = 500;
  for (int k = 0; k < steps; ++k) {
    p.advance(u, 0.01, 0.01);
    const double ratio = p.measured()[1] / q;
    EXPECT_NEAR(ratio, std::round(ratio), 1e-9);
    sum += p.measured()[1];
  }
  EXPECT_GT(q, x0[1]);  // the quantum is coarser than the speed: most samples read 0 or q
  EXPECT_NEAR(sum / steps, x0[1], q / steps + 1e-12);
}

// Rewind roll: R^2 - R0^2 = (h / pi) * integral v_N dt (from dR/dt = h v / (2 pi R)), and the
// inertia formula J = J_core + pi rho w (R^4 - R_core^4) / 2.
TEST(LineEffects, RewindRadiusFollowsTheWoundLength) {
  const LineModel m(LineParams::paper(2));
  LineEffects fx;
  fx.rewind.enabled = true;
  fx.rewind.thickness = 1e-3;
  fx.rewind.radius = 0.05;
  fx.rewind.core_radius = 0.04;
  EffectsPlant ep(m, fx, true, 2, false, 1);
  const Eigen::VectorXd x0 = equilibrium_state(m, 30.0, 0.05);
  ep.reset(x0);
  const double J = 0.95 + 0.5 * std::numbers::pi * 1400.0 * 0.12 * (std::pow(0.05, 4) - std::pow(0.04, 4));
  EXPECT_NEAR(ep.rewind_inertia(), J, 1e-12);
  double wound = 0.0;
  Eigen::VectorXd u = m.equilibrium_torque(x0.head(2), x0.tail(2));
  for (int k = 0; k < 3000; ++k) {
    const double v_before = ep.state()[3];
    // Hold the roll's surface speed roughly: the torque for the current radius, R T + f v / R.
    const double r = ep.rewind_radius();
    u[1] = r * ep.state()[1] + 10.0 * ep.state()[3] / r;
    ep.advance(u, 0.05, 0.01, k);
    wound += 0.5 * (v_before + ep.state()[3]) * 0.01;
  }
  const double r = ep.rewind_radius();
  EXPECT_GT(r, 0.05);
  EXPECT_NEAR(r * r - 0.05 * 0.05, 1e-3 / std::numbers::pi * wound, 1e-6 * (r * r - 0.05 * 0.05) + 1e-9);
}

// Backlash, hand derivation: inside the dead band the motor runs free (w_m' = u / J_m) and the
// roller feels no motor torque; limit case: no gap and a stiff shaft is the rigid roller.
TEST(LineEffects, BacklashDeadBandAndRigidLimit) {
  const LineModel m(LineParams::paper(2));
  LineEffects fx;
  fx.backlash.rollers = {1};
  fx.backlash.gap = 0.01;
  fx.backlash.motor_fraction = 0.2;
  EffectsPlant ep(m, fx, false, 1, false, 1);
  Eigen::VectorXd z = Eigen::VectorXd::Zero(ep.extended().size());
  z << 30.0, 30.0, 0.01, 0.01, 0.25, 0.0;  // twist 0: in the gap
  Eigen::VectorXd dz;
  const Eigen::VectorXd u = Eigen::VectorXd::Constant(2, 2.0);
  ep.derivative(z, u, 0.01, dz);
  EXPECT_NEAR(dz[4], 2.0 / (0.2 * 0.95), 1e-12);
  EXPECT_NEAR(dz[2], (0.04 * 0.04 * (30.0 - 30.0) - 10.0 * 0.01) / (0.8 * 0.95), 1e-12);
  EXPECT_NEAR(dz[5], 0.25 - 0.01 / 0.04, 1e-12);

  r2r::Scenario sc;
  sc.line = LineParams::paper(2);
  sc.tension = {r2r::Schedule(30.0), r2r::Schedule::step(0.2, 30.0, 34.0)};
  sc.duration = 1.0;
  sc.plant.noise = false;
  sc.plant.integrator = r2r::Integrator::kRk4;
  sc.plant.substeps = 20;
  // A torque that reverses (u_eq + 4 sin(4 pi t) N m crosses zero): the dead band opens.
  const LineModel lm(sc.line);
  const Eigen::VectorXd ueq = lm.equilibrium_torque(Eigen::VectorXd::Constant(2, 30.0),
                                                    lm.equilibrium(Eigen::VectorXd::Constant(2, 30.0), 0.01).v);
  const auto torque = [&](double t) {
    return Eigen::VectorXd(ueq.array() + 4.0 * std::sin(4.0 * std::numbers::pi * t));
  };
  const r2r::Trajectory rigid = r2r::simulate_open_loop(sc, torque);
  sc.plant.effects.backlash.rollers = {1, 2};
  sc.plant.effects.backlash.gap = 0.0;
  sc.plant.effects.backlash.stiffness = 1e5;
  sc.plant.effects.backlash.damping = 50.0;
  const r2r::Trajectory stiff = r2r::simulate_open_loop(sc, torque);
  const double d_stiff = (rigid.x - stiff.x).cwiseAbs().maxCoeff();
  EXPECT_LT(d_stiff, 0.05);  // 1e5 N m/rad without a gap is near rigid
  sc.plant.effects.backlash.gap = 0.02;
  sc.plant.effects.backlash.stiffness = 1e3;
  sc.plant.effects.backlash.damping = 5.0;
  const r2r::Trajectory loose = r2r::simulate_open_loop(sc, torque);
  const double d_loose = (rigid.x - loose.x).cwiseAbs().maxCoeff();
  EXPECT_GT(d_loose, 5.0 * d_stiff) << d_loose << " vs " << d_stiff;  // the dead band shows
}

// The contact law never pulls (docs/model.md "Backlash", Nordin & Gutman): in contact on the driving
// side (twist d > gap) a damper term that outweighs the spring would give a negative torque with
// the plain law k (d - gap) + c (w_m - w_l); the shaft then transmits nothing instead. Hand values
// with k = 1000 N m/rad, c = 5 N m s/rad, gap = 0.01 rad.
TEST(LineEffects, BacklashShaftNeverPullsAgainstTheTwist) {
  r2r::BacklashSettings bl;
  bl.rollers = {1};
  bl.gap = 0.01;
  bl.stiffness = 1000.0;
  bl.damping = 5.0;
  using r2r::detail::backlash_shaft_torque;
  EXPECT_DOUBLE_EQ(backlash_shaft_torque(bl, 0.005, 3.0), 0.0);                 // in the gap
  EXPECT_NEAR(backlash_shaft_torque(bl, 0.012, 0.1), 1000.0 * 0.002 + 5.0 * 0.1, 1e-12);  // pushes
  EXPECT_DOUBLE_EQ(backlash_shaft_torque(bl, 0.012, -1.0), 0.0);                // 2 - 5 < 0: no pull
  EXPECT_NEAR(backlash_shaft_torque(bl, -0.012, -0.1), -(1000.0 * 0.002 + 5.0 * 0.1), 1e-12);
  EXPECT_DOUBLE_EQ(backlash_shaft_torque(bl, -0.012, 1.0), 0.0);                // braking side
  // Through the plant's drift: motor free (u / J_m), roller without shaft torque.
  const LineModel m(LineParams::paper(2));
  LineEffects fx;
  fx.backlash = bl;
  fx.backlash.motor_fraction = 0.2;
  EffectsPlant ep(m, fx, false, 1, false, 1);
  Eigen::VectorXd z = Eigen::VectorXd::Zero(ep.extended().size());
  // w_l = v_1 / R = 0.01 / 0.04 = 0.25 rad/s; w_m = -0.75: the gap reopens at 1 rad/s.
  z << 30.0, 30.0, 0.01, 0.01, -0.75, 0.012;
  Eigen::VectorXd dz;
  const Eigen::VectorXd u = Eigen::VectorXd::Constant(2, 2.0);
  ep.derivative(z, u, 0.01, dz);
  EXPECT_NEAR(dz[4], 2.0 / (0.2 * 0.95), 1e-12);
  EXPECT_NEAR(dz[2], (0.04 * 0.04 * (30.0 - 30.0) - 10.0 * 0.01) / (0.8 * 0.95), 1e-12);
}

TEST(LineEffects, ValidationNamesFieldAndRule) {
  auto msg = [](const LineEffects& fx) {
    try {
      fx.validate(3);
    } catch (const r2r::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  LineEffects a;
  a.drive.lag = {0.1, -1.0, 0.1};
  EXPECT_NE(msg(a).find("effects.drive.lag[2]"), std::string::npos) << msg(a);
  LineEffects b;
  b.measurement.encoder_counts = {8.0};
  EXPECT_NE(msg(b).find("effects.measurement.encoder_counts[1]"), std::string::npos) << msg(b);
  LineEffects c;
  c.rewind.enabled = true;
  c.rewind.radius = 0.01;
  EXPECT_NE(msg(c).find("effects.rewind.radius"), std::string::npos) << msg(c);
  LineEffects d;
  d.backlash.rollers = {4};
  EXPECT_NE(msg(d).find("effects.backlash.rollers[1]"), std::string::npos) << msg(d);
  LineEffects e;
  e.drive.rate_limit = {1.0, 2.0};
  EXPECT_NE(msg(e).find("effects.drive.rate_limit size"), std::string::npos) << msg(e);
}

}  // namespace
