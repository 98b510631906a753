#pragma once
// r2r::study (library r2r_study, CMake r2r::study): the study engine behind `r2r study`, `r2r paper`,
// `r2r merge` and Python's r2r.run_suite / r2r.merge_suite (docs/study.md): a suite's jobs
// (scenario x row x seed, in that order) are dealt round-robin to shards; each shard writes its run
// CSVs and a manifest with its runs' metrics; the report (summary.csv, tables.md) is computed from
// manifests only, so a merge of all shards reports exactly what one unsharded run reports.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "r2r/io/output_file.hpp"
#include "r2r/io/suite.hpp"
#include "r2r/metrics.hpp"
#include "r2r/quality.hpp"

namespace r2r::study {

/// One finished run, as the report needs it.
struct RunRecord {
  std::string scenario, row;
  std::uint64_t seed = 0;
  bool diverged = false;  ///< non-finite states somewhere in the run
  RunMetrics metrics;
  /// The quality criteria of the scenario's [quality] on the true state (include/r2r/quality.hpp;
  /// the wins layout's band steps, limit violations and offset); zeros for a diverged run.
  QualityMetrics quality;
  double wall_time_s = 0;  ///< [s] controller construction + run + metrics (a wall time)
};

/// What the report knows of a scenario besides its name.
struct ManifestScenario {
  std::string name;
  std::string criterion = "l1";  ///< [quality] criterion (the wins layout's tables)
  double duration = 0;           ///< [s] simulated time (the wins layout's real-time factor)
};

/// The r_scale a calibrated row (match_amplitude) uses on one scenario.
struct Calibration {
  std::string scenario, row;
  double r_scale = 0, target_amplitude = 0, matched_amplitude = 0;
};

struct ManifestRow {
  std::string label, description, paper_row, match_amplitude;
};

/// Everything the report needs, independent of the suite file and of the machine that ran it.
struct StudyManifest {
  std::string suite, title, layout, plots, baseline;
  std::string fingerprint;  ///< hash of the suite, its scenario files and the command-line overrides
  int seeds = 0;
  io::Shard shard;
  std::size_t total_jobs = 0;
  std::vector<ManifestScenario> scenarios;
  std::vector<ManifestRow> rows;
  std::vector<Calibration> calibrations;  ///< those this shard computed (all, when unsharded)
  std::vector<RunRecord> runs;            ///< this shard's runs, in job order
};

struct StudyOptions {
  std::string out;
  int workers = 0;
  std::optional<int> seeds;  ///< replaces [suite] seeds
  io::Shard shard;
  bool no_plots = false;
  /// The plot script of a suite with plots = "paper" (scripts/plot_paper.py; the CLI finds it beside
  /// the tool). "" with plots = "paper" and no no_plots: figures skipped with a warning.
  std::string plot_script;
  bool quiet = false;          ///< no progress, calibration lines, tables or "wrote" lines (Python)
  std::string overrides_note;  ///< command-line overrides, part of the fingerprint
};

/// What a study or a merge wrote.
struct StudyResult {
  std::string out;                   ///< the output directory
  io::Shard shard;                   ///< this shard (1/1 unsharded and for a merge)
  std::size_t runs = 0;              ///< runs written to out/runs (this shard's)
  std::size_t total_jobs = 0;        ///< jobs of the whole study
  std::vector<std::string> figures;  ///< figure files written (names in out)
  double wall_s = 0;
};

/// Command-line adjustments `r2r paper` applies to the shipped suite before running it.
struct PaperAdjustments {
  std::optional<long> samples;            ///< K of every mppi row
  std::optional<long> ess_iterations;     ///< iterations of rows with target_ess
  std::optional<double> target_ess;       ///< target_ess of rows with target_ess
  std::optional<std::string> backend;     ///< MPPI backend of every mppi row ("cpu" | "cuda")
};
/// Applies the adjustments and fills the description placeholders ({iterations}, {target_ess},
/// {samples}) from each row's settings; returns a note for the fingerprint.
std::string adjust_rows(io::Suite& suite, const PaperAdjustments& adj);

/// `r2r study` / `r2r paper` after their flags, in one call: refuses an input of the (loaded)
/// suite that the study in opt.out would replace (check_study_inputs), applies adj (adjust_rows;
/// none for `r2r study`), adds its note to the fingerprint and runs the suite (run_study). What the
/// CLI and Python's r2r.run_suite call.
StudyResult run_suite(io::Suite suite, StudyOptions opt, const PaperAdjustments& adj = {});

/// Runs the suite (this shard's part) into a staging directory beside opt.out and moves it into
/// place. Throws ConfigError for bad input before writing anything.
StudyResult run_study(const io::Suite& suite, const StudyOptions& opt);

/// Merges shard directories into out (exactly one of each shard 1..N of the same study); plots as
/// run_study does (plot_script, when the suite has plots = "paper" and no_plots is false).
StudyResult merge_studies(const std::vector<std::string>& dirs, const std::string& out, bool no_plots,
                          const std::string& plot_script = "", bool quiet = false);

// ---- r2r wins: the study with layout = "wins" (src/study/wins.cpp; docs/where-mppi-wins.md) ----

/// `r2r wins` after its flags: scenario files x controller kinds x seeds 1..seeds (common random
/// numbers) as a study (wins_suite + run_suite: the same plan, seeded factory, runner, staging,
/// manifest and shards as `r2r study`); its report (layout "wins": the paper's metrics and the
/// quality criteria per scenario x controller) is out/summary.csv and out/tables.md.
struct WinsOptions {
  std::vector<std::string> scenarios;  ///< scenario files; each name once
  std::vector<std::string> kinds;      ///< controller kinds (the grammar of make_controller), each once
  int seeds = 10;
  int workers = 2;
  std::string out;  ///< the output directory (made if missing; staged beside it, as a study's)
  io::Shard shard;  ///< --shard I/N: runs and manifest only; `r2r merge` reports
  /// Applied to each scenario after loading (`r2r wins --band`); may be empty.
  std::function<void(io::ScenarioFile&)> adjust_scenario;
  std::string adjust_note;  ///< what adjust_scenario does (part of the study's fingerprint)
  bool quiet = false;       ///< no progress, tables or "wrote" line
};
/// Refuses (ConfigError "--controllers: ...") an empty list or a kind given twice.
void check_wins_kinds(const std::vector<std::string>& kinds);
/// The suite `r2r wins` runs: one scenario per file (adjusted), one row per kind (label = kind),
/// layout "wins". Throws ConfigError for a duplicate kind or scenario name.
io::Suite wins_suite(const WinsOptions& opt);
StudyResult run_wins(const WinsOptions& opt);

// ---- pieces (src/study/*.cpp) ----
std::string manifest_text(const StudyManifest& m);
StudyManifest parse_manifest(const std::string& text, const std::string& path);
inline constexpr const char* kManifestName = "manifest.txt";

/// The report of a manifest, by its layout ("plain", "paper"; "wins": wins_summary_csv/wins_tables_md).
std::string summary_csv(const StudyManifest& m);
std::string tables_md(const StudyManifest& m);
std::string wins_summary_csv(const StudyManifest& m);
std::string wins_tables_md(const StudyManifest& m);

/// Run CSV name of a job: <scenario>__<row>__seed<k>.csv
std::string run_file_name(const std::string& scenario, const std::string& row, std::uint64_t seed);
/// Whether a file name is one a study writes (run CSVs in runs/; top-level outputs).
bool owned_run_file(const std::string& name);
bool owned_top_file(const std::string& name);

/// A directory beside `out` that becomes `out` on commit(); removed if never committed.
class StagingDir {
 public:
  explicit StagingDir(const std::string& out);  ///< throws ConfigError if out is not usable
  ~StagingDir();
  StagingDir(const StagingDir&) = delete;
  StagingDir& operator=(const StagingDir&) = delete;
  const std::string& path() const { return tmp_; }
  /// Moves the new output into place: out holds the whole old output or the whole new one at every
  /// instant (docs/study.md, "Output directories"); files a study does not own are kept.
  void commit();

 private:
  std::string out_, tmp_;
  std::string out_dir_;  ///< out, absolute, a symbolic link resolved
  int lock_fd_ = -1;     ///< flock of ".<name>.lock" beside out: one writer at a time
  bool committed_ = false;
  std::unique_ptr<io::RemovedOnSignal> on_signal_;  ///< SIGINT/SIGTERM/SIGHUP remove tmp_
};

/// Refuses (ConfigError) an input file of the suite (the suite file, its scenario files) that is
/// one a study in `out` would replace or remove (an owned name in out or out/runs, compared by
/// device and inode).
void check_study_inputs(const std::string& out, const io::Suite& suite);

/// Runs /usr/bin/python3 SCRIPT --runs DIR/runs --out DIR --quiet without a shell; false on failure.
bool run_plot_script(const std::string& script, const std::string& dir);
/// The plot step of a study written to dir (suite option plots = "paper"): /usr/bin/python3 script,
/// with warnings on failure ("" script: skipped with a warning). Returns the figure files written
/// (names in dir).
std::vector<std::string> plot_study(const std::string& dir, const std::string& script);

}  // namespace r2r::study
