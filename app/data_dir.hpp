#pragma once
// Where the installed tool's data lies (scenarios/, suites/, scripts/): `r2r paper` finds its suite
// and the study's plot script there.
#include <string>

namespace r2r::app {

/// The data directory of the installed tool (holding scenarios/, suites/, scripts/), found from
/// the executable's location: <prefix>/share/r2r beside <prefix>/bin, or the source tree of a
/// build-tree executable. "" when neither exists.
std::string data_dir();

/// <data_dir>/scripts/plot_paper.py ("" without a data directory): StudyOptions::plot_script.
std::string plot_script();

}  // namespace r2r::app
