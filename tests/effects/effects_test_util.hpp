#pragma once
// Fixtures shared by the tests of the line effects (tests/effects): a six-roller paper line at
// its equilibrium, run through the extended plant with the effects observer, and the shipped
// scenarios cut short.
#include <gtest/gtest.h>

#include <string>

#include "model/plant_effects.hpp"
#include "r2r/effects_model.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/line.hpp"
#include "r2r/simulation.hpp"
#include "with_flags.hpp"

namespace r2r::effects_test {

/// The paper line with six rollers at the equilibrium of T = (28, 36, 20, 40, 24, 32) N, v0 = 0.01
/// m/s, dt = 10 ms; fx: the effects of the plant (none until a test sets them).
struct LineRun {
  LineModel model{LineParams::paper(6)};
  double dt = 0.01, v0 = 0.01;
  LineEffects fx;
  Eigen::VectorXd x0, u_eq;
  LineRun() {
    Eigen::VectorXd t(6);
    t << 28, 36, 20, 40, 24, 32;
    const Equilibrium e = model.equilibrium(t, v0);
    x0.resize(12);
    x0.head(6) = e.T;
    x0.tail(6) = e.v;
    u_eq = e.u;
  }
  // Runs `steps` periods with commands u(k, y); calls check(k, plant, observer) at each step.
  template <class U, class C>
  void go(int steps, U&& u, C&& check, int substeps = 20) {
    detail::EffectsPlant plant(model, fx, true, substeps, false, 1);
    plant.reset(x0);
    EffectsObserver obs(model.params(), fx, dt);
    for (int k = 0; k < steps; ++k) {
      obs.update(plant.measured(), plant.rewind_radius(), v0);
      check(k, plant, obs.state());
      const Eigen::VectorXd c = u(k, plant.measured());
      obs.commanded(c);
      plant.advance(c, v0, dt, k);
    }
  }
};

/// scenarios/<name>, run for `steps` periods.
inline io::ScenarioFile shipped_scenario(const std::string& name, int steps) {
  io::ScenarioFile f = io::load_scenario(std::string(R2R_SOURCE_DIR) + "/scenarios/" + name);
  f.scenario.duration = steps * f.scenario.dt;
  return f;
}

/// Controller kinds a and b (K = 256) on f's scenario give the same trajectory bit for bit.
inline void expect_same_run(const io::ScenarioFile& f, const std::string& a, const std::string& b) {
  SCOPED_TRACE(a + " vs " + b);
  const io::ScenarioFile k256 = r2r_test::with_flags(f, {{"samples", "256"}});
  const Trajectory ta = run_closed_loop(f.scenario, *io::make_controller(a, k256));
  const Trajectory tb = run_closed_loop(f.scenario, *io::make_controller(b, k256));
  EXPECT_EQ(ta.u, tb.u);
  EXPECT_EQ(ta.x, tb.x);
}

}  // namespace r2r::effects_test
