// Issue 18 item 6: every effect range-checks what it derives (finite, inside the bounds
// state_is_valid uses), and the encoder arithmetic has no overflow for any accepted value.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "model/plant_effects.hpp"
#include "r2r/error.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/line_effects.hpp"
#include "r2r/simulation.hpp"
#include "shell_util.hpp"
#include "temp_dir_test.hpp"

namespace {

using namespace r2r;
using r2r::detail::EffectsPlant;
namespace fs = std::filesystem;

// The ConfigError message of f(), "" when it does not throw.
template <class F>
std::string config_error(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

Scenario base() {
  Scenario sc = paper_tension_step();
  sc.line = LineParams::paper(3);
  sc.tension.assign(3, Schedule(30.0));
  sc.duration = 0.2;
  sc.event_time = 0.0;
  return sc;
}

TEST(HardeningEffects, EncoderCountsBeyondTheDocumentedBoundAreRefused) {
  for (double counts : {9223372036854775807.0, 1e300, kMaxEncoderCounts * 2.0}) {
    SCOPED_TRACE(counts);
    LineEffects fx;
    fx.measurement.encoder_counts = {counts};
    const std::string msg = config_error([&] { fx.validate(3); });
    EXPECT_NE(msg.find("effects.measurement.encoder_counts[1]"), std::string::npos) << msg;
    EXPECT_NE(msg.find("<= " + check::fmt(kMaxEncoderCounts)), std::string::npos) << msg;
  }
  LineEffects ok;
  ok.measurement.encoder_counts = {kMaxEncoderCounts};
  EXPECT_NO_THROW(ok.validate(3));
}

// At the largest accepted resolution, a fast roller over many periods: the measured speed stays
// the count difference of that period (no wrap, no overflow), within one count of the true speed.
TEST(HardeningEffects, EncoderSpeedIsRightAtTheLargestAcceptedCount) {
  LineParams p = LineParams::paper(2);
  LineEffects fx;
  fx.measurement.encoder_counts = {kMaxEncoderCounts};
  EffectsPlant plant(LineModel(p), fx, false, 1, false, 1);
  const LineModel model(p);
  // An equilibrium near the state's speed bound (1e3 m/s): about 22 500 rad/s.
  const Equilibrium eq = model.equilibrium(Eigen::Vector2d(30.0, 30.0), 890.0);
  plant.reset(eq.x());
  const double dt = 1e-4;  // Euler stays stable at this speed (h v / L < 1)
  for (long k = 0; k < 5000; ++k) {
    plant.advance(eq.u, 890.0, dt, k);
    for (int i = 0; i < 2; ++i) {
      const double v = plant.state()[2 + i];
      const double quantum = 2.0 * M_PI / kMaxEncoderCounts * p.R[static_cast<std::size_t>(i)] / dt;
      ASSERT_TRUE(std::isfinite(plant.measured()[2 + i])) << "k = " << k;
      ASSERT_GT(v, 850.0);
      ASSERT_NEAR(plant.measured()[2 + i], v, 1e-9 * v + 2.0 * quantum) << "k = " << k << " roller " << i;
    }
  }
}

// A diverged plant (a non-finite angle) must not reach an out-of-range float -> integer conversion:
// the measured speed is simply not finite (the controllers' state check refuses it).
TEST(HardeningEffects, EncoderOfANonFiniteStateGivesANonFiniteSpeedNotUndefinedBehaviour) {
  LineParams p = LineParams::paper(1);
  LineEffects fx;
  fx.measurement.encoder_counts = {4096};
  EffectsPlant plant(LineModel(p), fx, false, 1, false, 1);
  Eigen::VectorXd x0(2);
  x0 << 30.0, 1e307;
  plant.reset(x0);
  Eigen::VectorXd u(1);
  u << 1e308;
  for (long k = 0; k < 300; ++k) plant.advance(u, 0.01, 0.01, k);
  ASSERT_FALSE(std::isfinite(plant.extended()[plant.extended().size() - 1]));  // the angle
  EXPECT_FALSE(std::isfinite(plant.measured()[1])) << plant.measured()[1];
}

TEST(HardeningEffects, RewindInertiaOverTheWholeRadiusRangeMustBeFinite) {
  LineEffects fx;
  fx.rewind.enabled = true;
  fx.rewind.density = 1e308;
  std::string msg = config_error([&] { fx.validate(3); });
  EXPECT_NE(msg.find("effects.rewind.density"), std::string::npos) << msg;
  EXPECT_NE(msg.find("J(R)"), std::string::npos) << msg;
  // J(10 m) finite, but the inertia-rate term of the speed equation overflows.
  fx.rewind.density = 1e300;
  fx.rewind.width = 1e3;
  msg = config_error([&] { fx.validate(3); });
  EXPECT_NE(msg.find("effects.rewind.density"), std::string::npos) << msg;
  EXPECT_NE(msg.find("J'(R) v"), std::string::npos) << msg;
  // The core's R/J and R^2/J overflow like a roller's (line.R / line.J rule).
  LineEffects core;
  core.rewind.enabled = true;
  core.rewind.core_inertia = 1e-310;
  msg = config_error([&] { core.validate(3); });
  EXPECT_NE(msg.find("effects.rewind.core_inertia"), std::string::npos) << msg;
  // The winding speed dR/dt = h v / (2 pi R) at the state's speed bound.
  LineEffects thick;
  thick.rewind.enabled = true;
  thick.rewind.thickness = 1e306;
  msg = config_error([&] { thick.validate(3); });
  EXPECT_NE(msg.find("effects.rewind.thickness"), std::string::npos) << msg;
  // The paper-like default stays fine.
  LineEffects good;
  good.rewind.enabled = true;
  EXPECT_NO_THROW(good.validate(3));
}

TEST(HardeningEffects, BacklashShaftAgainstTheRollerInertiaMustBeFinite) {
  Scenario sc = base();
  sc.plant.effects.backlash.rollers = {2};
  sc.plant.effects.backlash.stiffness = 1e308;  // k / J_m = 1e308 / 0.095 overflows
  std::string msg = config_error([&] { sc.validate(); });
  EXPECT_NE(msg.find("effects.backlash.stiffness"), std::string::npos) << msg;
  sc.plant.effects.backlash.stiffness = 1e3;
  sc.plant.effects.backlash.motor_fraction = 1e-320;  // J_m subnormal: k / J_m overflows
  msg = config_error([&] { sc.validate(); });
  EXPECT_NE(msg.find("k / J_m of roller 2"), std::string::npos) << msg;
  sc.plant.effects.backlash.motor_fraction = 0.1;
  EXPECT_NO_THROW(sc.validate());
}

TEST(HardeningEffects, MeasurementsMustStayInsideTheStateBounds) {
  // Encoder: one count per period at the roller radius is a speed step; it must be < 1e3 m/s.
  Scenario sc = base();
  sc.line.R.assign(3, 20.0);
  sc.line.J.assign(3, 1e6);
  sc.plant.effects.measurement.encoder_counts = {16};
  sc.dt = 0.001;
  sc.duration = 0.01;
  std::string msg = config_error([&] { sc.validate(); });
  EXPECT_NE(msg.find("effects.measurement.encoder_counts[1]"), std::string::npos) << msg;
  EXPECT_NE(msg.find("speed"), std::string::npos) << msg;
  // Load-cell noise as large as E*A makes the measured tension leave the state's range.
  Scenario noisy = base();
  noisy.plant.effects.measurement.tension_sigma = {1e4};  // E*A = 2400 N
  msg = config_error([&] { noisy.validate(); });
  EXPECT_NE(msg.find("effects.measurement.tension_sigma[1]"), std::string::npos) << msg;
  noisy.plant.effects.measurement.tension_sigma = {0.5};
  EXPECT_NO_THROW(noisy.validate());
}

class HardeningEffectsCli : public r2r_test::TempDirTest {
 protected:
  HardeningEffectsCli() : TempDirTest("fx-hardening") {}
};

TEST_F(HardeningEffectsCli, HugeEncoderCountExitsTwoWithFileLineAndRule) {
  const fs::path sc = dir_ / "enc.toml";
  std::ofstream(sc) << "name = \"enc\"\n[simulation]\nduration = 0.1\nevent_time = 0.0\n"
                    << "[reference]\nv0 = 0.01\ntension = 30\n"
                    << "[effects.measurement]\nencoder_counts = 9223372036854775807\n";
  const fs::path err = dir_ / "err.txt";
  const std::string cmd = r2r_test::quote(R2R_CLI_PATH) + " run -s " + r2r_test::quote(sc.string()) + " -c pi -o " +
                          r2r_test::quote((dir_ / "o.csv").string()) + " 2>" + r2r_test::quote(err.string());
  const int raw = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(raw));
  const std::string text = r2r_test::slurp(err);
  EXPECT_EQ(WEXITSTATUS(raw), 2) << text;
  EXPECT_NE(text.find("enc.toml:9"), std::string::npos) << text;
  EXPECT_NE(text.find("encoder_counts"), std::string::npos) << text;
  EXPECT_NE(text.find("<= 4294967296"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(dir_ / "o.csv"));
}

}  // namespace
