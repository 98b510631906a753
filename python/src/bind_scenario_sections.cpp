// sc.controller, sc.cost, sc.quality, sc.estimator (issue 17 items 1 and 6): the scenario's controller
// sections as views. A view reads the settings the file's readers made (ScenarioFile::controllers)
// and writes by setting the key over the file (io::with_section_values), so the same reader and rule
// apply as to the file's own key; an assignment takes effect or raises ConfigError naming
// Scenario.<section>.<attr>. The values set travel with the pickle (ScenarioFile::values).
#include <string>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/estimator.hpp"
#include "r2r/io/controller_settings.hpp"
#include "r2r/io/section_values.hpp"
#include "r2r/io/settings_keys.hpp"
#include "r2r/quality.hpp"
#include "settings.hpp"

namespace r2r::python {

namespace {

template <class S>
struct SectionView {
  PyScenario* s;
};
template <class S>
struct Section;
#define R2R_SECTION_VIEW(S, member, name)                                                   \
  template <>                                                                               \
  struct Section<S> {                                                                       \
    static const S& of(const io::ControllerSettings& c) { return c.member; }                \
    static constexpr const char* section = name;                                            \
    static constexpr const char* prefix = "Scenario." name ".";                             \
  };
R2R_SECTION_VIEW(io::SharedSettings, controller, "controller")
R2R_SECTION_VIEW(io::CostSettings, cost, "cost")
R2R_SECTION_VIEW(QualitySettings, quality, "quality")
R2R_SECTION_VIEW(EstimatorSettings, estimator, "estimator")
#undef R2R_SECTION_VIEW

template <class S>
const S& settings_of(const PyScenario& s) {
  return Section<S>::of(s.file.controllers);
}

/// The keys set over the scenario's file, read by its readers, or ConfigError (nothing changes).
void set_values(PyScenario& s, const std::vector<io::SectionValue>& values, const std::string& where) {
  if (values.empty()) return;
  s.file = io::with_section_values(s.file, values, where);
}

bool is_key(const std::string& section, const std::string& key) {
  const std::vector<std::string> keys = io::settings_section_keys(section);
  return std::find(keys.begin(), keys.end(), key) != keys.end();
}

/// The key an attribute names (lambda_ -> lambda).
std::string key_of(const std::string& attr) {
  return !attr.empty() && attr.back() == '_' && attribute_of_key(attr.substr(0, attr.size() - 1)) == attr
             ? attr.substr(0, attr.size() - 1)
             : attr;
}

/// A Python value of a key read by hand (no table field: a number, or None where the key is
/// optional) as its section value; None only where the scenario's is None too (a key given cannot
/// be removed). False: nothing to set.
bool hand_value(const std::string& section, const std::string& key, const py::handle& v, const py::handle& current,
                const std::string& where, std::vector<io::SectionValue>& out) {
  if (v.is_none()) {
    if (current.is_none()) return false;
    raise(config_error, where + " = None: [" + section + "] " + key +
                            " is given in the scenario and cannot be removed (build the scenario without it)");
  }
  const io::FieldValue x = field_value_or_raise(v, where, "a number", section + "." + key);
  out.push_back({section, key, io::field_value_toml(x, where)});
  return true;
}

template <class S>
py::class_<SectionView<S>> section_view(py::module_& m, const char* name, const char* settings_class) {
  const std::string section = Section<S>::section;
  const std::string doc = "A scenario's [" + section + "] (sc." + section + "): one attribute per key of its table, as r2r." +
                          settings_class + ";\nan assignment sets the key over the scenario's file, read and validated by "
                          "the file's reader (ConfigError naming\nthe attribute, nothing changed), and travels with the "
                          "pickle. copy() gives a detached r2r." + settings_class + ".";
  py::class_<SectionView<S>> c(m, name, doc.c_str());
  for (const io::SettingsField<S>& f : io::settings_fields<S>()) {
    const io::SettingsField<S>* field = &f;  // the tables' views live as long as the program
    const std::string attr = attribute_of_key(f.key), where = std::string(Section<S>::prefix) + attr;
    c.def_property(
        attr.c_str(),
        [field](const SectionView<S>& v) -> py::object {
          const io::FieldValue x = field->get(settings_of<S>(*v.s));
          if (const auto* list = std::get_if<std::vector<double>>(&x)) {
            py::array_t<double> a(static_cast<py::ssize_t>(list->size()), list->data());
            a.attr("setflags")(py::arg("write") = false);  // a read-only copy: no silent edit
            return a;
          }
          return field_value_to_py(x, field->choices);
        },
        [field, where](SectionView<S>& v, const py::handle& value) {
          const io::FieldValue x = field_value_or_raise(value, where, field->rule, field->section + "." + field->key);
          S probe = settings_of<S>(*v.s);
          field->set(probe, x, where);  // the key's rule, named by the attribute
          set_values(*v.s, {{field->section, field->key, io::field_value_toml(x, where)}}, where);
        },
        (field_doc(f) + "; settable: set over the scenario's file").c_str());
  }
  c.def("copy", [](const SectionView<S>& v) { return settings_of<S>(*v.s); }, "copy() -> a detached settings object")
      .def("__repr__", [section](const SectionView<S>& v) {
        return "sc." + section + ": " + std::string(py::repr(py::cast(settings_of<S>(*v.s))));
      });
  return c;
}

/// A field behind a key read by hand (no table entry): get, and set as that key over the file.
template <class S, class T>
void section_hand_field(py::class_<SectionView<S>>& c, const char* name, T S::*member, const std::string& doc) {
  const std::string section = Section<S>::section, where = std::string(Section<S>::prefix) + name, key = name;
  c.def_property(
      name, [member](const SectionView<S>& v) { return py::cast(settings_of<S>(*v.s).*member); },
      [member, section, key, where](SectionView<S>& v, const py::handle& value) {
        std::vector<io::SectionValue> values;
        if (hand_value(section, key, value, py::cast(settings_of<S>(*v.s).*member), where, values))
          set_values(*v.s, values, where);
      },
      (doc + " ([" + section + "] " + key + "); settable: set over the scenario's file").c_str());
}

/// sc.<section> = settings: every key whose value differs from the scenario's is set over the file
/// at once (joint rules see them together); a field with no key of the section must equal the
/// scenario's (the readers set it from elsewhere).
template <class S>
void assign_section(PyScenario& s, const py::object& value, const char* settings_class) {
  const std::string section = Section<S>::section, where = std::string("Scenario.") + section;
  if (!py::isinstance<S>(value))
    raise(config_error, where + " = " + std::string(py::repr(value)) + ": must be an r2r." + settings_class);
  const S& now = value.cast<const S&>();
  const S& current = settings_of<S>(s);
  const py::object current_obj = py::cast(current);
  std::vector<io::SectionValue> values;
  py::dict table = py::type::of(value).attr("_table");
  for (const io::SettingsField<S>& f : io::settings_fields<S>()) {
    const io::FieldValue x = f.get(now);
    if (x != f.get(current)) values.push_back({section, f.key, io::field_value_toml(x, where + "." + attribute_of_key(f.key))});
  }
  for (const py::handle a : py::type::of(value).attr("_fields")) {
    const std::string attr = a.cast<std::string>();
    if (table.contains(attr)) continue;
    const py::object x = value.attr(attr.c_str()), cur = current_obj.attr(attr.c_str());
    if (x.equal(cur)) continue;
    if (is_key(section, key_of(attr))) hand_value(section, key_of(attr), x, cur, where + "." + attr, values);
    else
      raise(config_error, where + "." + attr + " = " + std::string(py::repr(x)) + ": has no key of [" + section +
                              "], so it cannot differ from the scenario's (" + std::string(py::repr(cur)) + ")");
  }
  set_values(s, values, where);
}

template <class S>
void section_property(py::class_<PyScenario>& sc, const char* name, const char* settings_class) {
  sc.def_property(
      name, view_getter([](PyScenario& s) { return SectionView<S>{&s}; }),  // the view keeps its scenario alive
      [settings_class](PyScenario& s, const py::object& v) { assign_section<S>(s, v, settings_class); },
      (std::string("[") + name + "]: a view whose assignments set the key over the scenario's file (validated by its "
                                 "reader); settable with an r2r." + settings_class)
          .c_str());
}

}  // namespace

void bind_scenario_sections(py::module_& m) {
  section_view<io::SharedSettings>(m, "ScenarioController", "SharedSettings");
  auto cost = section_view<io::CostSettings>(m, "ScenarioCost", "CostSettings");
  section_hand_field(cost, "q_l1", &io::CostSettings::q_l1, "[N^-1] q_L1 given directly; None = q_l1_factor * Q_11");
  section_hand_field(cost, "band", &io::CostSettings::band, "[N] the TensionBand term's half-width; None = no band term");
  section_hand_field(cost, "t_min", &io::CostSettings::t_min, "[N] the TensionLimits term's lower limit; None = not given");
  section_hand_field(cost, "t_max", &io::CostSettings::t_max, "[N] the TensionLimits term's upper limit; None = not given");
  auto quality = section_view<QualitySettings>(m, "ScenarioQuality", "QualitySettings");
  section_hand_field(quality, "t_max", &QualitySettings::t_max, "[N] tear threshold (> t_min)");
  section_view<EstimatorSettings>(m, "ScenarioEstimator", "EstimatorSettings");

  auto sc = py::reinterpret_borrow<py::class_<PyScenario>>(m.attr("Scenario"));
  section_property<io::SharedSettings>(sc, "controller", "SharedSettings");
  section_property<io::CostSettings>(sc, "cost", "CostSettings");
  section_property<QualitySettings>(sc, "quality", "QualitySettings");
  section_property<EstimatorSettings>(sc, "estimator", "EstimatorSettings");
}

}  // namespace r2r::python
