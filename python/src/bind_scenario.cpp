// Bindings of scenarios (files, text, the paper's), references, trajectories (numpy views, the CLI's
// CSV) and the open-loop simulation.
#include <cmath>
#include <fstream>
#include <sstream>
#include <type_traits>

#include "common.hpp"
#include "settings.hpp"
#include "r2r/error.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/io/limits.hpp"
#include "r2r/io/section_values.hpp"
#include "r2r/memory_estimate.hpp"

namespace r2r::python {

// [reference] and [initial] as pickle state (bind_scenario_tables.cpp: sc.reference, sc.initial).
py::tuple reference_state(const Scenario& sc);
void set_reference_state(Scenario& sc, const py::handle& h);

namespace {

PyScenario parse(const std::string& text, const std::string& name) {
  try {
    return PyScenario{io::parse_scenario(text, name), text, ""};
  } catch (const ConfigError& e) {
    raise(scenario_error, e.what());
  }
}

PyScenario load(const std::string& path) {
  PyScenario s;
  try {
    s.file = io::load_scenario(path);
  } catch (const ConfigError& e) {
    raise(scenario_error, e.what());
  }
  std::ifstream in(path, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  s.text = os.str();
  return s;
}

/// The paper scenario `which` with the controller sections of its bundled file (the same Q, limits
/// and MPPI settings as `r2r run -s scenarios/<which>.toml`); the scenario data is the C++ one.
PyScenario paper(const std::string& which, const std::string& text) {
  PyScenario s = parse(text, "<" + which + ">");
  if (which == "paper-tension-step") s.file = io::with_scenario(s.file, paper_tension_step());
  else if (which == "paper-speed-up") s.file = io::with_scenario(s.file, paper_speed_up());
  else throw py::value_error("unknown paper scenario " + which);
  s.origin = which;
  return s;
}

std::string onoff(bool b) { return b ? "on" : "off"; }

std::string repr(const PyScenario& s) {
  const Scenario& sc = s.file.scenario;
  std::string r = "Scenario('" + sc.name + "', N=" + std::to_string(sc.line.n()) + ", dt=" + check::fmt(sc.dt) +
                  " s, duration=" + check::fmt(sc.duration) + " s, event_time=" + check::fmt(sc.event_time) +
                  " s, seed=" + std::to_string(sc.plant.seed) + ", noise=" + onoff(sc.plant.noise) +
                  ", preview=" + onoff(sc.preview) + ", substeps=" + std::to_string(sc.plant.substeps) +
                  ", integrator=" + (sc.plant.integrator == Integrator::kEuler ? "euler" : "rk4");
  if (!s.origin.empty()) r += ", paper";
  else r += ", source='" + s.file.path + "'";
  return r + ")";
}

py::object line_state(const LineParams& p) { return py::make_tuple(p.E, p.A, p.L, p.R, p.J, p.f, p.b); }
LineParams line_from_state(const py::handle& h) {
  const auto t = h.cast<py::tuple>();
  if (t.size() != 7) throw py::value_error("Scenario: bad pickle state (line)");
  LineParams p;
  std::vector<double>* f[] = {&p.E, &p.A, &p.L, &p.R, &p.J, &p.f, &p.b};
  for (std::size_t i = 0; i < 7; ++i) *f[i] = t[i].cast<std::vector<double>>();
  return p;
}

// The effects and layouts as pickle state (defined with their views below).
py::tuple parts_state(const Scenario& sc);
void set_parts_state(Scenario& sc, const py::handle& h);

// The keys set over the file as pickle state: (section, key, TOML literal) each.
py::list values_state(const std::vector<io::SectionValue>& values) {
  py::list out;
  for (const io::SectionValue& v : values) out.append(py::make_tuple(v.section, v.key, v.toml_value));
  return out;
}
std::vector<io::SectionValue> values_from_state(const py::handle& h) {
  std::vector<io::SectionValue> out;
  for (const py::handle v : h) {
    const auto t = v.cast<py::tuple>();
    if (t.size() != 3) throw py::value_error("Scenario: bad pickle state (section values)");
    out.push_back({t[0].cast<std::string>(), t[1].cast<std::string>(), t[2].cast<std::string>()});
  }
  return out;
}

py::tuple getstate(const PyScenario& s) {
  const Scenario& sc = s.file.scenario;
  return py::make_tuple(s.text, s.file.path, s.origin, sc.name, sc.duration, sc.event_time, sc.plant.seed,
                        sc.plant.noise, sc.preview, line_state(sc.line), sc.plant.integrator, sc.plant.substeps,
                        sc.plant.params ? line_state(*sc.plant.params) : py::none(), sc.dt, parts_state(sc),
                        values_state(s.file.values), reference_state(sc));
}

PyScenario setstate(const py::tuple& t) {
  // 13: before dt was settable; 14: before the effects and layouts were; 15: before sc.cost, ... were;
  // 16: before sc.reference and sc.initial were
  if (t.size() < 13 || t.size() > 17) throw py::value_error("Scenario: bad pickle state");
  const auto text = t[0].cast<std::string>(), path = t[1].cast<std::string>(), origin = t[2].cast<std::string>();
  PyScenario s = origin.empty() ? parse(text, path) : paper(origin, text);
  // The keys set over the file (sc.cost.tension_max = ..., issue 17), in order.
  if (t.size() > 15) s.file = io::with_section_values(s.file, values_from_state(t[15]), path + " (unpickled)");
  Scenario sc = s.file.scenario;
  sc.name = t[3].cast<std::string>();
  sc.duration = t[4].cast<double>();
  sc.event_time = t[5].cast<double>();
  sc.plant.seed = t[6].cast<std::uint64_t>();
  sc.plant.noise = t[7].cast<bool>();
  sc.preview = t[8].cast<bool>();
  // Edits made through sc.line / sc.plant (issue 17) travel with the pickle (Dask workers).
  sc.line = line_from_state(t[9]);
  sc.plant.integrator = t[10].cast<Integrator>();
  sc.plant.substeps = t[11].cast<int>();
  if (t[12].is_none()) sc.plant.params.reset();
  else sc.plant.params = line_from_state(t[12]);
  if (t.size() > 13) sc.dt = t[13].cast<double>();
  if (t.size() > 14) set_parts_state(sc, t[14]);
  if (t.size() > 16) set_reference_state(sc, t[16]);  // edits through sc.reference / sc.initial
  s.file = io::with_scenario(s.file, std::move(sc));  // the controller sections read again for it
  return s;
}

void bind_reference_point(py::module_& m) {
  py::class_<ReferencePoint>(m, "ReferencePoint",
                             "The reference at one instant: t [s], v0 [m/s], tension set-points T [N], eq. (15) "
                             "speeds v [m/s],\nequilibrium torques u_eq [N m]; x = [T; v].")
      .def_readonly("t", &ReferencePoint::t)
      .def_readonly("v0", &ReferencePoint::v0)
      .def_property_readonly("T", [](const ReferencePoint& r) { return to_array(r.T); })
      .def_property_readonly("v", [](const ReferencePoint& r) { return to_array(r.v); })
      .def_property_readonly("u_eq", [](const ReferencePoint& r) { return to_array(r.u_eq); })
      .def_property_readonly("x", [](const ReferencePoint& r) { return to_array(r.x()); })
      .def("__repr__", [](const ReferencePoint& r) {
        std::ostringstream os;
        os << "ReferencePoint(t=" << r.t << ", v0=" << r.v0 << ", T=[" << r.T.transpose() << "])";
        return os.str();
      });
}

void bind_trajectory(py::module_& m) {
  py::class_<PyTrajectory>(m, "Trajectory",
                           "One row per control period k: the state at t_k and the torque applied from t_k to "
                           "t_k + dt.\nFields are read-only numpy views (no copies) of the C++ trajectory: t, v0 "
                           "(steps,), x (steps, 2N),\nT, v, T_ref, v_ref (steps, N), u (steps, N), x_ref (steps, 2N), "
                           "compute_time (steps,) [s]; status (steps,) int\n(r2r.STATUS_NAMES).")
      .def_property_readonly("n", [](const PyTrajectory& p) { return p.tr.n; }, "spans N")
      .def_property_readonly("steps", [](const PyTrajectory& p) { return p.tr.steps(); })
      .def("__len__", [](const PyTrajectory& p) { return p.tr.steps(); })
      .def_property_readonly("closed_loop", [](const PyTrajectory& p) { return p.closed_loop; })
      .def_property_readonly(
          "t", [](py::object self) { auto& tr = self.cast<PyTrajectory&>().tr; return view_1d(tr.t.data(), tr.steps(), 1, self); },
          "[s] time of each row")
      .def_property_readonly(
          "v0", [](py::object self) { auto& tr = self.cast<PyTrajectory&>().tr; return view_1d(tr.v0.data(), tr.steps(), 1, self); },
          "[m/s] unwind speed")
      .def_property_readonly(
          "x", [](py::object self) { auto& tr = self.cast<PyTrajectory&>().tr; return view_2d(tr.x.data(), tr.steps(), 2 * tr.n, tr.steps(), self); },
          "state [T, v] (steps, 2N)")
      .def_property_readonly(
          "T", [](py::object self) { auto& tr = self.cast<PyTrajectory&>().tr; return view_2d(tr.x.data(), tr.steps(), tr.n, tr.steps(), self); },
          "[N] tensions (steps, N)")
      .def_property_readonly(
          "v", [](py::object self) { auto& tr = self.cast<PyTrajectory&>().tr; return view_2d(tr.x.data() + tr.n * tr.steps(), tr.steps(), tr.n, tr.steps(), self); },
          "[m/s] roller speeds (steps, N)")
      .def_property_readonly(
          "u", [](py::object self) { auto& tr = self.cast<PyTrajectory&>().tr; return view_2d(tr.u.data(), tr.steps(), tr.n, tr.steps(), self); },
          "[N m] applied torques (steps, N)")
      .def_property_readonly(
          "x_ref", [](py::object self) { auto& tr = self.cast<PyTrajectory&>().tr; return view_2d(tr.x_ref.data(), tr.steps(), 2 * tr.n, tr.steps(), self); },
          "reference [T_ref, v_ref] (steps, 2N)")
      .def_property_readonly(
          "T_ref", [](py::object self) { auto& tr = self.cast<PyTrajectory&>().tr; return view_2d(tr.x_ref.data(), tr.steps(), tr.n, tr.steps(), self); },
          "[N] tension set-points (steps, N)")
      .def_property_readonly(
          "v_ref", [](py::object self) { auto& tr = self.cast<PyTrajectory&>().tr; return view_2d(tr.x_ref.data() + tr.n * tr.steps(), tr.steps(), tr.n, tr.steps(), self); },
          "[m/s] eq. (15) reference speeds (steps, N)")
      .def_property_readonly(
          "compute_time", [](py::object self) { auto& tr = self.cast<PyTrajectory&>().tr; return view_1d(tr.compute_time_s.data(), tr.steps(), 1, self); },
          "[s] controller step() wall time per row (0 open loop)")
      .def_property_readonly(
          "status",
          [](const PyTrajectory& p) {
            py::array_t<int> a(static_cast<py::ssize_t>(p.tr.status.size()));
            for (std::size_t k = 0; k < p.tr.status.size(); ++k) a.mutable_data()[k] = static_cast<int>(p.tr.status[k]);
            return a;
          },
          "ControlStatus per row as int (0 ok, 1 invalid_state, 2 solver_failed, 3 max_iterations)")
      .def_property_readonly("status_names",
                             [](const PyTrajectory& p) {
                               std::vector<std::string> s;
                               for (auto st : p.tr.status) s.emplace_back(to_string(st));
                               return s;
                             })
      .def(
          "to_csv",
          [](const PyTrajectory& p, const py::object& path) -> py::object {
            io::CsvOptions o;
            o.closed_loop_columns = p.closed_loop;
            if (path.is_none()) return py::str(io::trajectory_csv(p.tr, o));
            const std::string ps = py::str(path);
            io::write_trajectory_csv(ps, p.tr, o);
            return py::none();
          },
          py::arg("path") = py::none(),
          "to_csv(path=None): the CLI's CSV (docs/csv.md; closed-loop runs add compute_time_s,status), written\n"
          "atomically to path, or returned as a string when path is None.")
      .def("__repr__",
           [](const PyTrajectory& p) {
             return std::string("Trajectory(") + (p.closed_loop ? "closed loop" : "open loop") + ", N=" +
                    std::to_string(p.tr.n) + ", steps=" + std::to_string(p.tr.steps()) +
                    (p.tr.steps() ? ", t=" + check::fmt(p.tr.t.front()) + ".." + check::fmt(p.tr.t.back()) + " s" : "") + ")";
           })
      .def(py::pickle(
          [](const PyTrajectory& p) {
            std::vector<int> st;
            for (auto s : p.tr.status) st.push_back(static_cast<int>(s));
            return py::make_tuple(p.tr.n, p.tr.t, p.tr.v0, to_array(p.tr.x), to_array(p.tr.u), to_array(p.tr.x_ref),
                                  p.tr.compute_time_s, st, p.closed_loop);
          },
          [](const py::tuple& t) {
            PyTrajectory p;
            p.tr.n = t[0].cast<int>();
            p.tr.t = t[1].cast<std::vector<double>>();
            p.tr.v0 = t[2].cast<std::vector<double>>();
            auto mat = [](const py::handle& h) {
              auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(h);
              Eigen::MatrixXd mm(a.shape(0), a.shape(1));
              auto r = a.unchecked<2>();
              for (py::ssize_t i = 0; i < a.shape(0); ++i)
                for (py::ssize_t j = 0; j < a.shape(1); ++j) mm(i, j) = r(i, j);
              return mm;
            };
            p.tr.x = mat(t[3]);
            p.tr.u = mat(t[4]);
            p.tr.x_ref = mat(t[5]);
            p.tr.compute_time_s = t[6].cast<std::vector<double>>();
            for (int s : t[7].cast<std::vector<int>>()) p.tr.status.push_back(static_cast<ControlStatus>(s));
            p.closed_loop = t[8].cast<bool>();
            return p;
          }));
}

}  // namespace

/// A setter's change, validated as a whole scenario (the file reader's rules, including the memory
/// a run of it needs, include/r2r/memory_estimate.hpp), before it is applied.
void validate_edit(const Scenario& sc) {
  sc.validate();
  const double bytes = run_memory_bytes(sc.line.n(), static_cast<double>(sc.steps()));
  if (bytes > io::limits::kMaxMemoryBytes)
    raise(config_error, "simulation.duration = " + check::fmt(sc.duration) + ": the run needs about " +
                            check::fmt(std::ceil(bytes / 1e6)) + " MB for its trajectory and CSV, must be <= " +
                            check::fmt(std::ceil(io::limits::kMaxMemoryBytes / 1e6)) + " MB");
}

namespace {

// ---- sc.line / sc.plant: views that write through (issue 17) ------------------------------------
// `sc.line.J = [0.2] * 3` used to edit a copy and do nothing. The views hold the scenario (kept
// alive by pybind) and validate every assignment as a whole scenario before it takes effect, like
// the duration setter; the arrays they return are read-only copies, so an element assignment
// (`sc.line.J[0] = 0.2`) raises instead of silently editing a copy.
struct LineView {
  PyScenario* s;
  bool plant;  ///< the plant's own parameters ([plant.line]) instead of the controllers' [line]
  const LineParams& get() const { return plant ? *s->file.scenario.plant.params : s->file.scenario.line; }
};
struct PlantView {
  PyScenario* s;
};

py::array_t<double> read_only(const std::vector<double>& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()), v.data());
  a.attr("setflags")(py::arg("write") = false);
  return a;
}

/// Applies `edit` to a copy of the scenario, validates the copy (raising ConfigError naming the
/// field and rule), and only then stores it: an assignment takes effect or raises.
template <class Edit>
void edit_scenario(PyScenario& s, Edit&& edit) {
  Scenario sc = s.file.scenario;
  edit(sc);
  validate_edit(sc);
  s.file = io::with_scenario(s.file, std::move(sc));  // the controller sections read again for it
}

/// One property per entry of io::settings_fields<S>() on a view class V of the scenario (the key
/// tables of [line], [plant], [simulation]): the getter reads `target(view)` (per-roller numbers as
/// read-only arrays), the setter checks the key's rule and then edits the scenario through
/// `edit(view, change)`, validated as a whole. Messages name "<prefix(view)><attr>".
template <class S, class V, class Target, class Edit, class Prefix>
void view_table_properties(py::class_<V>& c, Target target, Edit edit, Prefix prefix) {
  for (const io::SettingsField<S>& f : io::settings_fields<S>()) {
    const io::SettingsField<S>* field = &f;  // the tables' views live as long as the program
    const std::string attr = attribute_of_key(f.key);
    c.def_property(
        attr.c_str(),
        [field, target](const V& v) -> py::object {
          const io::FieldValue x = field->get(target(v));
          if (const auto* list = std::get_if<std::vector<double>>(&x)) return read_only(*list);
          return field_value_to_py(x, field->choices);
        },
        [field, edit, prefix, attr](V& v, const py::handle& value) {
          const std::string where = prefix(v) + attr;
          const io::FieldValue x = field_value_or_raise(value, where, field->rule, field->section + "." + field->key);
          edit(v, [&](S& s) { field->set(s, x, where); });
        },
        (field_doc(f) + "; settable: validated as a whole scenario").c_str());
  }
}

void bind_views(py::module_& m) {
  py::class_<LineView> lv(m, "ScenarioLine",
                          "A scenario's line parameters (sc.line, sc.plant.params): one attribute per key of [line];\n"
                          "assignments write through to the scenario and are validated as a whole scenario (ConfigError\n"
                          "naming the field); arrays are read-only copies. copy() gives a detached LineParams.");
  view_table_properties<LineParams>(
      lv, [](const LineView& v) -> const LineParams& { return v.get(); },
      [](LineView& v, const auto& change) {
        edit_scenario(*v.s, [&](Scenario& sc) { change(v.plant ? *sc.plant.params : sc.line); });
      },
      [](const LineView& v) { return std::string(v.plant ? "Scenario.plant.params." : "Scenario.line."); });
  lv.def_property_readonly("n", [](const LineView& v) { return v.get().n(); }, "number of spans / rollers N")
      .def("copy", [](const LineView& v) { return v.get(); }, "copy() -> LineParams (detached)")
      .def("validate", [](const LineView& v) { v.get().validate(); })
      .def("__repr__", [](const LineView& v) {
        return std::string(v.plant ? "sc.plant.params: " : "sc.line: ") +
               py::repr(py::cast(v.get())).cast<std::string>();
      });
  // Everything that takes a LineParams takes a view too (LineModel(sc.line), Plant(sc.line, ...)).
  auto lp = py::reinterpret_borrow<py::class_<LineParams>>(m.attr("LineParams"));
  lp.def(py::init([](const LineView& v) { return v.get(); }), py::arg("view"), "LineParams(sc.line): a copy");
  py::implicitly_convertible<LineView, LineParams>();

  py::class_<PlantView> pv(m, "ScenarioPlant",
                           "A scenario's plant options (sc.plant): one attribute per key of [plant] with a field;\n"
                           "assignments write through and are validated as a whole scenario; params is a ScenarioLine\n"
                           "view, or None when the plant uses [line].");
  view_table_properties<PlantOptions>(
      pv, [](const PlantView& v) -> const PlantOptions& { return v.s->file.scenario.plant; },
      [](PlantView& v, const auto& change) { edit_scenario(*v.s, [&](Scenario& sc) { change(sc.plant); }); },
      [](const PlantView&) { return std::string("Scenario.plant."); });
  pv.def_property(
          "seed", [](const PlantView& v) { return v.s->file.scenario.plant.seed; },
          [](PlantView& v, std::uint64_t k) { edit_scenario(*v.s, [&](Scenario& sc) { sc.plant.seed = k; }); })
      .def_property(
          "params",
          view_getter([](const PlantView& v) -> py::object {  // keeps the plant's view (and the scenario) alive
            if (!v.s->file.scenario.plant.params) return py::none();
            return py::cast(LineView{v.s, true});
          }),
          [](PlantView& v, std::optional<LineParams> p) {
            edit_scenario(*v.s, [&](Scenario& sc) { sc.plant.params = std::move(p); });
          },
          "the plant's own parameters ([plant.line]) or None (the plant uses [line]); settable")
      .def("copy", [](const PlantView& v) { return v.s->file.scenario.plant; }, "copy() -> PlantOptions (detached)")
      .def("__repr__", [](const PlantView& v) {
        return "sc.plant: " + py::repr(py::cast(v.s->file.scenario.plant)).cast<std::string>();
      });
}

// ---- sc.effects.<effect>, sc.layout.<layout>: views that write through (issue 17) ---------------
// One view class per [effects.*] / [layout.*] section: an attribute per key of its table
// (view_table_properties) and the fields behind its hand-read keys, every assignment validated as
// a whole scenario before it takes effect (edit_scenario). sc.effects.slack = r2r.SlackSettings(...)
// replaces a section's settings the same way.
template <class S>
struct PartView {
  PyScenario* s;
};
template <class S>
struct Part;
#define R2R_PART(S, member, path)                          \
  template <>                                              \
  struct Part<S> {                                         \
    template <class Sc>                                    \
    static auto& of(Sc& sc) { return sc.plant.member; }    \
    static constexpr const char* prefix = "Scenario." path "."; \
    static constexpr const char* section = path;             \
  };
R2R_PART(SlackSettings, effects.slack, "effects.slack")
R2R_PART(DriveSettings, effects.drive, "effects.drive")
R2R_PART(MeasurementSettings, effects.measurement, "effects.measurement")
R2R_PART(RewindSettings, effects.rewind, "effects.rewind")
R2R_PART(BacklashSettings, effects.backlash, "effects.backlash")
R2R_PART(DancerSettings, layout.dancer, "layout.dancer")
R2R_PART(UnwindSettings, layout.unwind, "layout.unwind")
R2R_PART(RewindLoopSettings, layout.rewind, "layout.rewind")
R2R_PART(LeadRollSettings, layout.lead, "layout.lead")
#undef R2R_PART

template <class S>
const S& part_of(const PartView<S>& v) {
  return Part<S>::of(v.s->file.scenario);
}

/// A value of a hand-bound field as Python reads it from a view: numbers as read-only arrays (no
/// silent edit of a copy), integers as a tuple.
template <class T>
py::object view_value(const T& x) {
  if constexpr (std::is_same_v<T, std::vector<double>>) return read_only(x);
  else if constexpr (std::is_same_v<T, std::vector<int>>) return py::tuple(py::cast(x));
  else return py::cast(x);
}

/// A hand-bound field of a part view (a key its section's reader reads by hand): get, and set
/// validated as a whole scenario.
template <class S, class T>
void part_field(py::class_<PartView<S>>& c, const char* name, T S::*member, const std::string& doc) {
  const std::string where = std::string(Part<S>::prefix) + name;
  c.def_property(
      name, [member](const PartView<S>& v) { return view_value(part_of(v).*member); },
      [member, where](PartView<S>& v, const py::handle& value) {
        T x;
        try {
          x = value.cast<T>();
        } catch (const py::cast_error&) {
          raise(config_error, where + " = " + std::string(py::repr(value)) + ": wrong type (must be like " +
                                  std::string(py::repr(view_value(part_of(v).*member))) + ")");
        }
        edit_scenario(*v.s, [&](Scenario& sc) { Part<S>::of(sc).*member = x; });
      },
      (doc + "; settable: validated as a whole scenario").c_str());
}

template <class S>
py::class_<PartView<S>> part_view(py::module_& m, const char* name, const char* settings_class) {
  const std::string doc = std::string("A scenario's [") + Part<S>::section + "] (sc." + Part<S>::section +
                          "): one attribute per key of its table and the fields\nbehind its hand-read keys, as r2r." +
                          settings_class + "; assignments write through to the scenario and are\nvalidated as a whole "
                          "scenario (ConfigError naming the field); copy() gives a detached r2r." + settings_class + ".";
  py::class_<PartView<S>> c(m, name, doc.c_str());
  view_table_properties<S>(
      c, [](const PartView<S>& v) -> const S& { return part_of(v); },
      [](PartView<S>& v, const auto& change) { edit_scenario(*v.s, [&](Scenario& sc) { change(Part<S>::of(sc)); }); },
      [](const PartView<S>&) { return std::string(Part<S>::prefix); });
  c.def("copy", [](const PartView<S>& v) { return part_of(v); }, "copy() -> a detached settings object")
      .def("__repr__", [](const PartView<S>& v) {
        return std::string("sc.") + Part<S>::section + ": " + std::string(py::repr(py::cast(part_of(v))));
      });
  return c;
}

/// Property `name` of a group view G (sc.effects, sc.layout): the part's view, settable with the
/// part's settings class (validated as a whole scenario).
template <class S, class G>
void part_property(py::class_<G>& g, const char* name) {
  g.def_property(
      name, view_getter([](const G& v) { return PartView<S>{v.s}; }),  // keeps the group's view (and the scenario) alive
      [](G& v, const S& x) { edit_scenario(*v.s, [&](Scenario& sc) { Part<S>::of(sc) = x; }); },
      (std::string("sc.") + Part<S>::section + ": a view that writes through; settable with its settings class").c_str());
}

struct EffectsView {
  PyScenario* s;
};
struct LayoutView {
  PyScenario* s;
};

void bind_part_views(py::module_& m) {
  part_view<SlackSettings>(m, "ScenarioSlack", "SlackSettings");
  part_view<DriveSettings>(m, "ScenarioDrive", "DriveSettings");
  part_view<MeasurementSettings>(m, "ScenarioMeasurement", "MeasurementSettings");
  auto rw = part_view<RewindSettings>(m, "ScenarioRewind", "RewindSettings");
  part_field(rw, "radius", &RewindSettings::radius, "[m] R(0), the wound radius at the start ([effects.rewind] radius)");
  auto bl = part_view<BacklashSettings>(m, "ScenarioBacklash", "BacklashSettings");
  part_field(bl, "rollers", &BacklashSettings::rollers, "1-based rollers with backlash ([effects.backlash] rollers)");
  auto da = part_view<DancerSettings>(m, "ScenarioDancer", "DancerSettings");
  part_field(da, "load", &DancerSettings::load, "[N] F, the arm's load ([layout.dancer] load)");
  auto uw = part_view<UnwindSettings>(m, "ScenarioUnwind", "UnwindSettings");
  part_field(uw, "radius", &UnwindSettings::radius, "[m] R_0(0), the roll's radius at the start ([layout.unwind] radius)");
  part_view<RewindLoopSettings>(m, "ScenarioRewindLoop", "RewindLoopSettings");
  part_view<LeadRollSettings>(m, "ScenarioLeadRoll", "LeadRollSettings");

  py::class_<EffectsView> fx(m, "ScenarioEffects",
                             "A scenario's line effects (sc.effects): slack, drive, measurement, rewind, backlash, each a "
                             "view of its\n[effects.*] section that writes through (validated as a whole scenario).");
  part_property<SlackSettings>(fx, "slack");
  part_property<DriveSettings>(fx, "drive");
  part_property<MeasurementSettings>(fx, "measurement");
  part_property<RewindSettings>(fx, "rewind");
  part_property<BacklashSettings>(fx, "backlash");
  fx.def("__repr__", [](const EffectsView& v) {
    return std::string("sc.effects: ") + (v.s->file.scenario.plant.effects.any() ? "on" : "all off");
  });
  py::class_<LayoutView> ly(m, "ScenarioLayout",
                            "A scenario's line layouts (sc.layout): dancer, unwind, rewind, lead, each a view of its "
                            "[layout.*]\nsection that writes through (validated as a whole scenario).");
  part_property<DancerSettings>(ly, "dancer");
  part_property<UnwindSettings>(ly, "unwind");
  part_property<RewindLoopSettings>(ly, "rewind");
  part_property<LeadRollSettings>(ly, "lead");
  ly.def("__repr__", [](const LayoutView& v) {
    return std::string("sc.layout: ") + (v.s->file.scenario.plant.layout.any() ? "on" : "all off");
  });
}

/// The effects and layouts of a scenario as pickle state (each part by its settings class's own
/// pickle), so edits through sc.effects / sc.layout travel to Dask workers.
py::tuple parts_state(const Scenario& sc) {
  const LineEffects& fx = sc.plant.effects;
  const LineLayout& ly = sc.plant.layout;
  return py::make_tuple(fx.slack, fx.drive, fx.measurement, fx.rewind, fx.backlash, ly.dancer, ly.unwind, ly.rewind, ly.lead);
}
void set_parts_state(Scenario& sc, const py::handle& h) {
  const auto t = h.cast<py::tuple>();
  if (t.size() != 9) throw py::value_error("Scenario: bad pickle state (effects and layouts)");
  LineEffects& fx = sc.plant.effects;
  LineLayout& ly = sc.plant.layout;
  fx.slack = t[0].cast<SlackSettings>();
  fx.drive = t[1].cast<DriveSettings>();
  fx.measurement = t[2].cast<MeasurementSettings>();
  fx.rewind = t[3].cast<RewindSettings>();
  fx.backlash = t[4].cast<BacklashSettings>();
  ly.dancer = t[5].cast<DancerSettings>();
  ly.unwind = t[6].cast<UnwindSettings>();
  ly.rewind = t[7].cast<RewindLoopSettings>();
  ly.lead = t[8].cast<LeadRollSettings>();
}

}  // namespace

