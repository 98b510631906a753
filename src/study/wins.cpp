// The engine of `r2r wins` (study::run_wins, include/r2r/study.hpp; docs/where-mppi-wins.md): scenario
// files x controllers x seeds through the experiment runner (common random numbers), the paper's
// metrics and the quality criteria (include/r2r/quality.hpp) on the true state, written to
// DIR/summary.csv (one row per scenario x controller) and DIR/tables.md (one table per scenario).
#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/experiment.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/output_file.hpp"
#include "r2r/io/quality_config.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/quality.hpp"
#include "r2r/study.hpp"

namespace r2r::study {

namespace {

struct Row {
  std::string scenario, controller, criterion;
  int runs = 0;      ///< every seed's run
  int diverged = 0;  ///< runs whose states became non-finite, or that failed: not in the statistics
  // Names and meanings as in docs/metrics.md ("One name, one meaning"): iae = IAE per span (mean over
  // the spans), max_abs_dev = max |T - T_ref| over rows and spans [N], torque_tv = total variation per
  // roller (mean over rollers), du_max = largest change within one period, torque_limit_steps =
  // roller-steps at the controller's torque limits, effort_max = max |u - u_eq| over rollers.
  Stat iae, band, limits, maxdev, offset, conv, cmed, cp99, rt, effort_max, torque_tv, du_max, at_limit;
  int misses = 0;
};

/// "mean ± std" over the runs that did not diverge; "diverged" when none is left.
std::string pm(const Stat& s, int prec) {
  if (s.n == 0) return "diverged";
  std::ostringstream os;
  os << std::fixed << std::setprecision(prec) << s.mean << " ± " << s.std;
  return os.str();
}

}  // namespace

void check_wins_kinds(const std::vector<std::string>& kinds) {
  if (kinds.empty()) throw ConfigError("--controllers: must name at least one controller");
  // Results are grouped by scenario name and controller kind: each must be given once.
  for (std::size_t a = 0; a < kinds.size(); ++a)
    for (std::size_t b = 0; b < a; ++b)
      if (kinds[a] == kinds[b])
        throw ConfigError("--controllers: " + check::quote(kinds[a], 60) + " is given twice; name each controller once");
}

WinsResult run_wins(const WinsOptions& opt) {
  const std::vector<std::string>& kinds = opt.kinds;
  check_wins_kinds(kinds);
  std::vector<io::ScenarioFile> files;
  std::vector<QualitySettings> quality;
  for (const auto& path : opt.scenarios) {
    files.push_back(io::load_scenario(path));
    for (std::size_t b = 0; b + 1 < files.size(); ++b)
      if (files[b].scenario.name == files.back().scenario.name)
        throw ConfigError("-s " + check::quote(path, 80) + ": scenario name " + check::quote(files.back().scenario.name, 60) +
                          " is given twice (also " + check::quote(opt.scenarios[b], 80) +
                          "); results are grouped by name: give each scenario once, with a unique name");
    if (opt.adjust_scenario) opt.adjust_scenario(files.back());
    quality.push_back(io::read_quality_settings(files.back()));
    quality.back().band = files.back().scenario.band;
    // Fail early on a kind the factory does not know (or bad controller sections).
    for (const auto& k : kinds) (void)io::make_controller(k, files.back());
  }
  std::vector<ExperimentJob> jobs;
  const std::vector<std::uint64_t> seeds = seed_range(opt.seeds);
  std::vector<io::ControllerKind> parsed;
  for (const auto& k : kinds) parsed.push_back(io::parse_controller_kind(k, "--controllers"));
  for (const auto& f : files) {
    const auto fp = std::make_shared<const io::ScenarioFile>(f);  // one copy per scenario, shared
    for (std::size_t c = 0; c < kinds.size(); ++c)
      for (std::uint64_t seed : seeds)
        jobs.push_back(ExperimentJob{f.scenario, kinds[c], io::seeded_controller_factory(parsed[c], fp), seed});
  }
  ExperimentOptions eo;
  eo.workers = opt.workers;
  // Controllers that are not thread-safe (nmpc, nmpc+kf: Ipopt's MUMPS) are serialised by the
  // runner (Controller::thread_safe()), whatever their kind's spelling.
  if (!opt.quiet)
    eo.progress = [](const ExperimentProgress& p) {
      std::cerr << "\r" << p.done << "/" << p.total << " jobs, " << std::fixed << std::setprecision(0) << p.elapsed_s
                << " s" << std::flush;
      if (p.done == p.total) std::cerr << "\n";
    };
  const ExperimentResult res = run_experiment(jobs, eo);

  std::vector<Row> rows;
  for (std::size_t si = 0; si < files.size(); ++si) {
    const Scenario& sc = files[si].scenario;
    for (const auto& k : kinds) {
      std::vector<double> iae, band, lim, mx, off, conv, cmed, cp99, rt, emax, tv, dmax, atl;
      Row r;
      r.scenario = sc.name;
      r.controller = k;
      r.criterion = to_string(quality[si].criterion);
      for (const JobResult& j : res.runs) {
        if (j.scenario != sc.name || j.controller != k) continue;
        ++r.runs;
        if (!j.ok || j.diverged) {  // NaN metrics: counted, kept out of the statistics
          ++r.diverged;
          if (!j.ok) std::cerr << "r2r: warning: " << sc.name << " x " << k << " seed " << j.seed << " failed: " << j.error << "\n";
          continue;
        }
        const QualityMetrics q = quality_metrics(j.trajectory, sc.event_time, sc.dt, quality[si]);
        iae.push_back(j.metrics.mean_iae);
        band.push_back(static_cast<double>(q.band_steps));
        lim.push_back(static_cast<double>(q.limit_violations));
        mx.push_back(j.metrics.max_abs_deviation);  // = q.max_deviation (the max criterion)
        off.push_back(q.final_offset);
        conv.push_back(j.metrics.mean_convergence_time);
        cmed.push_back(1e3 * j.metrics.compute.median);
        cp99.push_back(1e3 * j.metrics.compute.p99);
        rt.push_back(sc.duration / j.wall_time_s);
        emax.push_back(j.metrics.effort_max);
        tv.push_back(j.metrics.mean_torque_tv);
        dmax.push_back(j.metrics.du_max);
        atl.push_back(static_cast<double>(j.metrics.torque_limit_steps));
        r.misses += j.metrics.compute.deadline_misses;
      }
      r.iae = summarize(iae);
      r.effort_max = summarize(emax);
      r.torque_tv = summarize(tv);
      r.du_max = summarize(dmax);
      r.at_limit = summarize(atl);
      r.band = summarize(band);
      r.limits = summarize(lim);
      r.maxdev = summarize(mx);
      r.offset = summarize(off);
      r.conv = summarize(conv);
      r.cmed = summarize(cmed);
      r.cp99 = summarize(cp99);
      r.rt = summarize(rt);
      rows.push_back(r);
    }
  }
  const std::string csv = (std::filesystem::path(opt.out) / "summary.csv").string(),
                    md = (std::filesystem::path(opt.out) / "tables.md").string();
  std::ostringstream c;
  c << std::setprecision(10);
  c << "scenario,controller,criterion,runs,diverged_runs,iae_mean,iae_std,band_steps_mean,band_steps_std,"
       "limit_violations_mean,limit_violations_std,max_abs_dev_mean,max_abs_dev_std,offset_mean,offset_std,conv_mean,conv_std,"
       "compute_median_ms,compute_p99_ms,deadline_misses,realtime_factor,effort_max_mean,effort_max_std,torque_tv_mean,"
       "torque_tv_std,du_max_mean,du_max_std,torque_limit_steps_mean,torque_limit_steps_std\n";
  // Every metric is over the runs that did not diverge (nan when none is left).
  const auto v = [](double x, const Stat& s) { return s.n == 0 ? std::numeric_limits<double>::quiet_NaN() : x; };
  for (const Row& r : rows)
    c << r.scenario << "," << r.controller << "," << r.criterion << "," << r.runs << "," << r.diverged << ","
      << v(r.iae.mean, r.iae) << "," << v(r.iae.std, r.iae) << "," << v(r.band.mean, r.band) << "," << v(r.band.std, r.band)
      << "," << v(r.limits.mean, r.limits) << "," << v(r.limits.std, r.limits) << "," << v(r.maxdev.mean, r.maxdev)
      << "," << v(r.maxdev.std, r.maxdev) << "," << v(r.offset.mean, r.offset) << "," << v(r.offset.std, r.offset)
      << "," << v(r.conv.mean, r.conv) << "," << v(r.conv.std, r.conv) << "," << v(r.cmed.mean, r.cmed) << ","
      << v(r.cp99.mean, r.cp99) << "," << r.misses << "," << v(r.rt.mean, r.rt) << "," << v(r.effort_max.mean, r.effort_max)
      << "," << v(r.effort_max.std, r.effort_max) << "," << v(r.torque_tv.mean, r.torque_tv) << ","
      << v(r.torque_tv.std, r.torque_tv) << "," << v(r.du_max.mean, r.du_max) << "," << v(r.du_max.std, r.du_max) << ","
      << v(r.at_limit.mean, r.at_limit) << "," << v(r.at_limit.std, r.at_limit) << "\n";
  std::ostringstream m;
  std::string cur;
  for (const Row& r : rows) {
    if (r.scenario != cur) {
      cur = r.scenario;
      m << "\n### " << cur << " (criterion: " << r.criterion << ", " << r.runs
        << " seeds; mean ± std over the runs that did not diverge)\n\n"
        << "| controller | diverged | IAE [N s] | band steps | limit violations | max abs dev [N] | offset [N] | conv. [s] | "
           "compute median / p99 [ms] | x real time | max\\|u-u_eq\\| [N m] | torque TV [N m] | du max [N m] | at limit [steps] |\n"
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    }
    m << "| " << r.controller << " | " << r.diverged << " | " << pm(r.iae, 3) << " | " << pm(r.band, 0) << " | "
      << pm(r.limits, 1) << " | " << pm(r.maxdev, 2) << " | " << pm(r.offset, 3) << " | " << pm(r.conv, 2) << " | ";
    if (r.cmed.n == 0)
      m << "diverged | diverged |";
    else
      m << std::fixed << std::setprecision(3) << r.cmed.mean << " / " << r.cp99.mean << " | " << std::setprecision(0)
        << r.rt.mean << " |";
    m << " " << pm(r.effort_max, 2) << " | " << pm(r.torque_tv, 1) << " | " << pm(r.du_max, 2) << " | " << pm(r.at_limit, 1)
      << " |\n";
  }
  // "+oracle" rows are labelled for what they are (docs/mppi.md "Hidden states").
  if (std::any_of(rows.begin(), rows.end(), [](const Row& r) { return io::parse_controller_kind(r.controller).oracle; }))
    m << "\nRows with `+oracle` read the plant's TRUE hidden states of the line effects (applied torque, slack "
         "virtual tension, rewind radius, backlash twist and motor speed) instead of reconstructing them: an upper "
         "bound that no real line has.\n";
  // The safe writer: temporary file + rename, inputs never overwritten, special files written
  // through, a failed write (disk full) an error.
  io::write_output_file(csv, c.str(), opt.scenarios, "--out");
  io::write_output_file(md, m.str(), opt.scenarios, "--out");
  if (!opt.quiet)
    std::cout << "wrote " << csv << " and " << md << " (" << res.runs.size() << " runs, " << std::fixed
              << std::setprecision(1) << res.wall_time_s << " s)\n";
  return WinsResult{csv, md, res.runs.size(), res.wall_time_s};
}

}  // namespace r2r::study
