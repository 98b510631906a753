// The controller as a service (include/r2r/fieldbus/control_service.hpp, docs/fieldbus.md).
#include "r2r/fieldbus/control_service.hpp"

#include <modbus.h>
#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>

#include "r2r/error.hpp"
#include "r2r/estimator.hpp"
#include "r2r/fieldbus/register_map.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/pi.hpp"
#include "append_number.hpp"
#include "util/clock.hpp"

namespace r2r::fieldbus {

using util::Clock;
using util::seconds;

void ControlSettings::validate() const {
  if (port < 1 || port > 65535) check::fail("--connect port", port, "must be in 1..65535");
  check::non_negative("--duration", duration);
  if (!(budget_fraction > 0.0 && budget_fraction <= 1.0))
    check::fail("--budget", budget_fraction, "must be in (0, 1] (a fraction of dt)");
  check::non_negative("--response-timeout", response_timeout_s);
  check::positive("--connect-timeout", connect_timeout_s);
  check::positive("--reconnect-timeout", reconnect_timeout_s);
  check::non_negative("--stale-timeout", stale_timeout_s);
  check::positive("--poll-interval", poll_interval_s);
}

namespace {

Clock::duration dur(double s) { return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s)); }

/// The controller's plan (absolute torques, rows = periods from the step it was computed at) and
/// which row it emitted; empty for controllers without one (PI: the fallback is its own output).
void capture_plan(const Controller& c, Eigen::MatrixXd& plan, int& emitted) {
  const Controller* p = &c;
  if (const auto* e = dynamic_cast<const EstimatingController*>(p)) p = &e->inner();
  if (const auto* m = dynamic_cast<const MppiController*>(p)) {
    plan = m->last_diagnostics().controls;
    emitted = m->settings().input_delay ? 1 : 0;
  } else if (const auto* l = dynamic_cast<const LmpcController*>(p)) {
    plan = l->diagnostics().plan;
    emitted = l->settings().input_delay ? 1 : 0;
  } else {
    plan.resize(0, 0);
    emitted = 0;
  }
}

/// Runs controller.step() on a worker thread so that the loop can stop waiting at the budget.
class DeadlineRunner {
 public:
  DeadlineRunner(Controller& c, int n, int h) : c_(c), n_(n) {
    x_ = Eigen::VectorXd::Zero(2 * n);
    window_.resize(static_cast<std::size_t>(h));
    u_ = Eigen::VectorXd::Zero(n);
    worker_ = std::thread([this] { loop(); });
  }
  ~DeadlineRunner() {
    {
      std::lock_guard<std::mutex> g(m_);
      quit_ = true;
    }
    cv_.notify_all();
    worker_.join();
  }
  bool busy() {
    std::lock_guard<std::mutex> g(m_);
    return job_ || running_;
  }
  /// Waits until no step is pending or running (bounded by one controller step).
  void finish() {
    std::unique_lock<std::mutex> l(m_);
    cv_.wait(l, [this] { return !job_ && !running_; });
  }
  /// Starts a step (the worker must be idle). The input is copied.
  void start(long k, double t, const Eigen::VectorXd& x, std::span<const ReferencePoint> ref, double radius) {
    std::lock_guard<std::mutex> g(m_);
    k_job_ = k;
    x_ = x;
    for (std::size_t i = 0; i < window_.size(); ++i) window_[i] = ref[i];
    in_.t = t;
    in_.x = &x_;
    in_.reference = std::span<const ReferencePoint>(window_.data(), window_.size());
    in_.rewind_radius = radius;
    job_ = true;
    done_ = false;
    cv_.notify_all();
  }
  /// Waits until the step is done or `until`; true when done (u, status, compute time filled).
  bool wait(Clock::time_point until, bool forever) {
    std::unique_lock<std::mutex> l(m_);
    if (forever)
      cv_.wait(l, [this] { return done_; });
    else
      cv_.wait_until(l, until, [this] { return done_; });
    return done_;
  }
  /// Result of the last finished step (call when done).
  const Eigen::VectorXd& u() const { return u_; }
  ControlStatus status() const { return status_; }
  double compute_s() const { return compute_s_; }
  /// The fallback torque for step k from the newest finished plan; false when none.
  bool fallback(long k, Eigen::VectorXd& u) {
    std::lock_guard<std::mutex> g(m_);
    if (k_plan_ < 0) return false;
    if (plan_.rows() == 0) {
      u = u_last_;  // no plan (PI): its own last output
      return true;
    }
    const long row = std::min<long>(emitted_ + (k - k_plan_), plan_.rows() - 1);
    u = plan_.row(std::max<long>(row, 0)).transpose();
    return true;
  }

