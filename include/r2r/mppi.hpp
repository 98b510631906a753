#pragma once
// Model predictive path integral control (Martin et al., sections 3-4, eqs. 7-13, Algorithm 1).
//
// Two implementations of the same algorithm on the same noise:
//  * MppiController: the fast one (float32 struct-of-arrays rollouts, SIMD over samples, persistent
//    thread pool, counter-based noise; bitwise identical results for any thread count). Its
//    phases live in src/core/mppi/; the CPU ISA path (avx512 or portable, both built where the
//    compiler flags allow AVX-512) is chosen at run time by MppiSettings::isa (mppi_backend()).
//  * MppiReferenceController: plain scalar double precision, the oracle for tests.
// The settings, indexing and options are documented in docs/mppi.md.
//
// Indexing (Algorithm 1): rollout states x_{i|t}, i = 1..H, with x_{1|t} the measured state;
// controls u_{i|t}, i = 1..H-1. The stage cost at x_{i|t} and the control u_{i|t} use
// reference[i-1] (the reference at t + (i-1) dt); phi at x_{H|t} uses reference[H-1]. So the
// controller asks for horizon() = H reference points (fewer are padded with the last one).
#include <Eigen/Dense>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "r2r/line_effects.hpp"

#include "r2r/controller.hpp"
#include "r2r/cost.hpp"
#include "r2r/line.hpp"

namespace r2r {

/// How the path cost S_k sums the stage costs.
enum class CostIntegration {
  kDt,       ///< S = phi + sum_i q~_i dt   (Williams, Aldrich & Theodorou 2017; default)
  kLiteral,  ///< S = phi + sum_i q~_i      (eq. 12 as printed)
};
/// What the control cost 1/2 u^T R u of eqs. (7), (13) penalises.
enum class ControlCostReference {
  kDeviation,  ///< u - u_eq(reference); nominal stored as a deviation from u_eq (default)
  kAbsolute,   ///< the absolute torque u (paper-literal); nominal stored as absolute torque
};
/// How Algorithm 1's Initialize() fills the last control after the shift.
enum class FillRule { kRepeatLast, kEquilibrium, kZero };
/// What the controller does while the weights are collapsed (see MppiSettings::collapse_ess).
enum class CollapseRemedy {
  kNone,            ///< report only (default; the paper rows)
  kEssTemperature,  ///< weights use the ESS temperature search (target collapse_target_ess)
};

/// How the sampling turns Philox words into normals (docs/mppi.md, "Noise").
enum class NormalTransform {
  kBoxMuller,  ///< Box-Muller on 24-bit uniforms, 4 normals per Philox call (default; the paper rows)
  kIcdf16,     ///< inverse normal CDF of 16-bit words, 8 normals per call: (h + 1/2)/65536 quantiles
};

/// Where MppiController runs its step (docs/mppi.md, "CUDA backend").
enum class MppiBackend {
  kCpu,   ///< the fast CPU path (default; the paper rows)
  kCuda,  ///< every phase on a CUDA device (builds with R2R_CUDA; built-in cost terms only)
};

/// Which CPU ISA path MppiController's phases run on (backend = cpu; src/core/mppi/backend.hpp).
/// Both are built into the same library where the compiler flags enable AVX-512F/DQ; the portable
/// path always is. The two give results within float rounding of each other, not bit for bit.
enum class MppiIsa {
  kAuto,      ///< avx512 when built and the CPU supports AVX-512F/DQ at run time, else portable (default)
  kAvx512,    ///< intrinsics and the fused rollout (refused where not built or not supported by the CPU)
  kPortable,  ///< plain loops (vectorised by the compiler) and the generic rollout
};

/// How the uncertainty sampling draws the line's parameter factors (MppiSettings::uncertainty_*).
enum class UncertaintyDistribution {
  kNormal,   ///< factor 1 + sigma z, z standard normal truncated at +-3 (sigma = the key's value)
  kUniform,  ///< factor 1 + h u, u uniform on [-1, 1] (h = the key's value, the half-width)
};
/// What the uncertainty sampling makes of a perturbation's M path costs.
enum class UncertaintyRisk {
  kMean,  ///< their mean (default)
  kCvar,  ///< CVaR_alpha: the mean of the worst ceil((1 - alpha) M) of them
};
const char* to_string(UncertaintyDistribution v);
const char* to_string(UncertaintyRisk v);

const char* to_string(MppiBackend v);
const char* to_string(MppiIsa v);
const char* to_string(NormalTransform v);
const char* to_string(CostIntegration v);
const char* to_string(ControlCostReference v);
const char* to_string(FillRule v);
const char* to_string(CollapseRemedy v);

struct MppiSettings {
  // The limits that validate() and the [mppi] key table share (src/io/settings/settings_keys.cpp;
  // tests/io/settings_rules_test.cpp checks that the two agree at every boundary).
  static constexpr int kMaxThreads = 256;           ///< threads in [1, kMaxThreads]
  static constexpr int kMaxParameterSamples = 64;   ///< parameter_samples in [1, kMaxParameterSamples]

