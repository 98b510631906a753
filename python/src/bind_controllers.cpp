// Bindings of the controllers: the r2r.Controller base (C++ controllers and Python subclasses), MPPI,
// LMPC, PI, NMPC, make_controller (the CLI's factory) and the closed loop.
#include <chrono>
#include <cmath>
#include <limits>

#include "controllers.hpp"
#include "r2r/diagnostics.hpp"
#include "r2r/error.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/pi.hpp"
#include "r2r/qp.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/settings_keys.hpp"
#ifdef R2R_HAVE_NMPC
#include "r2r/nmpc.hpp"
#endif

namespace r2r::python {

namespace {

/// The result of Controller.step from Python.
struct StepResult {
  py::array_t<double> u;
  std::string status;
  double compute_time_s = 0.0;
  int iterations = 0;
  double cost = 0.0;
  py::dict diagnostics;
};

/// The reference window a Python controller's step() receives (arrays, one row per point).
struct ReferenceWindow {
  py::array_t<double> t, v0, T, v, u_eq;
  int size = 0;
};

py::handle self_of(const Controller* c) {
  return py::detail::get_object_handle(c, py::detail::get_type_info(typeid(Controller)));
}

/// The Python subclass's own attribute `attr` (None when only the C++ base defines it).
py::object own_attr(py::handle self, const char* attr) {
  py::object base = py::module_::import("r2r._r2r").attr("Controller");
  py::object cls = py::type::of(self);
  py::object a = py::getattr(cls, attr, py::none());
  if (a.is_none() || a.is(py::getattr(base, attr, py::none()))) return py::none();
  py::object v = py::getattr(self, attr);
  if (PyCallable_Check(v.ptr())) v = v();
  return v;
}

/// The Python subclass's own integer attribute `attr` of controller c, at least lo (lo when it has
/// none, or c is no Python object).
int own_int_at_least(const Controller* c, const char* attr, int lo) {
  py::gil_scoped_acquire gil;
  py::handle self = self_of(c);
  if (!self) return lo;
  py::object v = own_attr(self, attr);
  if (v.is_none()) return lo;
  return std::max(lo, v.cast<int>());
}

ReferenceWindow window_of(std::span<const ReferencePoint> ref) {
  ReferenceWindow w;
  const auto h = static_cast<py::ssize_t>(ref.size());
  const py::ssize_t n = h > 0 ? ref[0].T.size() : 0;
  w.size = static_cast<int>(h);
  w.t = py::array_t<double>(h);
  w.v0 = py::array_t<double>(h);
  w.T = py::array_t<double>({h, n});
  w.v = py::array_t<double>({h, n});
  w.u_eq = py::array_t<double>({h, n});
  auto T = w.T.mutable_unchecked<2>(), v = w.v.mutable_unchecked<2>(), u = w.u_eq.mutable_unchecked<2>();
  for (py::ssize_t k = 0; k < h; ++k) {
    const ReferencePoint& p = ref[static_cast<std::size_t>(k)];
    w.t.mutable_data()[k] = p.t;
    w.v0.mutable_data()[k] = p.v0;
    for (py::ssize_t i = 0; i < n; ++i) {
      T(k, i) = p.T[i];
      v(k, i) = p.v[i];
      u(k, i) = p.u_eq[i];
    }
  }
  return w;
}

/// N of a controller (Controller::n(); -1 for a Python controller that declares no n).
int controller_n(const Controller& c) {
  const int n = c.n();
  return n >= 1 ? n : -1;
}

/// A ReferenceWindow back as points (a Python controller handing its window to a C++ one).
std::vector<ReferencePoint> points_of(const ReferenceWindow& w) {
  std::vector<ReferencePoint> pts(static_cast<std::size_t>(w.size));
  auto T = w.T.unchecked<2>(), v = w.v.unchecked<2>(), u = w.u_eq.unchecked<2>();
  for (py::ssize_t k = 0; k < w.size; ++k) {
    ReferencePoint& p = pts[static_cast<std::size_t>(k)];
    p.t = w.t.at(k);
    p.v0 = w.v0.at(k);
    const auto n = w.T.shape(1);
    p.T.resize(n);
    p.v.resize(n);
    p.u_eq.resize(n);
    for (py::ssize_t i = 0; i < n; ++i) {
      p.T[i] = T(k, i);
      p.v[i] = v(k, i);
      p.u_eq[i] = u(k, i);
    }
  }
  return pts;
}

std::vector<ReferencePoint> reference_arg(const py::handle& reference, int n) {
  std::vector<ReferencePoint> pts;
  if (py::isinstance<ReferenceWindow>(reference)) {
    pts = points_of(reference.cast<const ReferenceWindow&>());
  } else if (py::isinstance<ReferencePoint>(reference)) {
    pts.push_back(reference.cast<ReferencePoint>());
  } else {
    try {
      pts = reference.cast<std::vector<ReferencePoint>>();
    } catch (const py::cast_error&) {
      throw py::type_error(
          "reference: must be a ReferencePoint, a list of them (Scenario.reference_window(k, h)) or a ReferenceWindow");
    }
  }
  if (pts.empty()) raise(config_error, "reference: is empty, must hold at least one ReferencePoint");
  for (std::size_t k = 0; k < pts.size(); ++k) {
    const ReferencePoint& p = pts[k];
    if (p.T.size() != n || p.v.size() != n || p.u_eq.size() != n)
      raise(config_error, "reference[" + std::to_string(k) + "]: has " + std::to_string(p.T.size()) +
                              " spans, the controller has N = " + std::to_string(n));
    if (!std::isfinite(p.t) || !std::isfinite(p.v0) || !p.T.allFinite() || !p.v.allFinite() || !p.u_eq.allFinite())
      raise(config_error, "reference[" + std::to_string(k) + "]: must be finite");
  }
  return pts;
}

py::dict diagnostics_of(const Controller& c) {
  py::dict d;
  // The numbers every controller (and wrapper) reports through the base class; below, the
  // controller-specific arrays and names of the plain ones (as before issue 17).
  StepDiagnostics sd;
  c.step_diagnostics(sd);
  for (const StepDiagnostic& e : sd.items()) d[py::str(e.name)] = e.value;
  if (const auto* m = dynamic_cast<const MppiController*>(&c)) {
    const MppiDiagnostics& g = m->last_diagnostics();
    d["status"] = to_string(g.status);
    d["iterations"] = g.iterations;
    d["ess"] = g.ess;
    d["temperature"] = g.temperature;
    d["min_cost"] = g.min_cost;
    d["mean_cost"] = g.mean_cost;
    py::dict share;
    for (std::size_t j = 0; j < g.term_names.size() && j < g.term_share.size(); ++j)
      share[py::str(g.term_names[j])] = g.term_share[j];
    d["term_share"] = share;
    d["controls"] = to_array(g.controls);
    d["time_sampling_s"] = g.time_sampling_s;
    d["time_rollout_s"] = g.time_rollout_s;
    d["time_update_s"] = g.time_update_s;
    d["time_total_s"] = g.time_total_s;
  } else if (const auto* l = dynamic_cast<const LmpcController*>(&c)) {
    const LmpcDiagnostics& g = l->diagnostics();
    d["qp_status"] = qp::to_string(g.qp_status);
    d["qp_iterations"] = g.qp_iterations;
    d["active_constraints"] = g.active_constraints;
    d["qp_solve_time_s"] = g.qp_solve_time_s;
    d["build_time_s"] = g.build_time_s;
    d["relinearized"] = g.relinearized;
    d["plan"] = to_array(g.plan);
  } else if (const auto* p = dynamic_cast<const PiController*>(&c)) {
    d["integrators"] = to_array(p->integrators());
#ifdef R2R_HAVE_NMPC
  } else if (const auto* nm = dynamic_cast<const NmpcController*>(&c)) {
    d["ipopt_status"] = nm->last_ipopt_status();
    d["plan"] = to_array(nm->plan());
#endif
  }
  return d;
}

StepResult step_from_python(const py::object& self, double t, const py::handle& x, const py::handle& reference,
                            bool allow_invalid) {
  Controller& c = self.cast<Controller&>();
  if (!std::isfinite(t)) raise(config_error, "t = " + check::fmt(t) + ": must be finite");
  int n = controller_n(c);
  if (n < 0) {  // unknown controller: take N from the state
    const auto len = py::len(x);
    n = static_cast<int>(len / 2);
  }
  const std::vector<ReferencePoint> ref = reference_arg(reference, n);
  const Eigen::VectorXd xv = vector_arg(x, 2 * n, "x (state [T_1..T_N, v_1..v_N])", !allow_invalid);
  ControlInput in;
  in.t = t;
  in.x = &xv;
  in.reference = ref;
  StepResult r;
  ControlOutput out;
  const auto t0 = std::chrono::steady_clock::now();
  out = without_gil([&] { return c.step(in); });
  r.compute_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.u = to_array(out.u);
  r.status = to_string(out.status);
  r.iterations = out.iterations;
  r.cost = out.cost;
  r.diagnostics = diagnostics_of(c);
  return r;
}

}  // namespace

// ---- PyController -------------------------------------------------------------------------------

std::string PyController::name() const {
  py::gil_scoped_acquire gil;
  py::handle self = self_of(this);
  if (!self) return "python";
  py::object v = own_attr(self, "name");
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  return py::type::of(self).attr("__name__").cast<std::string>();
}

int PyController::n() const { return own_int_at_least(this, "n", 0); }

int PyController::horizon() const { return own_int_at_least(this, "horizon", 1); }

void PyController::reset() {
  py::gil_scoped_acquire gil;
  if (py::function f = py::get_override(static_cast<const Controller*>(this), "reset")) f();
}

const ControlOutput& PyController::step(const ControlInput& in) {
  py::gil_scoped_acquire gil;
  py::function f = py::get_override(static_cast<const Controller*>(this), "step");
  if (!f) throw py::type_error("r2r.Controller subclass must define step(self, t, x, reference)");
  const auto n = in.x->size() / 2;
  py::object res = f(in.t, to_array(*in.x), window_of(in.reference));
  out_.u = vector_arg(res, n, name() + ".step() return value (torques [N m])");
  out_.status = ControlStatus::kOk;
  return out_;
}

// ---- HeldController -----------------------------------------------------------------------------

HeldController::HeldController(py::object obj) : obj_(std::move(obj)), c_(obj_.cast<Controller*>()) {}
HeldController::~HeldController() {
  py::gil_scoped_acquire gil;
  obj_ = py::object();
}

// ---- factory ------------------------------------------------------------------------------------

std::vector<std::string> kinds() { return io::controller_kinds(); }

// The keywords that are flags (io::run_flags, as `r2r run`'s, with its rules) as section values of
// the kind's sections (io::flag_section_value), and seed (the run seed: ScenarioFile::run_seed).
std::vector<io::SectionValue> flag_values_from(const py::dict& kw, const io::ControllerKind& kind,
                                               std::optional<std::uint64_t>& seed) {
  std::vector<io::SectionValue> out;
  for (auto item : kw) {
    std::string key = item.first.cast<std::string>();
    const py::handle v = item.second;
    if (key == "lambda_") key = "lambda";
    if (key == "seed") {
      if (py::isinstance<py::bool_>(v) || !py::isinstance<py::int_>(v) || v.cast<py::int_>() < py::int_(0))
        raise(config_error, "seed = " + py::repr(v).cast<std::string>() + ": must be a non-negative integer");
      seed = v.cast<std::uint64_t>();
      continue;
    }
    const io::RunFlag* flag = io::find_run_flag(key);
    if (!flag) {
      std::string names;
      for (const io::RunFlag& f : io::run_flags()) names += f.name + ", ";
      raise(config_error, "unknown override '" + key + "' (one of " + names + "seed)");
    }
    // Python values as the flag's text, checked by the same rules as `r2r run`.
    std::string text;
    const bool is_bool = py::isinstance<py::bool_>(v);
    switch (flag->type) {
      case io::RunFlag::Type::kInteger:
        if (is_bool || !py::isinstance<py::int_>(v)) raise(config_error, key + " = " + py::repr(v).cast<std::string>() + ": must be an integer");
        text = py::str(v).cast<std::string>();
        break;
      case io::RunFlag::Type::kNumber:
        if (is_bool || !(py::isinstance<py::int_>(v) || py::isinstance<py::float_>(v)))
          raise(config_error, key + " = " + py::repr(v).cast<std::string>() + ": must be a number");
        text = check::fmt(v.cast<double>());
        break;
      case io::RunFlag::Type::kBool:
        if (!is_bool) raise(config_error, key + " = " + py::repr(v).cast<std::string>() + ": must be True or False");
        text = v.cast<bool>() ? "true" : "false";
        break;
      case io::RunFlag::Type::kChoice:
        if (!py::isinstance<py::str>(v)) raise(config_error, key + " = " + py::repr(v).cast<std::string>() + ": must be a string");
        text = v.cast<std::string>();
        break;
    }
    try {
      if (auto sv = io::flag_section_value(*flag, text, kind, key + " = " + py::repr(v).cast<std::string>()))
        out.push_back(std::move(*sv));
    } catch (const ConfigError& e) {
      raise(config_error, e.what());
    }
  }
  return out;
}

namespace {
/// The __repr__ of a controller with settings: "Name(<repr of its settings>)".
auto controller_repr(std::string name) {
  return [name = std::move(name)](const py::object& self) {
    return name + "(" + py::repr(self.attr("settings")).cast<std::string>() + ")";
  };
}

/// A controller class built as C(model, dt, settings=S()), its settings readable, its repr
/// controller_repr's.
template <class C, class S>
py::class_<C, Controller> bind_controller_with_settings(py::module_& m, const char* name, const char* doc) {
  py::class_<C, Controller> cls(m, name, doc, py::dynamic_attr());
  cls.def(py::init([](const LineModel& model, double dt, const S& s) { return std::make_unique<C>(model, dt, s); }),
          py::arg("model"), py::arg("dt"), py::arg("settings") = S{})
      .def_property_readonly("settings", &C::settings)
      .def("__repr__", controller_repr(name));
  return cls;
}

// A Python value as a TOML literal (for a controller-section key given as a keyword).
std::string toml_literal(const py::handle& v, const std::string& where) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::int_>(v)) return py::str(v).cast<std::string>();
  if (py::isinstance<py::float_>(v)) return py::repr(v).cast<std::string>();  // shortest round trip
  if (py::isinstance<py::str>(v)) {
    std::string out = "\"";
    for (char c : v.cast<std::string>()) {
      if (c == '"' || c == '\\') out += '\\';
      if (static_cast<unsigned char>(c) < 0x20) raise(config_error, where + ": control characters are not allowed");
      out += c;
    }
    return out + "\"";
  }
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v) ||
      (py::hasattr(v, "tolist") && py::hasattr(v, "shape"))) {
    py::object seq = py::hasattr(v, "tolist") ? v.attr("tolist")() : py::reinterpret_borrow<py::object>(v);
    std::string out = "[";
    bool first = true;
    for (const py::handle item : seq) {
      out += (first ? "" : ", ") + toml_literal(item, where);
      first = false;
    }
    return out + "]";
  }
  raise(config_error, where + " = " + py::repr(v).cast<std::string>() + ": must be a number, bool, str or a list of them");
  return "";
}
}  // namespace

