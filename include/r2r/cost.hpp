#pragma once
// Composable state-cost terms for MPPI (the q(x, t) and phi(x_H) of eqs. 7, 12-13 and 14.A/14.B).
//
// A term is evaluated in batches: one virtual call per term per block of samples and time step,
// over struct-of-arrays float states (channel c of sample s at x[c * stride + s]), so that the
// states are still in cache and the loop vectorises over samples. Never one call per sample.
// Every term also has a double-precision single-state form used by the reference (oracle)
// implementation; the default converts to float and calls the batched form with one sample.
#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "r2r/band.hpp"

namespace r2r {

/// One block of rollout states at one time step, handed to CostTerm::evaluate.
struct CostBatch {
  int n = 0;                     ///< spans / rollers N
  int count = 0;                 ///< samples in this batch (the first `count` lanes are valid)
  int stride = 0;                ///< floats between consecutive channels (>= count, multiple of 16)
  int time_index = 1;            ///< i of the rollout state x_{i|t}, 1..H (x_{1|t} = measured state)
  bool terminal = false;         ///< true for phi at x_{H|t}
  double dt = 0.01;              ///< [s] model step
  const float* x = nullptr;      ///< x[c * stride + s], c = 0..2N-1: T_1..T_N [N], v_1..v_N [m/s]
  const float* x_ref = nullptr;  ///< 2N floats: reference [T_ref; v_ref] at this time
  /// Applied control perturbation du (after clamping) [N m], du[r * stride + s]; nullptr at the
  /// terminal state. The sampled torque of roller r is u_nom[r] + du[r * stride + s].
  const float* du = nullptr;
  const float* u_nom = nullptr;  ///< N floats: nominal torque at this time [N m] (nullptr at terminal)
  const float* u_eq = nullptr;   ///< N floats: reference equilibrium torque at this time [N m]

  const float* T(int i) const { return x + static_cast<long>(i) * stride; }      ///< span i (0-based)
  const float* v(int i) const { return x + static_cast<long>(n + i) * stride; }  ///< roller i (0-based)
};

/// What a term declares about itself, so that the fast MPPI backend can evaluate it inline in
/// its fused dynamics pass instead of calling evaluate(). A term that declares kQuadratic or
/// kL1Tension promises exactly that formula (and the evaluate() of the built-in term).
enum class CostTermKind {
  kCustom,      ///< no promise: evaluated through evaluate() (the default)
  kQuadratic,   ///< sum_c q[c] (x_c - x_ref_c)^2, q = CostTermDescription::q (2N entries)
  kL1Tension,   ///< sum_i |T_i - T_ref_i|
};
struct CostTermDescription {
  CostTermKind kind = CostTermKind::kCustom;
  std::vector<double> q;  ///< kQuadratic: the diagonal weights
};

/// A state-cost term. Implementations must be thread-safe (const evaluation; no mutable state).
class CostTerm {
 public:
  virtual ~CostTerm() = default;
  virtual std::string name() const = 0;
  /// The term's declared formula (kCustom unless it is one of the built-in ones).
  virtual CostTermDescription describe() const { return {}; }
  /// Writes the term's (unweighted) cost of each sample: out[s] for s < b.count (overwrite).
  virtual void evaluate(const CostBatch& b, float* out) const = 0;
  /// Double-precision cost of one state x (2N) against x_ref (2N), for the reference
  /// implementation. du/u_nom/u_eq (N each) are null at the terminal state. The default forwards
  /// to evaluate() in float with one sample.
  virtual double evaluate_reference(int n, const double* x, const double* x_ref, const double* du,
                                    const double* u_nom, const double* u_eq, int time_index,
                                    bool terminal, double dt) const;
};

/// A term with its weight: contributes weight * term(x) to q (or phi).
struct CostEntry {
  std::shared_ptr<const CostTerm> term;
  double weight = 1.0;
};

/// The state cost of an MPPI controller.
///   stage:    q(x_i, t_i) = sum_j weight_j * term_j(x_i)   for i = 1..H-1
///   terminal: phi(x_H) = terminal_weight * sum over `terminal` entries, or, if `terminal` is
///             empty, terminal_weight * q(x_H) (the stage cost evaluated at x_H).
/// phi is integrated like one more stage (times dt in the `dt` cost integration); see docs/mppi.md.
struct CostSpec {
  std::vector<CostEntry> stage;
  std::vector<CostEntry> terminal;
  double terminal_weight = 1.0;

