#pragma once
// Linear MPC baselines (paper section 5; docs/baselines.md): "lmpc" (quadratic cost 14.A) and
// "lmpc-l1" (cost 14.B with the L1 tension term represented exactly by slack variables).
//
// At each step the discrete model of eqs. (3)-(5) is linearised about the equilibrium of the
// current reference point (x_e, u_e, v0_e) = reference[0] (A = dx+/dx, B = dx+/du from
// LineModel::jacobians, e = dx+/dv0), re-linearised when that reference changes. Prediction over
// H steps, x_0 = measured state:
//   x_{k+1} - x_e = A (x_k - x_e) + B (u_k - u_e) + e (v0_k - v0_e) + c,   k = 0..H-1
// (c = x_e's one-step drift, zero at an exact equilibrium), with u_k = u_eq[k] + du_k where
// u_eq[k] is reference[k]'s equilibrium torque. Decision variables du_0..du_{H-1} (N H of them).
// Cost (the same state cost as MPPI's eq. 14.A and the same control-cost form 1/2 du'R du as
// eq. 7 on the deviation from the equilibrium torque):
//   J = sum_{k=1}^{H-1} ||x_k - x_ref,k||_Q + w_H ||x_H - x_ref,H||_Q + sum_{k=0}^{H-1} 1/2 du_k' R du_k
//       [+ q_L1 sum_{k=1}^{H} w_k sum_i |T_i,k - T_ref,i,k|   (lmpc-l1; w_k = 1, w_H = terminal_weight)]
// with ||z||_Q = z'Qz (paper's notation), x_ref,k = reference[k], subject to
//   u_min - u_eq[k] <= du_k <= u_max - u_eq[k].
// The condensed QP is solved by r2r::qp::DenseQpSolver (warm-started with the previous active
// set, shifted by one step). horizon() = H + 1 reference points.
#include <Eigen/Dense>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "r2r/controller.hpp"
#include "r2r/line.hpp"
#include "r2r/line_effects.hpp"
#include "r2r/qp.hpp"
#include "r2r/sparse_qp.hpp"
#include "r2r/simulation.hpp"

namespace r2r {

namespace detail {
class SparseLmpcQp;
}
class EffectsObserver;

/// Which QP path solves the horizon problem (docs/baselines.md): the condensed dense QP
/// (qp::DenseQpSolver, an active-set method), the sparse line-major QP (qp::SparseQpSolver, an
/// interior-point method with a banded step), or the faster one for the line's size.
enum class LmpcSolver { kAuto, kDense, kSparse };
const char* to_string(LmpcSolver s);

/// What the controller applied when the optimiser stopped at its iteration or time cap.
enum class LmpcFallback {
  kNone,         ///< the optimiser converged (or failed: then the safe control of kSolverFailed)
  kIterate,      ///< its last iterate, projected onto the torque limits (lower plan cost)
  kShiftedPlan,  ///< the previous plan shifted by one step (lower plan cost than the iterate)
};
const char* to_string(LmpcFallback f);

enum class LmpcVariant {
  kQuadratic,  ///< "lmpc": cost 14.A
  kL1,         ///< "lmpc-l1": cost 14.B, exact L1 via slacks -s <= e <= s, cost q_L1 sum s
};

struct LmpcSettings {
  /// The horizon's lower limit, shared by validate() and the key tables of [lmpc], [lmpc_l1] and
  /// [mppi] (a file's horizon, every controller's: >= 2 control moves).
  static constexpr int kMinHorizon = 2;

