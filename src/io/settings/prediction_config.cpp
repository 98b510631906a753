// The prediction model of a scenario (include/r2r/io/prediction_config.hpp).
#include "r2r/io/prediction_config.hpp"

#include <algorithm>
#include <cstdio>

#include "settings/cost_config.hpp"
#include "r2r/error.hpp"

namespace r2r::io {
namespace {

std::string numbers(const PredictionCheck& c, double dt) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "fastest mode %.4g 1/s (x dt = %.3g), spectral radius %.6g, mode error %.3g",
                c.fastest_mode, c.fastest_mode * dt, c.spectral_radius, c.mode_error);
  return buf;
}

}  // namespace

PredictionModelChoice prediction_model(const ScenarioFile& file) {
  const Scenario& sc = file.scenario;
  const LineModel model(sc.line);
  const SharedSettings& shared = controller_settings(file).controller;
  const long asked = shared.model_substeps;
  const std::string where = file.path + ": controller.model_substeps";
  const Reference ref = sc.reference();
  const double t_end = (sc.steps() - 1) * sc.dt;
  PredictionModelChoice c;
  c.automatic = asked == 0;
  bool first = true;
  for (const double t : {0.0, t_end}) {
    const ReferencePoint rp = ref.at(t);
    PredictionCheck k;
    if (c.automatic) {
      try {
        k = choose_prediction_substeps(model, rp.x(), rp.v0, sc.dt);
      } catch (const ConfigError& e) {
        throw ConfigError(where + " = 0 (auto): " + std::string(e.what()).substr(std::string("model_substeps: ").size()));
      }
    } else {
      k = check_prediction(model, rp.x(), rp.v0, sc.dt, static_cast<int>(asked));
      const bool stable = k.spectral_radius <= std::max(1.0 + 1e-12, k.exact_radius + 1e-12);
      if (!stable) {
        std::string hint;
        try {
          hint = "; model_substeps = 0 (auto) would take " +
                 std::to_string(choose_prediction_substeps(model, rp.x(), rp.v0, sc.dt).substeps);
        } catch (const ConfigError&) {
          hint = "; no sub-step count makes it stable: shorten the control period";
        }
        throw ConfigError(where + " = " + std::to_string(asked) +
                          ": the controllers' prediction model is unstable on this line at t = " + check::fmt(t) +
                          " s (" + numbers(k, sc.dt) + "; the line itself: " + check::fmt(k.exact_radius) + ")" + hint);
      }
    }
    if (first || k.substeps > c.check.substeps || (k.substeps == c.check.substeps && k.mode_error > c.check.mode_error))
      c.check = k;
    first = false;
  }
  c.substeps = c.check.substeps;
  return c;
}

std::string prediction_model_note(const PredictionModelChoice& c, double dt) {
  if (c.automatic && c.substeps == 1) return "";
  if (!c.automatic && c.check.mode_error <= kModeErrorTolerance) return "";
  std::string s = "prediction model: " + std::to_string(c.substeps) + " Euler sub-step" + (c.substeps == 1 ? "" : "s") +
                  " per period (" + (c.automatic ? "auto" : "model_substeps") + "; " + numbers(c.check, dt) + ")";
  if (!c.automatic && c.check.mode_error > kModeErrorTolerance)
    s += ": inaccurate on this line (mode error above " + check::fmt(kModeErrorTolerance) +
         "); model_substeps = 0 (auto) chooses an accurate count";
  return s;
}

}  // namespace r2r::io
