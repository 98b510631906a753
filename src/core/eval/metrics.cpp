// Performance metrics of a run (paper section 5.2, Tables 3-4) and their aggregation over seeds.
// The rules are documented in docs/metrics.md; keep the two in step.
#include "r2r/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "r2r/error.hpp"
#include "eval/limit_of.hpp"

namespace r2r {

void MetricOptions::validate() const {
  if (band) band->validate("metrics.band", 0);
  if (event_time) check::finite("metrics.event_time", *event_time);
  if (dt) check::positive("metrics.dt", *dt);
  if (deadline) check::positive("metrics.deadline", *deadline);
  check::non_negative("metrics.step_tolerance", step_tolerance);
}

namespace {

std::string dims(Eigen::Index r, Eigen::Index c) { return std::to_string(r) + " x " + std::to_string(c); }

void check_shape(const char* field, const Eigen::MatrixXd& m, Eigen::Index rows, Eigen::Index cols) {
  if (m.rows() != rows || m.cols() != cols)
    throw ConfigError(std::string("trajectory.") + field + ": is " + dims(m.rows(), m.cols()) + ", must be " +
                      dims(rows, cols));
}

void validate_trajectory(const Trajectory& tr, const LineModel& model) {
  const int steps = tr.steps();
  if (steps < 1) throw ConfigError("trajectory.t: is empty, must have at least 1 row");
  if (tr.n != model.n())
    throw ConfigError("trajectory.n = " + std::to_string(tr.n) + ": must match the line's N = " +
                      std::to_string(model.n()));
  check_shape("x", tr.x, steps, 2 * tr.n);
  check_shape("u", tr.u, steps, tr.n);
  check_shape("x_ref", tr.x_ref, steps, 2 * tr.n);
  if (!tr.compute_time_s.empty() && static_cast<int>(tr.compute_time_s.size()) != steps)
    throw ConfigError("trajectory.compute_time_s: has " + std::to_string(tr.compute_time_s.size()) +
                      " entries, must be empty or have " + std::to_string(steps));
  if (!tr.status.empty() && static_cast<int>(tr.status.size()) != steps)
    throw ConfigError("trajectory.status: has " + std::to_string(tr.status.size()) +
                      " entries, must be empty or have " + std::to_string(steps));
  for (int k = 1; k < steps; ++k)
    if (!(tr.t[static_cast<std::size_t>(k)] > tr.t[static_cast<std::size_t>(k - 1)]))
      check::fail("trajectory.t[" + std::to_string(k) + "]", tr.t[static_cast<std::size_t>(k)],
                  "must be > t[" + std::to_string(k - 1) + "] (increasing)");
}

using eval_detail::limit_of;  // eval/limit_of.hpp
// At or beyond a limit, with the relative tolerance of run_findings' saturation count (1e-9).
bool at_or_below(double u, double lo) { return std::isfinite(lo) && u <= lo + 1e-9 * std::max(1.0, std::abs(lo)); }
bool at_or_above(double u, double hi) { return std::isfinite(hi) && u >= hi - 1e-9 * std::max(1.0, std::abs(hi)); }

void check_limits(const TorqueBounds& b, int n) {
  const auto one = [n](const char* field, const std::vector<double>& v) {
    if (!v.empty() && v.size() != 1 && static_cast<int>(v.size()) != n)
      throw ConfigError(std::string("metrics.torque_limits.") + field + ": has " + std::to_string(v.size()) +
                        " entries, must have 0, 1 or N = " + std::to_string(n));
    for (std::size_t i = 0; i < v.size(); ++i)
      if (std::isnan(v[i]))
        check::fail(std::string("metrics.torque_limits.") + field + "[" + std::to_string(i) + "]", v[i], "must not be NaN");
  };
  one("lo", b.lo);
  one("hi", b.hi);
}

// |x| as the denominator of a percentage; rows with a zero reference have no percentage.
bool has_pct(double ref) { return std::abs(ref) > 0.0; }

SpanMetrics span_metrics(const Trajectory& tr, const Eigen::MatrixXd& u_eq, int i, int k_e, double t_e,
                         double dt, const MetricOptions& opt) {
  const int steps = tr.steps();
  SpanMetrics m;
  m.span = i + 1;
  auto err = [&](int k) { return tr.x(k, i) - tr.x_ref(k, i); };  // [N] T_i - T_ref_i
  auto ref = [&](int k) { return tr.x_ref(k, i); };               // [N]
  const ToleranceBand& band = *opt.band;  // set by compute_metrics
  auto outside = [&](int k) { return band.outside(i, err(k), ref(k)); };

  // Convergence time: from t_e until the first sample after the last one outside the band.
  int last_out = -1;
  int out_count = 0;
  for (int k = k_e; k < steps; ++k) {
    if (outside(k)) {
      last_out = k;
      ++out_count;
      if (k == 0 || !outside(k - 1)) ++m.band_exits;
    }
  }
  if (last_out < 0) {
    m.convergence_time = 0.0;
  } else if (last_out == steps - 1) {
    m.settled = false;
    m.convergence_time = tr.t[static_cast<std::size_t>(steps - 1)] + dt - t_e;  // to the end of the run
  } else {
    m.convergence_time = tr.t[static_cast<std::size_t>(last_out + 1)] - t_e;
  }
  m.time_outside_band = out_count * dt;

  // Deviation statistics over the window.
  double sum_abs = 0.0, sum_sq = 0.0, max_abs = 0.0, max_pct = 0.0;
  for (int k = k_e; k < steps; ++k) {
    const double e = err(k);
    sum_abs += std::abs(e);
    sum_sq += e * e;
    max_abs = std::max(max_abs, std::abs(e));
    if (has_pct(ref(k))) max_pct = std::max(max_pct, 100.0 * std::abs(e) / std::abs(ref(k)));
  }
  const int w = steps - k_e;
  m.iae = sum_abs * dt;
  m.rms_deviation = std::sqrt(sum_sq / w);
  m.max_abs_deviation = max_abs;

  // Stepped span: overshoot beyond the new set-point, in the direction of the step, once the
  // reference has reached its final value (and stays there).
  const double ref_before = ref(k_e > 0 ? k_e - 1 : 0);
  const double ref_final = ref(steps - 1);
  m.step = ref_final - ref_before;
  m.stepped = std::abs(m.step) > opt.step_tolerance;
  if (m.stepped) {
    const double s = m.step > 0.0 ? 1.0 : -1.0;
    int k_s = steps - 1;
    while (k_s - 1 >= k_e && std::abs(ref(k_s - 1) - ref_final) <= opt.step_tolerance) --k_s;
    double overshoot = 0.0;
    for (int k = k_s; k < steps; ++k)
      if (has_pct(ref(k))) overshoot = std::max(overshoot, 100.0 * s * err(k) / std::abs(ref(k)));
    m.max_deviation_pct = overshoot;  // >= 0
  } else {
    m.max_deviation_pct = max_pct;
  }

  // Control effort of roller i relative to the reference's equilibrium torque.
  double sum_eff_sq = 0.0, max_eff = 0.0, sum_du_sq = 0.0;
  for (int k = k_e; k < steps; ++k) {
    const double d = tr.u(k, i) - u_eq(k, i);
    sum_eff_sq += d * d;
    max_eff = std::max(max_eff, std::abs(d));
    if (k > k_e) {
      const double du = tr.u(k, i) - tr.u(k - 1, i);
      sum_du_sq += du * du;
    }
  }
  m.effort_rms = std::sqrt(sum_eff_sq / w);
  m.effort_max = max_eff;
  m.du_rms = w > 1 ? std::sqrt(sum_du_sq / (w - 1)) : 0.0;

  // Torque activity: the change applied at every window row (the first one included, from the row
  // before the event), and the rows at or beyond a torque limit.
  const double lo = limit_of(opt.torque_limits.lo, i), hi = limit_of(opt.torque_limits.hi, i);
  for (int k = k_e; k < steps; ++k) {
    if (k >= 1) {
      const double du = std::abs(tr.u(k, i) - tr.u(k - 1, i));
      m.torque_tv += du;
      m.du_max = std::max(m.du_max, du);
    }
    if (at_or_below(tr.u(k, i), lo) || at_or_above(tr.u(k, i), hi)) ++m.torque_limit_steps;
  }
  return m;
}

ComputeTimeStats compute_stats(const Trajectory& tr, double deadline) {
  ComputeTimeStats c;
  c.deadline = deadline;
  for (ControlStatus s : tr.status)
    if (s != ControlStatus::kOk) ++c.non_ok_status;
  if (tr.compute_time_s.empty()) return c;
  const std::vector<double>& v = tr.compute_time_s;
  c.steps = static_cast<int>(v.size());
  double sum = 0.0;
  for (double x : v) {
    sum += x;
    c.max = std::max(c.max, x);
    if (x > deadline) ++c.deadline_misses;
  }
  c.mean = sum / c.steps;
  c.median = percentile(v, 0.5);
  c.p99 = percentile(v, 0.99);
  c.miss_fraction = static_cast<double>(c.deadline_misses) / c.steps;
  return c;
}

// A diverged run has no deviation, effort or convergence figures: NaN, and every span unsettled
// (comparisons with NaN are false, so the plain formulas would report a perfect run).
void mark_diverged(RunMetrics& r) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (SpanMetrics& s : r.spans) {
    s.convergence_time = nan;
    s.settled = false;
    s.max_deviation_pct = nan;
    s.max_abs_deviation = nan;
    s.iae = nan;
    s.rms_deviation = nan;
    s.time_outside_band = nan;
    s.effort_rms = nan;
    s.effort_max = nan;
    s.du_rms = nan;
    s.torque_tv = nan;
    s.du_max = nan;
  }
  r.mean_convergence_time = r.mean_max_deviation_pct = r.mean_iae = r.mean_rms_deviation = nan;
  r.mean_time_outside_band = r.mean_effort_rms = r.effort_max = nan;
  r.max_abs_deviation = r.mean_torque_tv = r.du_max = nan;
  r.unsettled_spans = static_cast<int>(r.spans.size());
}

}  // namespace