 private:
  void loop() {
    std::unique_lock<std::mutex> l(m_);
    for (;;) {
      cv_.wait(l, [this] { return quit_ || job_; });
      if (quit_) return;
      job_ = false;
      running_ = true;
      const long k = k_job_;
      l.unlock();
      const auto t0 = Clock::now();
      const ControlOutput& out = c_.step(in_);
      const double took = seconds(Clock::now() - t0);
      capture_plan(c_, plan_tmp_, emitted_tmp_);
      l.lock();
      running_ = false;
      u_ = out.u;
      u_last_ = out.u;
      status_ = out.status;
      compute_s_ = took;
      plan_.swap(plan_tmp_);
      emitted_ = emitted_tmp_;
      k_plan_ = k;
      done_ = true;
      cv_.notify_all();
    }
  }
  Controller& c_;
  int n_;
  std::thread worker_;
  std::mutex m_;
  std::condition_variable cv_;
  bool quit_ = false, job_ = false, running_ = false, done_ = false;
  long k_job_ = 0, k_plan_ = -1;
  Eigen::VectorXd x_, u_, u_last_;
  std::vector<ReferencePoint> window_;
  ControlInput in_;
  ControlStatus status_ = ControlStatus::kOk;
  double compute_s_ = 0.0;
  Eigen::MatrixXd plan_, plan_tmp_;
  int emitted_ = 0, emitted_tmp_ = 0;
};

/// The Modbus connection with reconnects (bounded backoff).
class Link {
 public:
  Link(const ControlSettings& s, double dt) : s_(s) {
    resp_ = s.response_timeout_s > 0 ? s.response_timeout_s : std::max(0.02, 2.0 * dt);
  }
  ~Link() { close(); }
  void close() {
    if (ctx_) {
      modbus_close(ctx_);
      modbus_free(ctx_);
      ctx_ = nullptr;
    }
  }
  bool connected() const { return ctx_ != nullptr; }
  /// Tries to connect for up to `timeout` s with backoff 10 ms .. 500 ms; false when it could not.
  bool connect(double timeout, const std::atomic<bool>& stop, std::string& err) {
    const auto t_end = Clock::now() + dur(timeout);
    double backoff = 0.01;
    for (;;) {
      close();
      ctx_ = modbus_new_tcp(s_.host.c_str(), s_.port);
      if (!ctx_) {
        err = modbus_strerror(errno);
        return false;
      }
      const auto us = static_cast<std::uint32_t>(resp_ * 1e6);
      modbus_set_response_timeout(ctx_, us / 1000000, us % 1000000);
      modbus_set_byte_timeout(ctx_, us / 1000000, us % 1000000);
      modbus_set_slave(ctx_, 1);
      if (modbus_connect(ctx_) == 0) return true;
      err = modbus_strerror(errno);
      close();
      if (stop.load() || Clock::now() + dur(backoff) > t_end) return false;
      std::this_thread::sleep_for(dur(backoff));
      backoff = std::min(0.5, backoff * 2);
    }
  }
  /// Reads input registers [addr, addr + count) in requests of at most 125.
  bool read_input(int addr, int count, std::uint16_t* dst) {
    while (count > 0) {
      const int c = std::min(count, 125);
      if (modbus_read_input_registers(ctx_, addr, c, dst) != c) return false;
      addr += c;
      dst += c;
      count -= c;
    }
    return true;
  }
  bool write(int addr, int count, const std::uint16_t* src) {
    // Torques first, the header (heartbeat, sequence: the commit) last, when it does not fit one request.
    if (count <= 123) return modbus_write_registers(ctx_, addr, count, src) == count;
    for (int a = hr::kTorque; a < addr + count; a += 123) {
      const int c = std::min(123, addr + count - a);
      if (modbus_write_registers(ctx_, a, c, src + (a - addr)) != c) return false;
    }
    return modbus_write_registers(ctx_, addr, hr::kTorque, src) == hr::kTorque;
  }
  double response_timeout() const { return resp_; }

