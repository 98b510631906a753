// Trajectory CSV (docs/csv.md): header schema, shortest round-trip number formatting (every value
// reads back to the bit-identical double), atomic writing; torque CSV input: holding semantics and
// the bad-input corpus (wrong header / column count, NaN, non-number, decreasing t, no rows).
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "r2r/error.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/simulation.hpp"
#include "csv_cells.hpp"

namespace {

namespace fs = std::filesystem;

class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("r2r-csv-" + std::to_string(::getpid()) + "-" + info->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  std::string write(const std::string& name, const std::string& text) const {
    const std::string p = file(name);
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }

 private:
  fs::path path_;
};

using r2r::test::split_csv_line;

// Parses a cell with strtod (an oracle independent of the writer's std::to_chars) and requires
// the whole cell to be consumed.
double parse_double(const std::string& cell) {
  char* end = nullptr;
  const double v = std::strtod(cell.c_str(), &end);
  EXPECT_EQ(end, cell.c_str() + cell.size()) << "not a number: '" << cell << "'";
  return v;
}

std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v); }

// A trajectory filled with values that a fixed-precision printer would not round-trip.
r2r::Trajectory awkward_trajectory(int n, int steps) {
  r2r::Trajectory tr;
  tr.n = n;
  const std::vector<double> pool = {0.1,
                                    1.0 / 3.0,
                                    -2.0 / 3.0,
                                    std::numbers::pi,
                                    1e-300,
                                    std::numeric_limits<double>::denorm_min(),
                                    std::numeric_limits<double>::max(),
                                    -std::numeric_limits<double>::min(),
                                    123456789.123456789,
                                    -0.0,
                                    0.0,
                                    2400.0 - 1e-12,
                                    std::nextafter(0.01, 1.0)};
  std::size_t c = 0;
  auto next = [&] { return pool[c++ % pool.size()]; };
  tr.x.resize(steps, 2 * n);
  tr.u.resize(steps, n);
  tr.x_ref.resize(steps, 2 * n);
  for (int k = 0; k < steps; ++k) {
    tr.t.push_back(k * 0.01);
    tr.v0.push_back(next());
    for (int j = 0; j < 2 * n; ++j) tr.x(k, j) = next();
    for (int j = 0; j < n; ++j) tr.u(k, j) = next();
    for (int j = 0; j < 2 * n; ++j) tr.x_ref(k, j) = next();
    tr.compute_time_s.push_back(next() * 1e-6);
    tr.status.push_back(k % 2 ? r2r::ControlStatus::kInvalidState : r2r::ControlStatus::kOk);
  }
  return tr;
}

void expect_bit_identical(const std::string& csv, const r2r::Trajectory& tr, bool closed_loop) {
  std::istringstream in(csv);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, r2r::io::trajectory_header(tr.n, {closed_loop}));
  const int n = tr.n;
  const std::size_t cols = 2 + 5 * static_cast<std::size_t>(n) + (closed_loop ? 2 : 0);
  int k = 0;
  while (std::getline(in, line)) {
    ASSERT_LT(k, tr.steps());
    const auto cells = split_csv_line(line);
    ASSERT_EQ(cells.size(), cols) << line;
    std::vector<double> want = {tr.t[static_cast<std::size_t>(k)], tr.v0[static_cast<std::size_t>(k)]};
    for (int j = 0; j < 2 * n; ++j) want.push_back(tr.x(k, j));
    for (int j = 0; j < n; ++j) want.push_back(tr.u(k, j));
    for (int j = 0; j < 2 * n; ++j) want.push_back(tr.x_ref(k, j));
    if (closed_loop) want.push_back(tr.compute_time_s[static_cast<std::size_t>(k)]);
    for (std::size_t c = 0; c < want.size(); ++c)
      EXPECT_EQ(bits(parse_double(cells[c])), bits(want[c])) << "row " << k << " col " << c << " '" << cells[c] << "'";
    if (closed_loop) {
      EXPECT_EQ(cells.back(), r2r::to_string(tr.status[static_cast<std::size_t>(k)]));
    }
    ++k;
  }
  EXPECT_EQ(k, tr.steps());
}

