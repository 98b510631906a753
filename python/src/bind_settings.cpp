// Bindings of the controllers' settings structs: attributes from the key tables (settings.hpp,
// table_properties), the fields without a key bound by hand, keyword construction, repr.
#include "settings.hpp"

#include <algorithm>
#include <map>
#include <optional>
#include <type_traits>
#include <variant>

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

namespace {
// Python enum types by their sorted member names ("dt|literal"). Borrowed handles: the types live in
// the module as long as the interpreter does.
std::map<std::string, py::handle>& choice_enums() {
  static std::map<std::string, py::handle> m;
  return m;
}
std::string choices_key(std::vector<std::string> names) {
  std::sort(names.begin(), names.end());
  std::string k;
  for (const auto& n : names) k += (k.empty() ? "" : "|") + n;
  return k;
}
}  // namespace

void register_choice_enum(const py::handle& type, std::vector<std::string> names) {
  choice_enums()[choices_key(std::move(names))] = type;
}

py::object enum_of_choices(const std::vector<std::string>& choices) {
  const auto it = choice_enums().find(choices_key(choices));
  return it == choice_enums().end() ? py::none() : py::reinterpret_borrow<py::object>(it->second);
}

std::optional<io::FieldValue> field_value_of(const py::handle& v) {
  if (PyBool_Check(v.ptr())) return io::FieldValue{v.cast<bool>()};
  if (py::isinstance<py::str>(v)) return io::FieldValue{v.cast<std::string>()};
  if (py::hasattr(py::type::of(v), "__members__") && py::hasattr(v, "name")) {  // an enum member: its name
    py::object name = v.attr("name");
    if (py::isinstance<py::str>(name)) return io::FieldValue{name.cast<std::string>()};
  }
  if (PyLong_Check(v.ptr()) || (PyIndex_Check(v.ptr()) && !PyFloat_Check(v.ptr()) && !py::isinstance<py::array>(v))) {
    try {
      return io::FieldValue{static_cast<std::int64_t>(py::int_(py::reinterpret_borrow<py::object>(v)).cast<long long>())};
    } catch (const py::cast_error&) {
      return io::FieldValue{py::float_(py::reinterpret_borrow<py::object>(v)).cast<double>()};  // beyond 64 bits
    } catch (const py::error_already_set&) {
      return std::nullopt;
    }
  }
  if (PyFloat_Check(v.ptr())) return io::FieldValue{v.cast<double>()};
  if (py::isinstance<py::sequence>(v) || py::isinstance<py::array>(v)) {
    std::vector<double> out;
    try {
      for (const py::handle& e : py::iter(v)) {
        if (PyBool_Check(e.ptr()) || py::isinstance<py::str>(e)) return std::nullopt;
        if (!PyFloat_Check(e.ptr()) && !PyLong_Check(e.ptr()) && !PyIndex_Check(e.ptr()) && !py::hasattr(e, "__float__"))
          return std::nullopt;
        out.push_back(py::float_(py::reinterpret_borrow<py::object>(e)).cast<double>());
      }
    } catch (const py::error_already_set&) {  // a 0-d or 2-d array, an entry float() refuses
      return std::nullopt;
    }
    return io::FieldValue{std::move(out)};
  }
  if (py::hasattr(v, "__float__")) {  // numpy floating scalars other than float64
    try {
      return io::FieldValue{py::float_(py::reinterpret_borrow<py::object>(v)).cast<double>()};
    } catch (const py::error_already_set&) {
      return std::nullopt;
    }
  }
  return std::nullopt;
}

io::FieldValue field_value_or_raise(const py::handle& v, const std::string& where, const std::string& rule,
                                    const std::string& name) {
  std::optional<io::FieldValue> value = field_value_of(v);
  if (!value)
    raise(config_error, where + " = " + py::repr(v).cast<std::string>() + ": wrong type, must be " + rule + " (the rule of " +
                            name + ")");
  return std::move(*value);
}

py::object field_value_to_py(const io::FieldValue& v, const std::vector<std::string>& choices) {
  return std::visit(
      [&](auto&& x) -> py::object {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, std::string>) {
          py::object e = enum_of_choices(choices);
          return e.is_none() ? py::object(py::str(x)) : e(x);
        } else {
          return py::cast(x);
        }
      },
      v);
}

std::string attribute_of_key(const std::string& key) {
  return py::module_::import("keyword").attr("iskeyword")(key).cast<bool>() ? key + "_" : key;
}

