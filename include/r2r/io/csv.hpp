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
/// Writes atomically (temporary file + rename): on failure no partial file is left. Throws
/// std::runtime_error naming the path.
void write_trajectory_csv(const std::string& path, const Trajectory& tr, const CsvOptions& opt = {});
std::string trajectory_csv(const Trajectory& tr, const CsvOptions& opt = {});

/// Writes text to path atomically (temporary + rename).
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
