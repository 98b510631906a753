#pragma once
// Each subcommand of the `r2r` tool lives in its own cmd_*.cpp and registers itself here.
#include <CLI/CLI.hpp>

namespace r2r::app {
// Exit codes: 0 success, 1 runtime failure, 2 bad input (config, file, flags).
inline constexpr int kExitBadInput = 2;
void register_simulate(CLI::App& app);
void register_run(CLI::App& app);
void register_bench(CLI::App& app);
void register_paper(CLI::App& app);
void register_scenario(CLI::App& app);
}  // namespace r2r::app
