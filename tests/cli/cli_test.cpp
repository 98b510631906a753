// End-to-end tests of the `r2r` command-line tool (R2R_CLI_PATH), run through std::system in a
// fresh temporary directory: help texts, `r2r simulate` on the shipped scenarios, seeds, noise off,
// torque CSV input, the bad-input contract (exit status 2, a message naming file and key on
// stderr, no output file left behind), and `r2r run -c ff`.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "csv_cells.hpp"

#include "cli_run.hpp"
#include "shell_util.hpp"
#include "r2r/io/settings_keys.hpp"
#include "temp_dir_test.hpp"

namespace {

namespace fs = std::filesystem;

const std::string kCli = r2r_test::cli_path();
const std::string kTensionStep = std::string(R2R_SOURCE_DIR) + "/scenarios/paper-tension-step.toml";
const std::string kSpeedUp = std::string(R2R_SOURCE_DIR) + "/scenarios/paper-speed-up.toml";

using r2r_test::quote;

using r2r_test::slurp;

using Result = r2r_test::CliResult;

class Cli : public r2r_test::CliTest {
 protected:
  Cli() : CliTest("cli", 0) {}
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string write(const std::string& name, const std::string& text) const {
    const std::string p = path(name);
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  // Asserts the bad-input contract for a simulate/run invocation writing to `out`.
  void expect_bad_input(const std::string& args, const std::string& out, const std::vector<std::string>& pieces) {
    SCOPED_TRACE(args);
    const Result r = r2r(args);
    EXPECT_EQ(r.status, 2) << r.err;
    for (const auto& p : pieces) EXPECT_NE(r.err.find(p), std::string::npos) << "missing '" << p << "' in stderr: " << r.err;
    EXPECT_FALSE(fs::exists(out)) << out;
    // No temporary of the output (output_file.cpp names them ".<out>.tmp-XXXXXX"), and nothing at
    // all was left in the temp dir besides the inputs this test wrote.
    const std::string out_name = fs::path(out).filename().string();
    for (const std::string& name : names()) {
      EXPECT_FALSE(is_temporary_of(name, out_name)) << "temporary left behind: " << name;
      EXPECT_TRUE(name.ends_with(".toml") || name.starts_with("in")) << "left behind: " << name;
    }
  }
  // Every name in the temp dir.
  std::set<std::string> names() const {
    std::set<std::string> out;
    for (const auto& e : fs::directory_iterator(dir_)) out.insert(e.path().filename().string());
    return out;
  }
  // Whether `name` is one of output_file.cpp's temporaries for an output named `target`:
  // ".<target>.tmp-" and mkstemp's six characters.
  static bool is_temporary_of(const std::string& name, const std::string& target) {
    const std::string head = "." + target + ".tmp-";
    if (name.size() != head.size() + 6 || name.rfind(head, 0) != 0) return false;
    return std::all_of(name.begin() + static_cast<std::ptrdiff_t>(head.size()), name.end(),
                       [](char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0; });
  }

};

struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  std::vector<std::vector<std::string>> cells;
  int col(const std::string& name) const { return r2r::test::column_of(header, name); }
};

/// The file's cells, and each as a number (rows).
Csv read_csv(const std::string& path) {
  r2r::test::CsvCells t = r2r::test::read_csv_cells(path);
  Csv csv;
  csv.header = std::move(t.header);
  csv.cells = std::move(t.rows);
  for (const auto& cells : csv.cells) {
    std::vector<double> row;
    for (const auto& c : cells) row.push_back(std::strtod(c.c_str(), nullptr));
    csv.rows.push_back(row);
  }
  return csv;
}

std::string header6(bool closed_loop) {
  // Documented schema (docs/csv.md) written out for N = 6.
  std::string h = "t,v0";
  for (const char* p : {"T", "v", "u", "Tref", "vref"})
    for (int i = 1; i <= 6; ++i) h += std::string(",") + p + std::to_string(i);
  return closed_loop ? h + ",compute_time_s,status" : h;
}

// ------------------------------------------------------------------------------------- help

TEST_F(Cli, TopLevelHelp) {
  const Result r = r2r("--help");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("simulate"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("run"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--help"), std::string::npos) << r.out;
}

TEST_F(Cli, SimulateHelp) {
  const Result r = r2r("simulate --help");
  EXPECT_EQ(r.status, 0) << r.err;
  for (const char* flag : {"--scenario", "--torque", "--out", "--seed", "--noise"})
    EXPECT_NE(r.out.find(flag), std::string::npos) << flag << " not in:\n" << r.out;
  EXPECT_NE(r.out.find("t,u1..uN"), std::string::npos) << r.out;
}

TEST_F(Cli, RunHelp) {
  const Result r = r2r("run --help");
  EXPECT_EQ(r.status, 0) << r.err;
  for (const char* flag : {"--scenario", "--controller", "--out", "--seed", "--noise", "--samples", "--horizon",
                           "--threads", "--lambda"})
    EXPECT_NE(r.out.find(flag), std::string::npos) << flag << " not in:\n" << r.out;
  // Every override of the settings schema is a flag (the flags come from the key tables).
  for (const r2r::io::RunFlag& f : r2r::io::run_flags()) EXPECT_NE(r.out.find(f.flag + " "), std::string::npos) << f.flag;
  EXPECT_NE(r.out.find("compute_time_s"), std::string::npos) << r.out;
}

TEST_F(Cli, KeysPrintsTheSchemaTables) {
  for (const std::string& section : r2r::io::settings_sections()) {
    const Result r = r2r("keys " + section);
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.out, r2r::io::settings_keys_markdown(section));
  }
  const Result bad = r2r("keys mpc");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("has no key table"), std::string::npos) << bad.err;
}

TEST_F(Cli, NoSubcommandIsBadInput) {
  const Result r = r2r("");
  EXPECT_EQ(r.status, 2);
  const Result r2 = r2r("simulate --bogus-flag -s x -o y.csv");
  EXPECT_EQ(r2.status, 2);
}

// ------------------------------------------------------------------------------- simulate

TEST_F(Cli, SimulateShippedScenarios) {
  for (const std::string& sc : {kTensionStep, kSpeedUp}) {
    SCOPED_TRACE(sc);
    const std::string out = path("out.csv");
    const Result r = r2r("simulate -s " + quote(sc) + " -o " + quote(out));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("wrote"), std::string::npos) << r.out;
    const Csv csv = read_csv(out);
    std::string header;
    for (const auto& h : csv.header) header += (header.empty() ? "" : ",") + h;
    EXPECT_EQ(header, header6(false));
    // duration / dt = 3 / 0.01 = 300 rows, at t = k dt.
    ASSERT_EQ(csv.rows.size(), 300u);
    for (std::size_t k = 0; k < csv.rows.size(); ++k) {
      ASSERT_EQ(csv.rows[k].size(), csv.header.size()) << k;
      EXPECT_NEAR(csv.rows[k][0], 0.01 * static_cast<double>(k), 1e-12) << k;
      for (double v : csv.rows[k]) EXPECT_TRUE(std::isfinite(v)) << k;
    }
    fs::remove(out);
  }
}

