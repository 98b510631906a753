// Issue 18 items 1, 3 (factories) and 5: thread-unsafe controllers (nmpc) run in parallel, one
// controller instance shared by parallel jobs, and the controller-kind grammar.
#include <gtest/gtest.h>

#include "with_flags.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>
#include <unistd.h>
#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/experiment.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/suite.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/pi.hpp"

namespace r2r {
namespace {

// A short scenario (0.15 s) on the default line, with [effects.drive] so that "+drive" builds.
const std::string kShort =
    "name = \"short\"\n[simulation]\nduration = 0.15\nevent_time = 0.05\n[plant]\nnoise = true\n"
    "[reference]\nv0 = 0.01\ntension = [30, 30, { step_at = 0.05, from = 30, to = 34 }, 30, 30, 30]\n"
    "[effects.drive]\nrate_limit = 100\ndelay = true\n";

io::ScenarioFile short_file() { return io::parse_scenario(kShort, "short.toml"); }

std::string error_of(const std::string& kind) {
  try {
    (void)io::make_controller(kind, short_file());
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

bool same_trajectory(const Trajectory& a, const Trajectory& b) {
  return a.steps() == b.steps() && a.x.rows() == b.x.rows() && a.x.cols() == b.x.cols() && a.u.rows() == b.u.rows() &&
         a.u.cols() == b.u.cols() && (a.x.array() == b.x.array()).all() && (a.u.array() == b.u.array()).all();
}

std::vector<ExperimentJob> kind_jobs(const std::vector<std::string>& kinds, int seeds) {
  const auto f = std::make_shared<const io::ScenarioFile>(r2r_test::with_flags(short_file(), {{"samples", "64"}}));
  std::vector<ControllerSpec> specs;
  for (const std::string& k : kinds)
    specs.push_back({k, [f, k](std::uint64_t seed) { return io::make_controller(k, io::with_run_seed(*f, seed)); }});
  return make_jobs({f->scenario}, specs, seed_range(seeds));
}

ExperimentResult run_workers(const std::vector<ExperimentJob>& jobs, int workers) {
  ExperimentOptions o;
  o.workers = workers;
  return run_experiment(jobs, o);
}

// ---- item 5: the kind grammar ------------------------------------------------------------------

TEST(HardeningKinds, LongSuffixChainIsRefusedWithoutRecursion) {
  std::string kind = "pi";
  for (int i = 0; i < 40000; ++i) kind += "+kf";
  const std::string msg = error_of(kind);
  ASSERT_FALSE(msg.empty());
  EXPECT_NE(msg.find("characters"), std::string::npos) << msg.substr(0, 300);
  EXPECT_LT(msg.size(), 400u) << "the kind is quoted, not copied whole";
}

TEST(HardeningKinds, EachSuffixAtMostOnce) {
  for (const char* k : {"mppi+kf+kf", "lmpc+drive+drive", "lmpc+kf+drive+kf"}) {
    const std::string msg = error_of(k);
    EXPECT_NE(msg.find("at most once"), std::string::npos) << k << ": " << msg;
    EXPECT_NE(msg.find(k), std::string::npos) << k << ": " << msg;
  }
}

TEST(HardeningKinds, SuffixesInAnyOrder) {
  const io::ScenarioFile f = short_file();
  EXPECT_EQ(error_of("lmpc+kf+drive"), "");
  EXPECT_EQ(error_of("mppi+kf+drive"), "");
  auto a = io::make_controller("lmpc+kf+drive", f);
  auto b = io::make_controller("lmpc+drive+kf", f);
  EXPECT_EQ(a->name(), b->name());
  EXPECT_TRUE(same_trajectory(run_closed_loop(f.scenario, *a), run_closed_loop(f.scenario, *b)));
}

TEST(HardeningKinds, RefusalsNameTheKindAndTheRule) {
  EXPECT_NE(error_of("lmpc+foo").find("unknown suffix '+foo'"), std::string::npos) << error_of("lmpc+foo");
  EXPECT_NE(error_of("lmpc+").find("empty suffix"), std::string::npos) << error_of("lmpc+");
  EXPECT_NE(error_of("+kf").find("unknown controller"), std::string::npos) << error_of("+kf");
  EXPECT_NE(error_of("pi+kf+drive").find("'+drive' needs lmpc, lmpc-l1 or mppi"), std::string::npos)
      << error_of("pi+kf+drive");
  EXPECT_NE(error_of("foo+kf").find("unknown controller"), std::string::npos) << error_of("foo+kf");
  EXPECT_NE(error_of("foo+kf").find("\"foo+kf\""), std::string::npos) << error_of("foo+kf");
}

TEST(HardeningKinds, ParsedKindValue) {
  const io::ControllerKind k = io::parse_controller_kind("lmpc-l1+kf+drive");
  EXPECT_EQ(k.base, "lmpc-l1");
  EXPECT_TRUE(k.kf);
  EXPECT_TRUE(k.drive);
  EXPECT_EQ(k.canonical(), "lmpc-l1+drive+kf");
  EXPECT_EQ(io::parse_controller_kind("pi").canonical(), "pi");
  EXPECT_EQ(io::controller_kind_rule("pi+kf+kf").find("repeats '+kf'") != std::string::npos, true);
  EXPECT_EQ(io::controller_kind_rule("pi+kf"), "");
}

// Suite rows take the same grammar (and the same refusals), with the row's file:line.
TEST(HardeningKinds, SuiteRowKindsUseTheGrammar) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("r2r-hardening-kinds-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "short.toml") << kShort;
  auto load = [&](const std::string& kind, const std::string& extra = "") -> std::string {
    std::ofstream(dir / "s.toml") << "[suite]\nname = \"t\"\nseeds = 2\n\n[[scenario]]\nfile = \"short.toml\"\n\n"
                                     "[[controller]]\nlabel = \"pi\"\nkind = \"pi\"\n\n"
                                     "[[controller]]\nlabel = \"x\"\nkind = \"" + kind + "\"\n" + extra;
    try {
      (void)io::load_suite((dir / "s.toml").string());
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(load("pi+kf"), "");
  EXPECT_EQ(load("lmpc+kf+drive"), "");
  EXPECT_EQ(load("lmpc+kf", "match_amplitude = \"pi\"\n"), "");
  const std::string twice = load("mppi+kf+kf");
  EXPECT_NE(twice.find("controller[2].kind"), std::string::npos) << twice;
  EXPECT_NE(twice.find("at most once"), std::string::npos) << twice;
  EXPECT_NE(load("nmpc9").find("controller[2].kind: \"nmpc9\": unknown controller (one of"), std::string::npos)
      << load("nmpc9");
  EXPECT_NE(load("pi+drive").find("'+drive' needs lmpc"), std::string::npos) << load("pi+drive");
  std::string lng = "pi";
  for (int i = 0; i < 40000; ++i) lng += "+kf";
  EXPECT_NE(load(lng).find("at most 64"), std::string::npos);
  fs::remove_all(dir);
}

// ---- item 1: thread safety is a property of the controller -------------------------------------

TEST(HardeningKinds, ThreadSafetyFollowsTheControllerNotItsSpelling) {
  const io::ScenarioFile f = short_file();
  for (const char* k : {"pi", "lmpc", "lmpc+kf", "mppi+drive+kf", "ff"}) {
    EXPECT_TRUE(io::make_controller(k, r2r_test::with_flags(f, {{"samples", "64"}}))->thread_safe()) << k;
  }
  const auto kinds = io::controller_kinds();
  if (std::find(kinds.begin(), kinds.end(), "nmpc") == kinds.end()) GTEST_SKIP() << "built without Ipopt";
  EXPECT_FALSE(io::make_controller("nmpc", f)->thread_safe());
  EXPECT_FALSE(io::make_controller("nmpc+kf", f)->thread_safe());
}

// nmpc (Ipopt + MUMPS, not thread-safe) with two workers: completes, and equals one worker.
TEST(HardeningKinds, NmpcWithTwoWorkersEqualsOneWorker) {
  const auto kinds = io::controller_kinds();
  if (std::find(kinds.begin(), kinds.end(), "nmpc") == kinds.end()) GTEST_SKIP() << "built without Ipopt";
  const std::vector<ExperimentJob> jobs = kind_jobs({"nmpc", "nmpc+kf", "pi"}, 2);
  const ExperimentResult one = run_workers(jobs, 1);
  const ExperimentResult two = run_workers(jobs, 2);
  const ExperimentResult three = run_workers(jobs, 3);
  ASSERT_EQ(one.failed(), 0);
  ASSERT_EQ(two.failed(), 0);
  ASSERT_EQ(three.failed(), 0);
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    EXPECT_TRUE(same_trajectory(one.runs[j].trajectory, two.runs[j].trajectory)) << j;
    EXPECT_TRUE(same_trajectory(one.runs[j].trajectory, three.runs[j].trajectory)) << j;
  }
}

// ---- item 3: one controller instance handed to parallel jobs ------------------------------------

// A controller that steps another one it does not own (a factory sharing one instance). Its
// first step waits (at most 5 s) until the factory has been called `wait_for` times and
// `wait_finished` jobs have finished (the refused one: run_experiment's progress), so that the
// running job outlives the other job's registration whatever the scheduling (a job that finished
// first would free or release the shared pointer before the other registers it).
struct Gate {
  std::atomic<int> made{0}, finished{0};
  int wait_for = 0, wait_finished = 0;
  ProgressCallback progress() {
    return [this](const ExperimentProgress& p) { finished = p.done; };
  }
};

class Borrowing final : public Controller {
 public:
  Borrowing(Controller* c, std::shared_ptr<Gate> g) : c_(c), gate_(std::move(g)) {}
  std::string name() const override { return c_->name(); }
  int n() const override { return c_->n(); }
  int horizon() const override { return c_->horizon(); }
  void reset() override { c_->reset(); }
  const ControlOutput& step(const ControlInput& in) override {
    const auto t0 = std::chrono::steady_clock::now();
    while ((gate_->made.load() < gate_->wait_for || gate_->finished.load() < gate_->wait_finished) &&
           std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5))
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return c_->step(in);
  }
  const Controller* instance() const override { return c_->instance(); }

 private:
  Controller* c_;
  std::shared_ptr<Gate> gate_;
};

TEST(HardeningKinds, SharedControllerInstanceLiveInTwoJobsIsRefused) {
  const io::ScenarioFile f = short_file();
  auto shared = std::shared_ptr<Controller>(io::make_controller("pi", f));
  auto gate = std::make_shared<Gate>();
  gate->wait_for = 2;
  gate->wait_finished = 1;
  ControllerFactory borrow = [shared, gate] {
    ++gate->made;
    return std::make_unique<Borrowing>(shared.get(), gate);
  };
  const std::vector<ExperimentJob> jobs = make_jobs({f.scenario}, {{"shared", borrow}}, seed_range(2));
  ExperimentOptions o;
  o.workers = 2;
  o.stop_on_error = false;
  o.progress = gate->progress();
  const ExperimentResult r = run_experiment(jobs, o);
  // Exactly one of the two overlapping jobs runs; the other is refused before its first step.
  ASSERT_EQ(r.failed(), 1);
  const JobResult& bad = r.runs[0].ok ? r.runs[1] : r.runs[0];
  EXPECT_NE(bad.error.find("same controller instance"), std::string::npos) << bad.error;
  EXPECT_NE(bad.error.find("shared"), std::string::npos) << bad.error;
  gate->made = 0;
  gate->finished = 0;
  o.stop_on_error = true;
  EXPECT_THROW((void)run_experiment(jobs, o), ConfigError);
  // Fresh instances are fine (the address of a freed controller may be reused by the next job).
  ControllerFactory fresh = [&f] { return io::make_controller("pi", f); };
  const ExperimentResult ok = run_workers(make_jobs({f.scenario}, {{"fresh", fresh}}, seed_range(8)), 2);
  EXPECT_EQ(ok.failed(), 0);
}

// The same pointer returned twice while the first job still runs is refused too (and not freed twice).
TEST(HardeningKinds, SamePointerReturnedTwiceIsRefused) {
  const io::ScenarioFile f = short_file();
  auto gate = std::make_shared<Gate>();
  gate->wait_for = 2;
  gate->wait_finished = 1;
  std::unique_ptr<Controller> pi = io::make_controller("pi", f);
  Borrowing* raw = new Borrowing(pi.get(), gate);
  ControllerFactory same = [raw, gate] {
    ++gate->made;
    return std::unique_ptr<Controller>(raw);
  };
  ExperimentOptions o;
  o.workers = 2;
  o.stop_on_error = false;
  o.progress = gate->progress();
  const ExperimentResult r = run_experiment(make_jobs({f.scenario}, {{"same", same}}, seed_range(2)), o);
  ASSERT_EQ(r.failed(), 1);
  const JobResult& bad = r.runs[0].ok ? r.runs[1] : r.runs[0];
  EXPECT_NE(bad.error.find("same controller instance"), std::string::npos) << bad.error;
}

}  // namespace
}  // namespace r2r
