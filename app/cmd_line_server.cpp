// r2r line-server: the plant of a scenario behind a Modbus TCP server (docs/fieldbus.md).
#include <iostream>
#include <memory>
#include <string>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "common_flags.hpp"
#include "stop_signal.hpp"
#include "r2r/error.hpp"
#include "r2r/fieldbus/line_server.hpp"
#include "r2r/io/output_file.hpp"
#include "r2r/io/scenario_file.hpp"

namespace r2r::app {

namespace {
/// "HOST:PORT" -> host, port (ConfigError naming the flag and rule).
void parse_endpoint(const std::string& s, std::string& host, int& port, const char* flag) {
  const auto c = s.rfind(':');
  if (c == std::string::npos || c == 0 || c + 1 == s.size())
    throw ConfigError(std::string(flag) + " = " + check::quote(s, 60) + ": must be HOST:PORT (e.g. 127.0.0.1:1502)");
  host = s.substr(0, c);
  const std::string p = s.substr(c + 1);
  long v = -1;
  const auto r = std::from_chars(p.data(), p.data() + p.size(), v);
  if (r.ec != std::errc() || r.ptr != p.data() + p.size() || v < 0 || v > 65535)
    throw ConfigError(std::string(flag) + " = " + check::quote(s, 60) + ": the port must be an integer in 0..65535");
  port = static_cast<int>(v);
}
}  // namespace

void parse_host_port(const std::string& s, std::string& host, int& port, const char* flag) {
  parse_endpoint(s, host, port, flag);
}

void register_line_server(CLI::App& app) {
  struct Opts {
    std::string scenario, listen = "127.0.0.1:1502", mode = "realtime", safe = "hold";
    std::string port_file, log;
    cli::PlantFlags plant;  // --seed, --noise
    std::optional<double> duration;
    fieldbus::ServerSettings s;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "line-server",
      "The plant of a scenario behind a Modbus TCP server (register map: docs/fieldbus.md). realtime\n"
      "advances one period per dt of wall time; lockstep one period per command. Serves one controller\n"
      "at a time; a heartbeat watchdog applies the safe action. Binds to loopback unless told otherwise.");
  cli::add_scenario_flag(sub, o->scenario);
  sub->add_option("--listen", o->listen, "HOST:PORT to listen on (port 0: the OS picks one, printed)")->capture_default_str();
  sub->add_option("--mode", o->mode, "realtime or lockstep")->check(CLI::IsMember({"realtime", "lockstep"}))->capture_default_str();
  o->plant.add(sub, "Plant noise seed (overrides simulation.seed; give `r2r control` the same)");
  sub->add_option("--duration", o->duration, "Run length [s] (default: simulation.duration)")->check(cli::finite_number(true));
  sub->add_option("--watchdog", o->s.watchdog_s, "Heartbeat timeout [s] before the safe action")
      ->check(cli::finite_number(true))->capture_default_str();
  sub->add_option("--safe-action", o->safe, "hold (equilibrium torque of the set-points) or ramp-down")
      ->check(CLI::IsMember({"hold", "ramp-down"}))->capture_default_str();
  sub->add_option("--ramp-time", o->s.ramp_time_s, "Ramp-down time [s]")->check(cli::finite_number(true))->capture_default_str();
  sub->add_option("--idle-timeout", o->s.idle_timeout_s, "Drop a silent connection after this [s]")
      ->check(cli::finite_number(true))->capture_default_str();
  sub->add_option("--linger", o->s.linger_s, "After the last step, wait this long for the controller to leave [s]")
      ->check(cli::finite_number(false))->capture_default_str();
  sub->add_option("--max-torque", o->s.max_torque, "Reject commands with |u| above this [N m]")
      ->check(cli::finite_number(true))->capture_default_str();
  sub->add_option("--start-timeout", o->s.start_timeout_s, "realtime: run with the safe action if no controller within [s]")
      ->check(cli::finite_number(true))->capture_default_str();
  sub->add_option("--port-file", o->port_file, "Write the bound port to this file (tests: --listen 127.0.0.1:0)");
  sub->add_option("--log", o->log, "Write the plant's log (state, applied torque, source, status) as CSV");
  sub->callback([o] {
    parse_endpoint(o->listen, o->s.host, o->s.port, "--listen");
    o->s.mode = o->mode == "lockstep" ? fieldbus::ServerMode::kLockstep : fieldbus::ServerMode::kRealtime;
    o->s.safe_action = o->safe == "ramp-down" ? fieldbus::SafeAction::kRampDown : fieldbus::SafeAction::kHold;
    if (!o->log.empty()) io::check_output_path(o->log, {o->scenario}, "--log");
    if (!o->port_file.empty()) io::check_output_path(o->port_file, {o->scenario}, "--port-file");
    io::ScenarioFile f = io::load_scenario(o->scenario);
    o->plant.apply(f.scenario);
    if (o->duration) f.scenario.duration = *o->duration;
    install_stop_handlers();
    fieldbus::LineServer server(f.scenario, o->s);
    std::cout << "r2r line-server: listening on " << o->s.host << ":" << server.port() << std::endl;
    if (!o->port_file.empty())
      io::write_output_file(o->port_file, std::to_string(server.port()) + "\n", {o->scenario}, "--port-file");
    server.run(stop_flag());
    const fieldbus::ServerStats& st = server.stats();
    std::cout << "r2r line-server: " << st.steps << " steps, " << st.commands << " commands, " << st.rejected
              << " rejected, " << st.held_steps << " held, " << st.safe_steps << " safe-action steps, "
              << st.watchdog_trips << " watchdog trips, " << st.busy_replies << " busy replies, " << st.refused_connections
              << " refused connections, " << st.dropped_idle << " idle drops, " << st.bad_frames << " bad frames"
              << std::endl;
    if (!o->log.empty()) {
      io::write_output_file(o->log, server.log_csv(), {o->scenario}, "--log");
      std::cout << "wrote " << o->log << " (" << server.log().size() << " rows)\n";
    }
  });
}

}  // namespace r2r::app