TEST_F(Cli, NoiseOffHoldsTheEquilibriumBeforeTheEvent) {
  // The default torque is the reference's equilibrium torque, and the initial state is the
  // equilibrium: without noise every tension stays at its set-point (up to round-off) until the
  // web-3 step at t = 0.5 s. After it, web 3's set-point is 44 N while the state still starts at 20 N.
  const std::string out = path("out.csv");
  const Result r = r2r("simulate -s " + quote(kTensionStep) + " --noise off -o " + quote(out));
  ASSERT_EQ(r.status, 0) << r.err;
  const Csv csv = read_csv(out);
  ASSERT_EQ(csv.rows.size(), 300u);
  const int t = csv.col("t");
  int before = 0;
  for (const auto& row : csv.rows) {
    if (row[static_cast<std::size_t>(t)] >= 0.5 - 1e-12) break;
    ++before;
    for (int i = 1; i <= 6; ++i) {
      const double T = row[static_cast<std::size_t>(csv.col("T" + std::to_string(i)))];
      const double Tref = row[static_cast<std::size_t>(csv.col("Tref" + std::to_string(i)))];
      EXPECT_NEAR(T, Tref, 1e-9) << "span " << i << " t " << row[0];
    }
  }
  EXPECT_EQ(before, 50);  // t = 0, 0.01, ..., 0.49
  // Set-points of section 5.2 before the event.
  EXPECT_EQ(csv.rows[0][static_cast<std::size_t>(csv.col("Tref3"))], 20.0);
  EXPECT_EQ(csv.rows[0][static_cast<std::size_t>(csv.col("Tref1"))], 28.0);
  EXPECT_EQ(csv.rows[50][static_cast<std::size_t>(csv.col("Tref3"))], 44.0);
  // With noise on (the scenario's default) the tensions do move.
  const std::string noisy = path("noisy.csv");
  ASSERT_EQ(r2r("simulate -s " + quote(kTensionStep) + " -o " + quote(noisy)).status, 0);
  const Csv n = read_csv(noisy);
  ASSERT_EQ(n.rows.size(), 300u);
  double worst = 0;
  for (int k = 0; k < 50; ++k)
    worst = std::max(worst, std::abs(n.rows[static_cast<std::size_t>(k)][static_cast<std::size_t>(n.col("T1"))] - 28.0));
  EXPECT_GT(worst, 1e-6);
}

