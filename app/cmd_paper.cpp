// r2r paper: reruns section 5 of the paper (Tables 3-4, Figures 3-4) with the fair baselines.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>

#include "commands.hpp"
#include "paper_values.hpp"
#include "r2r/error.hpp"
#include "r2r/experiment.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/metrics.hpp"

namespace r2r::app {

namespace {

struct PaperOptions {
  int seeds = 10;
  std::string out = "out/paper";
  std::string scenario_dir = "scenarios";
  int workers = 0;
  std::optional<long> samples;
  bool no_plots = false;
  bool all_runs = true;
  int ess_iterations = 3;
  double target_ess = 300;
};

/// One controller configuration of the study.
struct Variant {
  std::string label;        ///< name in tables and files
  std::string kind;         ///< make_controller kind
  io::ControllerOverrides ov;
  std::string description;
};

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}
std::string pm(const Stat& s, const char* f = "%.2f") { return fmt(f, s.mean) + " ± " + fmt(f, s.std); }

// The paper's row a variant is compared with: "mppi_l1_ess" -> "mppi_l1".
std::string paper_label(const std::string& label) {
  const std::string suffix = "_ess";
  if (label.size() > suffix.size() && label.compare(label.size() - suffix.size(), suffix.size(), suffix) == 0)
    return label.substr(0, label.size() - suffix.size());
  return label;
}

ControllerFactory factory_for(const io::ScenarioFile& file, const Variant& v) {
  return [file, v](std::uint64_t seed) {
    io::ControllerOverrides ov = v.ov;
    ov.seed = seed;
    return io::make_controller(v.kind, file, ov);
  };
}

class Progress {
 public:
  explicit Progress(std::string phase) : phase_(std::move(phase)), tty_(isatty(STDERR_FILENO) != 0) {}
  void operator()(const ExperimentProgress& p) {
    if (p.total == 0) return;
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
  int last_ = -100;
};

ExperimentResult run_phase(const std::string& phase, std::vector<ExperimentJob> jobs, const PaperOptions& o) {
  ExperimentOptions eo;
  eo.workers = o.workers;
  auto prog = std::make_shared<Progress>(phase);
  eo.progress = [prog](const ExperimentProgress& p) { (*prog)(p); };
  return run_experiment(jobs, eo);
}

// Mean over seeds of the maximum torque amplitude |u - u_eq| (any roller, after the event).
double mean_amplitude(const ExperimentResult& r, const std::string& scenario, const std::string& label) {
  for (const auto& g : r.groups())
    if (g.scenario == scenario && g.controller == label) return g.stats.effort_max.mean;
  return NAN;
}

}  // namespace

void register_paper(CLI::App& app) {
  auto o = std::make_shared<PaperOptions>();
  CLI::App* sub = app.add_subcommand(
      "paper",
      "Reruns the paper's case studies (section 5.2 tension step, 5.3 speed-up) with LMPC, MPPI without\n"
      "and with the L1 term, plus the fair baselines (LMPC with the same Q unscaled, LMPC with the exact\n"
      "L1 term, decentralized PI) over several seeds with common random numbers. Prints Tables 3 and 4\n"
      "next to the paper's values and writes DIR/tables.md, DIR/summary.csv, DIR/runs/*.csv and the\n"
      "figures DIR/figure3.png, DIR/figure4.png (scripts/plot_paper.py, matplotlib).");
  sub->add_option("--seeds", o->seeds, "Noise seeds per scenario x controller")->check(CLI::Range(1, 1000))
      ->capture_default_str();
  sub->add_option("-o,--out", o->out, "Output directory")->capture_default_str();
  sub->add_option("--scenario-dir", o->scenario_dir,
                  "Directory holding paper-tension-step.toml and paper-speed-up.toml (controller settings included)")
      ->capture_default_str();
  sub->add_option("--workers", o->workers, "Parallel runs (0: all cores)")->check(CLI::Range(0, 256));
  sub->add_option("--samples", o->samples, "Override MPPI's K (default: the scenario's, 30000)")
      ->check(CLI::Range(1, 10000000));
  sub->add_option("--ess-iterations", o->ess_iterations, "Iterations per step of the *_ess MPPI variants")
      ->check(CLI::Range(1, 100))->capture_default_str();
  sub->add_option("--target-ess", o->target_ess, "Target effective sample size of the *_ess MPPI variants")
      ->check(CLI::PositiveNumber)->capture_default_str();
  sub->add_flag("--no-plots", o->no_plots, "Do not call the plotting script");
  sub->callback([o] {
    namespace fs = std::filesystem;
    const auto t_start = std::chrono::steady_clock::now();
    std::vector<io::ScenarioFile> files;
    for (const char* name : {"paper-tension-step", "paper-speed-up"})
      files.push_back(io::load_scenario((fs::path(o->scenario_dir) / (std::string(name) + ".toml")).string()));
    const std::vector<std::uint64_t> seeds = seed_range(o->seeds);

    io::ControllerOverrides mppi_ov;
    mppi_ov.samples = o->samples;
    std::vector<Variant> mppi_variants = {
        {"mppi", "mppi", mppi_ov, "MPPI without L1 (cost 14.A)"},
        {"mppi_l1", "mppi", mppi_ov, "MPPI with L1 (cost 14.B, q_L1 = 100 Q_11)"},
    };
    mppi_variants[0].ov.cost = "quadratic";
    mppi_variants[1].ov.cost = "quadratic+l1";
    // The MPPI this project recommends on this plant (docs/results.md): several iterations per step
    // and the temperature set each step for a target effective sample size.
    for (int k = 0; k < 2; ++k) {
      Variant v = mppi_variants[static_cast<std::size_t>(k)];
      v.label += "_ess";
      v.ov.iterations = o->ess_iterations;
      v.ov.target_ess = o->target_ess;
      v.description += ", " + std::to_string(o->ess_iterations) + " iterations/step, temperature for ESS = " +
                       fmt("%.0f", o->target_ess);
      mppi_variants.push_back(v);
    }

    // Phase 1: MPPI controllers.
    std::vector<ExperimentJob> jobs;
    for (const auto& f : files)
      for (const auto& v : mppi_variants)
        for (auto s : seeds) jobs.push_back({f.scenario, v.label, factory_for(f, v), s});
    ExperimentResult mppi_res = run_phase("MPPI runs", jobs, *o);

    // Phase 2: calibrate the LMPC's R so its maximum amplitude equals MPPI-without-L1's (paper, 5.1),
    // per scenario, by bisection on log(r_scale) over the first min(3, seeds) seeds.
    std::map<std::string, double> r_scale, target_amp, matched_amp;
    const std::vector<std::uint64_t> cal_seeds(seeds.begin(), seeds.begin() + std::min<std::size_t>(3, seeds.size()));
    for (const auto& f : files) {
      const std::string& sc = f.scenario.name;
      target_amp[sc] = mean_amplitude(mppi_res, sc, "mppi");
      auto amplitude_at = [&](double scale) {
        Variant v{"lmpc", "lmpc", {}, ""};
        v.ov.r_scale = scale;
        std::vector<ExperimentJob> cj;
        for (auto s : cal_seeds) cj.push_back({f.scenario, "lmpc", factory_for(f, v), s});
        ExperimentOptions eo;
        eo.workers = o->workers;
        eo.keep_trajectories = false;
        return mean_amplitude(run_experiment(cj, eo), sc, "lmpc");
      };
      double lo = std::log(1e-4), hi = std::log(1e4);  // amplitude falls as r_scale grows
      for (int it = 0; it < 30; ++it) {
        const double mid = 0.5 * (lo + hi);
        if (amplitude_at(std::exp(mid)) > target_amp[sc]) lo = mid; else hi = mid;
        if (hi - lo < 1e-3) break;
      }
      r_scale[sc] = std::exp(0.5 * (lo + hi));
      matched_amp[sc] = amplitude_at(r_scale[sc]);
      std::fprintf(stderr, "%s: LMPC R scaled by %.4g -> max amplitude %.2f N m (MPPI: %.2f N m)\n", sc.c_str(),
                   r_scale[sc], matched_amp[sc], target_amp[sc]);
    }

    // Phase 3: the baselines.
    std::vector<Variant> base_variants = {
        {"lmpc", "lmpc", {}, "LMPC, R scaled to MPPI's amplitude (the paper's baseline)"},
        {"lmpc_same_q", "lmpc", {}, "LMPC, same Q, Bryson R unscaled"},
        {"lmpc_l1", "lmpc-l1", {}, "LMPC with the exact L1 term (slack variables)"},
        {"pi", "pi", {}, "decentralized PI with feed-forward"},
    };
    jobs.clear();
    for (const auto& f : files)
      for (auto v : base_variants) {
        if (v.label == "lmpc") v.ov.r_scale = r_scale[f.scenario.name];
        for (auto s : seeds) jobs.push_back({f.scenario, v.label, factory_for(f, v), s});
      }
    ExperimentResult base_res = run_phase("baseline runs", jobs, *o);

    // Collect groups.
    std::vector<Variant> all_variants = base_variants;
    all_variants.insert(all_variants.begin() + 1, mppi_variants.begin(), mppi_variants.end());
    std::map<std::pair<std::string, std::string>, RunMetricsStats> stats;
    for (const ExperimentResult* r : {&mppi_res, &base_res})
      for (const auto& g : r->groups()) stats[{g.scenario, g.controller}] = g.stats;

    // Outputs: per-run CSVs, summary.csv, tables.md, figures.
    const fs::path out(o->out);
    fs::create_directories(out / "runs");
    io::CsvOptions copt;
    copt.closed_loop_columns = true;
    for (const ExperimentResult* r : {&mppi_res, &base_res})
      for (const auto& run : r->runs)
        io::write_trajectory_csv(
            (out / "runs" / (run.scenario + "__" + run.controller + "__seed" + std::to_string(run.seed) + ".csv")).string(),
            run.trajectory, copt);

    std::ostringstream csv;
    csv << "scenario,controller,span,convergence_time_s,max_deviation_pct,convergence_time_std,max_deviation_std,"
           "convergence_time_min,convergence_time_max,max_deviation_min,max_deviation_max,unsettled_runs,"
           "iae_mean,rms_deviation_mean,time_outside_band_mean,effort_max_mean,seeds\n";
    for (const auto& f : files)
      for (const auto& v : all_variants) {
        const auto& st = stats.at({f.scenario.name, v.label});
        for (const auto& sp : st.spans)
          csv << f.scenario.name << ',' << v.label << ',' << sp.span << ',' << sp.convergence_time.mean << ','
              << sp.max_deviation_pct.mean << ',' << sp.convergence_time.std << ',' << sp.max_deviation_pct.std << ','
              << sp.convergence_time.min << ',' << sp.convergence_time.max << ',' << sp.max_deviation_pct.min << ','
              << sp.max_deviation_pct.max << ',' << sp.unsettled_runs << ',' << sp.iae.mean << ','
              << sp.rms_deviation.mean << ',' << sp.time_outside_band.mean << ',' << sp.effort_max.mean << ','
              << st.runs << '\n';
      }
    io::write_file_atomic((out / "summary.csv").string(), csv.str());

    std::ostringstream md;
    md << "# Reproduction of the paper's case studies\n\n"
       << "Seeds: " << o->seeds << " (common random numbers: every controller of a seed sees the same plant noise). "
       << "Entries are mean ± standard deviation over seeds; the paper's value follows in brackets.\n\n";
    for (const auto& pt : paper_tables()) {
      const std::string sc = pt.scenario;
      md << "## " << pt.title << "\n\n";
      md << "LMPC: R scaled by " << fmt("%.4g", r_scale[sc]) << " so that its maximum torque amplitude ("
         << fmt("%.2f", matched_amp[sc]) << " N m) matches MPPI-without-L1's (" << fmt("%.2f", target_amp[sc])
         << " N m).\n\n";
      md << "| metric | controller | 1 | 2 | 3 | 4 | 5 | 6 | average |\n|---|---|---|---|---|---|---|---|---|\n";
      for (int which = 0; which < 2; ++which) {
        for (const auto& v : all_variants) {
          const auto& st = stats.at({sc, v.label});
          md << "| " << (which == 0 ? "convergence time (s)" : "max tension deviation (%)") << " | " << v.label << " |";
          const PaperRow* prow = nullptr;
          for (const auto& r : pt.rows)
            if (paper_label(v.label) == r.controller) prow = &r;
          for (std::size_t i = 0; i < st.spans.size(); ++i) {
            const auto& sp = st.spans[i];
            md << ' ' << pm(which == 0 ? sp.convergence_time : sp.max_deviation_pct);
            if (which == 0 && sp.unsettled_runs > 0) md << " (" << sp.unsettled_runs << " unsettled)";
            if (prow && i < 6)
              md << " [" << fmt("%.2f", which == 0 ? prow->convergence_time_s[i] : prow->max_deviation_pct[i]) << "]";
            md << " |";
          }
          md << ' ' << pm(which == 0 ? st.mean_convergence_time : st.mean_max_deviation_pct);
          if (v.label == "lmpc") md << " [" << fmt("%.2f", which == 0 ? pt.lmpc_avg_conv : pt.lmpc_avg_dev) << "]";
          if (v.label == "mppi_l1" || v.label == "mppi_l1_ess") md << " [" << fmt("%.2f", which == 0 ? pt.l1_avg_conv : pt.l1_avg_dev) << "]";
          md << " |\n";
        }
      }
      const auto& l = stats.at({sc, "lmpc"});
      md << "\nReductions versus the paper's LMPC (`lmpc`) of the average convergence time / average maximum "
            "deviation (paper, MPPI with L1: "
         << fmt("%.0f", reduction_pct(pt.l1_avg_conv, pt.lmpc_avg_conv)) << " % / "
         << fmt("%.0f", reduction_pct(pt.l1_avg_dev, pt.lmpc_avg_dev)) << " %; negative = worse):\n\n";
      for (const auto& v : all_variants) {
        if (v.label == "lmpc") continue;
        const auto& m1 = stats.at({sc, v.label});
        md << "- `" << v.label << "`: " << fmt("%.0f", reduction_pct(m1.mean_convergence_time.mean, l.mean_convergence_time.mean))
           << " % / " << fmt("%.0f", reduction_pct(m1.mean_max_deviation_pct.mean, l.mean_max_deviation_pct.mean)) << " %\n";
      }
      md << "\n";
      md << "| controller | IAE (N s) | RMS dev. (N) | time outside band (s) | max amplitude (N m) | step time median (ms) | p99 (ms) | deadline misses |\n"
            "|---|---|---|---|---|---|---|---|\n";
      for (const auto& v : all_variants) {
        const auto& st = stats.at({sc, v.label});
        md << "| " << v.label << " | " << pm(st.mean_iae, "%.3f") << " | " << pm(st.mean_rms_deviation, "%.3f")
           << " | " << pm(st.mean_time_outside_band) << " | " << pm(st.effort_max) << " | "
           << fmt("%.3f", 1e3 * st.compute_median.mean) << " | " << fmt("%.3f", 1e3 * st.compute_p99.mean) << " | "
           << fmt("%.1f", st.deadline_misses.mean) << " |\n";
      }
      md << "\n";
    }
    md << "Controllers:\n\n";
    for (const auto& v : all_variants) md << "- `" << v.label << "`: " << v.description << "\n";
    io::write_file_atomic((out / "tables.md").string(), md.str());
    std::cout << md.str();

    std::cout.flush();
    if (!o->no_plots) {
      const std::string cmd = "/usr/bin/python3 scripts/plot_paper.py --runs '" + (out / "runs").string() +
                              "' --out '" + out.string() + "'";
      if (std::system(cmd.c_str()) != 0)
        std::cerr << "r2r paper: warning: plotting failed (" << cmd << "); tables and CSVs are written\n";
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    std::cout << "wrote " << (out / "tables.md").string() << ", " << (out / "summary.csv").string() << ", "
              << (out / "runs").string() << "/ in " << fmt("%.0f", wall) << " s\n";
  });
}

}  // namespace r2r::app
