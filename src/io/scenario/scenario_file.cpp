#include "r2r/io/scenario_file.hpp"
#include "r2r/io/scenario_tables.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "r2r/error.hpp"
#include "scenario/line_effects_config.hpp"
#include "scenario/line_layout_config.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/quality_config.hpp"
#include "r2r/io/section_values.hpp"
#include "r2r/io/input_file.hpp"
#include "r2r/io/limits.hpp"
#include "r2r/memory_estimate.hpp"
#include "settings/cost_config.hpp"
#include "settings/schema.hpp"
#include "toml/toml_reader.hpp"

namespace r2r::io {

namespace {

// Controller/cost sections are read by the controller factory (controllers.cpp); parse_scenario
// validates them all at load (validate_controller_sections), whichever command runs.
using limits::kMaxSteps;

LineParams read_line(TableReader& r, int n, const LineParams* base) {
  LineParams p = base ? *base : LineParams::paper(n);
  read_keys(r, line_keys(), n, p);  // E, A, L, R, J, f, b (settings/scenario_keys.cpp)
  if (r.has("EA")) {
    // E*A given directly: store it as E with A = 1.
    if (r.has("E") || r.has("A")) r.fail("EA", "give either EA or E and A, not both");
    p.E = r.numbers("EA", n, 0.0, Rule::kPositive);
    p.A.assign(static_cast<std::size_t>(n), 1.0);
  }
  return p;
}

// field: how messages name the value ("reference.v0", "entry 3"); sched_field: the full name
// the Schedule's own rules use (e.g. "reference.tension[3]"), so those messages name it once.
Schedule read_schedule(TableReader& parent, std::string_view key, const toml::node* n, const std::string& field,
                       const std::string& sched_field) {
  if (auto i = n->as_integer()) return Schedule(static_cast<double>(i->get()));
  if (auto f = n->as_floating_point()) {
    if (!std::isfinite(f->get())) parent.fail_node(n, key, field + " must be finite");
    return Schedule(f->get());
  }
  const auto* t = n->as_table();
  if (!t) parent.fail_node(n, key, field + " must be a number or a schedule table {times, values} or {step_at, from, to}");
  TableReader r(*t, parent.file(), parent.field(key));
  try {
    if (r.has("step_at")) {
      const double at = r.number("step_at");
      const double from = r.number("from");
      const double to = r.number("to");
      r.finish();
      return Schedule::step(at, from, to);
    }
    auto times = r.number_array("times");
    auto values = r.number_array("values");
    if (!times || !values) parent.fail_node(n, key, field + " needs both 'times' and 'values' (or step_at, from, to)");
    r.finish();
    return Schedule(*times, *values, sched_field);
  } catch (const ConfigError& e) {
    const std::string msg = e.what();
    if (msg.rfind(parent.file(), 0) == 0) throw;
    if (msg.rfind(sched_field, 0) == 0) {
      // The Schedule's message already names the field: prefix file:line only.
      std::string where = parent.file();
      if (n->source().begin.line > 0) where += ":" + std::to_string(n->source().begin.line);
      throw ConfigError(where + ": " + msg);
    }
    parent.fail_node(n, key, msg);
  }
}

// [reference]'s keys given in `ref` onto sc (a key not given keeps sc's value; sc.tension has N
// entries): the file's reader and read_reference_initial's (Python's sc.reference).
void read_reference(TableReader& ref, int n, Scenario& sc) {
  if (const toml::node* v0 = ref.node("v0")) sc.v0 = read_schedule(ref, "v0", v0, "reference.v0", "reference.v0");
  if (const toml::node* tn = ref.node("tension")) {
    if (const auto* arr = tn->as_array()) {
      if (static_cast<int>(arr->size()) != n)
        ref.fail_node(tn, "tension", "must have " + std::to_string(n) + " entries, one per span (got " +
                                           std::to_string(arr->size()) + ")");
      for (std::size_t i = 0; i < arr->size(); ++i)
        sc.tension[i] = read_schedule(ref, "tension", arr->get(i), "entry " + std::to_string(i + 1),
                                      "reference.tension[" + std::to_string(i + 1) + "]");
    } else {
      const Schedule s = read_schedule(ref, "tension", tn, "value", "reference.tension");
      sc.tension.assign(static_cast<std::size_t>(n), s);
    }
  }
  ref.finish();
}

// An [initial] table onto sc: sc.x0 given (T and v) or none (the equilibrium at t = 0).
void read_initial(TableReader& init, int n, Scenario& sc) {
  const std::string mode = init.string("state", "equilibrium", {"equilibrium", "given"});
  if (mode == "given" || init.has("T") || init.has("v")) {
    const auto T = init.numbers("T", n, 0.0, Rule::kNonNegative);
    const auto v = init.numbers("v", n, 0.0, Rule::kAny);
    if (!init.has("T") || !init.has("v")) init.fail(init.has("T") ? "v" : "T", "is required when the initial state is given (give both T and v)");
    Eigen::VectorXd x0(2 * n);
    for (int i = 0; i < n; ++i) {
      x0[i] = T[static_cast<std::size_t>(i)];
      x0[n + i] = v[static_cast<std::size_t>(i)];
    }
    sc.x0 = x0;
  } else {
    sc.x0.reset();
  }
  init.finish();
}

toml::table parse_toml(const std::string& text, const std::string& name) {
  try {
    return toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << name << ":" << e.source().begin.line << ":" << e.source().begin.column << ": TOML syntax error: "
       << e.description();
    throw ConfigError(os.str());
  }
}

Scenario read_document(const toml::table& doc, const std::string& file) {
  TableReader top(doc, file, "");
  Scenario sc;
  sc.name = top.string("name", std::filesystem::path(file).stem().string(), {});
  top.string("description", "", {});
  for (const auto& s : controller_sections()) (void)top.node(s);  // section_values.hpp
  // [paper] is reserved: a table with no keys (r2r paper takes its settings from flags).
  if (auto paper = top.table("paper")) paper->finish();

  // [line]
  int n = 6;
  std::optional<TableReader> line = top.table("line");
  if (line) {
    n = static_cast<int>(line->integer("n", 6, 1, limits::kMaxSpans));
    sc.line = read_line(*line, n, nullptr);
    line->finish();
  } else {
    sc.line = LineParams::paper(n);
  }

  // [simulation]
  if (auto sim = top.table("simulation")) {
    read_keys(*sim, simulation_keys(), n, sc);  // dt, duration, event_time, seed, preview
    if (sc.duration < sc.dt) sim->fail("duration", "must be >= dt");
    // Scenario::steps() rounds duration/dt to an int: bound it before it can overflow.
    if (sc.duration / sc.dt > kMaxSteps)
      sim->fail("duration", "duration/dt = " + check::fmt(sc.duration / sc.dt) + " steps, must be <= " +
                                check::fmt(kMaxSteps) + " (dt too small or duration too long)");
    sim->finish();
  }

  // [plant]
  if (auto pl = top.table("plant")) {
    read_keys(*pl, plant_keys(), n, sc.plant);  // integrator, substeps, noise
    if (auto pline = pl->table("line")) {
      sc.plant.params = read_line(*pline, n, &sc.line);
      pline->finish();
    }
    const double work = std::round(sc.duration / sc.dt) * sc.plant.substeps * n;
    if (work > limits::kMaxPlantWork)
      pl->fail("substeps", "steps x substeps x N = " + check::fmt(work) + " plant updates, must be <= " +
                               check::fmt(limits::kMaxPlantWork) + " (fewer substeps, a shorter run or a larger dt)");
    pl->finish();
  }

  // [effects] (line effects, docs/model.md; read in line_effects_config.cpp)
  if (auto fx = top.table("effects")) {
    read_line_effects(*fx, n, sc.plant.effects);
    fx->finish();
  }

  // [reference]
  sc.tension.assign(static_cast<std::size_t>(n), Schedule(30.0));
  if (auto ref = top.table("reference")) read_reference(*ref, n, sc);
  else top.fail("reference", "is required (tension set-points and v0)");

  // [layout] (line layouts, docs/model.md "Line layouts"; read in line_layout_config.cpp)
  if (auto ly = top.table("layout")) {
    read_line_layout(*ly, n, sc.tension, sc.plant.effects, sc.plant.layout);
    ly->finish();
  }

  // [initial]
  if (auto init = top.table("initial")) read_initial(*init, n, sc);
  top.finish();

  // Memory the run implies (r2r::run_memory_bytes: the trajectory, its CSV text, the reference points).
  const double rows = std::round(sc.duration / sc.dt);
  const double run_bytes = run_memory_bytes(n, rows);
  if (run_bytes > limits::kMaxMemoryBytes)
    throw ConfigError(file + source_line(doc, "simulation.duration") + ": simulation.duration: the run needs about " +
                      check::fmt(std::ceil(run_bytes / 1e6)) + " MB for its trajectory and CSV (" +
                      check::fmt(std::round(sc.duration / sc.dt)) + " steps x " + std::to_string(5 * n + 4) +
                      " columns), must be <= " + check::fmt(std::ceil(limits::kMaxMemoryBytes / 1e6)) + " MB");

  try {
    sc.validate();
  } catch (const ConfigError& e) {
    throw_located(doc, file, e.what());
  }
  return sc;
}

}  // namespace

ScenarioFile parse_scenario(const std::string& text, const std::string& name) {
  // toml++ 3.3 (Debian) has a latent undefined-behaviour path on some invalid UTF-8: never hand
  // it any (docs/scenarios.md).
  if (const auto bad = find_invalid_utf8(text))
    throw ConfigError(name + ":" + std::to_string(bad->line) + ":" + std::to_string(bad->column) +
                      ": not valid UTF-8 text (scenario files must be UTF-8)");
  if (text.find('\0') != std::string::npos) {
    const std::size_t at = text.find('\0');
    const std::size_t line = 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
    throw ConfigError(name + ":" + std::to_string(line) + ": contains a NUL byte (scenario files must be text)");
  }
  const toml::table doc = parse_toml(text, name);
  ScenarioFile f;
  f.path = name;
  f.scenario = read_document(doc, name);
  f.controllers = read_controller_settings(doc, name, f.scenario);
  f.text = text;
  validate_controller_sections(f);
  f.scenario.band = f.controllers.quality.band;  // the band the run is judged by (band.hpp)
  return f;
}

void read_reference_initial(const std::string& toml_text, const std::string& file, Scenario& sc) {
  const toml::table doc = parse_toml(toml_text, file);
  TableReader top(doc, file, "");
  const int n = sc.line.n();
  if (sc.tension.size() != static_cast<std::size_t>(n))
    throw ConfigError(file + ": the scenario has " + std::to_string(sc.tension.size()) + " tension schedules for " +
                      std::to_string(n) + " spans");
  if (auto ref = top.table("reference")) read_reference(*ref, n, sc);
  if (auto init = top.table("initial")) read_initial(*init, n, sc);
  top.finish();
}

ScenarioFile with_run_seed(ScenarioFile file, std::uint64_t seed) {
  file.scenario.plant.seed = seed;
  file.run_seed = seed;
  return file;
}

ScenarioFile load_scenario(const std::string& path) {
  return parse_scenario(read_input_file(path, kMaxScenarioBytes, "scenario file"), check::printable(path));
}

}  // namespace r2r::io
