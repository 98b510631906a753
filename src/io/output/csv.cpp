#include "r2r/io/csv.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "r2r/error.hpp"
#include "r2r/io/input_file.hpp"
#include "r2r/io/limits.hpp"
#include "r2r/io/output_file.hpp"

namespace r2r::io {

namespace {
// Shortest representation that round-trips a double.
void put(std::string& s, double v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  s.append(buf, res.ptr);
}
}  // namespace

std::string trajectory_header(int n, const CsvOptions& opt) {
  std::string h = "t,v0";
  for (const char* p : {"T", "v", "u", "Tref", "vref"})
    for (int i = 1; i <= n; ++i) h += std::string(",") + p + std::to_string(i);
  if (opt.closed_loop_columns) h += ",compute_time_s,status";
  return h;
}

std::string trajectory_csv(const Trajectory& tr, const CsvOptions& opt) {
  const int n = tr.n;
  std::string s = trajectory_header(n, opt);
  for (const std::string& name : tr.layout_names) s += "," + name;  // the layouts' outputs (dancer_x, ...)
  s += "\n";
  s.reserve(static_cast<std::size_t>(tr.steps()) * static_cast<std::size_t>(n) * 5 * 22);
  for (int k = 0; k < tr.steps(); ++k) {
    const auto kk = static_cast<std::size_t>(k);
    put(s, tr.t[kk]);
    s += ',';
    put(s, tr.v0[kk]);
    for (int j = 0; j < 2 * n; ++j) { s += ','; put(s, tr.x(k, j)); }
    for (int j = 0; j < n; ++j) { s += ','; put(s, tr.u(k, j)); }
    for (int j = 0; j < 2 * n; ++j) { s += ','; put(s, tr.x_ref(k, j)); }
    if (opt.closed_loop_columns) {
      s += ',';
      put(s, tr.compute_time_s[kk]);
      s += ',';
      s += to_string(tr.status[kk]);
    }
    for (Eigen::Index j = 0; j < tr.layout.cols(); ++j) { s += ','; put(s, tr.layout(k, j)); }
    s += '\n';
  }
  return s;
}

void write_file_atomic(const std::string& path, const std::string& text) { write_output_file(path, text); }

void write_trajectory_csv(const std::string& path, const Trajectory& tr, const CsvOptions& opt,
                          const std::vector<std::string>& inputs) {
  write_output_file(path, trajectory_csv(tr, opt), inputs, "--out");
}

Eigen::VectorXd TorqueTable::at(double time) const {
  std::size_t k = 0;
  while (k + 1 < t.size() && t[k + 1] <= time) ++k;
  return u[k];
}

namespace {
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream ss(line);
  while (std::getline(ss, cur, ',')) {
    const auto b = cur.find_first_not_of(" \t\r");
    const auto e = cur.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : cur.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}
}  // namespace

TorqueTable read_torque_csv(const std::string& path, int n) {
  std::istringstream in(read_input_file(path, kMaxTorqueCsvBytes, "torque CSV"));
  std::string line;
  int lineno = 0;
  std::vector<std::string> header;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    header = split(line);
    break;
  }
  const auto where = [&](int ln) { return path + ":" + std::to_string(ln) + ": "; };
  std::string expected = "t";
  for (int i = 1; i <= n; ++i) expected += ",u" + std::to_string(i);
  if (header.empty())
    throw ConfigError(path + ": torque CSV is empty: needs the header '" + expected + "' and at least one row");
  if (header.size() != static_cast<std::size_t>(n + 1))
    throw ConfigError(where(lineno) + "header: must be '" + expected + "' (" + std::to_string(n + 1) +
                      " columns for N = " + std::to_string(n) + "), got " + std::to_string(header.size()) + " columns");
  for (int c = 0; c <= n; ++c) {
    const std::string want = c == 0 ? "t" : "u" + std::to_string(c);
    if (header[static_cast<std::size_t>(c)] != want)
      throw ConfigError(where(lineno) + "header column " + std::to_string(c + 1) + ": must be '" + want +
                        "' (expected header '" + expected + "'), got " + check::quote(header[static_cast<std::size_t>(c)], 60));
  }
  TorqueTable tab;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto cells = split(line);
    if (cells.size() != header.size())
      throw ConfigError(where(lineno) + "row: must have " + std::to_string(header.size()) + " columns, got " +
                        std::to_string(cells.size()));
    Eigen::VectorXd u(n);
    double t = 0;
    for (int c = 0; c <= n; ++c) {
      const std::string& cell = cells[static_cast<std::size_t>(c)];
      double v = 0;
      const auto res = std::from_chars(cell.data(), cell.data() + cell.size(), v);
      if (res.ec != std::errc() || res.ptr != cell.data() + cell.size() || !std::isfinite(v))
        throw ConfigError(where(lineno) + header[static_cast<std::size_t>(c)] + ": must be a finite number, got " + check::quote(cell, 60));
      if (c == 0) t = v; else u[c - 1] = v;
    }
    if (!tab.t.empty() && t < tab.t.back())
      throw ConfigError(where(lineno) + "t: must be non-decreasing (got " + check::fmt(t) + " after " +
                        check::fmt(tab.t.back()) + ")");
    if (static_cast<double>(tab.t.size()) >= limits::kMaxSteps)
      throw ConfigError(where(lineno) + "row: a torque CSV may have at most " + check::fmt(limits::kMaxSteps) + " rows");
    tab.t.push_back(t);
    tab.u.push_back(u);
  }
  if (tab.t.empty()) throw ConfigError(path + ": torque CSV has a header but no rows");
  return tab;
}

}  // namespace r2r::io