  CostSpec& add(std::shared_ptr<const CostTerm> term, double weight = 1.0);
  CostSpec& add_terminal(std::shared_ptr<const CostTerm> term, double weight = 1.0);
  /// Throws ConfigError for null terms, non-finite or negative weights, or a bad terminal weight.
  void validate(int n) const;

  /// 14.A: ||x - x_ref||_Q with Q = diag(q_diag) (size 2N).
  static CostSpec quadratic(const Eigen::VectorXd& q_diag);
  /// 14.B: 14.A plus q_l1 * sum_i |T_i - T_ref_i|.
  static CostSpec quadratic_l1(const Eigen::VectorXd& q_diag, double q_l1);
};

/// 14.A: sum_c Q_c (x_c - x_ref_c)^2 over all 2N channels. Q diagonal, entries >= 0.
class QuadraticTracking final : public CostTerm {
 public:
  explicit QuadraticTracking(Eigen::VectorXd q_diag);  // throws ConfigError on negative/non-finite
  std::string name() const override { return "quadratic"; }
  CostTermDescription describe() const override;
  void evaluate(const CostBatch& b, float* out) const override;
  double evaluate_reference(int n, const double* x, const double* x_ref, const double*, const double*,
                            const double*, int, bool, double) const override;
  const Eigen::VectorXd& q() const { return q_; }

 private:
  Eigen::VectorXd q_;
  std::vector<float> qf_;
};

/// 14.B's L1 part: sum_i |T_i - T_ref_i| [N] (multiply by q_L1 through the entry's weight).
class L1Tension final : public CostTerm {
 public:
  std::string name() const override { return "l1_tension"; }
  CostTermDescription describe() const override { return {CostTermKind::kL1Tension, {}}; }
  void evaluate(const CostBatch& b, float* out) const override;
  double evaluate_reference(int n, const double* x, const double* x_ref, const double*, const double*,
                            const double*, int, bool, double) const override;
};

/// Tolerance band: sum_i max(0, |T_i - T_ref_i| - w_i) [N] (zero inside +/- w_i), or, with
/// count = true, the number of spans outside the band; w_i the band's half-width of span i
/// (include/r2r/band.hpp: one width, one per span, or a % of the set-point).
class TensionBand final : public CostTerm {
 public:
  explicit TensionBand(double band, bool count = false);  // band [N] >= 0
  explicit TensionBand(ToleranceBand band, bool count = false);  // validated (1 or any number of entries)
  std::string name() const override { return count_ ? "band_count" : "band"; }
  const ToleranceBand& band() const { return band_; }
  bool counts() const { return count_; }
  void evaluate(const CostBatch& b, float* out) const override;
  double evaluate_reference(int n, const double* x, const double* x_ref, const double*, const double*,
                            const double*, int, bool, double) const override;

 private:
  ToleranceBand band_;
  bool count_;
};

/// Hard tension limits: indicator, the number of spans with T_i < t_min (slack) or T_i > t_max
/// (tear risk). Give it a large weight (e.g. 1e4); a finite weight keeps the weights defined.
class TensionLimits final : public CostTerm {
 public:
  TensionLimits(double t_min, double t_max);  // [N], t_min < t_max
  std::string name() const override { return "limits"; }
  double t_min() const { return t_min_; }
  double t_max() const { return t_max_; }
  void evaluate(const CostBatch& b, float* out) const override;
  double evaluate_reference(int n, const double* x, const double* x_ref, const double*, const double*,
                            const double*, int, bool, double) const override;

 private:
  double t_min_, t_max_;
};

/// Bryson's rule: Q_ii = w_i / x_max_i^2 (x_max: the largest acceptable deviation of channel i).
/// Sizes must match; x_max > 0, w >= 0. Throws ConfigError.
Eigen::VectorXd bryson_q(const Eigen::VectorXd& x_max, const Eigen::VectorXd& w);
/// Convenience for a line: tension deviations t_max [N] with weight w_t, speed deviations v_max
/// [m/s] with weight w_v, for n spans/rollers.
Eigen::VectorXd bryson_q(int n, double t_max, double w_t, double v_max, double w_v);

}  // namespace r2r
