// Bindings of the controllers' settings structs (every field, keyword construction, repr).
#include "settings.hpp"

#include <algorithm>

#include "r2r/controller.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/pi.hpp"
#include "r2r/qp.hpp"
#ifdef R2R_HAVE_NMPC
#include "r2r/nmpc.hpp"
#endif

namespace r2r::python {

std::string settings_repr(const py::object& self, const char* type, const std::vector<std::string>& fields) {
  std::string s = std::string(type) + "(";
  for (std::size_t i = 0; i < fields.size(); ++i) {
    py::object v = self.attr(fields[i].c_str());
    std::string r = py::isinstance<py::int_>(v) || py::isinstance<py::float_>(v) || py::isinstance<py::list>(v) ||
                            py::isinstance<py::bool_>(v) || py::isinstance<py::str>(v) || v.is_none()
                        ? py::repr(v).cast<std::string>()
                        : (py::hasattr(v, "name") && py::isinstance<py::str>(v.attr("name"))
                               ? "'" + v.attr("name").cast<std::string>() + "'"
                               : py::repr(v).cast<std::string>());
    s += (i ? ", " : "") + fields[i] + "=" + r;
  }
  return s + ")";
}

void settings_apply(const py::object& self, const char* type, const std::vector<std::string>& fields,
                    const py::kwargs& kw) {
  for (auto item : kw) {
    const auto key = item.first.cast<std::string>();
    if (std::find(fields.begin(), fields.end(), key) == fields.end()) {
      std::string list;
      for (const auto& f : fields) list += (list.empty() ? "" : ", ") + f;
      raise(config_error, std::string(type) + ": unknown setting '" + key + "' (settings: " + list + ")");
    }
    py::object current = self.attr(key.c_str());
    py::object value = py::reinterpret_borrow<py::object>(item.second);
    if (py::isinstance<py::str>(value) && py::hasattr(current, "__members__")) {
      try {
        value = py::type::of(current)(value);  // an enum given by name
      } catch (py::error_already_set& e) {
        if (!e.matches(config_error)) throw;
        raise(config_error, std::string(type) + "." + key + " = " + py::str(e.value()).cast<std::string>());
      }
    }
    try {
      self.attr(key.c_str()) = value;
    } catch (py::error_already_set& e) {
      if (e.matches(config_error)) throw;
      raise(config_error, std::string(type) + "." + key + " = " + py::repr(item.second).cast<std::string>() +
                              ": wrong type (must be like " + py::repr(current).cast<std::string>() + ")");
    }
  }
}

void bind_settings(py::module_& m) {
  py::enum_<CostIntegration> ci(m, "CostIntegration", "How the path cost sums stage costs (docs/mppi.md).");
  ci.value("dt", CostIntegration::kDt).value("literal", CostIntegration::kLiteral);
  enum_by_name(ci, {{"dt", CostIntegration::kDt}, {"literal", CostIntegration::kLiteral}});
  py::enum_<ControlCostReference> cc(m, "ControlCostReference", "What 1/2 u'R u penalises.");
  cc.value("deviation", ControlCostReference::kDeviation).value("absolute", ControlCostReference::kAbsolute);
  enum_by_name(cc, {{"deviation", ControlCostReference::kDeviation}, {"absolute", ControlCostReference::kAbsolute}});
  py::enum_<FillRule> fr(m, "FillRule", "How the last control is filled after the shift.");
  fr.value("repeat_last", FillRule::kRepeatLast).value("equilibrium", FillRule::kEquilibrium).value("zero", FillRule::kZero);
  enum_by_name(fr, {{"repeat_last", FillRule::kRepeatLast}, {"equilibrium", FillRule::kEquilibrium}, {"zero", FillRule::kZero}});
  py::enum_<NormalTransform> nt(m, "NormalTransform", "How MPPI turns Philox words into normals (docs/mppi.md, Noise).");
  nt.value("box_muller", NormalTransform::kBoxMuller).value("icdf16", NormalTransform::kIcdf16);
  enum_by_name(nt, {{"box_muller", NormalTransform::kBoxMuller}, {"icdf16", NormalTransform::kIcdf16}});
  py::enum_<MppiIsa> mi(m, "MppiIsa", "CPU ISA path of the fast MPPI (docs/mppi.md, Backend).");
  mi.value("auto", MppiIsa::kAuto).value("avx512", MppiIsa::kAvx512).value("portable", MppiIsa::kPortable);
  enum_by_name(mi, {{"auto", MppiIsa::kAuto}, {"avx512", MppiIsa::kAvx512}, {"portable", MppiIsa::kPortable}});
  m.def("mppi_isas_built", &mppi_isas_built, "the CPU ISA paths built into the library, e.g. 'avx512 portable'");
  m.def("mppi_backend", &mppi_backend, "the CPU ISA path MppiSettings.isa = auto runs here");
  m.def("mppi_cuda_compiled", &mppi_cuda_compiled, "whether the library has the CUDA backend (R2R_CUDA)");
  m.def("mppi_cuda_devices", [] { return mppi_cuda_devices(); }, "CUDA devices the CUDA backend can use");
  py::enum_<LmpcVariant> lv(m, "LmpcVariant", "lmpc (14.A) or lmpc-l1 (14.B, exact L1 via slacks).");
  lv.value("quadratic", LmpcVariant::kQuadratic).value("l1", LmpcVariant::kL1);
  enum_by_name(lv, {{"quadratic", LmpcVariant::kQuadratic}, {"l1", LmpcVariant::kL1}});
  py::enum_<AntiWindup> aw(m, "AntiWindup", "PI anti-windup.");
  aw.value("clamping", AntiWindup::kClamping).value("back_calculation", AntiWindup::kBackCalculation);
  enum_by_name(aw, {{"clamping", AntiWindup::kClamping}, {"back_calculation", AntiWindup::kBackCalculation}});

  py::class_<MppiSettings> ms(m, "MppiSettings",
                              "MPPI settings (docs/mppi.md): samples K, horizon (control moves; H = horizon + 1), lambda, nu, iterations, seed, threads,\n"
                              "cost_integration, control_cost, fill, u_min/u_max [N m] (1 or N entries), target_ess (0 = off),\n"
                              "exploration_std [N m] (1 or N; empty = eq. 10), normals. MppiSettings(**settings).");
  ms.def_readwrite("samples", &MppiSettings::samples, "K rollouts")
      .def_readwrite("horizon", &MppiSettings::horizon, "control moves (>= 1), as make_controller(horizon=); Algorithm 1's H = horizon + 1")
      .def_readwrite("lambda_", &MppiSettings::lambda, "temperature lambda (also scales R)")
      .def_readwrite("nu", &MppiSettings::nu, "exploration variance scale")
      .def_readwrite("iterations", &MppiSettings::iterations, "MPPI iterations per control step")
      .def_readwrite("seed", &MppiSettings::seed, "noise seed")
      .def_readwrite("threads", &MppiSettings::threads, "worker threads (results do not depend on it)")
      .def_readwrite("cost_integration", &MppiSettings::cost_integration)
      .def_readwrite("control_cost", &MppiSettings::control_cost)
      .def_readwrite("fill", &MppiSettings::fill)
      .def_readwrite("u_min", &MppiSettings::u_min, "[N m]")
      .def_readwrite("u_max", &MppiSettings::u_max, "[N m]")
      .def_readwrite("target_ess", &MppiSettings::target_ess, "effective sample size target (0 = off)")
      .def_readwrite("exploration_std", &MppiSettings::exploration_std, "[N m] per-step perturbation std")
      .def_readwrite("normals", &MppiSettings::normals, "box_muller (default) or icdf16 (cheaper; another stream)")
      .def_readwrite("isa", &MppiSettings::isa, "CPU ISA path: auto (default), avx512 or portable")
      .def("validate", &MppiSettings::validate, py::arg("n"));
  settings_class(ms, "MppiSettings",
                 {"samples", "horizon", "lambda_", "nu", "iterations", "seed", "threads", "cost_integration",
                  "control_cost", "fill", "u_min", "u_max", "target_ess", "exploration_std", "normals", "isa"});

  py::class_<qp::QpSettings> qs(m, "QpSettings", "Dense QP solver settings (docs/baselines.md).");
  qs.def_readwrite("max_iter", &qp::QpSettings::max_iter)
      .def_readwrite("feasibility_tol", &qp::QpSettings::feasibility_tol)
      .def_readwrite("dependency_tol", &qp::QpSettings::dependency_tol)
      .def_readwrite("warm_start", &qp::QpSettings::warm_start);
  settings_class(qs, "QpSettings", {"max_iter", "feasibility_tol", "dependency_tol", "warm_start"});

  py::class_<LmpcSettings> ls(m, "LmpcSettings",
                              "Linear MPC settings (docs/baselines.md): variant, horizon, q (2N; empty = default), "
                              "terminal_weight,\ndu_max [N m], r_weight, r_scale, u_min/u_max [N m], q_l1 [1/N], "
                              "l1_regularization, warm_start, qp.");
  ls.def_readwrite("variant", &LmpcSettings::variant)
      .def_readwrite("horizon", &LmpcSettings::horizon)
      .def_readwrite("q", &LmpcSettings::q)
      .def_readwrite("terminal_weight", &LmpcSettings::terminal_weight)
      .def_readwrite("du_max", &LmpcSettings::du_max)
      .def_readwrite("r_weight", &LmpcSettings::r_weight)
      .def_readwrite("r_scale", &LmpcSettings::r_scale)
      .def_readwrite("u_min", &LmpcSettings::u_min)
      .def_readwrite("u_max", &LmpcSettings::u_max)
      .def_readwrite("q_l1", &LmpcSettings::q_l1)
      .def_readwrite("l1_regularization", &LmpcSettings::l1_regularization)
      .def_readwrite("warm_start", &LmpcSettings::warm_start)
      .def_readwrite("qp", &LmpcSettings::qp)
      .def("validate", &LmpcSettings::validate, py::arg("n"));
  settings_class(ls, "LmpcSettings",
                 {"variant", "horizon", "q", "terminal_weight", "du_max", "r_weight", "r_scale", "u_min", "u_max",
                  "q_l1", "l1_regularization", "warm_start", "qp"});

  py::class_<PiSettings> ps(m, "PiSettings",
                            "Decentralised PI settings (docs/baselines.md): kp [N m/N], ki [N m/(N s)], kv [N m s/m] "
                            "(1 or N entries),\nu_min/u_max [N m], anti_windup, tracking_time [s], feed_forward.");
  ps.def_readwrite("kp", &PiSettings::kp)
      .def_readwrite("ki", &PiSettings::ki)
      .def_readwrite("kv", &PiSettings::kv)
      .def_readwrite("u_min", &PiSettings::u_min)
      .def_readwrite("u_max", &PiSettings::u_max)
      .def_readwrite("anti_windup", &PiSettings::anti_windup)
      .def_readwrite("tracking_time", &PiSettings::tracking_time)
      .def_readwrite("feed_forward", &PiSettings::feed_forward)
      .def("validate", &PiSettings::validate, py::arg("n"));
  settings_class(ps, "PiSettings",
                 {"kp", "ki", "kv", "u_min", "u_max", "anti_windup", "tracking_time", "feed_forward"});

#ifdef R2R_HAVE_NMPC
  py::class_<NmpcSettings> ns(m, "NmpcSettings", "Ipopt NMPC settings (docs/baselines.md).");
  ns.def_readwrite("horizon", &NmpcSettings::horizon)
      .def_readwrite("q", &NmpcSettings::q)
      .def_readwrite("terminal_weight", &NmpcSettings::terminal_weight)
      .def_readwrite("du_max", &NmpcSettings::du_max)
      .def_readwrite("r_weight", &NmpcSettings::r_weight)
      .def_readwrite("r_scale", &NmpcSettings::r_scale)
      .def_readwrite("u_min", &NmpcSettings::u_min)
      .def_readwrite("u_max", &NmpcSettings::u_max)
      .def_readwrite("max_iter", &NmpcSettings::max_iter)
      .def_readwrite("tol", &NmpcSettings::tol)
      .def("validate", &NmpcSettings::validate, py::arg("n"));
  settings_class(ns, "NmpcSettings",
                 {"horizon", "q", "terminal_weight", "du_max", "r_weight", "r_scale", "u_min", "u_max", "max_iter", "tol"});
#endif
}

}  // namespace r2r::python