void bind_scenario(py::module_& m) {
  bind_reference_point(m);
  bind_trajectory(m);
  bind_views(m);
  bind_part_views(m);

  py::class_<PyScenario> scenario(m, "Scenario",
                         "A scenario: the line, set-point schedules, plant options, and the controller sections "
                         "([mppi], [cost],\n[lmpc], [lmpc_l1], [pi]) that make_controller reads. Build it with "
                         "Scenario.load(path),\nScenario.from_toml(text) or r2r.paper_tension_step() / "
                         "r2r.paper_speed_up(). Errors raise ScenarioError\nwith the CLI's message "
                         "'file:line: key: rule'.\n[simulation]'s keys (dt, duration, event_time, seed, preview) are "
                         "attributes, settable and\nvalidated as a whole scenario (with the memory a run needs). sc.effects.<effect>, "
                         "sc.layout.<layout>,\nsc.controller, sc.cost, sc.quality and sc.estimator are views of those "
                         "sections that write through (docs/python.md).");
  // [simulation]'s keys from its table (dt, duration, event_time, seed, preview).
  view_table_properties<Scenario>(
      scenario, [](const PyScenario& s) -> const Scenario& { return s.file.scenario; },
      [](PyScenario& s, const auto& change) { edit_scenario(s, change); }, [](const PyScenario&) { return std::string("Scenario."); });
  scenario.def_static("load", &load, py::arg("path"), "load(path) -> Scenario: parse and validate a scenario file (TOML).")
      .def_static("from_toml", &parse, py::arg("text"), py::arg("name") = "<string>",
                  "from_toml(text, name='<string>') -> Scenario: the same from TOML text (name used in messages).")
      .def_static("_paper", &paper)
      .def_property(
          "name", [](const PyScenario& s) { return s.file.scenario.name; },
          [](PyScenario& s, const std::string& v) { s.file.scenario.name = v; }, "name (label in results)")
      .def_property_readonly("path", [](const PyScenario& s) { return s.file.path; }, "file (or name) it came from")
      .def_property_readonly("toml", [](const PyScenario& s) { return s.text; }, "the TOML text it was parsed from")
      .def_property_readonly("n", [](const PyScenario& s) { return s.file.scenario.line.n(); }, "spans N")
      .def_property(
          "noise", [](const PyScenario& s) { return s.file.scenario.plant.noise; },
          [](PyScenario& s, bool v) { s.file.scenario.plant.noise = v; }, "plant noise on/off (sc.plant.noise)")
      .def_property_readonly("steps", [](const PyScenario& s) { return s.file.scenario.steps(); }, "control periods")
      .def_property(
          "line", view_getter([](PyScenario& s) { return LineView{&s, false}; }),
          [](PyScenario& s, const LineParams& p) { edit_scenario(s, [&](Scenario& sc) { sc.line = p; }); },
          "the controllers' line ([line]): a ScenarioLine view; sc.line.J = [...] and sc.line = LineParams(...) "
          "take effect (validated) or raise")
      .def_property_readonly(
          "plant", view_getter([](PyScenario& s) { return PlantView{&s}; }),
          "the plant's options: a ScenarioPlant view (settable fields, validated)")
      .def_property_readonly(
          "effects", view_getter([](PyScenario& s) { return EffectsView{&s}; }),
          "the line effects ([effects.*]): a ScenarioEffects view; sc.effects.drive.lag = [...] takes effect (validated) "
          "or raises")
      .def_property_readonly(
          "layout", view_getter([](PyScenario& s) { return LayoutView{&s}; }),
          "the line layouts ([layout.*]): a ScenarioLayout view; sc.layout.dancer.mass = 4.0 takes effect (validated) "
          "or raises")
      .def("model", [](const PyScenario& s) { return LineModel(s.file.scenario.line); }, "model() -> LineModel of the line")
      .def("initial_state", [](const PyScenario& s) { return to_array(s.file.scenario.initial_state()); },
           "initial_state() -> x0 (2N,): [initial] or the equilibrium at t = 0")
      .def(
          "reference_at", [](const PyScenario& s, double t) { return s.file.scenario.reference().at(t); }, py::arg("t"),
          "reference_at(t) -> ReferencePoint at time t [s]")
      .def(
          "reference_window",
          [](const PyScenario& s, int k, int h) {
            // The closed loop's rule (simulation.cpp): preview -> the schedule's future, else the
            // set-point of step k held over the horizon (time stamps still advance).
            if (h < 1) raise(config_error, "reference_window: h = " + std::to_string(h) + ": must be >= 1");
            if (k < 0) raise(config_error, "reference_window: k = " + std::to_string(k) + ": must be >= 0");
            const Scenario& sc = s.file.scenario;
            const Reference ref = sc.reference();
            std::vector<ReferencePoint> w;
            for (int i = 0; i < h; ++i) {
              ReferencePoint p = ref.at((sc.preview ? k + i : k) * sc.dt);
              p.t = (k + i) * sc.dt;
              w.push_back(p);
            }
            return w;
          },
          py::arg("k"), py::arg("h"),
          "reference_window(k, h) -> list of h ReferencePoints: what the closed loop hands a controller at step k")
      .def("validate", [](const PyScenario& s) { s.file.scenario.validate(); })
      .def("__repr__", &repr)
      .def(py::pickle(&getstate, &setstate));

  m.def(
      "simulate_open_loop",
      [](const PyScenario& s, const py::object& torque) {
        const int n = s.file.scenario.line.n();
        PyTrajectory p;
        p.closed_loop = false;
        if (torque.is_none()) {
          p.tr = without_gil([&] { return simulate_open_loop(s.file.scenario); });
          return p;
        }
        if (!PyCallable_Check(torque.ptr())) {
          // A constant torque.
          const Eigen::VectorXd u = vector_arg(torque, n, "torque");
          p.tr = without_gil([&] { return simulate_open_loop(s.file.scenario, [u](double) { return u; }); });
          return p;
        }
        py::object fn = torque;
        p.tr = without_gil([&] {
          return simulate_open_loop(s.file.scenario, [&fn, n](double t) {
            py::gil_scoped_acquire gil;
            return vector_arg(fn(t), n, "torque(t)");
          });
        });
        return p;
      },
      py::arg("scenario"), py::arg("torque") = py::none(),
      "simulate_open_loop(scenario, torque=None) -> Trajectory. torque: None (the reference's equilibrium\n"
      "torques), an (N,) array held constant, or a function t [s] -> (N,) torques [N m].");
}

}  // namespace r2r::python
