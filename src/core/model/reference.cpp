#include "r2r/reference.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "model/reference_check.hpp"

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
  // span and of v0 together bounds every reachable set-point. Otherwise check each breakpoint time
  // (check_breakpoints).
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
  check_breakpoints(t_end);
}

// The slow path, exact and near-linear: every distinct breakpoint time in [0, t_end] (and 0, t_end)
// in increasing order, as at(t) would check it, but without evaluating all N spans at each time.
// Eq. (15) is v_i = v0 prod_{j<=i} a_j / b_j with a_j = EA_j - T_{j-1}, b_j = EA_j - T_j: in logs,
// log v_i = log v0 + S_i with S_i the prefix sums of w_j = log a_j - log b_j. A segment tree over j
// holds (sum, max prefix sum); a set-point T_k that changes updates w_k and w_{k+1} (O(log N)), so
// max_i v_i is known at each time from the changed schedules alone. Only schedules with a
// breakpoint at that time, or on a sloped segment, change. A time whose max v is not clearly
// (relative margin 1e-6, far above the rounding of the sums) below kMaxSpeed is checked with at(t)
// itself, which throws the same message the plain scan over every time would (the first failing
// time is the same). The torque bound |u_i| <= f_i kMaxSpeed / R_i + R_i (T_i,max + T_i+1,max) is
// checked once; where it is not finite every time goes through at(t).
void Reference::check_breakpoints(double t_end) const {
  const int n = model_.n();
  const auto nz = static_cast<std::size_t>(n);
  const LineParams& p = model_.params();
  const Eigen::VectorXd& ea = model_.ea();
  // Events: (time, schedule) for every breakpoint in (0, t_end]; schedule n is v0.
  std::vector<std::pair<double, int>> events;
  std::size_t total = v0_.times().size();
  for (const auto& s : tension_) total += s.times().size();
  events.reserve(total + 1);
  for (int j = 0; j <= n; ++j) {
    const Schedule& s = j < n ? tension_[static_cast<std::size_t>(j)] : v0_;
    for (double t : s.times())
      if (t > 0.0 && t <= t_end) events.emplace_back(t, j);
  }
  if (t_end > 0.0) events.emplace_back(t_end, -1);  // the end time itself (no schedule changes there)
  std::sort(events.begin(), events.end());

  bool torque_ok = true;
  for (int i = 0; i < n && torque_ok; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double t_next = i + 1 < n ? tension_[k + 1].max_value() : 0.0;
    torque_ok = std::isfinite(p.f[k] * kMaxSpeed / p.R[k] + p.R[k] * (tension_[k].max_value() + t_next));
  }

  // Segment tree (size: power of two >= n) of (sum, max prefix sum) of w.
  std::size_t size = 1;
  while (size < nz) size *= 2;
  std::vector<double> sum(2 * size, 0.0), best(2 * size, -std::numeric_limits<double>::infinity());
  std::vector<double> T(nz);
  // A leaf whose ratio is not a finite positive number (a set-point above the next span's E*A, or
  // an overflow) sends every time to the exact check while it lasts.
  std::vector<char> bad(nz, 0);
  int bad_leaves = 0;
  auto w_of = [&](int j) {
    const auto k = static_cast<std::size_t>(j);
    const double a = ea[j] - (j > 0 ? T[k - 1] : 0.0), b = ea[j] - T[k];
    const double w = std::log(a) - std::log(b);
    const char is_bad = (a > 0.0 && b > 0.0 && std::isfinite(w)) ? 0 : 1;
    bad_leaves += is_bad - bad[k];
    bad[k] = is_bad;
    return is_bad ? 0.0 : w;
  };
  auto pull = [&](std::size_t x) {
    sum[x] = sum[2 * x] + sum[2 * x + 1];
    best[x] = std::max(best[2 * x], sum[2 * x] + best[2 * x + 1]);
  };
  auto set_leaf = [&](int j) {
    ++detail::reference_check_work();
    std::size_t x = size + static_cast<std::size_t>(j);
    sum[x] = best[x] = w_of(j);
    for (x /= 2; x >= 1; x /= 2) pull(x);
  };
  for (std::size_t j = 0; j < nz; ++j) T[j] = tension_[j].at(0.0);
  for (int j = 0; j < n; ++j) {
    ++detail::reference_check_work();
    sum[size + static_cast<std::size_t>(j)] = best[size + static_cast<std::size_t>(j)] = w_of(j);
  }
  for (std::size_t x = size - 1; x >= 1; --x) pull(x);

  constexpr double kMargin = 1e-6;
  const double log_limit = std::log(kMaxSpeed) - kMargin;
  auto check_at = [&](double t) {
    const double v0 = v0_.at(t);
    const double top = best[1];
    bool clear = torque_ok && bad_leaves == 0 && std::isfinite(top) && v0 >= 0.0 && v0 < kMaxSpeed * (1.0 - kMargin);
    if (clear && v0 > 0.0) clear = std::log(v0) + top < log_limit;
    if (!clear) (void)at(t);  // exact: throws the message naming this breakpoint
  };

  // Sloped schedules (on a segment with different end values) change at every time.
  std::vector<char> sloped(nz + 1, 0), touched(nz + 1, 0);
  std::vector<int> active, next_active, changed;
  auto is_sloped = [&](int j, double t) {
    const Schedule& s = j < n ? tension_[static_cast<std::size_t>(j)] : v0_;
    const auto& ts = s.times();
    const auto it = std::upper_bound(ts.begin(), ts.end(), t);
    if (it == ts.begin() || it == ts.end()) return false;
    const std::size_t k = static_cast<std::size_t>(it - ts.begin()) - 1;
    return ts[k + 1] > ts[k] && s.values()[k + 1] != s.values()[k];
  };
  for (int j = 0; j <= n; ++j)
    if (is_sloped(j, 0.0)) {
      sloped[static_cast<std::size_t>(j)] = 1;
      active.push_back(j);
    }
  check_at(0.0);
  for (std::size_t e = 0; e < events.size();) {
    const double t = events[e].first;
    changed.clear();
    for (; e < events.size() && events[e].first == t; ++e) {
      const int j = events[e].second;
      if (j >= 0 && !touched[static_cast<std::size_t>(j)]) {
        touched[static_cast<std::size_t>(j)] = 1;
        changed.push_back(j);
      }
    }
    for (int j : active)
      if (!touched[static_cast<std::size_t>(j)]) {
        touched[static_cast<std::size_t>(j)] = 1;
        changed.push_back(j);
      }
    next_active.clear();
    for (int j : changed) {
      touched[static_cast<std::size_t>(j)] = 0;
      if (j < n) {
        T[static_cast<std::size_t>(j)] = tension_[static_cast<std::size_t>(j)].at(t);
        set_leaf(j);
        if (j + 1 < n) set_leaf(j + 1);
      }
      sloped[static_cast<std::size_t>(j)] = is_sloped(j, t) ? 1 : 0;
      if (sloped[static_cast<std::size_t>(j)]) next_active.push_back(j);
    }
    active.swap(next_active);
    check_at(t);
  }
}

namespace detail {
std::uint64_t& reference_check_work() {
  thread_local std::uint64_t work = 0;
  return work;
}
}  // namespace detail

}  // namespace r2r
