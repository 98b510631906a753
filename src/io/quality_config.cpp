// [quality] of a scenario file (include/r2r/io/quality_config.hpp).
#include "r2r/io/quality_config.hpp"

#include "r2r/error.hpp"
#include "toml_reader.hpp"

namespace r2r::io {

QualitySettings read_quality_settings(const ScenarioFile& f) {
  QualitySettings q;
  if (!f.document) return q;
  const auto& doc = *static_cast<const toml::table*>(f.document.get());
  const auto* t = doc["quality"].as_table();
  if (!t) {
    if (doc.contains("quality")) throw ConfigError(f.path + ": quality: must be a table");
    return q;
  }
  TableReader r(*t, f.path, "quality");
  const std::string c = r.string("criterion", "l1", {"l1", "band", "limits", "max"});
  q.criterion = c == "band" ? Criterion::kBand : c == "limits" ? Criterion::kLimits : c == "max" ? Criterion::kMax : Criterion::kL1;
  q.band = r.number("band", q.band, Rule::kNonNegative);
  q.t_min = r.number("t_min", q.t_min);
  if (r.has("t_max")) q.t_max = r.number("t_max");
  if (!(q.t_min < q.t_max)) r.fail("t_max", "must be > t_min");
  q.p = static_cast<int>(r.integer("p", q.p, 2));
  if (q.p > 32) r.fail("p", "must be <= 32");
  q.scale = r.number("scale", q.scale, Rule::kPositive);
  q.weight = r.number("weight", q.weight, Rule::kNonNegative);
  q.lmpc_dead_zone = r.boolean("lmpc_dead_zone", q.lmpc_dead_zone);
  q.lmpc_exact = r.boolean("lmpc_exact", q.lmpc_exact);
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