TEST_F(Cli, SameSeedSameFileOtherSeedOtherFile) {
  const std::string a = path("in_a.csv"), b = path("in_b.csv"), c = path("in_c.csv");
  ASSERT_EQ(r2r("simulate -s " + quote(kSpeedUp) + " --seed 7 -o " + quote(a)).status, 0);
  ASSERT_EQ(r2r("simulate -s " + quote(kSpeedUp) + " --seed 7 -o " + quote(b)).status, 0);
  ASSERT_EQ(r2r("simulate -s " + quote(kSpeedUp) + " --seed 8 -o " + quote(c)).status, 0);
  const std::string fa = slurp(a), fb = slurp(b), fc = slurp(c);
  EXPECT_FALSE(fa.empty());
  EXPECT_EQ(fa, fb);
  EXPECT_NE(fa, fc);
  // The seed only changes the noise: same row count and header.
  EXPECT_EQ(read_csv(c).rows.size(), read_csv(a).rows.size());
}

TEST_F(Cli, TorqueCsvIsAppliedAndHeldBetweenRows) {
  // Rows at t = 0.2 and 1.005 (off the 0.01 s grid so the switch row is unambiguous): row k at
  // t = k dt uses the first row for k <= 100 (also before 0.2: the first row applies), the second
  // for k >= 101. The values are exactly representable, so they print and read back exactly.
  const std::string u = write("in-torque.csv",
                              "t,u1,u2,u3,u4,u5,u6\n"
                              "0.2,1.5,-0.25,2,3,4,5\n"
                              "1.005,-1,0.5,0.75,0,-2,8\n");
  const std::string out = path("out.csv");
  const Result r = r2r("simulate -s " + quote(kTensionStep) + " --noise off --torque " + quote(u) + " -o " + quote(out));
  ASSERT_EQ(r.status, 0) << r.err;
  const Csv csv = read_csv(out);
  ASSERT_EQ(csv.rows.size(), 300u);
  const std::vector<double> first = {1.5, -0.25, 2, 3, 4, 5}, second = {-1, 0.5, 0.75, 0, -2, 8};
  for (std::size_t k = 0; k < csv.rows.size(); ++k) {
    const auto& want = k <= 100 ? first : second;
    for (int i = 1; i <= 6; ++i)
      EXPECT_EQ(csv.rows[k][static_cast<std::size_t>(csv.col("u" + std::to_string(i)))], want[static_cast<std::size_t>(i - 1)])
          << "row " << k << " u" << i;
  }
  // Far from the equilibrium torque, the state must leave the equilibrium.
  EXPECT_GT(std::abs(csv.rows[299][static_cast<std::size_t>(csv.col("T1"))] - 28.0), 1.0);
}

// ------------------------------------------------------------------------------ bad input

TEST_F(Cli, MissingScenarioFile) {
  const std::string out = path("out.csv");
  expect_bad_input("simulate -s " + quote(path("missing.toml")) + " -o " + quote(out), out,
                   {"missing.toml", "cannot open"});
}

TEST_F(Cli, ScenarioSyntaxError) {
  const std::string sc = write("bad.toml", "[line]\nn = 6\n[reference\n");
  const std::string out = path("out.csv");
  expect_bad_input("simulate -s " + quote(sc) + " -o " + quote(out), out, {"bad.toml:3:", "TOML syntax error"});
}

TEST_F(Cli, ScenarioUnknownKey) {
  const std::string sc = write("bad.toml", "[line]\nn = 6\nJJ = 1\n[reference]\nv0 = 0.01\ntension = 30\n");
  const std::string out = path("out.csv");
  expect_bad_input("simulate -s " + quote(sc) + " -o " + quote(out), out, {"bad.toml:3:", "line.JJ", "unknown key"});
  expect_bad_input("run -c ff -s " + quote(sc) + " -o " + quote(out), out, {"bad.toml:3:", "line.JJ", "unknown key"});
}

TEST_F(Cli, ScenarioWrongType) {
  const std::string sc = write("bad.toml", "[simulation]\ndt = \"fast\"\n[reference]\nv0 = 0.01\ntension = 30\n");
  const std::string out = path("out.csv");
  expect_bad_input("simulate -s " + quote(sc) + " -o " + quote(out), out, {"bad.toml:2:", "simulation.dt", "must be a number"});
}

TEST_F(Cli, ScenarioWrongArrayLength) {
  const std::string sc = write("bad.toml", "[line]\nJ = [1, 1, 1, 1, 1]\n[reference]\nv0 = 0.01\ntension = 30\n");
  const std::string out = path("out.csv");
  expect_bad_input("simulate -s " + quote(sc) + " -o " + quote(out), out, {"bad.toml:2:", "line.J", "6 entries"});
}

