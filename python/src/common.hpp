#pragma once
// Shared pieces of the r2r Python bindings (module r2r._r2r): argument checks that raise clear
// Python exceptions, numpy views, the wrapper types of scenarios and trajectories, and the record
// of errors raised by Python callbacks that ran where C++ cannot throw (MPPI cost terms on worker
// threads).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Dense>
#include <mutex>
#include <string>
#include <utility>

#include "r2r/io/scenario_file.hpp"
#include "r2r/simulation.hpp"

namespace py = pybind11;

namespace r2r::python {

/// A scenario as Python sees it: the parsed file (scenario + controller sections) and where it came
/// from, so it can be pickled (to Dask workers) and rebuilt identically.
struct PyScenario {
  io::ScenarioFile file;
  std::string text;    ///< the TOML text it was parsed from
  std::string origin;  ///< "" (file or text) or the paper scenario's name ("paper-tension-step")
};

/// A trajectory and whether it is a closed-loop run (the CSV then has compute_time_s,status).
struct PyTrajectory {
  Trajectory tr;
  bool closed_loop = true;
};

/// A vector argument: 1-D, `size` entries, finite (else ValueError naming `what`).
Eigen::VectorXd vector_arg(const py::handle& a, Eigen::Index size, const std::string& what, bool finite = true);
/// A 1-D array copy of v.
py::array_t<double> to_array(const Eigen::VectorXd& v);
/// A (rows x cols) array copy of a column-major matrix.
py::array_t<double> to_array(const Eigen::MatrixXd& m);
/// A read-only view of `count` doubles starting at p with the given element stride, kept alive by base.
py::array view_1d(const double* p, py::ssize_t count, py::ssize_t stride_elems, py::handle base);
/// A read-only (rows x cols) view of column-major data with leading dimension ld, kept alive by base.
py::array view_2d(const double* p, py::ssize_t rows, py::ssize_t cols, py::ssize_t ld, py::handle base);
void make_read_only(py::array& a);

/// Errors of Python callbacks that could not throw (first one wins; cleared by take()).
class CallbackErrors {
 public:
  static CallbackErrors& instance();
  void record(const std::string& message);
  bool any();
  /// Returns the first message and clears the record ("" when none).
  std::string take();

 private:
  std::mutex mu_;
  std::string first_;
  bool any_ = false;
};

void throw_callback_error_if_any();

/// Runs f with the GIL released; afterwards raises r2r.CallbackError if a Python callback failed.
template <class F>
auto without_gil(F&& f) {
  CallbackErrors::instance().take();
  using R = decltype(f());
  if constexpr (std::is_void_v<R>) {
    {
      py::gil_scoped_release release;
      f();
    }
    throw_callback_error_if_any();
  } else {
    R r = [&] {
      py::gil_scoped_release release;
      return f();
    }();
    throw_callback_error_if_any();
    return r;
  }
}

/// The exception types of the module (set in module.cpp).
extern py::handle config_error;    ///< r2r.ConfigError(ValueError): settings, options, inputs
extern py::handle scenario_error;  ///< r2r.ScenarioError(ConfigError): scenario files and text
extern py::handle callback_error;  ///< r2r.CallbackError(RuntimeError): a Python cost term failed
[[noreturn]] void raise(py::handle type, const std::string& message);

void bind_model(py::module_& m);
void bind_scenario(py::module_& m);
void bind_cost(py::module_& m);
void bind_settings(py::module_& m);
void bind_controllers(py::module_& m);
void bind_metrics(py::module_& m);
void bind_experiment(py::module_& m);

}  // namespace r2r::python
