// Where a study writes: the staging directory and its move into place, the run-file names a study
// owns, the plot step (no shell) and the tool's data directory.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>
#include <set>

#include "r2r/error.hpp"
#include "r2r/study.hpp"

extern char** environ;

namespace r2r::study {

namespace fs = std::filesystem;

namespace {
const std::regex& run_re() {
  static const std::regex re(R"(^[A-Za-z0-9_.+-]+__[A-Za-z0-9_.+-]+__seed[0-9]+\.csv$)");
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
// Whether `pid` names a running process: not gone (kill(pid, 0) fails with ESRCH) and not a zombie
// (a killed study whose parent died before reaping it, e.g. under `timeout -s KILL` in a container
// whose init does not reap: kill(pid, 0) still succeeds for it).
bool process_alive(pid_t pid) {
  if (::kill(pid, 0) != 0 && errno == ESRCH) return false;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text;
  if (!stat || !std::getline(stat, text)) return true;  // no /proc: trust kill()
  const std::size_t close = text.rfind(')');            // "pid (comm) S ...": comm may hold spaces
  if (close == std::string::npos || close + 2 >= text.size()) return true;
  const char state = text[close + 2];
  return state != 'Z' && state != 'X';
}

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
    if (pid <= 0 || !process_alive(static_cast<pid_t>(pid))) fs::remove_all(e.path(), ec);
  }
}
}  // namespace

namespace {
/// Takes the lock of `o` (flock on ".<name>.lock" beside it, held until the descriptor closes: at
/// exit, also on SIGKILL). A lock held by another process is refused (exit 2), never waited on.
int lock_output(const fs::path& o, const std::string& out) {
  std::string name = ".";
  name.append(o.filename().string()).append(".lock");
  const fs::path lock = o.parent_path() / name;
  const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0666);
  if (fd < 0)
    throw ConfigError("--out " + check::quote(out) + ": cannot create the lock file " + check::quote(lock.string()) +
                      ": " + std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    ::close(fd);
    if (e == EWOULDBLOCK)
      throw ConfigError("--out " + check::quote(out) + ": another r2r study, paper or merge is writing it (the lock " +
                        check::quote(lock.string()) + " is held); wait for it or choose another --out");
    throw ConfigError("--out " + check::quote(out) + ": cannot lock " + check::quote(lock.string()) + ": " + std::strerror(e));
  }
  return fd;
}

mode_t directory_mode() {
  const mode_t m = ::umask(022);
  ::umask(m);
  return static_cast<mode_t>(0777 & ~m);
}

/// Makes `to` (absent) hold what `from` holds, without copying data: directories are made anew,
/// files hard-linked (the same inode), symbolic links re-created. Throws filesystem_error.
void replicate(const fs::path& from, const fs::path& to) {
  struct stat st {};
  if (::lstat(from.c_str(), &st) != 0) throw fs::filesystem_error("lstat", from, std::error_code(errno, std::generic_category()));
  if (S_ISDIR(st.st_mode)) {
    if (::mkdir(to.c_str(), 0700) != 0) throw fs::filesystem_error("mkdir", to, std::error_code(errno, std::generic_category()));
    for (const auto& e : fs::directory_iterator(from)) replicate(e.path(), to / e.path().filename());
    ::chmod(to.c_str(), st.st_mode & 07777);
  } else if (S_ISLNK(st.st_mode)) {
    fs::create_symlink(fs::read_symlink(from), to);
  } else if (::link(from.c_str(), to.c_str()) != 0) {
    throw fs::filesystem_error("link", from, to, std::error_code(errno, std::generic_category()));
  }
}

bool is_dir_entry(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(fs::symlink_status(p, ec));
}
}  // namespace