TEST_F(Cli, ScenarioNonPositiveInertia) {
  const std::string sc = write("bad.toml", "[line]\nJ = 0\n[reference]\nv0 = 0.01\ntension = 30\n");
  const std::string out = path("out.csv");
  expect_bad_input("simulate -s " + quote(sc) + " -o " + quote(out), out, {"bad.toml:2:", "line.J", "must be > 0"});
}

TEST_F(Cli, ScenarioNegativeNoise) {
  const std::string sc = write("bad.toml", "[line]\nb = -1\n[reference]\nv0 = 0.01\ntension = 30\n");
  const std::string out = path("out.csv");
  expect_bad_input("simulate -s " + quote(sc) + " -o " + quote(out), out, {"bad.toml:2:", "line.b", "must be >= 0"});
}

TEST_F(Cli, ScenarioDtNotPositive) {
  const std::string sc = write("bad.toml", "[simulation]\ndt = 0\n[reference]\nv0 = 0.01\ntension = 30\n");
  const std::string out = path("out.csv");
  expect_bad_input("simulate -s " + quote(sc) + " -o " + quote(out), out, {"bad.toml:2:", "simulation.dt", "must be > 0"});
}

TEST_F(Cli, ScenarioSetPointBeyondEA) {
  const std::string sc = write("bad.toml", "[reference]\nv0 = 0.01\ntension = [30, 30, { step_at = 1, from = 30, to = 2400 }, 30, 30, 30]\n");
  const std::string out = path("out.csv");
  expect_bad_input("simulate -s " + quote(sc) + " -o " + quote(out), out, {"bad.toml", "reference.tension[3]", "E*A"});
}

TEST_F(Cli, TorqueCsvBadInput) {
  const std::string out = path("out.csv");
  const std::string nan = write("in-nan.csv", "t,u1,u2,u3,u4,u5,u6\n0,1,1,1,nan,1,1\n");
  expect_bad_input("simulate -s " + quote(kTensionStep) + " --torque " + quote(nan) + " -o " + quote(out), out,
                   {"in-nan.csv:2:", "u4", "finite number"});
  const std::string cols = write("in-cols.csv", "t,u1,u2\n0,1,1\n");
  expect_bad_input("simulate -s " + quote(kTensionStep) + " --torque " + quote(cols) + " -o " + quote(out), out,
                   {"in-cols.csv:1:", "header", "t,u1,u2,u3,u4,u5,u6"});
  const std::string dec = write("in-dec.csv", "t,u1,u2,u3,u4,u5,u6\n1,1,1,1,1,1,1\n0,1,1,1,1,1,1\n");
  expect_bad_input("simulate -s " + quote(kTensionStep) + " --torque " + quote(dec) + " -o " + quote(out), out,
                   {"in-dec.csv:3:", "t", "non-decreasing"});
  expect_bad_input("simulate -s " + quote(kTensionStep) + " --torque " + quote(path("in-none.csv")) + " -o " + quote(out),
                   out, {"in-none.csv", "cannot open"});
}

TEST_F(Cli, BadFlags) {
  const std::string out = path("out.csv");
  expect_bad_input("simulate -s " + quote(kTensionStep) + " --noise maybe -o " + quote(out), out, {"--noise"});
  expect_bad_input("simulate -s " + quote(kTensionStep) + " --seed -3 -o " + quote(out), out, {"--seed"});
  expect_bad_input("simulate -s " + quote(kTensionStep), out, {"--out"});
  expect_bad_input("run -c nosuch -s " + quote(kTensionStep) + " -o " + quote(out), out, {"--controller", "nosuch"});
}

// ------------------------------------------------------------------------------------ run

TEST_F(Cli, RunFeedForward) {
  const std::string out = path("run.csv");
  const Result r = r2r("run -c ff -s " + quote(kTensionStep) + " --noise off -o " + quote(out));
  ASSERT_EQ(r.status, 0) << r.err;
  const Csv csv = read_csv(out);
  std::string header;
  for (const auto& h : csv.header) header += (header.empty() ? "" : ",") + h;
  EXPECT_EQ(header, header6(true));
  ASSERT_EQ(csv.rows.size(), 300u);
  const int status = csv.col("status"), ct = csv.col("compute_time_s");
  for (std::size_t k = 0; k < csv.rows.size(); ++k) {
    ASSERT_EQ(csv.cells[k].size(), csv.header.size());
    EXPECT_EQ(csv.cells[k][static_cast<std::size_t>(status)], "ok") << k;
    EXPECT_GE(csv.rows[k][static_cast<std::size_t>(ct)], 0.0) << k;
  }
  // ff applies the equilibrium torque of the current set-point: identical to the open-loop
  // `simulate` default, so before the event every tension holds its set-point.
  for (int k = 0; k < 50; ++k)
    for (int i = 1; i <= 6; ++i)
      EXPECT_NEAR(csv.rows[static_cast<std::size_t>(k)][static_cast<std::size_t>(csv.col("T" + std::to_string(i)))],
                  csv.rows[static_cast<std::size_t>(k)][static_cast<std::size_t>(csv.col("Tref" + std::to_string(i)))], 1e-9);
  // And the state/torque columns equal those of `simulate --noise off` exactly.
  const std::string sim = path("sim.csv");
  ASSERT_EQ(r2r("simulate -s " + quote(kTensionStep) + " --noise off -o " + quote(sim)).status, 0);
  const Csv s = read_csv(sim);
  ASSERT_EQ(s.rows.size(), csv.rows.size());
  for (std::size_t k = 0; k < s.rows.size(); ++k)
    for (std::size_t c = 0; c < s.header.size(); ++c) EXPECT_EQ(csv.cells[k][c], s.cells[k][c]) << k << " " << s.header[c];
}

}  // namespace

