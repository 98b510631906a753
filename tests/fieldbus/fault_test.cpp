// Faults on the bus (docs/fieldbus.md, "Faults"): the server killed and restarted mid-run, responses
// delayed past the deadline (a delaying proxy), NaN / out-of-range / stale registers (a scripted
// server), the client killed or stopped mid-run. In every case no non-finite or out-of-limit torque
// is written, the faults are logged, and both sides end or recover as documented.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>

#include <atomic>
#include <cmath>
#include <deque>
#include <memory>
#include <thread>

#include "fieldbus_test_util.hpp"
#include "r2r/fieldbus/control_service.hpp"
#include "r2r/fieldbus/register_map.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/supervisor.hpp"
#include "temp_dir_test.hpp"

using namespace r2r_test::fieldbus;
namespace fb = r2r::fieldbus;
using Clock = std::chrono::steady_clock;

namespace {

class FieldbusFaults : public r2r_test::TempDirTest {
 protected:
  FieldbusFaults() : TempDirTest("fieldbus-faults") {}
  std::string p(const char* name) const { return (dir_ / name).string(); }
  /// `r2r line-server -s sc` on a port the OS picks (port: read back from its port file, <= 0 when
  /// it never bound) with the flags `extra`, logging to server.csv.
  std::unique_ptr<Child> line_server(const std::string& sc, const std::vector<std::string>& extra, int& port) const {
    std::vector<std::string> args{"line-server", "-s", sc, "--listen", "127.0.0.1:0"};
    args.insert(args.end(), extra.begin(), extra.end());
    args.insert(args.end(), {"--port-file", p("port"), "--log", p("server.csv")});
    auto server = std::make_unique<Child>(args, dir_ / "s.out", dir_ / "s.err");
    port = wait_port(dir_ / "port");
    return server;
  }
  /// `r2r control -c kind` against the line server on `port` (writing control.csv), sent `sig`
  /// 350 ms after the server saw it connect; null (a failure) when it never connected.
  std::unique_ptr<Child> control_signalled(const std::string& sc, const std::string& kind, int port, int sig) const {
    auto control = std::make_unique<Child>(std::vector<std::string>{"control", "-s", sc, "-c", kind, "--connect",
                                                                    "127.0.0.1:" + std::to_string(port), "-o", p("control.csv")},
                                           dir_ / "c.out", dir_ / "c.err");
    if (!wait_text(dir_ / "s.err", "controller connected")) {
      ADD_FAILURE() << "the controller never connected";
      return nullptr;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(350));
    control->signal(sig);
    return control;
  }
};

/// Every torque column of a CSV (`u1..uN`) finite and within +-limit.
void expect_torques_safe(const Csv& c, int n, double limit) {
  for (std::size_t r = 0; r < c.rows.size(); ++r)
    for (int i = 1; i <= n; ++i) {
      const double u = c.num(r, "u" + std::to_string(i));
      ASSERT_TRUE(std::isfinite(u)) << "row " << r;
      ASSERT_LE(std::abs(u), limit) << "row " << r;
    }
}

int column_count(const Csv& c, const std::string& col, const std::string& value) {
  int k = 0;
  const int i = c.col(col);
  for (const auto& row : c.rows) k += row[static_cast<std::size_t>(i)] == value;
  return k;
}

/// A TCP proxy on loopback that delays the server's replies by `delay` s while `active`.
class DelayProxy {
 public:
  DelayProxy(int server_port, double delay) : server_port_(server_port), delay_(delay) {
    lfd_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    bind(lfd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
    listen(lfd_, 4);
    socklen_t len = sizeof a;
    getsockname(lfd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    th_ = std::thread([this] { loop(); });
  }
  ~DelayProxy() {
    quit_ = true;
    th_.join();
    close(lfd_);
  }
  int port() const { return port_; }
  std::atomic<bool> active{false};
  std::atomic<long> delayed{0};

 private:
  void loop() {
    pollfd lp{lfd_, POLLIN, 0};
    while (!quit_ && poll(&lp, 1, 10) <= 0) {
    }
    if (quit_) return;
    const int c = accept(lfd_, nullptr, nullptr);
    const int s = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(server_port_));
    if (connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      close(c);
      close(s);
      return;
    }
    struct Chunk {
      Clock::time_point due;
      std::string bytes;
    };
    std::deque<Chunk> q;
    char buf[4096];
    while (!quit_) {
      pollfd fds[2] = {{c, POLLIN, 0}, {s, POLLIN, 0}};
      poll(fds, 2, 1);
      if (fds[0].revents & (POLLIN | POLLHUP)) {
        const ssize_t n = recv(c, buf, sizeof buf, 0);
        if (n <= 0) break;
        send(s, buf, static_cast<std::size_t>(n), MSG_NOSIGNAL);
      }
      if (fds[1].revents & (POLLIN | POLLHUP)) {
        const ssize_t n = recv(s, buf, sizeof buf, 0);
        if (n <= 0) break;
        const bool d = active.load();
        delayed += d;
        q.push_back({Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(d ? delay_ : 0.0)),
                     std::string(buf, static_cast<std::size_t>(n))});
      }
      while (!q.empty() && q.front().due <= Clock::now()) {
        send(c, q.front().bytes.data(), q.front().bytes.size(), MSG_NOSIGNAL);
        q.pop_front();
      }
    }
    close(c);
    close(s);
  }
  int server_port_;
  double delay_;
  int lfd_ = -1, port_ = 0;
  std::atomic<bool> quit_{false};
  std::thread th_;
};

}  // namespace

