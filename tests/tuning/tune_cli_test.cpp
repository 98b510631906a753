// `r2r tune` (app/cmd_tune.cpp, docs/tuning.md): writes a tuned scenario that loads and runs,
// refuses to write over its input unless --in-place, prints the tuned file without -o, and
// estimates b from a logged run.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "r2r/io/scenario_file.hpp"
#include "shell_util.hpp"
#include "temp_dir_test.hpp"

namespace {

namespace fs = std::filesystem;
const std::string kCli = R2R_CLI_PATH;
const std::string kPet = std::string(R2R_SOURCE_DIR) + "/examples/tuning/pet-line.toml";

class TuneCli : public r2r_test::TempDirTest {
 protected:
  TuneCli() : TempDirTest("tune") {}
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  int r2r(const std::string& args, std::string* out = nullptr, std::string* err = nullptr) const {
    const std::string o = path(".stdout"), e = path(".stderr");
    const std::string cmd = "cd " + r2r_test::quote(dir_.string()) + " && " + r2r_test::quote(kCli) + " " + args +
                            " >" + r2r_test::quote(o) + " 2>" + r2r_test::quote(e);
    const int raw = std::system(cmd.c_str());
    if (out) *out = r2r_test::slurp(o);
    if (err) *err = r2r_test::slurp(e);
    fs::remove(o);
    fs::remove(e);
    return WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  }
};

TEST_F(TuneCli, WritesALoadableFileAndRefusesItsInput) {
  fs::copy_file(kPet, path("pet.toml"));
  const std::string before = r2r_test::slurp(path("pet.toml"));
  std::string out, err;
  ASSERT_EQ(r2r("tune -s pet.toml -o tuned.toml", &out, &err), 0) << err;
  EXPECT_NE(err.find("tune: pi: pole placement"), std::string::npos) << err;
  const auto f = r2r::io::load_scenario(path("tuned.toml"));
  EXPECT_EQ(f.scenario.line.n(), 3);
  ASSERT_EQ(r2r("run -s tuned.toml -c lmpc --noise off", &out, &err), 0) << err;
  EXPECT_EQ(out.find("never settled"), std::string::npos) << out;
  // The input as output: refused, the file unchanged.
  EXPECT_EQ(r2r("tune -s pet.toml -o pet.toml", &out, &err), 2);
  EXPECT_NE(err.find("--out"), std::string::npos) << err;
  EXPECT_EQ(r2r_test::slurp(path("pet.toml")), before);
  // Without -o: the tuned file on stdout, the same text.
  ASSERT_EQ(r2r("tune -s pet.toml", &out, &err), 0) << err;
  EXPECT_EQ(out, r2r_test::slurp(path("tuned.toml")));
  // --in-place replaces the input with the same text.
  EXPECT_EQ(r2r("tune -s pet.toml -o x.toml --in-place", &out, &err), 2);
  ASSERT_EQ(r2r("tune -s pet.toml --in-place", &out, &err), 0) << err;
  EXPECT_EQ(r2r_test::slurp(path("pet.toml")), r2r_test::slurp(path("tuned.toml")));
}

TEST_F(TuneCli, EstimatesBFromALoggedRun) {
  std::string text = r2r_test::slurp(kPet);
  text.replace(text.find("b = 1.0e-2"), 10, "b = 2.0e-2");
  text.replace(text.find("duration = 2.0"), 14, "duration = 10.0");
  std::ofstream(path("pet.toml")) << text;
  std::string out, err;
  ASSERT_EQ(r2r("simulate -s pet.toml -o log.csv", &out, &err), 0) << err;  // open loop, the RK4 plant (10 sub-steps)
  ASSERT_EQ(r2r("tune -s " + r2r_test::quote(kPet) + " --estimate-b log.csv -o tuned.toml", &out, &err), 0) << err;
  EXPECT_NE(err.find("estimate-b: 999 periods"), std::string::npos) << err;
  const auto f = r2r::io::load_scenario(path("tuned.toml"));
  // The plant's noise enters per sub-step and is partly damped within the period: about 4 % low.
  for (const double b : f.scenario.line.b) EXPECT_NEAR(b, 0.02, 0.002);
}

}  // namespace
