// Settings derived from the line (r2r/tuning.hpp, r2r/io/tuning.hpp, docs/tuning.md): the rules
// by hand (Bryson scales, R, the PI's placed poles, the target ESS), the tuned file (loads, keeps
// the other sections, drops the keys that would override the tuned ones), the noise estimate
// against a run with a known b, and every controller family stable and settled with the derived
// settings on the stiff PET line of issue 20, on generated lines at E A = 10 kN and 1 MN and on
// the paper line.
#include <gtest/gtest.h>

#include "with_flags.hpp"

#include <cmath>
#include <complex>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/scenario_writer.hpp"
#include "r2r/io/tuning.hpp"
#include "r2r/line_generator.hpp"
#include "r2r/metrics.hpp"
#include "r2r/simulation.hpp"
#include "r2r/tuning.hpp"

namespace {

std::string source(const std::string& rel) {
  std::ifstream in(std::string(R2R_SOURCE_DIR) + "/" + rel);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// A generated tension-step line (line_generator) with E_i A_i scaled so that their mean is `ea`
/// (the generator's +-20 % spread kept), `duration` long.
r2r::Scenario generated(int spans, double ea, double duration, std::uint64_t seed = 1) {
  r2r::LineGeneratorSettings g;
  g.spans = spans;
  g.seed = seed;
  r2r::Scenario sc = r2r::generate_line(g);
  double mean = 0.0;
  for (int i = 0; i < spans; ++i) mean += sc.line.E[i] * sc.line.A[i] / spans;
  for (int i = 0; i < spans; ++i) {
    sc.line.E[i] = sc.line.E[i] * sc.line.A[i] * ea / mean;
    sc.line.A[i] = 1.0;
  }
  sc.duration = duration;
  // A stiff line needs an accurate plant: RK4 with 10 sub-steps (the PET line's), not one Euler step.
  sc.plant.integrator = r2r::Integrator::kRk4;
  sc.plant.substeps = 10;
  sc.validate();
  return sc;
}

/// The scenario text tuned (K = samples for the target ESS).
std::string tuned_text(const std::string& text, const std::string& name, int samples) {
  const r2r::io::ScenarioFile f = r2r::io::parse_scenario(text, name);
  r2r::TuningOptions o = r2r::io::tuning_options(f);
  o.mppi_samples = samples;
  return r2r::io::tuned_scenario_toml(f, r2r::tune_line(f.scenario, o));
}

/// A closed loop on the noiseless plant (stability and settling; docs/tuning.md says why).
r2r::RunMetrics run(const std::string& tuned, const std::string& kind) {
  r2r::io::ScenarioFile f = r2r::io::parse_scenario(tuned, "tuned");
  f.scenario.plant.noise = false;
  if (kind == "mppi") f = r2r_test::with_flags(f, {{"threads", "2"}});
  auto c = r2r::io::make_controller(kind, f);
  const r2r::Trajectory tr = r2r::run_closed_loop(f.scenario, *c);
  return r2r::compute_metrics(tr, f.scenario);
}

void expect_settled(const r2r::RunMetrics& m, const std::string& what, double max_time, double max_dev_n) {
  ASSERT_FALSE(m.diverged) << what;
  EXPECT_EQ(m.unsettled_spans, 0) << what;
  EXPECT_LE(m.mean_convergence_time, max_time) << what;
  double worst = 0.0;
  for (const auto& s : m.spans) worst = std::max(worst, s.max_abs_deviation);
  EXPECT_LE(worst, max_dev_n) << what;
}

// ---- the rules by hand

TEST(Tuning, PaperLineGivesThePaperScales) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::TunedSettings t = r2r::tune_line(sc);
  EXPECT_DOUBLE_EQ(t.tension_max, 30.0);  // mean of 28, 36, 20, 40, 24, 32 at t = 0
  EXPECT_DOUBLE_EQ(t.velocity_max, 0.01);
  ASSERT_EQ(t.du_max.size(), 6u);
  const double t0[6] = {28, 36, 20, 40, 24, 32};
  for (int i = 0; i < 6; ++i) {
    const double wn = std::sqrt((2400.0 - t0[i]) / 1.0 * 0.04 * 0.04 / 0.95);  // the span's own mode
    EXPECT_NEAR(t.du_max[i], 0.04 * 30.0 / (wn * 0.01), 1e-12 * t.du_max[i]);
  }
  EXPECT_DOUBLE_EQ(t.r_weight, 0.2 * 3e5);
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(t.exploration_std[i], 0.04 * t.du_max[i]);
  EXPECT_DOUBLE_EQ(t.target_ess, 300.0);  // 0.01 x 30000
  r2r::TuningOptions o;
  o.lambda = 2.0;
  const r2r::TunedSettings tl = r2r::tune_line(sc, o);
  ASSERT_TRUE(tl.lambda.has_value());
  EXPECT_EQ(*tl.lambda, 2.0);
  EXPECT_EQ(tl.target_ess, 0.0);
  o = {};
  o.mppi_samples = 1000;
  EXPECT_DOUBLE_EQ(r2r::tune_line(sc, o).target_ess, r2r::kMinTargetEss);
}

TEST(Tuning, RDoesNotFollowTheNoiseCoefficient) {
  r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::TunedSettings a = r2r::tune_line(sc);
  sc.line.b = std::vector<double>(6, 0.05);
  const r2r::TunedSettings b = r2r::tune_line(sc);
  EXPECT_EQ(a.du_max, b.du_max);
  EXPECT_EQ(a.exploration_std, b.exploration_std);
  EXPECT_EQ(a.kp, b.kp);
}

TEST(Tuning, PiGainsPlaceThePolesOfEachSpan) {
  // The closed loop of each span's model (tension, speed, integrator) with the tuned gains has the
  // poles -alpha w and w (-zeta +- i sqrt(1 - zeta^2)), on the paper line and on the PET line.
  for (const std::string& file : {std::string("scenarios/paper-tension-step.toml"), std::string("examples/tuning/pet-line.toml")}) {
    const r2r::io::ScenarioFile f = r2r::io::parse_scenario(source(file), file);
    const r2r::Scenario& sc = f.scenario;
    const r2r::TuningOptions o;
    const r2r::TunedSettings t = r2r::tune_line(sc, o);
    const r2r::LineModel model(sc.line);
    Eigen::VectorXd T0(sc.line.n());
    for (int i = 0; i < sc.line.n(); ++i) T0(i) = sc.tension[i].at(0.0);
    const r2r::Equilibrium eq = model.equilibrium(T0, sc.v0.at(0.0));
    const double w = o.pi_bandwidth / sc.dt;
    for (int i = 0; i < sc.line.n(); ++i) {
      const auto& p = sc.line;
      const double ks = (model.ea()(i) - eq.T(i)) / p.L[i], aT = eq.v(i) / p.L[i];
      const double gT = p.R[i] * p.R[i] / p.J[i], gu = p.R[i] / p.J[i], af = p.f[i] / p.J[i];
      ASSERT_GT(t.kp[i], 0.0) << file;
      ASSERT_GT(t.kv[i], 0.0) << file;
      Eigen::Matrix3d m;
      m << -aT, ks, 0.0, -gT - gu * t.kp[i], -af - gu * t.kv[i], gu, -t.ki[i], 0.0, 0.0;
      const Eigen::Vector3cd ev = m.eigenvalues();
      int real = 0;
      for (int k = 0; k < 3; ++k) {
        if (std::abs(ev(k).imag()) < 1e-9 * w) {
          EXPECT_NEAR(ev(k).real(), -o.pi_integral_ratio * w, 1e-6 * w) << file << " span " << i + 1;
          ++real;
        } else {
          EXPECT_NEAR(std::abs(ev(k)), w, 1e-6 * w) << file;
          EXPECT_NEAR(-ev(k).real() / std::abs(ev(k)), o.pi_damping, 1e-6) << file;
        }
      }
      EXPECT_EQ(real, 1) << file;
    }
  }
}

TEST(Tuning, TunedFileKeepsOtherSectionsAndDropsOverridingKeys) {
  const std::string text = source("examples/tuning/pet-line.toml") +
                           "\n[controller]\nu_min = -40.0\nu_max = 40.0\n"
                           "\n[cost]\nq_tension = 5.0\nq_l1_factor = 50.0\n"
                           "\n[lmpc]\nhorizon = 12\nq_velocity = 3.0\n"
                           "\n[mppi]\nsamples = 2000\non_collapse = \"ess_temperature\"\n"
                           "\n[quality]\ncriterion = \"band\"\nband = 1.5\n";
  const std::string out = tuned_text(text, "pet.toml", 2000);
  EXPECT_NE(out.find("[controller]\nu_max = 40.0\nu_min = -40.0\n"), std::string::npos) << out;
  EXPECT_NE(out.find("[quality]\nband = 1.5\ncriterion = \"band\"\n"), std::string::npos) << out;
  EXPECT_NE(out.find("q_l1_factor = 50.0"), std::string::npos);
  EXPECT_NE(out.find("horizon = 12"), std::string::npos);
  EXPECT_EQ(out.find("q_tension"), std::string::npos);
  EXPECT_EQ(out.find("q_velocity"), std::string::npos);
  EXPECT_EQ(out.find("on_collapse"), std::string::npos);
  EXPECT_NE(out.find("target_ess = 100.0"), std::string::npos);
  // Loads, and the controllers read the tuned keys.
  const r2r::io::ScenarioFile f = r2r::io::parse_scenario(out, "tuned");
  EXPECT_EQ(r2r::io::make_mppi_settings(f).target_ess, 100.0);
  EXPECT_EQ(f.scenario.line.n(), 3);
}

// ---- b from a logged run

// The writers re-emit the file's controller sections only: the Scenario's own sections (here
// [layout.dancer]) are written once, by scenario_to_toml, so the output reads back (a second
// [layout.dancer] would be a TOML error) with the same layout.
TEST(Tuning, WritersEmitTheScenariosOwnSectionsOnce) {
  const std::string file = "scenarios/real-dancer.toml";
  const r2r::io::ScenarioFile f = r2r::io::parse_scenario(source(file), file);
  ASSERT_TRUE(f.scenario.plant.layout.any());
  const std::string tuned = r2r::io::tuned_scenario_toml(f, r2r::tune_line(f.scenario));
  EXPECT_EQ(tuned.find("\n[layout]\n"), std::string::npos) << tuned;
  const r2r::io::ScenarioFile t = r2r::io::parse_scenario(tuned, "tuned");
  EXPECT_EQ(t.scenario.plant.layout.dancer.span, f.scenario.plant.layout.dancer.span);
  const std::string rest = r2r::io::other_sections_toml(f);
  EXPECT_EQ(rest.find("layout"), std::string::npos) << rest;
  EXPECT_NE(rest.find("[cost]"), std::string::npos) << rest;
  const r2r::io::ScenarioFile again =
      r2r::io::parse_scenario(r2r::io::scenario_to_toml(f.scenario, "", rest), "identified");
  EXPECT_EQ(again.scenario.plant.layout.dancer.span, f.scenario.plant.layout.dancer.span);
  EXPECT_EQ(again.controllers.cost.tension_max, f.controllers.cost.tension_max);
}

TEST(Tuning, NoiseEstimateRecoversB) {
  r2r::Scenario sc = r2r::paper_tension_step();
  sc.duration = 20.0;  // 2000 periods
  sc.line.b = {0.01, 0.02, 0.01, 0.005, 0.01, 0.03};
  sc.plant.seed = 7;
  const r2r::Trajectory tr = r2r::simulate_open_loop(sc);
  const int n = 6;
  const r2r::NoiseEstimate e =
      r2r::estimate_noise_b(r2r::LineModel(sc.line), sc.dt, tr.x.leftCols(n), tr.x.rightCols(n), tr.u, tr.v0);
  ASSERT_EQ(e.b.size(), 6u);
  EXPECT_EQ(e.substeps, 1);
  EXPECT_EQ(e.residuals, tr.steps() - 1);
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(e.b[i], sc.line.b[i], 4.0 * e.std_error[i]) << "roller " << i + 1;
    EXPECT_LT(e.std_error[i], 0.03 * sc.line.b[i]);
  }
  // Noise off: b = 0 to rounding.
  sc.plant.noise = false;
  const r2r::Trajectory quiet = r2r::simulate_open_loop(sc);
  const r2r::NoiseEstimate z =
      r2r::estimate_noise_b(r2r::LineModel(sc.line), sc.dt, quiet.x.leftCols(n), quiet.x.rightCols(n), quiet.u, quiet.v0);
  for (const double b : z.b) EXPECT_LT(b, 1e-9);
  EXPECT_THROW(r2r::estimate_noise_b(r2r::LineModel(sc.line), sc.dt, quiet.x.leftCols(n).topRows(2),
                                     quiet.x.rightCols(n).topRows(2), quiet.u.topRows(2), {0.01, 0.01}),
               r2r::ConfigError);
}

