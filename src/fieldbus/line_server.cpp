// The virtual line behind a Modbus TCP server (include/r2r/fieldbus/line_server.hpp,
// docs/fieldbus.md). One thread: a select() loop over the listening socket and the connections;
// the plant advances between requests, so a request always sees one consistent step.
#include "r2r/fieldbus/line_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <modbus.h>
#include <netinet/in.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstring>
#include <iostream>
#include <stdexcept>

#include "r2r/error.hpp"
#include "r2r/fieldbus/register_map.hpp"
#include "r2r/plant.hpp"
#include "append_number.hpp"
#include "util/clock.hpp"

namespace r2r::fieldbus {

using util::Clock;
using util::seconds;

void ServerSettings::validate() const {
  if (host.empty()) throw ConfigError("--listen: the host is empty");
  in_addr a{};
  if (inet_pton(AF_INET, host.c_str(), &a) != 1)
    throw ConfigError("--listen: host " + check::quote(host) + " is not an IPv4 address (e.g. 127.0.0.1)");
  if (port < 0 || port > 65535) check::fail("--listen port", port, "must be in 0..65535 (0: the OS picks one)");
  check::positive("--watchdog", watchdog_s);
  check::positive("--ramp-time", ramp_time_s);
  check::positive("--idle-timeout", idle_timeout_s);
  check::non_negative("--linger", linger_s);
  check::positive("--max-torque", max_torque);
  if (max_connections < 1 || max_connections > 64) check::fail("--max-connections", max_connections, "must be in 1..64");
  check::positive("--start-timeout", start_timeout_s);
}

namespace {
}  // namespace

struct LineServer::Impl {
  Scenario sc;
  ServerSettings s;
  Reference ref;
  LineModel model;
  Plant plant;
  int n = 0, steps = 0;
  modbus_t* ctx = nullptr;
  modbus_mapping_t* map = nullptr;
  int listen_fd = -1;
  int bound_port = 0;
  struct Conn {
    int fd;
    Clock::time_point last;
  };
  std::vector<Conn> conns;
  int controller_fd = -1;
  bool controller_seen = false;

  long k = 0;
  bool running = false, finished = false;
  Clock::time_point t_start, finished_at, created;
  Eigen::VectorXd u_cmd, u_apply;
  bool have_cmd = false;
  long cmd_step = -1;
  std::uint16_t last_seq = 0, last_hb = 0;
  Clock::time_point last_hb_change;
  bool hb_armed = false, watchdog = false, watchdog_latched = false, safe_stop = false, rejected_last = false;
  bool ramping = false;
  double ramp_t0 = 0.0, ramp_v0 = 0.0;
  std::vector<ServerLogRow> log;
  ServerStats stats;