  LmpcVariant variant = LmpcVariant::kQuadratic;
  int horizon = 9;  ///< H: control moves and predicted steps (>= kMinHorizon); the paper's 9
  /// Diagonal of Q (2N entries: tensions [1/N^2], then speeds [s^2/m^2]); empty = default_q(N).
  std::vector<double> q;
  double terminal_weight = 1.0;  ///< w_H: Q (and the L1 weight) at x_H is w_H times the stage one
  /// Bryson's rule for R: R_ii = r_scale * r_weight / du_max_i^2. du_max [N m]: 1 entry (all
  /// rollers) or N; empty = D_ii = b_i J_i / R_i (the torque-equivalent noise of eq. 9), which makes
  /// R = G_c^2 / B_c^2, i.e. MPPI's R of eq. (8) with lambda = 1.
  std::vector<double> du_max;
  double r_weight = 1.0;
  double r_scale = 1.0;  ///< the paper's calibration multiplier (calibrate_r_scale)
  /// Torque limits [N m] (absolute torque): empty = none, 1 entry = all rollers, or N entries.
  std::vector<double> u_min = {-50.0};
  std::vector<double> u_max = {50.0};
  double q_l1 = 0.0;  ///< [1/N] L1 tension weight (lmpc-l1 only); 0 = 100 * Q_11 (paper; the default of [cost] q_l1_factor too)
  /// lmpc-l1: the slacks get the Hessian entry eps = l1_regularization * min_i Q_ii(tension), so
  /// the QP stays strictly convex; the optimum keeps s = |e| exactly (adds eps/2 e^2 to the cost).
  double l1_regularization = 1e-6;
  /// [N] lmpc-l1: dead zone of the L1 term, q_L1 sum max(0, |e| - l1_band) (s >= |e| - band, s >= 0):
  /// the convex envelope of the band count, used for the band criterion ([quality]). 0 = plain L1.
  /// The dead zone is built on the dense path only (solver = "sparse" with l1_band > 0 is refused).
  double l1_band = 0.0;
  /// Drive limits the controller plans with (docs/where-mppi-wins.md, "Controllers that know the
  /// drive"; dense path only, solver = "sparse" refuses them and "auto" keeps the dense path):
  /// [N m/s] torque rate limit per roller (1 or N entries, each > 0; empty = none): rows
  /// |u_k - u_{k-1}| <= rate_limit dt for k = 1..H-1, and u_0 within rate_limit dt of the last
  /// emitted torque (at the first step after reset(): reference[0]'s equilibrium torque).
  std::vector<double> rate_limit;
  /// One-period actuation delay: the command of period k acts in period k+1. u_0 is fixed to the
  /// last emitted command (the known delayed input: the delay as an augmented state) and the
  /// controller emits u_1.
  bool input_delay = false;
  /// Exact LMPC forms of the [quality] criteria (dense path; either variant):
  /// limit_weight > 0 [1/N]: exact-penalty slacks p_k,i >= 0, p >= T_k,i - t_max, p >= t_min - T_k,i,
  /// cost limit_weight * sum_k w_k sum_i p (the convex envelope, up to scale, of the defect count).
  double limit_weight = 0.0;
  double t_min = 0.0;    ///< [N] wrinkle threshold of the limit slacks
  double t_max = 1e300;  ///< [N] tear threshold (> t_min)
  /// max_weight > 0 [1/N]: the epigraph variable s >= |T_k,i - T_ref,k,i| for all k = 1..H, i, cost
  /// max_weight * s (the max deviation over the horizon, exactly).
  double max_weight = 0.0;
  bool warm_start = true;  ///< hand the previous (shifted) active set / solution to the QP solver
  qp::QpSettings qp;       ///< dense path (qp.max_iter: its deterministic iteration cap)
  qp::SparseQpSettings sparse_qp;  ///< sparse path (sparse_qp.max_iter: its iteration cap)
  LmpcSolver solver = LmpcSolver::kAuto;
  /// Optional wall-time cap [s] on each QP solve, for deployment: 0 = off (the default; a time
  /// cap makes the torque depend on the machine's speed and load, so runs stop being reproducible).
  double time_limit_s = 0.0;
  /// Explicit-Euler sub-steps of the prediction model per control period, linearised exactly
  /// (include/r2r/prediction.hpp; a scenario's [controller] model_substeps); 1 = eq. (5).
  int model_substeps = 1;
  /// "+effects" (issue 19 item 3; docs/baselines.md "lmpc+effects"; dense path only): the plant's
  /// [effects.*] the controller plans with. Two of them change the prediction model:
  ///   drive.lag tau_i > 0: the applied torque u_a,i as an extra linear state per lagged roller,
  ///     u_a+ = a u_a + (1 - a) u (a = exp(-dt/tau), exact over the period), and the roller
  ///     equation driven by the torque the plant applies in the period, w u_a + (1 - w) u
  ///     (w = mean of exp(-j h/tau) over the m = model_substeps sub-steps, j = 1..m: the plant's
  ///     order, lag first; m = 1 is the plant's own step exactly); u_a's initial value from
  ///     EffectsObserver (the command history through the delay, rate limit and lag);
  ///   rewind.enabled: the last roller's R and J(R) = J_core + pi/2 rho w (R^4 - R_core^4) from the
  ///     measured radius (ControlInput::rewind_radius) each step, the model re-linearised when it
  ///     changes, its equilibrium torque f v/R + R T_N and the roll's growth terms in the drift.
  /// The delay and rate limit are planned with through input_delay / rate_limit (as "+drive"); the
  /// delay, rate limit and lag here feed the observer only. Slack, backlash and the measurement are
  /// not modelled (a QP holds neither T = max(0, .) nor a dead band). Nothing enabled = plain LMPC.
  LineEffects effects;
  /// "+oracle": the lag state and the rewind radius from the plant's TRUE state
  /// (ControlInput::plant_effects) instead of EffectsObserver's: an upper bound no real line has.
  /// Without plant_effects a step returns the safe torque with kInvalidState.
  bool effects_oracle = false;
  /// True if effects has a lag > 0 or a rewind roll (what changes the LMPC's model).
  bool effects_model_any() const;

