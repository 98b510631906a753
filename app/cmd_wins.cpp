// r2r wins: the "where does MPPI win" suite (docs/where-mppi-wins.md). Runs scenario files x
// controllers x seeds through the experiment runner (common random numbers), computes the paper's
// metrics and the quality criteria (include/r2r/quality.hpp) on the true state, and writes
// DIR/summary.csv (one row per scenario x controller) and DIR/tables.md (one table per scenario).
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "r2r/error.hpp"
#include "r2r/experiment.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/quality_config.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/quality.hpp"

namespace r2r::app {

namespace {

struct Row {
  std::string scenario, controller, criterion;
  int runs = 0;
  Stat l1, band, limits, maxdev, offset, conv, cmed, cp99, rt;
  int misses = 0;
};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

std::string pm(const Stat& s, int prec) {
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
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "wins",
      "Where MPPI wins: scenario files x controllers x seeds (common random numbers), the paper's metrics\n"
      "and the quality criteria (band steps, limit violations, max deviation, offset). Writes\n"
      "OUT/summary.csv and OUT/tables.md. See docs/where-mppi-wins.md.");
  sub->add_option("-s,--scenario", o->scenarios, "Scenario files (TOML)")->required();
  sub->add_option("-c,--controllers", o->controllers, "Comma-separated controller kinds (any of `r2r run`'s, '+kf' = with the estimator, '+drive' = knows [effects.drive], 'nmpc' = Ipopt offline bound)")
      ->capture_default_str();
  sub->add_option("--seeds", o->seeds, "Seeds 1..n")->check(CLI::Range(1, 1000))->capture_default_str();
  sub->add_option("--workers", o->workers, "Parallel jobs")->check(CLI::Range(1, 256))->capture_default_str();
  sub->add_option("-o,--out", o->out, "Output directory")->required();
  sub->callback([o] {
    const std::vector<std::string> kinds = split(o->controllers);
    if (kinds.empty()) throw ConfigError("--controllers: must name at least one controller");
    std::vector<io::ScenarioFile> files;
    std::vector<QualitySettings> quality;
    for (const auto& path : o->scenarios) {
      files.push_back(io::load_scenario(path));
      quality.push_back(io::read_quality_settings(files.back()));
      // Fail early on a kind the factory does not know (or bad controller sections).
      for (const auto& k : kinds) (void)io::make_controller(k, files.back(), {});
    }
    std::vector<ExperimentJob> jobs;
    const std::vector<std::uint64_t> seeds = seed_range(o->seeds);
    for (const auto& f : files)
      for (const auto& k : kinds)
        for (std::uint64_t seed : seeds) {
          const auto fp = std::make_shared<const io::ScenarioFile>(f);
          ControllerFactory make = [fp, k](std::uint64_t s) {
            io::ControllerOverrides ov;
            ov.seed = s;
            return io::make_controller(k, *fp, ov);
          };
          jobs.push_back(ExperimentJob{f.scenario, k, make, seed});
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
        std::vector<double> l1, band, lim, mx, off, conv, cmed, cp99, rt;
        Row r;
        r.scenario = sc.name;
        r.controller = k;
        r.criterion = to_string(quality[si].criterion);
        for (const JobResult& j : res.runs) {
          if (j.scenario != sc.name || j.controller != k || !j.ok) continue;
          const QualityMetrics q = quality_metrics(j.trajectory, sc.event_time, sc.dt, quality[si]);
          l1.push_back(q.l1);
          band.push_back(static_cast<double>(q.band_steps));
          lim.push_back(static_cast<double>(q.limit_violations));
          mx.push_back(q.max_deviation);
          off.push_back(q.final_offset);
          conv.push_back(j.metrics.mean_convergence_time);
          cmed.push_back(1e3 * j.metrics.compute.median);
          cp99.push_back(1e3 * j.metrics.compute.p99);
          rt.push_back(sc.duration / j.wall_time_s);
          r.misses += j.metrics.compute.deadline_misses;
        }
        r.runs = static_cast<int>(l1.size());
        r.l1 = summarize(l1);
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
    std::filesystem::create_directories(o->out);
    const std::string csv = o->out + "/summary.csv", md = o->out + "/tables.md";
    {
      std::ofstream c(csv);
      c << std::setprecision(10);
      c << "scenario,controller,criterion,runs,l1_mean,l1_std,band_steps_mean,band_steps_std,limit_violations_mean,"
           "limit_violations_std,max_dev_mean,max_dev_std,offset_mean,offset_std,conv_mean,conv_std,"
           "compute_median_ms,compute_p99_ms,deadline_misses,realtime_factor\n";
      for (const Row& r : rows)
        c << r.scenario << "," << r.controller << "," << r.criterion << "," << r.runs << "," << r.l1.mean << ","
          << r.l1.std << "," << r.band.mean << "," << r.band.std << "," << r.limits.mean << "," << r.limits.std << ","
          << r.maxdev.mean << "," << r.maxdev.std << "," << r.offset.mean << "," << r.offset.std << "," << r.conv.mean
          << "," << r.conv.std << "," << r.cmed.mean << "," << r.cp99.mean << "," << r.misses << "," << r.rt.mean
          << "\n";
      if (!c) throw std::runtime_error(csv + ": write failed");
    }
    {
      std::ofstream m(md);
      std::string cur;
      for (const Row& r : rows) {
        if (r.scenario != cur) {
          cur = r.scenario;
          m << "\n### " << cur << " (criterion: " << r.criterion << ", " << r.runs << " seeds)\n\n"
            << "| controller | L1 [N s] | band steps | limit violations | max dev [N] | offset [N] | conv. [s] | "
               "compute median / p99 [ms] | x real time |\n|---|---|---|---|---|---|---|---|---|\n";
        }
        m << "| " << r.controller << " | " << pm(r.l1, 2) << " | " << pm(r.band, 0) << " | " << pm(r.limits, 1)
          << " | " << pm(r.maxdev, 2) << " | " << pm(r.offset, 3) << " | " << pm(r.conv, 2) << " | " << std::fixed
          << std::setprecision(3) << r.cmed.mean << " / " << r.cp99.mean << " | " << std::setprecision(0)
          << r.rt.mean << " |\n";
      }
      if (!m) throw std::runtime_error(md + ": write failed");
    }
    std::cout << "wrote " << csv << " and " << md << " (" << res.runs.size() << " runs, " << std::fixed
              << std::setprecision(1) << res.wall_time_s << " s)\n";
  });
}

}  // namespace r2r::app
