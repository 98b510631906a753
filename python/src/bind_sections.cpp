// The settings classes of the sections that are not one controller's own (issue 17 items 1 and 6):
// [controller] (SharedSettings), [cost], [quality], [estimator], every [effects.*] and every
// [layout.*]. Their attributes come from the key tables (table_properties over io::settings_fields,
// so a key added to a table is an attribute with no edit here); the fields behind keys a reader
// reads by hand, and the fields with no key, are bound by hand below. Scenario attributes that
// write through (sc.effects.slack, sc.cost, ...) are bind_scenario.cpp's; they take these classes.
#include <optional>
#include <string>
#include <vector>

#include "r2r/estimator.hpp"
#include "r2r/io/controller_settings.hpp"
#include "r2r/line_effects.hpp"
#include "r2r/line_layout.hpp"
#include "r2r/quality.hpp"
#include "settings.hpp"

namespace r2r::python {

namespace {

/// A class with one attribute per key of `section`'s table, the hand-bound fields `hand` adds, and
/// keyword construction, repr, copy and pickle (settings_class).
template <class S, class Hand>
py::class_<S> section_class(py::module_& m, const char* name, const std::string& section, const std::string& what,
                            Hand&& hand) {
  const std::string doc = what + ": one attribute per key of [" + section + "] (" + name +
                          "._table, `r2r keys " + section + "`),\nchecked with the key's rule on assignment. " + name +
                          "(**settings).";
  py::class_<S> c(m, name, doc.c_str());
  std::vector<std::string> fields = table_properties(c, name);
  hand(c, fields);
  settings_class(c, name, fields);
  return c;
}

}  // namespace

void bind_section_settings(py::module_& m) {
  named_enum(m, "Criterion", "The criterion a scenario is judged by ([quality] criterion; docs/where-mppi-wins.md).",
             {Criterion::kL1, Criterion::kBand, Criterion::kLimits, Criterion::kMax});

  section_class<io::SharedSettings>(m, "SharedSettings", "controller",
                                    "What every controller shares unless its own section says otherwise ([controller])",
                                    [](auto&, auto&) {});
  section_class<io::CostSettings>(
      m, "CostSettings", "cost", "The cost weights every controller reads ([cost]; q_l1, band, t_min, t_max: None = not given)",
      [](auto& c, auto& f) {
        using S = io::CostSettings;
        hand_field(c, f, "q_l1", &S::q_l1, "[N^-1] q_L1 given directly; None = q_l1_factor * Q_11 ([cost] q_l1)");
        hand_field(c, f, "band", &S::band, "[N] the TensionBand term's half-width; None = no band term ([cost] band)");
        hand_field(c, f, "t_min", &S::t_min, "[N] the TensionLimits term's lower limit; None = 0 ([cost] t_min)");
        hand_field(c, f, "t_max", &S::t_max, "[N] the TensionLimits term's upper limit; None = min E A ([cost] t_max)");
      });
  section_class<QualitySettings>(m, "QualitySettings", "quality", "How a run is judged ([quality])", [](auto& c, auto& f) {
    hand_field(c, f, "t_max", &QualitySettings::t_max, "[N] tear threshold (> t_min; [quality] t_max)");
    c.def("validate", &QualitySettings::validate);
  });
  section_class<EstimatorSettings>(
      m, "EstimatorSettings", "estimator", "The steady-state Kalman filter of +kf ([estimator])", [](auto& c, auto& f) {
        using S = EstimatorSettings;
        hand_field(c, f, "input_delay", &S::input_delay, "the time update uses the previous command (+kf over +drive)");
        hand_field(c, f, "riccati_iterations", &S::riccati_iterations, "cap of the Riccati doubling iterations");
        hand_field(c, f, "riccati_tolerance", &S::riccati_tolerance, "relative change of P that ends them");
        hand_field(c, f, "model_substeps", &S::model_substeps, "prediction model sub-steps per period ([controller])");
        c.def("validate", &S::validate, py::arg("n"));
      });

  section_class<SlackSettings>(m, "SlackSettings", "effects.slack", "Slack webs ([effects.slack])",
                               [](auto&, auto&) {});
  section_class<DriveSettings>(m, "DriveSettings", "effects.drive", "The drives' rate limit, lag and delay ([effects.drive])",
                               [](auto&, auto&) {});
  section_class<MeasurementSettings>(m, "MeasurementSettings", "effects.measurement",
                                     "Load-cell noise and encoder quantisation ([effects.measurement])", [](auto&, auto&) {});
  section_class<RewindSettings>(m, "RewindSettings", "effects.rewind", "A rewind roll whose radius grows ([effects.rewind])",
                                [](auto& c, auto& f) {
                                  hand_field(c, f, "radius", &RewindSettings::radius,
                                             "[m] R(0), the wound radius at the start (>= core_radius, <= 10; [effects.rewind] radius)");
                                });
  section_class<BacklashSettings>(m, "BacklashSettings", "effects.backlash", "Gear backlash on some rollers ([effects.backlash])",
                                  [](auto& c, auto& f) {
                                    hand_field(c, f, "rollers", &BacklashSettings::rollers,
                                               "1-based rollers with backlash, distinct, 1..N (empty = off; [effects.backlash] rollers)");
                                  });
  section_class<DancerSettings>(m, "DancerSettings", "layout.dancer", "A dancer arm on one span ([layout.dancer])",
                                [](auto& c, auto& f) {
                                  hand_field(c, f, "load", &DancerSettings::load,
                                             "[N] F, the arm's load (> 0; 0 in a file = 2 x the span's reference tension at t = 0; "
                                             "[layout.dancer] load)");
                                });
  section_class<UnwindSettings>(m, "UnwindSettings", "layout.unwind", "A tension-controlled unwind ([layout.unwind])",
                                [](auto& c, auto& f) {
                                  hand_field(c, f, "radius", &UnwindSettings::radius,
                                             "[m] R_0(0), the roll's radius at the start (>= core_radius, <= 10; [layout.unwind] radius)");
                                });
  section_class<RewindLoopSettings>(m, "RewindLoopSettings", "layout.rewind", "A tension-controlled rewind ([layout.rewind])",
                                    [](auto&, auto&) {});
  section_class<LeadRollSettings>(m, "LeadRollSettings", "layout.lead", "A lead (nip) roll in speed mode ([layout.lead])",
                                  [](auto&, auto&) {});
}

}  // namespace r2r::python