// ------------------------------------------------------------------ hardening (issue 8)

namespace hardening {
// A short scenario (0.2 s) so the CLI runs stay fast.
const char* kShort =
    "[simulation]\ndt = 0.01\nduration = 0.2\nevent_time = 0.05\n[reference]\nv0 = 0.01\ntension = 30\n";
}  // namespace hardening

TEST_F(Cli, OutputEqualToAnInputIsRefusedAndTheInputKept) {
  const std::string sc = write("in.toml", hardening::kShort);
  fs::create_symlink(sc, path("link.toml"));
  fs::create_hard_link(sc, path("hard.toml"));
  for (const std::string& out : {sc, path("link.toml"), path("hard.toml")}) {
    for (const std::string cmd : {"simulate", "run -c ff"}) {
      SCOPED_TRACE(cmd + " -o " + out);
      const Result r = r2r(cmd + " -s " + quote(sc) + " -o " + quote(out));
      EXPECT_EQ(r.status, 2) << r.err;
      EXPECT_NE(r.err.find("same file as the input"), std::string::npos) << r.err;
      EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
      EXPECT_EQ(slurp(sc), hardening::kShort);
    }
  }
  // The torque CSV is an input too.
  const std::string tq = write("in-torque.csv", "t,u1,u2,u3,u4,u5,u6\n0,1,1,1,1,1,1\n");
  const Result r = r2r("simulate -s " + quote(sc) + " --torque " + quote(tq) + " -o " + quote(tq));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(slurp(tq), "t,u1,u2,u3,u4,u5,u6\n0,1,1,1,1,1,1\n");
}

TEST_F(Cli, OutputPathsThatCannotBeFilesExitTwoUpFront) {
  const std::string sc = write("in.toml", hardening::kShort);
  fs::create_directories(path("adir"));
  write("afile", "x");
  for (const auto& [out, piece] : std::vector<std::pair<std::string, std::string>>{
           {path("adir"), "is a directory"}, {path("afile") + "/out.csv", "not a directory"}, {"", "empty"}}) {
    SCOPED_TRACE(out);
    const Result r = r2r("simulate -s " + quote(sc) + " -o " + quote(out));
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find(piece), std::string::npos) << r.err;
    EXPECT_EQ(r.out, "") << "refused before running";
  }
  EXPECT_EQ(slurp(path("afile")), "x");
}

TEST_F(Cli, OutputThroughASymlinkOrAFifoKeepsTheLinkAndTheFifo) {
  const std::string sc = write("in.toml", hardening::kShort);
  write("real.csv", "old");
  fs::create_symlink("real.csv", path("link.csv"));
  // A planted "<out>.tmp" symlink must not be followed.
  write("victim", "keep");
  fs::create_symlink(path("victim"), path("link.csv.tmp"));
  fs::create_symlink(path("victim"), path("real.csv.tmp"));
  Result r = r2r("simulate -s " + quote(sc) + " -o " + quote(path("link.csv")));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(path("link.csv"))));
  EXPECT_EQ(slurp(path("real.csv")).rfind("t,v0,", 0), 0u);
  EXPECT_EQ(slurp(path("victim")), "keep");
  // A special file is written through, never renamed over. (A FIFO in the test directory, not
  // /dev/null: a build with the old rename-over behaviour run as root would replace the real one.)
  ASSERT_EQ(::mkfifo(path("fifo").c_str(), 0600), 0);
  const int rfd = ::open(path("fifo").c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(rfd, 0);
  std::string got;
  std::thread reader([&] {
    char buf[4096];
    for (int idle = 0; idle < 20000;) {  // until EOF after the writer closes, or ~20 s
      const ssize_t n = ::read(rfd, buf, sizeof buf);
      if (n > 0) {
        got.append(buf, static_cast<std::size_t>(n));
        idle = 0;
      } else if (n == 0 && !got.empty()) {
        break;
      } else {
        ++idle;
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    }
  });
  r = r2r("simulate -s " + quote(sc) + " -o " + quote(path("fifo")));
  reader.join();
  ::close(rfd);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::is_fifo(path("fifo"))) << "the FIFO was replaced";
  EXPECT_EQ(got.rfind("t,v0,", 0), 0u) << "nothing came through the FIFO";
  // Exactly what the test made: no temporary (".real.csv.tmp-XXXXXX") nor anything else left behind.
  EXPECT_EQ(names(), (std::set<std::string>{"in.toml", "real.csv", "link.csv", "victim", "link.csv.tmp", "real.csv.tmp", "fifo"}));
  for (const std::string& name : names())
    for (const char* target : {"real.csv", "link.csv", "fifo"}) EXPECT_FALSE(is_temporary_of(name, target)) << name;
}

