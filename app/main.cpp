// The `r2r` command-line tool: simulate, run, bench, paper.
#include <cstdio>
#include <exception>
#include <iostream>

#include "commands.hpp"
#include "r2r/error.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "r2r: sampling-based predictive control (MPPI) of roll-to-roll web lines.\n"
      "Simulate a line, run it in closed loop with MPPI, linear MPC or PI, benchmark the controllers\n"
      "and reproduce the case studies of Martin et al., 'MPPI control for roll-to-roll manufacturing'."};
  app.require_subcommand(1);
  app.fallthrough(false);
  r2r::app::register_simulate(app);
  r2r::app::register_run(app);
  r2r::app::register_bench(app);
  r2r::app::register_paper(app);
  r2r::app::register_scenario(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return r2r::app::kExitBadInput;
  } catch (const r2r::ConfigError& e) {
    std::cerr << "r2r: error: " << e.what() << "\n";
    return r2r::app::kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "r2r: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
