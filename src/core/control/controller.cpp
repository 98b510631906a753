#include "r2r/controller.hpp"

#include <cmath>

#include "r2r/diagnostics.hpp"

namespace r2r {

const char* to_string(ControlStatus s) {
  switch (s) {
    case ControlStatus::kOk: return "ok";
    case ControlStatus::kInvalidState: return "invalid_state";
    case ControlStatus::kSolverFailed: return "solver_failed";
    case ControlStatus::kMaxIterations: return "max_iterations";
    case ControlStatus::kWeightCollapse: return "weight_collapse";
  }
  return "unknown";
}

void Controller::step_diagnostics(StepDiagnostics& out) const { out.clear(); }

bool state_is_valid(const LineModel& model, const Eigen::VectorXd& x) {
  const int n = model.n();
  if (x.size() != 2 * n) return false;
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(x[i]) || std::abs(x[i]) >= model.ea()[i]) return false;
    if (!std::isfinite(x[n + i]) || std::abs(x[n + i]) >= 1e3) return false;
  }
  return true;
}

}  // namespace r2r
