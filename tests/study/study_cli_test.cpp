// End-to-end tests of `r2r study`, `r2r merge` and `r2r paper` (R2R_CLI_PATH) on the tiny suite
// tests/study/data/tiny.toml (two 0.8 s scenarios x 4 rows x 3 seeds: about a second per run):
//  - shards 1/2 + 2/2 (and 1/3..3/3, merged in shuffled order) give summary.csv byte for byte,
//  - the summary matches the checked-in golden tests/study/data/tiny-summary.csv (tolerance below),
//  - diverged runs (non-finite states) are counted per row,
//  - bad input exits 2 with file/line/key and writes nothing; stale run files are removed,
//  - the plot step runs without a shell; `r2r paper` finds its suite from any working directory.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "csv_cells.hpp"
#include "r2r/mppi.hpp"

#include "cli_run.hpp"
#include "shell_util.hpp"
#include "study/study_data.hpp"

namespace {

namespace fs = std::filesystem;

const std::string kCli = r2r_test::cli_path();
using study_data::kData;
using study_data::kTiny;

using r2r_test::quote;

using r2r_test::slurp;
using r2r_test::text_lines;


using Result = r2r_test::CliResult;

class Study : public ::testing::Test {
 protected:
  static fs::path base() { return fs::temp_directory_path() / ("r2r-study-" + std::to_string(::getpid())); }
  static void SetUpTestSuite() {
    fs::remove_all(base());
    fs::create_directories(base());
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(base(), ec);
  }
  static Result run(const std::string& args, const fs::path& cwd) { return r2r_test::run_r2r(args, cwd, 0); }
  void SetUp() override {
    dir_ = base() / ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::create_directories(dir_);
  }
  Result r2r(const std::string& args) const { return run(args, dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  // `r2r study TINY --out o ARGS` in dir_, stopped by `timeout -s SIGNAL DELAY` (output discarded).
  void run_stopped(const std::string& signal, const std::string& delay, const std::string& args) const {
    const int raw = std::system(("cd " + quote(dir_.string()) + " && timeout -s " + signal + " " + delay + " " +
                                 quote(kCli) + " study " + quote(kTiny) + " --out o " + args + " >/dev/null 2>&1")
                                    .c_str());
    (void)raw;
  }
  // No staging directory (a name containing `piece`) is left in dir_.
  void expect_no_staging_dir(const std::string& piece) const {
    for (const auto& e : fs::directory_iterator(dir_))
      EXPECT_EQ(e.path().filename().string().find(piece), std::string::npos) << "staging dir left behind: " << e.path();
  }
  // One unsharded run of the tiny suite, made on first use and shared by the tests of this process.
  static fs::path full() {
    static const bool done = [] {
      const Result r = run("study " + quote(kTiny) + " --out " + quote((base() / "full").string()) + " --workers 2", base());
      EXPECT_EQ(r.status, 0) << r.err;
      return r.status == 0;
    }();
    if (!done) ADD_FAILURE() << "the unsharded tiny study failed";
    return base() / "full";
  }
  fs::path dir_;
};

// Drops the compute_time_s column (a wall time: differs between any two runs).
std::string without_compute_time(const std::string& csv) {
  std::string out;
  int col = -1;
  for (const auto& l : text_lines(csv)) {
    auto cells = r2r::test::split_csv_line(l);
    if (col < 0)
      for (std::size_t i = 0; i < cells.size(); ++i)
        if (cells[i] == "compute_time_s") col = static_cast<int>(i);
    if (col >= 0 && col < static_cast<int>(cells.size())) cells.erase(cells.begin() + col);
    for (const auto& c : cells) out += c + ",";
    out += "\n";
  }
  return out;
}

// Drops the step-time columns of tables.md (median, p99, deadline misses: wall times).
std::string without_step_times(const std::string& md) {
  std::string out;
  for (const auto& l : text_lines(md)) {
    std::string k = l;
    if (l.rfind("| ", 0) == 0 && std::count(l.begin(), l.end(), '|') == 9 && l.find("IAE") == std::string::npos) {
      std::size_t pos = 0;
      for (int pipe = 0; pipe < 6; ++pipe) pos = l.find('|', pos) + 1;
      k = l.substr(0, pos);  // through the max-amplitude cell
    }
    out += k + "\n";
  }
  return out;
}

void expect_same_runs(const fs::path& a, const fs::path& b) {
  std::set<std::string> na, nb;
  for (const auto& e : fs::directory_iterator(a / "runs")) na.insert(e.path().filename().string());
  for (const auto& e : fs::directory_iterator(b / "runs")) nb.insert(e.path().filename().string());
  EXPECT_EQ(na, nb);
  EXPECT_EQ(na.size(), 24u);
  for (const auto& n : na)
    if (nb.count(n)) {
      EXPECT_EQ(without_compute_time(slurp(a / "runs" / n)), without_compute_time(slurp(b / "runs" / n))) << n;
    }
}

TEST_F(Study, TwoShardsMergedEqualTheUnshardedRunByteForByte) {
  for (const char* s : {"1/2", "2/2"}) {
    const std::string tag = std::string("s") + s[0];
    const Result r = r2r("study " + quote(kTiny) + " --out " + tag + " --shard " + s + " --workers 2");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_FALSE(fs::exists(dir_ / tag / "summary.csv")) << "a shard writes no summary";
  }
  const Result m = r2r("merge s1 s2 --out merged");
  ASSERT_EQ(m.status, 0) << m.err;
  EXPECT_EQ(slurp(dir_ / "merged" / "summary.csv"), slurp(full() / "summary.csv"));
  EXPECT_EQ(without_step_times(slurp(dir_ / "merged" / "tables.md")), without_step_times(slurp(full() / "tables.md")));
  expect_same_runs(dir_ / "merged", full());
}

TEST_F(Study, ThreeShardsMergedInAnyOrderEqualTheUnshardedRun) {
  for (const char* s : {"1/3", "2/3", "3/3"}) {
    const Result r = r2r("study " + quote(kTiny) + " --out t" + std::string(1, s[0]) + " --shard " + s + " --workers 2");
    ASSERT_EQ(r.status, 0) << r.err;
  }
  const Result m = r2r("merge t3 t1 t2 --out merged");
  ASSERT_EQ(m.status, 0) << m.err;
  EXPECT_EQ(slurp(dir_ / "merged" / "summary.csv"), slurp(full() / "summary.csv"));
  // Incomplete, duplicated or foreign shards are refused.
  const Result missing = r2r("merge t1 t2 --out m2");
  EXPECT_EQ(missing.status, 2);
  EXPECT_NE(missing.err.find("shard 3/3 is missing"), std::string::npos) << missing.err;
  const Result twice = r2r("merge t1 t1 t2 --out m2");
  EXPECT_EQ(twice.status, 2);
  EXPECT_NE(twice.err.find("given twice"), std::string::npos) << twice.err;
  const Result foreign = r2r("merge t1 t2 t3 " + quote(full().string()) + " --out m2");
  EXPECT_EQ(foreign.status, 2) << foreign.err;
  EXPECT_FALSE(fs::exists(dir_ / "m2"));
}

// The golden summary was written by this build's `r2r study tests/study/data/tiny.toml` (AVX-512
// path). Tolerance: labels and counts exact; numbers within 1e-6 relative + 1e-9 absolute, which
// allows for a different floating-point backend but not for a change of model, metric or seed use.
TEST_F(Study, SummaryMatchesTheCheckedInGolden) {
  // The golden's MPPI rows come from the avx512 backend; the portable one rounds differently.
  if (std::string(r2r::mppi_backend()) != "avx512")
    GTEST_SKIP() << "the golden summary is the avx512 backend's; this build is " << r2r::mppi_backend();
  const auto got = text_lines(slurp(full() / "summary.csv"));
  const auto want = text_lines(slurp(kData + "/tiny-summary.csv"));
  ASSERT_EQ(got.size(), want.size());
  ASSERT_EQ(got.size(), 1u + 2 * 4 * 6);
  EXPECT_EQ(got[0], want[0]);
  for (std::size_t i = 1; i < got.size(); ++i) {
    const auto g = r2r::test::split_csv_line(got[i]), w = r2r::test::split_csv_line(want[i]);
    ASSERT_EQ(g.size(), w.size()) << got[i];
    for (std::size_t c = 0; c < g.size(); ++c) {
      char* end = nullptr;
      const double wv = std::strtod(w[c].c_str(), &end);
      if (c < 3 || *end != '\0' || w[c].find_first_not_of("0123456789") == std::string::npos) {
        EXPECT_EQ(g[c], w[c]) << "line " << i + 1 << " column " << c + 1;
      } else {
        EXPECT_NEAR(std::strtod(g[c].c_str(), nullptr), wv, 1e-9 + 1e-6 * std::abs(wv))
            << "line " << i + 1 << " column " << c + 1;
      }
    }
  }
}

TEST_F(Study, BadInputExitsTwoAndWritesNothing) {
  for (const char* f : {"tiny-step.toml", "tiny-speed-up.toml"}) fs::copy_file(kData + "/" + f, dir_ / f);
  std::ofstream(path("unknown.toml")) << slurp(kTiny) << "\n[[controller]]\nlabel = \"x\"\nkind = \"pi\"\nspeed = 1\n";
  struct Case {
    std::string args, piece;
  } cases[] = {
      {"study " + quote(kTiny) + " --out o --shard 3/2", "--shard = \"3/2\": I must be in 1..N"},
      {"study " + quote(kTiny) + " --out o --shard x", "--shard"},
      {"study nope.toml --out o", "nope.toml: cannot open suite file"},
      {"study unknown.toml --out o", "unknown.toml:45: controller[5].speed: unknown key"},
      {"study " + quote(kTiny) + " --out o/sub", ""},  // fine: parents are created (checked below)
  };
  for (std::size_t k = 0; k + 1 < std::size(cases); ++k) {
    SCOPED_TRACE(cases[k].args);
    const Result r = r2r(cases[k].args);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find(cases[k].piece), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "o"));
  }
  // --out naming a file.
  std::ofstream(path("afile")) << "keep";
  const Result f = r2r("study " + quote(kTiny) + " --out afile");
  EXPECT_EQ(f.status, 2);
  EXPECT_NE(f.err.find("exists and is not a directory"), std::string::npos) << f.err;
  EXPECT_EQ(slurp(dir_ / "afile"), "keep");
  // A paper-layout suite with other scenarios fails before any output (no map::at after a partial write).
  std::string text = slurp(kTiny);
  text.replace(text.find("[suite]\n"), 8, "[suite]\nlayout = \"paper\"\n");
  std::ofstream(path("paperish.toml")) << text;
  const Result p = r2r("study paperish.toml --out o");
  EXPECT_EQ(p.status, 2);
  EXPECT_NE(p.err.find("paperish.toml:9: scenario: layout = \"paper\""), std::string::npos) << p.err;
  expect_no_staging_dir(".o.tmp");
  EXPECT_FALSE(fs::exists(dir_ / "o"));
}

TEST_F(Study, RerunRemovesStaleRunFilesItOwnsAndKeepsOthers) {
  fs::create_directories(dir_ / "o" / "runs");
  std::ofstream(path("o/runs/old-scenario__gone__seed7.csv")) << "stale";
  std::ofstream(path("o/runs/notes.txt")) << "mine";
  std::ofstream(path("o/figure9.png")) << "stale figure";
  std::ofstream(path("o/summary.csv")) << "stale summary";
  const Result r = r2r("study " + quote(kTiny) + " --out o --seeds 1 --workers 2");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "o/runs/old-scenario__gone__seed7.csv"));
  EXPECT_FALSE(fs::exists(dir_ / "o/figure9.png"));
  EXPECT_EQ(slurp(dir_ / "o/runs/notes.txt"), "mine");
  EXPECT_TRUE(fs::exists(dir_ / "o/runs/tiny-step__pi__seed1.csv"));
  EXPECT_NE(slurp(dir_ / "o/summary.csv").find("tiny-step,pi,1,"), std::string::npos);
  expect_no_staging_dir(".tmp");
}

