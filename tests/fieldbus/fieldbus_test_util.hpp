// Helpers of the fieldbus tests: child processes of the r2r tool (started, killed, waited for with a
// bound), the port a server reports, and CSV files read as columns.
#pragma once
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "csv_cells.hpp"
#include "r2r/controller.hpp"
#include "r2r/fieldbus/control_service.hpp"
#include "r2r/fieldbus/line_server.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "shell_util.hpp"

namespace r2r_test::fieldbus {

using r2r_test::quote;
using r2r_test::slurp;

inline std::string scenario(const std::string& name) { return std::string(R2R_SOURCE_DIR) + "/scenarios/" + name; }

inline r2r::fieldbus::ServerSettings loopback_server(r2r::fieldbus::ServerMode mode) {
  r2r::fieldbus::ServerSettings ss;
  ss.port = 0;  // any free port on 127.0.0.1
  ss.mode = mode;
  return ss;
}

/// A LineServer of `sc` in its own thread and `ctrl` run against it in process through
/// fb::run_control (verbose off) until the run ends; the server thread is stopped and joined
/// whatever happens. `server` stays for its log and statistics.
struct InProcessLoop {
  r2r::fieldbus::LineServer server;
  r2r::fieldbus::ControlResult result;
  InProcessLoop(const r2r::Scenario& sc, r2r::fieldbus::ServerMode mode, r2r::Controller& ctrl)
      : server(sc, loopback_server(mode)) {
    std::atomic<bool> stop{false};
    std::thread t([&] { server.run(stop); });
    r2r::fieldbus::ControlSettings cs;
    cs.port = server.port();
    cs.verbose = false;
    try {
      result = r2r::fieldbus::run_control(sc, ctrl, cs, stop);
    } catch (...) {
      stop = true;
      t.join();
      throw;
    }
    stop = true;
    t.join();
  }
};

/// The paper's tension-step line for `duration` s with the controller `kind` (r2r run's grammar)
/// against a realtime LineServer, in process.
struct RealtimePaperRun {
  r2r::io::ScenarioFile f;
  std::unique_ptr<r2r::Controller> ctrl;
  InProcessLoop loop;
  RealtimePaperRun(const std::string& kind, double duration)
      : f(paper_file(duration)), ctrl(r2r::io::make_controller(kind, f)),
        loop(f.scenario, r2r::fieldbus::ServerMode::kRealtime, *ctrl) {}
  static r2r::io::ScenarioFile paper_file(double duration) {
    r2r::io::ScenarioFile f = r2r::io::load_scenario(scenario("paper-tension-step.toml"));
    f.scenario.duration = duration;
    return f;
  }
};

/// A child process running the r2r tool, stdout and stderr to files. Killed when destroyed.
class Child {
 public:
  Child(const std::vector<std::string>& args, const std::filesystem::path& out, const std::filesystem::path& err) {
    std::vector<std::string> all = {R2R_CLI_PATH};
    all.insert(all.end(), args.begin(), args.end());
    // Everything the child needs is prepared before fork (only async-signal-safe calls after it).
    std::vector<char*> argv;
    for (std::string& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int fo = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int fe = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    pid_ = fork();
    if (pid_ == 0) {
      if (fo < 0 || fe < 0 || dup2(fo, 1) < 0 || dup2(fe, 2) < 0) _exit(127);
      execv(argv[0], argv.data());
      _exit(127);
    }
    if (fo >= 0) close(fo);
    if (fe >= 0) close(fe);
  }
  ~Child() {
    if (pid_ > 0 && !done_) {
      kill(pid_, SIGKILL);
      int st = 0;
      waitpid(pid_, &st, 0);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  void signal(int sig) const { kill(pid_, sig); }
  /// Waits up to `timeout` s; the exit status, 128 + signal when killed, -1 when still running.
  int wait(double timeout) {
    if (done_) return rc_;
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
    for (;;) {
      int st = 0;
      const pid_t r = waitpid(pid_, &st, WNOHANG);
      if (r == pid_) {
        done_ = true;
        rc_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        return rc_;
      }
      if (std::chrono::steady_clock::now() > end) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }

 private:
  pid_t pid_ = -1;
  bool done_ = false;
  int rc_ = -1;
};

/// The port a server wrote to `file` (waits up to `timeout` s); 0 when none came.
inline int wait_port(const std::filesystem::path& file, double timeout = 10.0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  while (std::chrono::steady_clock::now() < end) {
    const std::string s = slurp(file);
    if (!s.empty() && s.back() == '\n') return std::atoi(s.c_str());
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return 0;
}

/// Waits up to `timeout` s until `file` contains `text` (a server's stderr: "controller connected").
inline bool wait_text(const std::filesystem::path& file, const std::string& text, double timeout = 20.0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  while (std::chrono::steady_clock::now() < end) {
    if (slurp(file).find(text) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return false;
}

/// A CSV file as a header and rows of cells, and a cell as a number.
struct Csv : r2r::test::CsvCells {
  double num(std::size_t row, const std::string& name) const { return std::strtod(rows[row][static_cast<std::size_t>(col(name))].c_str(), nullptr); }
};
inline Csv read_csv(const std::filesystem::path& p) {
  Csv c;
  static_cast<r2r::test::CsvCells&>(c) = r2r::test::read_csv_cells(p);
  return c;
}

}  // namespace r2r_test::fieldbus
