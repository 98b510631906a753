#pragma once
// Settings derived from the line itself (docs/tuning.md): what `r2r tune` writes.
//
//  * [cost] Bryson scales from the set-points: tension_max = mean tension set-point at t = 0,
//    velocity_max = v0 at t = 0 (the paper scenarios' 30 N and 0.01 m/s come out of this rule);
//    tension_weight / velocity_weight keep the project's priority (3e5 / 1, FINDINGS.md).
//  * [lmpc] / [lmpc_l1] R by Bryson's rule with a torque scale of the line, not of the noise:
//    du_max_i = R_i tension_max / (omega_n,i dt), the torque deviation that, held for one period,
//    swings span i's tension by tension_max (omega_n,i = sqrt((E_iA_i - T_i) R_i^2 / (L_i J_i)),
//    the span's own mode), with r_weight = 0.2 tension_weight. It
//    is written explicitly, so a later change of b no longer retunes the LMPCs.
//  * [pi] gains by pole placement on each span's second-order model (roller inertia against the
//    span's stiffness) with the speed loop and the integrator (Astrom & Hagglund 1995, ch. 4),
//    closed-loop poles (s + alpha w)(s^2 + 2 zeta w s + w^2), w from the control period.
//  * [mppi] temperature: by target ESS (a fraction of K) unless the file gives lambda; the
//    exploration std a fraction of du_max (not eq. 9's b J / R).
//  * estimate_noise_b: b per roller from a logged run, from the one-period residual of each
//    roller's speed equation (the noise of eq. 2).
#include <Eigen/Dense>
#include <optional>
#include <string>
#include <vector>

#include "r2r/line.hpp"
#include "r2r/simulation.hpp"

namespace r2r {

struct TuningOptions {
  /// MPPI temperature given by the file: kept, and no target ESS is set.
  std::optional<double> lambda;
  int mppi_samples = 30000;          ///< K the target ESS is a fraction of
  double target_ess_fraction = 0.01; ///< target ESS = max(kMinTargetEss, fraction K), <= K
  double tension_weight = 3.0e5;     ///< Bryson priority of tensions (the project's, FINDINGS.md)
  double velocity_weight = 1.0;      ///< Bryson priority of speeds
  /// Bryson priority of torque deviations, times tension_weight (0.2: the paper line's R of 16.7
  /// next to the paper's 17.7).
  double r_weight = 0.2;
  /// MPPI's exploration std per roller = this x du_max (0.04: 2.4 N m on the paper line, next to
  /// eq. 9's b J / (R sqrt(dt)) = 2.375 N m).
  double exploration_fraction = 0.04;
  /// PI: closed-loop pair at w = pi_bandwidth / dt [rad/s], damping zeta, integrator pole alpha w.
  double pi_bandwidth = 0.5;
  double pi_damping = 0.8;
  double pi_integral_ratio = 0.02;
  /// Throws ConfigError naming the option (tune.<name>) and rule.
  void validate() const;
};

inline constexpr double kMinTargetEss = 100.0;

/// The derived settings, one field per key `r2r tune` writes (section.key in the comment).
struct TunedSettings {
  double tension_max = 0.0;        ///< [N]   cost.tension_max
  double tension_weight = 0.0;     ///<       cost.tension_weight
  double velocity_max = 0.0;       ///< [m/s] cost.velocity_max
  double velocity_weight = 0.0;    ///<       cost.velocity_weight
  std::vector<double> du_max;      ///< [N m] lmpc.du_max (and lmpc_l1), per roller
  double r_weight = 0.0;           ///<       lmpc.r_weight
  std::vector<double> exploration_std;  ///< [N m] mppi.exploration_std, per roller
  std::optional<double> lambda;    ///<       mppi.lambda (given), else
  double target_ess = 0.0;         ///<       mppi.target_ess (> 0 when lambda is not given)
  std::vector<double> kp, ki, kv;  ///< pi.kp [N m/N], pi.ki [N m/(N s)], pi.kv [N m s/m], per span
  /// Per span: the open-loop natural frequency sqrt(k_s g_T) [rad/s] and the placed w [rad/s].
  std::vector<double> natural_frequency, pi_frequency;
  /// One line per rule: what was derived from what (printed by `r2r tune`, written as comments).
  std::vector<std::string> notes;
};

/// Derives the settings for the scenario's line (sc.line: the controllers' model) and set-points.
/// Throws ConfigError (scenario or options invalid).
TunedSettings tune_line(const Scenario& sc, const TuningOptions& options = {});

/// b per roller estimated from a logged run (rows k = 0..K-1 with the state at t_k and the torque
/// applied from t_k to t_k+1, as `r2r run -o` writes): r_k,i = v_i(k+1) - [F(x_k, u_k, v0_k)]_v,i
/// with F the noiseless period map of the model with `substeps` Euler sub-steps, and
/// b_i = sqrt(var_k(r_k,i) / dt). Rows k where k+1 starts a new segment are skipped.
struct NoiseEstimate {
  std::vector<double> b;          ///< [m s^-1.5] per roller
  std::vector<double> std_error;  ///< b_i / sqrt(2 (n - 1)) (Gaussian residuals)
  std::vector<double> mean_residual;  ///< [m/s] mean r_i: model mismatch when far from 0
  int residuals = 0;              ///< periods used
  int substeps = 1;
};
NoiseEstimate estimate_noise_b(const LineModel& model, double dt, const Eigen::MatrixXd& T, const Eigen::MatrixXd& v,
                               const Eigen::MatrixXd& u, const std::vector<double>& v0,
                               const std::vector<int>& segment_start = {0}, int substeps = 0);

}  // namespace r2r