// Every entry under `root`: relative path -> contents ("<dir>" for a directory, "<link>" for a link).
std::map<std::string, std::string> tree(const fs::path& root) {
  std::map<std::string, std::string> out;
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return out;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    const std::string rel = fs::relative(e.path(), root).string();
    out[rel] = e.is_symlink() ? "<link>" : e.is_directory() ? "<dir>" : slurp(e.path());
  }
  return out;
}

// The entries of `got` and `want` that differ, one line each (empty if none).
std::string tree_diff(const std::map<std::string, std::string>& got, const std::map<std::string, std::string>& want) {
  std::string out;
  for (const auto& [k, v] : want)
    if (!got.count(k)) out += "  missing: " + k + "\n";
    else if (got.at(k) != v) out += "  differs: " + k + "\n";
  for (const auto& [k, v] : got)
    if (!want.count(k)) out += "  extra: " + k + "\n";
  return out;
}

// manifest.txt without the per-run metrics (they hold wall times; summary.csv has the metrics):
// every line but the "run" ones, and of those the scenario, row and seed.
std::string without_run_metrics(const std::string& manifest) {
  std::string out;
  for (const auto& l : text_lines(manifest)) {
    if (l.rfind("run\t", 0) != 0) {
      out += l + "\n";
      continue;
    }
    std::size_t cut = 0;
    for (int tab = 0; tab < 4 && cut != std::string::npos; ++tab) cut = l.find('\t', cut + 1);
    out += l.substr(0, cut) + "\n";
  }
  return out;
}

