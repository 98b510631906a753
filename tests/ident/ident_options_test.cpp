// identify's options: robust loss against outliers, longer prediction segments, the RK4 plant,
// gaps in the record.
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

struct OptionsCase {
  r2r::Scenario sc;
  r2r::LineParams truth;
  r2r::Trajectory tr;
};

OptionsCase make(double duration, bool noise, r2r::Integrator integrator = r2r::Integrator::kEuler, int substeps = 1) {
  OptionsCase c;
  c.sc = r2r::ident_test::mistuned_line(4, 21, duration, [](std::size_t) { return std::array<double, 3>{0.75, 1.25, 1.25}; });
  c.truth = *c.sc.plant.params;
  c.sc.plant.noise = noise;
  c.sc.plant.integrator = integrator;
  c.sc.plant.substeps = substeps;
  r2r::ident::ExcitationSettings s;
  s.duration = duration;
  s.amplitude = 1.5;
  c.tr = r2r::simulate_open_loop(c.sc, r2r::ident_test::excitation_torque(r2r::ident::design_excitation(c.sc, s)));
  return c;
}

double worst_rel_error(const r2r::ident::IdentifyResult& r, const r2r::LineParams& truth, char kind) {
  double w = 0.0;
  for (std::size_t i = 0; i < truth.J.size(); ++i) {
    const double t = kind == 'J' ? truth.J[i] : kind == 'f' ? truth.f[i] : truth.E[i] * truth.A[i];
    const double v = kind == 'J' ? r.fitted.J[i] : kind == 'f' ? r.fitted.f[i] : r.fitted.E[i] * r.fitted.A[i];
    w = std::max(w, std::abs(v / t - 1.0));
  }
  return w;
}

TEST(IdentOptions, RobustLossResistsSpeedOutliers) {
  OptionsCase c = make(20.0, true);
  // A glitching encoder: every 200th speed sample of roller 2 off by 0.05 m/s (50x the noise). A
  // glitch is also the next segment's initial state (a leverage point): the redescending Cauchy
  // loss rejects it (Huber's bounded influence does not: 10 % off here).
  for (int k = 25; k < c.tr.steps(); k += 200) c.tr.x(k, 4 + 1) += 0.05;
  const auto log = r2r::ident::parse_log_csv(r2r::io::trajectory_csv(c.tr), "glitch.csv", 4);
  IdentifySettings robust;  // the default: Cauchy
  ASSERT_EQ(robust.loss, r2r::ident::LossKind::kCauchy);
  const auto r = identify(c.sc, log, robust);
  IdentifySettings plain;
  plain.loss = r2r::ident::LossKind::kNone;
  plain.max_relative_std = 10.0;  // the outliers inflate the plain fit's standard errors
  const auto p = identify(c.sc, log, plain);
  const double robust_err = std::abs(r.fitted.f[1] / c.truth.f[1] - 1.0);
  const double plain_err = std::abs(p.fitted.f[1] / c.truth.f[1] - 1.0);
  EXPECT_LT(robust_err, 0.05);
  EXPECT_GT(plain_err, 2.0 * robust_err);
  EXPECT_LT(std::abs(r.fitted.J[1] / c.truth.J[1] - 1.0), 0.05);
}

TEST(IdentOptions, LongerSegmentsAndRk4Plant) {
  // Noiseless RK4 plant with 4 sub-steps: the fit integrates the same way (the prior's [plant]);
  // the neighbours are interpolated linearly within a period, so the match is close, not exact.
  const OptionsCase c = make(10.0, false, r2r::Integrator::kRk4, 4);
  const auto log = r2r::ident::parse_log_csv(r2r::io::trajectory_csv(c.tr), "rk4.csv", 4);
  for (const int h : {1, 5}) {
    IdentifySettings s;
    s.horizon = h;
    const auto r = identify(c.sc, log, s);
    EXPECT_LT(worst_rel_error(r, c.truth, 'E'), 2e-3) << h;
    EXPECT_LT(worst_rel_error(r, c.truth, 'J'), 2e-2) << h;
    EXPECT_LT(worst_rel_error(r, c.truth, 'f'), 2e-2) << h;
    EXPECT_EQ(r.segments, static_cast<int>((log.rows() * 0.75 - 1) / h)) << h;
  }
}

TEST(IdentOptions, GapsCutTheRecord) {
  OptionsCase c = make(10.0, false);
  // Drop rows 300..399: a 1 s gap; the segments never cross it.
  std::string csv = r2r::io::trajectory_csv(c.tr), out;
  std::size_t pos = 0;
  int row = -1;
  while (pos < csv.size()) {
    const std::size_t nl = csv.find('\n', pos);
    if (row < 300 || row >= 400) out += csv.substr(pos, nl - pos + 1);
    ++row;
    pos = nl + 1;
  }
  const auto log = r2r::ident::parse_log_csv(out, "gap.csv", 4);
  ASSERT_EQ(log.segment_start.size(), 2u);
  const auto r = identify(c.sc, log, IdentifySettings{});
  EXPECT_LT(worst_rel_error(r, c.truth, 'J'), 1e-6);  // noiseless Euler: exact, the gap costs nothing
  bool note = false;
  for (const auto& n : r.notes) note = note || n.find("gap") != std::string::npos;
  EXPECT_TRUE(note);
}

}  // namespace

namespace {

TEST(IdentOptions, EveryKeyFreeOnNoiselessData) {
  // R and L free too (the prior's R and L 10 % off): on a noiseless Euler record every parameter
  // is recovered (eq. 2 depends on R^2/J, f/J, R/J; eq. 1 on E A / L and 1 / L).
  OptionsCase c = make(10.0, false);
  for (std::size_t i = 0; i < 4; ++i) {
    c.sc.line.R[i] *= 1.1;
    c.sc.line.L[i] *= 0.9;
  }
  const auto log = r2r::ident::parse_log_csv(r2r::io::trajectory_csv(c.tr), "all.csv", 4);
  IdentifySettings s;
  s.free = "EA,L,J,f,R";
  const auto r = identify(c.sc, log, s);
  ASSERT_EQ(r.params.size(), 20u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_NEAR(r.fitted.R[i], c.truth.R[i], 1e-6 * c.truth.R[i]) << i;
    EXPECT_NEAR(r.fitted.J[i], c.truth.J[i], 1e-6 * c.truth.J[i]) << i;
    EXPECT_NEAR(r.fitted.f[i], c.truth.f[i], 1e-6 * c.truth.f[i]) << i;
    EXPECT_NEAR(r.fitted.L[i], c.truth.L[i], 1e-4 * c.truth.L[i]) << i;
    EXPECT_NEAR(r.fitted.E[i] * r.fitted.A[i], c.truth.E[i] * c.truth.A[i], 1e-4 * c.truth.E[i] * c.truth.A[i]) << i;
  }
}

}  // namespace
