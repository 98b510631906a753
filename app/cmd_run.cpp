// r2r run: closed-loop simulation of a scenario with a controller.
#include <iostream>
#include <memory>
#include <string>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "r2r/io/limits.hpp"
#include "r2r/io/output_file.hpp"
#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/lmpc.hpp"
#include "summary.hpp"
#ifdef R2R_HAVE_NMPC
#include "r2r/nmpc.hpp"
#endif

namespace r2r::app {

namespace {
/// The controller of `kind`; "nmpc" (Ipopt, offline quality bound) takes the LMPC's settings
/// (same Q, R, torque bounds and horizon) and exists only when Ipopt was found at build time.
std::unique_ptr<Controller> build_controller(const std::string& kind, const io::ScenarioFile& f,
                                             const io::ControllerOverrides& ov) {
  if (kind != "nmpc") return io::make_controller(kind, f, ov);
#ifdef R2R_HAVE_NMPC
  const auto lmpc = io::make_controller("lmpc", f, ov);
  const auto& l = dynamic_cast<const LmpcController&>(*lmpc);
  return std::make_unique<NmpcController>(LineModel(f.scenario.line), f.scenario.dt, nmpc_settings_like(l));
#else
  throw ConfigError("--controller = nmpc: not built (Ipopt was not found at configure time)");
#endif
}
}  // namespace

void register_run(CLI::App& app) {
  struct Opts {
    std::string scenario, controller = "mppi", out;
    std::optional<std::uint64_t> seed;
    std::string noise = "on";
    io::ControllerOverrides ov;
    bool r_follows_temperature = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "run",
      "Closed-loop run of a scenario with a controller. Controller settings come from the scenario's\n"
      "sections ([mppi], [cost], [lmpc], [pi]); the flags below override the common ones. Writes the\n"
      "`simulate` CSV schema plus compute_time_s,status columns.");
  sub->add_option("-s,--scenario", o->scenario, "Scenario file (TOML)")->required();
  sub->add_option("-c,--controller", o->controller, "Controller: mppi, lmpc, lmpc-l1, pi, ff, nmpc (Ipopt; slow, offline bound)")
      ->capture_default_str();
  sub->add_option("-o,--out", o->out, "Output CSV path")->required();
  sub->add_option("--seed", o->seed, "Run seed: plant noise and controller sampling (overrides simulation.seed)")
      ->check(cli::seed_value());
  sub->add_option("--noise", o->noise, "Plant noise on|off")->check(CLI::IsMember({"on", "off"}));
  sub->add_option("--cost", o->ov.cost, "MPPI cost: quadratic | quadratic+l1")
      ->check(CLI::IsMember({"quadratic", "quadratic+l1"}));
  sub->add_option("--threads", o->ov.threads, "Controller threads")->check(cli::integer_in(1, io::limits::kMaxThreads));
  sub->add_option("--samples", o->ov.samples, "MPPI rollouts K")->check(cli::integer_in(1, io::limits::kMaxSamples));
  sub->add_option("--horizon", o->ov.horizon, "Horizon H (steps)")->check(cli::integer_in(2, io::limits::kMaxHorizon));
  sub->add_option("--iterations", o->ov.iterations, "MPPI iterations per control step")->check(cli::integer_in(1, io::limits::kMaxIterations));
  sub->add_option("--lambda", o->ov.lambda, "MPPI temperature")->check(cli::finite_number(true));
  sub->add_option("--nu", o->ov.nu, "MPPI exploration variance scale")->check(cli::finite_number(true));
  sub->add_option("--target-ess", o->ov.target_ess, "MPPI: choose the temperature each step for this effective sample size (0 = off)")
      ->check(cli::finite_number(false));
  sub->add_option("--r-scale", o->ov.r_scale, "LMPC control-penalty multiplier")->check(cli::finite_number(true));
  sub->add_flag("--r-follows-temperature", o->r_follows_temperature,
                "MPPI: R of the path cost follows the ESS temperature (eq. 8; needs target_ess)");
  sub->add_option("--on-collapse", o->ov.on_collapse, "MPPI weight-collapse remedy: none | ess_temperature")
      ->check(CLI::IsMember({"none", "ess_temperature"}));
  sub->callback([o] {
    io::check_output_path(o->out, {o->scenario}, "--out");
    io::ScenarioFile f = io::load_scenario(o->scenario);
    if (o->seed) {
      f.scenario.plant.seed = *o->seed;
      o->ov.seed = *o->seed;
    }
    if (o->noise == "off") f.scenario.plant.noise = false;
    if (o->r_follows_temperature) o->ov.r_follows_temperature = true;
    auto ctrl = build_controller(o->controller, f, o->ov);
    for (const std::string& w : io::reference_torque_warnings(o->controller, f, o->ov))
      std::cerr << "r2r: warning: " << w << "\n";
    const Trajectory tr = run_closed_loop(f.scenario, *ctrl);
    io::CsvOptions copt;
    copt.closed_loop_columns = true;
    io::write_trajectory_csv(o->out, tr, copt, {o->scenario});
    print_summary(std::cout, f.scenario, tr, ctrl->name());
    report_divergence(std::cout, f.scenario, tr);
    std::cout << "wrote " << o->out << " (" << tr.steps() << " rows)\n";
  });
}

}  // namespace r2r::app
