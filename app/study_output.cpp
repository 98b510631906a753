// Where a study writes: the staging directory and its move into place, the run-file names a study
// owns, the plot step (no shell) and the tool's data directory.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <regex>
#include <set>

#include "r2r/error.hpp"
#include "study.hpp"

extern char** environ;

namespace r2r::app {

namespace fs = std::filesystem;

namespace {
const std::regex& run_re() {
  static const std::regex re(R"(^[A-Za-z0-9_.-]+__[A-Za-z0-9_.-]+__seed[0-9]+\.csv$)");
  return re;
}
const std::regex& figure_re() {
  static const std::regex re(R"(^figure[A-Za-z0-9_.-]*\.png$)");
  return re;
}
const std::set<std::string>& report_files() {
  static const std::set<std::string> s = {"summary.csv", "tables.md", kManifestName};
  return s;
}
}  // namespace

std::string run_file_name(const std::string& scenario, const std::string& row, std::uint64_t seed) {
  return scenario + "__" + row + "__seed" + std::to_string(seed) + ".csv";
}
bool owned_run_file(const std::string& name) { return std::regex_match(name, run_re()); }
bool owned_top_file(const std::string& name) { return report_files().count(name) || std::regex_match(name, figure_re()); }

namespace {
// Staging directories "<prefix><pid>-XXXXXX" of earlier runs to the same --out whose process is
// gone (killed with SIGKILL, or the machine stopped) are removed; those of live processes stay.
void remove_stale_staging(const fs::path& dir, const std::string& prefix) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) != 0 || !e.is_directory(ec) || e.is_symlink(ec)) continue;
    const std::string rest = name.substr(prefix.size());
    const std::size_t dash = rest.find('-');
    if (dash == 0 || dash == std::string::npos || rest.find_first_not_of("0123456789") != dash) continue;
    const long pid = std::strtol(rest.substr(0, dash).c_str(), nullptr, 10);
    if (pid <= 0 || (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH)) fs::remove_all(e.path(), ec);
  }
}
}  // namespace

StagingDir::StagingDir(const std::string& out) : out_(out) {
  if (out.empty()) throw ConfigError("--out: must not be empty");
  std::error_code ec;
  const fs::path o = fs::absolute(out, ec);
  if (ec) throw ConfigError("--out = " + out + ": " + ec.message());
  if (fs::exists(fs::symlink_status(o, ec)) && !fs::is_directory(o, ec))
    throw ConfigError("--out = " + out + ": exists and is not a directory");
  fs::create_directories(o.parent_path(), ec);
  if (ec) throw ConfigError("--out = " + out + ": cannot create " + o.parent_path().string() + ": " + ec.message());
  std::string prefix = ".";  // built by appending: GCC 12 warns (-Wrestrict, a false positive) on "." + s
  prefix.append(o.filename().string()).append(".tmp-");
  remove_stale_staging(o.parent_path(), prefix);
  std::string templ = (o.parent_path() / prefix).string();
  templ.append(std::to_string(::getpid())).append("-XXXXXX");
  if (::mkdtemp(templ.data()) == nullptr)
    throw ConfigError("--out = " + out + ": cannot create a staging directory beside it: " + std::strerror(errno));
  tmp_ = templ;
  on_signal_ = std::make_unique<io::RemovedOnSignal>(tmp_);
}

StagingDir::~StagingDir() {
  on_signal_.reset();
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(tmp_, ec);
}

void StagingDir::commit() {
  const fs::path out(out_), tmp(tmp_);
  std::error_code ec;
  if (!fs::exists(out, ec)) {
    fs::rename(tmp, out);
    committed_ = true;
    return;
  }
  // The old report goes first: a crash from here on leaves runs without a summary, never a summary
  // that describes other runs.
  for (const auto& f : report_files()) fs::remove(out / f);
  fs::create_directories(out / "runs");
  std::set<std::string> fresh_runs, fresh_top;
  for (const auto& e : fs::directory_iterator(tmp / "runs")) fresh_runs.insert(e.path().filename().string());
  for (const auto& e : fs::directory_iterator(tmp))
    if (e.is_regular_file()) fresh_top.insert(e.path().filename().string());
  for (const auto& e : fs::directory_iterator(out / "runs")) {
    const std::string name = e.path().filename().string();
    if (owned_run_file(name) && !fresh_runs.count(name) && !e.is_directory()) fs::remove(e.path());
  }
  for (const auto& e : fs::directory_iterator(out)) {
    const std::string name = e.path().filename().string();
    if (owned_top_file(name) && !fresh_top.count(name) && !e.is_directory()) fs::remove(e.path());
  }
  for (const auto& name : fresh_runs) fs::rename(tmp / "runs" / name, out / "runs" / name);
  for (const auto& name : fresh_top)
    if (!report_files().count(name)) fs::rename(tmp / name, out / name);
  for (const char* name : {kManifestName, "summary.csv", "tables.md"})
    if (fresh_top.count(name)) fs::rename(tmp / name, out / name);
  committed_ = true;
  fs::remove_all(tmp, ec);
}

bool run_plot_script(const std::string& script, const std::string& dir) {
  const std::string runs = (fs::path(dir) / "runs").string();
  std::vector<std::string> args = {"/usr/bin/python3", script, "--runs", runs, "--out", dir, "--quiet"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, args[0].c_str(), nullptr, nullptr, argv.data(), environ) != 0) return false;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

std::vector<std::string> plot_study(const std::string& dir) {
  const std::string dd = data_dir();
  const std::string script = dd.empty() ? "" : (fs::path(dd) / "scripts" / "plot_paper.py").string();
  std::error_code ec;
  std::vector<std::string> figures;
  if (script.empty() || !fs::is_regular_file(script, ec)) {
    std::cerr << "r2r: warning: scripts/plot_paper.py not found beside the tool; figures skipped\n";
  } else if (!run_plot_script(script, dir)) {
    std::cerr << "r2r: warning: plotting failed (/usr/bin/python3 " << script << "); tables and CSVs are written\n";
  }
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (std::regex_match(e.path().filename().string(), figure_re())) figures.push_back(e.path().filename().string());
  std::sort(figures.begin(), figures.end());
  return figures;
}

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

}  // namespace r2r::app