  int samples = 30000;   ///< K rollouts
  /// Control moves (>= 1), as a scenario's `horizon` key, `--horizon` and LmpcSettings count them.
  /// Algorithm 1's H = horizon + 1 (states x_1..x_H, controls u_1..u_{H-1}) is mppi_steps().
  int horizon = 8;
  double lambda = 1.0;   ///< temperature lambda; also scales R of eq. (8)
  double nu = 1.0;       ///< exploration variance scale nu of eq. (10)
  int iterations = 1;    ///< MPPI iterations per control step (re-sample around the update)
  std::uint64_t seed = 1;  ///< noise seed (Philox key)
  /// Normals from the Philox words: Box-Muller (default) or icdf16 (opt-in, about 1/3 cheaper:
  /// half the Philox calls; 65536 equally likely values within 1.5e-6 of the exact quantiles,
  /// |eps| <= 4.33). A different stream: results differ from the default's.
  NormalTransform normals = NormalTransform::kBoxMuller;
  int threads = 1;       ///< worker threads, 1..kMaxThreads (results do not depend on it)
  CostIntegration cost_integration = CostIntegration::kDt;
  ControlCostReference control_cost = ControlCostReference::kDeviation;
  FillRule fill = FillRule::kRepeatLast;
  /// Per-roller torque limits [N m]: empty = none, 1 entry = all rollers, or N entries.
  std::vector<double> u_min, u_max;
  /// > 0: choose the weight temperature each step so that the effective sample size is close
  /// to target_ess (safeguarded regula falsi on ln T, ESS within 1e-4 relative); 0 = off
  /// (weights use lambda). R keeps using lambda.
  double target_ess = 0.0;
  /// Standard deviation of the applied perturbation per step [N m] (1 entry or N): decouples
  /// exploration from R. Empty = sqrt(nu) D / sqrt(dt) (eq. 10). The importance-sampling term
  /// of eq. (13) is generalised consistently (see docs/mppi.md).
  std::vector<double> exploration_std;
  /// true: the control cost of the path cost uses R = T G^T (B B^T)^-1 G with T the temperature
  /// of the ESS search (eq. 8 with lambda = T, applied to the weights and to R alike); false
  /// (default, the paper rows): R keeps lambda and T tempers the weights only. Needs target_ess.
  bool r_follows_temperature = false;
  /// Weight collapse: a step whose ESS is below collapse_ess (>= 1) is a low-ESS step; after
  /// collapse_steps (>= 1) consecutive ones the weights count as collapsed (diagnostics).
  double collapse_ess = 1.5;
  int collapse_steps = 5;
  /// Opt-in remedy while collapsed; collapse_target_ess (>= 1, <= samples) is its ESS target.
  CollapseRemedy on_collapse = CollapseRemedy::kNone;
  double collapse_target_ess = 100.0;
  /// Drive limits the controller plans with (off by default; docs/where-mppi-wins.md,
  /// "Controllers that know the drive"). rate_limit [N m/s] (1 or N entries, each > 0; empty =
  /// none): every sampled torque sequence is clamped along the horizon to
  /// |u_i - u_{i-1}| <= rate_limit dt, u_0 = the last emitted torque (reference[0]'s equilibrium
  /// torque after reset()); the clamped perturbation is the one the path cost and the update use.
  std::vector<double> rate_limit;
  /// One-period actuation delay: the first control of every rollout is the last emitted torque
  /// (it acts during this period) and the controller emits the second one. Needs horizon >= 2 moves.
  bool input_delay = false;
  /// Explicit-Euler sub-steps of the rollout model per control period (include/r2r/prediction.hpp;
  /// a scenario's [controller] model_substeps, auto by default); 1 = eq. (10) as printed.
  int model_substeps = 1;
  /// Line effects the rollouts model ("mppi+effects", include/r2r/effects_model.hpp, docs/mppi.md
  /// "Rollouts with the line effects"): the slack web, the drive's current-loop lag, the rewind
  /// roll and the backlash shaft, as the plant has them (the measurement is ignored; the drive's
  /// rate limit and delay are planned with through rate_limit / input_delay above). All off by
  /// default: the rollouts are then eq. (10) exactly, bit for bit.
  LineEffects effects;
  /// The line's parameter uncertainty in the rollouts (docs/mppi.md, "Sampling the parameter
  /// uncertainty"; off by default: all three empty or zero, the rollouts are then eq. (10) with the
  /// controller's nominal [line], bit for bit). Relative spread (normal: the standard deviation;
  /// uniform: the half-width) of E A per span, f per roller and J per roller, 1 entry or N. Every
  /// step draws parameter_samples (M) parameter sets around the nominal from the seed and the step
  /// counter (the same sets for all K perturbations and all iterations of the step); each
  /// perturbation is rolled out under all M and its path cost is their mean or CVaR (risk).
  std::vector<double> uncertainty_ea, uncertainty_f, uncertainty_j;
  UncertaintyDistribution uncertainty_distribution = UncertaintyDistribution::kNormal;
  int parameter_samples = 1;  ///< M parameter sets per step (1..kMaxParameterSamples)
  UncertaintyRisk risk = UncertaintyRisk::kMean;
  double cvar_alpha = 0.75;   ///< CVaR level in (0, 1) (risk = cvar)
  /// Whether the uncertainty sampling is on (any uncertainty_* entry > 0).
  bool uncertainty_on() const;