RunMetrics compute_metrics(const Trajectory& tr, const LineModel& model, const MetricOptions& opt) {
  opt.validate();
  validate_trajectory(tr, model);
  check_limits(opt.torque_limits, tr.n);
  const int steps = tr.steps();
  const int n = tr.n;

  double dt = 0.0;
  if (opt.dt) {
    dt = *opt.dt;
  } else if (steps >= 2) {
    dt = (tr.t.back() - tr.t.front()) / (steps - 1);
  } else {
    throw ConfigError("metrics.dt: not set and the trajectory has a single row; set it");
  }
  const double t_e = opt.event_time.value_or(0.0);
  // First row at or after the event (tolerance for t_k = k dt rounding).
  const double tol = 1e-6 * dt;
  int k_e = 0;
  while (k_e < steps && tr.t[static_cast<std::size_t>(k_e)] < t_e - tol) ++k_e;
  if (k_e >= steps)
    check::fail("metrics.event_time", t_e,
                "must be <= the trajectory's last time t = " + check::fmt(tr.t.back()));

  // Equilibrium torque of the reference per row (eq. 2 at rest: u = f v / R + R (T_i - T_{i+1})).
  Eigen::MatrixXd u_eq(steps, n);
  for (int k = 0; k < steps; ++k) {
    const Eigen::VectorXd T = tr.x_ref.row(k).head(n).transpose();
    const Eigen::VectorXd v = tr.x_ref.row(k).tail(n).transpose();
    u_eq.row(k) = model.equilibrium_torque(T, v).transpose();
  }

  MetricOptions o = opt;
  if (!o.band) o.band = ToleranceBand{};
  o.band->validate("metrics.band", n);
  RunMetrics r;
  r.event_time = t_e;
  r.band = o.band->uniform_newtons() ? o.band->width[0] : std::numeric_limits<double>::quiet_NaN();
  r.band_text = o.band->text();
  r.dt = dt;
  r.window_steps = steps - k_e;
  r.spans.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) r.spans.push_back(span_metrics(tr, u_eq, i, k_e, t_e, dt, o));
  for (const SpanMetrics& s : r.spans) {
    r.mean_convergence_time += s.convergence_time / n;
    r.mean_max_deviation_pct += s.max_deviation_pct / n;
    r.mean_iae += s.iae / n;
    r.mean_rms_deviation += s.rms_deviation / n;
    r.mean_time_outside_band += s.time_outside_band / n;
    r.mean_effort_rms += s.effort_rms / n;
    r.effort_max = std::max(r.effort_max, s.effort_max);
    r.max_abs_deviation = std::max(r.max_abs_deviation, s.max_abs_deviation);
    r.mean_torque_tv += s.torque_tv / n;
    r.du_max = std::max(r.du_max, s.du_max);
    r.torque_limit_steps += s.torque_limit_steps;
    if (!s.settled) ++r.unsettled_spans;
  }
  r.compute = compute_stats(tr, opt.deadline.value_or(dt));
  r.diverged_time = std::numeric_limits<double>::quiet_NaN();
  for (int k = 0; k < steps && !r.diverged; ++k) {
    if (tr.x.row(k).allFinite() && tr.u.row(k).allFinite()) continue;
    r.diverged = true;
    r.diverged_time = tr.t[static_cast<std::size_t>(k)];
  }
  if (r.diverged) mark_diverged(r);
  return r;
}

