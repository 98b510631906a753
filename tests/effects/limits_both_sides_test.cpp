// Every limit on both sides: the plant's drive rate limit, PI anti-windup (clamping and
// back-calculation), the torque limits of PI, LMPC and MPPI, the controllers' rate limits
// (LMPC and MPPI) and the LMPC's tension limits. Each test makes the limit bind upwards and
// downwards and checks the bound from the settings, not from the code under test.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <vector>

#include "baselines/lmpc_oracle.hpp"
#include "model/plant_effects.hpp"
#include "r2r/cost.hpp"
#include "r2r/line_effects.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/pi.hpp"
#include "r2r/simulation.hpp"

namespace {

using r2r::LineModel;
using r2r::LineParams;

Eigen::VectorXd eq_state(const LineModel& m, double tension, double v0) {
  return m.equilibrium(Eigen::VectorXd::Constant(m.n(), tension), v0).x();
}

// The plant's slew-rate limit: roller 1 commanded 10 N m up, roller 2 10 N m down; each moves by
// exactly rate * dt per period towards its command, then reverses at the same rate.
TEST(LimitsBothSides, PlantDriveRateLimitUpAndDown) {
  const LineModel m(LineParams::paper(2));
  const Eigen::VectorXd x0 = eq_state(m, 30.0, 0.01);
  const Eigen::VectorXd ueq = m.equilibrium_torque(x0.head(2), x0.tail(2));
  r2r::LineEffects fx;
  fx.drive.rate_limit = {5.0, 8.0};  // [N m/s]: 0.05 and 0.08 N m per period
  r2r::detail::EffectsPlant ep(m, fx, false, 1, false, 1);
  ep.reset(x0);
  Eigen::VectorXd cmd = ueq;
  cmd[0] += 10.0;
  cmd[1] -= 10.0;
  for (int k = 0; k < 3; ++k) {
    ep.advance(cmd, 0.01, 0.01, static_cast<std::uint32_t>(k));
    EXPECT_NEAR(ep.applied()[0], ueq[0] + 0.05 * (k + 1), 1e-12) << k;
    EXPECT_NEAR(ep.applied()[1], ueq[1] - 0.08 * (k + 1), 1e-12) << k;
  }
  // Reverse: roller 1 now commanded down, roller 2 up, from where they are.
  const Eigen::VectorXd at = ep.applied();
  cmd = ueq;
  cmd[0] -= 10.0;
  cmd[1] += 10.0;
  ep.advance(cmd, 0.01, 0.01, 3);
  EXPECT_NEAR(ep.applied()[0], at[0] - 0.05, 1e-12);
  EXPECT_NEAR(ep.applied()[1], at[1] + 0.08, 1e-12);
  // A command within reach is applied exactly, in either direction.
  cmd = ep.applied();
  cmd[0] += 0.03;
  cmd[1] -= 0.07;
  ep.advance(cmd, 0.01, 0.01, 4);
  EXPECT_NEAR((ep.applied() - cmd).cwiseAbs().maxCoeff(), 0.0, 1e-12);
}

// PI at its lower torque limit: the mirror of the upper-side hand values.
TEST(LimitsBothSides, PiAntiWindupAtTheLowerLimit) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const LineModel model(sc.line);
  const std::vector<r2r::ReferencePoint> pts = {sc.reference().at(0.0)};
  r2r::PiSettings s;
  s.kp = {1.0};
  s.ki = {2.0};
  s.kv = {0.0};
  s.u_min = {pts[0].u_eq(0) - 1.0};
  s.u_max = {50.0};
  // e = -10 N: kp e = -10 N m pushes u_1 below u_min = u_eq,1 - 1.
  Eigen::VectorXd x = pts[0].x();
  x(0) += 10.0;
  s.anti_windup = r2r::AntiWindup::kClamping;
  r2r::PiController clamp(model, 0.01, s);
  const auto& o = clamp.step({0.0, &x, pts});
  EXPECT_NEAR(o.u(0), s.u_min[0], 1e-12);  // saturated low
  EXPECT_EQ(clamp.integrators()(0), 0.0);  // and e pushes further down: frozen
  // Back-calculation, T_t = 0.5 s: I += dt (ki e + (u_sat - u_unsat) / T_t)
  // = 0.01 (2 * -10 + (9) / 0.5) = 0.01 (-20 + 18) = -0.02.
  s.anti_windup = r2r::AntiWindup::kBackCalculation;
  s.tracking_time = 0.5;
  r2r::PiController back(model, 0.01, s);
  back.step({0.0, &x, pts});
  EXPECT_NEAR(back.integrators()(0), -0.02, 1e-12);
  // Saturated low by the speed loop while the tension error pulls up (e > 0): clamping keeps
  // integrating (only pushing further into the limit freezes it), on either side.
  s.anti_windup = r2r::AntiWindup::kClamping;
  s.kv = {1e4};
  for (const double side : {-1.0, 1.0}) {
    r2r::PiSettings t = s;
    t.u_min = {pts[0].u_eq(0) - 1.0};
    t.u_max = {pts[0].u_eq(0) + 1.0};
    r2r::PiController c(model, 0.01, t);
    Eigen::VectorXd y = pts[0].x();
    y(0) -= side * 0.5;    // e = side * 0.5 N: pulls towards the other limit
    y(6) += side * 0.01;   // roller 1 10 mm/s off: kv (v_ref - v) = -side 100 N m saturates it
    const auto& out = c.step({0.0, &y, pts});
    EXPECT_NEAR(out.u(0), side > 0 ? t.u_min[0] : t.u_max[0], 1e-12) << side;
    EXPECT_NEAR(c.integrators()(0), 0.01 * 2.0 * side * 0.5, 1e-15) << side;
  }
}

