// The study report: summary.csv and tables.md, computed from a (complete) manifest only.
#include <cstdio>
#include <map>
#include <sstream>

#include "format.hpp"
#include "paper_values.hpp"
#include "r2r/error.hpp"
#include "r2r/study.hpp"

namespace r2r::study {

namespace {

std::string pm(const Stat& s, const char* f = "%.2f") { return fmt(f, s.mean) + " ± " + fmt(f, s.std); }

struct Group {
  RunMetricsStats stats;
  int diverged = 0;
};

/// Aggregates per (scenario, row), runs in seed order (the manifest's order).
std::map<std::pair<std::string, std::string>, Group> groups(const StudyManifest& m) {
  std::map<std::pair<std::string, std::string>, std::vector<const RunRecord*>> runs;
  for (const auto& r : m.runs) runs[{r.scenario, r.row}].push_back(&r);
  std::map<std::pair<std::string, std::string>, Group> g;
  for (const auto& scenario : m.scenarios)
    for (const auto& row : m.rows) {
      const std::string& sc = scenario.name;
      const auto it = runs.find({sc, row.label});
      if (it == runs.end()) throw ConfigError("study report: no runs of " + sc + " x " + row.label);
      std::vector<const RunMetrics*> met;
      Group& grp = g[{sc, row.label}];
      for (const RunRecord* r : it->second) {
        met.push_back(&r->metrics);
        grp.diverged += r->diverged ? 1 : 0;
      }
      grp.stats = aggregate(std::span<const RunMetrics* const>(met));
    }
  return g;
}

const PaperTable* paper_table(const std::string& scenario) {
  for (const auto& t : paper_tables())
    if (scenario == t.scenario) return &t;
  return nullptr;
}

std::string amplitude_sentence(const StudyManifest& m, const Calibration& c) {
  const bool paper = m.layout == "paper" && c.row == "lmpc";
  const ManifestRow* row = nullptr;
  for (const auto& r : m.rows)
    if (r.label == c.row) row = &r;
  const std::string ref = row ? row->match_amplitude : "";
  if (paper && ref == "mppi")
    return "LMPC: R scaled by " + fmt("%.4g", c.r_scale) + " so that its maximum torque amplitude (" +
           fmt("%.2f", c.matched_amplitude) + " N m) matches MPPI-without-L1's (" + fmt("%.2f", c.target_amplitude) +
           " N m).\n\n";
  return "`" + c.row + "`: R scaled by " + fmt("%.4g", c.r_scale) + " so that its maximum torque amplitude (" +
         fmt("%.2f", c.matched_amplitude) + " N m) matches `" + ref + "`'s (" + fmt("%.2f", c.target_amplitude) +
         " N m).\n\n";
}

}  // namespace

std::string summary_csv(const StudyManifest& m) {
  if (m.layout == "wins") return wins_summary_csv(m);
  const auto g = groups(m);
  std::ostringstream csv;
  csv << "scenario,controller,span,convergence_time_s,max_deviation_pct,convergence_time_std,max_deviation_std,"
         "convergence_time_min,convergence_time_max,max_deviation_min,max_deviation_max,unsettled_runs,"
         "iae_mean,rms_deviation_mean,time_outside_band_mean,effort_max_mean,seeds,diverged_runs,"
         "max_abs_dev_mean,torque_tv_mean,du_max_mean,torque_limit_steps_mean\n";
  for (const auto& scenario : m.scenarios)
    for (const auto& row : m.rows) {
      const std::string& sc = scenario.name;
      const Group& grp = g.at({sc, row.label});
      const RunMetricsStats& st = grp.stats;
      for (const auto& sp : st.spans)
        csv << sc << ',' << row.label << ',' << sp.span << ',' << sp.convergence_time.mean << ','
            << sp.max_deviation_pct.mean << ',' << sp.convergence_time.std << ',' << sp.max_deviation_pct.std << ','
            << sp.convergence_time.min << ',' << sp.convergence_time.max << ',' << sp.max_deviation_pct.min << ','
            << sp.max_deviation_pct.max << ',' << sp.unsettled_runs << ',' << sp.iae.mean << ','
            << sp.rms_deviation.mean << ',' << sp.time_outside_band.mean << ',' << sp.effort_max.mean << ','
            << st.runs << ',' << grp.diverged << ',' << sp.max_abs_deviation.mean << ',' << sp.torque_tv.mean << ','
            << sp.du_max.mean << ',' << sp.torque_limit_steps.mean << '\n';
    }
  return csv.str();
}

std::string tables_md(const StudyManifest& m) {
  if (m.layout == "wins") return wins_tables_md(m);
  const auto g = groups(m);
  const bool paper = m.layout == "paper";
  std::ostringstream md;
  md << "# " << m.title << "\n\n"
     << "Seeds: " << m.seeds << " (common random numbers: every controller of a seed sees the same plant noise). "
     << "Entries are mean ± standard deviation over seeds"
     << (paper ? "; the paper's value follows in brackets.\n\n" : ".\n\n");
  for (const auto& scenario : m.scenarios) {
    const std::string& sc = scenario.name;
    const PaperTable* pt = paper ? paper_table(sc) : nullptr;
    md << "## " << (pt ? std::string(pt->title) : sc) << "\n\n";
    for (const auto& c : m.calibrations)
      if (c.scenario == sc) md << amplitude_sentence(m, c);
    const std::size_t nspan = g.at({sc, m.rows.front().label}).stats.spans.size();
    md << "| metric | controller |";
    for (std::size_t i = 1; i <= nspan; ++i) md << ' ' << i << " |";
    md << " average |\n|---|---|";
    for (std::size_t i = 0; i <= nspan; ++i) md << "---|";
    md << '\n';
    for (int which = 0; which < 2; ++which) {
      for (const auto& row : m.rows) {
        const Group& grp = g.at({sc, row.label});
        const auto& st = grp.stats;
        md << "| " << (which == 0 ? "convergence time (s)" : "max tension deviation (%)") << " | " << row.label;
        if (grp.diverged > 0) md << " (" << grp.diverged << " diverged)";
        md << " |";
        const PaperRow* prow = nullptr;
        if (pt)
          for (const auto& r : pt->rows)
            if (row.paper_row == r.controller) prow = &r;
        for (std::size_t i = 0; i < st.spans.size(); ++i) {
          const auto& sp = st.spans[i];
          md << ' ' << pm(which == 0 ? sp.convergence_time : sp.max_deviation_pct);
          if (which == 0 && sp.unsettled_runs > 0) md << " (" << sp.unsettled_runs << " unsettled)";
          if (prow && i < 6)
            md << " [" << fmt("%.2f", which == 0 ? prow->convergence_time_s[i] : prow->max_deviation_pct[i]) << "]";
          md << " |";
        }
        md << ' ' << pm(which == 0 ? st.mean_convergence_time : st.mean_max_deviation_pct);
        if (pt && row.paper_row == "lmpc") md << " [" << fmt("%.2f", which == 0 ? pt->lmpc_avg_conv : pt->lmpc_avg_dev) << "]";
        if (pt && row.paper_row == "mppi_l1") md << " [" << fmt("%.2f", which == 0 ? pt->l1_avg_conv : pt->l1_avg_dev) << "]";
        md << " |\n";
      }
    }
    if (!m.baseline.empty()) {
      const auto& l = g.at({sc, m.baseline}).stats;
      if (pt)
        md << "\nReductions versus the paper's LMPC (`" << m.baseline
           << "`) of the average convergence time / average maximum deviation (paper, MPPI with L1: "
           << fmt("%.0f", reduction_pct(pt->l1_avg_conv, pt->lmpc_avg_conv)) << " % / "
           << fmt("%.0f", reduction_pct(pt->l1_avg_dev, pt->lmpc_avg_dev)) << " %; negative = worse):\n\n";
      else
        md << "\nReductions versus `" << m.baseline
           << "` of the average convergence time / average maximum deviation (negative = worse):\n\n";
      for (const auto& row : m.rows) {
        if (row.label == m.baseline) continue;
        const auto& m1 = g.at({sc, row.label}).stats;
        md << "- `" << row.label << "`: " << fmt("%.0f", reduction_pct(m1.mean_convergence_time.mean, l.mean_convergence_time.mean))
           << " % / " << fmt("%.0f", reduction_pct(m1.mean_max_deviation_pct.mean, l.mean_max_deviation_pct.mean)) << " %\n";
      }
    }
    md << "\n";
    md << "| controller | IAE (N s) | RMS dev. (N) | time outside band (s) | max amplitude (N m) | step time median (ms) | p99 (ms) | deadline misses |\n"
          "|---|---|---|---|---|---|---|---|\n";
    for (const auto& row : m.rows) {
      const auto& st = g.at({sc, row.label}).stats;
      md << "| " << row.label << " | " << pm(st.mean_iae, "%.3f") << " | " << pm(st.mean_rms_deviation, "%.3f")
         << " | " << pm(st.mean_time_outside_band) << " | " << pm(st.effort_max) << " | "
         << fmt("%.3f", 1e3 * st.compute_median.mean) << " | " << fmt("%.3f", 1e3 * st.compute_p99.mean) << " | "
         << fmt("%.1f", st.deadline_misses.mean) << " |\n";
    }
    md << "\n";
    // Torque activity (docs/metrics.md): a table of its own, so the one above keeps its columns.
    md << "| controller | torque TV per roller (N m) | largest change per period (N m) | roller-steps at the torque limit | max abs dev (N) |\n"
          "|---|---|---|---|---|\n";
    for (const auto& row : m.rows) {
      const auto& st = g.at({sc, row.label}).stats;
      md << "| " << row.label << " | " << pm(st.mean_torque_tv, "%.1f") << " | " << pm(st.du_max) << " | "
         << pm(st.torque_limit_steps, "%.1f") << " | " << pm(st.max_abs_deviation, "%.3f") << " |\n";
    }
    md << "\n";
  }
  int diverged = 0;
  for (const auto& [key, grp] : g) diverged += grp.diverged;
  if (diverged > 0) {
    md << "Diverged runs (non-finite states; their metrics are not meaningful):\n\n";
    for (const auto& sc : m.scenarios)
      for (const auto& row : m.rows)
        if (const int d = g.at({sc.name, row.label}).diverged; d > 0)
          md << "- " << sc.name << " x `" << row.label << "`: " << d << " of " << g.at({sc.name, row.label}).stats.runs << "\n";
    md << "\n";
  }
  md << "Controllers:\n\n";
  for (const auto& row : m.rows) md << "- `" << row.label << "`: " << row.description << "\n";
  return md.str();
}

}  // namespace r2r::study
