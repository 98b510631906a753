// The prior's controller sections, re-emitted for the fitted scenario.
#include "r2r/ident/identification.hpp"
#include "r2r/io/scenario_writer.hpp"

namespace r2r::ident {

std::string controller_sections_toml(const io::ScenarioFile& prior) {
  const std::string rest = io::other_sections_toml(prior);
  if (rest.empty()) return "";
  return "# ---- Controller sections of the prior scenario, unchanged.\n" + rest + "\n";
}

}  // namespace r2r::ident
