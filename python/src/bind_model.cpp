// Bindings of the line model: LineParams, LineModel (drift, discrete step, Jacobians, equilibrium),
// Equilibrium, Plant and its options.
#include <cmath>
#include <sstream>

#include "common.hpp"
#include "settings.hpp"
#include "r2r/error.hpp"
#include "r2r/line.hpp"
#include "r2r/plant.hpp"

namespace r2r::python {

namespace {

std::string list_repr(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + check::fmt(v[i]);
  return s + "]";
}

/// A per-span list: all equal -> "x", else "[a, b, ...]".
std::string compact(const std::vector<double>& v) {
  bool same = !v.empty();
  for (double x : v) same = same && x == v.front();
  return same ? check::fmt(v.front()) : list_repr(v);
}

Eigen::VectorXd state_arg(const LineModel& m, const py::handle& x, const char* what = "x") {
  return vector_arg(x, m.nx(), std::string(what) + " (state [T_1..T_N, v_1..v_N])");
}
Eigen::VectorXd torque_arg(const LineModel& m, const py::handle& u, const char* what = "u") {
  return vector_arg(u, m.n(), std::string(what) + " (torques [N m])");
}
void scalar_arg(double v, const char* what, bool positive = false) {
  if (!std::isfinite(v)) raise(config_error, std::string(what) + " = " + check::fmt(v) + ": must be finite");
  if (positive && !(v > 0)) raise(config_error, std::string(what) + " = " + check::fmt(v) + ": must be > 0");
}

}  // namespace

void bind_model(py::module_& m) {
  // The [line] and [plant] keys' attributes come from their tables (settings.hpp, table_properties).
  py::class_<LineParams> line(m, "LineParams",
                              "Physical parameters of a line: one attribute per key of [line] (LineParams._table), one\n"
                              "entry per span (E [Pa], A [m^2], L [m]) or per roller (R [m], J [kg m^2], f [N m s/rad],\n"
                              "b [m s^-1.5]), checked with the key's rule on assignment. LineParams.paper(n) gives Table 2.");
  table_properties(line, "LineParams");
  line.def(py::init<>())
      .def_static("paper", &LineParams::paper, py::arg("n") = 6, "paper(n=6) -> LineParams: Table 2 for n identical spans.")
      .def_property_readonly("n", &LineParams::n, "number of spans / rollers N")
      .def("validate", &LineParams::validate, "Raises ConfigError naming the field (line.J[2], ...) and rule.")
      .def("__repr__", [](const LineParams& p) {
        return "LineParams(n=" + std::to_string(p.n()) + ", E=" + compact(p.E) + ", A=" + compact(p.A) +
               ", L=" + compact(p.L) + ", R=" + compact(p.R) + ", J=" + compact(p.J) + ", f=" + compact(p.f) +
               ", b=" + compact(p.b) + ")";
      })
      .def(py::pickle([](const LineParams& p) { return py::make_tuple(p.E, p.A, p.L, p.R, p.J, p.f, p.b); },
                      [](const py::tuple& t) {
                        LineParams p;
                        p.E = t[0].cast<std::vector<double>>();
                        p.A = t[1].cast<std::vector<double>>();
                        p.L = t[2].cast<std::vector<double>>();
                        p.R = t[3].cast<std::vector<double>>();
                        p.J = t[4].cast<std::vector<double>>();
                        p.f = t[5].cast<std::vector<double>>();
                        p.b = t[6].cast<std::vector<double>>();
                        return p;
                      }));

  py::class_<Equilibrium>(m, "Equilibrium", "An equilibrium of the noiseless model (eq. 15).")
      .def_property_readonly("T", [](const Equilibrium& e) { return to_array(e.T); }, "[N] tensions")
      .def_property_readonly("v", [](const Equilibrium& e) { return to_array(e.v); }, "[m/s] roller speeds")
      .def_property_readonly("u", [](const Equilibrium& e) { return to_array(e.u); }, "[N m] holding torques")
      .def_property_readonly("x", [](const Equilibrium& e) { return to_array(e.x()); }, "state [T; v]")
      .def("__repr__", [](const Equilibrium& e) {
        std::ostringstream os;
        os << "Equilibrium(T=" << e.T.transpose() << ", v=" << e.v.transpose() << ", u=" << e.u.transpose() << ")";
        return os.str();
      });

  py::class_<LineModel>(m, "LineModel",
                        "LineModel(params: LineParams): the model of eqs. (1)-(6), state x = [T_1..T_N [N], "
                        "v_1..v_N [m/s]].\nImmutable; every method checks shapes and finiteness (ConfigError).")
      .def(py::init<LineParams>(), py::arg("params"))
      .def_property_readonly("n", &LineModel::n, "spans / rollers N")
      .def_property_readonly("nx", &LineModel::nx, "state size 2N")
      .def_property_readonly("params", &LineModel::params)
      .def_property_readonly("g_c", [](const LineModel& l) { return to_array(l.g_c()); }, "G_c = R_i / J_i [1/(kg m)]")
      .def_property_readonly("b_c", [](const LineModel& l) { return to_array(l.b_c()); }, "B_c = b_i")
      .def_property_readonly("ea", [](const LineModel& l) { return to_array(l.ea()); }, "E_i A_i [N]")
      .def(
          "drift",
          [](const LineModel& l, const py::handle& x, const py::handle& u, double v0) {
            const Eigen::VectorXd xv = state_arg(l, x), uv = torque_arg(l, u);
            scalar_arg(v0, "v0");
            return to_array(l.drift(xv, uv, v0));
          },
          py::arg("x"), py::arg("u"), py::arg("v0"),
          "drift(x, u, v0) -> dx/dt: continuous drift f(x, v0) + G u of eqs. (1)-(2), no noise.\n"
          "x: (2N,) [N, m/s]; u: (N,) [N m]; v0: unwind speed [m/s].")
      .def(
          "step",
          [](const LineModel& l, const py::handle& x, const py::handle& u, double v0, double dt,
             const py::object& eps) {
            const Eigen::VectorXd xv = state_arg(l, x), uv = torque_arg(l, u);
            scalar_arg(v0, "v0");
            scalar_arg(dt, "dt", true);
            if (eps.is_none()) return to_array(l.step(xv, uv, v0, dt));
            const Eigen::VectorXd e = vector_arg(eps, l.n(), "eps (standard normal draws)");
            return to_array(l.step(xv, uv, v0, dt, &e));
          },
          py::arg("x"), py::arg("u"), py::arg("v0"), py::arg("dt"), py::arg("eps") = py::none(),
          "step(x, u, v0, dt, eps=None) -> x_next: one step of eqs. (3)-(5), x + (f + G u + B eps/sqrt(dt)) dt.\n"
          "dt [s]; eps: (N,) standard normal draws, or None for the noiseless model.")
      .def(
          "jacobians",
          [](const LineModel& l, const py::handle& x, double v0, double dt) {
            const Eigen::VectorXd xv = state_arg(l, x);
            scalar_arg(v0, "v0");
            scalar_arg(dt, "dt", true);
            Eigen::MatrixXd a, b;
            l.jacobians(xv, v0, dt, a, b);
            return py::make_tuple(to_array(a), to_array(b));
          },
          py::arg("x"), py::arg("v0"), py::arg("dt"),
          "jacobians(x, v0, dt) -> (A, B): analytic Jacobians of the discrete noiseless step, A = dx+/dx "
          "(2N x 2N), B = dx+/du (2N x N).")
      .def(
          "equilibrium",
          [](const LineModel& l, const py::handle& t_ref, double v0) {
            return l.equilibrium(vector_arg(t_ref, l.n(), "T_ref (tension set-points [N])", false), v0);
          },
          py::arg("T_ref"), py::arg("v0"),
          "equilibrium(T_ref, v0) -> Equilibrium: eq. (15) speeds and holding torques for tension set-points\n"
          "T_ref [N] and unwind speed v0 [m/s]. ConfigError when a set-point is not physical.")
      .def(
          "equilibrium_torque",
          [](const LineModel& l, const py::handle& t, const py::handle& v) {
            return to_array(l.equilibrium_torque(vector_arg(t, l.n(), "T [N]"), vector_arg(v, l.n(), "v [m/s]")));
          },
          py::arg("T"), py::arg("v"), "equilibrium_torque(T, v) -> u [N m] holding arbitrary (T, v).")
      .def("__repr__", [](const LineModel& l) { return "LineModel(" + py::repr(py::cast(l.params())).cast<std::string>() + ")"; })
      .def(py::pickle([](const LineModel& l) { return py::make_tuple(l.params()); },
                      [](const py::tuple& t) { return LineModel(t[0].cast<LineParams>()); }));

  py::enum_<Integrator> integrator(m, "Integrator", "Plant integrator.");
  integrator.value("euler", Integrator::kEuler, "Euler-Maruyama (substeps = 1: exactly eqs. 3-5)")
      .value("rk4", Integrator::kRk4, "RK4 drift per sub-step plus the noise increment");
  enum_by_name(integrator, {{"euler", Integrator::kEuler}, {"rk4", Integrator::kRk4}});

  py::class_<PlantOptions> plant(m, "PlantOptions",
                                 "Plant options: one attribute per key of [plant] with a field (PlantOptions._table: "
                                 "integrator,\nsubsteps, noise), checked with the key's rule on assignment; seed ([simulation] "
                                 "seed) and params ([plant.line]).");
  table_properties(plant, "PlantOptions");
  plant.def(py::init<>())
      .def_readwrite("seed", &PlantOptions::seed, "noise seed (Philox key; [simulation] seed)")
      .def_readwrite("params", &PlantOptions::params, "plant parameters when they differ from the model's (None; [plant.line])")
      .def("validate", &PlantOptions::validate)
      .def("__repr__", [](const PlantOptions& o) {
        return std::string("PlantOptions(integrator=") + (o.integrator == Integrator::kEuler ? "euler" : "rk4") +
               ", substeps=" + std::to_string(o.substeps) + ", noise=" + (o.noise ? "True" : "False") +
               ", seed=" + std::to_string(o.seed) + ", params=" + (o.params ? "<LineParams>" : "None") + ")";
      });

  py::class_<Plant>(m, "Plant",
                    "Plant(params: LineParams, options: PlantOptions): the simulated line (integrates eqs. 1-2,\n"
                    "optionally finer and with other parameters). reset(x0), then advance(u, v0, dt) per period.")
      .def(py::init([](const LineParams& p, const PlantOptions& o) {
             o.validate();
             return Plant(p, o);
           }),
           py::arg("params"), py::arg("options") = PlantOptions{})
      .def(
          "reset", [](Plant& p, const py::handle& x0) { p.reset(state_arg(p.model(), x0, "x0")); }, py::arg("x0"),
          "reset(x0): set the state (2N,) and the step counter to 0.")
      .def(
          "advance",
          [](Plant& p, const py::handle& u, double v0, double dt) {
            const Eigen::VectorXd uv = torque_arg(p.model(), u);
            scalar_arg(v0, "v0");
            scalar_arg(dt, "dt", true);
            if (p.state().size() != p.model().nx()) raise(config_error, "Plant.advance: call reset(x0) first");
            p.advance(uv, v0, dt);
          },
          py::arg("u"), py::arg("v0"), py::arg("dt"),
          "advance(u, v0, dt): one control period dt [s] with torque u [N m] and unwind speed v0 [m/s] held.")
      .def_property_readonly("state", [](const Plant& p) { return to_array(p.state()); }, "current state [T; v]")
      .def_property_readonly("step_index", &Plant::step_index)
      .def_property_readonly("model", &Plant::model)
      .def("__repr__", [](const Plant& p) {
        return "Plant(n=" + std::to_string(p.model().n()) + ", step_index=" + std::to_string(p.step_index()) + ")";
      });
}

}  // namespace r2r::python
