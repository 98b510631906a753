// Scenario reading and the controller factory (issue 17 item 3: the scenario read once).
//
//  * BM_LoadScenario: io::load_scenario of the paper's tension-step file (read, parse, validate
//    every section: the one read of its controller sections).
//  * BM_WithSectionValues: one key set over the file (`r2r run --samples 300`, a suite row's key,
//    Python's samples=300): the sections read again with it.
//  * BM_MakeController/<kind>: io::make_controller on the loaded file (settings, model, workspace:
//    MPPI allocates its 30 000-sample workspace, the LMPC condenses its QP).
// Medians over repetitions: bench_io --benchmark_repetitions=9 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/section_values.hpp"

namespace {

const std::string kPaper = std::string(R2R_SOURCE_DIR) + "/scenarios/paper-tension-step.toml";

void BM_LoadScenario(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(r2r::io::load_scenario(kPaper));
}
BENCHMARK(BM_LoadScenario)->Unit(benchmark::kMicrosecond);

void BM_WithSectionValues(benchmark::State& state) {
  const r2r::io::ScenarioFile f = r2r::io::load_scenario(kPaper);
  const std::vector<r2r::io::SectionValue> values = {{"mppi", "samples", "300"}};
  for (auto _ : state) benchmark::DoNotOptimize(r2r::io::with_section_values(f, values, "bench"));
}
BENCHMARK(BM_WithSectionValues)->Unit(benchmark::kMicrosecond);

void BM_MakeController(benchmark::State& state, const char* kind) {
  const r2r::io::ScenarioFile f = r2r::io::load_scenario(kPaper);
  for (auto _ : state) benchmark::DoNotOptimize(r2r::io::make_controller(kind, f));
}
BENCHMARK_CAPTURE(BM_MakeController, pi, "pi")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_MakeController, lmpc, "lmpc")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_MakeController, lmpc_l1, "lmpc-l1")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_MakeController, mppi, "mppi")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_MakeController, mppi_kf, "mppi+kf")->Unit(benchmark::kMicrosecond);

}  // namespace
