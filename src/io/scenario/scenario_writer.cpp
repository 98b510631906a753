// Scenario -> TOML (include/r2r/io/scenario_writer.hpp).
#include "r2r/io/scenario_writer.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "r2r/error.hpp"
#include "settings/cost_config.hpp"
#include "toml/toml_text.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/io/section_values.hpp"
#include "r2r/line_generator.hpp"

namespace r2r::io {

namespace {

std::string num(double v) { return toml_text::number(v); }
using toml_text::quoted;

std::string array(const std::vector<double>& v) { return toml_text::per_span(v); }

std::string schedule(const Schedule& s) {
  const auto& t = s.times();
  const auto& v = s.values();
  bool constant = true;
  for (const double x : v) constant = constant && x == v.front();
  if (constant) return num(v.front());
  if (t.size() == 2 && t[0] == t[1])
    return "{ step_at = " + num(t[0]) + ", from = " + num(v[0]) + ", to = " + num(v[1]) + " }";
  std::string a = "{ times = [", b = "], values = [";
  for (std::size_t k = 0; k < t.size(); ++k) {
    a += (k ? ", " : "") + num(t[k]);
    b += (k ? ", " : "") + num(v[k]);
  }
  return a + b + "] }";
}

void line_table(std::ostringstream& os, const LineParams& p) {
  os << "E = " << array(p.E) << "\n"
     << "A = " << array(p.A) << "\n"
     << "L = " << array(p.L) << "\n"
     << "R = " << array(p.R) << "\n"
     << "J = " << array(p.J) << "\n"
     << "f = " << array(p.f) << "\n"
     << "b = " << array(p.b) << "\n";
}

/// The plant's [effects.*] sections (docs/scenarios.md, "Line effects"); nothing when all are off.
void effects_tables(std::ostringstream& os, const LineEffects& fx) {
  if (fx.slack.enabled) os << "\n[effects.slack]\nenabled = true\n";
  const DriveSettings& d = fx.drive;
  if (!d.rate_limit.empty() || !d.lag.empty() || d.delay) {
    os << "\n[effects.drive]\n";
    if (!d.rate_limit.empty()) os << "rate_limit = " << array(d.rate_limit) << "\n";
    if (!d.lag.empty()) os << "lag = " << array(d.lag) << "\n";
    os << "delay = " << (d.delay ? "true" : "false") << "\n";
  }
  const MeasurementSettings& m = fx.measurement;
  if (!m.tension_sigma.empty() || !m.encoder_counts.empty()) {
    os << "\n[effects.measurement]\n";
    if (!m.tension_sigma.empty()) os << "tension_sigma = " << array(m.tension_sigma) << "\n";
    if (!m.encoder_counts.empty()) os << "encoder_counts = " << array(m.encoder_counts) << "\n";
  }
  const RewindSettings& w = fx.rewind;
  if (w.enabled)
    os << "\n[effects.rewind]\nthickness = " << num(w.thickness) << "\ndensity = " << num(w.density)
       << "\nwidth = " << num(w.width) << "\ncore_radius = " << num(w.core_radius)
       << "\ncore_inertia = " << num(w.core_inertia) << "\nradius = " << num(w.radius) << "\n";
  const BacklashSettings& b = fx.backlash;
  if (b.enabled()) {
    os << "\n[effects.backlash]\nrollers = [";
    for (std::size_t i = 0; i < b.rollers.size(); ++i) os << (i ? ", " : "") << b.rollers[i];
    os << "]\ngap = " << num(b.gap) << "\nstiffness = " << num(b.stiffness) << "\ndamping = " << num(b.damping)
       << "\nmotor_fraction = " << num(b.motor_fraction) << "\n";
    if (b.motor_encoder) os << "motor_encoder = true\n";
  }
}

/// The plant's [layout.*] sections (docs/model.md, "Line layouts"); nothing when all are off.
void layout_tables(std::ostringstream& os, const LineLayout& ly) {
  const DancerSettings& d = ly.dancer;
  if (d.enabled())
    os << "\n[layout.dancer]\nspan = " << d.span << "\nmass = " << num(d.mass) << "\ndamping = " << num(d.damping)
       << "\nstiffness = " << num(d.stiffness) << "\nload = " << num(d.load) << "\ntravel = " << num(d.travel)
       << "\nposition = " << num(d.position) << "\n";
  const UnwindSettings& u = ly.unwind;
  if (u.enabled)
    os << "\n[layout.unwind]\nradius = " << num(u.radius) << "\ncore_radius = " << num(u.core_radius)
       << "\ncore_inertia = " << num(u.core_inertia) << "\nthickness = " << num(u.thickness)
       << "\ndensity = " << num(u.density) << "\nwidth = " << num(u.width) << "\nfriction = " << num(u.friction)
       << "\nbandwidth = " << num(u.bandwidth) << "\ndamping_ratio = " << num(u.damping_ratio) << "\nintegral_time = " << num(u.integral_time)
       << "\ntorque_max = " << num(u.torque_max) << "\n";
  const RewindLoopSettings& r = ly.rewind;
  if (r.enabled)
    os << "\n[layout.rewind]\nbandwidth = " << num(r.bandwidth) << "\ndamping_ratio = " << num(r.damping_ratio) << "\nintegral_time = " << num(r.integral_time)
       << "\ntorque_max = " << num(r.torque_max) << "\n";
  const LeadRollSettings& l = ly.lead;
  if (l.enabled())
    os << "\n[layout.lead]\nroller = " << l.roller << "\nbandwidth = " << num(l.bandwidth)
       << "\ntorque_max = " << num(l.torque_max) << "\n";
}

bool same_line(const LineParams& a, const LineParams& b) {
  return a.E == b.E && a.A == b.A && a.L == b.L && a.R == b.R && a.J == b.J && a.f == b.f && a.b == b.b;
}

}  // namespace

std::string scenario_to_toml(const Scenario& sc, const std::string& description, const std::string& extra_sections) {
  sc.validate();
  const int n = sc.line.n();
  std::ostringstream os;
  os << "name = " << quoted(sc.name) << "\n";
  if (!description.empty()) os << "description = " << quoted(description) << "\n";
  os << "\n[line]\nn = " << n << "\n";
  line_table(os, sc.line);
  os << "\n[simulation]\n"
     << "dt = " << num(sc.dt) << "\n"
     << "duration = " << num(sc.duration) << "\n"
     << "event_time = " << num(sc.event_time) << "\n"
     << "seed = " << sc.plant.seed << "\n"
     << "preview = " << (sc.preview ? "true" : "false") << "\n";
  if (sc.plant.seed > static_cast<std::uint64_t>(INT64_MAX))
    throw ConfigError("simulation.seed = " + std::to_string(sc.plant.seed) + ": must be <= 2^63-1 to be written as TOML");
  os << "\n[plant]\n"
     << "integrator = " << (sc.plant.integrator == Integrator::kRk4 ? "\"rk4\"" : "\"euler\"") << "\n"
     << "substeps = " << sc.plant.substeps << "\n"
     << "noise = " << (sc.plant.noise ? "true" : "false") << "\n";
  if (sc.plant.params && !same_line(*sc.plant.params, sc.line)) {
    os << "\n[plant.line]\n";
    line_table(os, *sc.plant.params);
  }
  effects_tables(os, sc.plant.effects);
  layout_tables(os, sc.plant.layout);
  os << "\n[reference]\nv0 = " << schedule(sc.v0) << "\n";
  bool same = true;
  for (const auto& s : sc.tension)
    same = same && s.times() == sc.tension.front().times() && s.values() == sc.tension.front().values();
  if (same) {
    os << "tension = " << schedule(sc.tension.front()) << "\n";
  } else {
    os << "tension = [\n";
    for (std::size_t i = 0; i < sc.tension.size(); ++i) os << "  " << schedule(sc.tension[i]) << ",\n";
    os << "]\n";
  }
  if (sc.x0) {
    std::vector<double> t(sc.x0->data(), sc.x0->data() + n), v(sc.x0->data() + n, sc.x0->data() + 2 * n);
    os << "\n[initial]\nstate = \"given\"\nT = " << array(t) << "\nv = " << array(v) << "\n";
  }
  if (!extra_sections.empty()) os << "\n" << extra_sections;
  return os.str();
}

void write_scenario_toml(const std::string& path, const Scenario& sc, const std::string& description,
                         const std::string& extra_sections) {
  write_file_atomic(path, scenario_to_toml(sc, description, extra_sections));
}

namespace {
/// Controller sections of a generated scenario: the paper scenarios' [cost] and [mppi], unchanged
/// per span. The cost is a sum over spans, so each span keeps the paper's trade-off between its
/// tension error and its roller's torque, and the total grows linearly with N (docs/scaling.md).
constexpr const char* kGeneratedControllerSections = R"(# ---- Controllers: the paper scenarios' settings, per span (docs/scaling.md).
[cost]
tension_max = 30.0        # [N]   Bryson scale for tension errors
tension_weight = 3.0e5    # -> Q_T = 333 N^-2 on every span
velocity_max = 0.01       # [m/s]
velocity_weight = 1.0     # -> Q_v = 1e4 (s/m)^2 on every roller
q_l1_factor = 100.0       # q_L1 = 100 Q_11 (section 5.1), used with --cost quadratic+l1

[mppi]
samples = 30000           # K (size it to the period with `r2r bench --budget-ms 10 -n N`)
horizon = 8               # control moves (Algorithm 1's H = 9)
lambda = 1.0
nu = 1.0
u_min = -50.0
u_max = 50.0
)";
}  // namespace


std::string generated_scenario_toml(const LineGeneratorSettings& s, double duration) {
  Scenario sc = generate_line(s);
  sc.duration = duration;
  // A run that ends before the event (t = 0.5 s) measures from t = 0: the metrics window must hold
  // a sample (Scenario::validate, simulation.event_time).
  if (sc.event_time > (sc.steps() - 1) * sc.dt) sc.event_time = 0.0;
  const std::string desc = "Generated: " + std::to_string(s.spans) + "-span heterogeneous line, " +
                           to_string(s.event) + " at t = 0.5 s, seed " + std::to_string(s.seed) + " (r2r scenario)";
  return scenario_to_toml(sc, desc, kGeneratedControllerSections);
}

std::string other_sections_toml(const ScenarioFile& file) {
  const toml::table doc = controller_document(file);
  toml::table rest;  // the controller sections: everything else is the Scenario's, written by scenario_to_toml
  for (const std::string& section : controller_sections())
    if (const toml::node* t = doc.get(section)) rest.insert(section, *t);
  if (rest.empty()) return "";
  std::ostringstream os;
  os << toml::toml_formatter{rest};
  return os.str();
}

}  // namespace r2r::io
