// sc.reference and sc.initial (issue 17 item 1): views of a scenario's [reference] (v0, tension:
// schedules) and [initial] (state, T, v), which have no settings struct. A view reads the scenario's
// values; an assignment writes the value as the TOML the file would hold and reads it with the file's
// own readers (io::read_reference_initial), then validates the scenario as a whole (validate_edit):
// it takes effect or raises ConfigError naming Scenario.reference.v0 (...) and the rule, nothing
// changed. A schedule's Python value is the file's form: a number (a constant), or a dict of the
// file's table {"times": [...], "values": [...]} or {"step_at", "from", "to"}; the getter gives a
// number or {"times", "values"}. The values travel with the pickle (reference_state below).
#include <cctype>
#include <string>
#include <vector>

#include "common.hpp"
#include "settings.hpp"
#include "r2r/error.hpp"
#include "r2r/io/scenario_tables.hpp"
#include "r2r/io/settings_fields.hpp"

namespace r2r::python {

void validate_edit(const Scenario& sc);  // bind_scenario.cpp

namespace {

struct ReferenceView {
  PyScenario* s;
};
struct InitialView {
  PyScenario* s;
};

/// A schedule as Python reads it: a number for a constant, else {"times": [...], "values": [...]}.
py::object schedule_py(const Schedule& s) {
  if (s.times().size() == 1 && s.times().front() == 0.0) return py::float_(s.values().front());
  py::dict d;
  d["times"] = py::cast(s.times());
  d["values"] = py::cast(s.values());
  return d;
}

bool bare_key(const std::string& k) {
  if (k.empty()) return false;
  for (char c : k)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  return true;
}

/// A Python value as the TOML literal a file would hold: numbers, strings and bools as
/// io::field_value_toml writes them, sequences as arrays, dicts as inline tables. The reader judges
/// the value; only what TOML cannot hold is refused here.
std::string toml_literal(const py::handle& v, const std::string& where) {
  if (py::isinstance<py::dict>(v)) {
    std::string out = "{ ";
    bool first = true;
    for (const auto& [k, x] : v.cast<py::dict>()) {
      const std::string key = py::str(k);
      if (!py::isinstance<py::str>(k) || !bare_key(key))
        raise(config_error, where + ": key " + std::string(py::repr(k)) + " is not a key of a schedule table "
                                    "(times, values, or step_at, from, to)");
      out += (first ? "" : ", ") + key + " = " + toml_literal(x, where);
      first = false;
    }
    return out + " }";
  }
  if (!py::isinstance<py::str>(v) && !py::isinstance<py::bytes>(v) && PySequence_Check(v.ptr())) {
    std::string out = "[";
    bool first = true;
    for (const py::handle x : py::iter(v)) {
      out += (first ? "" : ", ") + toml_literal(x, where);
      first = false;
    }
    return out + "]";
  }
  if (const auto x = field_value_of(v)) return io::field_value_toml(*x, where);
  raise(config_error, where + " = " + std::string(py::repr(v)) +
                          ": must be a number, a string, a list or a dict (the value as the file holds it)");
}

/// The tables `text` ([reference] and/or [initial]) read onto a copy of the scenario by the file's
/// readers, validated as a whole scenario, and only then stored. Messages: "<where> = <value>: rule".
void set_tables(PyScenario& s, const std::string& text, const std::string& where, const py::handle& value) {
  Scenario sc = s.file.scenario;
  try {
    io::read_reference_initial(text, where, sc);
    validate_edit(sc);
  } catch (const ConfigError& e) {
    std::string msg = e.what();
    if (msg.rfind(where, 0) == 0) {  // the reader's "where:line: ..." -> "where = value: ..."
      std::size_t i = where.size();
      if (i < msg.size() && msg[i] == ':') {
        std::size_t j = i + 1;
        while (j < msg.size() && std::isdigit(static_cast<unsigned char>(msg[j]))) ++j;
        if (j > i + 1 && j < msg.size() && msg[j] == ':') i = j;
      }
      msg = msg.substr(i);
      if (msg.rfind(": ", 0) == 0) msg = msg.substr(2);
    }
    raise(config_error, where + " = " + std::string(py::repr(value)) + ": " + msg);
  }
  s.file = io::with_scenario(s.file, std::move(sc));  // the controller sections read again for it
}

py::object half(const Scenario& sc, bool speeds) {
  if (!sc.x0) return py::none();
  const Eigen::Index n = sc.line.n();
  py::array_t<double> a(static_cast<py::ssize_t>(n), sc.x0->data() + (speeds ? n : 0));
  a.attr("setflags")(py::arg("write") = false);  // a read-only copy: no silent edit
  return a;
}

std::string numbers_toml(const Eigen::VectorXd& x, Eigen::Index from, Eigen::Index n, const std::string& where) {
  std::vector<double> v(x.data() + from, x.data() + from + n);
  return io::field_value_toml(io::FieldValue{v}, where);
}

/// [initial] as a dict of its keys ({"state": "equilibrium"} or {"state": "given", "T", "v"}).
py::dict initial_dict(const Scenario& sc) {
  py::dict d;
  d["state"] = sc.x0 ? "given" : "equilibrium";
  if (sc.x0) {
    d["T"] = half(sc, false);
    d["v"] = half(sc, true);
  }
  return d;
}

/// A dict of a table's keys as the table's TOML text.
std::string table_text(const char* table, const py::handle& value, const std::string& where) {
  if (value.is_none()) return std::string("[") + table + "]\n";
  if (!py::isinstance<py::dict>(value))
    raise(config_error, where + " = " + std::string(py::repr(value)) + ": must be a dict of [" + table + "]'s keys");
  std::string text = std::string("[") + table + "]\n";
  for (const auto& [k, x] : value.cast<py::dict>()) {
    const std::string key = py::str(k);
    if (!py::isinstance<py::str>(k) || !bare_key(key))
      raise(config_error, where + ": " + std::string(py::repr(k)) + " is not a key of [" + table + "]");
    text += key + " = " + toml_literal(x, where + "." + key) + "\n";
  }
  return text;
}

void reference_key(py::class_<ReferenceView>& c, const char* key, const std::string& doc) {
  const std::string where = std::string("Scenario.reference.") + key;
  const bool tension = std::string(key) == "tension";
  c.def_property(
      key,
      [tension](const ReferenceView& v) -> py::object {
        const Scenario& sc = v.s->file.scenario;
        if (!tension) return schedule_py(sc.v0);
        py::list out;
        for (const Schedule& s : sc.tension) out.append(schedule_py(s));
        return out;
      },
      [k = std::string(key), where](ReferenceView& v, const py::handle& value) {
        set_tables(*v.s, "[reference]\n" + k + " = " + toml_literal(value, where) + "\n", where, value);
      },
      (doc + "; settable: written as the file's key and read by its reader, validated as a whole scenario").c_str());
}

void initial_key(py::class_<InitialView>& c, const char* key, const std::string& doc) {
  const std::string where = std::string("Scenario.initial.") + key, k = key;
  c.def_property(
      key,
      [k](const InitialView& v) -> py::object {
        const Scenario& sc = v.s->file.scenario;
        if (k == "state") return py::str(sc.x0 ? "given" : "equilibrium");
        return half(sc, k == "v");
      },
      [k, where](InitialView& v, const py::handle& value) {
        const Scenario& sc = v.s->file.scenario;
        const Eigen::Index n = sc.line.n();
        std::string text = "[initial]\n";
        if (k == "state") {
          text += "state = " + toml_literal(value, where) + "\n";
          // "given" keeps a given state (the file's table with its T and v); "equilibrium" drops it.
          if (sc.x0 && py::isinstance<py::str>(value) && value.cast<std::string>() == "given")
            text += "T = " + numbers_toml(*sc.x0, 0, n, where) + "\nv = " + numbers_toml(*sc.x0, n, n, where) + "\n";
        } else {
          if (value.is_none()) {
            if (!sc.x0) return;  // already not given
            raise(config_error, where + " = None: the initial state is given; set sc.initial.state = \"equilibrium\" "
                                        "to drop it");
          }
          text += k + " = " + toml_literal(value, where) + "\n";
          // The other half stays as it is (the file's table with both; none: the reader asks for it).
          if (sc.x0) text += (k == "T" ? "v = " : "T = ") + numbers_toml(*sc.x0, k == "T" ? n : 0, n, where) + "\n";
        }
        set_tables(*v.s, text, where, value);
      },
      (doc + "; settable: written as the file's key and read by its reader, validated as a whole scenario").c_str());
}

}  // namespace

/// The reference and initial state as pickle state: ((v0 times, values), [(times, values)] per span, x0 or None).
py::tuple reference_state(const Scenario& sc) {
  py::list tension;
  for (const Schedule& s : sc.tension) tension.append(py::make_tuple(s.times(), s.values()));
  py::object x0 = py::none();
  if (sc.x0) x0 = py::cast(std::vector<double>(sc.x0->data(), sc.x0->data() + sc.x0->size()));
  return py::make_tuple(py::make_tuple(sc.v0.times(), sc.v0.values()), tension, x0);
}

void set_reference_state(Scenario& sc, const py::handle& h) {
  const auto t = h.cast<py::tuple>();
  if (t.size() != 3) throw py::value_error("Scenario: bad pickle state (reference and initial state)");
  auto schedule = [](const py::handle& p) {
    const auto st = p.cast<py::tuple>();
    return Schedule(st[0].cast<std::vector<double>>(), st[1].cast<std::vector<double>>(), "pickled schedule");
  };
  sc.v0 = schedule(t[0]);
  sc.tension.clear();
  for (const py::handle s : t[1]) sc.tension.push_back(schedule(s));
  if (t[2].is_none()) {
    sc.x0.reset();
  } else {
    const auto x = t[2].cast<std::vector<double>>();
    sc.x0 = Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(x.data(), static_cast<Eigen::Index>(x.size())));
  }
}

