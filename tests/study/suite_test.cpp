// Suite files (src/io/scenario/suite.cpp): shard specs, file-name rules and the strict reader, in process.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "config_error.hpp"
#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/suite.hpp"
#include "r2r/line_generator.hpp"
#include "temp_dir_test.hpp"
#include "study/study_data.hpp"

namespace {

namespace fs = std::filesystem;
using r2r::ConfigError;

using study_data::kData;

using r2r_test::config_error_of;

TEST(Shard, ParsesAndDealsJobsRoundRobin) {
  const auto s = r2r::io::parse_shard("2/3");
  EXPECT_EQ(s.index, 2);
  EXPECT_EQ(s.count, 3);
  EXPECT_FALSE(s.owns(0));
  EXPECT_TRUE(s.owns(1));
  EXPECT_TRUE(s.owns(4));
  // Every job belongs to exactly one shard.
  for (std::size_t j = 0; j < 50; ++j) {
    int owners = 0;
    for (int i = 1; i <= 7; ++i) owners += r2r::io::Shard{i, 7}.owns(j) ? 1 : 0;
    EXPECT_EQ(owners, 1) << j;
  }
}

TEST(Shard, RejectsMalformedSpecs) {
  for (const char* bad : {"", "1", "/2", "1/", "0/2", "3/2", "1/0", "-1/2", "1/2/3", "a/b", "1 /2", "1/1000001"}) {
    const std::string msg = config_error_of([&] { r2r::io::parse_shard(bad); });
    EXPECT_NE(msg.find("--shard"), std::string::npos) << "accepted \"" << bad << "\"";
  }
}

TEST(FileComponent, RejectsPathsAndControlCharacters) {
  EXPECT_EQ(r2r::io::file_component_rule("paper-tension-step"), "");
  EXPECT_EQ(r2r::io::file_component_rule("mppi_l1_ess"), "");
  const std::vector<std::string> bad_names = {"", "a/b", "..", ".hidden", "../x", "a b", "tab\there", "nl\n", "a__b",
                                             "quote'", std::string(65, 'x')};
  for (const std::string& bad : bad_names)
    EXPECT_NE(r2r::io::file_component_rule(bad), "") << "accepted \"" << bad << "\"";
}

class SuiteFile : public r2r_test::TempDirTest {
 protected:
  SuiteFile() : TempDirTest("suite") {}
  void SetUp() override {
    TempDirTest::SetUp();
    for (const char* f : {"tiny-step.toml", "tiny-speed-up.toml"}) fs::copy_file(kData + "/" + f, dir_ / f);
  }
  std::string write(const std::string& text) const {
    const std::string p = (dir_ / "s.toml").string();
    std::ofstream(p) << text;
    return p;
  }
};

const std::string kHead = "[suite]\nname = \"t\"\nseeds = 2\n\n[[scenario]]\nfile = \"tiny-step.toml\"\n\n";
const std::string kRow = "[[controller]]\nlabel = \"pi\"\nkind = \"pi\"\n";

/// The TOML text a row's flag key set in section.key ("" when none).
std::string row_value(const r2r::io::SuiteRow& row, const std::string& section, const std::string& key) {
  for (const r2r::io::SectionValue& v : row.values)
    if (v.section == section && v.key == key) return v.toml_value;
  return "";
}

TEST_F(SuiteFile, ReadsTheTinySuite) {
  const auto s = r2r::io::load_suite(kData + "/tiny.toml");
  EXPECT_EQ(s.name, "tiny");
  EXPECT_EQ(s.seeds, 3);
  ASSERT_EQ(s.scenarios.size(), 2u);
  EXPECT_EQ(s.scenarios[1].file.scenario.name, "tiny-speed-up");
  ASSERT_EQ(s.rows.size(), 4u);
  EXPECT_EQ(s.rows[0].match_amplitude, "mppi");
  EXPECT_EQ(row_value(s.rows[1], "mppi", "samples"), "300");
  EXPECT_EQ(row_value(s.rows[2], "cost", "l1"), "true");  // cost = "quadratic+l1"
  ASSERT_EQ(s.rows[2].sections.size(), 1u);  // sections.mppi = { horizon = 6 }
  EXPECT_EQ(s.rows[2].sections[0].section, "mppi");
  EXPECT_EQ(s.rows[2].sections[0].key, "horizon");
  EXPECT_EQ(s.rows[2].sections[0].toml_value, "6");
}

TEST_F(SuiteFile, ShippedPaperSuiteLoads) {
  const auto s = r2r::io::load_suite(std::string(R2R_SOURCE_DIR) + "/suites/paper.toml");
  EXPECT_EQ(s.layout, "paper");
  EXPECT_EQ(s.rows.size(), 11u);
  EXPECT_EQ(s.rows.front().label, "lmpc");
  // Issue 19 item 5: the tuned-λ MPPI-L1 (eq. 8 kept) and the LMPC-L1 matched to its amplitude, last.
  ASSERT_GE(s.rows.size(), 11u);
  EXPECT_EQ(s.rows[9].label, "mppi_l1_lambda10");
  EXPECT_EQ(row_value(s.rows[9], "mppi", "lambda"), "10");
  EXPECT_EQ(row_value(s.rows[9], "mppi", "iterations"), "3");
  EXPECT_EQ(s.rows[10].label, "lmpc_l1_matched");
  EXPECT_EQ(s.rows[10].match_amplitude, "mppi_l1_lambda10");
  // The eq.-8-consistent row (R follows the ESS temperature) sits beside the weights-only one.
  const auto eq8 = std::find_if(s.rows.begin(), s.rows.end(), [](const auto& r) { return r.label == "mppi_l1_ess_eq8"; });
  ASSERT_NE(eq8, s.rows.end());
  EXPECT_FALSE(eq8->sections.empty());
}

// The scaling study's suites (scripts/scaling_suites.py, docs/scaling.md): every N loads, with 10
// generated lines x both events, the dense LMPC only up to N = 100, and MPPI's K per step falling with N.
TEST_F(SuiteFile, ShippedScalingSuitesLoad) {
  long previous_k = 1L << 40;
  for (const int n : {6, 12, 24, 48, 100, 200}) {
    const auto s = r2r::io::load_suite(std::string(R2R_SOURCE_DIR) + "/suites/scaling-n" + std::to_string(n) + ".toml");
    EXPECT_EQ(s.scenarios.size(), 20u) << n;
    const auto has = [&](const std::string& label) {
      return std::any_of(s.rows.begin(), s.rows.end(), [&](const auto& r) { return r.label == label; });
    };
    for (const char* label : {"pi", "lmpc_sparse", "lmpc_l1_sparse", "mppi", "mppi_l1"}) EXPECT_TRUE(has(label)) << n << label;
    EXPECT_EQ(has("lmpc_dense"), n <= 100) << n;
    const auto mppi = std::find_if(s.rows.begin(), s.rows.end(), [](const auto& r) { return r.label == "mppi"; });
    ASSERT_NE(mppi, s.rows.end());
    // The period's budget: rollouts per control step over all iterations (tuned per N).
    const std::string iterations = row_value(*mppi, "mppi", "iterations");
    const long k = std::stol("0" + row_value(*mppi, "mppi", "samples")) * (iterations.empty() ? 1 : std::stol(iterations));
    EXPECT_GT(k, 0) << n;
    EXPECT_LT(k, previous_k) << n;
    previous_k = k;
  }
}

// The normals comparison suite (docs/mppi.md, "Noise"): each paper MPPI row twice, the second
// with [mppi] normals = "icdf16" through its sections, which builds an icdf16 controller.
TEST_F(SuiteFile, ShippedNormalsSuitePairsEveryRow) {
  const auto s = r2r::io::load_suite(std::string(R2R_SOURCE_DIR) + "/suites/paper-normals.toml");
  ASSERT_EQ(s.rows.size(), 6u);
  EXPECT_EQ(s.scenarios.size(), 2u);
  for (std::size_t i = 0; i < s.rows.size(); i += 2) {
    EXPECT_EQ(s.rows[i + 1].label, s.rows[i].label + "_icdf16");
    EXPECT_TRUE(s.rows[i].sections.empty()) << s.rows[i].label;
    ASSERT_FALSE(s.rows[i + 1].sections.empty()) << s.rows[i + 1].label;
    const auto f = r2r::io::scenario_for_row(s.scenarios[0].file, s.rows[i + 1]);
    EXPECT_EQ(r2r::io::make_mppi_settings(f).normals, r2r::NormalTransform::kIcdf16) << s.rows[i + 1].label;
    EXPECT_EQ(r2r::io::make_mppi_settings(r2r::io::scenario_for_row(s.scenarios[0].file, s.rows[i])).normals,
              r2r::NormalTransform::kBoxMuller);
  }
}

TEST_F(SuiteFile, RowSectionsReplaceScenarioKeys) {
  const auto s = r2r::io::load_suite(kData + "/tiny.toml");
  const r2r::io::ScenarioFile& file = s.scenarios[0].file;
  const auto f = r2r::io::scenario_for_row(file, s.rows[2]);  // sections.mppi = { horizon = 6 }
  EXPECT_NE(file.controllers.mppi.horizon, 6);
  EXPECT_EQ(f.controllers.mppi.horizon, 6);
  EXPECT_EQ(r2r::io::make_mppi_settings(f).horizon, 6);
  EXPECT_TRUE(f.controllers.has("mppi.horizon"));
  ASSERT_FALSE(f.values.empty());
  EXPECT_EQ(f.text, file.text);  // the file's own text is kept; the row's keys are set over it
  const auto g = r2r::io::scenario_for_row(file, s.rows[3]);  // no sections, no keys: the file as read
  EXPECT_TRUE(g.values.empty());
  EXPECT_EQ(g.controllers.mppi.horizon, file.controllers.mppi.horizon);
}

TEST_F(SuiteFile, StrictValidationNamesFileLineAndKey) {
  struct Case {
    std::string text, piece;
  };
  const std::vector<Case> cases = {
      {kHead + kRow + "colour = \"red\"\n", "s.toml:11: controller[1].colour: unknown key"},
      {kHead + kRow + "samples = 0\n", "controller[1].samples: must be >= 1"},
      {kHead + "[[controller]]\nlabel = \"a/b\"\nkind = \"pi\"\n", "controller[1].label: may hold only"},
      {kHead + "[[controller]]\nlabel = \"x\"\nkind = \"nmpc9\"\n", "controller[1].kind: \"nmpc9\": unknown controller (one of"},
      {kHead + kRow + kRow, "label: \"pi\" is used by two rows"},
      {kHead + kRow + "match_amplitude = \"mppi\"\n", "match_amplitude: calibrates the LMPC"},
      {"[suite]\nname = \"t\"\n[[scenario]]\nfile = \"nope.toml\"\n" + kRow, "scenario[1].file: no such scenario file"},
      {"[suite]\nname = \"t\"\n[[scenario]]\ngenerate = { spans = 0, event = \"tension-step\", seed = 3 }\n" + kRow,
       "scenario[1].generate.spans: must be >= 1"},
      {"[suite]\nname = \"t\"\n[[scenario]]\ngenerate = { spans = 12, event = \"jump\" }\n" + kRow,
       "scenario[1].generate.event: must be one of"},
      {"[suite]\nname = \"t\"\nseeds = 0\n[[scenario]]\nfile = \"tiny-step.toml\"\n" + kRow, "suite.seeds: must be >= 1"},
      {"[suite]\nname = \"t\"\nlayout = \"fancy\"\n[[scenario]]\nfile = \"tiny-step.toml\"\n" + kRow, "suite.layout"},
      {kHead + kRow + "sections = { mpc = { horizon = 3 } }\n", "controller[1].sections.mpc: unknown section"},
      {kHead, "controller: is required"},
      {kHead + kRow + "[extra]\n", "extra: unknown key"},
  };
  for (const auto& c : cases) {
    const std::string msg = config_error_of([&] { r2r::io::load_suite(write(c.text)); });
    EXPECT_NE(msg.find(c.piece), std::string::npos) << "got \"" << msg << "\" for\n" << c.text;
  }
}

TEST_F(SuiteFile, GeneratedLineIsTheFileRScenarioWrites) {
  const auto s = r2r::io::load_suite(
      write("[suite]\nname = \"t\"\n[[scenario]]\ngenerate = { spans = 12, event = \"speed-ramp\", seed = 3 }\n" + kRow));
  ASSERT_EQ(s.scenarios.size(), 1u);
  const auto& sc = s.scenarios[0].file.scenario;
  EXPECT_EQ(sc.line.n(), 12);
  EXPECT_EQ(sc.name, "line-n12-speed-ramp-seed3");
  // The same draws as r2r::generate_line for that seed, and another seed draws another line.
  r2r::LineGeneratorSettings g;
  g.spans = 12;
  g.event = r2r::LineEvent::speed_ramp;
  g.seed = 3;
  EXPECT_EQ(sc.line.E, r2r::generate_line(g).line.E);
  g.seed = 4;
  EXPECT_NE(sc.line.E, r2r::generate_line(g).line.E);
}

TEST_F(SuiteFile, ScenarioNameMustBeAFileComponent) {
  std::ifstream in(dir_ / "tiny-step.toml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  text.replace(text.find("name = \"tiny-step\""), 18, "name = \"../escape\"");
  std::ofstream(dir_ / "bad.toml") << text;
  const std::string msg = config_error_of([&] {
    r2r::io::load_suite(write("[suite]\nname = \"t\"\n[[scenario]]\nfile = \"bad.toml\"\n" + kRow));
  });
  EXPECT_NE(msg.find("bad.toml:2: name: may hold only"), std::string::npos) << msg;
}

}  // namespace