py::dict table_entry(const std::string& key, const std::string& section, io::FieldType type, const std::string& unit,
                     const std::string& doc, const std::string& rule, const std::vector<std::string>& choices) {
  static const char* const kTypes[] = {"number", "integer", "bool", "numbers", "choice"};
  py::dict d;
  d["key"] = key;
  d["section"] = section;
  d["type"] = kTypes[static_cast<int>(type)];
  d["unit"] = unit;
  d["doc"] = doc;
  d["rule"] = rule;
  d["choices"] = py::tuple(py::cast(choices));
  return d;
}

void settings_apply(const py::object& self, const char* type, const std::vector<std::string>& fields,
                    const py::kwargs& kw) {
  const py::dict table = py::type::of(self).attr("_table");
  for (auto item : kw) {
    auto key = item.first.cast<std::string>();
    if (std::find(fields.begin(), fields.end(), key) == fields.end())
      for (auto entry : table)  // the TOML spelling of an attribute (lambda for lambda_)
        if (entry.second.cast<py::dict>()["key"].cast<std::string>() == key) key = entry.first.cast<std::string>();
    if (std::find(fields.begin(), fields.end(), key) == fields.end()) {
      std::string list;
      for (const auto& f : fields) list += (list.empty() ? "" : ", ") + f;
      raise(config_error, std::string(type) + ": unknown setting '" + key + "' (settings: " + list + ")");
    }
    py::object current = self.attr(key.c_str());
    py::object value = py::reinterpret_borrow<py::object>(item.second);
    // A hand-bound enum given by name (the table's attributes take names themselves).
    if (!table.contains(key) && py::isinstance<py::str>(value) && py::hasattr(current, "__members__")) {
      try {
        value = py::type::of(current)(value);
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
  named_enum(m, "CostIntegration", "How the path cost sums stage costs (docs/mppi.md).", {CostIntegration::kDt, CostIntegration::kLiteral});
  named_enum(m, "ControlCostReference", "What 1/2 u'R u penalises.", {ControlCostReference::kDeviation, ControlCostReference::kAbsolute});
  named_enum(m, "FillRule", "How the last control is filled after the shift.",
             {FillRule::kRepeatLast, FillRule::kEquilibrium, FillRule::kZero});
  named_enum(m, "NormalTransform", "How MPPI turns Philox words into normals (docs/mppi.md, Noise).",
             {NormalTransform::kBoxMuller, NormalTransform::kIcdf16});
  named_enum(m, "MppiIsa", "CPU ISA path of the fast MPPI (docs/mppi.md, Backend).", {MppiIsa::kAuto, MppiIsa::kAvx512, MppiIsa::kPortable});
  m.def("mppi_isas_built", &mppi_isas_built, "the CPU ISA paths built into the library, e.g. 'avx512 portable'");
  m.def("mppi_backend", &mppi_backend, "the CPU ISA path MppiSettings.isa = auto runs here");
  m.def("mppi_cuda_compiled", &mppi_cuda_compiled, "whether the library has the CUDA backend (R2R_CUDA)");
  m.def("mppi_cuda_devices", [] { return mppi_cuda_devices(); }, "CUDA devices the CUDA backend can use");
  py::enum_<LmpcVariant> lv(m, "LmpcVariant", "lmpc (14.A) or lmpc-l1 (14.B, exact L1 via slacks).");
  lv.value("quadratic", LmpcVariant::kQuadratic).value("l1", LmpcVariant::kL1);
  enum_by_name(lv, {{"quadratic", LmpcVariant::kQuadratic}, {"l1", LmpcVariant::kL1}});
  named_enum(m, "AntiWindup", "PI anti-windup.", {AntiWindup::kClamping, AntiWindup::kBackCalculation});
  named_enum(m, "MppiBackend", "Where MppiController runs its step (docs/mppi.md, CUDA backend).", {MppiBackend::kCpu, MppiBackend::kCuda});
  named_enum(m, "CollapseRemedy", "What MPPI does while its weights are collapsed (MppiSettings.on_collapse).",
             {CollapseRemedy::kNone, CollapseRemedy::kEssTemperature});
  named_enum(m, "UncertaintyDistribution", "How MPPI draws the line's parameter factors.",
             {UncertaintyDistribution::kNormal, UncertaintyDistribution::kUniform});
  named_enum(m, "UncertaintyRisk", "A perturbation's path cost over the parameter sets: mean or CVaR.",
             {UncertaintyRisk::kMean, UncertaintyRisk::kCvar});
  named_enum(m, "LmpcSolver", "The LMPC's QP path: auto, dense or sparse.", {LmpcSolver::kAuto, LmpcSolver::kDense, LmpcSolver::kSparse});

  // The settings classes: one attribute per key of their tables (table_properties; `r2r keys
  // SECTION`, docs/python.md "Settings classes"), then the fields that have no key of their own.
  py::class_<MppiSettings> ms(m, "MppiSettings",
                              "MPPI settings (docs/mppi.md): one attribute per key of [mppi] (MppiSettings._table, `r2r keys "
                              "mppi`),\nchecked with the key's rule on assignment; u_min/u_max [N m] (1 or N entries), "
                              "rate_limit, input_delay\nand model_substeps have no [mppi] key. MppiSettings(**settings).");
  std::vector<std::string> f = table_properties(ms, "MppiSettings");
  limit_fields(ms, f);
  drive_fields(ms, f);
  ms.def("validate", &MppiSettings::validate, py::arg("n"));
  settings_class(ms, "MppiSettings", f);

  f.clear();
  py::class_<qp::QpSettings> qs(m, "QpSettings", "Dense QP solver settings (docs/baselines.md; [lmpc] qp_max_iter, qp_feasibility_tol).");
  hand_field(qs, f, "max_iter", &qp::QpSettings::max_iter);
  hand_field(qs, f, "feasibility_tol", &qp::QpSettings::feasibility_tol);
  hand_field(qs, f, "dependency_tol", &qp::QpSettings::dependency_tol);
  hand_field(qs, f, "warm_start", &qp::QpSettings::warm_start);
  settings_class(qs, "QpSettings", f);

  py::class_<LmpcSettings> ls(m, "LmpcSettings",
                              "Linear MPC settings (docs/baselines.md): one attribute per key of [lmpc] and [lmpc_l1] "
                              "(LmpcSettings._table),\nchecked with the key's rule on assignment; variant, q (2N; empty = "
                              "default), u_min/u_max [N m], qp,\nrate_limit, input_delay and model_substeps have no key of "
                              "their own.");
  f = table_properties(ls, "LmpcSettings");
  hand_field(ls, f, "variant", &LmpcSettings::variant, "quadratic (lmpc) or l1 (lmpc-l1)");
  hand_field(ls, f, "q", &LmpcSettings::q, "diagonal of Q (2N: tensions, then speeds; empty = default_q)");
  limit_fields(ls, f);
  hand_field(ls, f, "qp", &LmpcSettings::qp, "the dense QP's settings (qp_max_iter, qp_feasibility_tol are two of them)");
  drive_fields(ls, f);
  ls.def("validate", &LmpcSettings::validate, py::arg("n"));
  settings_class(ls, "LmpcSettings", f);

  py::class_<PiSettings> ps(m, "PiSettings",
                            "Decentralised PI settings (docs/baselines.md): one attribute per key of [pi] (PiSettings._table), "
                            "checked\nwith the key's rule on assignment; u_min/u_max [N m] have no [pi] key of their own.");
  f = table_properties(ps, "PiSettings");
  limit_fields(ps, f);
  ps.def("validate", &PiSettings::validate, py::arg("n"));
  settings_class(ps, "PiSettings", f);

#ifdef R2R_HAVE_NMPC
  // No key table of its own: `r2r run -c nmpc` builds it from [lmpc] (nmpc_settings_like).
  f.clear();
  py::class_<NmpcSettings> ns(m, "NmpcSettings", "Ipopt NMPC settings (docs/baselines.md).");
  hand_field(ns, f, "horizon", &NmpcSettings::horizon);
  hand_field(ns, f, "q", &NmpcSettings::q);
  hand_field(ns, f, "terminal_weight", &NmpcSettings::terminal_weight);
  hand_field(ns, f, "du_max", &NmpcSettings::du_max);
  hand_field(ns, f, "r_weight", &NmpcSettings::r_weight);
  hand_field(ns, f, "r_scale", &NmpcSettings::r_scale);
  hand_field(ns, f, "u_min", &NmpcSettings::u_min);
  hand_field(ns, f, "u_max", &NmpcSettings::u_max);
  hand_field(ns, f, "max_iter", &NmpcSettings::max_iter);
  hand_field(ns, f, "tol", &NmpcSettings::tol);
  hand_field(ns, f, "time_limit_s", &NmpcSettings::time_limit_s, "[s] Ipopt max_cpu_time per step; 0 = off");
  hand_field(ns, f, "model_substeps", &NmpcSettings::model_substeps);
  ns.def("validate", &NmpcSettings::validate, py::arg("n"));
  settings_class(ns, "NmpcSettings", f);
#endif
}

}  // namespace r2r::python
