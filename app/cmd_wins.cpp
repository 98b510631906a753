// r2r wins: the "where does MPPI win" suite (docs/where-mppi-wins.md). Runs scenario files x
// controllers x seeds through the experiment runner (common random numbers), computes the paper's
// metrics and the quality criteria (include/r2r/quality.hpp) on the true state, and writes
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

#include "cli_checks.hpp"
#include "summary.hpp"
#include "commands.hpp"
#include "r2r/error.hpp"
#include "r2r/experiment.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/output_file.hpp"
#include "r2r/io/quality_config.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/quality.hpp"

namespace r2r::app {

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

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

/// "mean ± std" over the runs that did not diverge; "diverged" when none is left.
std::string pm(const Stat& s, int prec) {
  if (s.n == 0) return "diverged";
  std::ostringstream os;
  os << std::fixed << std::setprecision(prec) << s.mean << " ± " << s.std;
  return os.str();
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
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "wins",
      "Where MPPI wins: scenario files x controllers x seeds (common random numbers), the paper's metrics\n"
      "and the quality criteria (band steps, limit violations, max deviation, offset). Writes\n"
      "OUT/summary.csv and OUT/tables.md. See docs/where-mppi-wins.md.");
  sub->add_option("-s,--scenario", o->scenarios, "Scenario files (TOML)")->required();
  sub->add_option("-c,--controllers", o->controllers, "Comma-separated controller kinds (any of `r2r run`'s, '+kf' = with the estimator, '+drive' = knows [effects.drive], '+effects' = models the scenario's [effects.*], '+oracle' = with +effects, the plant's true hidden states (an upper bound no real line has), '+startup' = the start-up-from-slack sequence, 'nmpc' = Ipopt offline bound)")
      ->capture_default_str();
  sub->add_option("--seeds", o->seeds, "Seeds 1..n")->check(CLI::Range(1, 1000))->capture_default_str();
  sub->add_option("--workers", o->workers, "Parallel jobs")->check(CLI::Range(1, 256))->capture_default_str();
  sub->add_option("-o,--out", o->out, "Output directory")->required();
  sub->add_option("--band", o->band, kBandFlagHelp);
  sub->callback([o] {
    const std::vector<std::string> kinds = split(o->controllers);
    if (kinds.empty()) throw ConfigError("--controllers: must name at least one controller");
    // Results are grouped by scenario name and controller kind: each must be given once.
    for (std::size_t a = 0; a < kinds.size(); ++a)
      for (std::size_t b = 0; b < a; ++b)
        if (kinds[a] == kinds[b])
          throw ConfigError("--controllers: " + check::quote(kinds[a], 60) + " is given twice; name each controller once");
    // The outputs: a directory (made if missing) whose summary.csv and tables.md are no input, no
    // FIFO without a reader etc. (io::write_output_file's rules), checked before any run.
    cli::check_output_directory(o->out, {"summary.csv", "tables.md"}, o->scenarios, "--out");
    std::vector<io::ScenarioFile> files;
    std::vector<QualitySettings> quality;
    for (const auto& path : o->scenarios) {
      files.push_back(io::load_scenario(path));
      for (std::size_t b = 0; b + 1 < files.size(); ++b)
        if (files[b].scenario.name == files.back().scenario.name)
          throw ConfigError("-s " + check::quote(path, 80) + ": scenario name " + check::quote(files.back().scenario.name, 60) +
                            " is given twice (also " + check::quote(o->scenarios[b], 80) +
                            "); results are grouped by name: give each scenario once, with a unique name");
      if (!o->band.empty()) set_band(files.back(), o->band);
      quality.push_back(io::read_quality_settings(files.back()));
      quality.back().band = files.back().scenario.band;
      // Fail early on a kind the factory does not know (or bad controller sections).
      for (const auto& k : kinds) (void)io::make_controller(k, files.back(), {});
    }
    std::vector<ExperimentJob> jobs;
    const std::vector<std::uint64_t> seeds = seed_range(o->seeds);
    std::vector<io::ControllerKind> parsed;
    for (const auto& k : kinds) parsed.push_back(io::parse_controller_kind(k, "--controllers"));
    for (const auto& f : files) {
      const auto fp = std::make_shared<const io::ScenarioFile>(f);  // one copy per scenario, shared
      for (std::size_t c = 0; c < kinds.size(); ++c)
        for (std::uint64_t seed : seeds)
          jobs.push_back(ExperimentJob{f.scenario, kinds[c], io::seeded_controller_factory(parsed[c], fp), seed});
    }
    ExperimentOptions eo;
    eo.workers = o->workers;
    // Controllers that are not thread-safe (nmpc, nmpc+kf: Ipopt's MUMPS) are serialised by the
    // runner (Controller::thread_safe()), whatever their kind's spelling.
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
    const std::string csv = (std::filesystem::path(o->out) / "summary.csv").string(),
                      md = (std::filesystem::path(o->out) / "tables.md").string();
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
    io::write_output_file(csv, c.str(), o->scenarios, "--out");
    io::write_output_file(md, m.str(), o->scenarios, "--out");
    std::cout << "wrote " << csv << " and " << md << " (" << res.runs.size() << " runs, " << std::fixed
              << std::setprecision(1) << res.wall_time_s << " s)\n";
  });
}

}  // namespace r2r::app
