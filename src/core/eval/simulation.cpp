#include "r2r/simulation.hpp"

#include <chrono>
#include <cmath>

#include "r2r/effects_model.hpp"
#include "r2r/error.hpp"

namespace r2r {

void Scenario::validate() const {
  line.validate();
  band.validate("quality.band", line.n());
  check::positive("simulation.dt", dt);
  check::positive("simulation.duration", duration);
  if (duration < dt) check::fail("simulation.duration", duration, "must be >= dt = " + check::fmt(dt));
  if (duration / dt > 1e7)
    check::fail("simulation.duration", duration, "must be at most 1e7 control periods (dt = " + check::fmt(dt) + ")");
  check::finite("simulation.event_time", event_time);
  // The metrics window starts at the first sample t_k = k dt >= event_time (docs/metrics.md, with
  // the same 1e-6 dt tolerance): it must hold at least one sample, so event_time must lie in
  // [0, t_last], t_last = (steps - 1) dt < duration.
  {
    const double t_last = (steps() - 1) * dt;
    if (!(event_time >= 0.0) || event_time > t_last + 1e-6 * dt)
      check::fail("simulation.event_time", event_time,
                  "must be >= 0 and <= the last sample time (steps - 1) * dt = " + check::fmt(t_last) +
                      " s (before duration = " + check::fmt(duration) +
                      " s), so the metrics window after the event holds at least one sample");
  }
  plant.validate();
  plant.effects.validate(line.n());
  if (plant.params && plant.params->n() != line.n())
    throw ConfigError("plant.line: has N = " + std::to_string(plant.params->n()) +
                      " spans, must match line (N = " + std::to_string(line.n()) + ")");
  // What the effects derive with the plant's line and the control period (the state's rules).
  plant.effects.validate(plant.params ? *plant.params : line, dt);  // params validated by plant.validate()
  if (plant.layout.any()) plant.layout.validate(plant.params ? *plant.params : line, plant.effects);
  const Reference ref = reference();  // checks the schedule count
  ref.validate(duration);
  if (x0) {
    if (x0->size() != 2 * line.n())
      throw ConfigError("initial: state has " + std::to_string(x0->size()) + " entries, must have 2N = " +
                        std::to_string(2 * line.n()));
    const LineModel model(line);
    if (!state_is_valid(model, *x0))
      throw ConfigError("initial: state must be finite with 0 <= |T_i| < E*A and |v_i| < 1e3 m/s");
  }
}

int Scenario::steps() const { return static_cast<int>(std::lround(duration / dt)); }

Reference Scenario::reference() const { return Reference(LineModel(line), tension, v0); }

Eigen::VectorXd Scenario::initial_state() const {
  if (x0) return *x0;
  return reference().at(0.0).x();
}

Scenario paper_tension_step() {
  Scenario sc;
  sc.name = "paper-tension-step";
  sc.line = LineParams::paper(6);
  sc.tension = {Schedule(28.0), Schedule(36.0), Schedule::step(0.5, 20.0, 44.0),
                Schedule(40.0), Schedule(24.0), Schedule(32.0)};
  sc.v0 = Schedule(0.01);
  sc.event_time = 0.5;
  return sc;
}

Scenario paper_speed_up() {
  Scenario sc;
  sc.name = "paper-speed-up";
  sc.line = LineParams::paper(6);
  sc.tension.assign(6, Schedule(30.0));
  sc.v0 = Schedule::step(0.5, 0.01, 0.10);
  sc.event_time = 0.5;
  return sc;
}

namespace {

Trajectory make_trajectory(int n, int steps) {
  Trajectory tr;
  tr.n = n;
  tr.t.resize(static_cast<std::size_t>(steps));
  tr.v0.resize(static_cast<std::size_t>(steps));
  tr.x.resize(steps, 2 * n);
  tr.u.resize(steps, n);
  tr.x_ref.resize(steps, 2 * n);
  tr.compute_time_s.assign(static_cast<std::size_t>(steps), 0.0);
  tr.status.assign(static_cast<std::size_t>(steps), ControlStatus::kOk);
  return tr;
}

// Drives the plant: at step k the callback returns the torque for [t_k, t_k + dt).
template <class TorqueFn>
Trajectory drive(const Scenario& sc, TorqueFn&& torque_at) {
  sc.validate();
  const Reference ref = sc.reference();
  const int n = sc.line.n();
  const int steps = sc.steps();
  Plant plant(sc.line, sc.plant);
  plant.reset(sc.initial_state());
  Trajectory tr = make_trajectory(n, steps);
  tr.layout_names = plant.layout_output_names();  // empty without a layout (docs/model.md "Line layouts")
  if (!tr.layout_names.empty()) tr.layout.resize(steps, static_cast<Eigen::Index>(tr.layout_names.size()));
  for (int k = 0; k < steps; ++k) {
    const double t = k * sc.dt;
    const ReferencePoint rp = ref.at(t);
    tr.t[static_cast<std::size_t>(k)] = t;
    tr.v0[static_cast<std::size_t>(k)] = rp.v0;
    tr.x.row(k) = plant.state().transpose();
    tr.x_ref.row(k) = rp.x().transpose();
    // Controllers see the measurement (= the state unless measurement effects are on).
    const Eigen::VectorXd u = torque_at(k, t, plant.measured(), rp, tr, plant);
    tr.u.row(k) = u.transpose();
    if (!tr.layout_names.empty()) {
      plant.set_layout_reference(rp.T, rp.v);
      tr.layout.row(k) = plant.layout_outputs().transpose();
    }
    plant.advance(u, rp.v0, sc.dt);
  }
  return tr;
}

}  // namespace

Trajectory simulate_open_loop(const Scenario& sc, const TorqueSchedule& torque) {
  const int n = sc.line.n();
  return drive(sc, [&](int, double t, const Eigen::VectorXd&, const ReferencePoint& rp, Trajectory&, const Plant&) {
    if (!torque) return Eigen::VectorXd(rp.u_eq);
    Eigen::VectorXd u = torque(t);
    if (u.size() != n)
      throw ConfigError("torque schedule: has " + std::to_string(u.size()) + " columns, must have N = " +
                        std::to_string(n));
    return u;
  });
}

Trajectory run_closed_loop(const Scenario& sc, Controller& controller) {
  sc.validate();
  // A controller built for another line (n() = 0: a Python controller that declares no n).
  if (const int cn = controller.n(); cn >= 1 && cn != sc.line.n())
    throw ConfigError("controller: has N = " + std::to_string(cn) + " rollers, the scenario has N = " +
                      std::to_string(sc.line.n()));
  const Reference ref = sc.reference();
  const int h = std::max(1, controller.horizon());
  const int steps = sc.steps();
  // Reference points for every step plus the horizon, computed once (step() must not allocate).
  std::vector<ReferencePoint> all(static_cast<std::size_t>(steps + h));
  for (int k = 0; k < steps + h; ++k) all[static_cast<std::size_t>(k)] = ref.at(k * sc.dt);
  std::vector<ReferencePoint> window(static_cast<std::size_t>(h), all.front());
  controller.reset();
  Eigen::VectorXd x, motor_speed;
  EffectsState truth;  // the plant's hidden states ("+oracle" reads them; sized once)
  return drive(sc, [&](int k, double t, const Eigen::VectorXd& state, const ReferencePoint&, Trajectory& tr,
                             const Plant& plant) {
    for (int i = 0; i < h; ++i) {
      // Preview: the schedule's future; otherwise the current set-point held over the horizon
      // (time stamps still advance).
      const ReferencePoint& src = all[static_cast<std::size_t>(sc.preview ? k + i : k)];
      ReferencePoint& dst = window[static_cast<std::size_t>(i)];
      dst = src;
      dst.t = (k + i) * sc.dt;
    }
    x = state;
    ControlInput in;
    in.t = t;
    in.x = &x;
    in.reference = window;
    in.rewind_radius = plant.rewind_radius();
    // The motor encoders ([effects.backlash] motor_encoder) and the plant's true hidden states,
    // which only a "+oracle" controller reads (ControlInput::plant_effects).
    if (plant.measured_motor_speed().size() > 0) {
      motor_speed = plant.measured_motor_speed();
      in.motor_speed = &motor_speed;
    }
    if (plant.true_effects(truth)) in.plant_effects = &truth;
    const auto t0 = std::chrono::steady_clock::now();
    const ControlOutput& out = controller.step(in);
    const auto t1 = std::chrono::steady_clock::now();
    tr.compute_time_s[static_cast<std::size_t>(k)] = std::chrono::duration<double>(t1 - t0).count();
    tr.status[static_cast<std::size_t>(k)] = out.status;
    return Eigen::VectorXd(out.u);
  });
}

}  // namespace r2r
