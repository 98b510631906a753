#pragma once
// Explicit bounds on the work and memory a configuration may ask for (docs/scenarios.md, "Limits").
// The scenario reader, the controller sections and the command-line flags all check against these
// constants; a configuration outside them is refused up front with the figure, never run.
#include <cstddef>
#include <cstdint>

#include "r2r/mppi.hpp"

namespace r2r::io::limits {

inline constexpr std::int64_t kMaxSpans = 10'000;          ///< line.n
inline constexpr std::int64_t kMaxSubsteps = 10'000;       ///< plant.substeps
inline constexpr double kMaxSteps = 1e7;                   ///< duration / dt
/// steps x substeps x N: plant sub-step updates of one run (about a minute of CPU at most).
inline constexpr double kMaxPlantWork = 1e10;
inline constexpr std::int64_t kMaxHorizon = 10'000;        ///< mppi.horizon, lmpc.horizon, --horizon
inline constexpr std::int64_t kMaxSamples = 10'000'000;    ///< mppi.samples, --samples
inline constexpr std::int64_t kMaxIterations = 1'000;      ///< mppi.iterations
inline constexpr std::int64_t kMaxThreads = MppiSettings::kMaxThreads;  ///< mppi.threads, --threads (core's)
inline constexpr std::int64_t kMaxQpIterations = 1'000'000;  ///< lmpc.qp_max_iter
inline constexpr std::int64_t kMaxSeed = INT64_MAX;        ///< TOML integers are signed 64-bit
/// Memory a run may imply (trajectory and CSV text, controller workspaces) [bytes]: 4 GiB.
inline constexpr double kMaxMemoryBytes = 4.0 * 1024 * 1024 * 1024;

}  // namespace r2r::io::limits
