#include "r2r/per_roller.hpp"

#include "r2r/error.hpp"

namespace r2r {

Eigen::VectorXd expand_per_roller(const std::vector<double>& v, int n, double def) {
  Eigen::VectorXd out(n);
  for (int i = 0; i < n; ++i)
    out(i) = v.empty() ? def : (v.size() == 1 ? v[0] : v[static_cast<std::size_t>(i)]);
  return out;
}

namespace check {

void per_roller_size(const std::string& field, const std::vector<double>& v, int n, bool allow_empty) {
  const auto sz = static_cast<long>(v.size());
  if ((sz == 0 && !allow_empty) || (sz != 0 && sz != 1 && sz != n))
    fail(field + " size", static_cast<double>(sz), "must have 1 or N = " + std::to_string(n) + " entries");
}

void torque_bounds(const std::string& prefix, const std::vector<double>& u_min, const std::vector<double>& u_max,
                   int n) {
  per_roller_size(prefix + ".u_min", u_min, n, true);
  per_roller_size(prefix + ".u_max", u_max, n, true);
  for (std::size_t i = 0; i < u_min.size(); ++i) finite(prefix + ".u_min[" + std::to_string(i + 1) + "]", u_min[i]);
  for (std::size_t i = 0; i < u_max.size(); ++i) finite(prefix + ".u_max[" + std::to_string(i + 1) + "]", u_max[i]);
  if (u_min.empty() || u_max.empty()) return;
  const Eigen::VectorXd lo = expand_per_roller(u_min, n, 0.0), hi = expand_per_roller(u_max, n, 0.0);
  for (int i = 0; i < n; ++i)
    if (!(lo(i) < hi(i)))
      fail(prefix + ".u_min[" + std::to_string(i + 1) + "]", lo(i),
           "must be < " + prefix + ".u_max[" + std::to_string(i + 1) + "] = " + fmt(hi(i)) + " (infeasible torque bounds)");
}

}  // namespace check
}  // namespace r2r