  /// Throws ConfigError naming the field (lmpc.<name>), value and rule. n = rollers.
  void validate(int n) const;
  /// True if an option needs the dense path (l1_band, rate_limit, input_delay, limit/max weights, effects).
  bool dense_only() const;
  /// The rules of the drive-limit and exact-criterion fields (part of validate()).
  void validate_drive_and_exact(int n) const;
  /// FINDINGS.md's Q for the paper's line: w_T / 30^2 for tensions, w_v / 0.01^2 for speeds.
  static std::vector<double> default_q(int n, double w_t = 3e5, double w_v = 1.0);
};

/// Per-step diagnostics of the last step().
struct LmpcDiagnostics {
  qp::QpStatus qp_status = qp::QpStatus::kUnsolved;
  int qp_iterations = 0;
  int active_constraints = 0;
  double qp_solve_time_s = 0.0;   ///< QP solve only
  double build_time_s = 0.0;      ///< linearisation, condensing and factorisation (0 if reused)
  bool relinearized = false;      ///< the reference changed and the QP was rebuilt this step
  bool sparse = false;            ///< the sparse QP path solved this step
  LmpcFallback fallback = LmpcFallback::kNone;  ///< what was applied at an iteration/time cap
  Eigen::MatrixXd plan;           ///< H x N planned torques u_k [N m] (absolute)
};

class LmpcController final : public Controller {
 public:
  /// dt [s]: the discrete model's step (= control period). Throws ConfigError on bad settings.
  LmpcController(const LineModel& model, double dt, LmpcSettings settings = {});
  ~LmpcController() override;

  std::string name() const override { return settings_.variant == LmpcVariant::kL1 ? "lmpc-l1" : "lmpc"; }
  int n() const override { return n_; }
  int horizon() const override { return settings_.horizon + 1; }
  TorqueBounds torque_limits() const override { return {settings_.u_min, settings_.u_max}; }
  std::vector<double> rate_limits() const override { return settings_.rate_limit; }
  void reset() override;
  const ControlOutput& step(const ControlInput& in) override;
  /// Records the torque a wrapper actually sent (+kf) in the effects observer.
  void command_sent(const Eigen::VectorXd& u) override;
  /// The hidden states the last step planned from (lag state, radius); null without "+effects"
  /// that changes the model (effects_model_any()).
  const EffectsState* effects_state() const;

  const LmpcSettings& settings() const { return settings_; }
  const LmpcDiagnostics& diagnostics() const { return diag_; }
  /// diagnostics() as plain data: qp_status, qp_iterations, active_constraints, qp_solve_time_s,
  /// build_time_s, relinearized, sparse, fallback.
  void step_diagnostics(StepDiagnostics& out) const override;
  /// The QP of the last step (for tests against an independent solver). Variables
  /// [du_0..du_{H-1}] (and [s_1..s_H] for lmpc-l1, N each, k-major).
  /// Dense path only (empty matrices on the sparse path).
  const qp::QpProblem& last_qp() const { return qp_; }
  /// The dense solver; throws std::logic_error on the sparse path.
  const qp::DenseQpSolver& solver() const;
  /// Whether this controller uses the sparse QP path.
  bool sparse() const { return sparse_ != nullptr; }
  /// The path kAuto picks for n rollers: the sparse one from kAutoSparseFrom{Quadratic,L1} spans on
  /// (measured with bench/bench_qp.cpp, docs/baselines.md).
  static bool auto_uses_sparse(LmpcVariant variant, int n);
  static constexpr int kAutoSparseFromQuadratic = 100;
  static constexpr int kAutoSparseFromL1 = 12;
  /// [1/N] Hessian entry of the limit slacks and the epigraph variable, per unit of their weight:
  /// keeps the QP strictly convex and well scaled (the unconstrained slack minimiser sits at
  /// -1/kExactSlackRegularization N); adds kExactSlackRegularization/2 p^2 per unit weight.
  static constexpr double kExactSlackRegularization = 1e-4;
  /// The diagonal R actually used [1/(N m)^2].
  const Eigen::VectorXd& r_diag() const { return r_; }
  /// Q diagonal used.
  const Eigen::VectorXd& q_diag() const { return q_; }
  /// The prediction model of the last linearisation, in deviation coordinates: A (nx x nx), B
  /// (nx x N), nx = 2N plus one lag state per lagged roller under LmpcSettings::effects.
  const Eigen::MatrixXd& prediction_a() const { return a_; }
  const Eigen::MatrixXd& prediction_b() const { return b_; }

