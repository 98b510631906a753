// Issue 18, items 2, 3 (wins), 4 and 10: `r2r wins` writes through the study's staging and shows
// diverged runs and duplicates; a study's move into place keeps the whole old output or the whole
// new one, takes a lock, refuses inputs it would replace; messages quote user text on one line.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "cli_run.hpp"
#include "temp_dir_test.hpp"
#include "study/study_data.hpp"

namespace {

namespace fs = std::filesystem;
using namespace r2r_test;  // the CLI harness (cli_run.hpp): run_r2r, quote, slurp, text_lines, ...

using study_data::kData;
const std::string kStep = kData + "/tiny-step.toml";
const std::string kBlowup = kData + "/blowup.toml";
using study_data::kTiny;

class HardeningWins : public r2r_test::CliTest {
 protected:
  HardeningWins() : CliTest("hard-wins") {}
};

TEST_F(HardeningWins, OutThatIsAnExistingFileExitsTwoWithAClearMessage) {
  std::ofstream(dir_ / "f") << "mine\n";
  const auto r = r2r("wins -s " + quote(kStep) + " -c pi --seeds 1 -o f");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("not a directory"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(dir_ / "f"), "mine\n");
}

TEST_F(HardeningWins, SummaryThatLinksToTheScenarioIsRefusedAndTheInputKept) {
  fs::copy_file(kStep, dir_ / "s.toml");
  const std::string before = slurp(dir_ / "s.toml");
  fs::create_directories(dir_ / "w");
  fs::create_symlink(dir_ / "s.toml", dir_ / "w" / "summary.csv");
  const auto r = r2r("wins -s s.toml -c pi --seeds 1 -o w");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("input"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(dir_ / "s.toml"), before) << "the scenario was overwritten";
}

// `r2r wins` writes as a study does (issue 17: wins is a layout of the study): the new output is
// staged beside DIR and moved into place, so an entry named like an output (a FIFO, a link to
// /dev/full) is replaced by the new file, never opened, waited on or written through.
TEST_F(HardeningWins, AFifoNamedLikeAnOutputIsReplacedNotWaitedOn) {
  fs::create_directories(dir_ / "w");
  ASSERT_EQ(::mkfifo((dir_ / "w" / "tables.md").c_str(), 0600), 0);
  const auto r = r2r("wins -s " + quote(kStep) + " -c pi --seeds 1 -o w", 30);
  EXPECT_EQ(r.status, 0) << "status " << r.status << " (124/137: blocked) " << r.err;
  EXPECT_TRUE(fs::is_regular_file(fs::symlink_status(dir_ / "w" / "tables.md")));
  EXPECT_NE(slurp(dir_ / "w" / "tables.md").find("### tiny-step"), std::string::npos);
}

TEST_F(HardeningWins, ALinkNamedLikeAnOutputIsReplacedNotWrittenThrough) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  fs::create_directories(dir_ / "w");
  fs::create_symlink("/dev/full", dir_ / "w" / "tables.md");
  const auto r = r2r("wins -s " + quote(kStep) + " -c pi --seeds 1 -o w");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::is_regular_file(fs::symlink_status(dir_ / "w" / "tables.md")));
  EXPECT_NE(slurp(dir_ / "w" / "tables.md").find("| pi | 0 |"), std::string::npos);
}

