#pragma once
// Private to r2r_core: the CUDA MPPI engine behind MppiController (settings backend = "cuda").
// Plain C++ (no Eigen, no CUDA types), so that engine.cu builds with nvcc alone and the rest of
// the controller with the host compiler. make_engine_config (engine_config.cpp) derives the
// configuration from the CPU controller's workspace (the same constants, rows and cost entries);
// make_cuda_engine (engine.cu; engine_none.cpp in a build without CUDA) allocates every device
// buffer once. A step is one host-to-device copy (state, reference, start torque), the kernels
// of every iteration (sampling + rollouts, cost statistics, ESS temperature, weights, weighted
// sums, update), the shift, and one device-to-host copy (the plan and the diagnostics).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "sample_ops.hpp"

namespace r2r::mppi_detail {
struct Workspace;
}

namespace r2r::mppi_cuda {

/// Everything the engine needs, owned (the Problem's pointers are filled by the engine).
struct EngineConfig {
  Problem problem;  ///< scalars and terms; pointers unset
  std::vector<Roller> roller;
  std::vector<float> quad_half, row_sigma, row_lo, row_hi, rate_step, q;
  std::vector<double> r_diag;        ///< n: R_ii (nominal rows)
  std::vector<double> lo, hi;        ///< n: torque limits [N m] (+-inf when none)
  std::vector<double> rate_step_d;   ///< n: rate_limit dt (+inf when none)
  int iterations = 1;
  double lambda = 1.0;
  bool deviation = true;             ///< ControlCostReference::kDeviation
  int fill = 0;                      ///< 0 repeat, 1 equilibrium, 2 zero (FillRule)
  bool use_graph = true;             ///< capture the step as a CUDA graph (R2R_CUDA_GRAPH=0: plain launches)
};

/// Per step, in (host arrays, copied once to the device).
struct StepInput {
  const float* x_measured = nullptr;  ///< 2N
  const float* x_ref = nullptr;       ///< H x 2N
  const float* v0 = nullptr;          ///< H
  const double* u_eq = nullptr;       ///< H x N
  const double* u_start = nullptr;    ///< N (drive clamp; ignored otherwise)
  std::uint32_t step = 0;
  bool search = false;                ///< ESS temperature search this step
  double search_target = 0.0;
  bool ess_at_lambda = false;         ///< also the ESS at lambda (collapse remedy active)
};

/// Per step, out (host memory owned by the engine, valid until the next call).
struct StepResult {
  const double* controls = nullptr;   ///< (H-1) x N plan, clamped to the limits [N m]
  const double* parts = nullptr;      ///< nparts raw part sums (last iteration)
  double min_cost = 0.0, mean_cost = 0.0, sum_w = 0.0, sum_w2 = 0.0, temperature = 0.0;
  double ess_at_lambda = 0.0;
  int iterations = 0;
  bool ok = false;                    ///< the last iteration's weights and update were usable
  bool device_error = false;          ///< a CUDA error (message in error); nothing else is valid
  std::string error;
};

class Engine {
 public:
  virtual ~Engine() = default;
  virtual const StepResult& step(const StepInput& in) = 0;
  /// The stored nominal ((H-1) x N, as MppiController::nominal()); set / read / zero.
  virtual void set_nominal(const double* nominal) = 0;
  virtual void get_nominal(double* nominal) = 0;
  virtual void reset() = 0;
  /// The K costs of the last iteration of the last step.
  virtual void get_costs(float* costs) = 0;
  /// "NVIDIA H100 80GB HBM3, sm_90, ..." (for r2r bench).
  virtual std::string device_name() const = 0;
};

/// The configuration from the CPU workspace. Throws ConfigError (field mppi.backend) for what the
/// device does not evaluate: custom cost terms, more than kMaxTerms entries per list, N > kMaxRollers.
EngineConfig make_engine_config(const mppi_detail::Workspace& ws);

/// The configuration's Problem with its pointers into the configuration's own (host) arrays and
/// the icdf16 table: the form the host tests run the per-sample functions on.
Problem host_problem(const EngineConfig& config);

/// Allocates the device buffers. Throws ConfigError when no CUDA device is usable (a build
/// without CUDA: always) or on a CUDA error, with CUDA's message.
std::unique_ptr<Engine> make_cuda_engine(const EngineConfig& config);

/// Number of CUDA devices (0 in a build without CUDA or when the driver reports an error; *why
/// gets the reason then).
int cuda_device_count(std::string* why = nullptr);
/// Device 0 as "name, sm_XY, N SMs", or "none: <why>".
std::string cuda_device_name();

}  // namespace r2r::mppi_cuda
