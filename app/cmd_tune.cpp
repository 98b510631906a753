// r2r tune: settings derived from the line (docs/tuning.md).
#include <iostream>
#include <memory>
#include <string>

#include "commands.hpp"
#include "common_flags.hpp"
#include "r2r/error.hpp"
#include "r2r/ident/identification.hpp"
#include "r2r/io/output_file.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/tuning.hpp"
#include "r2r/tuning.hpp"

namespace r2r::app {

void register_tune(CLI::App& app) {
  struct Opts {
    std::string scenario, out, log;
    bool in_place = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "tune",
      "Derive the controller settings from the scenario's line and set-points (docs/tuning.md): Bryson\n"
      "scales ([cost]), the LMPCs' R ([lmpc] du_max), the PI gains by pole placement ([pi]) and MPPI's\n"
      "temperature by target ESS unless [mppi] lambda is given. Writes the scenario with the tuned\n"
      "sections as TOML (stdout without -o); the rules applied go to stderr.");
  cli::add_scenario_flag(sub, o->scenario, "Scenario (TOML)");
  sub->add_option("-o,--out", o->out, "Tuned scenario (TOML); refused when it is the input unless --in-place");
  sub->add_flag("--in-place", o->in_place, "Replace the input file (atomically) with the tuned one");
  sub->add_option("--estimate-b", o->log,
                  "Logged record (CSV of `r2r run -o`, or t,v0,T1..TN,v1..vN,u1..uN): estimate [line] b from it "
                  "before tuning");
  sub->callback([o] {
    if (o->in_place && !o->out.empty())
      throw ConfigError("--in-place: replaces the input; give it without -o/--out");
    const std::string out = o->in_place ? o->scenario : o->out;
    std::vector<std::string> inputs;
    if (!o->in_place) inputs.push_back(o->scenario);
    if (!o->log.empty()) inputs.push_back(o->log);
    if (!out.empty()) io::check_output_path(out, inputs, o->in_place ? "--in-place" : "--out");
    io::ScenarioFile f = io::load_scenario(o->scenario);
    if (!o->log.empty()) {
      const ident::LogData d = ident::read_log_csv(o->log, f.scenario.line.n());
      const NoiseEstimate e = estimate_noise_b(LineModel(f.scenario.line), d.dt, d.T, d.v, d.u, d.v0, d.segment_start);
      if (f.scenario.plant.params && f.scenario.plant.params->b == f.scenario.line.b) f.scenario.plant.params->b = e.b;
      f.scenario.line.b = e.b;
      std::cerr << "estimate-b: " << e.residuals << " periods of " << o->log << ", " << e.substeps
                << " model sub-step(s) per period:\n";
      for (std::size_t i = 0; i < e.b.size(); ++i)
        std::cerr << "  line.b[" << i + 1 << "] = " << check::fmt(e.b[i]) << " +- " << check::fmt(e.std_error[i])
                  << " m s^-1.5 (mean residual " << check::fmt(e.mean_residual[i]) << " m/s)\n";
    }
    const TunedSettings t = tune_line(f.scenario, io::tuning_options(f));
    const std::string text = io::tuned_scenario_toml(f, t);
    for (const auto& note : t.notes) std::cerr << "tune: " << note << "\n";
    if (out.empty()) {
      std::cout << text;
    } else {
      io::write_output_file(out, text, inputs, o->in_place ? "--in-place" : "--out");
      std::cerr << "wrote " << out << "\n";
    }
  });
}

}  // namespace r2r::app