 private:
  const ControlSettings& s_;
  modbus_t* ctx_ = nullptr;
  double resp_ = 0.02;
};

std::string realtime_niceties(int cpu) {
  std::string note;
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0)
    note += "mlockall: on";
  else
    note += std::string("mlockall: not permitted (") + std::strerror(errno) + ")";
  sched_param sp{};
  sp.sched_priority = 50;
  if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0)
    note += "; SCHED_FIFO priority 50: on";
  else
    note += std::string("; SCHED_FIFO: not permitted (") + std::strerror(errno) +
            "; needs CAP_SYS_NICE or an rtprio limit), normal scheduling";
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (sched_setaffinity(0, sizeof set, &set) == 0)
      note += "; pinned to CPU " + std::to_string(cpu);
    else
      note += "; CPU pinning to " + std::to_string(cpu) + " failed (" + std::strerror(errno) + ")";
  }
  return note;
}

}  // namespace

ControlResult run_control(const Scenario& sc, Controller& controller, const ControlSettings& s,
                          const std::atomic<bool>& stop) {
  sc.validate();
  s.validate();
  const int n = sc.line.n();
  if (const int cn = controller.n(); cn >= 1 && cn != n)  // as run_closed_loop: built for another line
    throw ConfigError("controller: has N = " + std::to_string(cn) + " rollers, the scenario has N = " + std::to_string(n));
  const LineModel model(sc.line);
  const Reference ref = sc.reference();
  const double dt = sc.dt;
  ControlResult res;
  if (s.realtime_niceties) res.niceties_note = realtime_niceties(s.cpu);

  Link link(s, dt);
  std::string err;
  if (!link.connect(s.connect_timeout_s, stop, err))
    throw ConfigError("--connect " + s.host + ":" + std::to_string(s.port) + ": cannot connect within " +
                      check::fmt(s.connect_timeout_s) + " s (" + err + ")");
  // The line must be the scenario's.
  std::vector<std::uint16_t> in(static_cast<std::size_t>(ir::count(n)));
  {
    std::uint16_t head[ir::kData];
    if (!link.read_input(0, ir::kData, head))
      throw ConfigError("--connect: the server does not answer the register map (" +
                        std::string(modbus_strerror(errno)) + ")");
    if (head[ir::kMagic] != kMagic || head[ir::kVersion] != kMapVersion)
      throw ConfigError("--connect: the server is not an r2r line (magic/version registers " +
                        std::to_string(head[ir::kMagic]) + "/" + std::to_string(head[ir::kVersion]) + ")");
    if (head[ir::kN] != n)
      throw ConfigError("--connect: the line has N = " + std::to_string(head[ir::kN]) + " spans, the scenario " +
                        std::to_string(n));
    if (get_f64(head + ir::kDt) != dt)
      throw ConfigError("--connect: the line's dt = " + check::fmt(get_f64(head + ir::kDt)) +
                        " s differs from the scenario's simulation.dt = " + check::fmt(dt));
    res.mode = head[ir::kMode] == 1 ? "lockstep" : "realtime";
  }
  const bool lockstep = res.mode == "lockstep";
  const bool enforce = s.deadline == DeadlinePolicy::kEnforce || (s.deadline == DeadlinePolicy::kAuto && !lockstep);
  const double budget = s.budget_fraction * dt;
  const double stale_timeout = s.stale_timeout_s > 0 ? s.stale_timeout_s : 3.0 * dt;
  const long max_steps = s.duration > 0 ? std::lround(s.duration / dt) : sc.steps();

  // Reference points for every step plus the horizon (as run_closed_loop).
  const int h = std::max(1, controller.horizon());
  const long steps = sc.steps();
  std::vector<ReferencePoint> all(static_cast<std::size_t>(steps + h));
  for (long k = 0; k < steps + h; ++k) all[static_cast<std::size_t>(k)] = ref.at(static_cast<double>(k) * dt);
  std::vector<ReferencePoint> window(static_cast<std::size_t>(h), all.front());

  controller.reset();
  std::unique_ptr<Controller> pi;
  if (s.supervisor.on_trip == TripAction::kPi) pi = std::make_unique<PiController>(model, dt);
  Supervisor sup(model, dt, s.supervisor, std::move(pi));
  sup.reset(all.front().u_eq);
  DeadlineRunner runner(controller, n, h);

  Trajectory& tr = res.tr;
  tr.n = n;
  std::vector<Eigen::VectorXd> xs, us, xrefs;
  const std::size_t cap = static_cast<std::size_t>(std::min<long>(max_steps, 10'000'000));
  xs.reserve(cap);
  us.reserve(cap);
  xrefs.reserve(cap);
  res.cycles.reserve(cap);

  std::vector<std::uint16_t> cmd(static_cast<std::size_t>(hr::count(n)), 0);
  std::uint16_t seq = 0, hb = 0;
  long last_k = -1;
  Clock::time_point last_new{}, waiting_since = Clock::now();
  bool have_last_new = false;
  std::string pending_comm = "ok";
  Eigen::VectorXd x(2 * n), u_fb(n), u_send(n);
  auto log = [&](const std::string& m) {
    if (s.verbose) std::cerr << "r2r control: " << m << "\n";
  };
  if (!res.niceties_note.empty()) log("real-time: " + res.niceties_note);

  // The accumulated rows into tr's matrices.
  auto finalize = [&] {
    const int rows = static_cast<int>(xs.size());
    tr.x.resize(rows, 2 * n);
    tr.u.resize(rows, n);
    tr.x_ref.resize(rows, 2 * n);
    for (int r = 0; r < rows; ++r) {
      tr.x.row(r) = xs[static_cast<std::size_t>(r)].transpose();
      tr.u.row(r) = us[static_cast<std::size_t>(r)].transpose();
      tr.x_ref.row(r) = xrefs[static_cast<std::size_t>(r)].transpose();
    }
  };
  auto reconnect = [&](const char* what) -> bool {
    log(std::string("connection lost (") + what + ": " + modbus_strerror(errno) + ") at step " + std::to_string(last_k) +
        "; reconnecting (up to " + check::fmt(s.reconnect_timeout_s) + " s)");
    std::string e;
    if (!link.connect(s.reconnect_timeout_s, stop, e)) {
      log("could not reconnect: " + e + "; giving up");
      res.gave_up = true;
      return false;
    }
    ++res.reconnects;
    pending_comm = "reconnected";
    log("reconnected");
    return true;
  };
  auto send = [&](long k, const Eigen::VectorXd& u, std::uint16_t flags) -> bool {
    ++hb;
    if (++seq == 0) seq = 1;
    cmd[hr::kHeartbeat] = hb;
    cmd[hr::kSeq] = seq;
    put_u32(cmd.data() + hr::kForStep, static_cast<std::uint32_t>(std::max<long>(k, 0)));
    cmd[hr::kFlags] = flags;
    for (int i = 0; i < n; ++i) put_f64(cmd.data() + hr::torque(i), u[i]);
    return link.write(0, hr::count(n), cmd.data());
  };

  while (!stop.load()) {
    const auto t_read0 = Clock::now();
    if (!link.connected() || !link.read_input(0, ir::count(n), in.data())) {
      if (stop.load() || !reconnect("read")) break;
      continue;
    }
    const auto t_read1 = Clock::now();
    const std::uint16_t st = in[ir::kStatus];
    const long k = static_cast<long>(get_u32(in.data() + ir::kStep));
    if (st & status::kFinished) {
      res.server_finished = true;
      log("the line's run is finished at step " + std::to_string(k));
      break;
    }
    if (k == last_k) {  // no new measurement yet
      if (lockstep) {
        // Our command was lost (a reconnect): send it again with a new sequence number.
        if (!send(k, u_send, 0) && !reconnect("write")) break;
        continue;
      }
      if (seconds(t_read1 - waiting_since) > stale_timeout) {
        ++res.stale_events;
        log("measurement stale: step " + std::to_string(k) + " unchanged for " + check::fmt(stale_timeout) + " s");
        waiting_since = t_read1;
        pending_comm = "stale";
      }
      std::this_thread::sleep_for(dur(s.poll_interval_s));
      continue;
    }
    if (k < last_k) {
      log("the line restarted (step " + std::to_string(last_k) + " -> " + std::to_string(k) + "): controller reset");
      runner.finish();  // a late step still running must not race the reset
      controller.reset();
      pending_comm = "restarted";
      // A new run: the rows so far become a segment of their own (t starts again at k dt).
      finalize();
      res.before_restart.push_back({std::move(tr), std::move(res.cycles)});
      tr = Trajectory();
      tr.n = n;
      res.cycles.clear();
      xs.clear();
      us.clear();
      xrefs.clear();
      have_last_new = false;
    } else if (last_k >= 0 && k > last_k + 1) {
      res.skipped_steps += k - last_k - 1;
      if (pending_comm == "ok") pending_comm = "skipped";
    }
    if (k >= max_steps) {
      res.stopped = true;
      break;
    }
    CycleRecord rec;
    rec.read_s = seconds(t_read1 - t_read0);
    if (have_last_new) rec.cycle_s = seconds(t_read1 - last_new);
    last_new = t_read1;
    have_last_new = true;
    waiting_since = t_read1;
    if (!lockstep && rec.read_s > budget) {
      ++res.late_reads;
      if (pending_comm == "ok") pending_comm = "late";
    }
    // Validate.
    const auto t_val0 = Clock::now();
    for (int i = 0; i < n; ++i) {
      x[i] = get_f64(in.data() + ir::tension(i));
      x[n + i] = get_f64(in.data() + ir::speed(n, i));
    }
    const double radius = get_f64(in.data() + ir::kRadius);
    const bool valid = state_is_valid(model, x) && std::isfinite(radius) && radius >= 0.0;
    const double t = static_cast<double>(k) * dt;
    const long kk = std::min<long>(k, steps - 1);
    for (int i = 0; i < h; ++i) {
      const long src = std::min<long>(sc.preview ? kk + i : kk, steps + h - 1);
      ReferencePoint& dst = window[static_cast<std::size_t>(i)];
      dst = all[static_cast<std::size_t>(src)];
      dst.t = static_cast<double>(k + i) * dt;
    }
    ControlInput cin;
    cin.t = t;
    cin.x = &x;
    cin.reference = window;
    cin.rewind_radius = std::isfinite(radius) ? radius : 0.0;
    const auto t_val1 = Clock::now();
    rec.validate_s = seconds(t_val1 - t_val0);
    // Update: the controller under its deadline (invalid measurements never reach it).
    bool missed = false, fresh = false;
    ControlStatus cstatus = ControlStatus::kInvalidState;
    double compute = 0.0;
    if (valid && !runner.busy()) {
      runner.start(k, t, x, window, cin.rewind_radius);
      fresh = runner.wait(t_read1 + dur(budget), !enforce);
      if (fresh) {
        cstatus = runner.status();
        compute = runner.compute_s();
        if (compute > budget) {
          // Measured only (lockstep): the late result is used, the miss counted.
          ++res.deadline_misses;
          rec.deadline_miss = true;
        }
      } else {
        missed = true;
      }
    } else if (valid) {
      missed = true;  // still busy with an earlier, late step
    }
    if (missed) {
      ++res.deadline_misses;
      rec.deadline_miss = true;
      cstatus = ControlStatus::kOk;
      compute = budget;
    }
    const bool have_fb = missed && runner.fallback(k, u_fb);
    if (missed) {
      ++res.fallbacks;
      rec.fallback = true;
    }
    u_send = sup.filter(k, cin, fresh ? runner.u() : u_fb, missed, have_fb ? &u_fb : nullptr);
    rec.supervisor = sup.flags();
    const auto t_upd1 = Clock::now();
    rec.update_s = seconds(t_upd1 - t_val1);
    // Write.
    if (!send(k, u_send, 0)) {
      if (stop.load() || !reconnect("write")) break;
    }
    rec.write_s = seconds(Clock::now() - t_upd1);
    rec.comm = pending_comm;
    pending_comm = "ok";
    // Record the row (r2r run's schema: the state is what the line reported).
    tr.t.push_back(t);
    tr.v0.push_back(all[static_cast<std::size_t>(kk)].v0);
    xs.push_back(x);
    us.push_back(u_send);
    xrefs.push_back(all[static_cast<std::size_t>(kk)].x());
    tr.compute_time_s.push_back(compute);
    tr.status.push_back(cstatus);
    res.cycles.push_back(std::move(rec));
    last_k = k;
  }
  if (stop.load()) res.stopped = true;
  // Leaving: the safe command (the server's safe action), unless the line has finished.
  if (!res.server_finished && link.connected()) {
    const long k = std::max<long>(last_k, 0);
    const Eigen::VectorXd u_safe = sup.safe_torque(all[static_cast<std::size_t>(std::min<long>(k, steps - 1))]);
    if (send(k, u_safe, cmd::kSafeStop))
      log("sent the safe command (equilibrium torque, safe-stop flag) at step " + std::to_string(k));
    else
      log("could not send the safe command (the line's watchdog takes over)");
  }
  link.close();
  finalize();
  res.events = sup.events();
  for (const SupervisorEvent& e : res.events)
    if (e.flag != supervisor_flag::kDeadlineMiss && e.flag != supervisor_flag::kInvalidMeasurement)
      log("supervisor: step " + std::to_string(e.step) + ": " + e.cause);
  if (sup.count(supervisor_flag::kInvalidMeasurement) > 0)
    log("supervisor: " + std::to_string(sup.count(supervisor_flag::kInvalidMeasurement)) +
        " invalid measurements rejected (torque held)");
  return res;
}

