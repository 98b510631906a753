// The `r2r` command-line tool: simulate, run, bench, paper.
#include <cstdio>
#include <algorithm>
#include <exception>
#include <iostream>
#include <new>
#include <string>
#include <vector>

#include "commands.hpp"
#include "r2r/build_info.hpp"
#include "r2r/error.hpp"
#include "r2r/io/suggest.hpp"

namespace {
// The limits (docs/scenarios.md) refuse configurations that need more than 4 GiB up front (a study:
// its estimate, R2R_STUDY_MAX_MEMORY_MB); this is a machine with less free memory than that.
// `where` names the job, if any ("job 3 (scenario / row / seed 1): ").
void out_of_memory(const std::string& where) {
  std::cerr << "r2r: error: " << r2r::check::printable(where, 200)
            << "out of memory: the configuration needs more memory than this machine has free "
               "(reduce N, the horizon, the samples, the duration or the study's --workers)\n";
}
// "; did you mean '--samples'?" for the first unknown flag (or subcommand) on the command line.
std::string flag_hint(CLI::App& app, int argc, char** argv) {
  const std::vector<CLI::App*> parsed = app.get_subcommands();
  if (parsed.empty()) {
    if (argc < 2 || argv[1][0] == '-') return "";
    std::vector<std::string> names;
    for (const CLI::App* sub : app.get_subcommands({})) names.push_back(sub->get_name());
    return r2r::io::did_you_mean(argv[1], names);
  }
  std::vector<std::string> names;
  for (const CLI::App* sub : parsed)
    for (const CLI::Option* o : sub->get_options())
      for (const std::string& l : o->get_lnames()) names.push_back("--" + l);
  for (int i = 2; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("--", 0) != 0 || a == "--") continue;
    a = a.substr(0, a.find('='));
    if (std::find(names.begin(), names.end(), a) != names.end()) continue;
    return r2r::io::did_you_mean(a, names);
  }
  return "";
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "r2r: sampling-based predictive control (MPPI) of roll-to-roll web lines.\n"
      "Simulate a line, run it in closed loop with MPPI, linear MPC or PI, benchmark the controllers\n"
      "and reproduce the case studies of Martin et al., 'MPPI control for roll-to-roll manufacturing'."};
  app.require_subcommand(1);
  app.fallthrough(false);
  app.set_version_flag("--version", r2r::build_info_line(), "The version and how this build was made (compiler, ISA, MPPI backend)");
  r2r::app::register_simulate(app);
  r2r::app::register_run(app);
  r2r::app::register_bench(app);
  r2r::app::register_paper(app);
  r2r::app::register_study(app);
  r2r::app::register_merge(app);
  r2r::app::register_wins(app);
  r2r::app::register_scenario(app);
  r2r::app::register_keys(app);
  r2r::app::register_excite(app);    // issue 21
  r2r::app::register_identify(app);  // issue 21
  r2r::app::register_line_server(app);  // issue 22 (fieldbus)
  r2r::app::register_control(app);      // issue 22 (fieldbus)
  r2r::app::register_tune(app);         // issue 20 item 2
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // One line, like every other rejection of user input (CLI11 would add "Run with --help").
    std::cerr << "r2r: error: " << r2r::check::printable(e.what(), 300) << flag_hint(app, argc, argv)
              << " (see --help)\n";
    return r2r::app::kExitBadInput;
  } catch (const r2r::ConfigError& e) {
    std::cerr << "r2r: error: " << e.what() << "\n";
    return r2r::app::kExitBadInput;
  } catch (const std::bad_alloc&) {
    out_of_memory("");
    return r2r::app::kExitBadInput;
  } catch (const std::exception& e) {
    // The experiment runner rethrows a job's failure as std::runtime_error("job N (...): " + what())
    // with the original nested in it: an allocation failure inside a run is that bad_alloc.
    const std::string what = e.what();
    try {
      std::rethrow_if_nested(e);
    } catch (const std::bad_alloc& inner) {
      const std::string tail = inner.what();
      const bool ends = what.size() >= tail.size() && what.compare(what.size() - tail.size(), tail.size(), tail) == 0;
      out_of_memory(ends ? what.substr(0, what.size() - tail.size()) : "");
      return r2r::app::kExitBadInput;
    } catch (...) {
    }
    std::cerr << "r2r: error: " << what << "\n";
    return 1;
  }
  return 0;
}
