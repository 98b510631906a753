// r2r wins: the "where does MPPI win" suite (docs/where-mppi-wins.md): the flags; study::run_wins
// (src/study/wins.cpp) runs it as a study with layout "wins".
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "common_flags.hpp"
#include "r2r/study.hpp"
#include "summary.hpp"

namespace r2r::app {

namespace {

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

}  // namespace

void register_wins(CLI::App& app) {
  struct Opts {
    std::vector<std::string> scenarios;
    std::string controllers = "pi,lmpc,lmpc+kf,lmpc-l1,lmpc-l1+kf,mppi,mppi+kf";
    std::string out;
    int seeds = 10;
    int workers = 2;
    std::string band;  // --band: replaces each scenario's [quality] band
    std::string shard = "1/1";
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "wins",
      "Where MPPI wins: scenario files x controllers x seeds (common random numbers), the paper's metrics\n"
      "and the quality criteria (band steps, limit violations, max deviation, offset). Writes\n"
      "OUT/summary.csv and OUT/tables.md, and as a study (layout \"wins\", docs/study.md) OUT/runs/*.csv and\n"
      "OUT/manifest.txt; with --shard I/N only the I-th of N slices runs, `r2r merge` combines them.\n"
      "See docs/where-mppi-wins.md.");
  cli::add_scenario_flag(sub, o->scenarios, "Scenario files (TOML)");
  sub->add_option("-c,--controllers", o->controllers, "Comma-separated controller kinds (any of `r2r run`'s, '+kf' = with the estimator, '+drive' = knows [effects.drive], '+effects' = models the scenario's [effects.*], '+oracle' = with +effects, the plant's true hidden states (an upper bound no real line has), '+startup' = the start-up-from-slack sequence, 'nmpc' = Ipopt offline bound)")
      ->capture_default_str();
  sub->add_option("--seeds", o->seeds, "Seeds 1..n")->check(CLI::Range(1, 1000))->capture_default_str();
  sub->add_option("--workers", o->workers, "Parallel jobs")->check(CLI::Range(1, 256))->capture_default_str();
  cli::add_out_flag(sub, o->out, "Output directory");
  sub->add_option("--band", o->band, kBandFlagHelp);
  sub->add_option("--shard", o->shard, "Run only the I-th of N deterministic slices (runs and manifest only)")
      ->capture_default_str();
  sub->callback([o] {
    // The output is a study's (staged beside OUT and moved into place; inputs in it refused).
    study::WinsOptions wo;
    wo.scenarios = o->scenarios;
    wo.kinds = split(o->controllers);
    wo.shard = io::parse_shard(o->shard);
    wo.seeds = o->seeds;
    wo.workers = o->workers;
    wo.out = o->out;
    if (!o->band.empty()) {
      wo.adjust_scenario = [band = o->band](io::ScenarioFile& f) { set_band(f, band); };
      wo.adjust_note = " band=" + o->band;
    }
    (void)study::run_wins(wo);
  });
}

}  // namespace r2r::app
