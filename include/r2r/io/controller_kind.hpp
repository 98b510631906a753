#pragma once
// The controller-kind grammar: "<base>[+suffix]...", parsed once into a ControllerKind that the CLI
// (`r2r run -c`), suite rows, `r2r wins` and Python share (docs/baselines.md, "Controller kinds").
#include <cstddef>
#include <string>
#include <vector>

namespace r2r::io {

/// Base names accepted by make_controller (without suffixes).
std::vector<std::string> controller_kinds();

/// A controller kind, parsed: "<base>[+suffix]...", base one of controller_kinds(), suffixes
/// "+kf" (on a Kalman estimate), "+drive" (plans with [effects.drive]; lmpc, lmpc-l1, mppi
/// only) and "+effects" (models the scenario's [effects.*]: lmpc, lmpc-l1, mppi; implies what
/// "+drive" plans with, where the scenario has it), each at most once, in any order; at most
/// kMaxLength characters.
struct ControllerKind {
  static constexpr std::size_t kMaxLength = 64;
  std::string base;    ///< "mppi", "lmpc", "lmpc-l1", "pi", "ff", "nmpc"
  bool drive = false;  ///< "+drive"
  bool kf = false;     ///< "+kf"
  bool effects = false;  ///< "+effects" (issue 19: the line effects in the controller's model)
  bool startup = false;  ///< "+startup": the start-up-from-slack sequence around the controller
  /// "+oracle" (needs "+effects"): the controller reads the plant's TRUE hidden states of the
  /// effects instead of reconstructing them (ControlInput::plant_effects): an upper bound that no
  /// real line has; only run_closed_loop (r2r run, wins, study) fills them.
  bool oracle = false;
  /// base, then "+drive", "+effects", "+oracle", "+kf", then "+startup" (the order make_controller
  /// builds them in).
  std::string canonical() const;
  /// The controller sections that hold this kind's own settings, most specific first: [mppi] for
  /// mppi, [lmpc] for lmpc and nmpc, [lmpc_l1] then [lmpc] for lmpc-l1, [pi] for pi; none for ff.
  std::vector<std::string> own_sections() const;
};
/// The rule `kind` breaks ("" when valid); fills *out (when given) with the parsed kind. Iterative:
/// linear in the length, whatever the input.
std::string controller_kind_rule(const std::string& kind, ControllerKind* out = nullptr);
/// Parses a kind; throws ConfigError "<what> = 'kind': rule" (the kind quoted, cut to 40 characters).
ControllerKind parse_controller_kind(const std::string& kind, const std::string& what = "--controller");

}  // namespace r2r::io
