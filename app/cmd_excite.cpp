// r2r excite: an identification input for a scenario's line (docs/identification.md).
#include <iostream>
#include <memory>
#include <string>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "common_flags.hpp"
#include "r2r/error.hpp"
#include "r2r/ident/identification.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/output_file.hpp"
#include "r2r/io/scenario_file.hpp"

namespace r2r::app {

void register_excite(CLI::App& app) {
  struct Opts {
    std::string scenario, out, signal = "prbs";
    double duration = 30.0;
    std::optional<double> amplitude;
    std::uint64_t seed = 1;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "excite",
      "Write an identification input (torque CSV t,u1..uN, one row per control period, the format\n"
      "`r2r simulate --torque` reads): each roller's torque is the reference's equilibrium torque plus\n"
      "a PRBS or multisine in the band of the line's time constants (from the eigenvalues of the\n"
      "linearised prior model), inside the controllers' torque limits and the drive's rate limit.");
  cli::add_scenario_flag(sub, o->scenario, "Scenario file (TOML): the prior model");
  sub->add_option("--duration", o->duration, "Test length [s]")->required()->check(CLI::Range(1e-6, 1e5));
  cli::add_out_flag(sub, o->out, "Output torque CSV");
  sub->add_option("--signal", o->signal, "prbs | multisine")->check(CLI::IsMember({"prbs", "multisine"}))->capture_default_str();
  sub->add_option("--amplitude", o->amplitude,
                  "Peak deviation from the equilibrium torque [N m] (default: derived so that the prior model's tension "
                  "stays within 50 % of the smallest set-point)")
      ->check(CLI::Range(1e-9, 1e6));
  cli::add_seed_flag(sub, o->seed, "PRBS start / multisine phases")->capture_default_str();
  sub->callback([o] {
    io::check_output_path(o->out, {o->scenario}, "--out");
    const io::ScenarioFile f = io::load_scenario(o->scenario);
    ident::ExcitationSettings s;
    s.duration = o->duration;
    s.signal = o->signal == "multisine" ? ident::SignalKind::kMultisine : ident::SignalKind::kPrbs;
    s.amplitude = o->amplitude;
    s.seed = o->seed;
    const MppiSettings limits = io::make_mppi_settings(f);
    const ident::Excitation e = ident::design_excitation(f.scenario, s, limits.u_min, limits.u_max);
    io::write_output_file(o->out, ident::excitation_csv(e), {o->scenario}, "--out");
    std::cout << "band: modes " << check::fmt(e.band.slowest_rate) << " .. " << check::fmt(e.band.fastest_rate)
              << " 1/s -> excitation " << check::fmt(e.band.f_lo) << " .. " << check::fmt(e.band.f_hi) << " Hz\n";
    if (e.clock > 0)
      std::cout << "PRBS: bit period " << check::fmt(e.clock) << " s, " << e.register_bits << "-bit register (period "
                << check::fmt(((1 << e.register_bits) - 1) * e.clock) << " s), shifted per roller\n";
    else
      std::cout << "multisine: " << e.lines_per_roller << " frequencies per roller, interleaved, Schroeder phases\n";
    std::cout << "amplitude " << check::fmt(e.amplitude) << " N m; prior model: peak tension deviation "
              << check::fmt(e.predicted_peak_deviation) << " N, min tension " << check::fmt(e.predicted_min_tension) << " N\n";
    for (const std::string& n : e.notes) std::cout << "note: " << n << "\n";
    std::cout << "wrote " << o->out << " (" << e.t.size() << " rows)\n";
  });
}

}  // namespace r2r::app