TEST_F(FieldbusFaults, ServerKilledAndRestartedMidRun) {
  const std::string sc = scenario("paper-tension-step.toml");
  auto server1 = std::make_unique<Child>(
      std::vector<std::string>{"line-server", "-s", sc, "--listen", "127.0.0.1:0", "--duration", "2", "--port-file", p("port")},
      dir_ / "s1.out", dir_ / "s1.err");
  const int port = wait_port(dir_ / "port");
  ASSERT_GT(port, 0);
  const std::string ep = "127.0.0.1:" + std::to_string(port);
  Child control({"control", "-s", sc, "-c", "lmpc", "--connect", ep, "--reconnect-timeout", "5", "--u-min", "-40",
                 "--u-max", "40", "-o", p("control.csv")},
                dir_ / "c.out", dir_ / "c.err");
  ASSERT_TRUE(wait_text(dir_ / "s1.err", "controller connected"));  // timed from the connection (slow starts under ASan)
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  server1->signal(SIGKILL);
  EXPECT_EQ(server1->wait(5), 128 + SIGKILL);
  server1.reset();
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  Child server2({"line-server", "-s", sc, "--listen", ep, "--duration", "0.6", "--log", p("s2.csv")}, dir_ / "s2.out",
                dir_ / "s2.err");
  ASSERT_EQ(control.wait(20), 0) << slurp(dir_ / "c.err");
  ASSERT_EQ(server2.wait(10), 0) << slurp(dir_ / "s2.err");
  const std::string err = slurp(dir_ / "c.err");
  EXPECT_NE(err.find("connection lost"), std::string::npos) << err;
  EXPECT_NE(err.find("reconnected"), std::string::npos) << err;
  EXPECT_NE(err.find("the line restarted"), std::string::npos) << err;
  // The restarted line is a new run: its rows in control.csv, the first run's beside it.
  const Csv c = read_csv(dir_ / "control.csv");
  EXPECT_GE(c.rows.size(), 30u);  // of 60 (loose: a loaded CI machine skips periods)
  EXPECT_LE(c.rows.size(), 60u);
  ASSERT_FALSE(c.rows.empty());
  EXPECT_EQ(c.rows[0][static_cast<std::size_t>(c.col("comm"))], "restarted");
  expect_torques_safe(c, 6, 40.0);
  const Csv c1 = read_csv(dir_ / "control.before-restart-1.csv");
  EXPECT_GE(c1.rows.size(), 20u);
  expect_torques_safe(c1, 6, 40.0);
  const Csv s2 = read_csv(dir_ / "s2.csv");
  ASSERT_EQ(s2.rows.size(), 60u);
  EXPECT_GE(column_count(s2, "source", "controller"), 30);  // the restarted line is controlled again
  expect_torques_safe(s2, 6, 40.0);
}

TEST_F(FieldbusFaults, ClientKilledMidRunTheWatchdogTakesOver) {
  const std::string sc = scenario("paper-tension-step.toml");
  int port = 0;
  const std::unique_ptr<Child> server = line_server(sc, {"--duration", "1", "--watchdog", "0.05"}, port);
  ASSERT_GT(port, 0);
  const std::unique_ptr<Child> control = control_signalled(sc, "pi", port, SIGKILL);
  ASSERT_NE(control, nullptr);
  EXPECT_EQ(control->wait(5), 128 + SIGKILL);
  ASSERT_EQ(server->wait(10), 0) << slurp(dir_ / "s.err");
  EXPECT_NE(slurp(dir_ / "s.err").find("watchdog trip"), std::string::npos) << slurp(dir_ / "s.err");
  EXPECT_NE(slurp(dir_ / "s.out").find("1 watchdog trips"), std::string::npos) << slurp(dir_ / "s.out");
  const Csv s = read_csv(dir_ / "server.csv");
  ASSERT_EQ(s.rows.size(), 100u);
  // The last 0.4 s run on the safe action (equilibrium torque), flagged in the status word.
  for (std::size_t r = 70; r < 100; ++r) {
    EXPECT_EQ(s.rows[r][static_cast<std::size_t>(s.col("source"))], "safe") << r;
    EXPECT_TRUE(static_cast<int>(s.num(r, "status")) & fb::status::kWatchdogLatched) << r;
  }
  EXPECT_GE(column_count(s, "source", "controller"), 20);
  expect_torques_safe(s, 6, 50.0);
  // No CSV from a killed client (never a partial one).
  EXPECT_FALSE(std::filesystem::exists(dir_ / "control.csv"));
}

