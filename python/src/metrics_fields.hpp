#pragma once
// One field list per metrics struct (visit_fields), and the conversions to and from plain Python
// values built on it (to_py, from_py): used for the bound classes, to_dict(), equality and pickling.
#include <string>
#include <type_traits>
#include <vector>

#include "common.hpp"
#include "r2r/error.hpp"
#include "r2r/metrics.hpp"

namespace r2r::python {

inline std::string check_fmt(double v) { return check::fmt(v); }

template <class T>
struct Fields {};  // specialised below: static void visit(F f) calls f(name, &T::member) per field

#define R2R_F(m) f(#m, &Type::m)
template <>
struct Fields<SpanMetrics> {
  using Type = SpanMetrics;
  template <class F> static void visit(F&& f) {
    R2R_F(span); R2R_F(convergence_time); R2R_F(settled); R2R_F(max_deviation_pct); R2R_F(stepped); R2R_F(step);
    R2R_F(max_abs_deviation); R2R_F(iae); R2R_F(rms_deviation); R2R_F(time_outside_band); R2R_F(band_exits);
    R2R_F(effort_rms); R2R_F(effort_max); R2R_F(du_rms); R2R_F(torque_tv); R2R_F(du_max); R2R_F(torque_limit_steps);
  }
};
template <>
struct Fields<ComputeTimeStats> {
  using Type = ComputeTimeStats;
  template <class F> static void visit(F&& f) {
    R2R_F(steps); R2R_F(mean); R2R_F(median); R2R_F(p99); R2R_F(max); R2R_F(deadline); R2R_F(deadline_misses);
    R2R_F(miss_fraction); R2R_F(non_ok_status);
  }
};
template <>
struct Fields<RunMetrics> {
  using Type = RunMetrics;
  template <class F> static void visit(F&& f) {
    R2R_F(event_time); R2R_F(band); R2R_F(dt); R2R_F(window_steps); R2R_F(spans); R2R_F(mean_convergence_time);
    R2R_F(mean_max_deviation_pct); R2R_F(mean_iae); R2R_F(mean_rms_deviation); R2R_F(mean_time_outside_band);
    R2R_F(mean_effort_rms); R2R_F(effort_max); R2R_F(max_abs_deviation); R2R_F(mean_torque_tv); R2R_F(du_max);
    R2R_F(torque_limit_steps); R2R_F(unsettled_spans); R2R_F(compute);
  }
};
template <>
struct Fields<Stat> {
  using Type = Stat;
  template <class F> static void visit(F&& f) { R2R_F(n); R2R_F(mean); R2R_F(std); R2R_F(min); R2R_F(max); }
};
template <>
struct Fields<SpanMetricsStats> {
  using Type = SpanMetricsStats;
  template <class F> static void visit(F&& f) {
    R2R_F(span); R2R_F(convergence_time); R2R_F(max_deviation_pct); R2R_F(max_abs_deviation); R2R_F(iae);
    R2R_F(rms_deviation); R2R_F(time_outside_band); R2R_F(effort_rms); R2R_F(effort_max); R2R_F(du_rms);
    R2R_F(torque_tv); R2R_F(du_max); R2R_F(torque_limit_steps); R2R_F(unsettled_runs); R2R_F(stepped);
  }
};
template <>
struct Fields<RunMetricsStats> {
  using Type = RunMetricsStats;
  template <class F> static void visit(F&& f) {
    R2R_F(runs); R2R_F(spans); R2R_F(mean_convergence_time); R2R_F(mean_max_deviation_pct); R2R_F(mean_iae);
    R2R_F(mean_rms_deviation); R2R_F(mean_time_outside_band); R2R_F(mean_effort_rms); R2R_F(effort_max);
    R2R_F(max_abs_deviation); R2R_F(mean_torque_tv); R2R_F(du_max); R2R_F(torque_limit_steps);
    R2R_F(compute_median); R2R_F(compute_p99); R2R_F(compute_max); R2R_F(deadline_misses); R2R_F(unsettled_spans);
  }
};
#undef R2R_F

template <class T>
concept HasFields = requires { Fields<T>::visit([](const char*, auto) {}); };
template <class T>
struct is_vector : std::false_type {};
template <class T>
struct is_vector<std::vector<T>> : std::true_type {};

template <class T, class F>
void visit_fields(F&& f) {
  Fields<T>::visit(f);
}

template <class T>
py::object to_py(const T& v) {
  if constexpr (HasFields<T>) {
    py::dict d;
    visit_fields<T>([&](const char* name, auto member) { d[name] = to_py(v.*member); });
    return d;
  } else if constexpr (is_vector<T>::value) {
    py::list l;
    for (const auto& e : v) l.append(to_py(e));
    return l;
  } else {
    return py::cast(v);
  }
}

template <class T>
void from_py(const py::handle& h, T& v) {
  if constexpr (HasFields<T>) {
    const py::dict d = py::reinterpret_borrow<py::dict>(h);
    visit_fields<T>([&](const char* name, auto member) {
      if (!d.contains(name)) throw py::value_error(std::string("missing field '") + name + "'");
      from_py(d[name], v.*member);
    });
  } else if constexpr (is_vector<T>::value) {
    v.clear();
    for (auto e : h) {
      typename T::value_type x{};
      from_py(e, x);
      v.push_back(x);
    }
  } else {
    v = h.cast<T>();
  }
}

}  // namespace r2r::python
