// Positive tests of the scenario reader: the shipped scenarios are exactly the paper's case
// studies as built in code (r2r::paper_tension_step / paper_speed_up), and the schema's forms
// (per-span arrays, EA, schedules, [plant.line] mismatch, [initial]) land in the Scenario.
#include <gtest/gtest.h>

#include <string>

#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/estimator_config.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/line_generator.hpp"
#include "r2r/simulation.hpp"

namespace {

using r2r::Scenario;

void expect_same_line(const r2r::LineParams& a, const r2r::LineParams& b) {
  EXPECT_EQ(a.E, b.E);
  EXPECT_EQ(a.A, b.A);
  EXPECT_EQ(a.L, b.L);
  EXPECT_EQ(a.R, b.R);
  EXPECT_EQ(a.J, b.J);
  EXPECT_EQ(a.f, b.f);
  EXPECT_EQ(a.b, b.b);
}

// Same data: line parameters, every schedule at every sample time (and just around the event, where
// a step schedule jumps), dt, duration, event time, plant options, initial state.
void expect_same_scenario(const Scenario& got, const Scenario& want) {
  EXPECT_EQ(got.name, want.name);
  expect_same_line(got.line, want.line);
  EXPECT_EQ(got.dt, want.dt);
  EXPECT_EQ(got.duration, want.duration);
  EXPECT_EQ(got.event_time, want.event_time);
  EXPECT_EQ(got.steps(), want.steps());
  EXPECT_EQ(got.preview, want.preview);
  EXPECT_EQ(got.plant.integrator, want.plant.integrator);
  EXPECT_EQ(got.plant.substeps, want.plant.substeps);
  EXPECT_EQ(got.plant.noise, want.plant.noise);
  EXPECT_EQ(got.plant.seed, want.plant.seed);
  EXPECT_EQ(got.plant.params.has_value(), want.plant.params.has_value());
  EXPECT_EQ(got.x0.has_value(), want.x0.has_value());
  ASSERT_EQ(got.tension.size(), want.tension.size());
  std::vector<double> times;
  for (int k = 0; k <= want.steps(); ++k) times.push_back(k * want.dt);
  for (double t : {-1.0, 0.4999999, 0.5, 0.5000001, 10.0}) times.push_back(t);
  for (double t : times) {
    SCOPED_TRACE(t);
    EXPECT_EQ(got.v0.at(t), want.v0.at(t));
    for (std::size_t i = 0; i < want.tension.size(); ++i) EXPECT_EQ(got.tension[i].at(t), want.tension[i].at(t)) << i;
  }
  const Eigen::VectorXd x_got = got.initial_state(), x_want = want.initial_state();
  ASSERT_EQ(x_got.size(), x_want.size());
  for (int j = 0; j < x_want.size(); ++j) EXPECT_EQ(x_got[j], x_want[j]) << j;
}

TEST(ScenarioFile, ShippedTensionStepIsPaperTensionStep) {
  const auto f = r2r::io::load_scenario(std::string(R2R_SOURCE_DIR) + "/scenarios/paper-tension-step.toml");
  expect_same_scenario(f.scenario, r2r::paper_tension_step());
  // Spot values from the paper, section 5.2: web 3 at 20 N before and 44 N from t = 0.5 s.
  EXPECT_EQ(f.scenario.tension[2].at(0.49), 20.0);
  EXPECT_EQ(f.scenario.tension[2].at(0.5), 44.0);
  EXPECT_EQ(f.scenario.tension[0].at(2.0), 28.0);
  EXPECT_EQ(f.scenario.tension[5].at(2.0), 32.0);
  EXPECT_EQ(f.scenario.v0.at(1.0), 0.01);
  EXPECT_EQ(f.scenario.steps(), 300);
  EXPECT_EQ(f.controllers.n, f.scenario.line.n());
}

TEST(ScenarioFile, ShippedSpeedUpIsPaperSpeedUp) {
  const auto f = r2r::io::load_scenario(std::string(R2R_SOURCE_DIR) + "/scenarios/paper-speed-up.toml");
  expect_same_scenario(f.scenario, r2r::paper_speed_up());
  // Section 5.3: v0 0.01 -> 0.10 m/s at t = 0.5 s, all webs 30 N.
  EXPECT_EQ(f.scenario.v0.at(0.49), 0.01);
  EXPECT_EQ(f.scenario.v0.at(0.5), 0.10);
  for (const auto& s : f.scenario.tension) EXPECT_EQ(s.at(1.0), 30.0);
}

TEST(ScenarioFile, DefaultsWhenSectionsAbsent) {
  // Only [reference] is required; everything else takes the Table 2 / Scenario defaults.
  const auto f = r2r::io::parse_scenario("[reference]\nv0 = 0.01\ntension = 30\n", "dir/minimal.toml");
  const Scenario& sc = f.scenario;
  EXPECT_EQ(sc.name, "minimal");  // file stem
  expect_same_line(sc.line, r2r::LineParams::paper(6));
  EXPECT_EQ(sc.dt, 0.01);
  EXPECT_EQ(sc.duration, 3.0);
  EXPECT_EQ(sc.event_time, 0.5);
  EXPECT_EQ(sc.plant.seed, 1u);
  EXPECT_TRUE(sc.plant.noise);
  EXPECT_EQ(sc.plant.integrator, r2r::Integrator::kEuler);
  EXPECT_EQ(sc.plant.substeps, 1);
  EXPECT_FALSE(sc.preview);
  EXPECT_FALSE(sc.x0.has_value());
}

TEST(ScenarioFile, PerSpanArraysAndScalars) {
  const std::string text =
      "[line]\n"
      "n = 3\n"
      "E = [1e8, 2e8, 3e8]\n"
      "A = 1e-5\n"
      "L = [1, 2.5, 3]\n"
      "R = [0.04, 0.05, 0.06]\n"
      "J = [1, 2, 3]\n"
      "f = 0\n"
      "b = [0, 0.01, 0.02]\n"
      "[reference]\nv0 = 0.02\ntension = [10, 20, 30]\n";
  const Scenario sc = r2r::io::parse_scenario(text, "arr.toml").scenario;
  EXPECT_EQ(sc.line.n(), 3);
  EXPECT_EQ(sc.line.E, (std::vector<double>{1e8, 2e8, 3e8}));
  EXPECT_EQ(sc.line.A, (std::vector<double>{1e-5, 1e-5, 1e-5}));
  EXPECT_EQ(sc.line.L, (std::vector<double>{1, 2.5, 3}));
  EXPECT_EQ(sc.line.R, (std::vector<double>{0.04, 0.05, 0.06}));
  EXPECT_EQ(sc.line.J, (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(sc.line.f, (std::vector<double>{0, 0, 0}));
  EXPECT_EQ(sc.line.b, (std::vector<double>{0, 0.01, 0.02}));
  ASSERT_EQ(sc.tension.size(), 3u);
  EXPECT_EQ(sc.tension[1].at(0.7), 20.0);
  EXPECT_EQ(sc.v0.at(0.0), 0.02);
}

TEST(ScenarioFile, EAKey) {
  // EA given directly is stored as E = EA, A = 1, so E*A is exactly the given value.
  const Scenario sc =
      r2r::io::parse_scenario("[line]\nn = 2\nEA = [2400, 1000]\n[reference]\nv0 = 0.01\ntension = [30, 999]\n", "ea.toml")
          .scenario;
  EXPECT_EQ(sc.line.E, (std::vector<double>{2400, 1000}));
  EXPECT_EQ(sc.line.A, (std::vector<double>{1, 1}));
  const r2r::LineModel model(sc.line);
  EXPECT_EQ(model.ea()[0], 2400.0);
  EXPECT_EQ(model.ea()[1], 1000.0);
}

TEST(ScenarioFile, PlantLineMismatch) {
  // [plant.line] overrides some parameters for the plant only; the rest come from [line].
  const std::string text =
      "[line]\nn = 6\nJ = 0.95\nL = 1.0\n"
      "[plant]\nintegrator = \"rk4\"\nsubsteps = 10\nnoise = false\n"
      "[plant.line]\nJ = 1.14\nL = [1, 1, 1.2, 1, 1, 1]\n"
      "[reference]\nv0 = 0.01\ntension = 30\n";
  const Scenario sc = r2r::io::parse_scenario(text, "mismatch.toml").scenario;
  EXPECT_EQ(sc.line.J, std::vector<double>(6, 0.95));  // the controllers' model is untouched
  EXPECT_EQ(sc.line.L, std::vector<double>(6, 1.0));
  ASSERT_TRUE(sc.plant.params.has_value());
  EXPECT_EQ(sc.plant.params->J, std::vector<double>(6, 1.14));
  EXPECT_EQ(sc.plant.params->L, (std::vector<double>{1, 1, 1.2, 1, 1, 1}));
  EXPECT_EQ(sc.plant.params->R, sc.line.R);
  EXPECT_EQ(sc.plant.params->E, sc.line.E);
  EXPECT_EQ(sc.plant.params->b, sc.line.b);
  EXPECT_EQ(sc.plant.integrator, r2r::Integrator::kRk4);
  EXPECT_EQ(sc.plant.substeps, 10);
  EXPECT_FALSE(sc.plant.noise);
}

TEST(ScenarioFile, ScheduleForms) {
  const std::string text =
      "[line]\nn = 3\n"
      "[simulation]\nduration = 4\n"
      "[reference]\n"
      "v0 = { times = [1, 2], values = [0.01, 0.05] }\n"
      "tension = [25, { step_at = 1.5, from = 20, to = 40 }, { times = [0, 1, 1, 3], values = [10, 20, 30, 30] }]\n";
  const Scenario sc = r2r::io::parse_scenario(text, "sched.toml").scenario;
  // Ramp: constant before the first and after the last point, linear between.
  EXPECT_EQ(sc.v0.at(0.0), 0.01);
  EXPECT_DOUBLE_EQ(sc.v0.at(1.5), 0.03);  // midpoint of 0.01 and 0.05
  EXPECT_EQ(sc.v0.at(3.0), 0.05);
  EXPECT_EQ(sc.tension[0].at(2.0), 25.0);
  EXPECT_EQ(sc.tension[1].at(1.4999), 20.0);
  EXPECT_EQ(sc.tension[1].at(1.5), 40.0);
  // Repeated time = jump: 10 -> 20 linear on [0, 1], 30 from t = 1 on.
  EXPECT_DOUBLE_EQ(sc.tension[2].at(0.5), 15.0);
  EXPECT_EQ(sc.tension[2].at(1.0), 30.0);
  EXPECT_EQ(sc.tension[2].at(5.0), 30.0);
}

TEST(ScenarioFile, SimulationKeys) {
  const std::string text =
      "name = \"x\"\ndescription = \"d\"\n"
      "[simulation]\ndt = 0.002\nduration = 1.5\nevent_time = 0.25\nseed = 42\npreview = true\n"
      "[reference]\nv0 = 0.01\ntension = 30\n";
  const Scenario sc = r2r::io::parse_scenario(text, "s.toml").scenario;
  EXPECT_EQ(sc.name, "x");
  EXPECT_EQ(sc.dt, 0.002);
  EXPECT_EQ(sc.duration, 1.5);
  EXPECT_EQ(sc.event_time, 0.25);
  EXPECT_EQ(sc.plant.seed, 42u);
  EXPECT_TRUE(sc.preview);
  EXPECT_EQ(sc.steps(), 750);  // 1.5 / 0.002
}

TEST(ScenarioFile, InitialGiven) {
  const std::string text =
      "[line]\nn = 2\n[reference]\nv0 = 0.01\ntension = 30\n"
      "[initial]\nstate = \"given\"\nT = [5, 6]\nv = [0.01, -0.02]\n";
  const Scenario sc = r2r::io::parse_scenario(text, "i.toml").scenario;
  ASSERT_TRUE(sc.x0.has_value());
  ASSERT_EQ(sc.x0->size(), 4);
  EXPECT_EQ((*sc.x0)[0], 5.0);
  EXPECT_EQ((*sc.x0)[1], 6.0);
  EXPECT_EQ((*sc.x0)[2], 0.01);
  EXPECT_EQ((*sc.x0)[3], -0.02);
  // state = "equilibrium" (the default) keeps x0 empty: the equilibrium of the t = 0 set-points.
  const Scenario eq =
      r2r::io::parse_scenario("[reference]\nv0 = 0.01\ntension = 30\n[initial]\nstate = \"equilibrium\"\n", "e.toml")
          .scenario;
  EXPECT_FALSE(eq.x0.has_value());
}

TEST(ScenarioFile, ControllerSectionsAreKeptForTheFactoryAndValidatedAtLoad) {
  // [mppi] etc. are read once, when the scenario loads, into plain settings the controller factory
  // builds from, and validated with the factory's rules then (issue 9: whichever command runs).
  const std::string text =
      "[reference]\nv0 = 0.01\ntension = 30\n[mppi]\nsamples = 64\n[cost]\nq_tension = 1\n[lmpc]\n[pi]\n";
  const auto f = r2r::io::parse_scenario(text, "c.toml");
  EXPECT_EQ(f.controllers.mppi.samples, 64);
  EXPECT_EQ(f.controllers.cost.q_tension, std::vector<double>(static_cast<std::size_t>(f.scenario.line.n()), 1.0));
  EXPECT_TRUE(f.controllers.has("lmpc"));
  EXPECT_FALSE(f.controllers.has("lmpc_l1"));
  EXPECT_FALSE(f.controllers.has("mppi.seed"));
  EXPECT_EQ(r2r::io::make_mppi_settings(f).samples, 64);
  EXPECT_THROW((void)r2r::io::parse_scenario(text + "q = 1\n", "c.toml"), r2r::ConfigError);  // [pi] q: unknown
}

// The controller sections are read once, for the scenario as read: a scenario edited to another span
// count without io::with_scenario is refused by the factory (not built with settings sized for the
// old line), and with_scenario reads them again for the new one, from the file's text and its keys.
TEST(ScenarioFile, SettingsAreReadForTheLineAndWithScenarioReadsThemAgain) {
  const auto f = r2r::io::parse_scenario("[reference]\nv0 = 0.01\ntension = 30\n[mppi]\nsamples = 64\n[estimator]\noutput_offset = false\n", "six.toml");
  ASSERT_EQ(f.controllers.n, 6);
  r2r::LineGeneratorSettings g;
  g.spans = 3;
  const Scenario three = r2r::generate_line(g);
  r2r::io::ScenarioFile edited = f;
  edited.scenario = three;
  try {
    (void)r2r::io::make_controller("mppi", edited);
    ADD_FAILURE() << "settings read for 6 spans built a 3-span controller";
  } catch (const r2r::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("read for 6 spans and the line has 3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("io::with_scenario"), std::string::npos) << e.what();
  }
  // The same for what the "+kf" filter's defaults follow: the radii, the period, the sensors.
  for (int what = 0; what < 3; ++what) {
    r2r::io::ScenarioFile changed = f;
    if (what == 0) changed.scenario.line.R[0] *= 1.1;
    if (what == 1) changed.scenario.dt *= 0.5;
    if (what == 2) changed.scenario.plant.effects.measurement.encoder_counts = {4096};
    try {
      (void)r2r::io::make_controller("lmpc+kf", changed);
      ADD_FAILURE() << "settings read for another scenario (" << what << ") built a controller";
    } catch (const r2r::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("io::with_scenario"), std::string::npos) << e.what();
    }
    EXPECT_NO_THROW((void)r2r::io::make_controller("lmpc+kf", r2r::io::with_scenario(f, changed.scenario))) << what;
  }
  const r2r::io::ScenarioFile again = r2r::io::with_scenario(f, three);
  EXPECT_EQ(again.controllers.n, 3);
  EXPECT_EQ(again.controllers.mppi.samples, 64);                 // the file's keys, read again
  EXPECT_FALSE(r2r::io::read_estimator_settings(again).output_offset);
  EXPECT_EQ(r2r::io::read_estimator_settings(again).tension_sigma.size(), 3u);  // defaults for the new line
  EXPECT_EQ(r2r::io::make_controller("mppi", again)->n(), 3);
  EXPECT_EQ(r2r::io::make_controller("lmpc", again)->n(), 3);
}

}  // namespace
