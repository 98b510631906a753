#pragma once
// Quality criteria beyond L1 (docs/where-mppi-wins.md), each with ONE definition used both as an
// MPPI stage-cost term (evaluated per predicted state) and as a metric (summed or maxed over the
// rows of a run's evaluation window, t_k >= event_time):
//   band     steps outside the band: per state, the number of spans with |T_i - T_ref,i| > band;
//            metric: the sum over rows (span-steps outside). Cost term: TensionBand(band, count).
//   limits   defects: per state, the number of spans with T_i < t_min (wrinkle/slack) or
//            T_i > t_max (tear); metric: the sum over rows. Cost term: TensionLimits(t_min, t_max).
//   max      the maximum deviation max_k max_i |T_i,k - T_ref,i,k| [N]. A max over the horizon is
//            not a sum of stage costs, so MPPI gets the L_p surrogate MaxDeviationLp: per state
//            sum_i (|e_i| / scale)^p; the p-th root of its horizon sum is the L_p norm of the
//            deviations, which tends to the max as p grows and ranks rollouts by it.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "r2r/band.hpp"
#include "r2r/cost.hpp"
#include "r2r/simulation.hpp"

namespace r2r {

enum class Criterion { kL1, kBand, kLimits, kMax };
const char* to_string(Criterion c);

struct QualitySettings {
  Criterion criterion = Criterion::kL1;  ///< the criterion a scenario names (for tables)
  ToleranceBand band;                    ///< the tolerance band (band, band_unit; include/r2r/band.hpp)
  double t_min = 0.0;                    ///< [N] wrinkle/slack threshold
  double t_max = 1e300;                  ///< [N] tear threshold (> t_min)
  static constexpr int kMinP = 2, kMaxP = 32;  ///< p's limits (validate() and the [quality] key table)
  int p = 8;                             ///< exponent of the max surrogate (kMinP..kMaxP)
  double scale = 1.0;                    ///< [N] deviation scale of the max surrogate (> 0)
  double weight = 0.0;                   ///< MPPI weight of the criterion's term (0 = not added)
  /// band criterion: give lmpc-l1 the dead-zone L1 (the convex envelope of the band count) instead
  /// of its plain L1. Off by default: measured worse in closed loop (docs/where-mppi-wins.md).
  bool lmpc_dead_zone = false;
  /// limits / max criterion: give lmpc and lmpc-l1 the exact convex form of the criterion (dense
  /// path): exact-penalty slacks outside [t_min, t_max], or the epigraph s >= |e_k| minimising s.
  bool lmpc_exact = false;
  /// Throws ConfigError naming "quality.<field>" and the rule.
  void validate() const;
};

/// Per-state L_p surrogate of the max deviation: sum_i (|T_i - T_ref,i| / scale)^p.
class MaxDeviationLp final : public CostTerm {
 public:
  MaxDeviationLp(int p, double scale);  // 2 <= p <= 32, scale > 0; throws ConfigError
  std::string name() const override { return "max_lp"; }
  void evaluate(const CostBatch& b, float* out) const override;
  double evaluate_reference(int n, const double* x, const double* x_ref, const double*, const double*,
                            const double*, int, bool, double) const override;

 private:
  int p_;
  double scale_;
};

/// The MPPI cost term of a criterion (nullptr for kL1, whose term is L1Tension in [cost]).
std::shared_ptr<const CostTerm> criterion_cost_term(const QualitySettings& q);

/// The criteria of one run over rows with t_k >= event_time (true state, not the measurement).
struct QualityMetrics {
  long band_steps = 0;         ///< span-steps with |T - T_ref| > band
  long limit_violations = 0;   ///< span-steps with T < t_min or T > t_max
  double max_deviation = 0.0;  ///< [N] max over rows and spans of |T - T_ref|
  double l1 = 0.0;             ///< [N s] sum over rows and spans of |T - T_ref| dt
  /// [N] steady offset: max over spans of |mean(T - T_ref)| over the last offset_window seconds
  double final_offset = 0.0;
  int rows = 0;
};
/// The per-state definitions (shared by the metric and the tests of the cost terms).
int band_count(int n, const double* T, const double* T_ref, const ToleranceBand& band);
int limit_count(int n, const double* T, double t_min, double t_max);
/// Throws ConfigError for a malformed trajectory or an empty window.
QualityMetrics quality_metrics(const Trajectory& tr, double event_time, double dt, const QualitySettings& q,
                               double offset_window = 1.0);

}  // namespace r2r