// The state of the limit tests: alternate spans 6 N above and below their set-points, so that
// some rollers are driven up and others down.
Eigen::VectorXd pushed_state(const r2r::Scenario& sc) {
  Eigen::VectorXd x = sc.reference().at(0.0).x();
  for (int i = 0; i < 6; ++i) x(i) += (i % 2 == 0 ? 6.0 : -6.0);
  return x;
}

// Runs `steps` steps from pushed_state on the noiseless model; returns the emitted torques.
template <class Ctrl>
std::vector<Eigen::VectorXd> emitted(Ctrl& c, const r2r::Scenario& sc, int steps) {
  const LineModel model(sc.line);
  const r2r::Reference ref = sc.reference();
  Eigen::VectorXd x = pushed_state(sc);
  std::vector<Eigen::VectorXd> us;
  for (int k = 0; k < steps; ++k) {
    std::vector<r2r::ReferencePoint> pts(static_cast<std::size_t>(std::max(1, c.horizon())), ref.at(0.0));
    const Eigen::VectorXd u = c.step({0.0, &x, pts}).u;
    us.push_back(u);
    x = model.step(x, u, pts[0].v0, sc.dt);
  }
  return us;
}

// Torque limits: every emitted torque within [lo, hi] per roller. An optimiser (PI, LMPC) sits
// exactly on a bound that binds; MPPI's update is a weighted mean of clamped samples, so it is
// checked against the same controller without limits, which leaves the window on both sides.
struct Reach {
  bool at_lo = false, at_hi = false, below = false, above = false;
};
Reach check_within(const std::vector<Eigen::VectorXd>& us, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                   const char* what) {
  Reach r;
  for (std::size_t k = 0; k < us.size(); ++k)
    for (int i = 0; i < lo.size(); ++i) {
      const double u = us[k](i);
      EXPECT_TRUE(std::isfinite(u)) << what;
      r.at_lo = r.at_lo || u == lo(i);
      r.at_hi = r.at_hi || u == hi(i);
      r.below = r.below || u < lo(i);
      r.above = r.above || u > hi(i);
    }
  return r;
}