  /// "+oracle" (with effects): the rollouts start from the plant's TRUE hidden states
  /// (ControlInput::plant_effects) instead of EffectsObserver's reconstruction: an upper bound
  /// that no real line has (include/r2r/effects_model.hpp). Without plant_effects a step returns
  /// the safe torque with kInvalidState. No effect in the rollouts: no effect at all.
  bool effects_oracle = false;
  /// cpu (default) or cuda: the same algorithm, noise stream and settings on a CUDA device (one
  /// transfer in and one out per step). A build without the CUDA backend refuses "cuda" here; a
  /// CUDA build refuses it at construction when no device is usable, for custom cost terms,
  /// r_follows_temperature or N > 256.
  MppiBackend backend = MppiBackend::kCpu;
  /// The CPU ISA path (backend = cpu): auto (default), avx512 or portable. See MppiIsa.
  MppiIsa isa = MppiIsa::kAuto;

  /// Throws ConfigError naming field (mppi.<name>), value and rule. n = rollers.
  void validate(int n) const;
};

/// Algorithm 1's H: the rollout points x_{1|t}..x_{H|t} of MppiSettings::horizon control moves,
/// H = horizon + 1 (also the reference points the controllers ask for, Controller::horizon()).
/// The one place the + 1 is added: every user of H calls it.
inline int mppi_steps(const MppiSettings& s) { return s.horizon + 1; }

/// Per-step diagnostics of the last step() (of its last iteration where noted).
/// Controller::step_diagnostics reports its numbers through the base class.
struct MppiDiagnostics {
  ControlStatus status = ControlStatus::kOk;
  int iterations = 0;
  Eigen::MatrixXd controls;   ///< (H-1) x N nominal torque sequence after the update [N m]
  double min_cost = 0.0;      ///< min_k S_k (last iteration)
  double mean_cost = 0.0;     ///< mean_k S_k (last iteration)
  double ess = 0.0;           ///< effective sample size (sum w)^2 / sum w^2 (last iteration)
  double temperature = 0.0;   ///< temperature used in the weights (lambda unless target_ess)
  double r_factor = 1.0;      ///< factor on R of eq. (8) in the path cost: T / lambda with r_follows_temperature, else 1
  /// Weight collapse (settings collapse_ess / collapse_steps): low_ess_run counts the consecutive
  /// steps with ESS < collapse_ess up to this one; collapsed is true once it reaches
  /// collapse_steps; collapsed_steps counts the collapsed steps since reset(); remedy_active
  /// says whether this step's weights used the on_collapse remedy.
  int low_ess_run = 0;
  bool collapsed = false;
  long collapsed_steps = 0;
  bool remedy_active = false;
  /// Share of each cost part in the mean rollout cost (last iteration): term_names[j] are the
  /// stage entries, then the terminal entries ("phi:<name>"), then "control" (the q~ control part).
  std::vector<std::string> term_names;
  std::vector<double> term_share;
  /// Time per phase summed over workers [s] (CPU time); total is the wall time of step().
  double time_sampling_s = 0.0, time_rollout_s = 0.0, time_update_s = 0.0, time_total_s = 0.0;
};

/// Fast CPU MPPI. Construction validates and allocates everything; step() allocates nothing and
/// never throws.
class MppiController final : public Controller {
 public:
  /// dt [s]: the discrete model's step (= control period).
  MppiController(const LineModel& model, double dt, MppiSettings settings, CostSpec cost);
  ~MppiController() override;
  MppiController(const MppiController&) = delete;
  MppiController& operator=(const MppiController&) = delete;

