// r2r control: a controller as a service against a Modbus TCP line (docs/fieldbus.md).
#include <filesystem>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

#include "cli_checks.hpp"
#include "r2r/io/controllers.hpp"
#include "commands.hpp"
#include "common_flags.hpp"
#include "stop_signal.hpp"
#include "summary.hpp"
#include "supervisor_flags.hpp"
#include "r2r/error.hpp"
#include "r2r/fieldbus/control_service.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/output_file.hpp"
#include "r2r/io/scenario_file.hpp"

namespace r2r::app {

void parse_host_port(const std::string& s, std::string& host, int& port, const char* flag);  // cmd_line_server.cpp

void register_control(CLI::App& app) {
  struct Opts {
    std::string scenario, controller = "mppi", connect = "127.0.0.1:1502", out, deadline = "auto";
    std::optional<std::uint64_t> seed;
    fieldbus::ControlSettings s;
    SupervisorFlags sup;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "control",
      "A controller as a service against a Modbus TCP line (`r2r line-server` or a PLC/drive gateway\n"
      "with the register map of docs/fieldbus.md): read -> validate -> update (under a deadline) ->\n"
      "supervise -> write, every period. Writes `r2r run`'s CSV plus fallback and communication columns.");
  cli::add_scenario_flag(sub, o->scenario, "Scenario file (TOML): the controller's model and set-points");
  sub->add_option("-c,--controller", o->controller, "Controller, as `r2r run -c`: mppi, lmpc, lmpc-l1, pi (+kf, +drive, +effects, +startup; not +oracle)")
      ->capture_default_str();
  sub->add_option("--connect", o->connect, "HOST:PORT of the line")->capture_default_str();
  cli::add_out_flag(sub, o->out, "Output CSV path");
  sub->add_option("--duration", o->s.duration, "Stop after this much plant time [s] (0: when the line's run ends)")
      ->check(cli::finite_number(false));
  cli::add_seed_flag(sub, o->seed, "Controller seed (MPPI sampling; overrides simulation.seed)");
  sub->add_option("--budget", o->s.budget_fraction, "The controller's deadline as a fraction of dt")
      ->check(cli::finite_number(true))->capture_default_str();
  sub->add_option("--deadline", o->deadline, "auto (enforce in realtime, measure in lockstep), enforce or measure")
      ->check(CLI::IsMember({"auto", "enforce", "measure"}))->capture_default_str();
  sub->add_option("--response-timeout", o->s.response_timeout_s, "Modbus response timeout [s] (0: max(20 ms, 2 dt))")
      ->check(cli::finite_number(false));
  sub->add_option("--connect-timeout", o->s.connect_timeout_s, "Keep trying the first connection this long [s]")
      ->check(cli::finite_number(true))->capture_default_str();
  sub->add_option("--reconnect-timeout", o->s.reconnect_timeout_s, "Keep trying a lost connection this long [s]")
      ->check(cli::finite_number(true))->capture_default_str();
  sub->add_flag("--rt", o->s.realtime_niceties, "Try mlockall and SCHED_FIFO (a note says when not permitted)");
  sub->add_option("--cpu", o->s.cpu, "With --rt: pin to this CPU")->check(cli::integer_in(0, 4095));
  add_supervisor_flags(sub, o->sup);
  sub->callback([o] {
    parse_host_port(o->connect, o->s.host, o->s.port, "--connect");
    if (o->s.port == 0) throw ConfigError("--connect: the port must be in 1..65535");
    o->s.deadline = o->deadline == "enforce"   ? fieldbus::DeadlinePolicy::kEnforce
                    : o->deadline == "measure" ? fieldbus::DeadlinePolicy::kMeasure
                                               : fieldbus::DeadlinePolicy::kAuto;
    o->s.supervisor = supervisor_settings(o->sup);
    io::check_output_path(o->out, {o->scenario}, "--out");
    io::ScenarioFile f = io::load_scenario(o->scenario);
    if (o->seed) f = io::with_run_seed(std::move(f), *o->seed);
    o->s.supervisor.validate(f.scenario.line.n());
    if (io::parse_controller_kind(o->controller).oracle)
      throw ConfigError("--controller = '" + o->controller +
                        "': '+oracle' reads the simulated plant's true hidden states, which a line over the "
                        "fieldbus does not have (use it with r2r run, wins or study)");
    auto ctrl = io::make_controller(o->controller, f);
    install_stop_handlers();
    const fieldbus::ControlResult r = fieldbus::run_control(f.scenario, *ctrl, o->s, stop_flag());
    // The runs before a restart of the line go beside --out: <stem>.before-restart-<i><ext>.
    for (std::size_t i = 0; i < r.before_restart.size(); ++i) {
      const std::filesystem::path out(o->out);
      const std::string path = (out.parent_path() / (out.stem().string() + ".before-restart-" + std::to_string(i + 1) +
                                                     out.extension().string())).string();
      io::write_output_file(path, fieldbus::control_csv(r.before_restart[i].tr, r.before_restart[i].cycles),
                            {o->scenario, o->out}, "--out (run before a restart of the line)");
      std::cout << "wrote " << path << " (" << r.before_restart[i].tr.steps() << " rows, the run before restart " << i + 1 << ")\n";
    }
    io::write_output_file(o->out, fieldbus::control_csv(r), {o->scenario}, "--out");
    if (r.tr.steps() > 0) print_summary(std::cout, f.scenario, r.tr, ctrl->name());
    const fieldbus::JitterStats j = fieldbus::period_jitter(r, f.scenario.dt);
    std::cout << "line mode " << r.mode << "; " << r.tr.steps() << " periods, " << r.deadline_misses << " deadline misses, "
              << r.fallbacks << " fallbacks, " << r.skipped_steps << " skipped steps, " << r.late_reads << " late reads, "
              << r.stale_events << " stale events, " << r.reconnects << " reconnects, " << r.events.size()
              << " supervisor events\n";
    if (r.mode == "realtime" && j.samples > 0)
      std::cout << "period jitter |cycle - dt|: median " << j.median * 1e3 << " ms, p99 " << j.p99 * 1e3 << " ms, max "
                << j.max * 1e3 << " ms over " << j.samples << " periods\n";
    std::cout << "wrote " << o->out << " (" << r.tr.steps() << " rows)\n";
    if (r.gave_up) throw std::runtime_error("the line's connection was lost and could not be re-established");
  });
}

}  // namespace r2r::app