RunMetrics compute_metrics(const Trajectory& tr, const Scenario& sc, const MetricOptions& opt) {
  MetricOptions o = opt;
  if (!o.event_time) o.event_time = sc.event_time;
  if (!o.dt) o.dt = sc.dt;
  if (!o.band) o.band = sc.band;
  const LineModel model(sc.line);
  return compute_metrics(tr, model, o);
}

double percentile(std::vector<double> values, double p) {
  if (values.empty()) throw ConfigError("percentile: values are empty, must have at least 1 entry");
  check::in_range("percentile.p", p, 0.0, 1.0);
  std::sort(values.begin(), values.end());
  const double h = (static_cast<double>(values.size()) - 1.0) * p;
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (h - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

Stat summarize(std::span<const double> values) {
  Stat s;
  s.n = static_cast<int>(values.size());
  if (s.n == 0) return s;
  s.min = std::numeric_limits<double>::infinity();
  s.max = -std::numeric_limits<double>::infinity();
  double sum = 0.0;
  for (double v : values) {
    if (std::isnan(v)) {
      s.mean = s.std = s.min = s.max = std::numeric_limits<double>::quiet_NaN();
      return s;
    }
    sum += v;
    s.min = std::min(s.min, v);
    s.max = std::max(s.max, v);
  }
  s.mean = sum / s.n;
  if (s.n > 1) {
    double ss = 0.0;
    for (double v : values) ss += (v - s.mean) * (v - s.mean);
    s.std = std::sqrt(ss / (s.n - 1));
  }
  return s;
}

RunMetricsStats aggregate(std::span<const RunMetrics* const> runs) {
  if (runs.empty()) throw ConfigError("aggregate: no runs, must have at least 1");
  const std::size_t n = runs.front()->spans.size();
  for (std::size_t j = 0; j < runs.size(); ++j)
    if (runs[j]->spans.size() != n)
      throw ConfigError("aggregate: run " + std::to_string(j) + " has " + std::to_string(runs[j]->spans.size()) +
                        " spans, must have " + std::to_string(n) + " like run 0");
  std::vector<double> buf(runs.size());
  auto over_runs = [&](auto&& get) {
    for (std::size_t j = 0; j < runs.size(); ++j) buf[j] = get(*runs[j]);
    return summarize(buf);
  };
  RunMetricsStats a;
  a.runs = static_cast<int>(runs.size());
  a.spans.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    SpanMetricsStats& s = a.spans[i];
    s.span = runs.front()->spans[i].span;
    auto field = [&](double SpanMetrics::*member) {
      return over_runs([&](const RunMetrics& r) { return r.spans[i].*member; });
    };
    s.convergence_time = field(&SpanMetrics::convergence_time);
    s.max_deviation_pct = field(&SpanMetrics::max_deviation_pct);
    s.max_abs_deviation = field(&SpanMetrics::max_abs_deviation);
    s.iae = field(&SpanMetrics::iae);
    s.rms_deviation = field(&SpanMetrics::rms_deviation);
    s.time_outside_band = field(&SpanMetrics::time_outside_band);
    s.effort_rms = field(&SpanMetrics::effort_rms);
    s.effort_max = field(&SpanMetrics::effort_max);
    s.du_rms = field(&SpanMetrics::du_rms);
    s.torque_tv = field(&SpanMetrics::torque_tv);
    s.du_max = field(&SpanMetrics::du_max);
    s.torque_limit_steps = over_runs([&](const RunMetrics& r) { return static_cast<double>(r.spans[i].torque_limit_steps); });
    for (const RunMetrics* r : runs) {
      if (!r->spans[i].settled) ++s.unsettled_runs;
      if (r->spans[i].stepped) s.stepped = true;
    }
  }
  auto run_field = [&](double RunMetrics::*member) {
    return over_runs([&](const RunMetrics& r) { return r.*member; });
  };
  a.mean_convergence_time = run_field(&RunMetrics::mean_convergence_time);
  a.mean_max_deviation_pct = run_field(&RunMetrics::mean_max_deviation_pct);
  a.mean_iae = run_field(&RunMetrics::mean_iae);
  a.mean_rms_deviation = run_field(&RunMetrics::mean_rms_deviation);
  a.mean_time_outside_band = run_field(&RunMetrics::mean_time_outside_band);
  a.mean_effort_rms = run_field(&RunMetrics::mean_effort_rms);
  a.effort_max = run_field(&RunMetrics::effort_max);
  a.max_abs_deviation = run_field(&RunMetrics::max_abs_deviation);
  a.mean_torque_tv = run_field(&RunMetrics::mean_torque_tv);
  a.du_max = run_field(&RunMetrics::du_max);
  a.torque_limit_steps = over_runs([](const RunMetrics& r) { return static_cast<double>(r.torque_limit_steps); });
  a.compute_median = over_runs([](const RunMetrics& r) { return r.compute.median; });
  a.compute_p99 = over_runs([](const RunMetrics& r) { return r.compute.p99; });
  a.compute_max = over_runs([](const RunMetrics& r) { return r.compute.max; });
  a.deadline_misses = over_runs([](const RunMetrics& r) { return static_cast<double>(r.compute.deadline_misses); });
  for (const RunMetrics* r : runs) {
    a.unsettled_spans += r->unsettled_spans;
    if (r->diverged) ++a.diverged_runs;
  }
  return a;
}

RunMetricsStats aggregate(std::span<const RunMetrics> runs) {
  std::vector<const RunMetrics*> ptrs;
  ptrs.reserve(runs.size());
  for (const RunMetrics& r : runs) ptrs.push_back(&r);
  return aggregate(std::span<const RunMetrics* const>(ptrs));
}

double reduction_pct(double value, double baseline) {
  if (baseline == 0.0) return std::numeric_limits<double>::quiet_NaN();
  return 100.0 * (1.0 - value / baseline);
}

}  // namespace r2r