StagingDir::StagingDir(const std::string& out) : out_(out) {
  if (out.empty()) throw ConfigError("--out: must not be empty");
  const std::string name = "--out " + check::quote(out);
  std::error_code ec;
  fs::path o = fs::absolute(out, ec);
  if (ec) throw ConfigError(name + ": " + ec.message());
  if (fs::exists(fs::symlink_status(o, ec)) && !fs::is_directory(o, ec))
    throw ConfigError(name + ": exists and is not a directory");
  // A link to a directory: the staging directory goes beside its target (same file system), and the
  // link stays a link.
  if (fs::is_symlink(fs::symlink_status(o, ec))) {
    o = fs::canonical(o, ec);
    if (ec) throw ConfigError(name + ": " + ec.message());
  }
  o = o.lexically_normal();
  if (!o.has_filename()) o = o.parent_path();
  fs::create_directories(o.parent_path(), ec);
  if (ec) throw ConfigError(name + ": cannot create " + check::quote(o.parent_path().string()) + ": " + ec.message());
  lock_fd_ = lock_output(o, out);
  try {
    if (fs::exists(o, ec)) {
      struct stat so {}, sp {};
      if (::stat(o.c_str(), &so) == 0 && ::stat(o.parent_path().c_str(), &sp) == 0 && so.st_dev != sp.st_dev)
        throw ConfigError(name + ": is a mount point; the output cannot be moved into place atomically (give a "
                          "directory inside it)");
      if (fs::exists(fs::symlink_status(o / "runs", ec)) && !is_dir_entry(o / "runs"))
        throw ConfigError(name + ": " + check::quote((o / "runs").string()) +
                          " exists and is not a directory (a study writes its runs there)");
      for (const auto& f : report_files())
        if (is_dir_entry(o / f))
          throw ConfigError(name + ": " + check::quote((o / f).string()) + " is a directory (a study writes that file)");
    }
    out_dir_ = o.string();
    std::string prefix = ".";  // built by appending: GCC 12 warns (-Wrestrict, a false positive) on "." + s
    prefix.append(o.filename().string()).append(".tmp-");
    remove_stale_staging(o.parent_path(), prefix);
    std::string templ = (o.parent_path() / prefix).string();
    templ.append(std::to_string(::getpid())).append("-XXXXXX");
    if (::mkdtemp(templ.data()) == nullptr)
      throw ConfigError(name + ": cannot create a staging directory beside it: " + std::strerror(errno));
    tmp_ = templ;
    on_signal_ = std::make_unique<io::RemovedOnSignal>(tmp_);
  } catch (...) {
    ::close(lock_fd_);
    lock_fd_ = -1;
    throw;
  }
}

StagingDir::~StagingDir() {
  on_signal_.reset();
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the lock
}

void StagingDir::commit() {
  const fs::path out(out_dir_), tmp(tmp_);
  std::error_code ec;
  fs::create_directories(tmp / "runs");
  if (!fs::exists(fs::symlink_status(out, ec))) {
    ::chmod(tmp.c_str(), directory_mode());
    fs::rename(tmp, out);  // one rename: nothing, or the whole new output
    committed_ = true;
    return;
  }
  std::set<std::string> fresh_runs, fresh_top;
  for (const auto& e : fs::directory_iterator(tmp / "runs")) fresh_runs.insert(e.path().filename().string());
  for (const auto& e : fs::directory_iterator(tmp))
    if (e.is_regular_file()) fresh_top.insert(e.path().filename().string());
  // A new file whose name is a directory in the old output: refused before anything changes.
  for (const auto& n : fresh_runs)
    if (is_dir_entry(out / "runs" / n))
      throw ConfigError("--out " + check::quote(out_) + ": " + check::quote((out / "runs" / n).string()) +
                        " is a directory, the study writes a file of that name; the old output is kept");
  for (const auto& n : fresh_top)
    if (is_dir_entry(out / n))
      throw ConfigError("--out " + check::quote(out_) + ": " + check::quote((out / n).string()) +
                        " is a directory, the study writes a file of that name; the old output is kept");
  // What the new output keeps of the old one: every entry a study does not own (owned names that
  // are directories included); owned files are replaced or, when this run did not write them, removed.
  std::vector<std::pair<fs::path, fs::path>> kept;  // old entry, its place in the new tree
  for (const auto& e : fs::directory_iterator(out)) {
    const std::string n = e.path().filename().string();
    if (n == "runs" && is_dir_entry(e.path())) {
      for (const auto& r : fs::directory_iterator(e.path())) {
        const std::string rn = r.path().filename().string();
        if (owned_run_file(rn) && !is_dir_entry(r.path())) continue;
        kept.emplace_back(r.path(), tmp / "runs" / rn);
      }
      continue;
    }
    if (owned_top_file(n) && !is_dir_entry(e.path())) continue;
    kept.emplace_back(e.path(), tmp / n);
  }
  // 1. The whole new tree in the staging directory (kept entries hard-linked), then one
  //    renameat2(RENAME_EXCHANGE): --out is the old output until that call and the new one after.
  std::size_t made = 0;
  try {
    for (const auto& [from, to] : kept) {
      replicate(from, to);
      ++made;
    }
    struct stat st {};
    if (::stat(out.c_str(), &st) == 0) ::chmod(tmp.c_str(), st.st_mode & 07777);
    if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, out.c_str(), RENAME_EXCHANGE) == 0) {
      committed_ = true;
      fs::remove_all(tmp, ec);  // the old output (its kept files are links of the new one's)
      return;
    }
  } catch (const fs::filesystem_error&) {
    // A file that cannot be hard-linked (another user's, protected_hardlinks): the fallback below.
  }
  for (std::size_t k = 0; k < made; ++k) fs::remove_all(kept[k].second, ec);
  // 2. Fallback (no RENAME_EXCHANGE on this file system, or unlinkable kept files): the old owned
  //    files are renamed into a backup inside the staging directory, the new ones moved in, and on
  //    any failure every move is undone. A SIGKILL in this window can leave a mix (documented).
  const fs::path backup = tmp / ".old-output";
  fs::create_directories(backup / "runs");
  std::vector<std::pair<fs::path, fs::path>> done;
  const bool had_runs = fs::exists(fs::symlink_status(out / "runs", ec));
  auto move = [&](const fs::path& from, const fs::path& to) {
    fs::rename(from, to);
    done.emplace_back(from, to);
  };
  try {
    for (const auto& f : report_files())
      if (fs::exists(fs::symlink_status(out / f, ec))) move(out / f, backup / f);
    fs::create_directories(out / "runs");
    for (const auto& e : fs::directory_iterator(out / "runs")) {
      const std::string n = e.path().filename().string();
      if (owned_run_file(n) && !is_dir_entry(e.path())) move(e.path(), backup / "runs" / n);
    }
    for (const auto& e : fs::directory_iterator(out)) {
      const std::string n = e.path().filename().string();
      if (owned_top_file(n) && !report_files().count(n) && !is_dir_entry(e.path())) move(e.path(), backup / n);
    }
    for (const auto& n : fresh_runs) move(tmp / "runs" / n, out / "runs" / n);
    for (const auto& n : fresh_top)
      if (!report_files().count(n)) move(tmp / n, out / n);
    for (const char* n : {kManifestName, "summary.csv", "tables.md"})
      if (fresh_top.count(n)) move(tmp / n, out / n);
  } catch (const std::exception& e) {
    for (auto it = done.rbegin(); it != done.rend(); ++it) fs::rename(it->second, it->first, ec);
    if (!had_runs) fs::remove(out / "runs", ec);
    throw std::runtime_error("--out " + check::quote(out_) + ": cannot move the new output into place (" + e.what() +
                             "); the old output is restored");
  }
  committed_ = true;
  fs::remove_all(tmp, ec);
}

