#pragma once
// Settings given by key outside a scenario file (`r2r run --set pi.kp=0.3` and its flags
// --samples, --horizon, ...; Python's make_controller(sc, "pi", kp=0.3); a suite row's keys): the
// scenario's controller sections with some keys replaced, read and validated by the same readers as
// the file's own keys.
#include <string>
#include <string_view>
#include <vector>

#include "r2r/io/controller_kind.hpp"
#include "r2r/io/scenario_file.hpp"

namespace r2r::io {

/// The controller sections of a scenario file, in the order messages list them: controller, cost,
/// mppi, lmpc, lmpc_l1, pi, quality, estimator.
const std::vector<std::string>& controller_sections();
/// The controller sections whose key table has `key`, in table order.
std::vector<std::string> controller_sections_with_key(std::string_view key);
/// Where a key that several controller sections have (`found`, e.g. [mppi], [lmpc], [lmpc_l1] for
/// horizon) lands for controller kind `kind`: the only section, else the kind's own among them
/// (ControllerKind::own_sections: [lmpc_l1] then [lmpc] for lmpc-l1, [lmpc] for nmpc); "" when none
/// is the kind's. The one rule of bare keys (section_of_key) and of flags (io::flag_section_value).
std::string section_for_kind(const std::vector<std::string>& found, const ControllerKind& kind);
/// The section a bare key of controller kind `kind` ("pi", "lmpc+kf", ...) belongs to: the only
/// controller section with it, else the kind's own section among several ([pi] for pi, [lmpc_l1]
/// then [lmpc] for lmpc-l1, ...). ConfigError naming `where`, the key and the candidates when none or
/// several fit.
std::string section_of_key(std::string_view key, const ControllerKind& kind, const std::string& where);
/// A copy of `file` with the values set in its controller sections, then validated like the file
/// (validate_controller_sections): ConfigError "<where>: section.key: rule" on any problem.
ScenarioFile with_section_values(const ScenarioFile& file, const std::vector<SectionValue>& values,
                                 const std::string& where);

}  // namespace r2r::io