// SIGKILL at several moments of a rerun into an existing output. Either the old output is there,
// byte for byte (summary.csv, tables.md, manifest, figures and the whole runs/ tree), or the whole
// new one: the uninterrupted run's report and run files (less their wall times), the old files a
// study does not own kept, and nothing else.
TEST_F(Study, KilledStudyLeavesTheOldOutputOrTheWholeNewOne) {
  const fs::path o = dir_ / "o";
  // Files a rerun replaces (the report, a run file of this suite), removes (a stale run file and a
  // figure of its own) and keeps (the user's files in runs/).
  const std::map<std::string, std::string> old_files = {
      {"summary.csv", "OLD summary\n"},           {"tables.md", "OLD tables\n"},
      {"manifest.txt", "OLD manifest\n"},         {"figure_old.png", "OLD figure"},
      {"runs/tiny-step__pi__seed1.csv", "OLD run\n"}, {"runs/old-scenario__gone__seed7.csv", "OLD stale run\n"},
      {"runs/notes.txt", "mine\n"},               {"runs/sub/deep.txt", "mine too\n"}};
  const std::set<std::string> kept = {"runs/notes.txt", "runs/sub", "runs/sub/deep.txt"};
  int old_seen = 0;
  // The tiny study takes about 0.3 s in a release build: killed before it starts writing, in the
  // middle of its runs, and (in a fast build) after it finished.
  for (const char* delay : {"0.05", "0.15", "0.6"}) {
    SCOPED_TRACE(delay);
    fs::remove_all(o);
    for (const auto& [rel, text] : old_files) {
      fs::create_directories((o / rel).parent_path());
      std::ofstream(o / rel, std::ios::binary) << text;
    }
    const std::map<std::string, std::string> before = tree(o);
    // SIGKILL: no handler runs, so only the write order protects the output.
    run_stopped("KILL", delay, "--workers 2");
    const std::map<std::string, std::string> after = tree(o);
    if (after.count("summary.csv") && after.at("summary.csv") == old_files.at("summary.csv")) {
      ++old_seen;
      EXPECT_EQ(tree_diff(after, before), "") << "the old summary is there but the old output is not";
      continue;
    }
    // Otherwise the whole new output.
    std::map<std::string, std::string> want = tree(full());
    for (const std::string& k : kept) want[k] = before.at(k);
    std::map<std::string, std::string> got = after;
    for (auto* m : {&want, &got})
      for (auto& [k, v] : *m) {
        if (k.rfind("runs/", 0) == 0 && k.ends_with(".csv")) v = without_compute_time(v);
        if (k == "tables.md") v = without_step_times(v);
        if (k == "manifest.txt") v = without_run_metrics(v);
      }
    EXPECT_EQ(tree_diff(got, want), "") << "neither the old output nor the whole new one";
  }
  EXPECT_GT(old_seen, 0) << "no kill came before the move into place";
}