TEST_F(Cli, NumericFlagsAreCheckedExactly) {
  const std::string sc = write("in.toml", hardening::kShort);
  const std::string out = path("out.csv");
  const std::string base = "run -c ff -s " + quote(sc) + " -o " + quote(out) + " ";
  for (const std::string flags : {"--seed 18446744073709551616", "--seed -1", "--seed 1e3", "--samples 4294967297",
                                  "--threads 4294967297", "--horizon 4294967298", "--iterations 4294967297",
                                  "--lambda nan", "--lambda inf", "--nu nan", "--target-ess nan", "--r-scale inf"}) {
    SCOPED_TRACE(flags);
    const Result r = r2r(base + flags);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
  EXPECT_EQ(r2r(base + "--seed 18446744073709551615").status, 0);
  for (const std::string flags : {"--budget-ms nan", "--budget-ms inf", "--budget-ms -1", "-k 4294967297", "-n 4294967297"}) {
    SCOPED_TRACE(flags);
    const Result r = r2r("bench --steps 1 --warmup 0 " + flags);
    EXPECT_EQ(r.status, 2) << r.err;
  }
}

TEST_F(Cli, ScenarioFromDevZeroIsRefusedNotReadForever) {
  const Result r = r2r("simulate -s /dev/zero -o " + quote(path("out.csv")));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("larger than the limit"), std::string::npos) << r.err;
}

TEST_F(Cli, TypoInAnyControllerSectionFailsEveryCommand) {
  for (const std::string section : {"[mppi]\nsampels = 10\n", "[lmpc]\nhorizn = 9\n", "[paper]\nseeds = 3\n"}) {
    const std::string sc = write("typo.toml", std::string(hardening::kShort) + section);
    for (const std::string cmd : {"simulate", "run -c pi", "run -c ff"}) {
      SCOPED_TRACE(cmd + " with " + section);
      const std::string out = path("out.csv");
      expect_bad_input(cmd + " -s " + quote(sc) + " -o " + quote(out), out, {"typo.toml:9:", "unknown key"});
    }
  }
}

TEST_F(Cli, DivergedRunSaysSoAndReportsNoPerfectMetrics) {
  // Euler with f dt / J = 1000: the plant explodes from the first disturbance.
  const std::string sc = write("blowup.toml",
                                "[line]\nJ = 1e-4\n[simulation]\ndt = 0.01\nduration = 2.0\n[reference]\nv0 = 0.01\n");
  const std::string out = path("out.csv");
  const Result r = r2r("simulate -s " + quote(sc) + " -o " + quote(out));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("DIVERGED"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("DIVERGED"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find(" 0.00 "), std::string::npos) << "a diverged run printed a perfect metric:\n" << r.out;
  EXPECT_NE(r.out.find("nan"), std::string::npos) << r.out;
}

TEST_F(Cli, CoreValidationErrorsNameFileLineAndOneBasedKey) {
  // MPPI needs noise on every channel: line.b of roller 3 (1-based), with the file and b's line.
  const std::string sc =
      write("b.toml", "[line]\nb = [0.01, 0.01, 0, 0.01, 0.01, 0.01]\n" + std::string(hardening::kShort));
  const std::string out = path("out.csv");
  expect_bad_input("run -c mppi -s " + quote(sc) + " -o " + quote(out), out, {"b.toml:2:", "line.b[3]", "must be > 0"});
  // Q comes from [cost] for every controller, with one rule (> 0): a zero weight is named where it
  // is, whichever controller runs (it used to pass MPPI and fail only the LMPC).
  const std::string sq = write("q.toml", std::string(hardening::kShort) + "[cost]\nq_velocity = [1, 0, 1, 1, 1, 1]\n");
  for (const char* c : {"lmpc", "mppi", "pi"})
    expect_bad_input(std::string("run -c ") + c + " -s " + quote(sq) + " -o " + quote(out), out,
                     {"q.toml:9:", "cost.q_velocity", "entry 2", "must be > 0"});
}

// Trap: `r2r run -c lmpc` is what the paper tables call lmpc_same_q; it says which it is.
TEST_F(Cli, RunLmpcSaysWhichLmpcItIs) {
  const std::string sc = write("s.toml", hardening::kShort);
  const Result r = r2r("run -c lmpc -s " + quote(sc) + " -o " + quote(path("l.csv")));
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("lmpc_same_q"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("r_scale = 1"), std::string::npos) << r.err;
  const Result m = r2r("run -c lmpc-l1 -s " + quote(sc) + " -o " + quote(path("m.csv")));
  EXPECT_EQ(m.status, 0) << m.err;
  EXPECT_EQ(m.err.find("lmpc_same_q"), std::string::npos) << m.err;
}

// Trap: [lmpc] q_speed (now q_velocity, as in [cost]) still runs, with one warning naming file:line, old and new key.
TEST_F(Cli, DeprecatedKeyWarnsWithFileLineOldAndNew) {
  const std::string sc = write("d.toml", std::string(hardening::kShort) + "[lmpc]\nq_speed = 1e4\n");
  const Result r = r2r("run -c lmpc -s " + quote(sc) + " -o " + quote(path("d.csv")));
  EXPECT_EQ(r.status, 0) << r.err;
  const std::string w = "d.toml:9: warning: lmpc.q_speed is deprecated, use lmpc.q_velocity";
  EXPECT_NE(r.err.find(w), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find(w), r.err.rfind(w)) << "warned more than once:\n" << r.err;
}

TEST_F(Cli, BenchRefusesAWorkspaceBeyondTheMemoryLimit) {
  const Result r = r2r("bench -k 10000000 --horizon 9999 -n 40 --steps 1 --warmup 0");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("MB, must be <="), std::string::npos) << r.err;
}

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif

