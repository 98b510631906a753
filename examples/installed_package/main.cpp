// Consumer of the installed package: loads a shipped scenario and runs the LMPC for one second.
#include <cstdio>

#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer scenario.toml\n");
    return 2;
  }
  r2r::io::ScenarioFile f = r2r::io::load_scenario(argv[1]);
  f.scenario.duration = 1.0;
  auto c = r2r::io::make_controller("lmpc", f);
  const r2r::Trajectory tr = r2r::run_closed_loop(f.scenario, *c);
  std::printf("consumer: %d steps, T1 = %.3f N\n", tr.steps(), tr.x(tr.steps() - 1, 0));
  return tr.steps() == 100 ? 0 : 1;
}