  Impl(const Scenario& scenario, ServerSettings settings)
      : sc(scenario), s(std::move(settings)), ref(sc.reference()), model(sc.line), plant(sc.line, sc.plant) {
    sc.validate();
    s.validate();
    n = sc.line.n();
    steps = sc.steps();
    if (ir::count(n) > 65535 || hr::count(n) > 65535)
      throw ConfigError("scenario: N = " + std::to_string(n) + " spans do not fit the Modbus register map");
    plant.reset(sc.initial_state());
    u_cmd = Eigen::VectorXd::Zero(n);
    u_apply = Eigen::VectorXd::Zero(n);
    log.reserve(static_cast<std::size_t>(steps));
    ctx = modbus_new_tcp(s.host.c_str(), s.port);
    if (!ctx) throw std::runtime_error(std::string("modbus_new_tcp: ") + modbus_strerror(errno));
    map = modbus_mapping_new_start_address(0, 0, 0, 0, 0, static_cast<unsigned>(hr::count(n)), 0,
                                           static_cast<unsigned>(ir::count(n)));
    if (!map) {
      modbus_free(ctx);
      throw std::runtime_error(std::string("modbus_mapping_new: ") + modbus_strerror(errno));
    }
    // A request whose bytes stop arriving costs at most this much of the loop's time.
    modbus_set_byte_timeout(ctx, 0, 10000);
    modbus_set_indication_timeout(ctx, 0, 10000);
    // libmodbus sleeps for the response timeout before flushing after some exceptions (illegal
    // function, illegal data value): 1 ms, so that a hostile request cannot stall the plant's loop.
    modbus_set_response_timeout(ctx, 0, 1000);
    listen_fd = modbus_tcp_listen(ctx, 32);
    if (listen_fd < 0) {
      const std::string err = modbus_strerror(errno);
      modbus_mapping_free(map);
      modbus_free(ctx);
      throw std::runtime_error("cannot listen on " + s.host + ":" + std::to_string(s.port) + ": " + err);
    }
    fcntl(listen_fd, F_SETFL, fcntl(listen_fd, F_GETFL) | O_NONBLOCK);
    sockaddr_in a{};
    socklen_t len = sizeof a;
    if (getsockname(listen_fd, reinterpret_cast<sockaddr*>(&a), &len) == 0) bound_port = ntohs(a.sin_port);
    created = Clock::now();
    publish();
  }
  ~Impl() {
    for (const Conn& c : conns) close(c.fd);
    if (listen_fd >= 0) close(listen_fd);
    modbus_mapping_free(map);
    modbus_free(ctx);
  }

  std::uint16_t status_word() const {
    std::uint16_t w = 0;
    if (running && !finished) w |= status::kRunning;
    if (s.mode == ServerMode::kLockstep) w |= status::kLockstep;
    if (finished) w |= status::kFinished;
    if (watchdog) w |= status::kWatchdog;
    if (watchdog_latched) w |= status::kWatchdogLatched;
    if (rejected_last) w |= status::kRejected;
    if (safe_stop) w |= status::kSafeStop;
    if (controller_fd >= 0) w |= status::kControllerConnected;
    return w;
  }

  void publish() {
    std::uint16_t* r = map->tab_input_registers;
    r[ir::kMagic] = kMagic;
    r[ir::kVersion] = kMapVersion;
    r[ir::kN] = static_cast<std::uint16_t>(n);
    r[ir::kStatus] = status_word();
    put_u32(r + ir::kStep, static_cast<std::uint32_t>(k));
    r[ir::kCmdSeqEcho] = last_seq;
    r[ir::kWatchdogTrips] = static_cast<std::uint16_t>(std::min<long>(stats.watchdog_trips, 65535));
    r[ir::kRejected] = static_cast<std::uint16_t>(std::min<long>(stats.rejected, 65535));
    r[ir::kMode] = s.mode == ServerMode::kLockstep ? 1 : 0;
    put_u32(r + ir::kStepsTotal, static_cast<std::uint32_t>(steps));
    put_f64(r + ir::kDt, sc.dt);
    put_f64(r + ir::kTime, k * sc.dt);
    put_f64(r + ir::kRadius, plant.rewind_radius());
    const Eigen::VectorXd& y = plant.measured();
    for (int i = 0; i < n; ++i) {
      put_f64(r + ir::tension(i), y[i]);
      put_f64(r + ir::speed(n, i), y[n + i]);
    }
  }

  /// The safe action's torque and unwind speed at step k.
  double safe_torque(double t, Eigen::VectorXd& u) {
    const ReferencePoint rp = ref.at(t);
    if (s.safe_action == SafeAction::kRampDown) {
      if (!ramping) {
        ramping = true;
        ramp_t0 = t;
        ramp_v0 = rp.v0;
        std::cerr << "r2r line-server: t = " << t << " s: ramping the line down (unwind speed " << ramp_v0
                  << " m/s -> 0 in " << s.ramp_time_s << " s)\n";
      }
      const double v0 = ramp_v0 * std::max(0.0, 1.0 - (t - ramp_t0) / s.ramp_time_s);
      try {
        u = model.equilibrium(rp.T, v0).u;
      } catch (const ConfigError&) {
        u = rp.u_eq;
      }
      return v0;
    }
    u = rp.u_eq;
    return rp.v0;
  }