TEST_F(Cli, OutOfMemoryExitsTwoWithOneLine) {
  // ASan reserves terabytes of shadow address space at start-up and reports (instead of throwing
  // bad_alloc) when an allocation fails, so this check runs in the unsanitised builds only.
  if (kAddressSanitizer) GTEST_SKIP() << "an AddressSanitizer build cannot start under ulimit -v";
  // Within the 4 GiB limit (H = 1000: ~1.4 GB) but not within a 300 MB address space.
  const std::string sc = write("in.toml", hardening::kShort);
  const std::string err = path(".oom-err");
  const std::string cmd = "cd " + quote(dir_.string()) + " && (ulimit -v 300000; " + quote(kCli) + " run -c lmpc --horizon 1000 -s " +
                          quote(sc) + " -o out.csv) >/dev/null 2>" + quote(err);
  const int raw = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(raw));
  const std::string e = slurp(err);
  EXPECT_EQ(WEXITSTATUS(raw), 2) << e;
  EXPECT_NE(e.find("out of memory"), std::string::npos) << e;
  EXPECT_EQ(std::count(e.begin(), e.end(), '\n'), 1) << e;
  EXPECT_FALSE(fs::exists(path("out.csv")));
}

// For the reader (issue 20, item 5): `r2r --version` names the version and the MPPI backend; an
// unknown flag, subcommand, controller kind or scenario key is answered with the closest spelling;
// `r2r run` without -o prints the summary and writes nothing.
TEST_F(Cli, VersionNamesTheBuildsBackend) {
  const Result r = r2r("--version");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out.rfind("r2r ", 0), 0u) << r.out;
  EXPECT_NE(r.out.find("MPPI backend"), std::string::npos) << r.out;
}

TEST_F(Cli, DidYouMeanForFlagsKindsAndKeys) {
  Result r = r2r("run -s " + quote(kTensionStep) + " -c pi --sampels 3");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("did you mean '--samples'?"), std::string::npos) << r.err;
  r = r2r("runn -s " + quote(kTensionStep));
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("did you mean 'run'?"), std::string::npos) << r.err;
  r = r2r("run -s " + quote(kTensionStep) + " -c lmpcl1");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("did you mean 'lmpc-l1'?"), std::string::npos) << r.err;
  r = r2r("run -s " + quote(kTensionStep) + " -c mppi+kff");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("did you mean '+kf'?"), std::string::npos) << r.err;
  const std::string sc = write("typo.toml", "[simulation]\nduraton = 1.0\n");
  r = r2r("run -s " + quote(sc) + " -c pi");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("typo.toml:2: simulation.duraton: unknown key; did you mean 'duration'?"), std::string::npos)
      << r.err;
  // Nothing close: no guess.
  r = r2r("run -s " + quote(kTensionStep) + " -c pi --zzzzzzzz 1");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err.find("did you mean"), std::string::npos) << r.err;
}

