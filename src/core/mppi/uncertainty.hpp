#pragma once
// Private to r2r_core: the uncertainty sampling of the fast MPPI (MppiSettings::uncertainty_*,
// docs/mppi.md "Sampling the parameter uncertainty"). The draws themselves are public
// (mppi_parameter_set, mppi_risk in r2r/mppi.hpp) and shared with the oracle.
#include <cstdint>

#include "r2r/mppi.hpp"

namespace r2r::mppi_detail {

inline constexpr int kMaxParameterSamples = MppiSettings::kMaxParameterSamples;

struct Workspace;

/// The factor of parameter q (0..N-1: E A of span q; N..2N-1: f; 2N..3N-1: J) in set m of a step.
double parameter_factor(const MppiSettings& s, std::uint32_t step, int m, int q, int n);
/// The [mppi] uncertainty keys' rules (throws ConfigError naming mppi.<key>); n = rollers.
void validate_uncertainty(const MppiSettings& s, int n);
/// This step's M parameter sets as float rollout models (ws.unc_roller, M x N), from ws.step_count.
void prepare_uncertainty(Workspace& ws);
/// The number of worst costs CVaR_alpha averages over M samples: ceil((1 - alpha) M), >= 1.
int cvar_tail_count(double alpha, int m);

}  // namespace r2r::mppi_detail