  std::string name() const override { return "mppi"; }
  int n() const override;
  int horizon() const override;
  TorqueBounds torque_limits() const override { return {settings().u_min, settings().u_max}; }
  std::vector<double> rate_limits() const override { return settings().rate_limit; }
  void reset() override;
  const ControlOutput& step(const ControlInput& in) override;
  /// Records the torque a wrapper actually sent (+kf) in the effects observer.
  void command_sent(const Eigen::VectorXd& u) override;
  /// The hidden states of the line effects the last step's rollouts started from (the observer's
  /// or, under effects_oracle, the plant's); null without effects in the rollouts.
  const EffectsState* effects_state() const;

  const MppiDiagnostics& last_diagnostics() const;
  /// last_diagnostics()'s numbers as plain data (include/r2r/diagnostics.hpp).
  void step_diagnostics(StepDiagnostics& out) const override;
  const MppiSettings& settings() const;
  /// R of eq. (8), diagonal (N): lambda (g_i / b_i)^2.
  const Eigen::VectorXd& r_diag() const;
  /// S_k of every sample in the last iteration of the last step (size K).
  std::span<const float> last_costs() const;
  /// The nominal sequence as stored: (H-1) x N, deviations from u_eq (kDeviation) or absolute.
  Eigen::MatrixXd nominal() const;
  /// Replaces the stored nominal sequence ((H-1) x N, same meaning as nominal()).
  void set_nominal(const Eigen::MatrixXd& nominal);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Scalar double-precision MPPI on the same noise: the oracle. Same settings (threads ignored).
class MppiReferenceController final : public Controller {
 public:
  MppiReferenceController(const LineModel& model, double dt, MppiSettings settings, CostSpec cost);
  ~MppiReferenceController() override;
  std::string name() const override { return "mppi-reference"; }
  int n() const override;
  int horizon() const override;
  void reset() override;
  const ControlOutput& step(const ControlInput& in) override;
  void command_sent(const Eigen::VectorXd& u) override;
  const EffectsState* effects_state() const;
  const MppiDiagnostics& last_diagnostics() const;
  void step_diagnostics(StepDiagnostics& out) const override;
  const std::vector<double>& last_costs() const;
  Eigen::MatrixXd nominal() const;
  void set_nominal(const Eigen::MatrixXd& nominal);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The MPPI noise stream. Normal eps of (step, iteration, sample k, time i = 1..H-1, roller r),
/// flat index f = (i-1) N + r, from Philox4x32-10 (Random123) with key = seed and counter
/// (k, g, iteration, step):
///  * kBoxMuller: g = f / 4; word pair (0,1) or (2,3) gives the cos/sin normals of f = 4g..4g+3;
///  * kIcdf16: g = f / 8; f = 8g + j is the 16-bit half j % 2 (0: low) of word j / 2, h, mapped
///    to Phi^-1((h + 1/2) / 65536).
/// This is the double-precision form (the oracle's; icdf16 by exact quantiles).
double mppi_normal(std::uint64_t seed, std::uint32_t step, std::uint32_t iteration, std::uint32_t sample,
                   std::uint32_t flat_index, NormalTransform normals = NormalTransform::kBoxMuller);
/// The uncertainty sampling's parameter set m (0..M-1) of a step: the controller's nominal line
/// with E (hence E A) of every span, f and J of every roller multiplied by their drawn factors
/// (Philox4x32-10, key = seed, counter (m, q, 0xFFFFFFFF, step) with q = 0..3N-1 for E A, f, J;
/// distinct from the noise stream, whose third word is the iteration). Both MPPI implementations
/// roll out exactly these sets (the fast one in float).
LineParams mppi_parameter_set(const MppiSettings& settings, const LineParams& nominal, std::uint32_t step, int m);
/// The risk measure over one perturbation's M path costs (non-finite ones count as +inf).
double mppi_risk(const MppiSettings& settings, std::span<double> costs);

/// Eq. (11) weights with the minimum subtracted: w_k = exp(-(S_k - min S) / temperature).
/// Returns the effective sample size (sum w)^2 / sum w^2.
double mppi_weights(std::span<const double> costs, double temperature, std::span<double> weights);

/// The CPU ISA path that isa = auto runs on in this process: "avx512" (intrinsics, fused rollout)
/// or "portable" (plain loops, generic rollout). See mppi_isas_built().
const char* mppi_backend();
/// The CPU ISA paths built into this library, e.g. "avx512 portable" (configure option
/// R2R_MPPI_BACKEND: auto builds avx512 where the compiler flags enable AVX-512F/DQ).
std::string mppi_isas_built();
/// Whether isa can run here: built into the library and (avx512) supported by this CPU. kAuto: true.
bool mppi_isa_available(MppiIsa isa);
/// The ISA path `isa` resolves to ("avx512" | "portable"); throws ConfigError where unavailable.
const char* mppi_resolve_isa(MppiIsa isa);
/// Samples per block of the fast controller for N rollers, H = mppi_steps() points and K samples
/// (docs/mppi.md; the work decomposition that makes results independent of the thread count).
int mppi_block_size(int n, int horizon_points, int samples);

/// Whether this build has the CUDA backend (configure option R2R_CUDA).
bool mppi_cuda_compiled();
/// CUDA devices usable by the CUDA backend (0 without one, or in a build without it; *why then
/// says why: the driver's message).
int mppi_cuda_devices(std::string* why = nullptr);
/// The CUDA backend's device: "name, sm_XY, N SMs" ("none: <why>" without one).
std::string mppi_cuda_device_name();

}  // namespace r2r
