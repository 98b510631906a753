// [quality] of a scenario file (include/r2r/io/quality_config.hpp).
#include "r2r/io/quality_config.hpp"

#include "r2r/error.hpp"
#include "cost_config.hpp"
#include "schema.hpp"

namespace r2r::io {

QualitySettings read_quality_settings(const ScenarioFile& f) {
  QualitySettings q;
  std::optional<TableReader> section = section_reader(f, "quality");
  if (!section) return q;
  TableReader& r = *section;
  read_keys(r, quality_keys(), 0, q);
  if (r.has("t_max")) q.t_max = r.number("t_max");
  if (!(q.t_min < q.t_max)) r.fail("t_max", "must be > t_min");
  if (q.lmpc_exact && q.criterion != Criterion::kLimits && q.criterion != Criterion::kMax)
    r.fail("lmpc_exact", "needs criterion = \"limits\" or \"max\" (the criteria with an exact LMPC form)");
  r.finish();
  q.validate();
  return q;
}

void add_quality_cost(const ScenarioFile& f, CostSpec& cost) {
  const QualitySettings q = read_quality_settings(f);
  if (q.weight <= 0.0) return;
  if (auto term = criterion_cost_term(q)) cost.add(term, q.weight);
}

}  // namespace r2r::io
