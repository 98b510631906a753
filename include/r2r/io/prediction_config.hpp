#pragma once
// The prediction model of a scenario's model-based controllers: [controller] model_substeps
// (0 = auto; also the flag --model-substeps, a section value), resolved and checked once per build
// (include/r2r/prediction.hpp, docs/model.md "Prediction model").
#include <string>

#include "r2r/io/scenario_file.hpp"
#include "r2r/prediction.hpp"

namespace r2r::io {

struct PredictionModelChoice {
  int substeps = 1;
  bool automatic = true;  ///< chosen by auto (model_substeps = 0)
  PredictionCheck check;  ///< at the operating point that needed the most sub-steps
};

/// Resolves the sub-step count: auto takes the smallest count that is stable and accurate at the
/// reference's first and last points (their equilibria); an explicit count is checked at the same
/// points and refused with the numbers (and the count auto would take) when its period map is
/// unstable. Throws ConfigError "file: controller.model_substeps: ...".
PredictionModelChoice prediction_model(const ScenarioFile& file);

/// One line for the run's stderr when the model is not the paper's one Euler step per period or an
/// explicit count is inaccurate (mode error above the tolerance); "" otherwise.
std::string prediction_model_note(const PredictionModelChoice& c, double dt);

}  // namespace r2r::io
