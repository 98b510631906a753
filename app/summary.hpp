#pragma once
#include <ostream>
#include <string>

#include "r2r/simulation.hpp"

namespace r2r::app {
/// A short per-span summary of a run: final tension error, max |error| after the event.
void print_summary(std::ostream& os, const Scenario& sc, const Trajectory& tr, const std::string& label);
}