TEST(TrajectoryCsv, Header) {
  // Hand-written for N = 2: t, v0, then T, v, u, Tref, vref blocks.
  EXPECT_EQ(r2r::io::trajectory_header(2), "t,v0,T1,T2,v1,v2,u1,u2,Tref1,Tref2,vref1,vref2");
  EXPECT_EQ(r2r::io::trajectory_header(1, {true}), "t,v0,T1,v1,u1,Tref1,vref1,compute_time_s,status");
}

TEST(TrajectoryCsv, AwkwardValuesRoundTripBitIdentical) {
  const auto tr = awkward_trajectory(3, 7);
  expect_bit_identical(r2r::io::trajectory_csv(tr), tr, false);
  expect_bit_identical(r2r::io::trajectory_csv(tr, {true}), tr, true);
}

TEST(TrajectoryCsv, ShortestRepresentation) {
  // Shortest round-trip: 0.1 prints as "0.1", not "0.10000000000000001"; 1/3 needs all 16-17 digits.
  r2r::Trajectory tr;
  tr.n = 1;
  tr.t = {0.1};
  tr.v0 = {0.01};
  tr.x.resize(1, 2);
  tr.x << 30, 1.0 / 3.0;
  tr.u.resize(1, 1);
  tr.u << -0.5;
  tr.x_ref.resize(1, 2);
  tr.x_ref << 1e-7, 2400;
  tr.compute_time_s = {0};
  tr.status = {r2r::ControlStatus::kOk};
  const std::string csv = r2r::io::trajectory_csv(tr);
  EXPECT_EQ(csv, "t,v0,T1,v1,u1,Tref1,vref1\n0.1,0.01,30,0.3333333333333333,-0.5,1e-07,2400\n");
}

TEST(TrajectoryCsv, SimulatedTrajectoryFileReadsBack) {
  TempDir dir;
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::Trajectory tr = r2r::simulate_open_loop(sc);
  ASSERT_EQ(tr.steps(), 300);
  const std::string path = dir.file("sub/dir/traj.csv");  // parent directories are created
  r2r::io::write_trajectory_csv(path, tr);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  expect_bit_identical(ss.str(), tr, false);
}

TEST(TrajectoryCsv, UnwritablePathThrowsAndLeavesNothing) {
  TempDir dir;
  // The parent "directory" is a regular file: nothing can be created below it.
  const std::string blocker = dir.write("blocker", "x");
  const std::string path = blocker + "/out.csv";
  EXPECT_THROW(r2r::io::write_trajectory_csv(path, awkward_trajectory(1, 2)), std::runtime_error);
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

// ---------------------------------------------------------------- torque CSV input

TEST(TorqueCsv, ReadsAndHoldsBetweenRows) {
  TempDir dir;
  const auto path = dir.write("u.csv", "t,u1,u2\n0.2,1,2\n\n1.0, 3 ,4\n1.0,5,6\r\n2.5,-7,8e-1\n");
  const auto tab = r2r::io::read_torque_csv(path, 2);
  ASSERT_EQ(tab.t.size(), 4u);
  EXPECT_EQ(tab.t, (std::vector<double>{0.2, 1.0, 1.0, 2.5}));
  // Before the first row: the first row. Between rows: the earlier row held. At a repeated time:
  // the later row. After the last: the last row.
  EXPECT_EQ(tab.at(0.0)[0], 1.0);
  EXPECT_EQ(tab.at(0.2)[1], 2.0);
  EXPECT_EQ(tab.at(0.9999)[0], 1.0);
  EXPECT_EQ(tab.at(1.0)[0], 5.0);
  EXPECT_EQ(tab.at(1.0)[1], 6.0);
  EXPECT_EQ(tab.at(2.4999)[0], 5.0);
  EXPECT_EQ(tab.at(2.5)[0], -7.0);
  EXPECT_EQ(tab.at(100.0)[1], 0.8);
}

// Expects read_torque_csv to throw a ConfigError whose message holds every piece.
void expect_torque_error(const std::string& path, int n, const std::vector<std::string>& pieces) {
  try {
    (void)r2r::io::read_torque_csv(path, n);
    ADD_FAILURE() << "expected ConfigError for " << path;
  } catch (const r2r::ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind(path, 0), 0u) << msg;
    for (const auto& p : pieces) EXPECT_NE(msg.find(p), std::string::npos) << "missing '" << p << "' in: " << msg;
  }
}

