#include "r2r/memory_estimate.hpp"

#include <algorithm>

#include "r2r/simulation.hpp"

namespace r2r {

double run_memory_bytes(int n, double steps) {
  const double nn = static_cast<double>(n);
  return steps * ((5.0 * nn + 4.0) * 33.0 + 24.0 * nn + 100.0);
}

namespace {
double vec_bytes(const std::vector<double>& v) { return 24.0 + 8.0 * static_cast<double>(v.size()); }
double line_bytes(const LineParams& p) {
  return vec_bytes(p.E) + vec_bytes(p.A) + vec_bytes(p.L) + vec_bytes(p.R) + vec_bytes(p.J) + vec_bytes(p.f) +
         vec_bytes(p.b);
}
double schedule_bytes(const Schedule& s) { return 48.0 + 16.0 * static_cast<double>(s.times().size()); }
}  // namespace

double scenario_memory_bytes(const Scenario& sc) {
  double b = static_cast<double>(sizeof(Scenario)) + line_bytes(sc.line) + schedule_bytes(sc.v0);
  if (sc.plant.params) b += line_bytes(*sc.plant.params);
  for (const Schedule& s : sc.tension) b += schedule_bytes(s);
  if (sc.x0) b += 8.0 * static_cast<double>(sc.x0->size());
  return b;
}

StudyMemoryEstimate estimate_study_memory(const StudyMemoryInput& in) {
  StudyMemoryEstimate e;
  for (const auto& r : in.runs) e.per_run_bytes = std::max(e.per_run_bytes, run_memory_bytes(r.n, r.steps));
  e.concurrent_runs = std::max(1, in.workers);
  if (in.jobs > 0 && in.jobs < static_cast<std::size_t>(e.concurrent_runs)) e.concurrent_runs = static_cast<int>(in.jobs);
  e.total_bytes = e.per_run_bytes * e.concurrent_runs + in.plan_bytes;
  return e;
}

}  // namespace r2r