 private:
  void linearize(const ReferencePoint& ref0);
  void build_gradient_and_bounds(const Eigen::VectorXd& x, std::span<const ReferencePoint> ref);
  void safe_control(std::span<const ReferencePoint> ref);
  /// diag_.plan = u_eq + du per step, held to the torque limits (the plan both QP paths send).
  void plan_from(const Eigen::VectorXd& du, std::span<const ReferencePoint> ref);
  /// The output's last check on both paths: a non-finite torque becomes the safe control; the sent
  /// torque is remembered (u_last_).
  void hold_output(std::span<const ReferencePoint> ref);
  void step_sparse(const Eigen::VectorXd& x, std::span<const ReferencePoint> ref);
  /// Plan cost (the QP's objective plus its constant) of du (N H, k-major) by simulating the linear
  /// model, the L1 term with exact |e|: how the fallback ranks the capped iterate and the shifted plan.
  double plan_cost(const Eigen::VectorXd& x, const Eigen::VectorXd& du, std::span<const ReferencePoint> ref);
  /// Chooses and applies the fallback after a capped solve; du = the capped iterate (N H).
  void apply_fallback(const Eigen::VectorXd& x, Eigen::VectorXd& du, std::span<const ReferencePoint> ref);
  const ReferencePoint& ref_at(std::span<const ReferencePoint> ref, int k) const;
  // Drive limits and exact criterion forms (lmpc_constraints.cpp).
  void init_layout(double dt);  ///< the variable/row layout below and the rate steps
  void build_extra_rows();  ///< rate, limit and max rows of A and their Hessian entries (linearize)
  void extra_bounds(std::span<const ReferencePoint> ref);  ///< their bounds and gradient (per step)
  void shift_warm_start(const std::vector<int>& active);   ///< the active set shifted by one step
  /// The torque the plan's first move starts from: the last emitted one, or reference[0]'s
  /// equilibrium after reset().
  void first_move_bounds(std::span<const ReferencePoint> ref);
  /// Clamps the plan (H x N, absolute) in place to the rate limits from u_prev (no-op when none).
  void rate_clamp_plan(Eigen::MatrixXd& plan) const;
  bool has_extra_rows() const { return rate_rows_ + lim_rows_ + max_rows_ > 0; }
  // "+effects" (lmpc_effects.cpp).
  void init_effects();  ///< lagged rollers, their factors, the observer
  /// Observer update, the rewind model (true if it changed: re-linearise) and the corrected
  /// reference (ref_fx_); returns the reference the step plans with.
  std::span<const ReferencePoint> effects_update(const ControlInput& in, bool& model_changed);
  /// A = [A2 B2 W; 0 a], B = [B2 (1 - W); (1 - a) S] from the 2N model (a2_, b2_), c and e_v0
  /// padded with zeros (a plain copy without a lag); the rewind roll's drift terms in c.
  void augment_model(const ReferencePoint& ref0);
  /// Applied-torque deviations u_a - u_lin of the lagged rollers into x (rows 2N..nx-1).
  void set_lag_state(Eigen::Ref<Eigen::VectorXd> x) const;