void check_study_inputs(const std::string& out, const io::Suite& suite) {
  std::vector<std::string> inputs = {suite.path};
  for (const auto& sc : suite.scenarios) inputs.push_back(sc.path);
  std::error_code ec;
  const fs::path o(out);
  if (!fs::is_directory(o, ec)) return;
  auto refuse_if_input = [&](const fs::path& p) {
    struct stat sp {};
    if (::stat(p.c_str(), &sp) != 0) return;
    for (const auto& in : inputs) {
      struct stat si {};
      if (in.empty() || ::stat(in.c_str(), &si) != 0) continue;
      if (si.st_dev == sp.st_dev && si.st_ino == sp.st_ino)
        throw ConfigError("--out " + check::quote(out) + ": " + check::quote(p.string()) + " is the input " +
                          check::quote(in) + " and a file the study replaces or removes; refusing to overwrite an input");
    }
  };
  for (const auto& e : fs::directory_iterator(o, ec))
    if (owned_top_file(e.path().filename().string())) refuse_if_input(e.path());
  for (const auto& e : fs::directory_iterator(o / "runs", ec))
    if (owned_run_file(e.path().filename().string())) refuse_if_input(e.path());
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

std::vector<std::string> plot_study(const std::string& dir, const std::string& script) {
  std::error_code ec;
  std::vector<std::string> figures;
  if (script.empty() || !fs::is_regular_file(script, ec)) {
    std::cerr << "r2r: warning: scripts/plot_paper.py not found" << (script.empty() ? " beside the tool" : " at " + script)
              << "; figures skipped\n";
  } else if (!run_plot_script(script, dir)) {
    std::cerr << "r2r: warning: plotting failed (/usr/bin/python3 " << script << "); tables and CSVs are written\n";
  }
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (std::regex_match(e.path().filename().string(), figure_re())) figures.push_back(e.path().filename().string());
  std::sort(figures.begin(), figures.end());
  return figures;
}

}  // namespace r2r::study
