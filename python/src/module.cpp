// Module r2r._r2r: exception types, shared helpers, and the bindings of each area (bind_*.cpp).
#include <cmath>

#include "common.hpp"
#include "r2r/error.hpp"

namespace r2r::python {

py::handle config_error, scenario_error, callback_error;  // owned by the module (never released)

[[noreturn]] void raise(py::handle type, const std::string& message) {
  PyErr_SetString(type.ptr(), message.c_str());
  throw py::error_already_set();
}

Eigen::VectorXd vector_arg(const py::handle& a, Eigen::Index size, const std::string& what, bool finite) {
  py::array_t<double, py::array::forcecast> arr;
  try {
    arr = py::array_t<double, py::array::forcecast>::ensure(a);
  } catch (const py::error_already_set&) {
    arr = py::array_t<double, py::array::forcecast>();
  }
  if (!arr) {
    PyErr_Clear();
    throw py::type_error(what + ": must be a 1-D array of " + std::to_string(size) + " numbers, got " +
                         std::string(py::str(py::type::of(a).attr("__name__"))));
  }
  if (arr.ndim() != 1 || arr.shape(0) != size) {
    std::string shape = "(";
    for (py::ssize_t i = 0; i < arr.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(arr.shape(i));
    shape += arr.ndim() == 1 ? ",)" : ")";
    raise(config_error, what + ": has shape " + shape + ", must have shape (" + std::to_string(size) + ",)");
  }
  Eigen::VectorXd v(size);
  auto r = arr.unchecked<1>();
  for (Eigen::Index i = 0; i < size; ++i) {
    v[i] = r(i);
    if (finite && !std::isfinite(v[i]))
      raise(config_error, what + "[" + std::to_string(i) + "] = " + check::fmt(v[i]) + ": must be finite");
  }
  return v;
}

py::array_t<double> to_array(const Eigen::VectorXd& v) {
  py::array_t<double> a(v.size());
  std::copy(v.data(), v.data() + v.size(), a.mutable_data());
  return a;
}

py::array_t<double> to_array(const Eigen::MatrixXd& m) {
  py::array_t<double> a({m.rows(), m.cols()});
  auto w = a.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) w(i, j) = m(i, j);
  return a;
}

void make_read_only(py::array& a) { a.attr("flags").attr("writeable") = false; }

py::array view_1d(const double* p, py::ssize_t count, py::ssize_t stride_elems, py::handle base) {
  if (count == 0) return py::array_t<double>(0);
  py::array a(py::dtype::of<double>(), {count}, {stride_elems * static_cast<py::ssize_t>(sizeof(double))}, p, base);
  make_read_only(a);
  return a;
}

py::array view_2d(const double* p, py::ssize_t rows, py::ssize_t cols, py::ssize_t ld, py::handle base) {
  if (rows == 0 || cols == 0) return py::array_t<double>({rows, cols});
  const auto s = static_cast<py::ssize_t>(sizeof(double));
  py::array a(py::dtype::of<double>(), {rows, cols}, {s, ld * s}, p, base);
  make_read_only(a);
  return a;
}

CallbackErrors& CallbackErrors::instance() {
  static CallbackErrors e;
  return e;
}
void CallbackErrors::record(const std::string& message) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!any_) first_ = message;
  any_ = true;
}
bool CallbackErrors::any() {
  std::lock_guard<std::mutex> lock(mu_);
  return any_;
}
std::string CallbackErrors::take() {
  std::lock_guard<std::mutex> lock(mu_);
  std::string m = any_ ? first_ : std::string();
  first_.clear();
  any_ = false;
  return m;
}

void throw_callback_error_if_any() {
  if (!CallbackErrors::instance().any()) return;
  raise(callback_error, CallbackErrors::instance().take());
}

}  // namespace r2r::python

namespace r2r::python {
void bind_ident(py::module_& m);  // bind_ident.cpp (issue 21)
void bind_keys(py::module_& m);   // bind_keys.cpp (the key tables)
void bind_run_suite(py::module_& m);  // bind_run_suite.cpp (issue 17: the study engine)
void bind_section_settings(py::module_& m);  // bind_sections.cpp (issue 17: [controller], [cost], [effects.*], ...)
void bind_scenario_sections(py::module_& m);  // bind_scenario_sections.cpp (issue 17: sc.cost, sc.controller, ...)
void bind_scenario_tables(py::module_& m);  // bind_scenario_tables.cpp (issue 17: sc.reference, sc.initial)
}

PYBIND11_MODULE(_r2r, m) {
  using namespace r2r::python;
  m.doc() = "Compiled core of the r2r package (pybind11). Use the `r2r` package, not this module.";
  m.attr("__version__") = R2R_VERSION;
#ifdef R2R_HAVE_NMPC
  m.attr("HAVE_NMPC") = true;
#else
  m.attr("HAVE_NMPC") = false;
#endif
  config_error = py::handle(
      PyErr_NewExceptionWithDoc("r2r.ConfigError",
                                "Invalid settings, options or input: the message names the field, value and rule.",
                                PyExc_ValueError, nullptr));
  scenario_error = py::handle(PyErr_NewExceptionWithDoc(
      "r2r.ScenarioError", "A scenario file or text breaks a rule: 'file:line: key: rule', as the CLI prints it.",
      config_error.ptr(), nullptr));
  callback_error = py::handle(PyErr_NewExceptionWithDoc(
      "r2r.CallbackError", "A Python callback (cost term, controller factory) failed inside a C++ run.",
      PyExc_RuntimeError, nullptr));
  m.attr("ConfigError") = config_error;
  m.attr("ScenarioError") = scenario_error;
  m.attr("CallbackError") = callback_error;
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const r2r::ConfigError& e) {
      PyErr_SetString(config_error.ptr(), e.what());
    }
  });
  bind_model(m);
  bind_section_settings(m);  // before bind_scenario: its views take and return these classes
  bind_scenario(m);
  bind_cost(m);
  bind_settings(m);
  bind_scenario_sections(m);  // sc.controller, sc.cost, sc.quality, sc.estimator
  bind_scenario_tables(m);    // sc.reference, sc.initial
  bind_controllers(m);
  bind_metrics(m);
  bind_experiment(m);
  bind_ident(m);  // issue 21
  bind_keys(m);
  bind_run_suite(m);  // issue 17: r2r.run_suite / r2r.merge_suite
}
