// r2r study SUITE.toml --out DIR: runs a suite of scenarios x controller rows x seeds (docs/study.md).
#include <memory>
#include <string>

#include "commands.hpp"
#include "common_flags.hpp"
#include "data_dir.hpp"
#include "r2r/study.hpp"

namespace r2r::app {

void register_study(CLI::App& app) {
  struct Options {
    std::string suite, out, shard = "1/1";
    std::optional<int> seeds;
    int workers = 0;
    bool no_plots = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "study",
      "Runs a study suite (scenarios x controller rows x seeds, docs/study.md) and writes DIR/runs/*.csv,\n"
      "DIR/summary.csv, DIR/tables.md and DIR/manifest.txt. With --shard I/N only the I-th of N\n"
      "deterministic slices runs (runs and manifest only); `r2r merge` combines the shards.");
  sub->add_option("suite", o->suite, "Suite file (TOML)")->required();
  cli::add_out_flag(sub, o->out, "Output directory");
  sub->add_option("--seeds", o->seeds, "Seeds 1..N (default: the suite's)")->check(CLI::Range(1, 100000));
  sub->add_option("--shard", o->shard, "Run only the I-th of N deterministic slices")->capture_default_str();
  sub->add_option("--workers", o->workers, "Parallel runs (0: all cores)")->check(CLI::Range(0, 256));
  sub->add_flag("--no-plots", o->no_plots, "Do not call the plotting script");
  sub->callback([o] {
    study::StudyOptions so;
    so.shard = io::parse_shard(o->shard);
    so.out = o->out;
    so.workers = o->workers;
    so.seeds = o->seeds;
    so.no_plots = o->no_plots;
    so.plot_script = plot_script();
    (void)study::run_suite(io::load_suite(o->suite), so);
  });
}

}  // namespace r2r::app
