#pragma once
// Each subcommand of the `r2r` tool lives in its own cmd_*.cpp and registers itself here.
#include <CLI/CLI.hpp>

#include <ostream>

#include "r2r/simulation.hpp"

namespace r2r::app {
// Exit codes: 0 success, 1 runtime failure, 2 bad input (config, file, flags).
inline constexpr int kExitBadInput = 2;
void register_simulate(CLI::App& app);
void register_run(CLI::App& app);
void register_bench(CLI::App& app);
void register_paper(CLI::App& app);
void register_study(CLI::App& app);
void register_merge(CLI::App& app);
/// After a run's summary: when the run diverged (a non-finite state or torque), says so and that
/// its metrics are NaN. Returns true when it diverged.
bool report_divergence(std::ostream& os, const Scenario& sc, const Trajectory& tr);
void register_wins(CLI::App& app);  // cmd_wins.cpp (issue 10)
void register_scenario(CLI::App& app);
void register_keys(CLI::App& app);  // cmd_keys.cpp: the settings schema
void register_excite(CLI::App& app);    // cmd_excite.cpp (issue 21)
void register_identify(CLI::App& app);  // cmd_identify.cpp (issue 21)
// issue 22 (fieldbus): cmd_line_server.cpp, cmd_control.cpp
void register_line_server(CLI::App& app);
void register_control(CLI::App& app);
void register_tune(CLI::App& app);  // cmd_tune.cpp (issue 20 item 2)
}  // namespace r2r::app
