// Issue 17 item 4: `r2r wins` is a layout of the study. Its jobs run through run_suite (staging, run
// CSVs, manifest, shards, `r2r merge`), a suite file with layout = "wins" gives the same report, and
// the manifest keeps each run's quality criteria exactly (the report is computed from it alone).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "csv_cells.hpp"
#include "cli_run.hpp"
#include "r2r/error.hpp"
#include "r2r/study.hpp"
#include "study/study_data.hpp"
#include "temp_dir_test.hpp"

namespace {

namespace fs = std::filesystem;
using namespace r2r_test;  // the CLI harness (cli_run.hpp): run_r2r, quote, slurp, text_lines, ...

const std::string kWinsScenario = study_data::kData + "/tiny-step.toml";

/// summary.csv's cells without the wall-clock columns (compute times, misses, real-time factor).
std::vector<std::vector<std::string>> cells_without_timing(const std::string& csv) {
  const std::vector<std::string> lines = text_lines(csv);
  std::vector<std::vector<std::string>> out;
  if (lines.empty()) return out;
  const std::vector<std::string> head = r2r::test::split_csv_line(lines[0]);
  for (const auto& l : lines) {
    const std::vector<std::string> c = r2r::test::split_csv_line(l);
    std::vector<std::string> keep;
    for (std::size_t i = 0; i < c.size() && i < head.size(); ++i)
      if (head[i] != "compute_median_ms" && head[i] != "compute_p99_ms" && head[i] != "deadline_misses" &&
          head[i] != "realtime_factor")
        keep.push_back(c[i]);
    out.push_back(keep);
  }
  return out;
}

std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> v;
  for (const auto& e : fs::directory_iterator(dir)) v.push_back(e.path().filename().string());
  std::sort(v.begin(), v.end());
  return v;
}

class WinsLayout : public r2r_test::CliTest {
 protected:
  WinsLayout() : CliTest("wins-layout") {}
  const std::string wins_ = "wins -s " + quote(kWinsScenario) + " -c pi,lmpc+kf --seeds 2 --workers 2 ";
};

TEST_F(WinsLayout, ShardsMergeToTheUnshardedReportAndTheRunFilesNameTheKinds) {
  auto r = r2r(wins_ + "-o all");
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f : {"summary.csv", "tables.md", "manifest.txt"}) EXPECT_TRUE(fs::is_regular_file(dir_ / "all" / f)) << f;
  EXPECT_EQ(names_in(dir_ / "all" / "runs"),
            (std::vector<std::string>{"tiny-step__lmpc+kf__seed1.csv", "tiny-step__lmpc+kf__seed2.csv",
                                      "tiny-step__pi__seed1.csv", "tiny-step__pi__seed2.csv"}));
  const std::string want = slurp(dir_ / "all" / "summary.csv");
  ASSERT_EQ(text_lines(want).size(), 3u) << want;
  EXPECT_EQ(text_lines(want)[0].rfind("scenario,controller,criterion,runs,diverged_runs,iae_mean,", 0), 0u) << want;
  EXPECT_NE(want.find("\ntiny-step,lmpc+kf,l1,2,0,"), std::string::npos) << want;

  r = r2r(wins_ + "--shard 1/2 -o s1");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "s1" / "summary.csv")) << "a shard writes no report";
  r = r2r(wins_ + "--shard 2/2 -o s2");
  ASSERT_EQ(r.status, 0) << r.err;
  r = r2r("merge s2 s1 --out m");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(cells_without_timing(slurp(dir_ / "m" / "summary.csv")), cells_without_timing(want));
  EXPECT_EQ(names_in(dir_ / "m" / "runs"), names_in(dir_ / "all" / "runs"));
  EXPECT_NE(slurp(dir_ / "m" / "tables.md").find("### tiny-step (criterion: l1, 2 seeds;"), std::string::npos);
  // The same run as the unsharded one (a job's result does not depend on its shard).
  EXPECT_EQ(slurp(dir_ / "m" / "runs" / "tiny-step__lmpc+kf__seed2.csv").substr(0, 200),
            slurp(dir_ / "all" / "runs" / "tiny-step__lmpc+kf__seed2.csv").substr(0, 200));
}

TEST_F(WinsLayout, ASuiteWithLayoutWinsReportsWhatTheCommandReports) {
  fs::copy_file(kWinsScenario, dir_ / "tiny-step.toml");
  std::ofstream(dir_ / "suite.toml") << "[suite]\nname = \"w\"\nseeds = 2\nlayout = \"wins\"\n\n"
                                        "[[scenario]]\nfile = \"tiny-step.toml\"\n\n"
                                        "[[controller]]\nlabel = \"pi\"\nkind = \"pi\"\n\n"
                                        "[[controller]]\nlabel = \"lmpc+kf\"\nkind = \"lmpc+kf\"\n";
  auto r = r2r("study suite.toml --out st --workers 2");
  ASSERT_EQ(r.status, 0) << r.err;
  r = r2r(wins_ + "-o w");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto got = cells_without_timing(slurp(dir_ / "st" / "summary.csv"));
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got, cells_without_timing(slurp(dir_ / "w" / "summary.csv")));
}

TEST(WinsLayoutManifest, KeepsEachRunsQualityCriteriaAndWallTimeExactly) {
  r2r::study::StudyManifest m;
  m.suite = m.title = "w";
  m.layout = "wins";
  m.plots = "none";
  m.fingerprint = "0";
  m.seeds = 1;
  m.total_jobs = 1;
  m.scenarios.push_back({"sc", "band", 0.1 + 0.2});
  m.rows.push_back({"mppi+kf", "mppi+kf", "", ""});
  r2r::study::RunRecord rec;
  rec.scenario = "sc";
  rec.row = "mppi+kf";
  rec.seed = 1;
  rec.quality.band_steps = 123456789012L;
  rec.quality.limit_violations = 7;
  rec.quality.final_offset = 1.0 / 3.0;
  rec.wall_time_s = std::nextafter(0.25, 1.0);
  m.runs.push_back(rec);
  const std::string text = r2r::study::manifest_text(m);
  const r2r::study::StudyManifest back = r2r::study::parse_manifest(text, "m.txt");
  ASSERT_EQ(back.runs.size(), 1u);
  EXPECT_EQ(back.scenarios[0].criterion, "band");
  EXPECT_EQ(back.scenarios[0].duration, 0.1 + 0.2);
  EXPECT_EQ(back.runs[0].quality.band_steps, 123456789012L);
  EXPECT_EQ(back.runs[0].quality.limit_violations, 7);
  EXPECT_EQ(back.runs[0].quality.final_offset, 1.0 / 3.0);
  EXPECT_EQ(back.runs[0].wall_time_s, std::nextafter(0.25, 1.0));
  EXPECT_EQ(r2r::study::manifest_text(back), text);
  // A manifest of the last version (no quality fields) is refused with the version it needs.
  std::string old = text;
  old.replace(old.find("\t3\n"), 3, "\t2\n");
  EXPECT_THROW((void)r2r::study::parse_manifest(old, "m.txt"), r2r::ConfigError);
}

}  // namespace
