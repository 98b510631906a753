// The controller-kind grammar (include/r2r/io/controller_kind.hpp).
#include "r2r/io/controller_kind.hpp"

#include <algorithm>

#include "r2r/error.hpp"
#include "r2r/io/suggest.hpp"

namespace r2r::io {

std::vector<std::string> controller_kinds() {
#ifdef R2R_HAVE_NMPC
  return {"mppi", "lmpc", "lmpc-l1", "pi", "ff", "nmpc"};
#else
  return {"mppi", "lmpc", "lmpc-l1", "pi", "ff"};
#endif
}

std::string ControllerKind::canonical() const {
  return base + (drive ? "+drive" : "") + (effects ? "+effects" : "") + (oracle ? "+oracle" : "") + (kf ? "+kf" : "") +
         (startup ? "+startup" : "");
}

std::vector<std::string> ControllerKind::own_sections() const {
  if (base == "lmpc-l1") return {"lmpc_l1", "lmpc"};
  if (base == "nmpc") return {"lmpc"};  // the NMPC mirrors the LMPC's settings
  if (base == "mppi" || base == "lmpc" || base == "pi") return {base};
  return {};
}

std::string controller_kind_rule(const std::string& kind, ControllerKind* out) {
  if (kind.size() > ControllerKind::kMaxLength)
    return "is " + std::to_string(kind.size()) + " characters long, must be at most " +
           std::to_string(ControllerKind::kMaxLength) + " (a base kind and each suffix at most once)";
  ControllerKind k;
  const std::size_t plus = kind.find('+');
  k.base = kind.substr(0, plus);
  const std::vector<std::string> kinds = controller_kinds();
  if (std::find(kinds.begin(), kinds.end(), k.base) == kinds.end()) {
    std::string list;
    for (const auto& b : kinds) list += (list.empty() ? "" : ", ") + b;
    // The kind is spelt with '-', its section and result label with '_' ([lmpc_l1], "lmpc_l1").
    std::string hint;
    if (k.base == "lmpc_l1") hint = "; the controller is lmpc-l1, its section [lmpc_l1]";
    if (k.base == "nmpc") hint = "; nmpc is not built (Ipopt was not found at configure time)";
    if (k.base == "lmpc_same_q") hint = "; the paper tables' lmpc_same_q row is -c lmpc (r_scale = 1)";
    const std::string what =
        plus == std::string::npos ? "unknown controller" : "unknown controller '" + check::printable(k.base, 20) + "'";
    if (hint.empty()) hint = did_you_mean(k.base, kinds);
    return what + " (one of " + list + ", optionally with +kf, +drive, +effects, +oracle and +startup)" + hint;
  }
  // The suffixes, left to right (no recursion: the length is bounded above anyway).
  for (std::size_t p = plus; p != std::string::npos;) {
    const std::size_t next = kind.find('+', p + 1);
    const std::string suffix = kind.substr(p, next == std::string::npos ? std::string::npos : next - p);
    bool* flag = suffix == "+kf"        ? &k.kf
                 : suffix == "+drive"   ? &k.drive
                 : suffix == "+effects" ? &k.effects
                 : suffix == "+startup" ? &k.startup
                 : suffix == "+oracle"  ? &k.oracle
                                        : nullptr;
    if (suffix == "+")
      return "empty suffix at character " + std::to_string(p + 1) + " (suffixes: +kf, +drive, +effects, +oracle, +startup)";
    if (!flag)
      return "unknown suffix '" + check::printable(suffix, 20) + "' (suffixes: +kf, +drive, +effects, +oracle, +startup)" +
             did_you_mean(suffix, {"+kf", "+drive", "+effects", "+oracle", "+startup"});
    if (*flag)
      return "repeats '" + suffix + "': each suffix at most once (+kf, +drive, +effects, +oracle, +startup, in any order)";
    *flag = true;
    p = next;
  }
  if (k.drive && k.base != "lmpc" && k.base != "lmpc-l1" && k.base != "mppi")
    return "'+drive' needs lmpc, lmpc-l1 or mppi (a model-based controller)";
  if (k.effects && k.base != "lmpc" && k.base != "lmpc-l1" && k.base != "mppi")
    return "'+effects' needs lmpc, lmpc-l1 or mppi (a model-based controller)";
  if (k.oracle && !k.effects)
    return "'+oracle' needs '+effects' (it replaces the reconstruction of the effects' hidden states with the "
           "plant's true ones: an upper bound, no real line has them)";
  if (out) *out = std::move(k);
  return "";
}

ControllerKind parse_controller_kind(const std::string& kind, const std::string& what) {
  ControllerKind k;
  const std::string rule = controller_kind_rule(kind, &k);
  if (!rule.empty()) throw ConfigError(what + " = " + check::quote(kind, 40) + ": " + rule);
  return k;
}

}  // namespace r2r::io