// A [[scenario]] may hold every drive of its file to one torque rate limit, under its own name (the
// fair rerun of docs/where-mppi-wins.md holds every controller to the same drive limit).
TEST_F(SuiteFile, ScenarioDriveRateLimitAndName) {
  const std::string head = "[suite]\nname = \"t\"\nseeds = 2\n\n[[scenario]]\nfile = \"tiny-step.toml\"\n\n"
                           "[[scenario]]\nfile = \"tiny-step.toml\"\nname = \"tiny-step-rate500\"\ndrive_rate_limit = 500.0\n\n";
  const auto s = r2r::io::load_suite(write(head + kRow));
  ASSERT_EQ(s.scenarios.size(), 2u);
  EXPECT_TRUE(s.scenarios[0].file.scenario.plant.effects.drive.rate_limit.empty() ||
              s.scenarios[0].file.scenario.plant.effects.drive.rate_limit[0] == 0.0);
  EXPECT_EQ(s.scenarios[1].file.scenario.name, "tiny-step-rate500");
  EXPECT_EQ(s.scenarios[1].file.scenario.plant.effects.drive.rate_limit, std::vector<double>({500.0}));
  EXPECT_TRUE(s.scenarios[1].file.scenario.plant.effects.drive.enabled());
  const auto suite_error = [&](const std::string& scen) {
    return config_error_of([&] {
      (void)r2r::io::load_suite(write("[suite]\nname = \"t\"\n\n[[scenario]]\nfile = \"tiny-step.toml\"\n" + scen + "\n" + kRow));
    });
  };
  EXPECT_NE(suite_error("drive_rate_limit = -1.0").find("drive_rate_limit"), std::string::npos);
  EXPECT_NE(suite_error("drive_rate_limit = \"fast\"").find("drive_rate_limit"), std::string::npos);
  EXPECT_NE(suite_error("name = \"a/b\"").find("name"), std::string::npos);
}
