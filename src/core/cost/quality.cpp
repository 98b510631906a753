// Quality criteria: per-state definitions, the max-deviation cost surrogate and the run metrics
// (include/r2r/quality.hpp).
#include "r2r/quality.hpp"

#include <algorithm>
#include <cmath>

#include "r2r/error.hpp"

namespace r2r {

const char* to_string(Criterion c) {
  switch (c) {
    case Criterion::kL1: return "l1";
    case Criterion::kBand: return "band";
    case Criterion::kLimits: return "limits";
    case Criterion::kMax: return "max";
  }
  return "?";
}

void QualitySettings::validate() const {
  band.validate("quality.band", 0);
  check::finite("quality.t_min", t_min);
  if (std::isnan(t_max)) check::fail("quality.t_max", t_max, "must be a number");
  if (!(t_min < t_max)) check::fail("quality.t_max", t_max, "must be > quality.t_min = " + check::fmt(t_min));
  check::in_range("quality.p", static_cast<double>(p), static_cast<double>(kMinP), static_cast<double>(kMaxP));
  check::positive("quality.scale", scale);
  check::non_negative("quality.weight", weight);
}

MaxDeviationLp::MaxDeviationLp(int p, double scale) : p_(p), scale_(scale) {
  check::in_range("quality.p", static_cast<double>(p), 2.0, 32.0);
  check::positive("quality.scale", scale);
}

namespace {
// e^p by repeated squaring of integer p (exact operation order shared by float and double forms).
template <class F>
F ipow(F e, int p) {
  F r = F(1), b = e;
  for (int k = p; k > 0; k >>= 1) {
    if (k & 1) r *= b;
    b *= b;
  }
  return r;
}
}  // namespace

namespace {
// out[s] += (|t[s] - r| inv)^P with P fixed at compile time, so the loop over samples vectorises.
template <int P>
void add_pow(const float* t, float r, float inv, int count, float* out) {
  for (int s = 0; s < count; ++s) out[s] += ipow(std::abs(t[s] - r) * inv, P);
}
}  // namespace

void MaxDeviationLp::evaluate(const CostBatch& b, float* out) const {
  const float inv = static_cast<float>(1.0 / scale_);
  for (int s = 0; s < b.count; ++s) out[s] = 0.0f;
  for (int i = 0; i < b.n; ++i) {
    const float* t = b.T(i);
    const float r = b.x_ref[i];
    switch (p_) {
      case 2: add_pow<2>(t, r, inv, b.count, out); break;
      case 4: add_pow<4>(t, r, inv, b.count, out); break;
      case 8: add_pow<8>(t, r, inv, b.count, out); break;
      case 16: add_pow<16>(t, r, inv, b.count, out); break;
      default:
        for (int s = 0; s < b.count; ++s) out[s] += ipow(std::abs(t[s] - r) * inv, p_);
    }
  }
}

double MaxDeviationLp::evaluate_reference(int n, const double* x, const double* x_ref, const double*,
                                          const double*, const double*, int, bool, double) const {
  double c = 0.0;
  for (int i = 0; i < n; ++i) c += ipow(std::abs(x[i] - x_ref[i]) / scale_, p_);
  return c;
}

std::shared_ptr<const CostTerm> criterion_cost_term(const QualitySettings& q) {
  q.validate();
  switch (q.criterion) {
    case Criterion::kBand: return std::make_shared<TensionBand>(q.band, true);
    case Criterion::kLimits: return std::make_shared<TensionLimits>(q.t_min, std::min(q.t_max, 1e30));
    case Criterion::kMax: return std::make_shared<MaxDeviationLp>(q.p, q.scale);
    case Criterion::kL1: return nullptr;
  }
  return nullptr;
}

int band_count(int n, const double* T, const double* T_ref, const ToleranceBand& band) {
  int c = 0;
  for (int i = 0; i < n; ++i)
    if (band.outside(i, T[i] - T_ref[i], T_ref[i])) ++c;
  return c;
}

int limit_count(int n, const double* T, double t_min, double t_max) {
  int c = 0;
  for (int i = 0; i < n; ++i)
    if (T[i] < t_min || T[i] > t_max) ++c;
  return c;
}

QualityMetrics quality_metrics(const Trajectory& tr, double event_time, double dt, const QualitySettings& q,
                               double offset_window) {
  q.validate();
  check::positive("quality dt", dt);
  const int n = tr.n;
  q.band.validate("quality.band", n);
  if (n < 1 || tr.x.cols() != 2 * n || tr.x_ref.cols() != 2 * n || tr.x.rows() != tr.steps() ||
      tr.x_ref.rows() != tr.steps())
    throw ConfigError("quality metrics: malformed trajectory (sizes)");
  QualityMetrics m;
  std::vector<double> T(static_cast<std::size_t>(n)), R(static_cast<std::size_t>(n));
  for (int k = 0; k < tr.steps(); ++k) {
    if (tr.t[static_cast<std::size_t>(k)] < event_time - 1e-9 * dt) continue;
    ++m.rows;
    for (int i = 0; i < n; ++i) {
      T[static_cast<std::size_t>(i)] = tr.x(k, i);
      R[static_cast<std::size_t>(i)] = tr.x_ref(k, i);
      const double e = std::abs(tr.x(k, i) - tr.x_ref(k, i));
      m.max_deviation = std::max(m.max_deviation, e);
      m.l1 += e * dt;
    }
    m.band_steps += band_count(n, T.data(), R.data(), q.band);
    m.limit_violations += limit_count(n, T.data(), q.t_min, q.t_max);
  }
  if (m.rows == 0) throw ConfigError("quality metrics: empty window (event_time after the last row)");
  const int last = std::max(1, std::min(tr.steps(), static_cast<int>(std::lround(offset_window / dt))));
  for (int i = 0; i < n; ++i) {
    double s = 0.0;
    for (int k = tr.steps() - last; k < tr.steps(); ++k) s += tr.x(k, i) - tr.x_ref(k, i);
    m.final_offset = std::max(m.final_offset, std::abs(s / last));
  }
  return m;
}

}  // namespace r2r