  void advance(char source, double late) {
    const double t = k * sc.dt;
    ServerLogRow row;
    row.k = k;
    row.t = t;
    row.x = plant.state();
    row.late_s = late;
    double v0;
    if (source == 's' || ramping) {
      v0 = safe_torque(t, u_apply);
      source = 's';
      ++stats.safe_steps;
    } else {
      v0 = ref.at(t).v0;
      u_apply = u_cmd;
      if (source == 'h') ++stats.held_steps;
    }
    row.v0 = v0;
    row.u = u_apply;
    row.source = source;
    row.status = status_word();
    plant.advance(u_apply, v0, sc.dt);
    log.push_back(std::move(row));
    ++k;
    ++stats.steps;
    if (k >= steps) {
      finished = true;
      finished_at = Clock::now();
    }
    publish();
  }

  /// After a request of the controller: a new sequence number commits the command.
  void take_command(Clock::time_point now) {
    const std::uint16_t* h = map->tab_registers;
    if (h[hr::kHeartbeat] != last_hb || !hb_armed) {
      last_hb = h[hr::kHeartbeat];
      last_hb_change = now;
    }
    if (h[hr::kSeq] == last_seq) return;
    last_seq = h[hr::kSeq];
    ++stats.commands;
    if (!hb_armed) {
      hb_armed = true;
      last_hb_change = now;
    }
    const bool stop_asked = (h[hr::kFlags] & cmd::kSafeStop) != 0;
    if (stop_asked) {
      if (!safe_stop) std::cerr << "r2r line-server: step " << k << ": the controller asked for the safe action\n";
      safe_stop = true;
    }
    const long for_step = static_cast<long>(get_u32(h + hr::kForStep));
    bool ok = true;
    Eigen::VectorXd u(n);
    for (int i = 0; i < n; ++i) {
      u[i] = get_f64(h + hr::torque(i));
      if (!std::isfinite(u[i]) || std::abs(u[i]) > s.max_torque) ok = false;
    }
    rejected_last = !ok;
    if (!ok) {
      ++stats.rejected;
      std::cerr << "r2r line-server: step " << k << ": command rejected (torque non-finite or |u| > " << s.max_torque
                << " N m); " << (have_cmd ? "holding the last command" : "applying the safe action") << "\n";
    } else {
      u_cmd = u;
      have_cmd = true;
      cmd_step = for_step;
    }
    if (safe_stop && !stop_asked && ok && s.safe_action == SafeAction::kHold) {
      // A controller (the same or a new one) sends normal commands again.
      safe_stop = false;
      std::cerr << "r2r line-server: step " << k << ": normal commands after the safe stop, applied again\n";
    }
    if (watchdog && ok && !safe_stop && s.safe_action == SafeAction::kHold) {
      watchdog = false;
      std::cerr << "r2r line-server: step " << k << ": heartbeat back, commands applied again\n";
    }
    if (!running && s.mode == ServerMode::kRealtime) {
      running = true;
      t_start = now;
    }
    running = true;
    if (s.mode == ServerMode::kLockstep && for_step == k && !finished) {
      const bool safe = safe_stop || watchdog || !have_cmd;
      advance(safe ? 's' : (ok ? 'c' : 'h'), 0.0);
    }
    publish();
  }

  void check_watchdog(Clock::time_point now) {
    if (!hb_armed || finished) return;
    if (!watchdog && seconds(now - last_hb_change) > s.watchdog_s) {
      watchdog = watchdog_latched = true;
      ++stats.watchdog_trips;
      std::cerr << "r2r line-server: step " << k << ": heartbeat unchanged for " << s.watchdog_s << " s: watchdog trip, "
                << (s.mode == ServerMode::kLockstep ? "plant held (lockstep)"
                                                     : s.safe_action == SafeAction::kHold
                                                           ? "holding the equilibrium torque"
                                                           : "ramping the line down")
                << "\n";
      publish();
    }
  }

