// The settings schema: one table per section ([controller], [cost], [mppi], [lmpc], [lmpc_l1],
// [pi], [quality], [estimator], [effects.*]). The readers, the `r2r run` flags and the key tables
// of docs/ come from these tables (schema.hpp, schema.cpp); defaults are read from the structs.
#include <string>

#include "settings/cost_config.hpp"
#include "r2r/error.hpp"
#include "r2r/io/limits.hpp"
#include "r2r/io/settings_keys.hpp"
#include "r2r/prediction.hpp"
#include "settings/schema.hpp"

namespace r2r::io {

namespace {
template <class S>
Choice<S> choice(std::string (*get)(const S&), void (*set)(S&, const std::string&), std::string_view options,
                 std::string_view deprecated = {}) {
  return Choice<S>{get, set, options, deprecated};
}

constexpr std::string_view kLimitsDoc = "torque limit (absolute torque); overrides [controller]'s for this controller";
constexpr std::string_view kLimitsOffDoc = "false: no torque limits for this controller";
constexpr std::string_view kHorizonDoc =
    "control moves = predicted steps after the measured state (the same meaning for every controller)";
}  // namespace

const std::vector<Key<SharedSettings>>& shared_keys() {
  using S = SharedSettings;
  static const std::vector<Key<S>> k = {
      {.key = "u_min", .field = R2R_FIELD(S, u_min), .unit = "N m",
       .doc = "lower torque limit of every controller (MPPI, LMPC, LMPC-L1, PI, NMPC) unless its section sets one"},
      {.key = "u_max", .field = R2R_FIELD(S, u_max), .unit = "N m", .doc = "upper torque limit of every controller; u_min < u_max"},
      {.key = "torque_limits", .field = R2R_FIELD(S, torque_limits), .doc = "false: no torque limits unless a section sets them"},
      {.key = "model_substeps", .field = R2R_FIELD(S, model_substeps), .min = 0, .max = kMaxModelSubsteps,
       .doc = "explicit-Euler sub-steps per period of every model-based controller's prediction model (MPPI "
              "rollouts, LMPC, NMPC, Kalman filter); 0 = auto, from the line's fastest mode (docs/model.md)",
       .flag = kFlag, .default_text = "0 (auto)"},
  };
  return k;
}

const std::vector<Key<CostSettings>>& cost_keys() {
  using S = CostSettings;
  static const std::vector<Key<S>> k = {
      {.key = "tension_max", .field = R2R_FIELD(S, tension_max), .rule = Rule::kPositive, .unit = "N",
       .doc = "Bryson scale of tension errors: Q_T = tension_weight / tension_max^2"},
      {.key = "tension_weight", .field = R2R_FIELD(S, tension_weight), .rule = Rule::kNonNegative, .doc = "Bryson weight of tension errors"},
      {.key = "velocity_max", .field = R2R_FIELD(S, velocity_max), .rule = Rule::kPositive, .unit = "m/s",
       .doc = "Bryson scale of speed errors: Q_v = velocity_weight / velocity_max^2"},
      {.key = "velocity_weight", .field = R2R_FIELD(S, velocity_weight), .rule = Rule::kNonNegative, .doc = "Bryson weight of speed errors"},
      {.key = "q_tension", .field = R2R_FIELD(S, q_tension), .rule = Rule::kPositive, .unit = "N^-2",
       .doc = "Q of the tensions given directly (replaces Bryson's); every controller's", .default_text = "Bryson (333.3)"},
      {.key = "q_velocity", .field = R2R_FIELD(S, q_velocity), .rule = Rule::kPositive, .unit = "s^2/m^2",
       .doc = "Q of the roller speeds given directly (replaces Bryson's); every controller's", .default_text = "Bryson (10^4)"},
      {.key = "l1", .field = R2R_FIELD(S, l1), .doc = "MPPI adds the L1 tension term (cost 14.B); `r2r run --cost quadratic|quadratic+l1` overrides",
       .flag = {.on = true, .name = "cost", .words = "quadratic=false|quadratic+l1=true",
                .doc = "MPPI cost: \"quadratic\" (14.A) or \"quadratic+l1\" (14.B)"}},
      {.key = "q_l1", .rule = Rule::kPositive, .unit = "N^-1",
       .doc = "q_L1, the L1 tension weight of MPPI (with l1) and of lmpc-l1", .default_text = "q_l1_factor * Q_11",
       .rule_text = "number > 0"},
      {.key = "q_l1_factor", .field = R2R_FIELD(S, q_l1_factor), .rule = Rule::kPositive,
       .doc = "q_L1 = q_l1_factor * Q_11 unless q_l1 is given (the paper's 100)"},
      {.key = "band", .unit = "N", .doc = "adds the TensionBand term sum_i max(0, |T_i - T_ref,i| - band) (MPPI)",
       .default_text = "none", .rule_text = "number >= 0"},
      {.key = "band_weight", .field = R2R_FIELD(S, band_weight), .rule = Rule::kNonNegative, .doc = "weight of the band term"},
      {.key = "band_count", .field = R2R_FIELD(S, band_count), .doc = "the band term counts the spans outside the band instead"},
      {.key = "t_min", .unit = "N", .doc = "adds the TensionLimits term (spans below t_min or above t_max) (MPPI)",
       .default_text = "0", .rule_text = "number < t_max"},
      {.key = "t_max", .unit = "N", .doc = "upper tension limit of that term", .default_text = "min E A", .rule_text = "number > t_min"},
      {.key = "limits_weight", .field = R2R_FIELD(S, limits_weight), .rule = Rule::kNonNegative, .doc = "weight of the limits term"},
      {.key = "terminal_weight", .field = R2R_FIELD(S, terminal_weight), .rule = Rule::kNonNegative,
       .doc = "MPPI: phi = terminal_weight * q(x_H)"},
  };
  return k;
}

const std::vector<Key<MppiSettings>>& mppi_keys() {
  using S = MppiSettings;
  static const std::vector<Key<S>> k = {
      {.key = "samples", .field = R2R_FIELD(S, samples), .min = 1, .max = limits::kMaxSamples, .doc = "K rollouts",
       .flag = kFlag},
      {.key = "horizon", .field = R2R_FIELD(S, horizon), .min = LmpcSettings::kMinHorizon, .max = limits::kMaxHorizon, .unit = "steps",
       .doc = kHorizonDoc, .flag = kFlag},
      {.key = "lambda", .field = R2R_FIELD(S, lambda), .rule = Rule::kPositive, .doc = "temperature; also scales R (eq. 8)",
       .flag = kFlag},
      {.key = "nu", .field = R2R_FIELD(S, nu), .rule = Rule::kPositive, .doc = "exploration variance scale (eq. 10)", .flag = kFlag},
      {.key = "iterations", .field = R2R_FIELD(S, iterations), .min = 1, .max = limits::kMaxIterations,
       .doc = "MPPI iterations per control step (new noise per iteration)", .flag = kFlag},
      {.key = "seed", .field = R2R_FIELD(S, seed), .min = 0, .max = limits::kMaxSeed,
       .doc = "Philox key of the sampling; absent: derived from the run seed (`--seed`)"},
      {.key = "threads", .field = R2R_FIELD(S, threads), .min = 1, .max = MppiSettings::kMaxThreads,
       .doc = "worker threads (results do not depend on it)", .flag = kFlag},
      {.key = "normals",
       .field = choice<S>([](const S& s) -> std::string { return to_string(s.normals); },
                          [](S& s, const std::string& v) { s.normals = v == "icdf16" ? NormalTransform::kIcdf16 : NormalTransform::kBoxMuller; },
                          "box_muller|icdf16"),
       .doc = "normals from the Philox words: Box-Muller, or the cheaper 16-bit inverse CDF (docs/mppi.md, Noise)",
       .flag = kFlag},
      {.key = "backend",
       .field = choice<S>([](const S& s) -> std::string { return to_string(s.backend); },
                          [](S& s, const std::string& v) { s.backend = v == "cuda" ? MppiBackend::kCuda : MppiBackend::kCpu; },
                          "cpu|cuda"),
       .doc = "where the step runs: the CPU, or a CUDA device (builds with R2R_CUDA; built-in cost terms; docs/mppi.md, CUDA backend)",
       .flag = kFlag},
      {.key = "isa",
       .field = choice<S>([](const S& s) -> std::string { return to_string(s.isa); },
                          [](S& s, const std::string& v) {
                            s.isa = v == "avx512" ? MppiIsa::kAvx512 : v == "portable" ? MppiIsa::kPortable : MppiIsa::kAuto;
                          },
                          "auto|avx512|portable"),
       .doc = "CPU ISA path of backend = cpu: auto (avx512 where built and the CPU has AVX-512F/DQ, else portable), "
              "avx512 or portable (the same algorithm and noise; results agree to float rounding; docs/mppi.md, Backend)"},
      {.key = "cost_integration",
       .field = choice<S>([](const S& s) -> std::string { return to_string(s.cost_integration); },
                          [](S& s, const std::string& v) { s.cost_integration = v == "dt" ? CostIntegration::kDt : CostIntegration::kLiteral; },
                          "dt|literal"),
       .doc = "\"dt\": S = phi dt + sum q~ dt; \"literal\": eq. (12) as printed"},
      {.key = "control_cost",
       .field = choice<S>([](const S& s) -> std::string { return to_string(s.control_cost); },
                          [](S& s, const std::string& v) {
                            s.control_cost = v == "deviation" ? ControlCostReference::kDeviation : ControlCostReference::kAbsolute;
                          },
                          "deviation|absolute"),
       .doc = "control cost on u - u_eq (\"deviation\") or on the absolute torque"},
      {.key = "fill",
       .field = choice<S>([](const S& s) -> std::string { return to_string(s.fill); },
                          [](S& s, const std::string& v) {
                            s.fill = v == "repeat_last" ? FillRule::kRepeatLast : v == "equilibrium" ? FillRule::kEquilibrium : FillRule::kZero;
                          },
                          "repeat_last|equilibrium|zero", "repeat>repeat_last"),
       .doc = "last control after the shift"},
      {.key = "u_min", .unit = "N m", .doc = kLimitsDoc, .default_text = "[controller]'s (-50)", .rule_text = "number or N numbers"},
      {.key = "u_max", .unit = "N m", .doc = kLimitsDoc, .default_text = "[controller]'s (50)", .rule_text = "number or N numbers, > u_min"},
      {.key = "torque_limits", .doc = kLimitsOffDoc, .default_text = "true", .rule_text = "true or false"},
      {.key = "target_ess", .field = R2R_FIELD(S, target_ess), .rule = Rule::kNonNegative,
       .doc = "> 0: temperature per step for this effective sample size (0 = off)", .flag = kFlag},
      {.key = "exploration_std", .field = R2R_FIELD(S, exploration_std), .rule = Rule::kPositive, .unit = "N m",
       .doc = "std of the applied perturbation per step, replacing sqrt(nu) D / sqrt(dt)"},
      {.key = "r_follows_temperature", .field = R2R_FIELD(S, r_follows_temperature),
       .doc = "R of the path cost follows the ESS temperature (eq. 8; needs target_ess)", .flag = kFlag},
      {.key = "collapse_ess", .field = R2R_FIELD(S, collapse_ess), .rule = Rule::kPositive,
       .doc = "a step with ESS below this (>= 1) is a low-ESS step"},
      {.key = "collapse_steps", .field = R2R_FIELD(S, collapse_steps), .min = 1,
       .doc = "consecutive low-ESS steps after which the weights count as collapsed"},
      {.key = "on_collapse",
       .field = choice<S>([](const S& s) -> std::string { return to_string(s.on_collapse); },
                          [](S& s, const std::string& v) {
                            s.on_collapse = v == "none" ? CollapseRemedy::kNone : CollapseRemedy::kEssTemperature;
                          },
                          "none|ess_temperature"),
       .doc = "remedy while collapsed", .flag = kFlag},
      {.key = "collapse_target_ess", .field = R2R_FIELD(S, collapse_target_ess), .rule = Rule::kPositive,
       .doc = "ESS target of the ess_temperature remedy (<= samples)"},
      // The line's parameter uncertainty in the rollouts (docs/mppi.md, "Sampling the parameter uncertainty").
      {.key = "uncertainty_ea", .field = R2R_FIELD(S, uncertainty_ea), .rule = Rule::kNonNegative,
       .doc = "relative spread of E A per span in the rollouts (normal: std, uniform: half-width; 0 = none); any > 0 turns the uncertainty sampling on",
       .default_text = "none", .rule_text = "number or N numbers in [0, 1/3) (normal) or [0, 1) (uniform)"},
      {.key = "uncertainty_f", .field = R2R_FIELD(S, uncertainty_f), .rule = Rule::kNonNegative,
       .doc = "relative spread of the friction f per roller in the rollouts", .default_text = "none",
       .rule_text = "number or N numbers in [0, 1/3) (normal) or [0, 1) (uniform)"},
      {.key = "uncertainty_j", .field = R2R_FIELD(S, uncertainty_j), .rule = Rule::kNonNegative,
       .doc = "relative spread of the inertia J per roller in the rollouts", .default_text = "none",
       .rule_text = "number or N numbers in [0, 1/3) (normal) or [0, 1) (uniform)"},
      {.key = "uncertainty_distribution",
       .field = choice<S>([](const S& s) -> std::string { return to_string(s.uncertainty_distribution); },
                          [](S& s, const std::string& v) {
                            s.uncertainty_distribution = v == "uniform" ? UncertaintyDistribution::kUniform : UncertaintyDistribution::kNormal;
                          },
                          "normal|uniform"),
       .doc = "the parameter factors: 1 + sigma z, z normal truncated at +-3, or 1 + h u, u uniform on [-1, 1]"},
      {.key = "parameter_samples", .field = R2R_FIELD(S, parameter_samples), .min = 1, .max = MppiSettings::kMaxParameterSamples,
       .doc = "M parameter sets per step, each perturbation rolled out under all M (M x the rollout cost); > 1 needs an uncertainty_* > 0"},
      {.key = "risk",
       .field = choice<S>([](const S& s) -> std::string { return to_string(s.risk); },
                          [](S& s, const std::string& v) { s.risk = v == "cvar" ? UncertaintyRisk::kCvar : UncertaintyRisk::kMean; },
                          "mean|cvar"),
       .doc = "a perturbation's path cost over the M sets: their mean, or CVaR (mean of the worst ceil((1 - cvar_alpha) M))"},
      {.key = "cvar_alpha", .field = R2R_FIELD(S, cvar_alpha), .rule = Rule::kPositive,
       .doc = "CVaR level of risk = \"cvar\"", .rule_text = "number in (0, 1)"},
  };
  return k;
}

namespace {
std::vector<Key<LmpcSettings>> lmpc_table(bool l1) {
  using S = LmpcSettings;
  std::vector<Key<S>> k = {
      {.key = "horizon", .field = R2R_FIELD(S, horizon), .min = LmpcSettings::kMinHorizon, .max = limits::kMaxHorizon, .unit = "steps",
       .doc = kHorizonDoc, .flag = kFlag},
      {.key = "q_tension", .rule = Rule::kPositive, .unit = "N^-2", .doc = "this controller's Q of the tensions (overrides [cost]'s)",
       .default_text = "[cost]'s", .rule_text = "number or N numbers, > 0"},
      {.key = "q_velocity", .rule = Rule::kPositive, .unit = "s^2/m^2", .doc = "this controller's Q of the speeds (overrides [cost]'s)",
       .old_key = "q_speed", .default_text = "[cost]'s", .rule_text = "number or N numbers, > 0"},
      {.key = "terminal_weight", .field = R2R_FIELD(S, terminal_weight), .rule = Rule::kPositive,
       .doc = "w_H: weight of x_H (and of the L1 term at H)"},
      {.key = "du_max", .field = R2R_FIELD(S, du_max), .rule = Rule::kPositive, .unit = "N m",
       .doc = "Bryson's rule R_ii = r_scale r_weight / du_max^2", .default_text = "b J / R (= 0.2375)"},
      {.key = "r_weight", .field = R2R_FIELD(S, r_weight), .rule = Rule::kPositive, .doc = "Bryson weight of R"},
      {.key = "r_scale", .field = R2R_FIELD(S, r_scale), .rule = Rule::kPositive,
       .doc = "calibration multiplier of R (1: the paper tables' lmpc_same_q; their lmpc row scales it to MPPI's amplitude)",
       .flag = kFlag},
      {.key = "u_min", .unit = "N m", .doc = kLimitsDoc, .default_text = "[controller]'s (-50)", .rule_text = "number or N numbers"},
      {.key = "u_max", .unit = "N m", .doc = kLimitsDoc, .default_text = "[controller]'s (50)", .rule_text = "number or N numbers, > u_min"},
      {.key = "torque_limits", .doc = kLimitsOffDoc, .default_text = "true", .rule_text = "true or false"},
      {.key = "warm_start", .field = R2R_FIELD(S, warm_start), .doc = "hot-start the QP from the previous (shifted) solution"},
      {.key = "solver",
       .field = choice<S>([](const S& s) -> std::string { return to_string(s.solver); },
                          [](S& s, const std::string& v) {
                            s.solver = v == "dense" ? LmpcSolver::kDense : v == "sparse" ? LmpcSolver::kSparse : LmpcSolver::kAuto;
                          },
                          "auto|dense|sparse"),
       .doc = "QP path; auto: sparse for lmpc-l1 from N = 12, for lmpc from N = 100, with one prediction step per period"},
      {.key = "sparse_qp_max_iter", .field = R2R_FIELD(S, sparse_qp.max_iter), .min = 1, .max = limits::kMaxQpIterations,
       .doc = "interior-point iteration cap of the sparse path"},
      {.key = "time_limit_s", .field = R2R_FIELD(S, time_limit_s), .rule = Rule::kNonNegative, .unit = "s",
       .doc = "wall-time cap per QP solve, 0 = off (deployment only: breaks reproducibility)"},
      {.key = "qp_max_iter", .field = R2R_FIELD(S, qp.max_iter), .min = 1, .max = limits::kMaxQpIterations,
       .doc = "dense QP iteration cap"},
      {.key = "qp_feasibility_tol", .field = R2R_FIELD(S, qp.feasibility_tol), .rule = Rule::kPositive,
       .doc = "dense QP constraint tolerance (relative)"},
  };
  if (l1) {
    k.push_back({.key = "q_l1", .field = R2R_FIELD(S, q_l1), .rule = Rule::kPositive, .unit = "N^-1",
                 .doc = "this controller's q_L1 (overrides [cost]'s)", .default_text = "[cost]'s"});
    k.push_back({.key = "l1_regularization", .field = R2R_FIELD(S, l1_regularization), .rule = Rule::kPositive,
                 .doc = "slack Hessian eps relative to min Q_T (< 1)"});
  }
  return k;
}
}  // namespace

const std::vector<Key<LmpcSettings>>& lmpc_keys() {
  static const std::vector<Key<LmpcSettings>> k = lmpc_table(false);
  return k;
}
const std::vector<Key<LmpcSettings>>& lmpc_l1_keys() {
  static const std::vector<Key<LmpcSettings>> k = lmpc_table(true);
  return k;
}

const std::vector<Key<PiSettings>>& pi_keys() {
  using S = PiSettings;
  static const std::vector<Key<S>> k = {
      {.key = "kp", .field = R2R_FIELD(S, kp), .rule = Rule::kNonNegative, .unit = "N m/N", .doc = "proportional tension gain"},
      {.key = "ki", .field = R2R_FIELD(S, ki), .rule = Rule::kNonNegative, .unit = "N m/(N s)", .doc = "integral tension gain"},
      {.key = "kv", .field = R2R_FIELD(S, kv), .rule = Rule::kNonNegative, .unit = "N m s/m", .doc = "speed-loop gain (0: pure tension PI)"},
      {.key = "u_min", .unit = "N m", .doc = kLimitsDoc, .default_text = "[controller]'s (-50)", .rule_text = "number or N numbers"},
      {.key = "u_max", .unit = "N m", .doc = kLimitsDoc, .default_text = "[controller]'s (50)", .rule_text = "number or N numbers, > u_min"},
      {.key = "torque_limits", .doc = kLimitsOffDoc, .default_text = "true", .rule_text = "true or false"},
      {.key = "anti_windup",
       .field = choice<S>([](const S& s) -> std::string { return to_string(s.anti_windup); },
                          [](S& s, const std::string& v) {
                            s.anti_windup = v == "clamping" ? AntiWindup::kClamping : AntiWindup::kBackCalculation;
                          },
                          "clamping|back_calculation", "back-calculation>back_calculation"),
       .doc = "anti-windup rule"},
      {.key = "tracking_time", .field = R2R_FIELD(S, tracking_time), .rule = Rule::kNonNegative, .unit = "s",
       .doc = "back-calculation T_t; 0 = kp / ki of each loop"},
      {.key = "feed_forward", .field = R2R_FIELD(S, feed_forward), .doc = "add the reference's equilibrium torque"},
  };
  return k;
}

const std::vector<Key<QualitySettings>>& quality_keys() {
  using S = QualitySettings;
  static const std::vector<Key<S>> k = {
      {.key = "criterion",
       .field = choice<S>([](const S& s) -> std::string { return to_string(s.criterion); },
                          [](S& s, const std::string& v) {
                            s.criterion = v == "band" ? Criterion::kBand : v == "limits" ? Criterion::kLimits
                                          : v == "max"                  ? Criterion::kMax
                                                                        : Criterion::kL1;
                          },
                          "l1|band|limits|max"),
       .doc = "the criterion the scenario is judged by (tables; docs/where-mppi-wins.md)"},
      {.key = "band", .field = R2R_FIELD(S, band.width), .rule = Rule::kNonNegative, .unit = "N or %",
       .doc = "half-width of the tolerance band per span (convergence time, time outside, band criterion); flag --band",
       .default_text = "0.5", .rule_text = "number or N numbers, >= 0 (<= 100 with band_unit = \"%\")"},
      {.key = "band_unit",
       .field = choice<S>([](const S& s) -> std::string { return s.band.percent ? "%" : "N"; },
                          [](S& s, const std::string& v) { s.band.percent = v == "%"; }, "N|%"),
       .doc = "band in newtons, or in % of each span's set-point at each instant"},
      {.key = "t_min", .field = R2R_FIELD(S, t_min), .unit = "N", .doc = "wrinkle/slack threshold"},
      {.key = "t_max", .unit = "N", .doc = "tear threshold", .default_text = "none", .rule_text = "number > t_min"},
      {.key = "p", .field = R2R_FIELD(S, p), .min = QualitySettings::kMinP, .max = QualitySettings::kMaxP, .doc = "exponent of the max surrogate"},
      {.key = "scale", .field = R2R_FIELD(S, scale), .rule = Rule::kPositive, .unit = "N", .doc = "deviation scale of the max surrogate"},
      {.key = "weight", .field = R2R_FIELD(S, weight), .rule = Rule::kNonNegative,
       .doc = "MPPI weight of the criterion's cost term (0: not added)"},
      {.key = "lmpc_dead_zone", .field = R2R_FIELD(S, lmpc_dead_zone),
       .doc = "band criterion: lmpc-l1 gets the dead-zone L1 (measured worse; off)"},
      {.key = "lmpc_exact", .field = R2R_FIELD(S, lmpc_exact),
       .doc = "limits/max criterion: the LMPCs get its exact form (exact-penalty slacks / epigraph; dense path)",
       .rule_text = "true needs criterion = \"limits\" or \"max\""},
  };
  return k;
}

const std::vector<Key<EstimatorSettings>>& estimator_keys() {
  using S = EstimatorSettings;
  static const std::vector<Key<S>> k = {
      {.key = "tension_sigma", .field = R2R_FIELD(S, tension_sigma), .rule = Rule::kPositive, .unit = "N",
       .doc = "load-cell noise sigma the filter assumes", .default_text = "[effects.measurement]'s, else 0.05"},
      {.key = "speed_sigma", .field = R2R_FIELD(S, speed_sigma), .rule = Rule::kPositive, .unit = "m/s",
       .doc = "speed-measurement noise sigma", .default_text = "encoder quantum / sqrt(12), at least 1e-4"},
      {.key = "tension_process_sigma", .field = R2R_FIELD(S, tension_process_sigma), .rule = Rule::kNonNegative, .unit = "N",
       .doc = "per-step model error of the tension equations"},
      {.key = "speed_process_scale", .field = R2R_FIELD(S, speed_process_scale), .rule = Rule::kNonNegative,
       .doc = "times b_i sqrt(dt): the velocity noise of eq. (2) per step"},
      {.key = "disturbance_sigma", .field = R2R_FIELD(S, disturbance_sigma), .rule = Rule::kPositive, .unit = "N m",
       .doc = "per-step random walk of the input disturbance d_u"},
      {.key = "offset_sigma", .field = R2R_FIELD(S, offset_sigma), .rule = Rule::kPositive, .unit = "m/s",
       .doc = "per-step random walk of the output offset d_y"},
      {.key = "output_offset", .field = R2R_FIELD(S, output_offset), .doc = "estimate d_y (offset-free tensions)"},
  };
  return k;
}

constexpr std::string_view kEnabledDoc = "false: the section is given but the effect is off";

const std::vector<Key<SlackSettings>>& slack_keys() {
  using S = SlackSettings;
  static const std::vector<Key<S>> k = {
      {.key = "enabled", .field = R2R_FIELD(S, enabled), .doc = kEnabledDoc, .default_text = "true"},
  };
  return k;
}

const std::vector<Key<DriveSettings>>& drive_keys() {
  using S = DriveSettings;
  static const std::vector<Key<S>> k = {
      {.key = "rate_limit", .field = R2R_FIELD(S, rate_limit), .rule = Rule::kNonNegative, .unit = "N m/s",
       .doc = "max abs(du/dt) of the applied torque, 0 = none", .default_text = "0"},
      {.key = "lag", .field = R2R_FIELD(S, lag), .rule = Rule::kNonNegative, .unit = "s",
       .doc = "time constant of the current loop, 0 = none", .default_text = "0", .rule_text = "number or N numbers, 0 .. 10"},
      {.key = "delay", .field = R2R_FIELD(S, delay), .doc = "the command of period k acts in period k+1"},
  };
  return k;
}

const std::vector<Key<MeasurementSettings>>& measurement_keys() {
  using S = MeasurementSettings;
  static const std::vector<Key<S>> k = {
      {.key = "tension_sigma", .field = R2R_FIELD(S, tension_sigma), .rule = Rule::kNonNegative, .unit = "N",
       .doc = "load-cell noise sigma per span, 0 = exact", .default_text = "0"},
      {.key = "encoder_counts", .field = R2R_FIELD(S, encoder_counts), .rule = Rule::kNonNegative,
       .doc = "encoder counts per revolution per roller, 0 = exact speed", .default_text = "0",
       .rule_text = "number or N numbers, 0 or 16 .. 4294967296 (2^32)"},
  };
  return k;
}

const std::vector<Key<RewindSettings>>& rewind_keys() {
  using S = RewindSettings;
  static const std::vector<Key<S>> k = {
      {.key = "enabled", .field = R2R_FIELD(S, enabled), .doc = kEnabledDoc, .default_text = "true"},
      {.key = "thickness", .field = R2R_FIELD(S, thickness), .rule = Rule::kPositive, .unit = "m", .doc = "web thickness h"},
      {.key = "density", .field = R2R_FIELD(S, density), .rule = Rule::kPositive, .unit = "kg/m^3", .doc = "web density rho"},
      {.key = "width", .field = R2R_FIELD(S, width), .rule = Rule::kPositive, .unit = "m", .doc = "web width w"},
      {.key = "core_radius", .field = R2R_FIELD(S, core_radius), .rule = Rule::kPositive, .unit = "m", .doc = "R_core"},
      {.key = "core_inertia", .field = R2R_FIELD(S, core_inertia), .rule = Rule::kPositive, .unit = "kg m^2",
       .doc = "J_core: inertia of core, shaft and motor"},
      {.key = "radius", .unit = "m", .doc = "R(0), the wound radius at the start", .default_text = "core_radius",
       .rule_text = "number in [core_radius, 10]"},
  };
  return k;
}

const std::vector<Key<BacklashSettings>>& backlash_keys() {
  using S = BacklashSettings;
  static const std::vector<Key<S>> k = {
      {.key = "rollers", .doc = "1-based rollers with backlash (not the rewind roll)", .default_text = "required",
       .rule_text = "array of distinct integers 1..N"},
      {.key = "gap", .field = R2R_FIELD(S, gap), .rule = Rule::kNonNegative, .unit = "rad", .doc = "alpha: half-width of the dead band"},
      {.key = "stiffness", .field = R2R_FIELD(S, stiffness), .rule = Rule::kPositive, .unit = "N m/rad", .doc = "shaft stiffness k"},
      {.key = "damping", .field = R2R_FIELD(S, damping), .rule = Rule::kNonNegative, .unit = "N m s/rad", .doc = "shaft damping c"},
      {.key = "motor_fraction", .field = R2R_FIELD(S, motor_fraction), .rule = Rule::kPositive, .doc = "J_m / J_i",
       .rule_text = "number in (0, 1)"},
      {.key = "motor_encoder", .field = R2R_FIELD(S, motor_encoder),
       .doc = "a motor-side encoder on each backlash roller (quantised with the roller's encoder_counts); the observer integrates the twist from it"},
  };
  return k;
}

// ---- [layout.*]: the line layouts (docs/model.md "Line layouts", include/r2r/line_layout.hpp) ----

const std::vector<Key<DancerSettings>>& dancer_keys() {
  using S = DancerSettings;
  static const std::vector<Key<S>> k = {
      {.key = "span", .field = R2R_FIELD(S, span), .min = 1, .max = limits::kMaxSpans,
       .doc = "1-based span whose length follows the dancer arm (L_s + 2x)", .default_text = "required",
       .rule_text = "integer 1..N"},
      {.key = "mass", .field = R2R_FIELD(S, mass), .rule = Rule::kPositive, .unit = "kg",
       .doc = "m: effective mass of dancer roll and arm (m x'' = F - 2 T_s - c x' - k x)"},
      {.key = "damping", .field = R2R_FIELD(S, damping), .rule = Rule::kNonNegative, .unit = "N s/m", .doc = "c: arm damping"},
      {.key = "stiffness", .field = R2R_FIELD(S, stiffness), .rule = Rule::kNonNegative, .unit = "N/m",
       .doc = "k: arm spring, 0 = constant-force (air-cylinder) load"},
      {.key = "load", .rule = Rule::kPositive, .unit = "N", .doc = "F: load force on the arm (steady state 2 T_s = F - k x)",
       .default_text = "2 x the span's reference tension at t = 0", .rule_text = "number > 0"},
      {.key = "travel", .field = R2R_FIELD(S, travel), .rule = Rule::kPositive, .unit = "m",
       .doc = "end stops at x = +-travel (inelastic)", .rule_text = "number > 0, < L_s / 4"},
      {.key = "position", .field = R2R_FIELD(S, position), .unit = "m", .doc = "x(0): arm position at the start (> 0 lengthens the span)",
       .rule_text = "number, abs <= travel"},
  };
  return k;
}

const std::vector<Key<UnwindSettings>>& unwind_keys() {
  using S = UnwindSettings;
  static const std::vector<Key<S>> k = {
      {.key = "enabled", .field = R2R_FIELD(S, enabled), .doc = kEnabledDoc, .default_text = "true"},
      {.key = "radius", .unit = "m", .doc = "R_0(0): the roll's radius at the start (it shrinks as the web pays out)",
       .default_text = "0.2", .rule_text = "number in [core_radius, 10]"},
      {.key = "core_radius", .field = R2R_FIELD(S, core_radius), .rule = Rule::kPositive, .unit = "m", .doc = "R_core"},
      {.key = "core_inertia", .field = R2R_FIELD(S, core_inertia), .rule = Rule::kPositive, .unit = "kg m^2",
       .doc = "J_core: inertia of core, shaft and motor"},
      {.key = "thickness", .field = R2R_FIELD(S, thickness), .rule = Rule::kPositive, .unit = "m", .doc = "web thickness h"},
      {.key = "density", .field = R2R_FIELD(S, density), .rule = Rule::kPositive, .unit = "kg/m^3", .doc = "web density rho"},
      {.key = "width", .field = R2R_FIELD(S, width), .rule = Rule::kPositive, .unit = "m", .doc = "web width w"},
      {.key = "friction", .field = R2R_FIELD(S, friction), .rule = Rule::kNonNegative, .unit = "N m s/rad",
       .doc = "f_0: viscous friction of the unwind (the paper's form, f v_0 in the speed equation)"},
      {.key = "bandwidth", .field = R2R_FIELD(S, bandwidth), .rule = Rule::kPositive, .unit = "rad/s",
       .doc = "w_c of the unwind's tension loop on span 1 (at least the roll's own w_n; docs/model.md, Tension loop)"},
      {.key = "damping_ratio", .field = R2R_FIELD(S, damping_ratio), .rule = Rule::kPositive,
       .doc = "zeta of the unwind's tension loop"},
      {.key = "integral_time", .field = R2R_FIELD(S, integral_time), .rule = Rule::kPositive, .unit = "s",
       .doc = "T_i of the tension loop's integral"},
      {.key = "torque_max", .field = R2R_FIELD(S, torque_max), .rule = Rule::kPositive, .unit = "N m",
       .doc = "limit of the unwind torque abs(u_0)"},
  };
  return k;
}

const std::vector<Key<RewindLoopSettings>>& rewind_loop_keys() {
  using S = RewindLoopSettings;
  static const std::vector<Key<S>> k = {
      {.key = "enabled", .field = R2R_FIELD(S, enabled), .doc = kEnabledDoc, .default_text = "true"},
      {.key = "bandwidth", .field = R2R_FIELD(S, bandwidth), .rule = Rule::kPositive, .unit = "rad/s",
       .doc = "w_c of roller N's own tension loop on span N (the controllers' u_N is not applied)"},
      {.key = "damping_ratio", .field = R2R_FIELD(S, damping_ratio), .rule = Rule::kPositive,
       .doc = "zeta of the rewind's tension loop"},
      {.key = "integral_time", .field = R2R_FIELD(S, integral_time), .rule = Rule::kPositive, .unit = "s",
       .doc = "T_i of the tension loop's integral"},
      {.key = "torque_max", .field = R2R_FIELD(S, torque_max), .rule = Rule::kPositive, .unit = "N m",
       .doc = "limit of the rewind torque abs(u_N)"},
  };
  return k;
}

const std::vector<Key<LeadRollSettings>>& lead_keys() {
  using S = LeadRollSettings;
  static const std::vector<Key<S>> k = {
      {.key = "roller", .field = R2R_FIELD(S, roller), .min = 1, .max = limits::kMaxSpans,
       .doc = "1-based roller in speed mode (the controllers' command for it is not applied)", .default_text = "required",
       .rule_text = "integer 1..N"},
      {.key = "bandwidth", .field = R2R_FIELD(S, bandwidth), .rule = Rule::kPositive, .unit = "rad/s",
       .doc = "w_s of the PI speed loop: kp = J w_s / R, ki = kp w_s / 4"},
      {.key = "torque_max", .field = R2R_FIELD(S, torque_max), .rule = Rule::kPositive, .unit = "N m",
       .doc = "limit of the lead roll's torque abs(u_j)"},
  };
  return k;
}

}  // namespace r2r::io