std::string control_csv(const ControlResult& r) { return control_csv(r.tr, r.cycles); }

std::string control_csv(const Trajectory& tr, const std::vector<CycleRecord>& cycles) {
  io::CsvOptions opt;
  opt.closed_loop_columns = true;
  const std::string base = io::trajectory_csv(tr, opt);
  std::string out;
  out.reserve(base.size() + cycles.size() * 96);
  std::size_t pos = 0, row = 0;
  bool header = true;
  while (pos < base.size()) {
    std::size_t end = base.find('\n', pos);
    if (end == std::string::npos) end = base.size();
    out.append(base, pos, end - pos);
    if (header) {
      out += ",supervisor,fallback,deadline_miss,comm,read_s,validate_s,update_s,write_s,cycle_s";
      header = false;
    } else if (row < cycles.size()) {
      const CycleRecord& c = cycles[row++];
      out += ',';
      out += supervisor_flags_text(c.supervisor);
      out += c.fallback ? ",1" : ",0";
      out += c.deadline_miss ? ",1," : ",0,";
      out += c.comm;
      for (double v : {c.read_s, c.validate_s, c.update_s, c.write_s, c.cycle_s}) {
        out += ',';
        append_number(out, v);
      }
    }
    out += '\n';
    pos = end + 1;
  }
  return out;
}

JitterStats period_jitter(const ControlResult& r, double dt) {
  std::vector<double> j;
  for (std::size_t i = 1; i < r.cycles.size(); ++i)
    if (r.cycles[i].cycle_s > 0) j.push_back(std::abs(r.cycles[i].cycle_s - dt));
  JitterStats s;
  s.samples = static_cast<long>(j.size());
  if (j.empty()) return s;
  std::sort(j.begin(), j.end());
  s.median = j[j.size() / 2];
  s.p99 = j[std::min(j.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(j.size())))];
  s.max = j.back();
  return s;
}

}  // namespace r2r::fieldbus