  void drop(std::size_t i, const char* why) {
    const int fd = conns[i].fd;
    if (fd == controller_fd) {
      controller_fd = -1;
      std::cerr << "r2r line-server: controller connection closed (" << why << ")\n";
    }
    close(fd);
    conns.erase(conns.begin() + static_cast<std::ptrdiff_t>(i));
    publish();
  }

  /// Accepts what is pending (the listening socket is non-blocking), at most 64 per call.
  void accept_pending(Clock::time_point now) {
    for (int i = 0; i < 64; ++i) {
      sockaddr_in a{};
      socklen_t len = sizeof a;
      const int fd = accept(listen_fd, reinterpret_cast<sockaddr*>(&a), &len);
      if (fd < 0) return;
      if (static_cast<int>(conns.size()) >= s.max_connections) {
        ++stats.refused_connections;
        close(fd);
        continue;
      }
      conns.push_back({fd, now});
    }
  }

  void serve(std::size_t i, Clock::time_point now) {
    const int fd = conns[i].fd;
    std::uint8_t query[MODBUS_TCP_MAX_ADU_LENGTH];
    modbus_set_socket(ctx, fd);
    const int rc = modbus_receive(ctx, query);
    if (rc <= 0) {
      const int e = errno;
      if (rc < 0 && e != ECONNRESET) ++stats.bad_frames;
      drop(i, rc == 0 ? "empty request" : e == ECONNRESET ? "closed by the peer" : modbus_strerror(e));
      return;
    }
    conns[i].last = now;
    if (controller_fd < 0) {
      controller_fd = fd;
      controller_seen = true;
      std::cerr << "r2r line-server: controller connected\n";
      publish();
    }
    if (fd != controller_fd) {
      ++stats.busy_replies;
      ++stats.exceptions_sent;
      if (modbus_reply_exception(ctx, query, MODBUS_EXCEPTION_SLAVE_OR_SERVER_BUSY) < 0) drop(i, "reply failed");
      return;
    }
    const int header = modbus_get_header_length(ctx);
    const int fc = query[header];
    const bool known = fc == 0x01 || fc == 0x02 || fc == 0x03 || fc == 0x04 || fc == 0x05 || fc == 0x06 ||
                       fc == 0x0F || fc == 0x10 || fc == 0x16 || fc == 0x17;
    if (!known) {
      ++stats.exceptions_sent;
      if (modbus_reply_exception(ctx, query, MODBUS_EXCEPTION_ILLEGAL_FUNCTION) < 0) drop(i, "reply failed");
      return;
    }
    if (modbus_reply(ctx, query, rc, map) < 0) {
      drop(i, "reply failed");
      return;
    }
    conns[i].last = Clock::now();
    if (fc == 0x06 || fc == 0x10 || fc == 0x16 || fc == 0x17) take_command(now);
  }

