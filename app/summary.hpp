#pragma once
#include <ostream>
#include <string>

#include "r2r/controller.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/section_values.hpp"
#include <vector>
#include "r2r/simulation.hpp"

namespace r2r::app {
/// The help of the --band flag (r2r run, r2r wins).
inline constexpr const char* kBandFlagHelp =
    "Tolerance band per span, replacing the scenario's [quality] band and band_unit (convergence time, time "
    "outside the band, the band criterion and its MPPI term): 0.5 [N], 2% (of each set-point), 0.5,1,1 (one per "
    "span) or 1,2,2%";
/// The --set items ("[section.]key=value", value as TOML) for controller kind `kind`.
std::vector<io::SectionValue> parse_set_flags(const std::vector<std::string>& items, const io::ControllerKind& kind);
/// Parses --band (r2r::parse_band) and makes it the scenario's band; ConfigError naming --band.
void set_band(io::ScenarioFile& f, const std::string& text);

/// A short per-span summary of a run (the paper's metrics after the event), then one "note:" line
/// per finding of r2r::run_findings (weight collapse, deadline misses, torque saturation against
/// `limits`, ...) with its remedy.
void print_summary(std::ostream& os, const Scenario& sc, const Trajectory& tr, const std::string& label,
                   const TorqueBounds& limits = {});
}
