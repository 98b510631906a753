// Start-up from slack (issue 19 item 3): the take-up law by hand, the switch after hold_steps taut
// steps, validation, the `+startup` suffix for every family, and closed loops on
// real-slack-startup that stay finite and within the limits and end in tension control.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/pi.hpp"
#include "r2r/simulation.hpp"
#include "r2r/startup.hpp"

namespace {

// An inner controller that sends 7 N m on every roller and counts its steps.
class Seven final : public r2r::Controller {
 public:
  explicit Seven(int n) { out_.u = Eigen::VectorXd::Constant(n, 7.0); }
  std::string name() const override { return "seven"; }
  int n() const override { return static_cast<int>(out_.u.size()); }
  int horizon() const override { return 1; }
  void reset() override { steps = 0; }
  const r2r::ControlOutput& step(const r2r::ControlInput&) override {
    ++steps;
    return out_;
  }
  r2r::TorqueBounds torque_limits() const override { return {{-50.0}, {50.0}}; }
  int steps = 0;

 private:
  r2r::ControlOutput out_;
};

TEST(Startup, TakeUpLawByHandThenTheSwitch) {
  const r2r::Scenario sc = r2r::paper_tension_step();  // T_ref = 30 N on spans 1-2, 6 spans
  const r2r::LineModel model(sc.line);
  auto inner = std::make_unique<Seven>(6);
  Seven* seven = inner.get();
  r2r::StartupSettings s;
  s.hold_steps = 2;
  r2r::StartupSequence c(std::move(inner), model, s);
  EXPECT_EQ(c.name(), "seven+startup");
  c.reset();
  const std::vector<r2r::ReferencePoint> pts = {sc.reference().at(0.0)};
  Eigen::VectorXd x = pts[0].x();
  x(1) = 1.0;         // span 2 slack-ish: 1 N < 10 % of its reference -> roller 2 crawls
  x(6 + 1) -= 0.002;  // roller 2 2 mm/s below its reference speed
  const auto& o = c.step({0.0, &x, pts});
  ASSERT_EQ(o.status, r2r::ControlStatus::kOk);
  EXPECT_EQ(seven->steps, 0);
  const Eigen::VectorXd hold = model.equilibrium_torque(x.head(6), pts[0].v);
  // u_2 = u_hold,2 + kv (v_ref,2 + crawl - v_2) = u_hold,2 + 2000 (0.005 + 0.002) = u_hold,2 + 14
  EXPECT_NEAR(o.u(1), hold(1) + 14.0, 1e-9);
  for (int i : {0, 2, 3, 4, 5}) EXPECT_NEAR(o.u(i), hold(i), 1e-9) << "roller " << i + 1 << " taut, on speed";
  EXPECT_FALSE(c.tension_control());
  // All taut from now on: one taut step is not enough (hold_steps = 2), the second switches.
  x = pts[0].x();
  (void)c.step({0.01, &x, pts});
  EXPECT_FALSE(c.tension_control());
  EXPECT_EQ(seven->steps, 0);
  const auto& o3 = c.step({0.02, &x, pts});
  EXPECT_TRUE(c.tension_control());
  EXPECT_DOUBLE_EQ(c.switch_time(), 0.02);
  EXPECT_EQ(seven->steps, 1);
  EXPECT_DOUBLE_EQ(o3.u(0), 7.0);
  // A slack span after the switch does not go back: tension control stays.
  x(1) = 0.0;
  (void)c.step({0.03, &x, pts});
  EXPECT_EQ(seven->steps, 2);
  c.reset();
  EXPECT_FALSE(c.tension_control());
  EXPECT_TRUE(std::isnan(c.switch_time()));
}

TEST(Startup, ClampsToTheInnerLimitsAndRejectsBadSettings) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  r2r::StartupSequence c(std::make_unique<Seven>(6), model);
  const std::vector<r2r::ReferencePoint> pts = {sc.reference().at(0.0)};
  Eigen::VectorXd x = pts[0].x();
  x.head(6).setZero();
  x.tail(6).setZero();  // at rest and slack: 2000 * (0.01 + 0.005) = 30 N m plus the hold torque
  x(6) = -0.1;          // roller 1 running backwards: far beyond the limit
  const auto& o = c.step({0.0, &x, pts});
  EXPECT_DOUBLE_EQ(o.u(0), 50.0);
  EXPECT_TRUE(o.u.allFinite());
  r2r::StartupSettings bad;
  bad.crawl_speed = 0.0;
  EXPECT_THROW(r2r::StartupSequence(std::make_unique<Seven>(6), model, bad), r2r::ConfigError);
  bad = {};
  bad.hold_steps = 0;
  EXPECT_THROW(r2r::StartupSequence(std::make_unique<Seven>(6), model, bad), r2r::ConfigError);
  EXPECT_THROW(r2r::StartupSequence(nullptr, model), r2r::ConfigError);
}

TEST(Startup, SuffixForEveryFamilyOnTheSlackStartUp) {
  r2r::io::ScenarioFile f = r2r::io::load_scenario(std::string(R2R_SOURCE_DIR) + "/scenarios/real-slack-startup.toml");
  f.scenario.duration = 2.0;
  const r2r::io::ControllerKind k = r2r::io::parse_controller_kind("lmpc+kf+startup");
  EXPECT_TRUE(k.startup && k.kf);
  EXPECT_EQ(k.canonical(), "lmpc+kf+startup");
  EXPECT_NE(r2r::io::controller_kind_rule("pi+startup+startup").find("at most once"), std::string::npos);
  for (const char* kind : {"pi+startup", "lmpc+startup", "lmpc-l1+startup"}) {
    auto c = r2r::io::make_controller(kind, f);
    auto* st = dynamic_cast<r2r::StartupSequence*>(c.get());
    ASSERT_NE(st, nullptr) << kind;
    const r2r::Trajectory tr = r2r::run_closed_loop(f.scenario, *c);
    EXPECT_TRUE(tr.u.allFinite()) << kind;
    EXPECT_LE(tr.u.maxCoeff(), 50.0 + 1e-9) << kind;
    EXPECT_GE(tr.u.minCoeff(), -50.0 - 1e-9) << kind;
    EXPECT_TRUE(st->tension_control()) << kind << ": the slack was taken up within 2 s";
  }
}

}  // namespace
