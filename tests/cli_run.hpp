// The tests that run the r2r tool (tests/cli, tests/study, tests/io's hardening): a shell command in
// a working directory with stdout and stderr captured, bounded (killed after `limit_s`, so a
// regression that blocks cannot hang the suite) unless limit_s is 0.
#pragma once
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "shell_util.hpp"
#include "temp_dir_test.hpp"

namespace r2r_test {

struct CliResult {
  int status = -1;  ///< exit status; 124/137 = killed by the time limit
  std::string out, err;
};

/// The tool under test: R2R_CLI_PATH, or $R2R_TEST_CLI (to run these tests against another build).
inline std::string cli_path() {
  const char* e = std::getenv("R2R_TEST_CLI");
  return e != nullptr && *e != '\0' ? std::string(e) : std::string(R2R_CLI_PATH);
}

/// `cd cwd && timeout -s KILL limit_s r2r ARGS` (ARGS is shell text; limit_s = 0: no timeout, the
/// tool's own exit status and signals as the shell reports them), stdout/stderr captured.
inline CliResult run_r2r(const std::string& args, const std::filesystem::path& cwd, int limit_s = 120,
                         const std::string& env = "") {
  const std::filesystem::path out = cwd / ".hard-stdout", err = cwd / ".hard-stderr";
  const std::string limit = limit_s > 0 ? "timeout -s KILL " + std::to_string(limit_s) + " " : "";
  const std::string cmd = "cd " + quote(cwd.string()) + " && " + env + " " + limit + quote(cli_path()) + " " + args +
                          " >" + quote(out.string()) + " 2>" + quote(err.string());
  const int raw = std::system(cmd.c_str());
  CliResult r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  std::error_code ec;
  std::filesystem::remove(out, ec);
  std::filesystem::remove(err, ec);
  return r;
}

/// A test with a fresh directory of its own (TempDirTest) that runs the tool in it, each call
/// bounded by limit_s (0: none).
class CliTest : public TempDirTest {
 protected:
  explicit CliTest(std::string prefix, int limit_s = 120) : TempDirTest(std::move(prefix)), limit_s_(limit_s) {}
  CliResult r2r(const std::string& args) const { return run_r2r(args, dir_, limit_s_); }
  CliResult r2r(const std::string& args, int limit_s) const { return run_r2r(args, dir_, limit_s); }

 private:
  int limit_s_;
};

inline std::vector<std::string> text_lines(const std::string& text) {
  std::vector<std::string> v;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}

}  // namespace r2r_test