Settings settings_from(const io::ScenarioFile& file, const io::ControllerKind& kind, const py::dict& kw) {
  Settings out;
  py::dict flags;
  std::vector<io::SectionValue> values;  // the other keys, then the flags (a later one wins, as before)
  for (auto item : kw) {
    const std::string key = item.first.cast<std::string>();
    const bool is_flag = key == "seed" || key == "lambda_" || io::find_run_flag(key) != nullptr;
    if (is_flag) {
      flags[item.first] = item.second;
    } else if (key == "sections") {
      if (!py::isinstance<py::dict>(item.second))
        raise(config_error, "sections = " + py::repr(item.second).cast<std::string>() + ": must be a dict {section: {key: value}}");
      for (auto sec : item.second.cast<py::dict>()) {
        const std::string section = py::str(sec.first).cast<std::string>();
        if (!py::isinstance<py::dict>(sec.second))
          raise(config_error, "sections['" + section + "']: must be a dict {key: value}");
        if (py::len(sec.second) == 0) raise(config_error, "sections['" + section + "']: is empty, give at least one key");
        for (auto kv : sec.second.cast<py::dict>()) {
          const std::string k = py::str(kv.first).cast<std::string>();
          values.push_back({section, k, toml_literal(kv.second, section + "." + k)});
        }
      }
    } else {
      try {
        values.push_back({io::section_of_key(key, kind, "make_controller"), key, toml_literal(item.second, key)});
      } catch (const ConfigError& e) {
        raise(config_error, e.what());
      }
    }
  }
  std::optional<std::uint64_t> seed;
  for (io::SectionValue& v : flag_values_from(flags, kind, seed)) values.push_back(std::move(v));
  try {
    out.file = io::with_section_values(file, values, "make_controller");
  } catch (const ConfigError& e) {
    raise(config_error, e.what());
  }
  if (seed) out.file = io::with_run_seed(std::move(out.file), *seed);
  return out;
}

