// The data directory of the r2r tool (from the executable's location; data_dir.hpp).
#include "data_dir.hpp"

#include <filesystem>

namespace r2r::app {

namespace fs = std::filesystem;

std::string data_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return "";
  const fs::path bin = exe.parent_path();
  const fs::path installed = (bin / R2R_APP_DATA_REL).lexically_normal();
  if (fs::is_directory(installed / "suites", ec)) return installed.string();
  // A build-tree executable uses its source tree.
  if (fs::equivalent(bin, fs::path(R2R_APP_BUILD_DIR), ec) && fs::is_directory(fs::path(R2R_APP_SOURCE_DIR) / "suites", ec))
    return R2R_APP_SOURCE_DIR;
  return "";
}

std::string plot_script() {
  const std::string dd = data_dir();
  return dd.empty() ? "" : (fs::path(dd) / "scripts" / "plot_paper.py").string();
}

}  // namespace r2r::app
