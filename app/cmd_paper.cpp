// r2r paper: reruns section 5 of the paper (Tables 3-4, Figures 3-4) with the fair baselines. It is
// the shipped suite suites/paper.toml run by the study engine (r2r/study.hpp, docs/study.md).
#include <filesystem>
#include <memory>
#include <string>
#include <utility>

#include "commands.hpp"
#include "r2r/error.hpp"
#include "data_dir.hpp"
#include "r2r/study.hpp"

namespace r2r::app {

namespace {

struct PaperOptions {
  int seeds = 10;
  std::string out = "out/paper";
  std::string suite;         ///< default: <data dir>/suites/paper.toml
  std::string scenario_dir;  ///< default: the suite's paths
  int workers = 0;
  std::string shard = "1/1";
  study::PaperAdjustments adj;
  bool no_plots = false;
};

}  // namespace

void register_paper(CLI::App& app) {
  auto o = std::make_shared<PaperOptions>();
  CLI::App* sub = app.add_subcommand(
      "paper",
      "Reruns the paper's case studies (section 5.2 tension step, 5.3 speed-up) with LMPC, MPPI without\n"
      "and with the L1 term, plus the fair baselines (LMPC with the same Q unscaled, LMPC with the exact\n"
      "L1 term, decentralized PI) over several seeds with common random numbers. Prints Tables 3 and 4\n"
      "next to the paper's values and writes DIR/tables.md, DIR/summary.csv, DIR/runs/*.csv and the\n"
      "figures DIR/figure3.png, DIR/figure4.png (scripts/plot_paper.py, matplotlib). The rows are the\n"
      "suite suites/paper.toml (installed in share/r2r/); `r2r study` runs any suite.");
  sub->add_option("--seeds", o->seeds, "Noise seeds per scenario x controller")->check(CLI::Range(1, 1000))
      ->capture_default_str();
  sub->add_option("-o,--out", o->out, "Output directory")->capture_default_str();
  sub->add_option("--suite", o->suite, "Suite file (default: suites/paper.toml beside the tool)");
  sub->add_option("--scenario-dir", o->scenario_dir,
                  "Directory holding paper-tension-step.toml and paper-speed-up.toml (default: the suite's)");
  sub->add_option("--workers", o->workers, "Parallel runs (0: all cores)")->check(CLI::Range(0, 256));
  sub->add_option("--shard", o->shard, "Run only the I-th of N deterministic slices (combine with r2r merge)")
      ->capture_default_str();
  sub->add_option("--samples", o->adj.samples, "Override MPPI's K (default: the scenario's, 30000)")
      ->check(CLI::Range(1, 10000000));
  sub->add_option("--ess-iterations", o->adj.ess_iterations, "Iterations per step of the *_ess MPPI rows (suite: 3)")
      ->check(CLI::Range(1, 100));
  sub->add_option("--target-ess", o->adj.target_ess, "Target effective sample size of the *_ess MPPI rows (suite: 300)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--backend", o->adj.backend, "MPPI backend of every mppi row: cpu (default) or cuda (docs/mppi.md)")
      ->check(CLI::IsMember({"cpu", "cuda"}));
  sub->add_flag("--no-plots", o->no_plots, "Do not call the plotting script");
  sub->callback([o] {
    namespace fs = std::filesystem;
    study::StudyOptions so;
    so.shard = io::parse_shard(o->shard);
    std::string suite_path = o->suite;
    if (suite_path.empty()) {
      const std::string dd = data_dir();
      if (dd.empty()) throw ConfigError("paper: suites/paper.toml not found beside the tool; pass --suite FILE");
      suite_path = (fs::path(dd) / "suites" / "paper.toml").string();
    }
    io::Suite suite = io::load_suite(suite_path);
    if (!o->scenario_dir.empty())
      for (auto& sc : suite.scenarios) {
        if (sc.path.empty()) continue;
        sc.path = (fs::path(o->scenario_dir) / fs::path(sc.path).filename()).string();
        sc.file = io::load_scenario(sc.path);
      }
    so.out = o->out;
    so.workers = o->workers;
    so.seeds = o->seeds;
    so.no_plots = o->no_plots;
    so.plot_script = plot_script();
    (void)study::run_suite(std::move(suite), so, o->adj);
  });
}

}  // namespace r2r::app