TEST_F(Cli, RunWithoutOutPrintsTheSummaryOnly) {
  const Result r = r2r("run -s " + quote(kTensionStep) + " -c pi --noise off");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("avg"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("wrote"), std::string::npos) << r.out;
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir_))
    if (e.path().filename().string()[0] != '.') ++files;
  EXPECT_EQ(files, 0u);
}

// The summary names what happened (issue 20, item 3): the controller's own limits (u_max = 27 N m
// under equilibrium torques of ~25 N m) saturate PI on the step, and MPPI with the L1 term at
// lambda = 1 and one iteration collapses; each is one "note:" line with its remedy.
TEST_F(Cli, SummaryNamesSaturationAndWeightCollapse) {
  const std::string sc = write("sat.toml", slurp(kTensionStep) + "\n[controller]\nu_max = 27\n");
  Result r = r2r("run -s " + quote(sc) + " -c pi --noise off");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("note: torque saturation on "), std::string::npos) << r.out;
  r = r2r("run -s " + quote(kTensionStep) + " -c mppi --cost quadratic+l1 --samples 500 --threads 1");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("note: weight collapse on "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--target-ess"), std::string::npos) << r.out;
}

// ------------------------------------------------------------------------------- --band

TEST_F(Cli, BandFlagReplacesTheScenariosBandInTheSummary) {
  Result r = r2r("run -c pi -s " + quote(kTensionStep) + " --noise off");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("band +/-0.5 N"), std::string::npos) << r.out;
  r = r2r("run -c pi -s " + quote(kTensionStep) + " --noise off --band 2%");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("band +/-2 % of T_ref"), std::string::npos) << r.out;
  // A wide band settles sooner than the paper's: the convergence column of the avg row is smaller.
  auto avg_convergence = [](const std::string& out) {
    const std::size_t at = out.find("\n avg ");
    return at == std::string::npos ? -1.0 : std::strtod(out.c_str() + at + 6, nullptr);
  };
  const double paper = avg_convergence(r2r("run -c pi -s " + quote(kTensionStep) + " --noise off").out);
  const double wide = avg_convergence(r2r("run -c pi -s " + quote(kTensionStep) + " --noise off --band 5").out);
  EXPECT_GT(paper, 0.0);
  EXPECT_LT(wide, paper);
  const std::string out = path("out.csv");
  expect_bad_input("run -c pi -s " + quote(kTensionStep) + " --band 1,2 -o " + quote(out), out, {"--band", "1 or N = 6"});
  expect_bad_input("run -c pi -s " + quote(kTensionStep) + " --band abc -o " + quote(out), out, {"--band"});
  expect_bad_input("run -c pi -s " + quote(kTensionStep) + " --band 200% -o " + quote(out), out, {"--band", "<= 100"});
}

// ---------------------------------------------------------------------------------- --set

TEST_F(Cli, SetFlagEqualsTheKeyInTheFile) {
  std::string text = slurp(kTensionStep);
  const std::string with_pi = write("with_pi.toml", text + "\n[pi]\nkp = 2.5\nki = 7.0\n");
  const std::string a = path("in_a.csv"), b = path("in_b.csv"), c = path("in_c.csv");
  ASSERT_EQ(r2r("run -c pi -s " + quote(with_pi) + " --seed 3 -o " + quote(a)).status, 0);
  const Result r = r2r("run -c pi -s " + quote(kTensionStep) + " --seed 3 --set pi.kp=2.5 --set ki=7.0 -o " + quote(b));
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r2r("run -c pi -s " + quote(kTensionStep) + " --seed 3 -o " + quote(c)).status, 0);
  // Every column but the compute time: the same trajectory and torques.
  const auto without_timing = [](const Csv& csv) {
    std::vector<std::vector<std::string>> rows = csv.cells;
    const std::size_t ct = static_cast<std::size_t>(csv.col("compute_time_s"));
    for (auto& row : rows) row.erase(row.begin() + static_cast<std::ptrdiff_t>(ct));
    return rows;
  };
  EXPECT_EQ(without_timing(read_csv(a)), without_timing(read_csv(b)));
  EXPECT_NE(without_timing(read_csv(a)), without_timing(read_csv(c)));  // the key took effect
  const std::string out = path("out.csv");
  expect_bad_input("run -c pi -s " + quote(kTensionStep) + " --set kq=1 -o " + quote(out), out, {"--set", "'kq'", "did you mean 'kp'"});
  expect_bad_input("run -c pi -s " + quote(kTensionStep) + " --set pi.kp=-1 -o " + quote(out), out, {"pi.kp", ">= 0"});
  expect_bad_input("run -c pi -s " + quote(kTensionStep) + " --set kp -o " + quote(out), out, {"--set", "key=value"});
  expect_bad_input("run -c pi -s " + quote(kTensionStep) + " --set band=1 -o " + quote(out), out, {"several sections"});
}