TEST_F(Study, InterruptedStudyRemovesItsStagingDirectory) {
  fs::create_directories(dir_ / "o");
  std::ofstream(path("o/summary.csv")) << "OLD\n";
  for (const char* sig : {"INT", "TERM"}) {
    SCOPED_TRACE(sig);
    // The study is still running after 0.6 s (320 jobs, ~3 s); the signal handler removes the staging
    // directory before the default disposition ends the process.
    run_stopped(sig, "0.6", "--seeds 40 --workers 1");
    expect_no_staging_dir(".o.tmp");
    const std::string summary = slurp(dir_ / "o" / "summary.csv");
    if (summary != "OLD\n") {
      EXPECT_EQ(text_lines(summary).size(), 1u + 2 * 4 * 40) << "partial summary";
    }
  }
}

TEST_F(Study, StagingDirectoryOfADeadProcessIsRemovedByTheNextRun) {
  // A pid whose process has exited (a forked child, reaped) names the stale directory.
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ::waitpid(child, nullptr, 0);
  const fs::path stale = dir_ / (".o.tmp-" + std::to_string(child) + "-abcdef");
  const fs::path live = dir_ / (".o.tmp-" + std::to_string(::getpid()) + "-ghijkl");
  fs::create_directories(stale / "runs");
  std::ofstream((stale / "runs" / "x.csv").string()) << "x";
  fs::create_directories(live);
  std::ofstream(path("unrelated.tmp-1-x")) << "keep";
  const Result r = r2r("study " + quote(kTiny) + " --out o --seeds 1 --workers 2");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_FALSE(fs::exists(stale)) << "the dead process's staging directory stays";
  EXPECT_TRUE(fs::exists(live)) << "a live process's staging directory was removed";
  EXPECT_TRUE(fs::exists(dir_ / "unrelated.tmp-1-x"));
}

