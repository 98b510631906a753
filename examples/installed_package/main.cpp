// Consumer of the installed package, built WITHOUT the library's CPU flags (scripts/test.sh checks
// that the package exports none): loads a shipped scenario and runs the LMPC for one second through
// the umbrella headers, and checks that this translation unit agrees with the library on Eigen's
// alignment (the one ABI-relevant setting, a usage requirement of r2r::core).
#include <cstdio>

#include "r2r/build_config.hpp"
#include "r2r/io.hpp"

static_assert(EIGEN_MAX_ALIGN_BYTES == R2R_EIGEN_MAX_ALIGN_BYTES, "r2r::core's Eigen alignment was not applied");

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer scenario.toml\n");
    return 2;
  }
  const r2r::BuildInfo b = r2r::build_info();
  std::printf("consumer: linked %s\n", r2r::build_info_line().c_str());
  if (b.eigen_max_align_bytes != EIGEN_MAX_ALIGN_BYTES) {
    std::fprintf(stderr, "consumer: Eigen alignment %d here, %d in the library\n", EIGEN_MAX_ALIGN_BYTES,
                 b.eigen_max_align_bytes);
    return 1;
  }
  r2r::io::ScenarioFile f = r2r::io::load_scenario(argv[1]);
  f.scenario.duration = 1.0;
  auto c = r2r::io::make_controller("lmpc", f);
  const r2r::Trajectory tr = r2r::run_closed_loop(f.scenario, *c);
  std::printf("consumer: %d steps, T1 = %.3f N\n", tr.steps(), tr.x(tr.steps() - 1, 0));
  return tr.steps() == 100 ? 0 : 1;
}