void bind_scenario_tables(py::module_& m) {
  py::class_<ReferenceView> ref(
      m, "ScenarioReference",
      "A scenario's [reference] (sc.reference): v0 and tension, schedules in the file's form: a number (a\n"
      "constant) or a dict of the file's schedule table, {\"times\": [...], \"values\": [...]} or {\"step_at\": t,\n"
      "\"from\": a, \"to\": b} (docs/scenarios.md \"[reference]\"); read back as a number or {\"times\", \"values\"}.\n"
      "An assignment is written as the file's key, read by the file's reader and validated as a whole\n"
      "scenario (ConfigError naming the attribute and the rule, nothing changed); it travels with the pickle.");
  reference_key(ref, "v0", "[m/s] unwind speed: a schedule ([reference] v0)");
  reference_key(ref, "tension",
                "[N] tension set-points: a list of N schedules, one per span; settable with one schedule (every span) "
                "or N ([reference] tension)");
  ref.def(
      "copy",
      [](const ReferenceView& v) {
        const Scenario& sc = v.s->file.scenario;
        py::dict d;
        d["v0"] = schedule_py(sc.v0);
        py::list tension;
        for (const Schedule& s : sc.tension) tension.append(schedule_py(s));
        d["tension"] = tension;
        return d;
      },
      "copy() -> dict {\"v0\", \"tension\"}: the values as sc.reference = ... takes them (detached)");
  ref.def("__repr__", [](const ReferenceView& v) {
    const Scenario& sc = v.s->file.scenario;
    py::list tension;
    for (const Schedule& s : sc.tension) tension.append(schedule_py(s));
    return "sc.reference: v0=" + std::string(py::repr(schedule_py(sc.v0))) + ", tension=" + std::string(py::repr(tension));
  });

  py::class_<InitialView> init(
      m, "ScenarioInitial",
      "A scenario's [initial] (sc.initial): state (\"equilibrium\" or \"given\"), T and v (read-only arrays, None\n"
      "at the equilibrium). An assignment is written as the file's [initial] table (the other half of a given\n"
      "state kept) and read by the file's reader: T or v alone on an equilibrium scenario is refused as in the\n"
      "file (give both: sc.initial = {\"T\": [...], \"v\": [...]}); state = \"equilibrium\" drops a given state.\n"
      "Validated as a whole scenario (ConfigError naming the attribute and the rule, nothing changed); it\n"
      "travels with the pickle.");
  initial_key(init, "state", "\"equilibrium\" (the equilibrium of the set-points at t = 0) or \"given\" ([initial] state)");
  initial_key(init, "T", "[N] initial tensions (N,), None at the equilibrium ([initial] T)");
  initial_key(init, "v", "[m/s] initial roller speeds (N,), None at the equilibrium ([initial] v)");
  init.def(
      "copy", [](const InitialView& v) { return initial_dict(v.s->file.scenario); },
      "copy() -> dict {\"state\"[, \"T\", \"v\"]}: the table as sc.initial = ... takes it (detached)");
  init.def("__repr__", [](const InitialView& v) {
    return "sc.initial: " + std::string(py::repr(initial_dict(v.s->file.scenario)));
  });

  auto sc = py::reinterpret_borrow<py::class_<PyScenario>>(m.attr("Scenario"));
  sc.def_property(
      "reference", view_getter([](PyScenario& s) { return ReferenceView{&s}; }),  // the view keeps its scenario alive
      [](PyScenario& s, const py::object& value) {
        set_tables(s, table_text("reference", value, "Scenario.reference"), "Scenario.reference", value);
      },
      "[reference]: a ScenarioReference view (v0, tension) whose assignments take effect (validated) or raise; "
      "settable with a dict of [reference]'s keys (the keys given replace the scenario's)");
  sc.def_property(
      "initial", view_getter([](PyScenario& s) { return InitialView{&s}; }),
      [](PyScenario& s, const py::object& value) {
        set_tables(s, table_text("initial", value, "Scenario.initial"), "Scenario.initial", value);
      },
      "[initial]: a ScenarioInitial view (state, T, v) whose assignments take effect (validated) or raise; "
      "settable with a dict of [initial]'s keys (the whole table: {} or None is the equilibrium)");
}

}  // namespace r2r::python
