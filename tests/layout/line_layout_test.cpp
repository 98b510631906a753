// Line layouts (include/r2r/line_layout.hpp, docs/model.md "Line layouts"): each against a hand
// derivation and a limit case, the [layout.*] keys and their errors, layouts off = today's plant
// bit for bit, and every controller on each layout scenario with finite, in-limit torques.
#include <gtest/gtest.h>

#include "with_flags.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "model/plant_effects.hpp"
#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/scenario_writer.hpp"
#include "r2r/plant.hpp"
#include "r2r/simulation.hpp"

namespace {

using r2r::LineEffects;
using r2r::LineLayout;
using r2r::LineModel;
using r2r::LineParams;
using r2r::detail::EffectsPlant;

constexpr double kPi = std::numbers::pi;

// A state z = [T, v, layout states...] of a 3-span Table-2 line (E A = 2400 N, L = 1 m, R = 0.04 m,
// J = 0.95 kg m^2, f = 10).
Eigen::VectorXd line_state(int nz) {
  Eigen::VectorXd z = Eigen::VectorXd::Zero(nz);
  z.head(6) << 30.0, 32.0, 28.0, 0.0101, 0.0102, 0.0103;
  return z;
}

// ---- dancer ---------------------------------------------------------------------------------------

LineLayout dancer_layout() {
  LineLayout ly;
  ly.dancer.span = 2;
  ly.dancer.mass = 5.0;
  ly.dancer.damping = 200.0;
  ly.dancer.stiffness = 500.0;
  ly.dancer.load = 70.0;
  ly.dancer.travel = 0.05;
  return ly;
}

// Hand derivation: with x = 0.01 m, x' = 0.002 m/s on span 2 (T_1 = 30, T_2 = 32, v_1 = 0.0101,
// v_2 = 0.0102):
//   L(x) T_2' = 2400 (1e-4) + 30 (0.0101) - 32 (0.0102) + (2400 + 32) 2 (0.002)
//             = 0.24 + 0.303 - 0.3264 + 9.728 = 9.9446,   L(x) = 1 + 0.02 = 1.02
//   m x''     = 70 - 64 - 200 (0.002) - 500 (0.01) = 0.6  ->  x'' = 0.12
// and every other row is the plain line's.
TEST(LineLayout, DancerHandDerivation) {
  const LineModel m(LineParams::paper(3));
  EffectsPlant ep(m, LineEffects{}, true, 1, false, 1, dancer_layout());
  const int o = ep.layout_offset();
  ASSERT_EQ(o, 6);
  Eigen::VectorXd z = line_state(8);
  z[o] = 0.01;
  z[o + 1] = 0.002;
  const Eigen::VectorXd u = Eigen::VectorXd::Constant(3, 0.3);
  Eigen::VectorXd dz;
  ep.derivative(z, u, 0.01, dz);
  EXPECT_NEAR(dz[1], 9.9446 / 1.02, 1e-12);
  EXPECT_NEAR(dz[o], 0.002, 1e-15);
  EXPECT_NEAR(dz[o + 1], 0.12, 1e-12);
  const Eigen::VectorXd plain = m.drift(z.head(6), u, 0.01);
  for (int r : {0, 2, 3, 4, 5}) EXPECT_NEAR(dz[r], plain[r], 1e-12 * (1.0 + std::abs(plain[r]))) << r;
}

// Limit case: the arm locked (at rest at x = 0 with 2 T = F, or a mass -> infinity) is the plain span.
TEST(LineLayout, DancerLockedArmIsThePlainSpan) {
  const LineModel m(LineParams::paper(3));
  LineLayout ly = dancer_layout();
  ly.dancer.load = 64.0;  // 2 T_2
  EffectsPlant ep(m, LineEffects{}, true, 1, false, 1, ly);
  const Eigen::VectorXd z = line_state(8);
  const Eigen::VectorXd u = Eigen::VectorXd::Constant(3, 0.3);
  Eigen::VectorXd dz;
  ep.derivative(z, u, 0.01, dz);
  const Eigen::VectorXd plain = m.drift(z.head(6), u, 0.01);
  for (int r = 0; r < 6; ++r) EXPECT_NEAR(dz[r], plain[r], 1e-13 * (1.0 + std::abs(plain[r]))) << r;
  EXPECT_EQ(dz[7], 0.0);

  // A heavy arm (1e12 kg) over 2 s of an off-equilibrium torque: the trajectory of the plain line.
  r2r::PlantOptions with, without;
  with.integrator = without.integrator = r2r::Integrator::kRk4;
  with.substeps = without.substeps = 5;
  with.noise = without.noise = false;
  with.layout = dancer_layout();
  with.layout.dancer.mass = 1e12;
  r2r::Plant a(m.params(), with), b(m.params(), without);
  const Eigen::VectorXd x0 = m.equilibrium(Eigen::VectorXd::Constant(3, 30.0), 0.01).x();
  a.reset(x0);
  b.reset(x0);
  const Eigen::VectorXd uu = m.equilibrium_torque(x0.head(3), x0.tail(3)) + Eigen::VectorXd::Constant(3, 0.05);
  double worst = 0.0;
  for (int k = 0; k < 200; ++k) {
    a.advance(uu, 0.01, 0.01);
    b.advance(uu, 0.01, 0.01);
    worst = std::max(worst, (a.state() - b.state()).cwiseAbs().maxCoeff());
  }
  EXPECT_GT((b.state() - x0).cwiseAbs().maxCoeff(), 1e-3);  // the line did move
  EXPECT_LT(worst, 1e-6);
  ASSERT_EQ(a.layout_output_names(), std::vector<std::string>{"dancer_x"});
  EXPECT_LT(std::abs(a.layout_outputs()[0]), 1e-9);
}

// The end stops hold the arm within +-travel, and at rest the arm balances 2 T = F - k x.
TEST(LineLayout, DancerEndStopsAndRest) {
  const LineModel m(LineParams::paper(3));
  r2r::PlantOptions o;
  o.integrator = r2r::Integrator::kRk4;
  o.substeps = 10;
  o.noise = false;
  o.layout = dancer_layout();
  o.layout.dancer.load = 2000.0;  // far more than 2 T even with the span stretched by 2 travel: the arm hits its stop
  o.layout.dancer.stiffness = 0.0;
  r2r::Plant p(m.params(), o);
  const Eigen::VectorXd x0 = m.equilibrium(Eigen::VectorXd::Constant(3, 30.0), 0.01).x();
  p.reset(x0);
  const Eigen::VectorXd u = m.equilibrium_torque(x0.head(3), x0.tail(3));
  double x_max = 0.0;
  for (int k = 0; k < 20; ++k) {
    p.advance(u, 0.01, 0.01);
    x_max = std::max(x_max, p.layout_outputs()[0]);
  }
  EXPECT_EQ(x_max, 0.05);  // reached, never passed
  EXPECT_TRUE(p.state().allFinite());

  // The scenario: the arm settles where 2 T_3 = F - k x (any controller; here the PI).
  r2r::io::ScenarioFile f = r2r::io::load_scenario(std::string(R2R_SOURCE_DIR) + "/scenarios/real-dancer.toml");
  f.scenario.duration = 4.0;
  auto c = r2r::io::make_controller("pi", f);
  const r2r::Trajectory tr = r2r::run_closed_loop(f.scenario, *c);
  const int last = tr.steps() - 1;
  ASSERT_EQ(tr.layout_names, std::vector<std::string>{"dancer_x"});
  const double x = tr.layout(last, 0), t3 = tr.x(last, 2);
  EXPECT_LT(std::abs(x), 0.05);
  EXPECT_GT(std::abs(x), 1e-3);  // the set-point step moved the arm
  EXPECT_NEAR(2.0 * t3, 60.0 - 500.0 * x, 0.5);
  const std::string csv = r2r::io::trajectory_csv(tr);
  EXPECT_NE(csv.substr(0, csv.find('\n')).find(",dancer_x"), std::string::npos);
}

// ---- tension-controlled unwind ----------------------------------------------------------------------

LineLayout unwind_layout() {
  LineLayout ly;
  ly.unwind.enabled = true;
  ly.unwind.radius = 0.2;
  ly.unwind.core_radius = 0.04;
  ly.unwind.core_inertia = 0.05;
  ly.unwind.thickness = 1e-3;
  ly.unwind.density = 1000.0;
  ly.unwind.width = 0.1;
  ly.unwind.friction = 2.0;
  ly.unwind.bandwidth = 40.0;
  ly.unwind.damping_ratio = 0.7;
  ly.unwind.integral_time = 0.5;
  return ly;
}

// Hand derivation at v_0 = 0.0099, R_0 = 0.15, int e = 0.4 N s, T_1 = 30 (set-point 30, from the
// reset state), v_1 = 0.0101:
//   J = 0.05 + pi/2 1000 0.1 (0.15^4 - 0.04^4),  R' = -1e-3 v_0 / (2 pi 0.15),  J' = 2 pi 1000 0.1 R^3 R'
//   w_n = R sqrt(2400 / J),  w_e = max(40, w_n),  de = T_1' = 2400 (v_1 - v_0) - 30 v_1,
//   u_0 = f v_0 / R - R 30 + R ((w_e/w_n)^2 0 + 2 0.7 w_e / w_n^2 de + (w_e/w_n)^2 0.4 / 0.5)
//   v_0' = (R^2 T_1 - f v_0 + R u_0 - J' v_0) / J + v_0 R' / R,  (int e)' = T_1 - 30 = 0
// and span 1 reads v_0 from the unwind: T_1' = (2400 (v_1 - v_0) - T_1 v_1) / 1.
TEST(LineLayout, UnwindHandDerivation) {
  const LineModel m(LineParams::paper(3));
  EffectsPlant ep(m, LineEffects{}, true, 1, false, 1, unwind_layout());
  ep.reset(line_state(6));
  const int o = ep.layout_offset();
  Eigen::VectorXd z = ep.extended();
  ASSERT_EQ(z.size(), 9);
  z[o] = 0.0099;
  z[o + 1] = 0.15;
  z[o + 2] = 0.4;
  const Eigen::VectorXd u = Eigen::VectorXd::Constant(3, 0.3);
  Eigen::VectorXd dz;
  ep.derivative(z, u, 0.5 /* ignored: the unwind's speed is its state */, dz);
  const double R = 0.15, v = 0.0099;
  const double J = 0.05 + kPi / 2 * 1000.0 * 0.1 * (std::pow(R, 4) - std::pow(0.04, 4));
  const double Rd = -1e-3 * v / (2 * kPi * R), Jd = 2 * kPi * 1000.0 * 0.1 * R * R * R * Rd;
  const double wn = R * std::sqrt(2400.0 / J), de = 2400.0 * (0.0101 - v) - 30.0 * 0.0101;  // T_1', eq. (1)
  const double we = std::max(40.0, wn);
  EXPECT_GT(we, wn);  // the proportional path is exercised
  const double u0 = 2.0 * v / R - R * 30.0 + R * (1.4 * we / (wn * wn) * de + (we / wn) * (we / wn) * 0.4 / 0.5);
  EXPECT_NEAR(dz[o], (R * R * 30.0 - 2.0 * v + R * u0 - Jd * v) / J + v * Rd / R, 1e-12);
  EXPECT_NEAR(dz[o + 1], Rd, 1e-18);
  EXPECT_EQ(dz[o + 2], 0.0);
  EXPECT_NEAR(dz[0], 2400.0 * (0.0101 - v) - 30.0 * 0.0101, 1e-12);
  EXPECT_NEAR(ep.unwind_torque(z), u0, 1e-12);
}

// Limit case: with a web of no thickness (constant radius) the equilibrium of eq. (15) is a rest
// point of the loop; and a set-point step on span 1 settles on the new tension, the unwind at the
// speed eq. (15) gives for it (the unwind follows, roller 1 holds the speed).
TEST(LineLayout, UnwindHoldsItsTensionSetPoint) {
  LineParams one = LineParams::paper(1);
  const LineModel m(one);
  LineLayout ly = unwind_layout();
  ly.unwind.thickness = 1e-15;
  EffectsPlant ep(m, LineEffects{}, true, 1, false, 1, ly);
  const Eigen::VectorXd x0 = m.equilibrium(Eigen::VectorXd::Constant(1, 30.0), 0.05).x();
  ep.reset(x0);
  EXPECT_NEAR(ep.extended()[ep.layout_offset()], 0.05, 1e-15);
  Eigen::VectorXd dz;
  const Eigen::VectorXd ueq = m.equilibrium_torque(x0.head(1), x0.tail(1));
  ep.derivative(ep.extended(), ueq, 0.0, dz);
  EXPECT_LT(dz.cwiseAbs().maxCoeff(), 1e-12);

  r2r::PlantOptions o;
  o.integrator = r2r::Integrator::kRk4;
  o.substeps = 10;
  o.noise = false;
  o.layout = unwind_layout();
  r2r::Plant p(one, o);
  p.reset(x0);
  const double v1 = x0[1];
  // Roller 1 (the only one) holds its speed at T_1 = 36: u = f v / R + R 36.
  const Eigen::VectorXd u = Eigen::VectorXd::Constant(1, 10.0 * v1 / 0.04 + 0.04 * 36.0);
  p.set_layout_reference(Eigen::VectorXd::Constant(1, 36.0), x0.tail(1));
  for (int k = 0; k < 800; ++k) p.advance(u, 0.05, 0.01);
  EXPECT_NEAR(p.state()[0], 36.0, 0.05);
  EXPECT_NEAR(p.state()[1], v1, 1e-4);
  const std::vector<std::string> names = p.layout_output_names();
  ASSERT_EQ(names, (std::vector<std::string>{"unwind_v", "unwind_R", "unwind_u"}));
  EXPECT_NEAR(p.layout_outputs()[0], v1 * (2400.0 - 36.0) / 2400.0, 1e-4);
  EXPECT_LT(p.layout_outputs()[1], 0.2);  // the roll paid out
}

// ---- tension-controlled rewind ------------------------------------------------------------------

// Hand derivation (no [effects.rewind]: R_3 = 0.04, J_3 = 0.95): int e = -0.2, T_3 = 28, set-point
// 30, v_3 = 0.0103, v_2 = 0.0102:  w_n = 0.04 sqrt(2400 / 0.95), de = T_3' = 2400 (1e-4) + 32 v_2 - 28 v_3,
//   w_e = 20 (the default bandwidth, > w_n), k = (w_e / w_n)^2,
//   u_3 = 10 v_3 / 0.04 + 0.04 30 - 0.04 ((k - 1)(28 - 30) + 2 0.7 w_e / w_n^2 de + k (-0.2) / 1),
//   v_3' = (-R^2 T_3 - f v_3 + R u_3) / J
// whatever the controllers' command u_3; (int e)' = T_3 - 30 = -2.
TEST(LineLayout, RewindLoopHandDerivation) {
  const LineModel m(LineParams::paper(3));
  LineLayout ly;
  ly.rewind.enabled = true;
  EffectsPlant ep(m, LineEffects{}, true, 1, false, 1, ly);
  Eigen::VectorXd x0 = line_state(6);
  x0[2] = 30.0;
  ep.reset(x0);  // set-points from the reset state: T_ref = (30, 32, 30)
  const int o = ep.layout_offset();
  Eigen::VectorXd z = line_state(7);
  z[o] = -0.2;
  Eigen::VectorXd dz, dz2;
  ep.derivative(z, Eigen::VectorXd::Constant(3, 0.3), 0.01, dz);
  ep.derivative(z, Eigen::VectorXd::Constant(3, -7.0), 0.01, dz2);
  const double wn = 0.04 * std::sqrt(2400.0 / 0.95), de = 2400.0 * (0.0103 - 0.0102) + 32.0 * 0.0102 - 28.0 * 0.0103;
  const double k = (20.0 / wn) * (20.0 / wn);
  const double u3 = 10.0 * 0.0103 / 0.04 + 0.04 * 30.0 - 0.04 * ((k - 1.0) * (28.0 - 30.0) + 1.4 * 20.0 / (wn * wn) * de - k * 0.2);
  EXPECT_NEAR(dz[5], (-0.0016 * 28.0 - 10.0 * 0.0103 + 0.04 * u3) / 0.95, 1e-12);
  EXPECT_EQ(dz[5], dz2[5]);  // the command for roller 3 is not applied
  EXPECT_NE(dz[4], dz2[4]);  // roller 2's is
  EXPECT_NEAR(dz[o], -2.0, 1e-12);
}

// Limit case: a one-span line with a speed-controlled unwind; the rewind's loop settles on a new
// tension set-point, the rewind at the speed of eq. (15).
TEST(LineLayout, RewindLoopHoldsItsTensionSetPoint) {
  const LineParams one = LineParams::paper(1);
  const LineModel m(one);
  r2r::PlantOptions o;
  o.integrator = r2r::Integrator::kRk4;
  o.substeps = 10;
  o.noise = false;
  o.layout.rewind.enabled = true;
  o.effects.rewind.enabled = true;  // with the wound roll: radius and inertia grow
  o.effects.rewind.thickness = 1e-4;
  r2r::Plant p(one, o);
  const Eigen::VectorXd x0 = m.equilibrium(Eigen::VectorXd::Constant(1, 30.0), 0.05).x();
  p.reset(x0);
  p.set_layout_reference(Eigen::VectorXd::Constant(1, 24.0), x0.tail(1));
  const Eigen::VectorXd u = Eigen::VectorXd::Constant(1, 1e6);  // ignored
  for (int k = 0; k < 800; ++k) p.advance(u, 0.05, 0.01);
  EXPECT_NEAR(p.state()[0], 24.0, 0.05);
  EXPECT_NEAR(p.state()[1], 0.05 * 2400.0 / (2400.0 - 24.0), 1e-5);
  EXPECT_GT(p.rewind_radius(), 0.04);
  ASSERT_EQ(p.layout_output_names(), std::vector<std::string>{"rewind_u"});
  EXPECT_LE(std::abs(p.layout_outputs()[0]), 50.0);
}

// ---- lead roll in speed mode --------------------------------------------------------------------

// Hand derivation (lead roll 2, w_s = 20): v_ref,2 = 0.0102 (reset state), v_2 = 0.0105, int e = 1e-3:
//   u_2 = 10 v_2 / 0.04 + (0.95 / 0.04) (20 (0.0102 - 0.0105) + 100 1e-3),
//   v_2' = (0.0016 (T_3 - T_2) - 10 v_2 + 0.04 u_2) / 0.95, (int e)' = -3e-4.
TEST(LineLayout, LeadRollHandDerivation) {
  const LineModel m(LineParams::paper(3));
  LineLayout ly;
  ly.lead.roller = 2;
  ly.lead.bandwidth = 20.0;
  EffectsPlant ep(m, LineEffects{}, true, 1, false, 1, ly);
  ep.reset(line_state(6));
  const int o = ep.layout_offset();
  Eigen::VectorXd z = line_state(7);
  z[4] = 0.0105;
  z[o] = 1e-3;
  Eigen::VectorXd dz, dz2;
  ep.derivative(z, Eigen::VectorXd::Constant(3, 0.3), 0.01, dz);
  ep.derivative(z, Eigen::VectorXd::Constant(3, 9.0), 0.01, dz2);
  const double u2 = 10.0 * 0.0105 / 0.04 + (0.95 / 0.04) * (20.0 * (0.0102 - 0.0105) + 100.0 * 1e-3);
  EXPECT_NEAR(dz[4], (0.0016 * (28.0 - 32.0) - 10.0 * 0.0105 + 0.04 * u2) / 0.95, 1e-12);
  EXPECT_EQ(dz[4], dz2[4]);
  EXPECT_NEAR(dz[o], -3e-4, 1e-15);
}

// Limit case: the stiffer the speed loop, the closer the roller runs to its prescribed speed
// (w_s -> infinity: a prescribed speed); the error through a speed ramp falls like 1 / w_s.
TEST(LineLayout, StiffLeadRollPrescribesItsSpeed) {
  const LineModel m(LineParams::paper(3));
  auto worst = [&](double ws) {
    r2r::PlantOptions o;
    o.integrator = r2r::Integrator::kRk4;
    o.substeps = 40;
    o.noise = false;
    o.layout.lead.roller = 2;
    o.layout.lead.bandwidth = ws;
    o.layout.lead.torque_max = 1e3;
    r2r::Plant p(m.params(), o);
    const Eigen::VectorXd x0 = m.equilibrium(Eigen::VectorXd::Constant(3, 30.0), 0.01).x();
    p.reset(x0);
    double e = 0.0;
    for (int k = 0; k < 200; ++k) {
      const double v0 = 0.01 + 0.05 * std::min(1.0, k * 0.01);  // a 1 s ramp to 0.06 m/s
      const r2r::Equilibrium eq = m.equilibrium(Eigen::VectorXd::Constant(3, 30.0), v0);
      p.set_layout_reference(eq.T, eq.v);
      p.advance(eq.u, v0, 0.01);
      e = std::max(e, std::abs(p.state()[4] - eq.v[1]));
    }
    return e;
  };
  const double soft = worst(20.0), stiff = worst(400.0);
  EXPECT_GT(soft, 0.0);
  EXPECT_LT(stiff, soft / 8.0);
  EXPECT_LT(stiff, 1e-3);
}

// ---- files, keys, bit for bit, every controller -------------------------------------------------

std::string error_of(const std::string& text) {
  try {
    (void)r2r::io::parse_scenario(text, "ly.toml");
  } catch (const r2r::ConfigError& e) {
    return e.what();
  }
  return "";
}

const char* kHead = "[line]\nn = 3\n[simulation]\nduration = 0.2\nevent_time = 0.1\n[reference]\nv0 = 0.01\ntension = 30\n";

TEST(LineLayout, KeysAndErrors) {
  const std::string h = kHead;
  auto f = r2r::io::parse_scenario(h + "[layout.dancer]\nspan = 2\n[layout.lead]\nroller = 3\n[layout.unwind]\n", "ly.toml");
  EXPECT_EQ(f.scenario.plant.layout.dancer.load, 60.0);  // 2 x 30 N
  EXPECT_TRUE(f.scenario.plant.layout.unwind.enabled);
  EXPECT_EQ(f.scenario.plant.layout.lead.roller, 3);
  EXPECT_NE(error_of(h + "[layout.dancer]\nspan = 4\n").find("layout.dancer.span"), std::string::npos);
  EXPECT_NE(error_of(h + "[layout.dancer]\nmass = 4\n").find("layout.dancer.span: is required"), std::string::npos);
  EXPECT_NE(error_of(h + "[layout.dancer]\nspan = 1\ntravel = 0.3\n").find("layout.dancer.travel"), std::string::npos);
  EXPECT_NE(error_of(h + "[layout.dancer]\nspan = 1\nposition = 0.06\n").find("layout.dancer.position"), std::string::npos);
  EXPECT_NE(error_of(h + "[layout.unwind]\nradius = 0.01\n").find("layout.unwind.radius"), std::string::npos);
  EXPECT_NE(error_of(h + "[layout.unwind]\ndamping_ratio = 0\n").find("layout.unwind.damping_ratio"), std::string::npos);
  EXPECT_NE(error_of(h + "[layout.lead]\nroller = 2\n[effects.backlash]\nrollers = [2]\n").find("layout.lead.roller"),
            std::string::npos);
  EXPECT_NE(error_of(h + "[layout.lead]\nroller = 3\n[layout.rewind]\n").find("layout.lead.roller"), std::string::npos);
  EXPECT_NE(error_of(h + "[layout.lead]\nroller = 1\nbandwith = 3\n").find("unknown key"), std::string::npos);
  EXPECT_NE(error_of(h + "[layout.dancr]\n").find("unknown key"), std::string::npos);
  // The written scenario reads back with the same layout.
  const std::string text = r2r::io::scenario_to_toml(f.scenario, "");
  const auto back = r2r::io::parse_scenario(text, "back.toml");
  EXPECT_EQ(back.scenario.plant.layout.dancer.load, 60.0);
  EXPECT_EQ(back.scenario.plant.layout.lead.roller, 3);
  EXPECT_TRUE(back.scenario.plant.layout.unwind.enabled);
}

// A layout given but off is the plant of today bit for bit (the paper's plant: no extended state).
TEST(LineLayout, OffIsBitForBit) {
  const std::string base = std::string(kHead) + "[plant]\nintegrator = \"rk4\"\nsubsteps = 4\n";
  const auto a = r2r::io::parse_scenario(base, "a.toml");
  const auto b = r2r::io::parse_scenario(base + "[layout.unwind]\nenabled = false\n[layout.rewind]\nenabled = false\n", "b.toml");
  EXPECT_FALSE(b.scenario.plant.layout.any());
  const r2r::Trajectory ta = r2r::run_closed_loop(a.scenario, *r2r::io::make_controller("pi", a));
  const r2r::Trajectory tb = r2r::run_closed_loop(b.scenario, *r2r::io::make_controller("pi", b));
  EXPECT_EQ(ta.x, tb.x);
  EXPECT_EQ(ta.u, tb.u);
  EXPECT_TRUE(tb.layout_names.empty());
  EXPECT_EQ(r2r::io::trajectory_csv(ta), r2r::io::trajectory_csv(tb));
}

// Every controller on each layout scenario (1 s, MPPI with few samples): finite torques within the
// controllers' limits, the local loops within theirs, the dancer within its stops.
TEST(LineLayout, EveryControllerRunsOnEachLayoutScenario) {
  for (const char* name : {"real-dancer.toml", "real-unwind.toml", "real-rewind-tension.toml", "real-lead-roll.toml"}) {
    r2r::io::ScenarioFile f = r2r::io::load_scenario(std::string(R2R_SOURCE_DIR) + "/scenarios/" + name);
    f.scenario.duration = 1.5;
    const auto ov = [](const auto& file) { return r2r_test::with_flags(file, {{"samples", "128"}}); };
    for (const char* kind : {"pi", "lmpc", "lmpc-l1", "mppi", "mppi+kf"}) {
      const r2r::Trajectory tr = r2r::run_closed_loop(f.scenario, *r2r::io::make_controller(kind, ov(f)));
      const std::string what = std::string(name) + " " + kind;
      EXPECT_TRUE(tr.u.allFinite()) << what;
      EXPECT_LE(tr.u.cwiseAbs().maxCoeff(), 50.0 + 1e-9) << what;
      EXPECT_TRUE(tr.x.allFinite()) << what;
      ASSERT_FALSE(tr.layout_names.empty()) << what;
      EXPECT_TRUE(tr.layout.allFinite()) << what;
      for (std::size_t j = 0; j < tr.layout_names.size(); ++j) {
        const double worst = tr.layout.col(static_cast<Eigen::Index>(j)).cwiseAbs().maxCoeff();
        const std::string& c = tr.layout_names[j];
        if (c == "dancer_x") {
          EXPECT_LE(worst, f.scenario.plant.layout.dancer.travel) << what;
        }
        if (c.size() > 2 && c.substr(c.size() - 2) == "_u") {
          EXPECT_LE(worst, 50.0) << what << " " << c;
        }
      }
      // No divergence: every tension within 40 N of its set-point (the controllers meet the layout
      // as model error; with a lead roll the span upstream of it settles off its set-point).
      EXPECT_LT((tr.x.leftCols(6) - tr.x_ref.leftCols(6)).cwiseAbs().maxCoeff(), 40.0) << what;
    }
  }
}

}  // namespace