TEST_F(FieldbusFaults, ClientStoppedBySigtermSendsTheSafeCommandAndACompleteCsv) {
  const std::string sc = scenario("paper-tension-step.toml");
  int port = 0;
  const std::unique_ptr<Child> server = line_server(sc, {"--duration", "0.8"}, port);
  ASSERT_GT(port, 0);
  const std::unique_ptr<Child> control = control_signalled(sc, "lmpc", port, SIGTERM);
  ASSERT_NE(control, nullptr);
  ASSERT_EQ(control->wait(5), 0) << slurp(dir_ / "c.err");
  ASSERT_EQ(server->wait(10), 0) << slurp(dir_ / "s.err");
  EXPECT_NE(slurp(dir_ / "c.err").find("sent the safe command"), std::string::npos) << slurp(dir_ / "c.err");
  const Csv c = read_csv(dir_ / "control.csv");
  ASSERT_GE(c.rows.size(), 10u);
  for (const auto& row : c.rows) ASSERT_EQ(row.size(), c.header.size());  // complete rows
  const Csv s = read_csv(dir_ / "server.csv");
  ASSERT_EQ(s.rows.size(), 80u);
  EXPECT_EQ(s.rows.back()[static_cast<std::size_t>(s.col("source"))], "safe");
  EXPECT_TRUE(static_cast<int>(s.num(79, "status")) & fb::status::kSafeStop);
  EXPECT_NE(slurp(dir_ / "s.err").find("asked for the safe action"), std::string::npos);
}

TEST_F(FieldbusFaults, RepliesDelayedPastTheDeadlineThroughAProxy) {
  const std::string sc = scenario("paper-tension-step.toml");
  int port = 0;
  const std::unique_ptr<Child> server = line_server(sc, {"--duration", "1", "--watchdog", "0.2"}, port);
  ASSERT_GT(port, 0);
  DelayProxy proxy(port, 0.012);  // > the 5 ms budget, < the 20 ms response timeout
  Child control({"control", "-s", sc, "-c", "lmpc", "--connect", "127.0.0.1:" + std::to_string(proxy.port()), "-o",
                 p("control.csv")},
                dir_ / "c.out", dir_ / "c.err");
  ASSERT_TRUE(wait_text(dir_ / "s.err", "controller connected"));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  proxy.active = true;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  proxy.active = false;
  ASSERT_EQ(control.wait(20), 0) << slurp(dir_ / "c.err");
  ASSERT_EQ(server->wait(10), 0) << slurp(dir_ / "s.err");
  EXPECT_GT(proxy.delayed.load(), 5);
  const Csv c = read_csv(dir_ / "control.csv");
  EXPECT_GE(column_count(c, "comm", "late") + column_count(c, "comm", "skipped"), 3);
  expect_torques_safe(c, 6, 50.0);
  const Csv s = read_csv(dir_ / "server.csv");
  ASSERT_EQ(s.rows.size(), 100u);
  EXPECT_GE(column_count(s, "source", "held"), 3);       // late commands: the drive held the last one
  EXPECT_GE(column_count(s, "source", "controller"), 40);  // and the loop recovered after the delay
  expect_torques_safe(s, 6, 50.0);
}

