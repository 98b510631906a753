// The safety supervisor (include/r2r/supervisor.hpp): each fault injected in simulation.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "r2r/error.hpp"
#include "r2r/pi.hpp"
#include "r2r/simulation.hpp"
#include "r2r/supervisor.hpp"

using namespace r2r;
namespace sf = r2r::supervisor_flag;

namespace {

/// A controller that returns what it is told to, optionally after sleeping (fault injection).
class ScriptedController final : public Controller {
 public:
  explicit ScriptedController(int n, double sleep_s = 0.0, long nan_from = -1, long nan_to = -1)
      : n_(n), sleep_s_(sleep_s), nan_from_(nan_from), nan_to_(nan_to) {
    out_.u = Eigen::VectorXd::Zero(n);
  }
  std::string name() const override { return "scripted"; }
  int n() const override { return n_; }
  int horizon() const override { return 1; }
  void reset() override { k_ = 0; }
  const ControlOutput& step(const ControlInput& in) override {
    if (sleep_s_ > 0) std::this_thread::sleep_for(std::chrono::duration<double>(sleep_s_));
    out_.u = in.reference[0].u_eq;
    if (k_ >= nan_from_ && k_ < nan_to_) out_.u[1] = std::nan("");
    ++k_;
    return out_;
  }

 private:
  int n_;
  double sleep_s_;
  long nan_from_, nan_to_, k_ = 0;
  ControlOutput out_;
};

Supervisor make_supervisor(const Scenario& sc, SupervisorSettings s) {
  const LineModel m(sc.line);
  return Supervisor(m, sc.dt, std::move(s), std::make_unique<PiController>(m, sc.dt));
}

struct Probe {
  Scenario sc = paper_tension_step();
  ReferencePoint rp = sc.reference().at(0.0);
  Eigen::VectorXd x = rp.x();
  ControlInput in() {
    ControlInput c;
    c.t = 0.0;
    c.x = &x;
    c.reference = std::span<const ReferencePoint>(&rp, 1);
    return c;
  }
};

}  // namespace

TEST(Supervisor, ClampsAndRateLimitsWhateverTheControllerSays) {
  Probe p;
  SupervisorSettings s;
  s.u_min = {-5.0};
  s.u_max = {5.0};
  s.du_max = 0.5;
  Supervisor sup = make_supervisor(p.sc, s);
  sup.reset(Eigen::VectorXd::Zero(6));
  Eigen::VectorXd u = Eigen::VectorXd::Constant(6, 100.0);
  const ControlInput in = p.in();
  const Eigen::VectorXd& a = sup.filter(0, in, u, false);
  EXPECT_DOUBLE_EQ(a[0], 0.5);  // rate limit from 0
  EXPECT_TRUE(sup.flags() & sf::kRateLimited);
  for (int k = 1; k < 30; ++k) sup.filter(k, in, u, false);
  const Eigen::VectorXd& b = sup.filter(30, in, u, false);
  EXPECT_DOUBLE_EQ(b.maxCoeff(), 5.0);  // magnitude limit
  EXPECT_TRUE(sup.flags() & sf::kClamped);
  EXPECT_FALSE(sup.tripped());
}

TEST(Supervisor, NonFiniteTorqueIsReplacedByTheHeldOne) {
  Probe p;
  Supervisor sup = make_supervisor(p.sc, {});
  sup.reset(p.rp.u_eq);
  Eigen::VectorXd u = p.rp.u_eq;
  u[2] = std::numeric_limits<double>::infinity();
  const Eigen::VectorXd& a = sup.filter(0, p.in(), u, false);
  EXPECT_TRUE(a.allFinite());
  EXPECT_DOUBLE_EQ(a[2], p.rp.u_eq[2]);
  EXPECT_TRUE(sup.flags() & sf::kNonFinite);
  ASSERT_EQ(sup.events().size(), 1u);
}

TEST(Supervisor, LoadCellFailureHoldsThenTrips) {
  Probe p;
  SupervisorSettings s;
  s.invalid_limit = 3;
  s.on_trip = TripAction::kHold;
  Supervisor sup(LineModel(p.sc.line), p.sc.dt, s);
  sup.reset(p.rp.u_eq);
  p.x[3] = std::nan("");  // a failed load cell
  const Eigen::VectorXd junk = Eigen::VectorXd::Constant(6, 40.0);
  for (int k = 0; k < 2; ++k) {
    const Eigen::VectorXd& a = sup.filter(k, p.in(), junk, false);
    EXPECT_TRUE(sup.flags() & sf::kInvalidMeasurement);
    EXPECT_FALSE(sup.tripped());
    EXPECT_TRUE(a.isApprox(p.rp.u_eq));  // held, the controller's junk ignored
  }
  sup.filter(2, p.in(), junk, false);
  EXPECT_TRUE(sup.tripped());
  EXPECT_TRUE(sup.flags() & sf::kTripInvalid);
}

