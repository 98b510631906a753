// `r2r wins` as a layout of the study (include/r2r/study.hpp; docs/where-mppi-wins.md): scenario
// files x controller kinds x seeds become a suite (layout "wins", one row per kind) that run_suite
// runs like any other (plan, seeded factory, runner, staging, manifest, shards); the layout's report
// is one summary.csv row per scenario x controller and one table per scenario: the paper's metrics
// and the quality criteria (include/r2r/quality.hpp) on the true state, from the manifest alone.
#include <algorithm>
#include <cstddef>
#include <iomanip>
#include <iterator>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/study.hpp"

namespace r2r::study {

namespace {

struct WinsRow {
  std::string scenario, controller, criterion;
  int runs = 0;      ///< every seed's run
  int diverged = 0;  ///< runs whose states became non-finite: not in the statistics
  // Names and meanings as in docs/metrics.md ("One name, one meaning"): iae = IAE per span (mean over
  // the spans), max_abs_dev = max |T - T_ref| over rows and spans [N], torque_tv = total variation per
  // roller (mean over rollers), du_max = largest change within one period, torque_limit_steps =
  // roller-steps at the controller's torque limits, effort_max = max |u - u_eq| over rollers.
  Stat iae, band, limits, maxdev, offset, conv, cmed, cp99, rt, effort_max, torque_tv, du_max, at_limit;
  int misses = 0;
};

/// "mean ± std" with prec decimals over the runs that did not diverge; "diverged" when none is left.
std::string pm_fixed(const Stat& s, int prec) {
  if (s.n == 0) return "diverged";
  std::ostringstream os;
  os << std::fixed << std::setprecision(prec) << s.mean << " ± " << s.std;
  return os.str();
}

/// Each statistic of a wins row and the value of one (not diverged) run that it summarises.
struct WinsColumn {
  Stat WinsRow::*stat;
  double (*of)(const RunRecord& run, const ManifestScenario& sc);
};
const WinsColumn kWinsColumns[] = {
    {&WinsRow::iae, [](const RunRecord& j, const ManifestScenario&) { return j.metrics.mean_iae; }},
    {&WinsRow::band, [](const RunRecord& j, const ManifestScenario&) { return static_cast<double>(j.quality.band_steps); }},
    {&WinsRow::limits, [](const RunRecord& j, const ManifestScenario&) { return static_cast<double>(j.quality.limit_violations); }},
    // = quality.max_deviation (the max criterion)
    {&WinsRow::maxdev, [](const RunRecord& j, const ManifestScenario&) { return j.metrics.max_abs_deviation; }},
    {&WinsRow::offset, [](const RunRecord& j, const ManifestScenario&) { return j.quality.final_offset; }},
    {&WinsRow::conv, [](const RunRecord& j, const ManifestScenario&) { return j.metrics.mean_convergence_time; }},
    {&WinsRow::cmed, [](const RunRecord& j, const ManifestScenario&) { return 1e3 * j.metrics.compute.median; }},
    {&WinsRow::cp99, [](const RunRecord& j, const ManifestScenario&) { return 1e3 * j.metrics.compute.p99; }},
    {&WinsRow::rt, [](const RunRecord& j, const ManifestScenario& sc) { return sc.duration / j.wall_time_s; }},
    {&WinsRow::effort_max, [](const RunRecord& j, const ManifestScenario&) { return j.metrics.effort_max; }},
    {&WinsRow::torque_tv, [](const RunRecord& j, const ManifestScenario&) { return j.metrics.mean_torque_tv; }},
    {&WinsRow::du_max, [](const RunRecord& j, const ManifestScenario&) { return j.metrics.du_max; }},
    {&WinsRow::at_limit, [](const RunRecord& j, const ManifestScenario&) { return static_cast<double>(j.metrics.torque_limit_steps); }},
};

/// One row per scenario x controller (manifest order), over its runs in seed order.
std::vector<WinsRow> wins_rows(const StudyManifest& m) {
  std::map<std::pair<std::string, std::string>, std::vector<const RunRecord*>> runs;
  for (const auto& r : m.runs) runs[{r.scenario, r.row}].push_back(&r);
  std::vector<WinsRow> rows;
  for (const ManifestScenario& sc : m.scenarios)
    for (const ManifestRow& mr : m.rows) {
      std::vector<std::vector<double>> values(std::size(kWinsColumns));
      WinsRow r;
      r.scenario = sc.name;
      r.controller = mr.label;
      r.criterion = sc.criterion;
      const auto it = runs.find({sc.name, mr.label});
      if (it == runs.end()) throw ConfigError("wins report: no runs of " + sc.name + " x " + mr.label);
      for (const RunRecord* j : it->second) {
        ++r.runs;
        if (j->diverged) {  // NaN metrics: counted, kept out of the statistics
          ++r.diverged;
          continue;
        }
        for (std::size_t c = 0; c < std::size(kWinsColumns); ++c) values[c].push_back(kWinsColumns[c].of(*j, sc));
        r.misses += j->metrics.compute.deadline_misses;
      }
      for (std::size_t c = 0; c < std::size(kWinsColumns); ++c) r.*(kWinsColumns[c].stat) = summarize(values[c]);
      rows.push_back(r);
    }
  return rows;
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

io::Suite wins_suite(const WinsOptions& opt) {
  check_wins_kinds(opt.kinds);
  io::Suite suite;
  suite.name = "wins";
  suite.title = "Where MPPI wins";
  suite.seeds = opt.seeds;
  suite.layout = "wins";
  for (const auto& path : opt.scenarios) {
    io::SuiteScenario ss;
    ss.where = "-s " + check::quote(path, 80);
    ss.path = path;
    ss.file = io::load_scenario(path);
    const std::string& name = ss.file.scenario.name;
    for (std::size_t b = 0; b < suite.scenarios.size(); ++b)
      if (suite.scenarios[b].file.scenario.name == name)
        throw ConfigError(ss.where + ": scenario name " + check::quote(name, 60) + " is given twice (also " +
                          check::quote(opt.scenarios[b], 80) +
                          "); results are grouped by name: give each scenario once, with a unique name");
    // The name is part of the run files' names (as in a suite).
    if (const std::string rule = io::file_component_rule(name); !rule.empty())
      throw ConfigError(ss.where + ": scenario name " + check::quote(name, 60) + ": " + rule);
    if (opt.adjust_scenario) opt.adjust_scenario(ss.file);
    suite.scenarios.push_back(std::move(ss));
  }
  for (const auto& k : opt.kinds) {
    io::SuiteRow row;
    row.where = "--controllers";
    row.label = k;  // the kind, as given: the controller column
    row.kind = k;
    row.parsed = io::parse_controller_kind(k, "--controllers");
    row.description = k;
    if (const std::string rule = io::file_component_rule(k); !rule.empty())
      throw ConfigError("--controllers: " + check::quote(k, 60) + ": " + rule);
    suite.rows.push_back(std::move(row));
  }
  return suite;
}

StudyResult run_wins(const WinsOptions& opt) {
  StudyOptions so;
  so.out = opt.out;
  so.workers = opt.workers;
  so.shard = opt.shard;
  so.quiet = opt.quiet;
  so.overrides_note = opt.adjust_note;
  // Controllers that are not thread-safe (nmpc, nmpc+kf: Ipopt's MUMPS) are serialised by the
  // runner (Controller::thread_safe()), whatever their kind's spelling.
  return run_suite(wins_suite(opt), so);
}

std::string wins_summary_csv(const StudyManifest& m) {
  const std::vector<WinsRow> rows = wins_rows(m);
  std::ostringstream c;
  c << std::setprecision(10);
  c << "scenario,controller,criterion,runs,diverged_runs,iae_mean,iae_std,band_steps_mean,band_steps_std,"
       "limit_violations_mean,limit_violations_std,max_abs_dev_mean,max_abs_dev_std,offset_mean,offset_std,conv_mean,conv_std,"
       "compute_median_ms,compute_p99_ms,deadline_misses,realtime_factor,effort_max_mean,effort_max_std,torque_tv_mean,"
       "torque_tv_std,du_max_mean,du_max_std,torque_limit_steps_mean,torque_limit_steps_std\n";
  // Every metric is over the runs that did not diverge (nan when none is left).
  const auto v = [](double x, const Stat& s) { return s.n == 0 ? std::numeric_limits<double>::quiet_NaN() : x; };
  for (const WinsRow& r : rows)
    c << r.scenario << "," << r.controller << "," << r.criterion << "," << r.runs << "," << r.diverged << ","
      << v(r.iae.mean, r.iae) << "," << v(r.iae.std, r.iae) << "," << v(r.band.mean, r.band) << "," << v(r.band.std, r.band)
      << "," << v(r.limits.mean, r.limits) << "," << v(r.limits.std, r.limits) << "," << v(r.maxdev.mean, r.maxdev)
      << "," << v(r.maxdev.std, r.maxdev) << "," << v(r.offset.mean, r.offset) << "," << v(r.offset.std, r.offset)
      << "," << v(r.conv.mean, r.conv) << "," << v(r.conv.std, r.conv) << "," << v(r.cmed.mean, r.cmed) << ","
      << v(r.cp99.mean, r.cp99) << "," << r.misses << "," << v(r.rt.mean, r.rt) << "," << v(r.effort_max.mean, r.effort_max)
      << "," << v(r.effort_max.std, r.effort_max) << "," << v(r.torque_tv.mean, r.torque_tv) << ","
      << v(r.torque_tv.std, r.torque_tv) << "," << v(r.du_max.mean, r.du_max) << "," << v(r.du_max.std, r.du_max) << ","
      << v(r.at_limit.mean, r.at_limit) << "," << v(r.at_limit.std, r.at_limit) << "\n";
  return c.str();
}

std::string wins_tables_md(const StudyManifest& m) {
  const std::vector<WinsRow> rows = wins_rows(m);
  std::ostringstream md;
  std::string cur;
  for (const WinsRow& r : rows) {
    if (r.scenario != cur) {
      cur = r.scenario;
      md << "\n### " << cur << " (criterion: " << r.criterion << ", " << r.runs
        << " seeds; mean ± std over the runs that did not diverge)\n\n"
        << "| controller | diverged | IAE [N s] | band steps | limit violations | max abs dev [N] | offset [N] | conv. [s] | "
           "compute median / p99 [ms] | x real time | max\\|u-u_eq\\| [N m] | torque TV [N m] | du max [N m] | at limit [steps] |\n"
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    }
    md << "| " << r.controller << " | " << r.diverged << " | " << pm_fixed(r.iae, 3) << " | " << pm_fixed(r.band, 0) << " | "
      << pm_fixed(r.limits, 1) << " | " << pm_fixed(r.maxdev, 2) << " | " << pm_fixed(r.offset, 3) << " | " << pm_fixed(r.conv, 2) << " | ";
    if (r.cmed.n == 0)
      md << "diverged | diverged |";
    else
      md << std::fixed << std::setprecision(3) << r.cmed.mean << " / " << r.cp99.mean << " | " << std::setprecision(0)
        << r.rt.mean << " |";
    md << " " << pm_fixed(r.effort_max, 2) << " | " << pm_fixed(r.torque_tv, 1) << " | " << pm_fixed(r.du_max, 2) << " | " << pm_fixed(r.at_limit, 1)
      << " |\n";
  }
  // "+oracle" rows are labelled for what they are (docs/mppi.md "Hidden states").
  // (A suite's label need not be a kind: only labels that are +oracle kinds, as `r2r wins` gives.)
  const auto oracle = [](const WinsRow& r) {
    try {
      return io::parse_controller_kind(r.controller).oracle;
    } catch (const ConfigError&) {
      return false;
    }
  };
  if (std::any_of(rows.begin(), rows.end(), oracle))
    md << "\nRows with `+oracle` read the plant's TRUE hidden states of the line effects (applied torque, slack "
         "virtual tension, rewind radius, backlash twist and motor speed) instead of reconstructing them: an upper "
         "bound that no real line has.\n";
  return md.str();
}

}  // namespace r2r::study
