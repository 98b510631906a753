// Issue 18 items 8 and 9 (study side): a scenario whose event time leaves the metrics window empty
// is refused where it is loaded (file:line), and a study refuses it (and any bad row) before its
// first job; a study estimates its memory up front and refuses a plan over the limit with the figure.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "cli_run.hpp"
#include "r2r/error.hpp"
#include "r2r/memory_estimate.hpp"
#include "r2r/simulation.hpp"
#include "shell_util.hpp"
#include "temp_dir_test.hpp"

namespace {

using namespace r2r;
namespace fs = std::filesystem;

std::string config_error(const Scenario& sc) {
  try {
    sc.validate();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(HardeningValidation, EventTimeMustLeaveASampleInTheMetricsWindow) {
  Scenario sc = paper_tension_step();  // dt = 0.01, duration = 3: samples t = 0 .. 2.99
  for (double bad : {3.0, 3.5, 2.995, -0.01, 1e300}) {
    SCOPED_TRACE(bad);
    sc.event_time = bad;
    const std::string msg = config_error(sc);
    EXPECT_NE(msg.find("simulation.event_time"), std::string::npos) << msg;
    EXPECT_NE(msg.find("2.99"), std::string::npos) << msg;  // the last sample time is named
  }
  for (double good : {0.0, 0.5, 2.99}) {
    SCOPED_TRACE(good);
    sc.event_time = good;
    EXPECT_EQ(config_error(sc), "");
  }
}

TEST(HardeningValidation, StudyMemoryEstimateIsTrajectoryRowsTimesWorkersPlusPlan) {
  StudyMemoryInput in;
  in.workers = 4;
  in.runs.push_back({6, 300});
  in.runs.push_back({100, 2000});
  in.plan_bytes = 12345;
  const StudyMemoryEstimate e = estimate_study_memory(in);
  EXPECT_DOUBLE_EQ(e.per_run_bytes, run_memory_bytes(100, 2000));  // the largest run
  EXPECT_DOUBLE_EQ(e.total_bytes, 4 * run_memory_bytes(100, 2000) + 12345);
  EXPECT_GT(run_memory_bytes(100, 2000), 2000.0 * (5 * 100 + 4) * 8);  // at least the doubles
  // More workers than runs: only as many runs are alive at once as there are jobs.
  in.jobs = 2;
  EXPECT_DOUBLE_EQ(estimate_study_memory(in).total_bytes, 2 * run_memory_bytes(100, 2000) + 12345);
}

class HardeningValidationCli : public r2r_test::TempDirTest {
 protected:
  HardeningValidationCli() : TempDirTest("study-hardening") {}
  int r2r(const std::string& args, std::string* err, const std::string& env = "") const {
    const r2r_test::CliResult r = r2r_test::run_r2r(args, dir_, 0, env);
    *err = r.err;
    return r.status;
  }
  void write(const std::string& name, const std::string& text) const { std::ofstream(dir_ / name) << text; }
};

const char* kGood =
    "name = \"good\"\n[simulation]\ndt = 0.01\nduration = 0.3\nevent_time = 0.1\n[plant]\nnoise = true\n"
    "[reference]\nv0 = 0.01\ntension = 30\n";

TEST_F(HardeningValidationCli, LateEventTimeIsRefusedWithFileLineBeforeAnyRun) {
  write("good.toml", kGood);
  // Line 5: event_time at the duration (no sample at or after it).
  write("late.toml",
        "name = \"late\"\n[simulation]\ndt = 0.01\nduration = 0.3\nevent_time = 0.3\n[reference]\nv0 = 0.01\ntension = 30\n");
  write("suite.toml",
        "[suite]\nname = \"s\"\nseeds = 40\n[[scenario]]\nfile = \"good.toml\"\n[[scenario]]\nfile = \"late.toml\"\n"
        "[[controller]]\nlabel = \"pi\"\nkind = \"pi\"\n");
  std::string err;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(r2r("study suite.toml --out o --workers 1", &err), 2) << err;
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_NE(err.find("late.toml:5"), std::string::npos) << err;
  EXPECT_NE(err.find("simulation.event_time"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_FALSE(fs::exists(dir_ / "o"));
  EXPECT_LT(s, 20.0) << "the good scenario's 40 runs must not run first";
  // The same file through `r2r run`.
  EXPECT_EQ(r2r("run -s late.toml -c pi -o x.csv", &err), 2) << err;
  EXPECT_NE(err.find("late.toml:5"), std::string::npos) << err;
}

TEST_F(HardeningValidationCli, PlanOverTheMemoryLimitExitsTwoWithTheFigure) {
  write("good.toml", kGood);
  write("suite.toml",
        "[suite]\nname = \"s\"\nseeds = 2\n[[scenario]]\nfile = \"good.toml\"\n[[controller]]\nlabel = \"pi\"\nkind = \"pi\"\n");
  std::string err;
  // A 6-span 30-step run is a few tens of kB: a limit of 0.01 MB (R2R_STUDY_MAX_MEMORY_MB) is below
  // the estimate (2 runs at once + the plan).
  EXPECT_EQ(r2r("study suite.toml --out o --workers 2", &err, "R2R_STUDY_MAX_MEMORY_MB=0.01"), 2) << err;
  EXPECT_NE(err.find("needs about"), std::string::npos) << err;
  EXPECT_NE(err.find("R2R_STUDY_MAX_MEMORY_MB"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_FALSE(fs::exists(dir_ / "o"));
  EXPECT_EQ(r2r("study suite.toml --out o --workers 2", &err, "R2R_STUDY_MAX_MEMORY_MB=abc"), 2) << err;
  EXPECT_NE(err.find("R2R_STUDY_MAX_MEMORY_MB"), std::string::npos) << err;
  EXPECT_EQ(r2r("study suite.toml --out o --workers 2", &err), 0) << err;
  EXPECT_TRUE(fs::exists(dir_ / "o" / "runs" / "good__pi__seed2.csv"));
}

// An allocation that fails inside a job (a machine with less free memory than the estimate allows)
// exits 2 with "out of memory", not 1 with the job's "std::bad_alloc". The address space is capped
// with `ulimit -v` (meaningless under a sanitizer, which reserves terabytes: skipped there).
TEST_F(HardeningValidationCli, OutOfMemoryInsideAJobExitsTwo) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "ulimit -v does not work under a sanitizer";
#endif
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
  GTEST_SKIP() << "ulimit -v does not work under a sanitizer";
#endif
#endif
  // N = 4000, 2000 steps: the trajectory alone is 320 MB, more than the 300 MB address space.
  write("big.toml",
        "name = \"big\"\n[line]\nn = 4000\n[simulation]\ndt = 0.01\nduration = 20.0\nevent_time = 0.5\n"
        "[plant]\nnoise = false\n[reference]\nv0 = 0.01\ntension = 30\n");
  write("suite.toml",
        "[suite]\nname = \"s\"\nseeds = 1\n[[scenario]]\nfile = \"big.toml\"\n[[controller]]\nlabel = \"ff\"\nkind = \"ff\"\n");
  std::string err;
  EXPECT_EQ(r2r("study suite.toml --out o --workers 1", &err, "ulimit -v 300000;"), 2) << err;
  EXPECT_NE(err.find("job 0 (big / ff / seed 1): out of memory"), std::string::npos) << err;
  EXPECT_EQ(err.find("std::bad_alloc"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(dir_ / "o"));
}

}  // namespace
