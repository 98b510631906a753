#include "summary.hpp"

#include <cmath>
#include <cstdio>

namespace r2r::app {

void print_summary(std::ostream& os, const Scenario& sc, const Trajectory& tr, const std::string& label) {
  const int n = tr.n;
  char buf[256];
  os << sc.name << " (" << label << "), " << tr.steps() << " steps of " << sc.dt << " s\n";
  os << "span  T_ref_end[N]  T_end[N]  max|T-T_ref|[N]\n";
  for (int i = 0; i < n; ++i) {
    double worst = 0;
    for (int k = 0; k < tr.steps(); ++k) worst = std::max(worst, std::abs(tr.x(k, i) - tr.x_ref(k, i)));
    const int last = tr.steps() - 1;
    std::snprintf(buf, sizeof buf, "%4d  %12.3f  %8.3f  %15.3f\n", i + 1, tr.x_ref(last, i), tr.x(last, i), worst);
    os << buf;
  }
}

}  // namespace r2r::app
