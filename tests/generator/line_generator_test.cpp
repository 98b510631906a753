// The line generator (r2r::generate_line): parameter ranges, events, determinism per seed, and the
// TOML writer's round trip through the scenario reader.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "r2r/error.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/scenario_writer.hpp"
#include "r2r/line_generator.hpp"

namespace {

using r2r::LineEvent;
using r2r::LineGeneratorSettings;

LineGeneratorSettings settings(int n, LineEvent e, std::uint64_t seed) {
  LineGeneratorSettings s;
  s.spans = n;
  s.event = e;
  s.seed = seed;
  return s;
}

void expect_around(const std::vector<double>& v, double nominal, const char* name) {
  for (const double x : v) {
    EXPECT_GE(x, nominal * (1.0 - r2r::kGeneratorSpread)) << name;
    EXPECT_LE(x, nominal * (1.0 + r2r::kGeneratorSpread)) << name;
  }
  // Heterogeneous: the draws differ and fill the range reasonably.
  const auto [mn, mx] = std::minmax_element(v.begin(), v.end());
  if (v.size() >= 24) {
    EXPECT_GT(*mx - *mn, 0.5 * 2 * r2r::kGeneratorSpread * nominal) << name;
  }
}

bool same(const r2r::Schedule& a, const r2r::Schedule& b) { return a.times() == b.times() && a.values() == b.values(); }

TEST(LineGenerator, ParametersWithinTwentyPercentOfTable2) {
  for (const int n : {1, 6, 7, 48, 200})
    for (const std::uint64_t seed : {1u, 2u, 99u}) {
      const r2r::Scenario sc = r2r::generate_line(settings(n, LineEvent::tension_step, seed));
      ASSERT_EQ(sc.line.n(), n);
      expect_around(sc.line.E, 200e6, "E");
      expect_around(sc.line.A, 1.2e-5, "A");
      expect_around(sc.line.L, 1.0, "L");
      expect_around(sc.line.R, 0.04, "R");
      expect_around(sc.line.J, 0.95, "J");
      expect_around(sc.line.f, 10.0, "f");
      expect_around(sc.line.b, 0.01, "b");
      EXPECT_EQ(sc.plant.seed, seed);
      EXPECT_DOUBLE_EQ(sc.dt, 0.01);
      EXPECT_DOUBLE_EQ(sc.event_time, 0.5);
      EXPECT_GT(sc.duration, sc.event_time);
    }
}

TEST(LineGenerator, TensionStepOneSpanInSixStepsMidRun) {
  for (const int n : {1, 5, 6, 13, 100}) {
    const r2r::Scenario sc = r2r::generate_line(settings(n, LineEvent::tension_step, 7));
    int stepped = 0;
    std::vector<int> per_block((n + 5) / 6, 0);
    for (int i = 0; i < n; ++i) {
      const auto& s = sc.tension[static_cast<std::size_t>(i)];
      if (s.values().size() == 2) {
        ++stepped;
        ++per_block[static_cast<std::size_t>(i / 6)];
        EXPECT_DOUBLE_EQ(s.at(0.49), 20.0);
        EXPECT_DOUBLE_EQ(s.at(0.5), 44.0);
      } else {
        EXPECT_GE(s.at(0.0), 24.0);
        EXPECT_LE(s.at(0.0), 40.0);
      }
    }
    EXPECT_EQ(stepped, (n + 5) / 6) << n;
    for (const int b : per_block) EXPECT_EQ(b, 1);
    EXPECT_DOUBLE_EQ(sc.v0.at(0.0), 0.01);
    EXPECT_DOUBLE_EQ(sc.v0.at(3.0), 0.01);
  }
}

TEST(LineGenerator, SpeedRampFromPaperSpeedsAndTorquesInsideLimits) {
  for (const std::uint64_t seed : {1u, 2u, 3u, 4u, 5u}) {
    const r2r::Scenario sc = r2r::generate_line(settings(200, LineEvent::speed_ramp, seed));
    EXPECT_DOUBLE_EQ(sc.v0.at(0.5), 0.01);
    EXPECT_NEAR(sc.v0.at(0.6), 0.055, 1e-12);
    EXPECT_DOUBLE_EQ(sc.v0.at(0.7), 0.10);
    const r2r::LineModel model(sc.line);
    for (const double t : {0.0, 0.6, 3.0}) {
      const r2r::ReferencePoint rp = sc.reference().at(t);
      EXPECT_LE(rp.u_eq.cwiseAbs().maxCoeff(), 0.9 * r2r::kGeneratorTorqueLimit);
      EXPECT_GE(rp.T.minCoeff(), 24.0);
      EXPECT_LE(rp.T.maxCoeff(), 36.0);
      EXPECT_LT((rp.T.array() / model.ea().array()).maxCoeff(), 0.05);  // far from E A
    }
  }
}

TEST(LineGenerator, DeterministicPerSeedAndDifferentAcrossSeeds) {
  const auto a = r2r::generate_line(settings(48, LineEvent::speed_ramp, 11));
  const auto b = r2r::generate_line(settings(48, LineEvent::speed_ramp, 11));
  const auto c = r2r::generate_line(settings(48, LineEvent::speed_ramp, 12));
  EXPECT_EQ(a.line.E, b.line.E);
  EXPECT_EQ(a.line.b, b.line.b);
  for (int i = 0; i < 48; ++i) EXPECT_TRUE(same(a.tension[i], b.tension[i]));
  EXPECT_EQ(r2r::io::scenario_to_toml(a), r2r::io::scenario_to_toml(b));
  EXPECT_NE(a.line.E, c.line.E);
  EXPECT_NE(r2r::io::scenario_to_toml(a), r2r::io::scenario_to_toml(c));
  // The event does not change the line drawn from a seed.
  const auto d = r2r::generate_line(settings(48, LineEvent::tension_step, 11));
  EXPECT_EQ(a.line.J, d.line.J);
}

TEST(LineGenerator, RejectsBadSpans) {
  EXPECT_THROW(r2r::generate_line(settings(0, LineEvent::tension_step, 1)), r2r::ConfigError);
  EXPECT_THROW(r2r::generate_line(settings(r2r::kMaxGeneratedSpans + 1, LineEvent::tension_step, 1)), r2r::ConfigError);
}

TEST(ScenarioWriter, GeneratedScenarioRoundTripsExactly) {
  for (const auto ev : {LineEvent::tension_step, LineEvent::speed_ramp}) {
    const auto sc = r2r::generate_line(settings(30, ev, 5));
    const std::string text = r2r::io::scenario_to_toml(sc, "round trip", "[cost]\ntension_weight = 3.0e5\n");
    const auto f = r2r::io::parse_scenario(text, "gen.toml");
    const auto& r = f.scenario;
    EXPECT_EQ(r.name, sc.name);
    EXPECT_EQ(r.line.E, sc.line.E);
    EXPECT_EQ(r.line.A, sc.line.A);
    EXPECT_EQ(r.line.L, sc.line.L);
    EXPECT_EQ(r.line.R, sc.line.R);
    EXPECT_EQ(r.line.J, sc.line.J);
    EXPECT_EQ(r.line.f, sc.line.f);
    EXPECT_EQ(r.line.b, sc.line.b);
    EXPECT_EQ(r.dt, sc.dt);
    EXPECT_EQ(r.duration, sc.duration);
    EXPECT_EQ(r.event_time, sc.event_time);
    EXPECT_EQ(r.plant.seed, sc.plant.seed);
    EXPECT_TRUE(same(r.v0, sc.v0));
    ASSERT_EQ(r.tension.size(), sc.tension.size());
    for (std::size_t i = 0; i < sc.tension.size(); ++i) EXPECT_TRUE(same(r.tension[i], sc.tension[i])) << i;
    // Writing what was read gives the same text (a fixed point).
    EXPECT_EQ(r2r::io::scenario_to_toml(r, "round trip", "[cost]\ntension_weight = 3.0e5\n"), text);
  }
}

TEST(ScenarioWriter, HandWrittenFeaturesRoundTrip) {
  r2r::Scenario sc = r2r::paper_tension_step();
  sc.name = "odd \"name\"\twith tab";
  sc.plant.integrator = r2r::Integrator::kRk4;
  sc.plant.substeps = 4;
  sc.plant.noise = false;
  r2r::LineParams plant = sc.line;
  plant.J[2] *= 1.1;
  sc.plant.params = plant;
  sc.tension[1] = r2r::Schedule({0.0, 1.0, 2.0}, {30.0, 35.0, 31.0});
  Eigen::VectorXd x0 = sc.initial_state();
  x0[0] += 1.0;
  sc.x0 = x0;
  const auto f = r2r::io::parse_scenario(r2r::io::scenario_to_toml(sc), "hand.toml");
  const auto& r = f.scenario;
  EXPECT_EQ(r.name, sc.name);
  EXPECT_EQ(r.plant.integrator, r2r::Integrator::kRk4);
  EXPECT_EQ(r.plant.substeps, 4);
  EXPECT_FALSE(r.plant.noise);
  ASSERT_TRUE(r.plant.params.has_value());
  EXPECT_EQ(r.plant.params->J, plant.J);
  EXPECT_TRUE(same(r.tension[1], sc.tension[1]));
  EXPECT_TRUE(same(r.tension[2], sc.tension[2]));
  ASSERT_TRUE(r.x0.has_value());
  EXPECT_EQ(*r.x0, x0);
}

}  // namespace
