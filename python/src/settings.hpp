#pragma once
// Helpers to bind plain settings structs: keyword-argument construction that rejects unknown
// names, __repr__ listing every setting, and enums that also accept their names as strings.
#include <string>
#include <utility>
#include <vector>

#include "common.hpp"

namespace r2r::python {

std::string settings_repr(const py::object& self, const char* type, const std::vector<std::string>& fields);
void settings_apply(const py::object& self, const char* type, const std::vector<std::string>& fields,
                    const py::kwargs& kw);

/// Adds __init__(**settings), __repr__, _fields and copy support to a settings class.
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
}

/// An enum whose values can also be given by name ("dt", "literal", ...).
template <class E>
void enum_by_name(py::enum_<E>& e, std::vector<std::pair<std::string, E>> names) {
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

}  // namespace r2r::python