TEST(LimitsBothSides, TorqueLimitsOfPiLmpcAndMppi) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const LineModel model(sc.line);
  const Eigen::VectorXd ueq = sc.reference().at(0.0).u_eq;
  const Eigen::VectorXd lo = ueq.array() - 0.8, hi = ueq.array() + 0.6;
  const std::vector<double> vlo(lo.data(), lo.data() + 6), vhi(hi.data(), hi.data() + 6);
  auto expect_exactly_on_both = [&](const std::vector<Eigen::VectorXd>& us, const char* what) {
    const Reach r = check_within(us, lo, hi, what);
    EXPECT_FALSE(r.below || r.above) << what << ": a torque outside the limits";
    EXPECT_TRUE(r.at_lo) << what << ": no roller on its lower limit";
    EXPECT_TRUE(r.at_hi) << what << ": no roller on its upper limit";
  };
  {
    r2r::PiSettings s;
    s.u_min = vlo;
    s.u_max = vhi;
    r2r::PiController c(model, sc.dt, s);
    expect_exactly_on_both(emitted(c, sc, 5), "pi");
  }
  for (const auto solver : {r2r::LmpcSolver::kDense, r2r::LmpcSolver::kSparse}) {
    r2r::LmpcSettings s;
    s.u_min = vlo;
    s.u_max = vhi;
    s.solver = solver;
    r2r::LmpcController c(model, sc.dt, s);
    const char* what = solver == r2r::LmpcSolver::kDense ? "lmpc dense" : "lmpc sparse";
    expect_exactly_on_both(emitted(c, sc, 5), what);
    for (int k = 0; k < c.diagnostics().plan.rows(); ++k)
      for (int i = 0; i < 6; ++i) {
        EXPECT_LE(c.diagnostics().plan(k, i), hi(i)) << what;
        EXPECT_GE(c.diagnostics().plan(k, i), lo(i)) << what;
      }
  }
  r2r::MppiSettings ms;
  ms.samples = 512;
  ms.horizon = 4;  // H = 5
  const r2r::CostSpec cost = r2r::CostSpec::quadratic(r2r::bryson_q(6, 30.0, 3e5, 0.01, 1.0));
  for (const bool oracle : {false, true}) {
    const char* what = oracle ? "mppi oracle" : "mppi";
    auto run = [&](const r2r::MppiSettings& st) {
      if (oracle) {
        r2r::MppiReferenceController c(model, sc.dt, st, cost);
        return emitted(c, sc, 3);
      }
      r2r::MppiController c(model, sc.dt, st, cost);
      return emitted(c, sc, 3);
    };
    const Reach free = check_within(run(ms), lo, hi, what);
    ASSERT_TRUE(free.below && free.above) << what << ": without limits the torques must leave the window both ways";
    r2r::MppiSettings lim = ms;
    lim.u_min = vlo;
    lim.u_max = vhi;
    const Reach r = check_within(run(lim), lo, hi, what);
    EXPECT_FALSE(r.below) << what << ": below a lower limit";
    EXPECT_FALSE(r.above) << what << ": above an upper limit";
  }
}

// Controllers' rate limits: every emitted torque within rate * dt of the previous one (of the
// reference's equilibrium torque at the first step). LMPC: the limit is met exactly both ways
// and every step of the plan keeps it; MPPI (a weighted mean of rate-clamped samples): within the
// limit, where the same controller without it moves faster both ways.
struct Moves {
  double up = 0.0, down = 0.0;  // largest rise and fall of any roller's torque in one period
};
Moves moves(const std::vector<Eigen::VectorXd>& us, const Eigen::VectorXd& u_start) {
  Moves m;
  Eigen::VectorXd prev = u_start;
  for (const auto& u : us) {
    m.up = std::max(m.up, (u - prev).maxCoeff());
    m.down = std::max(m.down, (prev - u).maxCoeff());
    prev = u;
  }
  return m;
}

TEST(LimitsBothSides, RateLimitsOfLmpcAndMppi) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const LineModel model(sc.line);
  const Eigen::VectorXd ueq = sc.reference().at(0.0).u_eq;
  const double rate = 30.0, step = rate * sc.dt;  // [N m/s], 0.3 N m per period
  {
    r2r::LmpcSettings s;
    s.rate_limit = {rate};
    r2r::LmpcController c(model, sc.dt, s);
    const LineModel m(sc.line);
    const r2r::Reference ref = sc.reference();
    Eigen::VectorXd x = pushed_state(sc);
    std::vector<Eigen::VectorXd> us;
    for (int k = 0; k < 6; ++k) {
      std::vector<r2r::ReferencePoint> pts(static_cast<std::size_t>(c.horizon()), ref.at(0.0));
      us.push_back(c.step({0.0, &x, pts}).u);
      const Eigen::MatrixXd& p = c.diagnostics().plan;
      EXPECT_LT((p.row(0).transpose() - us.back()).cwiseAbs().maxCoeff(), 1e-12);
      for (int j = 1; j < p.rows(); ++j) EXPECT_LE((p.row(j) - p.row(j - 1)).cwiseAbs().maxCoeff(), step * (1 + 1e-6)) << j;
      x = m.step(x, us.back(), pts[0].v0, sc.dt);
    }
    const Moves mv = moves(us, ueq);
    EXPECT_NEAR(mv.up, step, 1e-6 * step) << "lmpc: the rate limit must bind upwards, exactly";
    EXPECT_NEAR(mv.down, step, 1e-6 * step) << "lmpc: the rate limit must bind downwards, exactly";
  }
  r2r::MppiSettings ms;
  ms.samples = 512;
  ms.horizon = 4;  // H = 5
  const r2r::CostSpec cost = r2r::CostSpec::quadratic(r2r::bryson_q(6, 30.0, 3e5, 0.01, 1.0));
  r2r::MppiController free(model, sc.dt, ms, cost);
  const Moves mf = moves(emitted(free, sc, 6), ueq);
  ASSERT_GT(mf.up, 2 * step);
  ASSERT_GT(mf.down, 2 * step);
  ms.rate_limit = {rate};
  r2r::MppiController lim(model, sc.dt, ms, cost);
  const Moves ml = moves(emitted(lim, sc, 6), ueq);
  EXPECT_LE(ml.up, step * (1 + 1e-9)) << "mppi: too fast upwards";
  EXPECT_LE(ml.down, step * (1 + 1e-9)) << "mppi: too fast downwards";
  EXPECT_GT(ml.up, 0.3 * step);
  EXPECT_GT(ml.down, 0.3 * step);
}

