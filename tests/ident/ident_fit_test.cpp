// r2r::ident::identify: recovery of known parameters from simulated data (heterogeneous 6-span
// line, plant noise on, prior 30 % off), reproducibility, and the fit's refusals (record too
// short, a parameter the record does not excite, no convergence).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "ident/ident_test_util.hpp"
#include "r2r/error.hpp"
#include "r2r/ident/identification.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/line_generator.hpp"

namespace {

using r2r::ident::identify;
using r2r::ident::IdentifySettings;

struct Case {
  r2r::Scenario sc;       // [line] = the prior, plant = the truth
  r2r::LineParams truth;
  r2r::ident::LogData log;
};

// The truth: a generated heterogeneous line; the prior: E, J, f 30 % off (alternating sign).
Case make_case(double duration, double amplitude, bool noise = true, bool excite = true) {
  Case c;
  c.sc = r2r::ident_test::mistuned_line(6, 11, duration, [](std::size_t i) {
    const double off = i % 2 == 0 ? 1.3 : 0.7;
    return std::array<double, 3>{off, 2.0 - off, off};
  });
  c.truth = *c.sc.plant.params;
  c.sc.plant.noise = noise;
  r2r::TorqueSchedule torque;
  if (excite) {
    r2r::ident::ExcitationSettings s;
    s.duration = duration;
    s.amplitude = amplitude;
    torque = r2r::ident_test::excitation_torque(r2r::ident::design_excitation(c.sc, s, {-50.0}, {50.0}));
  }
  const r2r::Trajectory tr = r2r::simulate_open_loop(c.sc, torque);
  c.log = r2r::ident::parse_log_csv(r2r::io::trajectory_csv(tr), "sim.csv", 6);
  return c;
}

double truth_of(const r2r::LineParams& p, const std::string& key) {
  const auto i = static_cast<std::size_t>(std::stoi(key.substr(key.find('[') + 1)) - 1);
  if (key.rfind("EA", 0) == 0) return p.E[i] * p.A[i];
  if (key[0] == 'J') return p.J[i];
  if (key[0] == 'f') return p.f[i];
  if (key[0] == 'R') return p.R[i];
  return p.L[i];
}

std::string error_of(const Case& c, const IdentifySettings& s) {
  try {
    identify(c.sc, c.log, s);
  } catch (const r2r::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(IdentFit, RecoversHeterogeneousLineWithinThreeSigma) {
  const Case c = make_case(40.0, 1.5);
  const auto r = identify(c.sc, c.log, IdentifySettings{});
  ASSERT_EQ(r.params.size(), 18u);
  for (const auto& p : r.params) {
    const double truth = truth_of(c.truth, p.key);
    // The prior was 30 % off; the estimate is within 3 sigma and a few per cent of the truth.
    EXPECT_GT(std::abs(p.prior - truth) / truth, 0.29) << p.key;
    EXPECT_LE(std::abs(p.value - truth), 3.0 * p.std_error) << p.key << " = " << p.value << " +- " << p.std_error << ", truth " << truth;
    EXPECT_LT(std::abs(p.value - truth) / truth, 0.05) << p.key << " = " << p.value << ", truth " << truth;
    EXPECT_GT(p.std_error, 0.0) << p.key;
    EXPECT_FALSE(p.at_bound) << p.key;
  }
  // The fitted scenario reproduces the record better than the prior on the held-out part.
  for (const auto& e : r.errors) EXPECT_LT(e.validation_nrmse, e.prior_validation_nrmse * 1.05) << e.name;
  // The written line: E = (E A) / A with A kept.
  for (std::size_t i = 0; i < 6; ++i) EXPECT_EQ(r.fitted.A[i], c.sc.line.A[i]);
  // Bit reproducible.
  const auto again = identify(c.sc, c.log, IdentifySettings{});
  for (std::size_t k = 0; k < r.params.size(); ++k) {
    EXPECT_EQ(r.params[k].value, again.params[k].value);
    EXPECT_EQ(r.params[k].std_error, again.params[k].std_error);
  }
}

TEST(IdentFit, NoiselessRecordIsReproducedByTheFittedModel) {
  const Case c = make_case(12.0, 1.5, /*noise=*/false);
  IdentifySettings s;
  s.validation_window = 0.0;  // one free run over the held-out part
  const auto r = identify(c.sc, c.log, s);
  for (const auto& p : r.params) EXPECT_LT(std::abs(p.value - truth_of(c.truth, p.key)) / truth_of(c.truth, p.key), 1e-6) << p.key;
  for (const auto& e : r.errors) {
    EXPECT_LT(e.validation_nrmse, 1e-4) << e.name;
    EXPECT_GT(e.prior_validation_nrmse, 1e-2) << e.name;
  }
}

TEST(IdentFit, RecordTooShort) {
  const Case c = make_case(0.5, 1.5);
  const std::string e = error_of(c, IdentifySettings{});
  EXPECT_NE(e.find("sim.csv: lines 2-"), std::string::npos) << e;
  EXPECT_NE(e.find("record too short"), std::string::npos) << e;
  EXPECT_NE(e.find("at least 10 per free parameter"), std::string::npos) << e;
}

TEST(IdentFit, UnexcitedParameterIsNamed) {
  // No excitation, no noise, started at the equilibrium: nothing moves the speeds' equations.
  Case c = make_case(5.0, 1.5, /*noise=*/false, /*excite=*/false);
  c.sc.tension.assign(6, r2r::Schedule(30.0));
  c.sc.plant.params.reset();
  const r2r::Trajectory tr = r2r::simulate_open_loop(c.sc);
  c.log = r2r::ident::parse_log_csv(r2r::io::trajectory_csv(tr), "rest.csv", 6);
  IdentifySettings s;
  s.free = "J[3]";
  const std::string e = error_of(c, s);
  EXPECT_NE(e.find("rest.csv: lines 2-"), std::string::npos) << e;
  EXPECT_NE(e.find("does not excite J[3]"), std::string::npos) << e;
  EXPECT_NE(e.find("u3"), std::string::npos) << e;
  // With plant noise only (no test signal), the noise alone identifies J poorly: refused by the
  // relative standard error rule.
  Case n = make_case(5.0, 1.5, /*noise=*/true, /*excite=*/false);
  s.free = "J";
  const std::string e2 = error_of(n, s);
  EXPECT_NE(e2.find("does not excite J["), std::string::npos) << e2;
  EXPECT_NE(e2.find("relative standard error"), std::string::npos) << e2;
}

TEST(IdentFit, NoConvergenceReportsCeresTermination) {
  const Case c = make_case(10.0, 1.5);
  IdentifySettings s;
  s.max_iterations = 1;
  const std::string e = error_of(c, s);
  EXPECT_NE(e.find("sim.csv: lines 2-"), std::string::npos) << e;
  EXPECT_NE(e.find("did not converge"), std::string::npos) << e;
  EXPECT_NE(e.find("Ceres NO_CONVERGENCE"), std::string::npos) << e;
}

TEST(IdentFit, FreeKeysAndCombinations) {
  const Case c = make_case(20.0, 1.5);
  IdentifySettings s;
  s.free = "E[2],A[2],J[4]";
  const auto r = identify(c.sc, c.log, s);
  ASSERT_EQ(r.params.size(), 2u);
  EXPECT_EQ(r.params[0].key, "EA[2]");
  EXPECT_EQ(r.params[1].key, "J[4]");
  bool note = false;
  for (const auto& n : r.notes) note = note || n.find("only as their product E*A") != std::string::npos;
  EXPECT_TRUE(note);
  for (const char* bad : {"X", "J[0]", "J[7]", "J[", ",", ""}) {
    s.free = bad;
    EXPECT_NE(error_of(c, s).find("--free"), std::string::npos) << bad;
  }
}

}  // namespace
