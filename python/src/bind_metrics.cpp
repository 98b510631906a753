// Bindings of the paper's metrics and their aggregates: read-only classes whose fields, to_dict(),
// equality and pickling all come from one field list per struct.
#include <type_traits>

#include "common.hpp"
#include "metrics_fields.hpp"

namespace r2r::python {

namespace {

template <class T>
void bind_struct(py::module_& m, const char* name, const char* doc) {
  py::class_<T> c(m, name, doc);
  c.def(py::init<>());
  visit_fields<T>([&](const char* field, auto member) { c.def_readonly(field, member); });
  c.def("to_dict", [](const T& v) { return to_py(v); }, "all fields as nested dicts/lists (plain Python values)")
      .def_static("from_dict", [](const py::dict& d) {
        T v;
        from_py(d, v);
        return v;
      })
      .def("__eq__", [](const T& a, const T& b) { return to_py(a).equal(to_py(b)); })
      .def("__repr__", [name](const T& v) { return std::string(name) + "(" + std::string(py::repr(to_py(v))) + ")"; })
      .def(py::pickle([](const T& v) { return py::reinterpret_borrow<py::dict>(to_py(v)); },
                      [](const py::dict& d) {
                        T v;
                        from_py(d, v);
                        return v;
                      }));
}

}  // namespace

void bind_metrics(py::module_& m) {
  bind_struct<SpanMetrics>(m, "SpanMetrics", "Metrics of one span after the event (docs/metrics.md).");
  bind_struct<ComputeTimeStats>(m, "ComputeTimeStats", "Controller step() wall time over a run [s].");
  bind_struct<RunMetrics>(m, "RunMetrics",
                          "The paper's metrics of one run (docs/metrics.md): spans, span averages (mean_convergence_time "
                          "[s],\nmean_max_deviation_pct [%], mean_iae [N s], ...), compute (ComputeTimeStats).");
  bind_struct<Stat>(m, "Stat", "n, mean, std (n-1), min, max of one quantity over runs.");
  bind_struct<SpanMetricsStats>(m, "SpanMetricsStats", "Per-span metrics aggregated over runs.");
  bind_struct<RunMetricsStats>(m, "RunMetricsStats", "A run's metrics aggregated over seeds (r2r::aggregate).");

  py::class_<MetricOptions>(m, "MetricOptions", "band: None (the scenario's [quality] band, else 0.5 N), a half-width [N], "
                                   "or one per span; band_percent: the widths in % of each set-point; event_time [s], dt [s], deadline [s], step_tolerance [N], u_min / u_max [N m] (the torque "
                                   "limits torque_limit_steps counts against: 1 entry or N each; empty: none).")
      .def(py::init([](const py::object& band, bool band_percent, std::optional<double> event_time, std::optional<double> dt,
                       std::optional<double> deadline, double step_tolerance, std::vector<double> u_min,
                       std::vector<double> u_max) {
             MetricOptions o;
             if (!band.is_none()) {
               std::vector<double> w;
               if (py::isinstance<py::float_>(band) || py::isinstance<py::int_>(band)) w = {band.cast<double>()};
               else w = band.cast<std::vector<double>>();
               o.band = ToleranceBand{std::move(w), band_percent};
             }
             else if (band_percent) throw ConfigError("metrics.band_percent: needs a band (the widths in %)");
             o.event_time = event_time;
             o.dt = dt;
             o.deadline = deadline;
             o.step_tolerance = step_tolerance;
             o.torque_limits = {std::move(u_min), std::move(u_max)};
             o.validate();
             return o;
           }),
           py::arg("band") = py::none(), py::arg("band_percent") = false, py::arg("event_time") = py::none(), py::arg("dt") = py::none(),
           py::arg("deadline") = py::none(), py::arg("step_tolerance") = 1e-6,
           py::arg("u_min") = std::vector<double>{}, py::arg("u_max") = std::vector<double>{})
      .def_property_readonly("band", [](const MetricOptions& o) { return o.band ? std::optional<std::vector<double>>(o.band->width) : std::nullopt; })
      .def_property_readonly("band_percent", [](const MetricOptions& o) { return o.band && o.band->percent; })
      .def_readonly("event_time", &MetricOptions::event_time)
      .def_readonly("dt", &MetricOptions::dt)
      .def_readonly("deadline", &MetricOptions::deadline)
      .def_readonly("step_tolerance", &MetricOptions::step_tolerance)
      .def_property_readonly("u_min", [](const MetricOptions& o) { return o.torque_limits.lo; })
      .def_property_readonly("u_max", [](const MetricOptions& o) { return o.torque_limits.hi; })
      .def("__repr__", [](const MetricOptions& o) {
        auto opt = [](const std::optional<double>& v) { return v ? check_fmt(*v) : std::string("None"); };
        return "MetricOptions(band=" + (o.band ? o.band->text() : std::string("None")) + ", event_time=" + opt(o.event_time) + ", dt=" + opt(o.dt) +
               ", deadline=" + opt(o.deadline) + ", step_tolerance=" + check_fmt(o.step_tolerance) + ")";
      })
      .def(py::pickle(
          [](const MetricOptions& o) {
            return py::make_tuple(o.band ? py::cast(o.band->width) : py::none(), o.event_time, o.dt, o.deadline, o.step_tolerance, o.torque_limits.lo,
                                  o.torque_limits.hi, o.band && o.band->percent);
          },
          [](const py::tuple& t) {
            MetricOptions o;
            if (!t[0].is_none()) o.band = ToleranceBand{t[0].cast<std::vector<double>>(), t.size() >= 8 && t[7].cast<bool>()};
            o.event_time = t[1].cast<std::optional<double>>();
            o.dt = t[2].cast<std::optional<double>>();
            o.deadline = t[3].cast<std::optional<double>>();
            o.step_tolerance = t[4].cast<double>();
            if (t.size() >= 7) o.torque_limits = {t[5].cast<std::vector<double>>(), t[6].cast<std::vector<double>>()};
            return o;
          }));

  m.def(
      "_metrics",
      [](const PyTrajectory& tr, const PyScenario& s, const MetricOptions& o) {
        return without_gil([&] { return compute_metrics(tr.tr, s.file.scenario, o); });
      },
      py::arg("trajectory"), py::arg("scenario"), py::arg("options"));
  m.def(
      "aggregate", [](const std::vector<RunMetrics>& runs) { return aggregate(std::span<const RunMetrics>(runs)); },
      py::arg("runs"), "aggregate(list of RunMetrics) -> RunMetricsStats (over seeds; ConfigError if empty).");
  m.def("percentile", &percentile, py::arg("values"), py::arg("p"),
        "percentile(values, p): numpy's default (linear) quantile, 0 <= p <= 1.");
  m.def("reduction_pct", &reduction_pct, py::arg("value"), py::arg("baseline"), "100 (1 - value / baseline) [%]");
}

}  // namespace r2r::python