TEST(TorqueCsvBadInput, WrongHeaderName) {
  TempDir dir;
  expect_torque_error(dir.write("u.csv", "time,u1,u2\n0,1,2\n"), 2, {":1:", "header column 1", "must be 't'", "\"time\""});
  expect_torque_error(dir.write("v.csv", "t,u2,u1\n0,1,2\n"), 2, {":1:", "header column 2", "must be 'u1'"});
  // No header at all: the first row is read as the header.
  expect_torque_error(dir.write("w.csv", "0,1,2\n"), 2, {":1:", "header column 1", "must be 't'"});
}

TEST(TorqueCsvBadInput, WrongColumnCount) {
  TempDir dir;
  // Header for N = 2 given to a line with N = 3.
  expect_torque_error(dir.write("u.csv", "t,u1,u2\n0,1,2\n"), 3, {":1:", "header", "t,u1,u2,u3", "got 3 columns"});
  // A row with too few / too many cells (line 3 / line 2).
  expect_torque_error(dir.write("v.csv", "t,u1,u2\n0,1,2\n1,1\n"), 2, {":3:", "row", "must have 3 columns", "got 2"});
  expect_torque_error(dir.write("w.csv", "t,u1,u2\n0,1,2,3\n"), 2, {":2:", "row", "must have 3 columns", "got 4"});
  // A trailing comma is an extra (empty) column.
  expect_torque_error(dir.write("x.csv", "t,u1,u2\n0,1,2,\n"), 2, {":2:", "got 4"});
}

TEST(TorqueCsvBadInput, NaNAndInf) {
  TempDir dir;
  expect_torque_error(dir.write("u.csv", "t,u1,u2\n0,1,2\n1,nan,2\n"), 2, {":3:", "u1", "finite number", "\"nan\""});
  expect_torque_error(dir.write("v.csv", "t,u1,u2\n0,1,2\n1,1,-inf\n"), 2, {":3:", "u2", "finite number"});
  expect_torque_error(dir.write("w.csv", "t,u1,u2\nNaN,1,2\n"), 2, {":2:", "t", "finite number"});
}

TEST(TorqueCsvBadInput, NonNumber) {
  TempDir dir;
  expect_torque_error(dir.write("u.csv", "t,u1,u2\n0,1,2\n1,one,2\n"), 2, {":3:", "u1", "finite number", "\"one\""});
  expect_torque_error(dir.write("v.csv", "t,u1,u2\n0,1.5x,2\n"), 2, {":2:", "u1", "\"1.5x\""});
  expect_torque_error(dir.write("w.csv", "t,u1,u2\n0,,2\n"), 2, {":2:", "u1", "got \"\""});
}

TEST(TorqueCsvBadInput, DecreasingTime) {
  TempDir dir;
  expect_torque_error(dir.write("u.csv", "t,u1\n0,1\n1,1\n0.5,1\n"), 1, {":4:", "t", "non-decreasing", "0.5", "after 1"});
}

TEST(TorqueCsvBadInput, NoRows) {
  TempDir dir;
  expect_torque_error(dir.write("u.csv", "t,u1,u2\n"), 2, {"no rows"});
  expect_torque_error(dir.write("v.csv", "t,u1,u2\n\n  \n"), 2, {"no rows"});
  // An empty (or blank) file has no header.
  expect_torque_error(dir.write("w.csv", ""), 2, {"is empty", "header 't,u1,u2'"});
  expect_torque_error(dir.write("y.csv", "\n \n"), 2, {"is empty"});
}

TEST(TorqueCsvBadInput, MissingFileOrDirectory) {
  TempDir dir;
  expect_torque_error(dir.file("nope.csv"), 2, {"cannot open"});
  fs::create_directories(dir.file("adir"));
  expect_torque_error(dir.file("adir"), 2, {"is a directory"});
}

}  // namespace
