// Issue 17 item 3 (the controller-kind grammar parsed once): the kinds `r2r run -c` accepts work in
// a suite row (parsed into SuiteRow::parsed when the suite is read), and a bad kind is refused with
// the grammar's rule (io::controller_kind_rule) by make_controller and by the suite reader alike
// (tests/python/test_run_suite.py checks Python's refusal against the same rule).
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/suite.hpp"
#include "r2r/study.hpp"
#include "study/study_data.hpp"

namespace r2r {
namespace {

namespace fs = std::filesystem;

using study_data::kData;

class KindGrammar : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("r2r-kind-grammar-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    fs::copy_file(kData + "/tiny-step.toml", dir_ / "tiny-step.toml", fs::copy_options::overwrite_existing);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  // A suite of the tiny step scenario with one row of this kind; the ConfigError's text ("" when it loads).
  std::string load(const std::string& kind, io::Suite* out = nullptr) const {
    std::ofstream(dir_ / "s.toml") << "[suite]\nname = \"k\"\nseeds = 1\n\n[[scenario]]\nfile = \"tiny-step.toml\"\n\n"
                                      "[[controller]]\nlabel = \"x\"\nkind = \"" + kind + "\"\nsamples = 64\n";
    try {
      io::Suite s = io::load_suite((dir_ / "s.toml").string());
      if (out) *out = std::move(s);
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

std::string make_error(const std::string& kind, const io::ScenarioFile& f) {
  try {
    (void)io::make_controller(kind, f);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST_F(KindGrammar, SuiteRowsParseTheKindOnceIntoTheSameValue) {
  for (const char* kind : {"mppi+kf", "lmpc-l1+kf", "mppi+startup+kf", "pi+startup", "mppi+effects+oracle"}) {
    io::Suite s;
    ASSERT_EQ(load(kind, &s), "") << kind;
    ASSERT_EQ(s.rows.size(), 1u);
    const io::ControllerKind want = io::parse_controller_kind(kind);
    EXPECT_EQ(s.rows[0].parsed.canonical(), want.canonical()) << kind;
    EXPECT_EQ(s.rows[0].parsed.base, want.base) << kind;
    EXPECT_EQ(s.rows[0].parsed.kf, want.kf) << kind;
    // The parsed value builds the same controller as the text does.
    const auto a = io::make_controller(s.rows[0].parsed, s.scenarios[0].file);
    const auto b = io::make_controller(kind, s.scenarios[0].file);
    EXPECT_EQ(a->name(), b->name()) << kind;
  }
}

TEST_F(KindGrammar, ABadKindIsRefusedWithTheSameRuleByMakeControllerAndTheSuite) {
  const io::ScenarioFile f = io::load_scenario((dir_ / "tiny-step.toml").string());
  for (const char* kind : {"mppi+foo", "lmpc+kff", "foo+kf", "nmpc9", "pi+drive", "mppi+kf+kf", "lmpc+"}) {
    const std::string rule = io::controller_kind_rule(kind);
    ASSERT_FALSE(rule.empty()) << kind;
    const std::string m = make_error(kind, f), s = load(kind);
    EXPECT_NE(m.find(rule), std::string::npos) << kind << ": make_controller: " << m << "\nrule: " << rule;
    EXPECT_NE(s.find(rule), std::string::npos) << kind << ": suite: " << s << "\nrule: " << rule;
    EXPECT_NE(s.find("controller[1].kind"), std::string::npos) << s;  // the suite names the row and key
    EXPECT_NE(s.find("s.toml:"), std::string::npos) << s;             // and the file
  }
}

// A suite row with a suffixed kind runs through the study library (r2r::study::run_suite), as `r2r
// run -c mppi+kf` does: one run per seed, a summary line per span, finite metrics.
TEST_F(KindGrammar, ASuiteWithAnMppiKfRowRuns) {
  io::Suite s;
  ASSERT_EQ(load("mppi+kf", &s), "");
  study::StudyOptions o;
  o.out = (dir_ / "out").string();
  o.quiet = true;
  o.seeds = 2;
  const study::StudyResult r = study::run_suite(s, o);
  EXPECT_EQ(r.runs, 2u);
  EXPECT_EQ(r.total_jobs, 2u);
  std::ifstream in(dir_ / "out" / "summary.csv");
  std::stringstream text;
  text << in.rdbuf();
  int rows = 0;
  for (std::string line; std::getline(text, line);) {
    if (line.rfind("tiny-step,x,", 0) != 0) continue;
    ++rows;
    EXPECT_EQ(line.find("nan"), std::string::npos) << line;
  }
  EXPECT_EQ(rows, 6);  // one per span
  EXPECT_TRUE(fs::exists(dir_ / "out" / "runs" / "tiny-step__x__seed1.csv"));
}

}  // namespace
}  // namespace r2r