TEST_F(Study, PlotStepRunsWithoutAShell) {
  // Debian's python3-matplotlib / python3-numpy serve /usr/bin/python3 (cheaper than importing them).
  if (!fs::is_directory("/usr/lib/python3/dist-packages/matplotlib") || !fs::is_directory("/usr/lib/python3/dist-packages/numpy"))
    GTEST_SKIP() << "/usr/bin/python3 lacks matplotlib/numpy (scripts/install-deps.sh)";
  fs::copy_file(kData + "/tiny-step.toml", dir_ / "tiny-step.toml");
  std::ofstream(path("plots.toml")) << "[suite]\nname = \"plots\"\nseeds = 1\nplots = \"paper\"\n"
                                       "[[scenario]]\nfile = \"tiny-step.toml\"\n"
                                       "[[controller]]\nlabel = \"pi\"\nkind = \"pi\"\n";
  const std::string out = "o'; touch pwned; '";
  const Result r = r2r("study plots.toml --out " + quote(out) + " --workers 2");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(dir_ / out / "figure_tiny-step.png"));
  EXPECT_FALSE(fs::exists(dir_ / "pwned"));
}

TEST_F(Study, DivergedRunsAreCountedPerRow) {
  std::ofstream(path("div.toml")) << "[suite]\nname = \"div\"\nseeds = 2\n"
                                     "[[scenario]]\nfile = " << quote(kData + "/blowup.toml") << "\n"
                                     "[[scenario]]\nfile = " << quote(kData + "/tiny-step.toml") << "\n"
                                     "[[controller]]\nlabel = \"ff\"\nkind = \"ff\"\n";
  const Result r = r2r("study div.toml --out o --workers 2");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string summary = slurp(dir_ / "o" / "summary.csv");
  EXPECT_NE(summary.find(",seeds,diverged_runs,"), std::string::npos);
  const auto all = text_lines(summary);
  ASSERT_FALSE(all.empty());
  const auto head = r2r::test::split_csv_line(all[0]);
  const auto col = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(head.begin(), head.end(), name) - head.begin());
  };
  const std::size_t seeds = col("seeds"), diverged = col("diverged_runs");
  ASSERT_LT(diverged, head.size());
  for (const auto& l : all) {
    const auto c = r2r::test::split_csv_line(l);
    ASSERT_EQ(c.size(), head.size()) << l;
    if (l.rfind("blowup,", 0) == 0) {
      EXPECT_EQ(c[seeds] + "," + c[diverged], "2,2") << l;
      EXPECT_EQ(c[col("torque_tv_mean")], "nan") << "a diverged run has no torque activity: " << l;
    }
    if (l.rfind("tiny-step,", 0) == 0) {
      EXPECT_EQ(c[seeds] + "," + c[diverged], "2,0") << l;
    }
  }
  const std::string md = slurp(dir_ / "o" / "tables.md");
  EXPECT_NE(md.find("| convergence time (s) | ff (2 diverged) |"), std::string::npos) << md;
  EXPECT_NE(md.find("- blowup x `ff`: 2 of 2"), std::string::npos) << md;
  EXPECT_EQ(md.find("- tiny-step x `ff`"), std::string::npos) << md;
}

TEST_F(Study, PaperFindsItsSuiteFromAnyWorkingDirectory) {
  // A bad shard spec is rejected; a one-job slice runs from a directory without scenarios/ or suites/.
  const Result r = r2r("paper --out o --shard 2/1");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--shard"), std::string::npos) << r.err;
  const Result h = r2r("paper --seeds 1 --samples 400 --ess-iterations 1 --out o --no-plots --shard 1/40 --workers 2");
  ASSERT_EQ(h.status, 0) << h.err;
  EXPECT_TRUE(fs::exists(dir_ / "o" / "manifest.txt"));
  EXPECT_NE(slurp(dir_ / "o" / "manifest.txt").find("suite\tpaper"), std::string::npos);
}

}  // namespace
