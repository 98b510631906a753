// Running a suite (or one shard of it): plan, validate, run, calibrate, write (docs/study.md).
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <thread>

#include "format.hpp"
#include "paper_values.hpp"
#include "r2r/error.hpp"
#include "r2r/experiment.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/io/limits.hpp"
#include "r2r/io/quality_config.hpp"
#include "r2r/io/settings_keys.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/memory_estimate.hpp"
#include "r2r/study.hpp"

namespace r2r::study {

namespace {

namespace fs = std::filesystem;


void replace_all(std::string& s, const std::string& from, const std::string& to) {
  for (std::size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) s.replace(p, from.size(), to);
}

/// FNV-1a 64 of the study's inputs: the same on every machine that runs the same files.
struct Fingerprint {
  std::uint64_t h = 1469598103934665603ull;
  void add(const std::string& s) {
    for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
    h = (h ^ 0xffu) * 1099511628211ull;  // separator
  }
  std::string hex() const {
    char b[32];
    std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
    return b;
  }
};

/// A regular file's bytes; "" for anything else (a FIFO or pipe, e.g. `r2r wins -s <(...)`, was read
/// once by the scenario reader and is not opened again: a named FIFO would block).
std::string file_bytes(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return "";
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class Progress {
 public:
  Progress(std::string phase, bool quiet) : phase_(std::move(phase)), tty_(isatty(STDERR_FILENO) != 0), quiet_(quiet) {}
  void operator()(const ExperimentProgress& p) {
    if (p.total == 0 || quiet_) return;
    const int pct = 100 * p.done / p.total;
    if (tty_) {
      std::fprintf(stderr, "\r%s: %d/%d runs, %.0f s", phase_.c_str(), p.done, p.total, p.elapsed_s);
      if (p.done == p.total) std::fprintf(stderr, "\n");
    } else if (p.done == p.total || pct >= last_ + 25) {
      std::fprintf(stderr, "%s: %d/%d runs, %.0f s\n", phase_.c_str(), p.done, p.total, p.elapsed_s);
      last_ = pct;
    }
  }

 private:
  std::string phase_;
  bool tty_;
  bool quiet_;
  int last_ = -100;
};

/// One job of the canonical list (scenario-major, then row, then seed).
struct Job {
  std::size_t index = 0, scenario = 0, row = 0;
  std::uint64_t seed = 0;
};

struct Plan {
  const io::Suite* suite = nullptr;
  std::vector<std::uint64_t> seeds;
  /// One scenario per scenario, shared by every row and job (the suite's own copy, not owned). A
  /// row with `sections` sees it through io::scenario_for_row, made when its controller is made
  /// (a transient copy per controller, never one per row x scenario kept for the whole study).
  std::vector<std::shared_ptr<const io::ScenarioFile>> files;
  /// Each scenario's [quality] (its band the scenario's): every run's quality criteria (RunRecord).
  std::vector<QualitySettings> quality;
  std::vector<Job> jobs;

  /// The seeded factory of row x scenario (io::seeded_controller_factory, the rule of `r2r run
  /// --seed`), with the calibrated r_scale where given. A row with `sections` gets its copy of the
  /// scenario here, shared by the factory's calls and dropped with it.
  ControllerFactory factory(std::size_t sc, std::size_t row, std::optional<double> r_scale) const {
    std::shared_ptr<const io::ScenarioFile> f = files[sc];
    const io::SuiteRow& r = suite->rows[row];
    std::vector<io::SectionValue> extra;
    if (r_scale)
      if (auto v = io::flag_section_value(*io::find_run_flag("r_scale"), check::fmt(*r_scale), r.parsed, "r_scale"))
        extra.push_back(std::move(*v));
    if (!r.sections.empty() || !r.values.empty() || !extra.empty())
      f = std::make_shared<const io::ScenarioFile>(io::scenario_for_row(*f, r, extra));
    return io::seeded_controller_factory(r.parsed, std::move(f));
  }
};

Plan make_plan(const io::Suite& suite, const StudyOptions& opt) {
  Plan p;
  p.suite = &suite;
  p.seeds = seed_range(opt.seeds.value_or(suite.seeds));
  if (suite.layout == "paper")
    for (const auto& sc : suite.scenarios) {
      bool known = false;
      std::string names;
      for (const auto& t : paper_tables()) {
        known = known || sc.file.scenario.name == t.scenario;
        names += (names.empty() ? "\"" : ", \"") + std::string(t.scenario) + "\"";
      }
      if (!known)
        throw ConfigError(sc.where + ": scenario: layout = \"paper\" compares with the paper's tables, which cover only " +
                          names + " (got \"" + sc.file.scenario.name + "\"); use layout = \"plain\"");
    }
  // Every scenario is validated and every row on every scenario is built once up front (a dry
  // run of its controller): a bad scenario or setting fails with its file:line before any job.
  for (std::size_t s = 0; s < suite.scenarios.size(); ++s) {
    const io::SuiteScenario& ss = suite.scenarios[s];
    try {
      ss.file.scenario.validate();
    } catch (const ConfigError& e) {
      throw ConfigError(ss.where + ": scenario \"" + ss.file.scenario.name + "\": " + e.what());
    }
    p.files.emplace_back(std::shared_ptr<const io::ScenarioFile>(), &ss.file);  // aliasing: not owned
    try {
      p.quality.push_back(io::read_quality_settings(ss.file));
    } catch (const ConfigError& e) {
      throw ConfigError(ss.where + ": scenario \"" + ss.file.scenario.name + "\": " + e.what());
    }
    p.quality.back().band = ss.file.scenario.band;
    for (std::size_t r = 0; r < suite.rows.size(); ++r) {
      const io::SuiteRow& row = suite.rows[r];
      try {
        (void)p.factory(s, r, std::nullopt)(p.seeds.front());
      } catch (const ConfigError& e) {
        throw ConfigError(row.where + ": controller \"" + row.label + "\" on scenario \"" +
                          suite.scenarios[s].file.scenario.name + "\": " + e.what());
      }
    }
  }
  for (std::size_t s = 0; s < suite.scenarios.size(); ++s)
    for (std::size_t r = 0; r < suite.rows.size(); ++r)
      for (std::uint64_t seed : p.seeds) p.jobs.push_back(Job{p.jobs.size(), s, r, seed});
  return p;
}

/// The worker count run_experiment uses for `workers` (0: the hardware's).
int effective_workers(int workers) {
  if (workers > 0) return workers;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

/// A study's memory limit [bytes]: io::limits::kMaxMemoryBytes (4 GiB), or R2R_STUDY_MAX_MEMORY_MB.
double study_memory_limit() {
  const char* env = std::getenv("R2R_STUDY_MAX_MEMORY_MB");
  if (env == nullptr || *env == '\0') return io::limits::kMaxMemoryBytes;
  char* end = nullptr;
  const double mb = std::strtod(env, &end);
  if (end == env || *end != '\0' || !std::isfinite(mb) || !(mb > 0.0))
    throw ConfigError("R2R_STUDY_MAX_MEMORY_MB = " + check::quote(env, 40) + ": must be a number of MB > 0");
  return mb * 1e6;
}

std::string megabytes(double bytes) { return fmt("%.0f", std::ceil(bytes / 1e6)) + " MB"; }

/// The estimate of docs/scenarios.md ("Limits"): the largest run (r2r::run_memory_bytes: steps x
/// ((5N + 4) x 33 + 24 N + 100) bytes) x the runs alive at once (the effective workers, at most the
/// jobs) + the plan (one scenario per scenario, a scenario copy per running job, the kept metrics of
/// every job). Refuses (ConfigError, exit 2) a study over the limit before any output.
void check_study_memory(const Plan& p, int workers) {
  StudyMemoryInput in;
  in.workers = effective_workers(workers);
  in.jobs = p.jobs.size();
  double largest_scenario = 0.0;
  int largest_n = 0;
  for (const auto& f : p.files) {
    const Scenario& sc = f->scenario;
    in.runs.push_back({sc.line.n(), static_cast<double>(sc.steps())});
    const double b = scenario_memory_bytes(sc);
    in.plan_bytes += b;
    largest_scenario = std::max(largest_scenario, b);
    largest_n = std::max(largest_n, sc.line.n());
  }
  in.plan_bytes += largest_scenario * std::min<double>(in.workers, static_cast<double>(in.jobs));
  in.plan_bytes += static_cast<double>(p.jobs.size()) *
                   (sizeof(Job) + sizeof(RunRecord) + 64.0 + static_cast<double>(largest_n) * sizeof(SpanMetrics));
  const StudyMemoryEstimate e = estimate_study_memory(in);
  const double limit = study_memory_limit();
  if (e.total_bytes > limit)
    throw ConfigError("study: needs about " + megabytes(e.total_bytes) + " (the largest run " + megabytes(e.per_run_bytes) +
                      " x " + std::to_string(e.concurrent_runs) + " runs at once + the plan " + megabytes(in.plan_bytes) +
                      " for " + std::to_string(p.jobs.size()) + " jobs), must be <= " + megabytes(limit) +
                      "; use fewer --workers, shorter or smaller scenarios, or raise the limit with R2R_STUDY_MAX_MEMORY_MB");
}

/// Runs jobs in batches of one job per worker, so that at most `workers` trajectories are alive at
/// once: each owned run is written to runs_dir when its batch ends and then dropped; only its
/// metrics (RunRecord) are kept.
void run_jobs(const Plan& p, const std::vector<Job>& jobs, const std::map<std::size_t, double>& r_scale_of_scenario,
              const io::Shard& shard, const std::string& runs_dir, const std::string& phase, int workers,
              bool quiet, std::map<std::size_t, RunRecord>& records) {
  if (jobs.empty()) return;
  const std::size_t kChunk = static_cast<std::size_t>(effective_workers(workers));
  auto prog = std::make_shared<Progress>(phase, quiet);
  const auto t0 = std::chrono::steady_clock::now();
  io::CsvOptions copt;
  copt.closed_loop_columns = true;
  for (std::size_t a = 0; a < jobs.size(); a += kChunk) {
    const std::size_t b = std::min(jobs.size(), a + kChunk);
    std::vector<ExperimentJob> ej;
    for (std::size_t k = a; k < b; ++k) {
      const Job& j = jobs[k];
      std::optional<double> rs;
      if (const auto it = r_scale_of_scenario.find(j.scenario); it != r_scale_of_scenario.end()) rs = it->second;
      ej.push_back({p.suite->scenarios[j.scenario].file.scenario, p.suite->rows[j.row].label, p.factory(j.scenario, j.row, rs),
                    j.seed});
    }
    ExperimentOptions eo;
    eo.workers = workers;
    eo.progress = [prog, a, n = jobs.size(), t0](const ExperimentProgress& e) {
      ExperimentProgress g = e;
      g.done = static_cast<int>(a) + e.done;
      g.total = static_cast<int>(n);
      g.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (e.done > 0 || a == 0) (*prog)(g);
    };
    ExperimentResult res = run_experiment(ej, eo);
    for (std::size_t k = a; k < b; ++k) {
      const Job& j = jobs[k];
      JobResult& jr = res.runs[k - a];
      RunRecord rec{jr.scenario, jr.controller, jr.seed, jr.diverged, jr.metrics, QualityMetrics{}, jr.wall_time_s};
      if (!jr.diverged) {
        const Scenario& sc = p.suite->scenarios[j.scenario].file.scenario;
        rec.quality = quality_metrics(jr.trajectory, sc.event_time, sc.dt, p.quality[j.scenario]);
      }
      if (shard.owns(j.index))
        io::write_trajectory_csv((fs::path(runs_dir) / run_file_name(jr.scenario, jr.controller, jr.seed)).string(),
                                 jr.trajectory, copt);
      jr.trajectory = Trajectory{};
      records[j.index] = std::move(rec);
    }
  }
}

}  // namespace

namespace {
/// The value (TOML text) a row's flag key sets, or none.
std::optional<std::string> flag_text(const io::SuiteRow& row, std::string_view flag) {
  for (const auto& [section, key] : io::flag_keys_of(flag))
    for (const io::SectionValue& v : row.values)
      if (v.section == section && v.key == key) return v.toml_value;
  return std::nullopt;
}
/// Sets (or replaces) a row's flag key, as the suite file's key would.
void set_flag(io::SuiteRow& row, std::string_view flag, const std::string& text) {
  auto v = io::flag_section_value(*io::find_run_flag(flag), text, row.parsed, std::string(flag));
  if (!v) return;
  std::erase_if(row.values, [&](const io::SectionValue& o) { return o.section == v->section && o.key == v->key; });
  row.values.push_back(std::move(*v));
}
}  // namespace

std::string adjust_rows(io::Suite& suite, const PaperAdjustments& adj) {
  std::string note;
  for (auto& row : suite.rows) {
    // Every MPPI row, with or without suffixes (mppi+kf, mppi+drive): by the parsed base kind.
    if (adj.samples && row.parsed.base == "mppi") set_flag(row, "samples", std::to_string(*adj.samples));
    if (adj.backend && row.parsed.base == "mppi") set_flag(row, "backend", *adj.backend);
    if (flag_text(row, "target_ess")) {
      if (adj.ess_iterations) set_flag(row, "iterations", std::to_string(*adj.ess_iterations));
      if (adj.target_ess) set_flag(row, "target_ess", check::fmt(*adj.target_ess));
    }
    if (const auto v = flag_text(row, "iterations")) replace_all(row.description, "{iterations}", *v);
    if (const auto v = flag_text(row, "target_ess")) replace_all(row.description, "{target_ess}", fmt("%.0f", std::stod(*v)));
    if (const auto v = flag_text(row, "samples")) replace_all(row.description, "{samples}", *v);
  }
  if (adj.samples) note += " samples=" + std::to_string(*adj.samples);
  if (adj.ess_iterations) note += " ess_iterations=" + std::to_string(*adj.ess_iterations);
  if (adj.target_ess) note += " target_ess=" + fmt("%.17g", *adj.target_ess);
  if (adj.backend && *adj.backend != "cpu") note += " backend=" + *adj.backend;
  return note;
}

StudyResult run_study(const io::Suite& suite, const StudyOptions& opt) {
  const auto t_start = std::chrono::steady_clock::now();
  const Plan p = make_plan(suite, opt);
  check_study_memory(p, opt.workers);
  const io::Shard shard = opt.shard;

  StudyManifest m;
  m.suite = suite.name;
  m.title = suite.title;
  m.layout = suite.layout;
  m.plots = suite.plots;
  m.baseline = suite.baseline;
  m.seeds = static_cast<int>(p.seeds.size());
  m.shard = shard;
  m.total_jobs = p.jobs.size();
  Fingerprint fp;
  fp.add(file_bytes(suite.path));
  for (const auto& sc : suite.scenarios) {
    m.scenarios.push_back({sc.file.scenario.name, to_string(p.quality[m.scenarios.size()].criterion),
                           sc.file.scenario.duration});
    if (sc.generate)
      fp.add("generate " + std::to_string(sc.generate->spans) + " " + sc.generate->event + " " +
             std::to_string(sc.generate->seed));
    else
      fp.add(file_bytes(sc.path));
  }
  for (const auto& r : suite.rows) {
    m.rows.push_back({r.label, r.description, r.paper_row, r.match_amplitude});
    fp.add(r.label + "\n" + r.description);
  }
  fp.add("seeds=" + std::to_string(m.seeds) + opt.overrides_note);
  m.fingerprint = fp.hex();

  StagingDir stage(opt.out);
  const std::string runs_dir = (fs::path(stage.path()) / "runs").string();
  fs::create_directories(runs_dir);

  // Phase 1: every owned job of an uncalibrated row, plus (unowned) runs of the reference rows that
  // this shard's calibrations need.
  auto row_index = [&](const std::string& label) {
    for (std::size_t r = 0; r < suite.rows.size(); ++r)
      if (suite.rows[r].label == label) return r;
    return suite.rows.size();
  };
  std::map<std::pair<std::size_t, std::size_t>, bool> needs_cal;  // (scenario, calibrated row)
  for (const Job& j : p.jobs)
    if (shard.owns(j.index) && !suite.rows[j.row].match_amplitude.empty()) needs_cal[{j.scenario, j.row}] = true;
  std::vector<Job> phase1;
  for (const Job& j : p.jobs) {
    const io::SuiteRow& row = suite.rows[j.row];
    if (!row.match_amplitude.empty()) continue;
    bool needed = shard.owns(j.index);
    for (const auto& [key, yes] : needs_cal)
      needed = needed || (key.first == j.scenario && row_index(suite.rows[key.second].match_amplitude) == j.row);
    if (needed) phase1.push_back(j);
  }
  std::map<std::size_t, RunRecord> records;  // by job index (owned and reference runs)
  run_jobs(p, phase1, {}, shard, runs_dir, "runs", opt.workers, opt.quiet, records);

  // Phase 2: calibrations (paper, 5.1): core's calibrate_r_scale (bisection on log(r_scale) in
  // [1e-4, 1e4] to a bracket of 1e-3 in log, at most 30 midpoints) so that the calibrated row's mean
  // maximum amplitude over its first calibration seeds equals the reference row's over all seeds.
  std::map<std::size_t, std::map<std::size_t, double>> r_scale;  // [row][scenario]
  for (const auto& [key, yes] : needs_cal) {
    const auto [sc, r] = key;
    const io::SuiteRow& row = suite.rows[r];
    const std::size_t ref = row_index(row.match_amplitude);
    std::vector<const RunMetrics*> ref_runs;
    for (const Job& j : p.jobs)
      if (j.scenario == sc && j.row == ref) ref_runs.push_back(&records.at(j.index).metrics);
    const double target = aggregate(std::span<const RunMetrics* const>(ref_runs)).effort_max.mean;
    const std::size_t ncal = std::min<std::size_t>(static_cast<std::size_t>(row.calibration_seeds), p.seeds.size());
    auto amplitude_at = [&](double scale) {
      std::vector<ExperimentJob> cj;
      for (std::size_t k = 0; k < ncal; ++k)
        cj.push_back({suite.scenarios[sc].file.scenario, row.label, p.factory(sc, r, scale), p.seeds[k]});
      ExperimentOptions eo;
      eo.workers = opt.workers;
      eo.keep_trajectories = false;
      return run_experiment(cj, eo).groups().front().stats.effort_max.mean;
    };
    if (!(target > 0.0) || !std::isfinite(target))
      throw ConfigError(row.where + ": match_amplitude = \"" + row.match_amplitude + "\" on scenario \"" +
                        suite.scenarios[sc].file.scenario.name + "\": the reference row's mean maximum amplitude is " +
                        fmt("%g", target) + " N m (its runs diverged or never moved the torques); must be > 0 to match it");
    // rel_tol = expm1(1e-3): the bracket's log width below 1e-3; 31 evaluations = 30 midpoints + the
    // amplitude at the result (the paper's outputs, bit for bit).
    const RScaleCalibration cal = calibrate_r_scale(amplitude_at, target, 1e-4, 1e4, std::expm1(1e-3), 31);
    Calibration c{suite.scenarios[sc].file.scenario.name, row.label, cal.r_scale, target, cal.amplitude};
    r_scale[r][sc] = c.r_scale;
    if (!opt.quiet) std::fprintf(stderr, "%s: %s R scaled by %.4g -> max amplitude %.2f N m (%s: %.2f N m)\n", c.scenario.c_str(),
                 row.label.c_str(), c.r_scale, c.matched_amplitude, row.match_amplitude.c_str(), target);
    m.calibrations.push_back(c);
  }

  // Phase 3: the calibrated rows' owned jobs, one row at a time (each has its own r_scale).
  for (std::size_t r = 0; r < suite.rows.size(); ++r) {
    if (suite.rows[r].match_amplitude.empty()) continue;
    std::vector<Job> phase3;
    for (const Job& j : p.jobs)
      if (j.row == r && shard.owns(j.index)) phase3.push_back(j);
    run_jobs(p, phase3, r_scale[r], shard, runs_dir, "calibrated runs (" + suite.rows[r].label + ")", opt.workers,
             opt.quiet, records);
  }

  for (auto& [index, rec] : records)
    if (shard.owns(index)) m.runs.push_back(std::move(rec));
  io::write_file_atomic((fs::path(stage.path()) / kManifestName).string(), manifest_text(m));
  const fs::path out(opt.out);
  std::vector<std::string> figures;
  if (shard.count == 1) {
    const std::string md = tables_md(m);
    io::write_file_atomic((fs::path(stage.path()) / "summary.csv").string(), summary_csv(m));
    io::write_file_atomic((fs::path(stage.path()) / "tables.md").string(), md);
    if (!opt.quiet) {
      std::cout << md;
      std::cout.flush();
    }
    if (suite.plots == "paper" && !opt.no_plots) figures = plot_study(stage.path(), opt.plot_script);
  }
  stage.commit();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  StudyResult result{opt.out, shard, m.runs.size(), m.total_jobs, figures, wall};
  if (opt.quiet) return result;
  for (const auto& f : figures) std::cout << "wrote " << (fs::path(opt.out) / f).string() << "\n";
  if (shard.count == 1)
    std::cout << "wrote " << (out / "tables.md").string() << ", " << (out / "summary.csv").string() << ", "
              << (out / "runs").string() << "/ in " << fmt("%.0f", wall) << " s\n";
  else
    std::cout << "shard " << shard.index << "/" << shard.count << ": wrote " << m.runs.size() << " of " << m.total_jobs
              << " runs to " << (out / "runs").string() << "/ and " << (out / kManifestName).string() << " in "
              << fmt("%.0f", wall) << " s; combine all shards with `r2r merge`\n";
  return result;
}

StudyResult run_suite(io::Suite suite, StudyOptions opt, const PaperAdjustments& adj) {
  check_study_inputs(opt.out, suite);  // an input inside the output with a name the study owns
  opt.overrides_note += adjust_rows(suite, adj);
  return run_study(suite, opt);
}

}  // namespace r2r::study
