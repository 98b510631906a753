// `--backend cuda` where it cannot run (a build without the CUDA backend, or no usable device):
// `r2r run` and `r2r bench` exit 2 with the message naming mppi.backend and write no output; never
// a crash. Where a device is usable the gpu tests (tests/gpu/) cover the backend instead.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <sys/wait.h>

#include "cli_run.hpp"
#include "r2r/mppi.hpp"
#include "shell_util.hpp"
#include "temp_dir_test.hpp"

namespace {

namespace fs = std::filesystem;

class CudaBackendCli : public r2r_test::CliTest {
 protected:
  CudaBackendCli() : CliTest("cuda_cli", 0) {}
  int run(const std::string& args, std::string& err) const {
    const r2r_test::CliResult r = r2r(args);
    err = r.err;
    return r.status;
  }
};

TEST_F(CudaBackendCli, RefusedWithExitTwoWhereItCannotRun) {
  std::string why;
  if (r2r::mppi_cuda_devices(&why) > 0) GTEST_SKIP() << "a CUDA device is usable here (tests/gpu/ covers it)";
  const std::string scenario = std::string(R2R_SOURCE_DIR) + "/scenarios/paper-tension-step.toml";
  std::string err;
  EXPECT_EQ(run("run -s " + r2r_test::quote(scenario) + " -c mppi --backend cuda --samples 64 -o out.csv", err), 2) << err;
  EXPECT_NE(err.find("mppi.backend"), std::string::npos) << err;
  EXPECT_NE(err.find(r2r::mppi_cuda_compiled() ? "no usable CUDA device" : "no CUDA backend"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(dir_ / "out.csv"));
  EXPECT_EQ(run("bench --backend cuda -k 1000 --steps 2", err), 2) << err;
  EXPECT_NE(err.find("mppi.backend"), std::string::npos) << err;
  EXPECT_EQ(run("bench --backend gpu", err), 2) << err;  // not a choice
}

}  // namespace