  void run(const std::atomic<bool>& stop) {
    std::cerr << "r2r line-server: scenario " << sc.name << ", N = " << n << ", dt = " << sc.dt << " s, " << steps
              << " steps, " << (s.mode == ServerMode::kLockstep ? "lockstep" : "realtime") << " mode, listening on "
              << s.host << ":" << bound_port << " (Modbus TCP has no authentication: keep it on an isolated network)\n";
    while (!stop.load()) {
      const Clock::time_point now = Clock::now();
      // Realtime: advance at absolute deadlines t_start + (k + 1) dt (never accumulated sleeps).
      if (s.mode == ServerMode::kRealtime && !finished) {
        if (!running && seconds(now - created) > s.start_timeout_s) {
          running = true;
          t_start = now;
          hb_armed = true;
          last_hb_change = now - std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(2 * s.watchdog_s));
          std::cerr << "r2r line-server: no controller after " << s.start_timeout_s << " s: running with the safe action\n";
        }
        check_watchdog(now);
        if (running) {
          const auto deadline = t_start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>((k + 1) * sc.dt));
          if (now >= deadline) {
            const char src = (safe_stop || watchdog || !have_cmd) ? 's' : (cmd_step == k ? 'c' : 'h');
            advance(src, seconds(now - deadline));
            continue;
          }
        }
      } else if (!finished) {
        check_watchdog(now);
      }
      if (finished) {
        if (controller_fd < 0 || seconds(now - finished_at) > s.linger_s) break;
      }
      // Idle connections.
      for (std::size_t i = conns.size(); i-- > 0;)
        if (seconds(now - conns[i].last) > s.idle_timeout_s) {
          ++stats.dropped_idle;
          drop(i, "idle");
        }
      fd_set rd;
      FD_ZERO(&rd);
      FD_SET(listen_fd, &rd);
      int maxfd = listen_fd;
      for (const Conn& c : conns) {
        FD_SET(c.fd, &rd);
        maxfd = std::max(maxfd, c.fd);
      }
      double wait = 0.005;
      if (s.mode == ServerMode::kRealtime && running && !finished) {
        const auto deadline = t_start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>((k + 1) * sc.dt));
        wait = std::clamp(seconds(deadline - Clock::now()), 0.0, 0.005);
      }
      timeval tv{0, static_cast<suseconds_t>(wait * 1e6)};
      const int nr = select(maxfd + 1, &rd, nullptr, nullptr, &tv);
      if (nr <= 0) continue;  // timeout or EINTR (a signal: the loop checks `stop`)
      const Clock::time_point t_io = Clock::now();
      // Snapshot the descriptors: serve() may drop entries.
      std::vector<int> ready;
      for (const Conn& c : conns)
        if (FD_ISSET(c.fd, &rd)) ready.push_back(c.fd);
      for (int fd : ready) {
        auto it = std::find_if(conns.begin(), conns.end(), [fd](const Conn& c) { return c.fd == fd; });
        if (it != conns.end()) serve(static_cast<std::size_t>(it - conns.begin()), t_io);
      }
      if (FD_ISSET(listen_fd, &rd)) accept_pending(t_io);
    }
  }
};

LineServer::LineServer(const Scenario& sc, ServerSettings settings) : impl_(new Impl(sc, std::move(settings))) {}
LineServer::~LineServer() { delete impl_; }
int LineServer::port() const { return impl_->bound_port; }
void LineServer::run(const std::atomic<bool>& stop) { impl_->run(stop); }
const std::vector<ServerLogRow>& LineServer::log() const { return impl_->log; }
const ServerStats& LineServer::stats() const { return impl_->stats; }

std::string LineServer::log_csv() const {
  const int n = impl_->n;
  std::string s = "k,t,v0";
  for (const char* p : {"T", "v", "u"})
    for (int i = 1; i <= n; ++i) s += std::string(",") + p + std::to_string(i);
  s += ",source,status,late_s\n";
  for (const ServerLogRow& r : impl_->log) {
    s += std::to_string(r.k);
    s += ',';
    append_number(s, r.t);
    s += ',';
    append_number(s, r.v0);
    for (int i = 0; i < 2 * n; ++i) {
      s += ',';
      append_number(s, r.x[i]);
    }
    for (int i = 0; i < n; ++i) {
      s += ',';
      append_number(s, r.u[i]);
    }
    s += r.source == 'c' ? ",controller," : r.source == 'h' ? ",held," : ",safe,";
    s += std::to_string(r.status);
    s += ',';
    append_number(s, r.late_s);
    s += '\n';
  }
  return s;
}

}  // namespace r2r::fieldbus
