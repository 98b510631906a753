// Warnings for set-points whose equilibrium torque lies outside a controller's torque limits
// (issue 8 item 5: derived quantities "within the torque limits or warned").
#include <algorithm>
#include <cstdio>

#include "r2r/error.hpp"
#include "r2r/io/baseline_config.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/mppi_config.hpp"
#include "r2r/per_roller.hpp"
#include "r2r/reference.hpp"

namespace r2r::io {

std::vector<std::string> reference_torque_warnings(const std::string& kind, const ScenarioFile& file) {
  const Scenario& sc = file.scenario;
  const int n = sc.line.n();
  std::vector<double> lo, hi;
  const std::string base = parse_controller_kind(kind).base;  // "lmpc+kf": the LMPC's limits
  if (base == "lmpc" || base == "lmpc-l1" || base == "nmpc") {
    const LmpcSettings s = read_lmpc_settings(file, base == "lmpc-l1" ? LmpcVariant::kL1 : LmpcVariant::kQuadratic);
    lo = s.u_min;
    hi = s.u_max;
  } else if (base == "pi") {
    const PiSettings s = read_pi_settings(file);
    lo = s.u_min;
    hi = s.u_max;
  } else if (base == "mppi") {
    const MppiSettings s = make_mppi_settings(file);
    lo = s.u_min;
    hi = s.u_max;
  }
  if (lo.empty() && hi.empty()) return {};
  const Eigen::VectorXd umin = lo.empty() ? Eigen::VectorXd::Constant(n, -1e300) : expand_per_roller(lo, n, 0.0);
  const Eigen::VectorXd umax = hi.empty() ? Eigen::VectorXd::Constant(n, 1e300) : expand_per_roller(hi, n, 0.0);
  // The schedules are piecewise linear: the breakpoints (and 0, the end) are the extremes.
  std::vector<double> times{0.0, sc.duration};
  for (const Schedule& s : sc.tension) times.insert(times.end(), s.times().begin(), s.times().end());
  times.insert(times.end(), sc.v0.times().begin(), sc.v0.times().end());
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end()), times.end());
  const Reference ref = sc.reference();
  std::vector<std::string> out;
  std::vector<bool> warned(static_cast<std::size_t>(n), false);
  for (const double t : times) {
    if (t < 0.0 || t > sc.duration) continue;
    const ReferencePoint rp = ref.at(t);
    for (int i = 0; i < n; ++i) {
      if (warned[static_cast<std::size_t>(i)] || (rp.u_eq[i] >= umin[i] && rp.u_eq[i] <= umax[i])) continue;
      warned[static_cast<std::size_t>(i)] = true;
      if (out.size() == 3) {
        out.push_back("(more rollers have equilibrium torques outside the limits)");
        return out;
      }
      char buf[320];
      std::snprintf(buf, sizeof buf,
                    "%s: roller %d: the equilibrium torque of the set-point at t = %g s is %.6g N m, outside the "
                    "%s torque limits [%g, %g] N m; the set-point cannot be held",
                    file.path.c_str(), i + 1, t, rp.u_eq[i], kind.c_str(), umin[i], umax[i]);
      out.emplace_back(buf);
    }
  }
  return out;
}

}  // namespace r2r::io
