// r2r merge DIR... --out DIR: combines the shard outputs of one study (docs/study.md).
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "common_flags.hpp"
#include "data_dir.hpp"
#include "r2r/study.hpp"

namespace r2r::app {

void register_merge(CLI::App& app) {
  struct Options {
    std::vector<std::string> dirs;
    std::string out;
    bool no_plots = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "merge",
      "Combines the outputs of `r2r study/paper --shard I/N` for I = 1..N into DIR: the run CSVs, and\n"
      "summary.csv and tables.md identical to those of one unsharded run.");
  sub->add_option("dirs", o->dirs, "Shard output directories (each with manifest.txt)")->required();
  cli::add_out_flag(sub, o->out, "Output directory");
  sub->add_flag("--no-plots", o->no_plots, "Do not call the plotting script");
  sub->callback([o] { (void)study::merge_studies(o->dirs, o->out, o->no_plots, plot_script()); });
}

}  // namespace r2r::app