  LineModel model_;
  double dt_;
  LmpcSettings settings_;
  int n_, nx_, h_, nz_, nrows_;
  // Layout: variables [du (N H)][L1 slacks (N H, lmpc-l1)][limit slacks (N H)][epigraph s (1)],
  // rows [L1 (2 N H)][rate (N (H-1))][limit (2 N H)][max (2 N H)].
  int lim_var0_ = 0, max_var_ = -1, rate_row0_ = 0, rate_rows_ = 0, lim_row0_ = 0, lim_rows_ = 0, max_row0_ = 0,
      max_rows_ = 0;
  Eigen::VectorXd rate_step_;  // rate_limit dt per roller (+inf where none)
  Eigen::VectorXd u_prev_;     // the torque the first move starts from (this step)
  Eigen::VectorXd q_, r_, u_min_, u_max_;
  double q_l1_ = 0.0, eps_slack_ = 0.0;

  // Linearisation.
  bool have_lin_ = false;
  Eigen::VectorXd t_lin_, v_lin_, u_lin_;  // equilibrium of the linearisation point
  double v0_lin_ = 0.0;
  Eigen::MatrixXd a_, b_, gamma_, w_;      // A, B, Gamma (nx H x N H), sqrt(Qbar) Gamma
  Eigen::VectorXd e_v0_, c_, qbar_;        // dx+/dv0, drift residual, diag Qbar (nx H)
  // Per step.
  Eigen::MatrixXd m_scratch_, m_next_;      // M_j recursion
  Eigen::VectorXd xf_, dev_, tmp_nx_, tmp_nx2_, wk_, du_tmp_;
  double plan_const_ = 0.0;                 // constant part of the plan cost
  Eigen::MatrixXd plan_prev_;               // previous plan (H x N, absolute torques)
  qp::QpProblem qp_;
  std::optional<qp::DenseQpSolver> solver_;
  std::unique_ptr<detail::SparseLmpcQp> sparse_;
  Eigen::VectorXd du_cand_, du_shift_, xsim_, xsim2_;
  std::vector<int> shifted_;
  Eigen::VectorXd du_prev_;  // previous plan du (N H)
  bool have_prev_ = false;
  Eigen::VectorXd u_last_;   // last emitted torque
  bool have_last_ = false;
  // "+effects": lagged rollers (0-based), a = exp(-dt/tau), w (see LmpcSettings::effects).
  std::vector<int> lag_roller_;
  Eigen::VectorXd lag_a_, lag_w_, lag_u0_;  // lag_u0_: the observer's applied torque (N)
  std::unique_ptr<EffectsObserver> observer_;
  LineParams base_line_;   // the line the controller was built with (the core radius)
  double r_model_ = 0.0;   // rewind radius of model_ (0: the base line)
  std::vector<ReferencePoint> ref_fx_;  // the reference with the rewind roll's equilibrium torque
  Eigen::MatrixXd a2_, b2_;             // the 2N model before the augmentation
  Eigen::VectorXd c2_, e2_, x2_;
  ControlOutput out_;
  LmpcDiagnostics diag_;
};

/// The largest |u_i(t) - u_eq,i(t)| over a trajectory [N m], u_eq from the trajectory's reference
/// (LineModel::equilibrium_torque of x_ref): the "maximum control amplitude" of section 5.1.
double max_control_amplitude(const LineModel& model, const Trajectory& tr);

struct RScaleCalibration {
  double r_scale = 1.0;     ///< the scale found
  double amplitude = 0.0;   ///< amplitude at r_scale
  int evaluations = 0;
  bool bracketed = false;   ///< the target lay between the amplitudes at lo and hi
};

/// The paper's calibration (section 5.1), the one `r2r study` / `r2r paper` use (match_amplitude):
/// finds r_scale in [lo, hi] with amplitude(r_scale) = target by bisection on log(r_scale), assuming
/// the amplitude decreases as r_scale grows (a larger control penalty gives smaller torques). Only
/// midpoints are evaluated; stops when the bracket's hi/lo < 1 + rel_tol or after
/// max_evaluations - 1 midpoints, and returns the bracket's log midpoint with the amplitude there
/// (one more evaluation). bracketed = false when every midpoint fell on one side of the target (the
/// result is then near that end). Throws ConfigError for lo <= 0, hi <= lo, target <= 0 (or NaN).
RScaleCalibration calibrate_r_scale(const std::function<double(double r_scale)>& amplitude, double target,
                                    double lo = 1e-3, double hi = 1e3, double rel_tol = 1e-3,
                                    int max_evaluations = 60);

}  // namespace r2r
