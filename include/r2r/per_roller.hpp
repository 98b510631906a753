#pragma once
// Settings given per roller: empty (a default), one entry (every roller) or N entries.
#include <Eigen/Dense>
#include <string>
#include <vector>

namespace r2r {

/// The N values of a per-roller setting (def where v is empty).
Eigen::VectorXd expand_per_roller(const std::vector<double>& v, int n, double def);

namespace check {
/// v has 1 or N entries (or none, when allow_empty). Names `field` in the error.
void per_roller_size(const std::string& field, const std::vector<double>& v, int n, bool allow_empty);
/// Torque limits `prefix.u_min` / `prefix.u_max`: sizes, finite entries and u_min < u_max per roller.
void torque_bounds(const std::string& prefix, const std::vector<double>& u_min, const std::vector<double>& u_max,
                   int n);
}  // namespace check

}  // namespace r2r