TEST_F(HardeningWins, DivergedRunsAreCountedAndNotShownAsZeros) {
  const auto r = r2r("wins -s " + quote(kStep) + " -s " + quote(kBlowup) + " -c pi,ff --seeds 2 -o w");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto csv = text_lines(slurp(dir_ / "w" / "summary.csv"));
  ASSERT_FALSE(csv.empty());
  EXPECT_NE(csv[0].find(",runs,diverged_runs,"), std::string::npos) << csv[0];
  int blowup = 0;
  for (const auto& l : csv) {
    if (l.rfind("blowup,", 0) == 0) {
      ++blowup;
      EXPECT_NE(l.find(",2,2,"), std::string::npos) << "runs 2, diverged 2: " << l;
      EXPECT_EQ(l.find(",0,0,0,0,"), std::string::npos) << "zeros for a diverged row: " << l;
    }
    if (l.rfind("tiny-step,", 0) == 0) {
      EXPECT_NE(l.find(",2,0,"), std::string::npos) << l;
    }
  }
  EXPECT_EQ(blowup, 2);
  const std::string md = slurp(dir_ / "w" / "tables.md");
  EXPECT_NE(md.find("| diverged |"), std::string::npos) << md;
  for (const auto& l : text_lines(md)) {
    if (l.rfind("| pi | 2 |", 0) == 0 || l.rfind("| ff | 2 |", 0) == 0) {
      EXPECT_EQ(l.find("0.00 ± 0.00"), std::string::npos) << l;
      EXPECT_NE(l.find("diverged"), std::string::npos) << l;
    }
  }
  EXPECT_NE(md.find("| pi | 2 |"), std::string::npos) << md;
}

TEST_F(HardeningWins, DuplicateControllersAndScenariosAreRefused) {
  for (const std::string& args :
       {"-s " + quote(kStep) + " -c pi,pi", "-s " + quote(kStep) + " -s " + quote(kStep) + " -c pi",
        "-s " + quote(kStep) + " -s copy.toml -c pi"}) {
    SCOPED_TRACE(args);
    fs::copy_file(kStep, dir_ / "copy.toml", fs::copy_options::overwrite_existing);  // same `name`
    const auto r = r2r("wins " + args + " --seeds 1 -o w");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("twice"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "w" / "summary.csv"));
  }
}

class HardeningStudyOutput : public r2r_test::CliTest {
 protected:
  HardeningStudyOutput() : CliTest("hard-study") {}
  void old_output() const {
    fs::create_directories(dir_ / "o" / "runs");
    std::ofstream(dir_ / "o" / "summary.csv") << "OLD summary\n";
    std::ofstream(dir_ / "o" / "tables.md") << "OLD tables\n";
    std::ofstream(dir_ / "o" / "manifest.txt") << "OLD manifest\n";
  }
  void expect_old_output() const {
    EXPECT_EQ(slurp(dir_ / "o" / "summary.csv"), "OLD summary\n");
    EXPECT_EQ(slurp(dir_ / "o" / "tables.md"), "OLD tables\n");
    EXPECT_EQ(slurp(dir_ / "o" / "manifest.txt"), "OLD manifest\n");
  }
};

TEST_F(HardeningStudyOutput, ARunsEntryThatIsAFileIsRefusedAndTheOldReportKept) {
  old_output();
  fs::remove_all(dir_ / "o" / "runs");
  std::ofstream(dir_ / "o" / "runs") << "a file\n";
  const auto r = r2r("study " + quote(kTiny) + " --out o --seeds 1 --workers 2");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("runs"), std::string::npos) << r.err;
  expect_old_output();
}

TEST_F(HardeningStudyOutput, ARunFileNameThatIsADirectoryKeepsTheOldReport) {
  old_output();
  fs::create_directories(dir_ / "o" / "runs" / "tiny-step__pi__seed1.csv" / "x");
  const auto r = r2r("study " + quote(kTiny) + " --out o --seeds 1 --workers 2");
  EXPECT_NE(r.status, 0) << r.err;
  expect_old_output();
  EXPECT_TRUE(fs::is_directory(dir_ / "o" / "runs" / "tiny-step__pi__seed1.csv" / "x"));
}

TEST_F(HardeningStudyOutput, OutThatLinksToAnotherFileSystemIsWritten) {
  // /dev/shm is a tmpfs: another file system than the temp directory's on most machines.
  struct stat a {}, b {};
  if (::stat("/dev/shm", &b) != 0 || ::stat(dir_.c_str(), &a) != 0 || a.st_dev == b.st_dev || ::access("/dev/shm", W_OK) != 0)
    GTEST_SKIP() << "no second file system at /dev/shm";
  const fs::path target = fs::path("/dev/shm") / ("r2r-hard-" + std::to_string(::getpid()));
  fs::remove_all(target);
  fs::create_directories(target / "runs");
  std::ofstream(target / "summary.csv") << "OLD summary\n";
  std::ofstream(target / "mine.txt") << "mine\n";
  fs::create_directory_symlink(target, dir_ / "o");
  const auto r = r2r("study " + quote(kTiny) + " --out o --seeds 1 --workers 2");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::is_symlink(dir_ / "o")) << "the link was replaced";
  EXPECT_NE(slurp(target / "summary.csv"), "OLD summary\n");
  EXPECT_EQ(slurp(target / "mine.txt"), "mine\n");
  EXPECT_TRUE(fs::exists(target / "runs" / "tiny-step__pi__seed1.csv"));
  std::error_code ec;
  fs::remove_all(target, ec);
}

