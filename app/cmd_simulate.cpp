// r2r simulate: open-loop simulation of a scenario.
#include <iostream>
#include <memory>
#include <string>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "common_flags.hpp"
#include "r2r/io/output_file.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/io/scenario_file.hpp"
#include "summary.hpp"

namespace r2r::app {

void register_simulate(CLI::App& app) {
  struct Opts {
    std::string scenario, torque, out;
    cli::PlantFlags plant;  // --seed, --noise
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "simulate",
      "Open-loop simulation of a scenario's line. The torque comes from a CSV (columns t,u1..uN, each\n"
      "row held until the next) or, without one, is the reference's equilibrium torque (eq. 15).\n"
      "Writes one CSV row per control period: t,v0,T1..TN,v1..vN,u1..uN,Tref1..TrefN,vref1..vrefN\n"
      "(SI units; the row at t holds the state at t and the torque applied from t to t+dt).");
  cli::add_scenario_flag(sub, o->scenario, "Scenario file (TOML), e.g. scenarios/paper-tension-step.toml");
  sub->add_option("--torque", o->torque, "Torque schedule CSV with header t,u1..uN");
  cli::add_out_flag(sub, o->out, "Output CSV path");
  o->plant.add(sub, "Plant noise seed (overrides simulation.seed)", "Plant noise on|off (overrides plant.noise)");
  sub->callback([o] {
    const std::vector<std::string> inputs{o->scenario, o->torque};
    io::check_output_path(o->out, inputs, "--out");
    io::ScenarioFile f = io::load_scenario(o->scenario);
    Scenario& sc = f.scenario;
    o->plant.apply(sc);
    TorqueSchedule torque;
    if (!o->torque.empty()) {
      auto table = std::make_shared<io::TorqueTable>(io::read_torque_csv(o->torque, sc.line.n()));
      torque = [table](double t) { return table->at(t); };
    }
    const Trajectory tr = simulate_open_loop(sc, torque);
    io::write_trajectory_csv(o->out, tr, {}, inputs);
    print_summary(std::cout, sc, tr, "open loop");
    report_divergence(std::cout, sc, tr);
    std::cout << "wrote " << o->out << " (" << tr.steps() << " rows)\n";
  });
}

}  // namespace r2r::app
