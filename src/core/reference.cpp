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
  for (double t : times) {
    if (t >= 0.0 && t <= t_end) (void)at(t);
  }
}

}  // namespace r2r
