// The settings schema seen from Python: the sections with a key table and their keys, the same
// tables `r2r keys` prints and the readers, `r2r run --set` and make_controller's keywords use.
#include "common.hpp"
#include "r2r/io/section_values.hpp"
#include "r2r/io/settings_keys.hpp"

namespace r2r::python {

void bind_keys(py::module_& m) {
  m.def("settings_sections", &io::settings_sections,
        "the scenario sections with a key table, e.g. 'line', 'mppi', 'effects.slack' (`r2r keys`)");
  m.def("settings_keys", &io::settings_section_keys, py::arg("section"),
        "the keys of a section's table, in table order (`r2r keys SECTION`); ConfigError for an unknown section");
  m.def("controller_sections", [] { return io::controller_sections(); },
        "the sections make_controller's keywords and sections= reach: controller, cost, mppi, lmpc, lmpc_l1, pi, "
        "quality, estimator");
}

}  // namespace r2r::python
