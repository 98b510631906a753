// The Controller interface (issue 17): n() and the step's diagnostics as data
// (Controller::step_diagnostics -> StepDiagnostics) for every controller kind and wrapper, read
// through the base class only; the values agree with the controller-specific accessors.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "r2r/diagnostics.hpp"
#include "r2r/error.hpp"
#include "r2r/estimator.hpp"
#include "r2r/fieldbus/control_service.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/pi.hpp"
#include "r2r/simulation.hpp"
#include "r2r/startup.hpp"
#include "r2r/supervisor.hpp"

namespace r2r {
namespace {

const char* kFile = R"(
[line]
n = 2
[simulation]
dt = 0.01
duration = 0.05
event_time = 0.02
[reference]
v0 = 0.01
tension = [30, { step_at = 0.02, from = 20, to = 24 }]
[mppi]
samples = 64
)";

const std::vector<std::string> kMppi = {"iterations",      "ess",           "temperature",     "r_factor",
                                        "min_cost",        "mean_cost",     "low_ess_run",     "collapsed",
                                        "collapsed_steps", "remedy_active", "time_sampling_s", "time_rollout_s",
                                        "time_update_s",   "time_total_s"};
const std::vector<std::string> kLmpc = {"qp_status",    "qp_iterations", "active_constraints", "qp_solve_time_s",
                                        "build_time_s", "relinearized",  "sparse",             "fallback"};

std::vector<std::string> expected_names(const std::string& base) {
  if (base == "mppi") return kMppi;
  if (base == "lmpc" || base == "lmpc-l1") return kLmpc;
  if (base == "pi") return {"integrator_max_abs"};
  if (base == "nmpc") return {"ipopt_status"};
  return {};  // ff
}

std::vector<std::string> names_of(const StepDiagnostics& d) {
  std::vector<std::string> v;
  for (const StepDiagnostic& e : d.items()) v.emplace_back(e.name);
  return v;
}

/// Steps c twice on the file's line (off its set-point) through the base class only.
void step_twice(Controller& c, const io::ScenarioFile& f) {
  const Reference ref = f.scenario.reference();
  const std::vector<ReferencePoint> window(static_cast<std::size_t>(c.horizon()), ref.at(0.0));
  Eigen::VectorXd x = window[0].x();
  x[0] += 2.0;
  c.reset();
  for (int k = 0; k < 2; ++k) {
    const ControlOutput& o = c.step({0.01 * k, &x, window});
    ASSERT_EQ(o.u.size(), c.n());
    ASSERT_TRUE(o.u.allFinite());
  }
}

const Controller& innermost(const Controller& c) {
  if (const auto* e = dynamic_cast<const EstimatingController*>(&c)) return innermost(e->inner());
  if (const auto* s = dynamic_cast<const StartupSequence*>(&c)) return innermost(s->inner());
  return c;
}

// Every kind and wrapper: n() is the line's N; the diagnostics have the kind's names, each once,
// all finite; a wrapper reports its inner controller's names (then its own); MPPI's ESS and the
// LMPC's QP figures equal what their specific accessors say.
TEST(ControllerApi, EveryKindReportsNAndItsDiagnosticsThroughTheBase) {
  const io::ScenarioFile f = io::parse_scenario(kFile, "api.toml");
  std::vector<std::string> kinds = io::controller_kinds();
  for (const char* w : {"mppi+kf", "lmpc+kf", "pi+startup", "lmpc-l1+kf+startup"}) kinds.emplace_back(w);
  for (const std::string& kind : kinds) {
    SCOPED_TRACE(kind);
    const io::ControllerKind parsed = io::parse_controller_kind(kind);
    std::unique_ptr<Controller> c = io::make_controller(kind, f);
    EXPECT_EQ(c->n(), 2);
    step_twice(*c, f);
    StepDiagnostics d;
    d.add("stale", 1.0);  // step_diagnostics clears first
    c->step_diagnostics(d);
    std::vector<std::string> want = expected_names(parsed.base);
    if (parsed.startup) want.emplace_back("tension_control");
    EXPECT_EQ(names_of(d), want);
    EXPECT_EQ(d.dropped(), 0);
    const std::vector<std::string> got = names_of(d);
    EXPECT_EQ(std::set<std::string>(got.begin(), got.end()).size(), got.size()) << "a name twice";
    for (const StepDiagnostic& e : d.items()) EXPECT_TRUE(std::isfinite(e.value)) << e.name;

    const Controller& core = innermost(*c);
    if (const auto* m = dynamic_cast<const MppiController*>(&core)) {
      EXPECT_EQ(*d.find("ess"), m->last_diagnostics().ess);
      EXPECT_GE(*d.find("ess"), 1.0);
      EXPECT_LE(*d.find("ess"), 64.0);
      EXPECT_EQ(*d.find("temperature"), m->last_diagnostics().temperature);
      EXPECT_EQ(*d.find("iterations"), m->last_diagnostics().iterations);
      EXPECT_GT(*d.find("time_total_s"), 0.0);
    }
    if (const auto* l = dynamic_cast<const LmpcController*>(&core)) {
      EXPECT_EQ(*d.find("qp_iterations"), l->diagnostics().qp_iterations);
      EXPECT_EQ(*d.find("qp_status"), static_cast<double>(l->diagnostics().qp_status));
      EXPECT_EQ(*d.find("active_constraints"), l->diagnostics().active_constraints);
    }
    if (const auto* p = dynamic_cast<const PiController*>(&core)) {
      EXPECT_EQ(*d.find("integrator_max_abs"), p->integrators().cwiseAbs().maxCoeff());
    }
    if (parsed.startup) {
      EXPECT_EQ(*d.find("tension_control"), dynamic_cast<const StartupSequence&>(*c).tension_control() ? 1.0 : 0.0);
    }
  }
}

// The supervised controller (r2r run --supervise): the inner controller's, then the step's flags.
TEST(ControllerApi, SupervisedControllerForwardsAndAddsItsFlags) {
  const io::ScenarioFile f = io::parse_scenario(kFile, "api.toml");
  const LineModel model(f.scenario.line);
  SupervisorSettings ss;
  ss.on_trip = TripAction::kHold;
  SupervisedController s(io::make_controller("mppi", f), Supervisor(model, f.scenario.dt, ss));
  EXPECT_EQ(s.n(), 2);
  step_twice(s, f);
  StepDiagnostics d;
  s.step_diagnostics(d);
  std::vector<std::string> want = kMppi;
  want.emplace_back("supervisor_flags");
  EXPECT_EQ(names_of(d), want);
  EXPECT_EQ(*d.find("supervisor_flags"), static_cast<double>(s.step_flags().back()));
}

// The list is fixed-size: entries past the capacity are dropped and counted, never stored.
TEST(ControllerApi, StepDiagnosticsHoldsAFixedNumber) {
  StepDiagnostics d;
  for (int i = 0; i < StepDiagnostics::kCapacity + 3; ++i) d.add(i == 0 ? "first" : "more", i);
  EXPECT_EQ(d.size(), StepDiagnostics::kCapacity);
  EXPECT_EQ(d.dropped(), 3);
  EXPECT_EQ(*d.find("first"), 0.0);
  EXPECT_EQ(*d.find("more"), 1.0);  // the first entry of that name
  EXPECT_FALSE(d.find("absent").has_value());
  d.clear();
  EXPECT_TRUE(d.empty());
  EXPECT_EQ(d.dropped(), 0);
}

// run_closed_loop refuses a controller built for another line (its n()), naming both N.
TEST(ControllerApi, ClosedLoopRefusesAnotherN) {
  const io::ScenarioFile two = io::parse_scenario(kFile, "api.toml");
  std::string three = kFile;
  three.replace(three.find("n = 2"), 5, "n = 3");
  three.replace(three.find("tension = [30, "), 15, "tension = [30, 30, ");
  const io::ScenarioFile f3 = io::parse_scenario(three, "api3.toml");
  std::unique_ptr<Controller> c = io::make_controller("pi", f3);
  ASSERT_EQ(c->n(), 3);
  try {
    (void)run_closed_loop(two.scenario, *c);
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("controller: has N = 3 rollers, the scenario has N = 2"), std::string::npos) << e.what();
  }
  // The fieldbus service too, before it connects to anything.
  const std::atomic<bool> stop{false};
  try {
    (void)fieldbus::run_control(two.scenario, *c, fieldbus::ControlSettings{}, stop);
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("controller: has N = 3 rollers, the scenario has N = 2"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace r2r