TEST_F(HardeningStudyOutput, ASecondStudyOnTheSameOutIsRefusedWhileTheFirstHoldsIt) {
  old_output();
  // The lock a running study holds: flock on ".o.lock" beside --out.
  const int fd = ::open((dir_ / ".o.lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  const auto r = r2r("study " + quote(kTiny) + " --out o --seeds 1 --workers 2");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("another"), std::string::npos) << r.err;
  expect_old_output();
  ::close(fd);
  const auto again = r2r("study " + quote(kTiny) + " --out o --seeds 1 --workers 2");
  EXPECT_EQ(again.status, 0) << again.err;
}

TEST_F(HardeningStudyOutput, AnInputInsideOutWithAnOwnedNameIsRefused) {
  fs::create_directories(dir_ / "o");
  fs::copy_file(kData + "/tiny-step.toml", dir_ / "o" / "tables.md");
  std::ofstream(dir_ / "s.toml") << "[suite]\nname = \"s\"\nseeds = 1\n[[scenario]]\nfile = \"o/tables.md\"\n"
                                    "[[controller]]\nlabel = \"pi\"\nkind = \"pi\"\n";
  const std::string before = slurp(dir_ / "o" / "tables.md");
  const auto r = r2r("study s.toml --out o --workers 2");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("input"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(dir_ / "o" / "tables.md"), before);
  // The suite file itself, too.
  fs::copy_file(dir_ / "s.toml", dir_ / "o" / "summary.csv");
  const auto r2 = r2r("study o/summary.csv --out o --workers 2");
  EXPECT_EQ(r2.status, 2) << r2.err;
}

TEST_F(HardeningStudyOutput, AKilledStudysStagingDirectoryIsRemovedByTheNextRun) {
  // SIGKILL (as after a crash): no handler runs, the staging directory stays; the next study on the
  // same --out removes it (its process is gone).
  const int raw = std::system(("cd " + quote(dir_.string()) + " && timeout -s KILL 0.4 " + quote(r2r_test::cli_path()) +
                               " study " + quote(kTiny) + " --out o --seeds 40 --workers 1 >/dev/null 2>&1")
                                  .c_str());
  (void)raw;
  bool left = false;
  for (const auto& e : fs::directory_iterator(dir_)) left |= e.path().filename().string().rfind(".o.tmp-", 0) == 0;
  if (!left) GTEST_SKIP() << "the study ended before the kill";
  const auto r = r2r("study " + quote(kTiny) + " --out o --seeds 1 --workers 2");
  ASSERT_EQ(r.status, 0) << r.err;
  for (const auto& e : fs::directory_iterator(dir_))
    EXPECT_NE(e.path().filename().string().rfind(".o.tmp-", 0), 0u) << "left behind: " << e.path();
}

TEST_F(HardeningStudyOutput, UserTextInMessagesIsOneLine) {
  const auto r = r2r("study " + quote(kTiny) + " --out o --shard $'1\\n/2'");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(text_lines(r.err).size(), 1u) << r.err;
  const auto s = r2r("scenario --seed -1 -o x.toml");
  EXPECT_EQ(s.status, 2) << s.err;
  EXPECT_EQ(s.err.find("18446744073709551615"), std::string::npos) << s.err;
  EXPECT_NE(s.err.find("-1"), std::string::npos) << s.err;
  EXPECT_NE(s.err.find("negative"), std::string::npos) << s.err;
  EXPECT_FALSE(fs::exists(dir_ / "x.toml"));
}

}  // namespace
