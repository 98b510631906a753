#include "r2r/reference.hpp"

#include <algorithm>
#include <cmath>

#include "r2r/error.hpp"

namespace r2r {

Schedule::Schedule(double constant) : times_{0.0}, values_{constant} {}

Schedule::Schedule(std::vector<double> times, std::vector<double> values, const std::string& field)
    : times_(std::move(times)), values_(std::move(values)) {
  if (times_.empty()) throw ConfigError(field + ": needs at least one point");
  if (times_.size() != values_.size())
    throw ConfigError(field + ": times has " + std::to_string(times_.size()) + " entries but values has " +
                      std::to_string(values_.size()) + "; they must have the same length");
  for (std::size_t k = 0; k < times_.size(); ++k) {
    check::finite(field + ".times[" + std::to_string(k + 1) + "]", times_[k]);
    check::finite(field + ".values[" + std::to_string(k + 1) + "]", values_[k]);
    if (k > 0 && times_[k] < times_[k - 1])
      check::fail(field + ".times[" + std::to_string(k + 1) + "]", times_[k], "must be >= the previous time (non-decreasing)");
  }
}

Schedule Schedule::step(double t_event, double from, double to) {
  return Schedule({t_event, t_event}, {from, to});
}

Schedule Schedule::ramp(double t_start, double t_end, double from, double to) {
  return Schedule({t_start, t_end}, {from, to});
}

double Schedule::at(double t) const {
  if (t < times_.front()) return values_.front();
  // Last point with time <= t (so a repeated time takes the later value).
  const auto it = std::upper_bound(times_.begin(), times_.end(), t);
  const std::size_t k = static_cast<std::size_t>(it - times_.begin()) - 1;
  if (k + 1 >= times_.size()) return values_.back();
  const double t0 = times_[k], t1 = times_[k + 1];
  if (t1 <= t0) return values_[k + 1];
  const double a = (t - t0) / (t1 - t0);
  return values_[k] + a * (values_[k + 1] - values_[k]);
}

double Schedule::min_value() const { return *std::min_element(values_.begin(), values_.end()); }
double Schedule::max_value() const { return *std::max_element(values_.begin(), values_.end()); }

Eigen::VectorXd ReferencePoint::x() const {
  Eigen::VectorXd out(T.size() + v.size());
  out << T, v;
  return out;
}

Reference::Reference(LineModel model, std::vector<Schedule> tension, Schedule v0)
    : model_(std::move(model)), tension_(std::move(tension)), v0_(std::move(v0)) {
  if (static_cast<int>(tension_.size()) != model_.n())
    throw ConfigError("reference.tension: has " + std::to_string(tension_.size()) +
                      " schedules, must have one per span (N = " + std::to_string(model_.n()) + ")");
}

ReferencePoint Reference::at(double t) const {
  ReferencePoint p;
  p.t = t;
  p.v0 = v0_.at(t);
  Eigen::VectorXd T(model_.n());
  for (int i = 0; i < model_.n(); ++i) T[i] = tension_[static_cast<std::size_t>(i)].at(t);
  const Equilibrium eq = model_.equilibrium(T, p.v0);
  p.T = eq.T;
  p.v = eq.v;
  p.u_eq = eq.u;
  return p;
}

void Reference::validate(double t_end) const {
  // Piecewise-linear schedules reach their extremes at breakpoints: checking the extremes of every
  // span and of v0 together bounds every reachable set-point. Check each breakpoint time as well.
  std::vector<double> times{0.0, t_end};
  for (const auto& s : tension_) times.insert(times.end(), s.times().begin(), s.times().end());
  times.insert(times.end(), v0_.times().begin(), v0_.times().end());
  for (int i = 0; i < model_.n(); ++i) {
    const auto& s = tension_[static_cast<std::size_t>(i)];
    const std::string field = "reference.tension[" + std::to_string(i + 1) + "]";
    check::non_negative(field, s.min_value());
    if (!(s.max_value() < model_.ea()[i]))
      check::fail(field, s.max_value(), "must be < E*A = " + check::fmt(model_.ea()[i]) + " N of span " + std::to_string(i + 1));
  }
  check::non_negative("reference.v0", v0_.min_value());
  // Fast path, O(N): bounds over every time from the schedules' extremes. Eq. (15) telescopes:
  //   v_i = v0 EA_1 / (EA_i - T_i) * prod_{j<i} (EA_{j+1} - T_j) / (EA_j - T_j),
  // and each factor depends on one T_j only and is monotone in it, so its maximum over
  // [T_j,min, T_j,max] is at an end. With |u_i| <= f_i v_i / R_i + R_i (T_i + T_{i+1}), valid
  // bounds mean every set-point the run reaches is valid; otherwise each breakpoint is checked to
  // name the offending one.
  {
    const LineParams& p = model_.params();
    const Eigen::VectorXd& ea = model_.ea();
    const double v0_hi = v0_.max_value();
    double prod = 1.0;
    bool ok = v0_hi < kMaxSpeed;
    for (int i = 0; i < model_.n() && ok; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const double t_hi = tension_[k].max_value(), t_lo = tension_[k].min_value();
      const double v_hi = v0_hi * ea[0] * prod / (ea[i] - t_hi);
      const double t_next_max = i + 1 < model_.n() ? tension_[k + 1].max_value() : 0.0;
      const double u_hi = p.f[k] * v_hi / p.R[k] + p.R[k] * (t_hi + t_next_max);
      ok = std::isfinite(v_hi) && v_hi < kMaxSpeed && std::isfinite(u_hi);
      if (i + 1 < model_.n())
        prod *= std::max((ea[i + 1] - t_hi) / (ea[i] - t_hi), (ea[i + 1] - t_lo) / (ea[i] - t_lo));
    }
    if (ok) {
      (void)at(0.0);
      return;
    }
  }
  // Each distinct time once: N constant schedules share t = 0 (validation stays linear in N).
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end()), times.end());
  for (double t : times) {
    if (t >= 0.0 && t <= t_end) (void)at(t);
  }
}

}  // namespace r2r
