// r2r scenario: writes a generated scenario of a heterogeneous N-span line (docs/scaling.md).
#include <iostream>
#include <memory>
#include <string>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "common_flags.hpp"
#include "r2r/error.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/scenario_writer.hpp"
#include "r2r/line_generator.hpp"

namespace r2r::app {

void register_scenario(CLI::App& app) {
  struct Opts {
    int spans = 6;
    std::string event = "tension-step", out;
    std::uint64_t seed = 1;
    double duration = 3.0;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "scenario",
      "Write a generated scenario: a heterogeneous N-span line (parameters drawn from the seed within\n"
      "+-20 % of Table 2), set-points inside the physical range and one event at t = 0.5 s\n"
      "(tension-step: one span in six steps from 20 to 44 N; speed-ramp: v0 from 0.01 to 0.10 m/s\n"
      "over 0.2 s). The file loads with `r2r run -s FILE` like a hand-written scenario.");
  sub->add_option("-n,--spans", o->spans, "Spans N")->check(CLI::Range(1, kMaxGeneratedSpans))->capture_default_str();
  sub->add_option("--event", o->event, "tension-step | speed-ramp")
      ->check(CLI::IsMember({"tension-step", "speed-ramp"}))
      ->capture_default_str();
  sub->add_option("--seed", o->seed, "Seed of the parameter draws and of the plant noise")
      ->check(cli::seed_at_most(INT64_MAX, " (2^63 - 1: TOML integers are signed)"))
      ->capture_default_str();
  sub->add_option("--duration", o->duration, "Run length [s] (the event stays at 0.5 s)")
      ->check(CLI::Range(0.01, 1e5))
      ->capture_default_str();
  cli::add_out_flag(sub, o->out, "Output TOML path");
  sub->callback([o] {
    LineGeneratorSettings s;
    s.spans = o->spans;
    s.event = o->event == "tension-step" ? LineEvent::tension_step : LineEvent::speed_ramp;
    s.seed = o->seed;
    const std::string text = io::generated_scenario_toml(s, o->duration);
    (void)io::parse_scenario(text, o->out);  // the file must load as written
    io::write_file_atomic(o->out, text);
    std::cout << "wrote " << o->out << " (" << s.spans << " spans, " << o->event << ", seed " << s.seed << ")\n";
  });
}

}  // namespace r2r::app
