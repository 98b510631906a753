// The MPPI options end to end through `r2r run`: --r-follows-temperature and --on-collapse are
// wired to the settings (bad combinations exit 2 naming the key), and a collapsed fixed-lambda
// run shows weight_collapse in the CSV status column.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

struct Result {
  int status = -1;
  std::string output;
};

Result run(const std::string& args) {
  const std::string cmd = std::string(R2R_CLI_PATH) + " run -s " + R2R_SOURCE_DIR + "/scenarios/paper-tension-step.toml " +
                          args + " 2>&1";
  Result r;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  std::size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, got);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::string temp_csv(const char* tag) {
  return (std::filesystem::temp_directory_path() / (std::string("r2r_mppi_cli_") + tag + "_" + std::to_string(::getpid()) + ".csv"))
      .string();
}

int count_status(const std::string& path, const std::string& status) {
  std::ifstream in(path);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) n += line.size() > status.size() && line.compare(line.size() - status.size(), status.size(), status) == 0;
  return n;
}

TEST(MppiCli, RFollowsTemperatureNeedsTargetEss) {
  const std::string out = temp_csv("rft");
  const Result bad = run("-c mppi --samples 300 --r-follows-temperature -o " + out);
  EXPECT_EQ(bad.status, 2) << bad.output;
  EXPECT_NE(bad.output.find("mppi.r_follows_temperature"), std::string::npos) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(out));
  const Result good = run("-c mppi --samples 300 --target-ess 30 --r-follows-temperature -o " + out);
  EXPECT_EQ(good.status, 0) << good.output;
  const Result plain = run("-c mppi --samples 300 --target-ess 30 -o " + out + "2");
  EXPECT_EQ(plain.status, 0) << plain.output;
  // R following the temperature changes the run (the summaries differ).
  EXPECT_NE(good.output.substr(0, good.output.find("step time")), plain.output.substr(0, plain.output.find("step time")));
  std::filesystem::remove(out);
  std::filesystem::remove(out + "2");
}

TEST(MppiCli, CollapseShowsInTheStatusColumnAndTheRemedyIsValidated) {
  const std::string out = temp_csv("collapse");
  // Fixed lambda = 1 with the L1 term: the weights collapse (docs/mppi.md).
  const Result r = run("-c mppi --cost quadratic+l1 --samples 1000 -o " + out);
  ASSERT_EQ(r.status, 0) << r.output;
  const int collapsed = count_status(out, ",weight_collapse");
  EXPECT_GT(collapsed, 100);
  EXPECT_NE(r.output.find(std::to_string(collapsed) + " non-ok steps"), std::string::npos) << r.output;
  const Result bad = run("-c mppi --samples 300 --target-ess 30 --on-collapse ess_temperature -o " + out);
  EXPECT_EQ(bad.status, 2) << bad.output;
  EXPECT_NE(bad.output.find("mppi.on_collapse"), std::string::npos) << bad.output;
  const Result bad_value = run("-c mppi --on-collapse retry -o " + out);
  EXPECT_NE(bad_value.status, 0);
  std::filesystem::remove(out);
}

}  // namespace
