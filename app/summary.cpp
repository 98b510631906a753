#include "summary.hpp"

#include <cstdio>
#include <utility>

#include "r2r/diagnostics.hpp"
#include "r2r/error.hpp"
#include "r2r/metrics.hpp"

namespace r2r::app {

void set_band(io::ScenarioFile& f, const std::string& text) {
  ToleranceBand b = parse_band(text, "--band");
  b.validate("--band", f.scenario.line.n());
  f.scenario.band = std::move(b);
}

std::vector<io::SectionValue> parse_set_flags(const std::vector<std::string>& items, const io::ControllerKind& kind) {
  std::vector<io::SectionValue> out;
  for (const std::string& item : items) {
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size())
      throw ConfigError("--set " + check::quote(item, 80) + ": must be [section.]key=value (e.g. pi.kp=0.3)");
    std::string name = item.substr(0, eq);
    const std::string value = item.substr(eq + 1);
    const std::size_t dot = name.rfind('.');
    std::string section;
    if (dot == std::string::npos) {
      section = io::section_of_key(name, kind, "--set " + name);
    } else {
      section = name.substr(0, dot);
      name = name.substr(dot + 1);
    }
    out.push_back({section, name, value});
  }
  return out;
}

void print_summary(std::ostream& os, const Scenario& sc, const Trajectory& tr, const std::string& label,
                   const TorqueBounds& limits) {
  char buf[256];
  os << sc.name << " (" << label << "), " << tr.steps() << " steps of " << sc.dt << " s\n";
  if (sc.event_time >= tr.t.back()) return;
  MetricOptions mo;
  mo.torque_limits = limits;
  const RunMetrics m = compute_metrics(tr, sc, mo);
  // Column names as in docs/metrics.md ("One name, one meaning"); the avg row holds the mean over
  // the spans of the averaged metrics and the max (or sum) over them of the others.
  os << "span  convergence[s]  max_dev[%]  IAE[N s]  max|u-u_eq|[N m]  max_abs_dev[N]  torque_tv[N m]  du_max[N m]"
        "  at_limit[steps]   (after the event at t = " << m.event_time << " s, band " << m.band_text << ")\n";
  for (const auto& s : m.spans) {
    std::snprintf(buf, sizeof buf, "%4d  %14.2f%s %10.2f  %8.3f  %16.2f  %14.3f  %14.2f  %11.2f  %15d\n", s.span,
                  s.convergence_time, s.settled ? " " : "*", s.max_deviation_pct, s.iae, s.effort_max,
                  s.max_abs_deviation, s.torque_tv, s.du_max, s.torque_limit_steps);
    os << buf;
  }
  std::snprintf(buf, sizeof buf, " avg  %14.2f  %10.2f  %8.3f  %16.2f  %14.3f  %14.2f  %11.2f  %15d\n",
                m.mean_convergence_time, m.mean_max_deviation_pct, m.mean_iae, m.effort_max, m.max_abs_deviation,
                m.mean_torque_tv, m.du_max, m.torque_limit_steps);
  os << buf;
  os << "(avg: mean over spans of convergence, max_dev, IAE and torque_tv; max over spans of max|u-u_eq|,\n"
        " max_abs_dev and du_max; at_limit: roller-steps at the controller's torque limits, summed)\n";
  if (m.unsettled_spans > 0) os << "(* never settled within the run)\n";
  std::snprintf(buf, sizeof buf, "step time: median %.3f ms, p99 %.3f ms, %d deadline misses, %d non-ok steps\n",
                1e3 * m.compute.median, 1e3 * m.compute.p99, m.compute.deadline_misses, m.compute.non_ok_status);
  os << buf;
  for (const RunFinding& f : run_findings(tr, m, limits)) os << "note: " << f.message << "\n";
}

}  // namespace r2r::app
