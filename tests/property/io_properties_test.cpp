// Round trips of the file formats (src/io/output/csv.cpp, src/io/scenario/scenario_writer.cpp,
// src/io/scenario/scenario_file.cpp): a trajectory written as CSV reads back bit for bit (every double,
// also -0, subnormals, extremes, inf and NaN), its t,u columns read back through the torque-CSV
// reader; a scenario written as TOML parses back to the same scenario, and writing that again
// gives the same text.
#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "csv_cells.hpp"
#include "property/property_util.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/scenario_writer.hpp"
#include "r2r/simulation.hpp"

namespace {

using namespace r2r::prop;  // the generators of property_util.hpp (coin, int_in, uniform, ...)

/// Any double: ordinary, huge, tiny, subnormal, +-0, +-inf, NaN; finite only if `finite`.
double any_double(bool finite) {
  const int kind = int_in(0, finite ? 7 : 9);
  const double sign = coin() ? 1.0 : -1.0;
  switch (kind) {
    case 0: return sign * 0.0;
    case 1: return sign * std::numeric_limits<double>::denorm_min() * int_in(1, 1000);
    case 2: return sign * std::numeric_limits<double>::max() * uniform(0.5, 1.0);
    case 3: return sign * std::pow(10.0, uniform(-320.0, 308.0));
    case 4: return sign * std::ldexp(static_cast<double>(r2r::prop::draw<std::int64_t>(0, 1LL << 53)), int_in(-1074, 971));
    case 8: return sign * std::numeric_limits<double>::infinity();
    case 9: return std::numeric_limits<double>::quiet_NaN() * sign;
    default: return uniform(-100.0, 100.0) + uniform(0.0, 1.0) * 1e-7;
  }
}

bool same_double(double a, double b) {
  if (std::isnan(a) || std::isnan(b)) return std::isnan(a) && std::isnan(b);
  return std::memcmp(&a, &b, sizeof a) == 0;  // also tells -0 from +0
}

double parse(const std::string& cell) {
  double v = 0.0;
  const auto res = std::from_chars(cell.data(), cell.data() + cell.size(), v);
  RC_ASSERT(res.ec == std::errc());
  RC_ASSERT(res.ptr == cell.data() + cell.size());
  return v;
}

R2R_PROPERTY(PropertyIo, TrajectoryCsvRoundTripsEveryDouble, 200, ()) {
  const int n = int_in(1, 4), steps = int_in(1, 12);
  r2r::Trajectory tr;
  tr.n = n;
  tr.x.resize(steps, 2 * n);
  tr.u.resize(steps, n);
  tr.x_ref.resize(steps, 2 * n);
  double t = any_double(true);
  for (int k = 0; k < steps; ++k) {
    if (k > 0 && coin()) t = std::nextafter(t + (coin() ? 0.0 : std::abs(uniform(0.0, 1.0)) * (1.0 + std::abs(t))), INFINITY);
    if (!std::isfinite(t)) t = std::numeric_limits<double>::max();
    tr.t.push_back(t);
    tr.v0.push_back(any_double(false));
    for (int j = 0; j < 2 * n; ++j) tr.x(k, j) = any_double(false);
    for (int j = 0; j < n; ++j) tr.u(k, j) = any_double(true);  // finite: also a torque CSV
    for (int j = 0; j < 2 * n; ++j) tr.x_ref(k, j) = any_double(false);
    tr.compute_time_s.push_back(std::abs(any_double(true)));
    tr.status.push_back(static_cast<r2r::ControlStatus>(int_in(0, 4)));
  }
  r2r::io::CsvOptions opt;
  opt.closed_loop_columns = coin();
  const std::string text = r2r::io::trajectory_csv(tr, opt);
  std::istringstream in(text);
  std::string line;
  RC_ASSERT(static_cast<bool>(std::getline(in, line)));
  RC_ASSERT(line == r2r::io::trajectory_header(n, opt));
  const std::vector<std::string> header = r2r::test::split_csv_line(line);
  std::vector<std::string> torque_csv_rows;
  for (int k = 0; k < steps; ++k) {
    RC_ASSERT(static_cast<bool>(std::getline(in, line)));
    const std::vector<std::string> cells = r2r::test::split_csv_line(line);
    RC_ASSERT(cells.size() == header.size());
    std::size_t c = 0;
    RC_ASSERT(same_double(parse(cells[c++]), tr.t[static_cast<std::size_t>(k)]));
    RC_ASSERT(same_double(parse(cells[c++]), tr.v0[static_cast<std::size_t>(k)]));
    for (int j = 0; j < 2 * n; ++j) RC_ASSERT(same_double(parse(cells[c++]), tr.x(k, j)));
    std::string row = cells[0];
    for (int j = 0; j < n; ++j) {
      row += "," + cells[c];
      RC_ASSERT(same_double(parse(cells[c++]), tr.u(k, j)));
    }
    for (int j = 0; j < 2 * n; ++j) RC_ASSERT(same_double(parse(cells[c++]), tr.x_ref(k, j)));
    if (opt.closed_loop_columns) {
      RC_ASSERT(same_double(parse(cells[c++]), tr.compute_time_s[static_cast<std::size_t>(k)]));
      RC_ASSERT(cells[c++] == r2r::to_string(tr.status[static_cast<std::size_t>(k)]));
    }
    RC_ASSERT(c == cells.size());
    torque_csv_rows.push_back(row);
  }
  RC_ASSERT(!std::getline(in, line));

  // The t,u columns as a torque schedule: the reader gives back the same doubles.
  std::string tcsv = "t";
  for (int i = 1; i <= n; ++i) tcsv += ",u" + std::to_string(i);
  tcsv += "\n";
  for (const auto& r : torque_csv_rows) tcsv += r + "\n";
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("r2r-property-torque-" + std::to_string(::getpid()) + ".csv");
  {
    std::ofstream f(path);
    f << tcsv;
  }
  const r2r::io::TorqueTable tab = r2r::io::read_torque_csv(path.string(), n);
  std::filesystem::remove(path);
  RC_ASSERT(static_cast<int>(tab.t.size()) == steps);
  for (int k = 0; k < steps; ++k) {
    RC_ASSERT(same_double(tab.t[static_cast<std::size_t>(k)], tr.t[static_cast<std::size_t>(k)]));
    for (int j = 0; j < n; ++j) RC_ASSERT(same_double(tab.u[static_cast<std::size_t>(k)][j], tr.u(k, j)));
  }
}

// ---- scenarios ----

/// A scenario name: printable ASCII, quotes and backslashes, control characters, UTF-8.
std::string random_name() {
  static const std::vector<std::string> pieces = {"a", "Z", "0", " ", "-", "_", "\"", "\\", "'", "#", "=", "[", "]",
                                                  "\t", "\n", "\r", "\x01", "\x1f", "\x7f", "\xc3\xa9", "\xe2\x86\x92",
                                                  "\xf0\x9f\x99\x82", "{", "}", ","};
  std::string s;
  const int len = int_in(0, 12);
  for (int i = 0; i < len; ++i) s += pieces[static_cast<std::size_t>(int_in(0, static_cast<int>(pieces.size()) - 1))];
  return s;
}

/// A schedule: a constant, a step, or breakpoints (non-decreasing times, repeats = jumps).
r2r::Schedule random_schedule(double lo, double hi, double t_end) {
  switch (int_in(0, 2)) {
    case 0: return r2r::Schedule(uniform(lo, hi));
    case 1: return r2r::Schedule::step(uniform(0.0, t_end), uniform(lo, hi), uniform(lo, hi));
    default: {
      const int k = int_in(1, 5);
      std::vector<double> t, v;
      double time = uniform(0.0, t_end / 2);
      for (int i = 0; i < k; ++i) {
        if (i > 0 && !coin()) time += uniform(0.0, t_end / 4);
        t.push_back(time);
        v.push_back(uniform(lo, hi));
      }
      return r2r::Schedule(t, v);
    }
  }
}

bool same_line(const r2r::LineParams& a, const r2r::LineParams& b) {
  return a.E == b.E && a.A == b.A && a.L == b.L && a.R == b.R && a.J == b.J && a.f == b.f && a.b == b.b;
}

bool same_schedule(const r2r::Schedule& a, const r2r::Schedule& b) {
  // A constant is written as one number (one point at t = 0); a schedule of equal values too.
  const auto constant = [](const r2r::Schedule& s) { return s.min_value() == s.max_value(); };
  if (constant(a) || constant(b)) return constant(a) && constant(b) && a.min_value() == b.min_value();
  return a.times() == b.times() && a.values() == b.values();
}

R2R_PROPERTY(PropertyIo, ScenarioTomlRoundTrips, 200, ()) {
  const int n = int_in(1, 4);
  r2r::Scenario sc;
  sc.name = random_name();
  sc.line = r2r::prop::random_line(n);
  // Line parameters on any scale, written with 17 digits: not only the grid values.
  for (auto* v : {&sc.line.E, &sc.line.L, &sc.line.J})
    for (auto& x : *v) x *= 1.0 + uniform(0.0, 1.0) * 1e-9;
  if (coin())  // the same value everywhere: written as one number
    for (auto* v : {&sc.line.E, &sc.line.A, &sc.line.L, &sc.line.R, &sc.line.J, &sc.line.f, &sc.line.b})
      std::fill(v->begin(), v->end(), v->front());
  sc.dt = log_uniform(1e-4, 0.1);
  sc.duration = sc.dt * uniform(1.0, 500.0);
  sc.event_time = uniform(0.0, (sc.steps() - 1) * sc.dt);  // the metrics window holds a sample (Scenario::validate)
  sc.plant.seed = static_cast<std::uint64_t>(r2r::prop::draw<std::int64_t>(0, INT64_MAX));
  sc.preview = coin();
  sc.plant.integrator = coin() ? r2r::Integrator::kRk4 : r2r::Integrator::kEuler;
  sc.plant.substeps = int_in(1, 50);
  sc.plant.noise = coin();
  if (coin()) {
    r2r::LineParams pp = sc.line;
    if (coin()) pp.J[static_cast<std::size_t>(int_in(0, n - 1))] *= uniform(0.5, 2.0);
    sc.plant.params = pp;
  }
  const double ea = r2r::LineModel(sc.line).ea().minCoeff();
  sc.tension.clear();
  const r2r::Schedule shared = random_schedule(0.0, 0.02 * ea, sc.duration);
  const bool same = coin();
  for (int i = 0; i < n; ++i) sc.tension.push_back(same ? shared : random_schedule(0.0, 0.02 * ea, sc.duration));
  sc.v0 = random_schedule(0.0, 5.0, sc.duration);
  if (coin()) {
    Eigen::VectorXd x0(2 * n);
    for (int i = 0; i < n; ++i) {
      x0[i] = uniform(0.0, 0.5) * ea;
      x0[n + i] = uniform(-10.0, 10.0);
    }
    sc.x0 = x0;
  }
  sc.validate();

  const std::string text = r2r::io::scenario_to_toml(sc, coin() ? random_name() : "");
  const r2r::io::ScenarioFile f = r2r::io::parse_scenario(text, "roundtrip.toml");
  const r2r::Scenario& b = f.scenario;
  RC_ASSERT(b.name == sc.name);
  RC_ASSERT(same_line(b.line, sc.line));
  RC_ASSERT(b.dt == sc.dt);
  RC_ASSERT(b.duration == sc.duration);
  RC_ASSERT(b.event_time == sc.event_time);
  RC_ASSERT(b.plant.seed == sc.plant.seed);
  RC_ASSERT(b.preview == sc.preview);
  RC_ASSERT(b.plant.integrator == sc.plant.integrator);
  RC_ASSERT(b.plant.substeps == sc.plant.substeps);
  RC_ASSERT(b.plant.noise == sc.plant.noise);
  RC_ASSERT(same_line(b.plant.params.value_or(b.line), sc.plant.params.value_or(sc.line)));
  RC_ASSERT(same_schedule(b.v0, sc.v0));
  RC_ASSERT(b.tension.size() == sc.tension.size());
  for (std::size_t i = 0; i < sc.tension.size(); ++i) RC_ASSERT(same_schedule(b.tension[i], sc.tension[i]));
  RC_ASSERT(b.x0.has_value() == sc.x0.has_value());
  if (sc.x0) RC_ASSERT(*b.x0 == *sc.x0);
  // The same set-points at every instant (the reference the controllers see).
  const r2r::Reference ra = sc.reference(), rb = b.reference();
  for (int k = 0; k <= 8; ++k) {
    const double t = sc.duration * k / 8.0;
    RC_ASSERT(ra.at(t).T == rb.at(t).T);
    RC_ASSERT(ra.at(t).v0 == rb.at(t).v0);
  }
  // Writing the read scenario again gives the same document (up to the description).
  RC_ASSERT(r2r::io::scenario_to_toml(b) == r2r::io::scenario_to_toml(sc));
}

}  // namespace