// ---- bindings -----------------------------------------------------------------------------------

void bind_controllers(py::module_& m) {
  py::class_<StepResult>(m, "StepResult",
                         "What Controller.step returns: u (N,) [N m], status, compute_time_s [s] (wall time of the C++ "
                         "step),\niterations, cost and diagnostics (dict: MPPI ess, temperature, term_share, ...; LMPC "
                         "qp_status, ...).")
      .def_readonly("u", &StepResult::u)
      .def_readonly("status", &StepResult::status)
      .def_readonly("compute_time_s", &StepResult::compute_time_s)
      .def_readonly("iterations", &StepResult::iterations)
      .def_readonly("cost", &StepResult::cost)
      .def_readonly("diagnostics", &StepResult::diagnostics)
      .def("__repr__", [](const StepResult& r) {
        return "StepResult(u=" + py::repr(r.u).cast<std::string>() + ", status='" + r.status +
               "', compute_time_s=" + check::fmt(r.compute_time_s) + ", iterations=" + std::to_string(r.iterations) + ")";
      });

  py::class_<ReferenceWindow>(m, "ReferenceWindow",
                              "The reference a Python controller's step() receives: row k is the reference at t + k dt.\n"
                              "t, v0 (h,) [s, m/s]; T, v, u_eq (h, N) [N, m/s, N m].")
      .def_readonly("t", &ReferenceWindow::t)
      .def_readonly("v0", &ReferenceWindow::v0)
      .def_readonly("T", &ReferenceWindow::T)
      .def_readonly("v", &ReferenceWindow::v)
      .def_readonly("u_eq", &ReferenceWindow::u_eq)
      .def("__len__", [](const ReferenceWindow& w) { return w.size; });

  py::class_<Controller, PyController>(
      m, "Controller",
      "Base of every controller. C++ controllers: reset(), step(t, x, reference) -> StepResult.\n"
      "Python controllers subclass it (call super().__init__()), define step(self, t, x, reference) -> (N,)\n"
      "torques [N m] (x: (2N,) state, reference: ReferenceWindow), and optionally reset(self), name and\n"
      "horizon (attributes or methods; horizon = reference points wanted, default 1) and n (rollers; default:\n"
      "from the state). They run in\n"
      "run_closed_loop and run_experiment like C++ controllers.",
      py::dynamic_attr())
      .def(py::init<>())
      .def_property_readonly("name", &Controller::name)
      .def_property_readonly("horizon", &Controller::horizon, "reference points step() wants")
      .def_property_readonly("n", &Controller::n, "rollers N the controller controls (0: a Python controller without n)")
      .def("reset", [](Controller& c) { without_gil([&] { c.reset(); }); }, "reset(): clear warm starts and state")
      .def("step", &step_from_python, py::arg("t"), py::arg("x"), py::arg("reference"), py::arg("allow_invalid") = false,
           "step(t, x, reference, allow_invalid=False) -> StepResult. t [s]; x (2N,) state [N, m/s]; reference: a\n"
           "ReferencePoint or a list (Scenario.reference_window(k, h)). A non-finite x raises ConfigError unless\n"
           "allow_invalid (then the controller's safe control and status 'invalid_state' come back).")
      .def("diagnostics", [](const Controller& c) { return diagnostics_of(c); }, "diagnostics of the last step (dict)")
      .def("__repr__", [](const Controller& c) {
        return "<" + c.name() + " controller, horizon " + std::to_string(c.horizon()) + ">";
      });

  py::class_<MppiController, Controller>(m, "MppiController",
                                         "MppiController(model, dt, settings=MppiSettings(), cost=CostSpec): fast CPU "
                                         "MPPI (docs/mppi.md).",
                                         py::dynamic_attr())
      .def(py::init([](const LineModel& model, double dt, const MppiSettings& s, const CostSpec& cost) {
             // QuadraticTracking silently uses min(2N, q.size()) channels: a wrong size is an error here.
             for (const auto* list : {&cost.stage, &cost.terminal})
               for (std::size_t j = 0; j < list->size(); ++j)
                 if (const auto* q = dynamic_cast<const QuadraticTracking*>((*list)[j].term.get()))
                   if (q->q().size() != model.nx())
                     raise(config_error, std::string("cost.") + (list == &cost.stage ? "stage" : "terminal") + "[" +
                                             std::to_string(j) + "] (quadratic): q has " + std::to_string(q->q().size()) +
                                             " entries, must have 2N = " + std::to_string(model.nx()));
             return std::make_unique<MppiController>(model, dt, s, cost);
           }),
           py::arg("model"), py::arg("dt"), py::arg("settings"), py::arg("cost"))
      .def_property_readonly("settings", &MppiController::settings)
      .def_property_readonly("r_diag", [](const MppiController& c) { return to_array(c.r_diag()); }, "R of eq. (8)")
      .def_property_readonly("block_size",
                             [](const MppiController& c) {
                               return mppi_block_size(c.n(), mppi_steps(c.settings()),
                                                        c.settings().samples);
                             },
                             "samples per block (one cost-term call covers one block at one time index)")
      .def("last_costs",
           [](const MppiController& c) {
             auto s = c.last_costs();
             py::array_t<float> a(static_cast<py::ssize_t>(s.size()));
             std::copy(s.begin(), s.end(), a.mutable_data());
             return a;
           },
           "S_k of every sample of the last iteration (K,)")
      .def("nominal", [](const MppiController& c) { return to_array(c.nominal()); })
      .def("__repr__", controller_repr("MppiController"));

  bind_controller_with_settings<LmpcController, LmpcSettings>(
      m, "LmpcController", "LmpcController(model, dt, settings=LmpcSettings()): linear MPC (lmpc / lmpc-l1).")
      .def_property_readonly("r_diag", [](const LmpcController& c) { return to_array(c.r_diag()); })
      .def_property_readonly("q_diag", [](const LmpcController& c) { return to_array(c.q_diag()); });

  bind_controller_with_settings<PiController, PiSettings>(
      m, "PiController", "PiController(model, dt, settings=PiSettings()): decentralised PI + feed-forward.");

#ifdef R2R_HAVE_NMPC
  py::class_<NmpcController, Controller>(m, "NmpcController",
                                         "NmpcController(model, dt, settings=NmpcSettings()): Ipopt NMPC (offline bound).",
                                         py::dynamic_attr())
      .def(py::init([](const LineModel& model, double dt, const NmpcSettings& s) {
             return std::make_unique<NmpcController>(model, dt, s);
           }),
           py::arg("model"), py::arg("dt"), py::arg("settings") = NmpcSettings{});
#endif

  m.def("controller_kinds", &kinds, "Base names make_controller accepts (as `r2r run -c`), without the suffixes (+kf, +drive, +effects, +oracle, +startup).");
  m.def(
      "parse_controller_kind",
      [](const std::string& kind, const std::string& what) {
        const io::ControllerKind k = io::parse_controller_kind(kind, what);
        py::dict d;
        d["base"] = k.base;
        d["drive"] = k.drive;
        d["kf"] = k.kf;
        d["effects"] = k.effects;
        d["startup"] = k.startup;
        d["oracle"] = k.oracle;
        d["canonical"] = k.canonical();
        return d;
      },
      py::arg("kind"), py::arg("what") = "kind",
      "parse_controller_kind(kind) -> {'base', 'drive', 'kf', 'effects', 'startup', 'oracle', 'canonical'}: the kind\n"
      "grammar of make_controller (base kind, suffixes +kf, +drive, +effects, +oracle (needs +effects: the plant's\n"
      "true hidden states, an upper bound) and +startup each at most once, in any\n"
      "order, at most 64 characters);\n"
      "ConfigError naming the kind and the rule it breaks.");
  m.def(
      "_make_controller",
      [](const PyScenario& s, const std::string& kind, const py::dict& kw) {
        const io::ControllerKind k = io::parse_controller_kind(kind);  // the grammar, parsed once
        const Settings st = settings_from(s.file, k, kw);
        std::unique_ptr<Controller> c = io::make_controller(k, st.file);
        return py::cast(std::move(c));
      },
      py::arg("scenario"), py::arg("kind"), py::arg("overrides"));

  m.def(
      "_run_closed_loop",
      [](const PyScenario& s, const py::object& controller, const py::object& seed, const py::object& noise) {
        if (!py::isinstance<Controller>(controller)) throw py::type_error("controller: must be an r2r.Controller");
        Scenario sc = s.file.scenario;
        if (!seed.is_none()) sc.plant.seed = seed.cast<std::uint64_t>();
        if (!noise.is_none()) sc.plant.noise = noise.cast<bool>();
        Controller& c = controller.cast<Controller&>();  // run_closed_loop refuses another N (Controller::n())
        PyTrajectory p;
        p.closed_loop = true;
        p.tr = without_gil([&] { return run_closed_loop(sc, c); });
        return p;
      },
      py::arg("scenario"), py::arg("controller"), py::arg("seed") = py::none(), py::arg("noise") = py::none());
}

}  // namespace r2r::python
