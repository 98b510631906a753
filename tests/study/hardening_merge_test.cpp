// Issue 18, items 7 and 10: `r2r merge` reads manifests with a size cap and the scenario reader's
// rules (regular files only), parses every integer with its range and no narrowing, checks every
// shard's header, row set and runs against the others, and refuses with exit 2 naming file:line.
#include <gtest/gtest.h>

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

using study_data::kTiny;

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kUnderSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kUnderSanitizer = true;
#else
constexpr bool kUnderSanitizer = false;
#endif
#else
constexpr bool kUnderSanitizer = false;
#endif

class HardeningMerge : public r2r_test::TempDirTest {
 protected:
  HardeningMerge() : TempDirTest("hard-merge") {}
  static fs::path shards() { return fs::temp_directory_path() / ("r2r-hard-merge-shards-" + std::to_string(::getpid())); }
  static void SetUpTestSuite() {
    fs::remove_all(shards());
    fs::create_directories(shards());
    for (const char* s : {"1", "2"}) {
      const auto r = run_r2r("study " + quote(kTiny) + " --seeds 1 --workers 2 --no-plots --shard " + s + "/2 --out s" + s,
                             shards());
      ASSERT_EQ(r.status, 0) << r.err;
    }
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(shards(), ec);
  }
  void SetUp() override {
    TempDirTest::SetUp();
    for (const char* s : {"s1", "s2"}) fs::copy(shards() / s, dir_ / s, fs::copy_options::recursive);
  }
  // Replaces the manifest line of shard `s` starting with `key` (the first one) by `with` ("" drops it).
  void edit(const std::string& s, const std::string& key, const std::string& with) const {
    const fs::path p = dir_ / s / "manifest.txt";
    std::string out;
    bool done = false;
    for (const auto& l : text_lines(slurp(p))) {
      if (!done && l.rfind(key, 0) == 0) {
        done = true;
        if (!with.empty()) out += with + "\n";
        continue;
      }
      out += l + "\n";
    }
    ASSERT_TRUE(done) << key;
    std::ofstream(p, std::ios::binary) << out;
  }
  // merge s1 s2 under a 4 GiB address-space limit (today's unbounded reads fail fast, not the
  // machine). A sanitizer reserves terabytes of shadow memory at start-up, so there the limit is
  // left out: the 60 s kill still bounds an unbounded read, and the refusals are checked the same.
  r2r_test::CliResult merge() const {
    return run_r2r("merge s1 s2 --out m --no-plots", dir_, 60, kUnderSanitizer ? "" : "ulimit -v 4194304;");
  }
  void expect_refused(const r2r_test::CliResult& r, const std::string& where, const std::string& rule) const {
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find(where), std::string::npos) << "no " << where << " in: " << r.err;
    EXPECT_NE(r.err.find(rule), std::string::npos) << "no " << rule << " in: " << r.err;
    EXPECT_EQ(text_lines(r.err).size(), 1u) << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "m" / "summary.csv"));
  }
};

TEST_F(HardeningMerge, UntouchedShardsMerge) {
  const auto r = merge();
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir_ / "m" / "summary.csv"));
}

TEST_F(HardeningMerge, AManifestThatIsADeviceIsRefusedNotReadForever) {
  fs::remove(dir_ / "s2" / "manifest.txt");
  fs::create_symlink("/dev/zero", dir_ / "s2" / "manifest.txt");
  expect_refused(merge(), "s2/manifest.txt", "regular file");
}

TEST_F(HardeningMerge, AHugeShardCountIsRefusedBeforeAnyAllocation) {
  edit("s1", "shard\t", "shard\t1\t2147483647");
  expect_refused(merge(), "s1/manifest.txt:9", "shard");
}

TEST_F(HardeningMerge, SixtyFourBitFieldsAreNotNarrowed) {
  edit("s1", "shard\t", "shard\t4294967297\t4294967298");
  edit("s2", "shard\t", "shard\t4294967298\t4294967298");
  expect_refused(merge(), "manifest.txt:9", "shard");
}

TEST_F(HardeningMerge, NegativeSeedsAreRefused) {
  for (const char* s : {"s1", "s2"}) edit(s, "seeds\t", "seeds\t-1");
  expect_refused(merge(), "manifest.txt:8", "seeds");
}

TEST_F(HardeningMerge, AManifestMissingARowIsRefused) {
  // The first shard's header decided the rows: a row it lacks vanished from the merged tables.
  // Either rule catches it first: its runs no longer fit the jobs of the header, or its header
  // differs from the other shard's.
  edit("s1", "row\tpi\t", "");
  expect_refused(merge(), "s1/manifest.txt:", "run");
  // The same row missing from the second shard only: its header differs from the first's.
  fs::remove_all(dir_ / "s1");
  fs::copy(shards() / "s1", dir_ / "s1", fs::copy_options::recursive);
  edit("s2", "row\tpi\t", "");
  expect_refused(merge(), "s2/manifest.txt:", "");
}

TEST_F(HardeningMerge, EveryShardsHeaderIsCompared) {
  edit("s2", "title\t", "title\tAnother study");
  expect_refused(merge(), "s2/manifest.txt:3", "title");
}

TEST_F(HardeningMerge, ARunOfAnotherShardOrSeedIsRefused) {
  // shard 2 claims a run with a seed the study does not have.
  const auto lines = text_lines(slurp(dir_ / "s2" / "manifest.txt"));
  std::string run;
  for (const auto& l : lines)
    if (l.rfind("run\t", 0) == 0) run = l;
  ASSERT_FALSE(run.empty());
  const std::size_t a = run.find('\t', run.find('\t', 4) + 1) + 1, b = run.find('\t', a);
  edit("s2", run, run.substr(0, a) + "7" + run.substr(b));
  expect_refused(merge(), "s2/manifest.txt", "seed");
}

TEST_F(HardeningMerge, AFifoManifestWithoutAWriterIsRefusedInTime) {
  fs::remove(dir_ / "s2" / "manifest.txt");
  ASSERT_EQ(::mkfifo((dir_ / "s2" / "manifest.txt").c_str(), 0600), 0);
  const auto r = run_r2r("merge s1 s2 --out m --no-plots", dir_, 30);
  EXPECT_EQ(r.status, 2) << "status " << r.status << " (137: blocked) " << r.err;
  EXPECT_NE(r.err.find("s2/manifest.txt"), std::string::npos) << r.err;
}

}  // namespace
