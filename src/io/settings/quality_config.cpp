// [quality] of a scenario file (include/r2r/io/quality_config.hpp).
#include "r2r/io/quality_config.hpp"

#include <algorithm>
#include <functional>

#include "r2r/error.hpp"
#include "settings/cost_config.hpp"
#include "settings/schema.hpp"

namespace r2r::io {

QualitySettings read_quality_settings(const ScenarioFile& f) { return controller_settings(f).quality; }

QualitySettings quality_from_doc(const toml::table& doc, const std::string& file, int n) {
  QualitySettings q;
  std::optional<TableReader> section = section_reader(doc, file, "quality");
  if (!section) return q;
  TableReader& r = *section;
  read_keys(r, quality_keys(), n, q);
  // One width for every span when the entries are equal (band = 0.5 reads as N copies).
  std::vector<double>& w = q.band.width;
  if (std::adjacent_find(w.begin(), w.end(), std::not_equal_to<>()) == w.end()) w.resize(1);
  if (q.band.percent)
    for (std::size_t i = 0; i < w.size(); ++i)
      if (w[i] > 100.0)
        r.fail("band", "is " + check::fmt(w[i]) + (w.size() > 1 ? " at span " + std::to_string(i + 1) : std::string()) +
                           ", must be <= 100 with band_unit = \"%\" (a percentage of the set-point)");
  if (r.has("t_max")) q.t_max = r.number("t_max");
  if (!(q.t_min < q.t_max)) r.fail("t_max", "must be > t_min");
  if (q.lmpc_exact && q.criterion != Criterion::kLimits && q.criterion != Criterion::kMax)
    r.fail("lmpc_exact", "needs criterion = \"limits\" or \"max\" (the criteria with an exact LMPC form)");
  r.finish();
  q.validate();
  return q;
}

void add_quality_cost(const ScenarioFile& f, CostSpec& cost) {
  QualitySettings q = read_quality_settings(f);
  q.band = f.scenario.band;  // [quality] band, or the --band that replaced it
  if (q.weight <= 0.0) return;
  if (auto term = criterion_cost_term(q)) cost.add(term, q.weight);
}

}  // namespace r2r::io
