// Helpers of the tests that run the r2r tool through a shell: quoting and reading whole files.
#pragma once
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace r2r_test {

/// `s` as one single-quoted shell word.
inline std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// The whole file (empty when it cannot be read).
inline std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace r2r_test
