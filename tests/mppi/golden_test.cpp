// The paper trajectories stay bit-identical: the fixed-lambda MPPI row of `r2r paper` (tension
// step, seed 1) through the CLI, against torques taken from the published run CSV
// (paper-tension-step__mppi__seed1.csv of `r2r paper --seeds 10`). Exact string equality of the
// 17-digit CSV cells = bitwise equality of the doubles. The numbers are those of the AVX-512
// backend; the portable backend rounds differently (docs/mppi.md), so the test skips there.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "r2r/mppi.hpp"

namespace r2r {
namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  return out;
}

TEST(MppiGolden, PaperTensionStepTorquesAreBitIdentical) {
  if (std::string(mppi_backend()) != "avx512")
    GTEST_SKIP() << "the golden torques are the avx512 backend's; this build is " << mppi_backend();
  const auto out = std::filesystem::temp_directory_path() / ("r2r_golden_" + std::to_string(::getpid()) + ".csv");
  const std::string cmd = std::string(R2R_CLI_PATH) + " run -s " + R2R_SOURCE_DIR +
                          "/scenarios/paper-tension-step.toml -c mppi --cost quadratic --seed 1 -o " + out.string() +
                          " > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(out);
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) rows.push_back(split(line));
  std::filesystem::remove(out);
  ASSERT_EQ(rows.size(), 301u);
  std::vector<std::size_t> col;
  for (int r = 1; r <= 6; ++r)
    for (std::size_t c = 0; c < rows[0].size(); ++c)
      if (rows[0][c] == "u" + std::to_string(r)) col.push_back(c);
  ASSERT_EQ(col.size(), 6u);
  const std::vector<std::pair<int, std::vector<std::string>>> golden = {
      {50, {"3.003434286337798", "4.172738070789986", "0.9797565807344701", "3.0612205657922154", "0.9329104049486929",
            "4.281445101309466"}},
      {100, {"1.80304410772613", "5.087055742719356", "5.3505562073810555", "4.340696270485694", "5.916239374986328",
             "5.410559369240038"}},
      {200, {"3.473074699207672", "3.163112567578636", "1.7678856389789839", "3.598554484238146", "2.0135774955622834",
             "4.232695734415804"}},
      {300, {"0.25274669355141666", "4.178053027313561", "1.4425548064004252", "3.316280750367645", "2.6291276990251546",
             "3.2083746710927374"}},
  };
  for (const auto& [row, u] : golden)
    for (std::size_t r = 0; r < 6; ++r) EXPECT_EQ(rows[static_cast<std::size_t>(row)][col[r]], u[r]) << "row " << row << " u" << r + 1;
}

}  // namespace
}  // namespace r2r
