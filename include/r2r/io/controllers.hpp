#pragma once
// Builds controllers by name from a scenario file's sections ([mppi], [cost], [lmpc], [pi]) with
// command-line overrides. Documented in docs/scenarios.md.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "r2r/controller.hpp"
#include "r2r/io/scenario_file.hpp"

namespace r2r::io {

struct ControllerOverrides {
  std::optional<long> samples, horizon, threads, iterations;
  std::optional<double> lambda, nu;
  std::optional<double> target_ess;    ///< MPPI: temperature per step for this effective sample size (0 = off)
  std::optional<std::uint64_t> seed;   ///< controller seed (MPPI sampling)
  std::optional<std::string> cost;     ///< MPPI cost: "quadratic" | "quadratic+l1"
  std::optional<double> r_scale;       ///< LMPC control-penalty multiplier
  std::optional<bool> r_follows_temperature;  ///< MPPI: R follows the ESS temperature (eq. 8)
  std::optional<std::string> on_collapse;     ///< MPPI: "none" | "ess_temperature"
};

/// Names accepted by make_controller.
std::vector<std::string> controller_kinds();

/// Throws ConfigError (naming file, section and key) for unknown kinds or bad settings.
std::unique_ptr<Controller> make_controller(const std::string& kind, const ScenarioFile& file,
                                            const ControllerOverrides& overrides = {});

}  // namespace r2r::io