// LMPC tension limits (exact-penalty slacks): with t_min < T_ref < t_max and a state above t_max
// on one span and below t_min on another, the penalty cuts the predicted excursion past each
// limit (predicted by the independent oracle from the sent plan).
TEST(LimitsBothSides, LmpcTensionLimitsCutBothExcursions) {
  const r2r::Scenario sc = r2r::paper_speed_up();  // every set-point 30 N
  const LineModel model(sc.line);
  const r2r::Reference ref = sc.reference();
  std::vector<r2r::ReferencePoint> pts(10, ref.at(0.0));
  Eigen::VectorXd x = pts[0].x();
  x(1) += 4.0;  // span 2 above t_max
  x(3) -= 4.0;  // span 4 below t_min
  auto excursions = [&](double weight) {
    r2r::LmpcSettings s;
    s.t_min = 28.0;
    s.t_max = 32.0;
    s.limit_weight = weight;
    r2r::LmpcController c(model, sc.dt, s);
    EXPECT_EQ(c.step({0.0, &x, pts}).status, r2r::ControlStatus::kOk);
    const auto pred = r2r::test::lmpc_prediction(model, sc.dt, x, pts, s.horizon, c.q_diag(), c.r_diag(), s.terminal_weight);
    const Eigen::VectorXd e = pred.errors(pred.du_of(c.diagnostics().plan));
    double above = 0.0, below = 0.0;
    for (int k = 0; k < s.horizon; ++k)
      for (int i = 0; i < 6; ++i) {
        const double T = pts[0].T(i) + e(k * 12 + i);
        above += std::max(0.0, T - s.t_max);
        below += std::max(0.0, s.t_min - T);
      }
    return std::pair{above, below};
  };
  const auto [above0, below0] = excursions(0.0);
  const auto [above1, below1] = excursions(3e3);
  ASSERT_GT(above0, 0.5);
  ASSERT_GT(below0, 0.5);
  EXPECT_LT(above1, 0.9 * above0) << "the upper limit did not act";
  EXPECT_LT(below1, 0.9 * below0) << "the lower limit did not act";
}

}  // namespace

namespace {

// The torque emitted by MPPI lies exactly within an active limit: the plan is stored as
// clamp(u) - u_eq, and u_eq + (clamp(u) - u_eq) once rounded an ulp past the limit (found by the
// RapidCheck property PropertyControllers.*; 22 of these 200 limits did). Fast and oracle.
TEST(LimitsBothSides, MppiTorqueExactlyWithinAnActiveLimit) {
  const LineModel model(LineParams::paper(1));
  const r2r::ReferencePoint p = [&] {
    const auto e = model.equilibrium(Eigen::VectorXd::Constant(1, 30.0), 0.01);
    r2r::ReferencePoint rp;
    rp.v0 = 0.01;
    rp.T = e.T;
    rp.v = e.v;
    rp.u_eq = e.u;
    return rp;
  }();
  const std::vector<r2r::ReferencePoint> window(4, p);
  Eigen::VectorXd x = p.x();
  const r2r::CostSpec cost = r2r::CostSpec::quadratic(r2r::bryson_q(1, 30.0, 3e5, 0.01, 1.0));
  int active = 0;
  for (int k = 0; k < 200; ++k) {
    const double hi = -4.0 + k * 1e-3 + 5.24e-6;
    r2r::MppiSettings s;
    s.samples = 64;
    s.horizon = 3;  // H = 4
    s.u_min = {hi - 1.0};
    s.u_max = {hi};
    r2r::MppiController fast(model, 0.01, s, cost);
    r2r::MppiReferenceController oracle(model, 0.01, s, cost);
    const double uf = fast.step({0.0, &x, window}).u[0], uo = oracle.step({0.0, &x, window}).u[0];
    EXPECT_LE(uf, hi) << std::setprecision(17) << "limit " << hi;
    EXPECT_LE(uo, hi) << std::setprecision(17) << "limit " << hi;
    EXPECT_GE(uf, hi - 1.0);
    EXPECT_GE(uo, hi - 1.0);
    active += uf > hi - 1e-9;
  }
  EXPECT_GT(active, 50) << "the upper limit must be active for many of the limits";
}

}  // namespace
