#pragma once
// The roll-to-roll line model of the paper, section 2-3 (eqs. 1-6).
//
// Indexing: spans i = 1..N sit between roller i-1 and roller i; roller 0 is the unwinder whose
// surface speed v0 is an exogenous input. In code, span i and roller i are index i-1.
// State order x = [T_1..T_N, v_1..v_N] (tensions [N], roller surface speeds [m/s]).
// T_0 = T_{N+1} = 0.
#include <Eigen/Dense>
#include <vector>

namespace r2r {

/// [m/s] bound on any roller speed, of a state or of an equilibrium (state_is_valid, equilibrium()).
inline constexpr double kMaxSpeed = 1e3;

/// Physical parameters, one entry per span (E, A, L) or per roller (R, J, f, b). Defaults: Table 2.
struct LineParams {
  std::vector<double> E;  ///< [Pa] web modulus of span i
  std::vector<double> A;  ///< [m^2] web cross-section of span i
  std::vector<double> L;  ///< [m] length of span i
  std::vector<double> R;  ///< [m] radius of roller i
  std::vector<double> J;  ///< [kg m^2] inertia of roller i
  std::vector<double> f;  ///< [N m s/rad] viscous friction of motor i
  std::vector<double> b;  ///< [m s^-1.5] disturbance coefficient of roller i (velocity channel, eq. 2)

  /// Paper Table 2 values for a line of n identical spans/rollers.
  static LineParams paper(int n = 6);
  int n() const { return static_cast<int>(E.size()); }
  /// Throws ConfigError naming the field (e.g. "line.J[2]") and rule on any violation, including
  /// derived quantities that overflow (E*A, R/J, R^2/J, E*A/L, f/J must be finite and > 0).
  void validate() const;
};

/// An equilibrium of the noiseless model: tensions, speeds of eq. (15) and the torques holding them.
struct Equilibrium {
  Eigen::VectorXd T;  ///< [N]
  Eigen::VectorXd v;  ///< [m/s]
  Eigen::VectorXd u;  ///< [N m]
  Eigen::VectorXd x() const;  ///< [T; v]
};

/// Immutable line model; thread-safe to share.
class LineModel {
 public:
  explicit LineModel(LineParams params);  // validates, throws ConfigError

  int n() const { return n_; }
  int nx() const { return 2 * n_; }
  const LineParams& params() const { return p_; }

  /// Continuous drift f(x, v0) + G u of eqs. (1)-(2) without noise. dxdt has size 2N.
  void drift(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u,
             double v0, Eigen::Ref<Eigen::VectorXd> dxdt) const;
  Eigen::VectorXd drift(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double v0) const;

  /// One step of the discrete model, eqs. (3)-(5): x + (f + G u + B eps / sqrt(dt)) dt.
  /// eps (size N, standard normal) may be null for the noiseless model.
  Eigen::VectorXd step(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double v0, double dt,
                       const Eigen::VectorXd* eps = nullptr) const;

  /// Analytic Jacobians of the discrete (noiseless) step: A = dx+/dx (2N x 2N), B = dx+/du (2N x N).
  void jacobians(const Eigen::VectorXd& x, double v0, double dt, Eigen::MatrixXd& A,
                 Eigen::MatrixXd& B) const;

  /// G_c = diag(R_i / J_i) [1/(kg m)], eq. (6).
  const Eigen::VectorXd& g_c() const { return gc_; }
  /// B_c = diag(b_i), eq. (6).
  const Eigen::VectorXd& b_c() const { return bc_; }
  /// E_i A_i [N] per span.
  const Eigen::VectorXd& ea() const { return ea_; }

  /// Reference speeds of eq. (15) (generalised to per-span E A) for tension set-points T_ref and
  /// unwind speed v0, and the equilibrium torques u_i = f_i v_i / R_i + R_i (T_i - T_{i+1}).
  /// Throws ConfigError when a set-point is not physical (not finite, T < 0 or T >= E A, v0 < 0)
  /// or gives speeds |v_i| >= kMaxSpeed or non-finite torques.
  Equilibrium equilibrium(const Eigen::VectorXd& T_ref, double v0) const;
  /// Equilibrium torques for arbitrary (T, v) (no validation).
  Eigen::VectorXd equilibrium_torque(const Eigen::VectorXd& T, const Eigen::VectorXd& v) const;
  /// The same into u (size N; no allocation).
  void equilibrium_torque(const Eigen::Ref<const Eigen::VectorXd>& T, const Eigen::Ref<const Eigen::VectorXd>& v,
                          Eigen::Ref<Eigen::VectorXd> u) const;

 private:
  LineParams p_;
  int n_ = 0;
  Eigen::VectorXd gc_, bc_, ea_;
};

}  // namespace r2r