TEST(Supervisor, TearTripsAtOnceAndSwitchesToPi) {
  Probe p;
  SupervisorSettings s;
  s.t_max = {60.0};
  Supervisor sup = make_supervisor(p.sc, s);
  sup.reset(p.rp.u_eq);
  p.x[2] = 61.0;
  const Eigen::VectorXd junk = Eigen::VectorXd::Constant(6, 7.0);
  const Eigen::VectorXd& a = sup.filter(0, p.in(), junk, false);
  EXPECT_TRUE(sup.tripped());
  EXPECT_TRUE(sup.flags() & sf::kTripTear);
  EXPECT_FALSE(a.isApprox(junk));  // PI's output, not the controller's
  ASSERT_FALSE(sup.events().empty());
  EXPECT_NE(sup.events()[0].cause.find("span 3"), std::string::npos) << sup.events()[0].cause;
  EXPECT_EQ(sup.events()[0].index, 2);
}

TEST(Supervisor, WebBreakInSimulationTripsAfterSlackTime) {
  // A web break: span 4's tension falls to zero (and the roller runs off its reference speed).
  Probe p;
  SupervisorSettings s;
  s.t_min = {5.0};
  s.slack_time = 0.05;
  Supervisor sup = make_supervisor(p.sc, s);
  sup.reset(p.rp.u_eq);
  p.x[3] = 0.0;
  p.x[6 + 3] += 0.2;
  int k = 0;
  for (; k < 10 && !sup.tripped(); ++k) sup.filter(k, p.in(), p.rp.u_eq, false);
  EXPECT_TRUE(sup.tripped());
  EXPECT_EQ(k, 5);  // 5 periods of 0.01 s
  ASSERT_FALSE(sup.events().empty());
  EXPECT_NE(sup.events().back().cause.find("web break"), std::string::npos) << sup.events().back().cause;
}

TEST(Supervisor, ControllerThatReturnsNanInClosedLoopNeverReachesThePlant) {
  Scenario sc = paper_tension_step();
  sc.duration = 0.5;
  sc.event_time = 0.0;  // inside the shortened run (the event rule of Scenario::validate)
  const LineModel m(sc.line);
  SupervisedController c(std::make_unique<ScriptedController>(6, 0.0, 10, 20), make_supervisor(sc, {}));
  const Trajectory tr = run_closed_loop(sc, c);
  EXPECT_TRUE(tr.u.allFinite());
  EXPECT_LE(tr.u.maxCoeff(), 50.0);
  EXPECT_GE(tr.u.minCoeff(), -50.0);
  EXPECT_EQ(c.supervisor().count(sf::kNonFinite), 10);
  EXPECT_TRUE(tr.x.allFinite());
}

TEST(Supervisor, SleepingControllerMissesDeadlinesAndSwitchesToPi) {
  Scenario sc = paper_tension_step();
  sc.duration = 0.1;
  sc.event_time = 0.0;  // inside the shortened run
  SupervisorSettings s;
  s.miss_limit = 3;
  SupervisedController c(std::make_unique<ScriptedController>(6, 0.004), make_supervisor(sc, s), 0.001);
  const Trajectory tr = run_closed_loop(sc, c);
  EXPECT_TRUE(c.supervisor().tripped());
  ASSERT_EQ(c.step_flags().size(), 10u);
  EXPECT_TRUE(c.step_flags()[2] & sf::kTripMisses);
  EXPECT_TRUE(c.step_flags()[9] & sf::kTripped);
  EXPECT_TRUE(tr.u.allFinite());
}

TEST(Supervisor, SettingsAreValidatedWithFieldNames) {
  SupervisorSettings s;
  s.u_min = {10.0};
  s.u_max = {5.0};
  try {
    s.validate(6);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("supervisor.u_max"), std::string::npos) << e.what();
  }
  SupervisorSettings t;
  t.t_max = {1.0, 2.0};
  EXPECT_THROW(t.validate(6), ConfigError);
  SupervisorSettings u;
  u.du_max = std::nan("");
  EXPECT_THROW(u.validate(6), ConfigError);
}
