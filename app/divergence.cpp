// The "diverged" line of `r2r simulate` / `r2r run` (metrics of a diverged run are NaN).
#include <cstdio>
#include <iostream>

#include "commands.hpp"
#include "r2r/metrics.hpp"

namespace r2r::app {

bool report_divergence(std::ostream& os, const Scenario& sc, const Trajectory& tr) {
  for (int k = 0; k < tr.steps(); ++k) {
    if (tr.x.row(k).allFinite() && tr.u.row(k).allFinite()) continue;
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "DIVERGED: the state or torque is not finite from t = %.6g s (row %d of %d); the run's metrics are "
                  "NaN and every span counts as unsettled\n",
                  tr.t[static_cast<std::size_t>(k)], k + 1, tr.steps());
    os << buf;
    std::cerr << "r2r: warning: " << sc.name << ": " << buf;
    return true;
  }
  return false;
}

}  // namespace r2r::app