namespace {
/// A scripted line: the register map served by libmodbus from a test thread, advancing every 10 ms,
/// with NaN, out-of-range and frozen (stale) registers at chosen steps. Records every torque written.
struct ScriptedLine {
  r2r::Scenario sc;
  int n = 6, port = 0;
  std::vector<Eigen::VectorXd> written;
  std::atomic<bool> quit{false};
  std::thread th;
  modbus_t* ctx = nullptr;
  modbus_mapping_t* map = nullptr;
  int lfd = -1;
  explicit ScriptedLine(const r2r::Scenario& s) : sc(s) {
    ctx = modbus_new_tcp("127.0.0.1", 0);
    map = modbus_mapping_new_start_address(0, 0, 0, 0, 0, fb::hr::count(n), 0, fb::ir::count(n));
    lfd = modbus_tcp_listen(ctx, 1);
    sockaddr_in a{};
    socklen_t len = sizeof a;
    getsockname(lfd, reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
    publish(0);
    th = std::thread([this] { loop(); });
  }
  void stop() {
    quit = true;
    if (th.joinable()) th.join();
  }
  ~ScriptedLine() {
    stop();
    close(lfd);
    modbus_mapping_free(map);
    modbus_free(ctx);
  }
  void publish(long k, std::uint16_t extra_status = 0) {
    std::uint16_t* r = map->tab_input_registers;
    r[fb::ir::kMagic] = fb::kMagic;
    r[fb::ir::kVersion] = fb::kMapVersion;
    r[fb::ir::kN] = static_cast<std::uint16_t>(n);
    r[fb::ir::kStatus] = fb::status::kRunning | extra_status;
    r[fb::ir::kMode] = 0;
    fb::put_u32(r + fb::ir::kStep, static_cast<std::uint32_t>(k));
    fb::put_f64(r + fb::ir::kDt, sc.dt);
    fb::put_f64(r + fb::ir::kRadius, 0.0);
    const r2r::ReferencePoint rp = sc.reference().at(static_cast<double>(k) * sc.dt);
    for (int i = 0; i < n; ++i) {
      double T = rp.T[i];
      if (k >= 20 && k < 25 && i == 2) T = std::nan("");  // a failed load cell
      if (k >= 40 && k < 42 && i == 1) T = 1e12;          // out of range (> E A)
      fb::put_f64(r + fb::ir::tension(i), T);
      fb::put_f64(r + fb::ir::speed(n, i), rp.v[i]);
    }
  }
  void loop() {
    pollfd lp{lfd, POLLIN, 0};
    while (!quit && poll(&lp, 1, 10) <= 0) {
    }
    if (quit) return;
    const int fd = accept(lfd, nullptr, nullptr);
    modbus_set_socket(ctx, fd);
    long k = 0;
    auto next = Clock::now() + std::chrono::milliseconds(10);
    std::uint16_t seq = 0;
    while (!quit) {
      if (Clock::now() >= next) {
        next += std::chrono::milliseconds(10);
        const bool frozen = k == 60 && Clock::now() < frozen_until(k);
        if (!frozen) ++k;
        publish(k, k >= 100 ? fb::status::kFinished : 0);
      }
      pollfd f{fd, POLLIN, 0};
      if (poll(&f, 1, 1) <= 0) continue;
      std::uint8_t q[MODBUS_TCP_MAX_ADU_LENGTH];
      const int rc = modbus_receive(ctx, q);
      if (rc <= 0) break;
      modbus_reply(ctx, q, rc, map);
      if (map->tab_registers[fb::hr::kSeq] != seq) {
        seq = map->tab_registers[fb::hr::kSeq];
        Eigen::VectorXd u(n);
        for (int i = 0; i < n; ++i) u[i] = fb::get_f64(map->tab_registers + fb::hr::torque(i));
        written.push_back(u);
      }
    }
    close(fd);
  }
  // Step 60 stays published for 150 ms (stale: the line stopped advancing).
  Clock::time_point frozen_until(long) {
    if (!frozen_set) {
      frozen_end = Clock::now() + std::chrono::milliseconds(150);
      frozen_set = true;
    }
    return frozen_end;
  }
  bool frozen_set = false;
  Clock::time_point frozen_end;
};
}  // namespace

TEST_F(FieldbusFaults, NanOutOfRangeAndStaleRegistersNeverReachTheDrives) {
  r2r::io::ScenarioFile f = r2r::io::load_scenario(scenario("paper-tension-step.toml"));
  ScriptedLine line(f.scenario);
  auto ctrl = r2r::io::make_controller("lmpc", f);
  fb::ControlSettings cs;
  cs.port = line.port;
  cs.verbose = false;
  cs.supervisor.invalid_limit = 0;  // count, do not trip: the line comes back
  std::atomic<bool> stop{false};
  const fb::ControlResult r = fb::run_control(f.scenario, *ctrl, cs, stop);
  line.stop();
  ASSERT_TRUE(r.server_finished);
  int invalid = 0;
  for (const fb::CycleRecord& c : r.cycles) invalid += (c.supervisor & r2r::supervisor_flag::kInvalidMeasurement) != 0;
  EXPECT_GE(invalid, 5);  // the NaN and out-of-range periods (a few may be skipped by timing)
  EXPECT_GE(r.stale_events, 1);
  ASSERT_GE(line.written.size(), 80u);
  for (const Eigen::VectorXd& u : line.written) {
    ASSERT_TRUE(u.allFinite());
    ASSERT_LE(u.cwiseAbs().maxCoeff(), 50.0);
  }
  // The invalid measurements are in the CSV as measured (a NaN cell), the torque is the held one.
  const std::string csv = fb::control_csv(r);
  EXPECT_NE(csv.find("invalid_measurement"), std::string::npos);
}
