// Issue 18, item 10: special files. An output that is /dev/stdout on a pipe (a /proc link to
// "pipe:[...]") is written through; an input that is a FIFO without a writer (scenario, suite) is
// refused after the input wait (R2R_INPUT_WAIT_S, default 10 s) instead of blocking.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "r2r/io/input_file.hpp"
#include "r2r/io/output_file.hpp"
#include "r2r/error.hpp"
#include "cli_run.hpp"
#include "temp_dir_test.hpp"

namespace {

namespace fs = std::filesystem;
using r2r_test::quote;
using r2r_test::run_r2r;
using r2r_test::slurp;

const std::string kStep = std::string(R2R_SOURCE_DIR) + "/tests/study/data/tiny-step.toml";

class HardeningFiles : public r2r_test::TempDirTest {
 protected:
  HardeningFiles() : TempDirTest("hard-files") {}
};

TEST_F(HardeningFiles, AProcLinkToAPipeIsWrittenThrough) {
  int p[2];
  ASSERT_EQ(::pipe(p), 0);
  const std::string path = "/proc/self/fd/" + std::to_string(p[1]);
  EXPECT_NO_THROW(r2r::io::write_output_file(path, "hello\n", {}, "--out"));
  ::close(p[1]);
  char buf[16] = {};
  EXPECT_EQ(::read(p[0], buf, sizeof buf), 6);
  EXPECT_EQ(std::string(buf), "hello\n");
  ::close(p[0]);
}

TEST_F(HardeningFiles, DevStdoutOnAPipeIsWrittenByTheTool) {
  const int raw = std::system(("cd " + quote(dir_.string()) + " && timeout -s KILL 60 " + quote(r2r_test::cli_path()) +
                               " run -s " + quote(kStep) + " -c pi -o /dev/stdout 2>err.txt | cat > got.csv")
                                  .c_str());
  EXPECT_EQ(raw, 0) << slurp(dir_ / "err.txt");
  EXPECT_EQ(slurp(dir_ / "got.csv").rfind("t,", 0), 0u) << slurp(dir_ / "err.txt");
}

TEST_F(HardeningFiles, AFifoInputWithoutAWriterIsRefusedAfterTheWait) {
  const fs::path f = dir_ / "fifo.toml";
  ASSERT_EQ(::mkfifo(f.c_str(), 0600), 0);
  try {
    (void)r2r::io::read_input_file(f.string(), 1 << 20, "scenario file", 300);
    ADD_FAILURE() << "no error";
  } catch (const r2r::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("no data"), std::string::npos) << e.what();
  }
  for (const char* args : {"run -s fifo.toml -c pi -o x.csv", "study fifo.toml --out o"}) {
    SCOPED_TRACE(args);
    const auto r = run_r2r(std::string(args), dir_, 30, "R2R_INPUT_WAIT_S=0.5");
    EXPECT_EQ(r.status, 2) << "status " << r.status << " (137: blocked) " << r.err;
    EXPECT_NE(r.err.find("fifo.toml"), std::string::npos) << r.err;
  }
}

TEST_F(HardeningFiles, AFifoInputWithAWriterIsRead) {
  const fs::path f = dir_ / "fifo.toml";
  ASSERT_EQ(::mkfifo(f.c_str(), 0600), 0);
  const int raw = std::system(("cd " + quote(dir_.string()) + " && (sleep 0.3; cat " + quote(kStep) +
                               " > fifo.toml) & cd " + quote(dir_.string()) + " && timeout -s KILL 60 " +
                               quote(r2r_test::cli_path()) + " run -s fifo.toml -c pi -o x.csv >/dev/null 2>err.txt")
                                  .c_str());
  EXPECT_EQ(raw, 0) << slurp(dir_ / "err.txt");
  EXPECT_TRUE(fs::exists(dir_ / "x.csv"));
}

}  // namespace
