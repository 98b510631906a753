// `r2r scenario` end to end: the written file loads with `r2r run` for every controller, a few
// steps each (N = 6 and 24 with all controllers; N = 200 with the controllers whose step is cheap
// there). The full sweep N = 6..200 is scripts/check_generated.sh.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "temp_dir_test.hpp"

namespace {

namespace fs = std::filesystem;
const std::string kCli = R2R_CLI_PATH;

class ScenarioCli : public r2r_test::TempDirTest {
 protected:
  ScenarioCli() : TempDirTest("scen") {}
  int r2r(const std::string& args, std::string* err = nullptr) const {
    const std::string e = (dir_ / ".stderr").string();
    const std::string cmd = "cd '" + dir_.string() + "' && '" + kCli + "' " + args + " >/dev/null 2>'" + e + "'";
    const int raw = std::system(cmd.c_str());
    if (err) {
      std::ifstream in(e);
      std::stringstream ss;
      ss << in.rdbuf();
      *err = ss.str();
    }
    return WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  }
};

TEST_F(ScenarioCli, WritesLoadableScenarioForEveryController) {
  struct Case {
    int n;
    const char* event;
    std::vector<std::string> controllers;
  };
  std::vector<Case> cases = {{6, "tension-step", {"mppi", "lmpc", "lmpc-l1", "pi", "ff"}},
                             {24, "speed-ramp", {"mppi", "lmpc", "lmpc-l1", "pi", "ff"}},
                             {200, "tension-step", {"mppi", "pi", "ff"}}};
  for (const auto& c : cases) {
    const std::string f = "n" + std::to_string(c.n) + ".toml";
    std::string err;
    ASSERT_EQ(r2r("scenario --spans " + std::to_string(c.n) + " --event " + c.event + " --seed 3 --duration 0.03 --out " + f, &err), 0) << err;
    ASSERT_TRUE(fs::exists(dir_ / f));
    for (const auto& ctrl : c.controllers) {
      SCOPED_TRACE(f + " " + ctrl);
      const std::string out = ctrl + std::to_string(c.n) + ".csv";
      EXPECT_EQ(r2r("run -s " + f + " -c " + ctrl + " --samples 200 --threads 1 -o " + out, &err), 0) << err;
      EXPECT_TRUE(fs::exists(dir_ / out));
    }
  }
}

TEST_F(ScenarioCli, SameSeedSameFileAndBadInputExitsTwo) {
  ASSERT_EQ(r2r("scenario --spans 12 --event speed-ramp --seed 9 --out a.toml"), 0);
  ASSERT_EQ(r2r("scenario --spans 12 --event speed-ramp --seed 9 --out b.toml"), 0);
  ASSERT_EQ(r2r("scenario --spans 12 --event speed-ramp --seed 10 --out c.toml"), 0);
  auto slurp = [&](const char* n) {
    std::ifstream in(dir_ / n);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  EXPECT_EQ(slurp("a.toml"), slurp("b.toml"));
  EXPECT_NE(slurp("a.toml"), slurp("c.toml"));
  std::string err;
  EXPECT_EQ(r2r("scenario --spans 0 --out d.toml", &err), 2);
  EXPECT_NE(err.find("spans"), std::string::npos) << err;
  EXPECT_EQ(r2r("scenario --spans 6 --event ramp --out d.toml", &err), 2);
  EXPECT_NE(err.find("event"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(dir_ / "d.toml"));
}

}  // namespace
