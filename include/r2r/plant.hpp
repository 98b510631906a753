#pragma once
// The simulated line ("plant"): integrates eqs. (1)-(2) possibly more finely than the
// controllers' discrete model, possibly with different parameters (model mismatch).
#include <Eigen/Dense>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "r2r/line.hpp"
#include "r2r/line_effects.hpp"
#include "r2r/line_layout.hpp"

namespace r2r {

struct EffectsState;  // include/r2r/effects_model.hpp

enum class Integrator {
  kEuler,  ///< Euler-Maruyama; with substeps = 1 exactly eqs. (3)-(5)
  kRk4,    ///< classic RK4 for the drift per sub-step, plus the additive noise increment
};

struct PlantOptions {
  Integrator integrator = Integrator::kEuler;
  int substeps = 1;          ///< sub-steps per control period (>= 1)
  bool noise = true;         ///< the b_i dw_i term of eq. (2)
  std::uint64_t seed = 1;    ///< noise seed (Philox key); same seed -> same noise, any controller
  std::optional<LineParams> params;  ///< plant parameters if they differ from the model's
  LineEffects effects;               ///< real-line effects (all off by default: eqs. 1-2 exactly)
  LineLayout layout;                 ///< line layouts (all off by default; docs/model.md "Line layouts")
  void validate() const;
};

/// Standard normal draws from a counter-based generator (Philox4x32-10), keyed by
/// (seed, stream) and counted by (a, b, c): reproducible and independent of call order.
double philox_normal(std::uint64_t seed, std::uint32_t stream, std::uint32_t a, std::uint32_t b,
                     std::uint32_t c);

namespace detail {
class EffectsPlant;
}

class Plant {
 public:
  Plant(const LineParams& model_params, PlantOptions options);
  ~Plant();
  Plant(Plant&&) noexcept;
  Plant& operator=(Plant&&) noexcept;
  void reset(const Eigen::VectorXd& x0);
  /// The true physical state [T, v] (with slack on: T = max(0, virtual tension)).
  const Eigen::VectorXd& state() const;
  /// What the controllers see: state() plus load-cell noise and encoder quantisation (if on).
  const Eigen::VectorXd& measured() const;
  /// [m] the rewind roll's current radius (measured by the winder's diameter calculation); 0 if none.
  double rewind_radius() const;
  /// [rad/s] measured motor speeds of the backlash rollers where [effects.backlash] motor_encoder
  /// = true (quantised like the roller's encoder when it has counts), else empty.
  const Eigen::VectorXd& measured_motor_speed() const;
  /// The TRUE hidden states of the line effects at the start of the period (the virtual tensions,
  /// the applied torque, the rewind radius, the backlash motor speeds and twists): what a
  /// "+oracle" controller reads (ControlInput::plant_effects). False (out untouched) without effects.
  bool true_effects(EffectsState& out) const;
  /// Advances one control period dt with torque u held and unwind speed v0 held.
  /// Step k's noise is drawn from counters (k, substep, roller).
  void advance(const Eigen::VectorXd& u, double v0, double dt);
  /// The set-points the layouts' local loops follow from now on (the line's PLC hands them to the
  /// drives): tension T_ref (size N; the unwind's loop reads T_ref[0], the rewind's T_ref[N-1]) and
  /// speeds v_ref (size N; the lead roll reads v_ref[j]). Until called they hold the state of reset().
  /// No effect without a layout.
  void set_layout_reference(const Eigen::VectorXd& T_ref, const Eigen::VectorXd& v_ref);
  /// Names of the layouts' outputs ("dancer_x", "unwind_v", ...; empty without a layout) and
  /// their current values (layout_outputs(), same order): docs/model.md "Line layouts".
  std::vector<std::string> layout_output_names() const;
  Eigen::VectorXd layout_outputs() const;
  long step_index() const { return k_; }
  const LineModel& model() const { return model_; }

 private:
  LineModel model_;
  PlantOptions opt_;
  std::unique_ptr<detail::EffectsPlant> fx_;  // non-null when opt_.effects.any() or opt_.layout.any()
  Eigen::VectorXd x_, k1_, k2_, k3_, k4_, tmp_;
  long k_ = 0;
};

}  // namespace r2r