// ---- every family stable and settled with the derived settings

constexpr int kSamples = 30000;  // MPPI K (the default; the target ESS follows: 300)

class TunedFamily : public ::testing::TestWithParam<std::string> {};

TEST_P(TunedFamily, PetLine) {
  const std::string tuned = tuned_text(source("examples/tuning/pet-line.toml"), "pet-line.toml", kSamples);
  expect_settled(run(tuned, GetParam()), GetParam() + " on the PET line", 1.0, 25.0);
}

TEST_P(TunedFamily, GeneratedSoftAndStiffLines) {
  for (const double ea : {1e4, 1e6}) {
    // Seed 3: the 1 MN line where the decentralised PI settles slowest (1.0 s; docs/tuning.md).
    const r2r::Scenario sc = generated(6, ea, 2.5, 3);
    const std::string tuned = tuned_text(r2r::io::scenario_to_toml(sc), "generated", kSamples);
    expect_settled(run(tuned, GetParam()), GetParam() + " at E A = " + std::to_string(ea), 1.5, 30.0);
  }
}

TEST_P(TunedFamily, PaperLine) {
  std::string text = source("scenarios/paper-tension-step.toml");
  const std::string tuned = tuned_text(text, "paper-tension-step.toml", kSamples);
  expect_settled(run(tuned, GetParam()), GetParam() + " on the paper line", 1.0, 30.0);
}

INSTANTIATE_TEST_SUITE_P(Tuning, TunedFamily, ::testing::Values("pi", "lmpc", "lmpc-l1", "mppi"),
                         [](const auto& param_info) {
                           std::string s = param_info.param;
                           for (auto& c : s)
                             if (c == '-') c = '_';
                           return s;
                         });

}  // namespace
