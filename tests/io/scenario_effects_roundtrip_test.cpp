// scenario_to_toml writes the plant's line effects: a scenario with every effect on reads back
// with the same settings and the same plant trajectory (before, [effects.*] was dropped and the
// scenario read back as the ideal line; found by the RapidCheck round-trip work, issue 24).
#include <gtest/gtest.h>

#include "r2r/io/scenario_file.hpp"
#include "r2r/io/scenario_writer.hpp"
#include "r2r/simulation.hpp"

namespace {

r2r::Scenario with_every_effect() {
  r2r::Scenario sc = r2r::paper_tension_step();
  sc.duration = 0.7;
  r2r::LineEffects& fx = sc.plant.effects;
  fx.slack.enabled = true;
  fx.drive.rate_limit = {400.0, 300.0, 500.0, 450.0, 350.0, 250.0};
  fx.drive.lag = {0.004};
  fx.drive.delay = true;
  fx.measurement.tension_sigma = {0.05};
  fx.measurement.encoder_counts = {4096.0, 2048.0, 4096.0, 1024.0, 4096.0, 8192.0};
  fx.rewind.enabled = true;
  fx.rewind.thickness = 5e-5;
  fx.rewind.radius = 0.06;
  fx.backlash.rollers = {2, 4};
  fx.backlash.gap = 0.002;
  fx.backlash.stiffness = 800.0;
  fx.backlash.damping = 3.0;
  fx.backlash.motor_fraction = 0.2;
  fx.backlash.motor_encoder = true;
  return sc;
}

// A per-roller setting as the reader stores it: 1 entry means every roller.
std::vector<double> per_roller(const std::vector<double>& v, int n) {
  return v.size() == 1 ? std::vector<double>(static_cast<std::size_t>(n), v.front()) : v;
}

TEST(ScenarioWriter, LineEffectsRoundTrip) {
  const r2r::Scenario sc = with_every_effect();
  const std::string text = r2r::io::scenario_to_toml(sc, "every effect on");
  const r2r::Scenario back = r2r::io::parse_scenario(text, "roundtrip.toml").scenario;
  const r2r::LineEffects &a = sc.plant.effects, &b = back.plant.effects;
  EXPECT_EQ(b.slack.enabled, a.slack.enabled);
  EXPECT_EQ(per_roller(b.drive.rate_limit, 6), per_roller(a.drive.rate_limit, 6));
  EXPECT_EQ(per_roller(b.drive.lag, 6), per_roller(a.drive.lag, 6));
  EXPECT_EQ(b.drive.delay, a.drive.delay);
  EXPECT_EQ(per_roller(b.measurement.tension_sigma, 6), per_roller(a.measurement.tension_sigma, 6));
  EXPECT_EQ(per_roller(b.measurement.encoder_counts, 6), per_roller(a.measurement.encoder_counts, 6));
  EXPECT_EQ(b.rewind.enabled, a.rewind.enabled);
  EXPECT_EQ(b.rewind.thickness, a.rewind.thickness);
  EXPECT_EQ(b.rewind.density, a.rewind.density);
  EXPECT_EQ(b.rewind.width, a.rewind.width);
  EXPECT_EQ(b.rewind.core_radius, a.rewind.core_radius);
  EXPECT_EQ(b.rewind.core_inertia, a.rewind.core_inertia);
  EXPECT_EQ(b.rewind.radius, a.rewind.radius);
  EXPECT_EQ(b.backlash.rollers, a.backlash.rollers);
  EXPECT_EQ(b.backlash.gap, a.backlash.gap);
  EXPECT_EQ(b.backlash.stiffness, a.backlash.stiffness);
  EXPECT_EQ(b.backlash.damping, a.backlash.damping);
  EXPECT_EQ(b.backlash.motor_fraction, a.backlash.motor_fraction);
  EXPECT_EQ(b.backlash.motor_encoder, a.backlash.motor_encoder);
  // The same plant: open loop with the equilibrium torques, identical trajectories.
  const r2r::Trajectory ta = r2r::simulate_open_loop(sc, {}), tb = r2r::simulate_open_loop(back, {});
  EXPECT_EQ(ta.x, tb.x);
  // And not the ideal line's (the effects act in this run).
  r2r::Scenario ideal = sc;
  ideal.plant.effects = {};
  EXPECT_NE(r2r::simulate_open_loop(ideal, {}).x, ta.x);
  // Writing the read scenario again gives the same text.
  EXPECT_EQ(r2r::io::scenario_to_toml(back, "every effect on"), text);
}

TEST(ScenarioWriter, NoEffectsWritesNoEffectsSection) {
  const std::string text = r2r::io::scenario_to_toml(r2r::paper_tension_step(), "");
  EXPECT_EQ(text.find("[effects"), std::string::npos);
}

}  // namespace
