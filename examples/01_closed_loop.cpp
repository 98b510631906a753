// Example 1: drive the paper's line from your own loop with the core library only.
// A proportional-plus-feed-forward tension loop on each span (toy controller), to show the API.
#include <cstdio>

#include "r2r/plant.hpp"
#include "r2r/simulation.hpp"

int main() {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::Reference ref = sc.reference();
  r2r::Plant plant(sc.line, sc.plant);
  plant.reset(sc.initial_state());
  const int n = sc.line.n();
  for (int k = 0; k < sc.steps(); ++k) {
    const r2r::ReferencePoint rp = ref.at(k * sc.dt);
    Eigen::VectorXd u = rp.u_eq;
    // Roller i sits downstream of span i: more torque on roller i pulls span i tighter.
    for (int i = 0; i < n; ++i) u[i] += 0.05 * (rp.T[i] - plant.state()[i]);
    plant.advance(u, rp.v0, sc.dt);
  }
  for (int i = 0; i < n; ++i)
    std::printf("span %d: T = %.2f N (reference %.2f N)\n", i + 1, plant.state()[i], ref.at(sc.duration).T[i]);
  return 0;
}
