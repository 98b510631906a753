#pragma once
// Test helpers: the comma-separated cells of one CSV line, and a CSV file as its header and rows
// of cells (no quoting; the project's CSVs have none).
#include <gtest/gtest.h>

#include <cstddef>
#include <filesystem>
#include <fstream>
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

/// The index of column `name` in header; a test failure (and 0) when there is none.
inline int column_of(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t c = 0; c < header.size(); ++c)
    if (header[c] == name) return static_cast<int>(c);
  ADD_FAILURE() << "no column " << name;
  return 0;
}

/// A CSV file: the header (its first line) and the cells of every other line; empty when the file
/// cannot be read.
struct CsvCells {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  int col(const std::string& name) const { return column_of(header, name); }
};

inline CsvCells read_csv_cells(const std::filesystem::path& path) {
  CsvCells c;
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) return c;
  c.header = split_csv_line(line);
  while (std::getline(in, line)) c.rows.push_back(split_csv_line(line));
  return c;
}
}  // namespace r2r::test
