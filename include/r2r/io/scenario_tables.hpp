#pragma once
// [reference] and [initial] given outside a scenario file (Python's sc.reference.v0 = ..., sc.initial
// = {...}, issue 17): TOML text holding those tables, read onto a Scenario by the scenario file's own
// readers (the schedule grammar of docs/scenarios.md "[reference]", the initial state's rules), so a
// value set there follows the same rule as the file's key.
#include <string>

#include "r2r/simulation.hpp"

namespace r2r::io {

/// Reads the [reference] and [initial] tables of `toml_text` onto `sc` (N = sc.line.n()) with the
/// scenario file's readers: a [reference] key given replaces sc.v0 or sc.tension (the other keeps its
/// value); an [initial] table given replaces sc.x0 as a whole (T and v, or none: the equilibrium).
/// Another table or key is refused. Does not validate the whole scenario (Scenario::validate).
/// ConfigError "file:line: key: rule" (file names the text).
void read_reference_initial(const std::string& toml_text, const std::string& file, Scenario& sc);

}  // namespace r2r::io
