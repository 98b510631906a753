#pragma once
// Trajectory CSV (schema in docs/csv.md) and torque-schedule CSV input.
#include <string>
#include <vector>

#include "r2r/simulation.hpp"

namespace r2r::io {

struct CsvOptions {
  bool closed_loop_columns = false;  ///< append compute_time_s,status
};

/// Header line of the trajectory schema: t,v0,T1..TN,v1..vN,u1..uN,Tref1..TrefN,vref1..vrefN[,...]
std::string trajectory_header(int n, const CsvOptions& opt = {});
/// Writes through write_output_file (r2r/io/output_file.hpp): atomically, never over one of
/// `inputs`, never renaming over a symlink or device. Throws ConfigError for a refused path,
/// std::runtime_error when the write fails; no partial file is left.
void write_trajectory_csv(const std::string& path, const Trajectory& tr, const CsvOptions& opt = {},
                          const std::vector<std::string>& inputs = {});
std::string trajectory_csv(const Trajectory& tr, const CsvOptions& opt = {});

/// Writes text to path by the rules of write_output_file (r2r/io/output_file.hpp).
void write_file_atomic(const std::string& path, const std::string& text);

/// A torque schedule read from CSV with columns t,u1..uN (header required), rows with
/// non-decreasing t; the torque of a row is held until the next row's time (and after the last).
/// Before the first row's time the first row applies. Throws ConfigError "file:line: column: rule".
struct TorqueTable {
  std::vector<double> t;
  std::vector<Eigen::VectorXd> u;
  Eigen::VectorXd at(double time) const;
};
TorqueTable read_torque_csv(const std::string& path, int n);

}  // namespace r2r::io
