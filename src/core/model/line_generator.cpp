// Heterogeneous N-span scenarios (include/r2r/line_generator.hpp).
#include "r2r/line_generator.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "r2r/error.hpp"

namespace r2r {

namespace {

/// Uniform [0, 1) from the top 53 bits of one mt19937_64 draw (portable, unlike std distributions).
double unit(std::mt19937_64& g) { return static_cast<double>(g() >> 11) * 0x1.0p-53; }
double uniform(std::mt19937_64& g, double lo, double hi) { return lo + (hi - lo) * unit(g); }
/// Integer in [0, n) (n small: the modulo bias is below 2^-50).
int index_below(std::mt19937_64& g, int n) { return static_cast<int>(g() % static_cast<std::uint64_t>(n)); }

std::vector<double> around(std::mt19937_64& g, int n, double nominal) {
  std::vector<double> v(static_cast<std::size_t>(n));
  for (auto& x : v) x = nominal * uniform(g, 1.0 - kGeneratorSpread, 1.0 + kGeneratorSpread);
  return v;
}

double half_newton(std::mt19937_64& g, double lo, double hi) { return std::round(2.0 * uniform(g, lo, hi)) / 2.0; }

}  // namespace

const char* to_string(LineEvent e) { return e == LineEvent::tension_step ? "tension-step" : "speed-ramp"; }

Scenario generate_line(const LineGeneratorSettings& s) {
  check::at_least("generator.spans", static_cast<long>(s.spans), 1L);
  if (s.spans > kMaxGeneratedSpans)
    check::fail("generator.spans", s.spans, "must be <= " + std::to_string(kMaxGeneratedSpans));
  const int n = s.spans;
  // One stream per seed; the event does not change the line's parameters (same seed, same line).
  std::mt19937_64 g(s.seed * 0x9E3779B97F4A7C15ull + 0x5EEDull);
  const LineParams table2 = LineParams::paper(1);
  Scenario sc;
  sc.name = "line-n" + std::to_string(n) + "-" + to_string(s.event) + "-seed" + std::to_string(s.seed);
  sc.line.E = around(g, n, table2.E[0]);
  sc.line.A = around(g, n, table2.A[0]);
  sc.line.L = around(g, n, table2.L[0]);
  sc.line.R = around(g, n, table2.R[0]);
  sc.line.J = around(g, n, table2.J[0]);
  sc.line.f = around(g, n, table2.f[0]);
  sc.line.b = around(g, n, table2.b[0]);
  sc.dt = 0.01;
  sc.duration = 3.0;
  sc.event_time = 0.5;
  sc.plant.seed = s.seed;
  sc.plant.noise = true;
  sc.tension.assign(static_cast<std::size_t>(n), Schedule(30.0));
  std::vector<double> t_lo(static_cast<std::size_t>(n)), t_hi(static_cast<std::size_t>(n));
  double v0_lo = 0.01, v0_hi = 0.01;
  if (s.event == LineEvent::tension_step) {
    for (int i = 0; i < n; ++i) {
      const double t = half_newton(g, 24.0, 40.0);
      sc.tension[static_cast<std::size_t>(i)] = Schedule(t);
      t_lo[static_cast<std::size_t>(i)] = t_hi[static_cast<std::size_t>(i)] = t;
    }
    for (int block = 0; block * 6 < n; ++block) {
      const int i = block * 6 + index_below(g, std::min(6, n - block * 6));
      sc.tension[static_cast<std::size_t>(i)] = Schedule::step(sc.event_time, 20.0, 44.0);
      t_lo[static_cast<std::size_t>(i)] = 20.0;
      t_hi[static_cast<std::size_t>(i)] = 44.0;
    }
    sc.v0 = 0.01;
  } else {
    for (int i = 0; i < n; ++i) {
      const double t = half_newton(g, 24.0, 36.0);
      sc.tension[static_cast<std::size_t>(i)] = Schedule(t);
      t_lo[static_cast<std::size_t>(i)] = t_hi[static_cast<std::size_t>(i)] = t;
    }
    sc.v0 = Schedule::ramp(sc.event_time, sc.event_time + 0.2, 0.01, 0.10);
    v0_hi = 0.10;
  }
  sc.validate();
  // Equilibrium torques before and after the event stay well inside the torque limits.
  const LineModel model(sc.line);
  for (int after = 0; after < 2; ++after) {
    Eigen::VectorXd t(n);
    for (int i = 0; i < n; ++i) t(i) = after ? t_hi[static_cast<std::size_t>(i)] : t_lo[static_cast<std::size_t>(i)];
    const Equilibrium eq = model.equilibrium(t, after ? v0_hi : v0_lo);
    const double umax = eq.u.cwiseAbs().maxCoeff();
    if (!(umax <= 0.9 * kGeneratorTorqueLimit))
      check::fail("generator.equilibrium_torque", umax,
                  "must be <= 90 % of the torque limit " + check::fmt(kGeneratorTorqueLimit) + " N m");
  }
  return sc;
}

}  // namespace r2r
