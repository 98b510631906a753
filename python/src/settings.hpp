#pragma once
// Helpers to bind plain settings structs: attributes generated from the key tables
// (io::settings_fields), keyword-argument construction that rejects unknown names, __repr__
// listing every setting, and enums that also accept their names as strings.
#include <initializer_list>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common.hpp"
#include "r2r/io/settings_fields.hpp"

namespace r2r::python {

std::string settings_repr(const py::object& self, const char* type, const std::vector<std::string>& fields);
void settings_apply(const py::object& self, const char* type, const std::vector<std::string>& fields,
                    const py::kwargs& kw);

/// A view's getter (sc.line, sc.cost, sc.effects.slack, ...): the view returned keeps `self` (its
/// scenario, or the view it came from) alive. A py::keep_alive given to def_property as an extra
/// is not applied to a lambda getter, so the getter is made a cpp_function with it here.
template <class F>
py::cpp_function view_getter(F&& f) {
  return py::cpp_function(std::forward<F>(f), py::keep_alive<0, 1>());
}

/// The Python enum registered (enum_by_name) for a choice's spellings, or None.
py::object enum_of_choices(const std::vector<std::string>& choices);
/// Registers an enum's member names for enum_of_choices.
void register_choice_enum(const py::handle& type, std::vector<std::string> names);
/// A Python value as a field value: bool, int (also numpy's), float, str, an enum member (its name)
/// or a sequence of numbers; nullopt for anything else.
std::optional<io::FieldValue> field_value_of(const py::handle& v);
/// A field value as Python sees it: float, int, bool, list, or the choice's enum member (str when no
/// enum has its spellings).
py::object field_value_to_py(const io::FieldValue& v, const std::vector<std::string>& choices);
/// The attribute name of a TOML key: the key, with a trailing '_' if it is a Python keyword (lambda_).
std::string attribute_of_key(const std::string& key);
/// One entry of a class's _table: {key, section, type, unit, doc, rule, choices}.
py::dict table_entry(const std::string& key, const std::string& section, io::FieldType type, const std::string& unit,
                     const std::string& doc, const std::string& rule, const std::vector<std::string>& choices);

/// field_value_of(v), or ConfigError "<where> = <repr>: wrong type, must be <rule> (the rule of <name>)".
io::FieldValue field_value_or_raise(const py::handle& v, const std::string& where, const std::string& rule,
                                    const std::string& name);

/// An attribute's docstring: the key's doc, unit, rule and "[section] key".
template <class S>
std::string field_doc(const io::SettingsField<S>& f) {
  return f.doc + (f.unit.empty() ? "" : " [" + f.unit + "]") + "; " + f.rule + " ([" + f.section + "] " + f.key + ")";
}

/// Defines a property per entry of io::settings_fields<S>() (so a key added to a table appears in
/// Python with no edit here): the getter and setter go through the table's get/set, so an assignment
/// keeps the table's rule or raises ConfigError "Type.attr = value: must be <rule> (the rule of
/// section.key)". Sets the class's _table ({attr: {key, section, type, unit, doc, rule, choices}})
/// and returns the attribute names in table order.
template <class S>
std::vector<std::string> table_properties(py::class_<S>& c, const char* type) {
  std::vector<std::string> fields;
  py::dict table;
  for (const io::SettingsField<S>& f : io::settings_fields<S>()) {
    const io::SettingsField<S>* field = &f;  // the tables' views live as long as the program
    const std::string attr = attribute_of_key(f.key), where = std::string(type) + "." + attr;
    c.def_property(
        attr.c_str(), [field](const S& s) { return field_value_to_py(field->get(s), field->choices); },
        [field, where](S& s, const py::handle& v) {
          field->set(s, field_value_or_raise(v, where, field->rule, field->section + "." + field->key), where);
        },
        field_doc(f).c_str());
    fields.push_back(attr);
    table[py::str(attr)] = table_entry(f.key, f.section, f.type, f.unit, f.doc, f.rule, f.choices);
  }
  c.attr("_table") = table;
  return fields;
}

/// A hand-bound field (no key of its own in a table): def_readwrite, and its name in `fields`.
template <class S, class T>
void hand_field(py::class_<S>& c, std::vector<std::string>& fields, const char* name, T S::*member, const char* doc = "") {
  c.def_readwrite(name, member, doc);
  fields.emplace_back(name);
}

/// The torque limits every controller's settings have, with no key of their own in its section
/// (the keys fall back to [controller]'s): bound by hand.
template <class S>
void limit_fields(py::class_<S>& c, std::vector<std::string>& fields) {
  hand_field(c, fields, "u_min", &S::u_min, "[N m] lower torque limit (1 or N entries; empty = none)");
  hand_field(c, fields, "u_max", &S::u_max, "[N m] upper torque limit (1 or N entries; empty = none)");
}
/// The model-based controllers' fields set by +drive and [controller], bound by hand.
template <class S>
void drive_fields(py::class_<S>& c, std::vector<std::string>& fields) {
  hand_field(c, fields, "rate_limit", &S::rate_limit, "[N m/s] planned torque rate limit (1 or N; empty = none; +drive)");
  hand_field(c, fields, "input_delay", &S::input_delay, "plan with a one-period actuation delay (+drive)");
  hand_field(c, fields, "model_substeps", &S::model_substeps, "prediction model sub-steps per period ([controller])");
}

/// Adds __init__(**settings), __repr__, _fields (every attribute: the table's, then the hand-bound
/// ones), an empty _table where table_properties set none, and copy support to a settings class. A
/// keyword may also be spelled as the TOML key (lambda for lambda_).
template <class T>
void settings_class(py::class_<T>& c, const char* type, std::vector<std::string> fields) {
  c.def(py::init([type, fields](const py::kwargs& kw) {
     py::object o = py::cast(T{});
     settings_apply(o, type, fields, kw);
     return o.cast<T>();
   }))
      .def("__repr__", [type, fields](const py::object& self) { return settings_repr(self, type, fields); })
      .def("__copy__", [](const T& s) { return T(s); })
      .def("__deepcopy__", [](const T& s, const py::dict&) { return T(s); })
      .def(py::pickle(
          [fields](const py::object& self) {
            py::dict d;
            for (const auto& f : fields) d[py::str(f)] = self.attr(f.c_str());
            return d;
          },
          [type, fields](const py::dict& d) {
            py::object o = py::cast(T{});
            settings_apply(o, type, fields, py::kwargs(d));
            return o.cast<T>();
          }));
  c.attr("_fields") = py::tuple(py::cast(fields));
  if (!py::hasattr(c, "_table")) c.attr("_table") = py::dict();
}

/// An enum whose values can also be given by name ("dt", "literal", ...).
template <class E>
void enum_by_name(py::enum_<E>& e, std::vector<std::pair<std::string, E>> names) {
  std::vector<std::string> spellings;
  for (const auto& nv : names) spellings.push_back(nv.first);
  register_choice_enum(e, spellings);
  e.def(py::init([names](const std::string& s) {
    std::string list;
    for (const auto& [n, v] : names) {
      if (n == s) return v;
      list += (list.empty() ? "" : ", ") + n;
    }
    raise(config_error, "'" + s + "': unknown value (one of " + list + ")");
  }));
  py::implicitly_convertible<py::str, E>();
}

/// A Python enum of `values`, each named by to_string (the spelling of the files and the key
/// tables), that also takes those names (enum_by_name).
template <class E>
py::enum_<E> named_enum(py::module_& m, const char* name, const char* doc, std::initializer_list<E> values) {
  py::enum_<E> e(m, name, doc);
  std::vector<std::pair<std::string, E>> names;
  for (E v : values) {
    e.value(to_string(v), v);
    names.emplace_back(to_string(v), v);
  }
  enum_by_name(e, std::move(names));
  return e;
}

}  // namespace r2r::python
