#pragma once
// Test helper: the comma-separated cells of one CSV line (no quoting; the project's CSVs have none).
#include <sstream>
#include <string>
#include <vector>

namespace r2r::test {
inline std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream ss(line);
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  return out;
}
}  // namespace r2r::test
