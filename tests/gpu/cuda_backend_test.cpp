// The CUDA backend's kernels end to end (ctest label `gpu`; r2r_gpu_tests, built with R2R_CUDA).
// Each test skips with the driver's reason when no CUDA device is usable, so they pass cleanly on
// a machine without a GPU; scripts/gpu_check.sh runs them where there is one.
//
// What they check on a device: the GPU step against the fast CPU controller and the oracle on
// the same noise (costs of every sample, the plan, ESS, minimum) for every built-in cost term,
// torque limits, rate limit + delay, iterations, the ESS temperature search and icdf16; bitwise
// determinism run to run (and graph vs plain launches); NaN safety; a closed loop that stays
// finite and within the limits.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "../mppi/cuda_case.hpp"
#include "r2r/cost.hpp"
#include "r2r/error.hpp"
#include "r2r/line.hpp"
#include "r2r/mppi.hpp"
#include "r2r/reference.hpp"

namespace r2r {
namespace {

#define R2R_NEED_GPU()                                                        \
  do {                                                                        \
    std::string why;                                                          \
    if (mppi_cuda_devices(&why) == 0) GTEST_SKIP() << "no CUDA device: " << why; \
  } while (0)

using Case = test::CudaCase;

struct Variant {
  const char* name;
  bool all_terms = false, limits = false, drive = false, icdf16 = false;
  int iterations = 1;
  double target_ess = 0.0;
};

MppiSettings settings_of(const Variant& v, MppiBackend b) {
  MppiSettings s = test::cuda_settings(30000, 9, 7, v.icdf16, v.limits ? 3.0 : 0.0, v.drive ? 100.0 : 0.0);
  s.backend = b;
  s.iterations = v.iterations;
  s.target_ess = v.target_ess;
  return s;
}

class GpuVsCpu : public ::testing::TestWithParam<Variant> {};

// Tolerances (float rollouts in another order and with other FMA contractions than the CPU's):
// costs 1e-4 relative, the plan 2e-3 (1 + |u|) N m, ESS 1e-3 relative; the same as the fast CPU
// controller against the double-precision oracle (tests/mppi/mppi_test.cpp).
TEST_P(GpuVsCpu, SameNoiseSameResult) {
  R2R_NEED_GPU();
  const Variant v = GetParam();
  Case c(9);
  MppiController gpu(c.model, c.dt, settings_of(v, MppiBackend::kCuda), c.cost(v.all_terms));
  MppiController cpu(c.model, c.dt, settings_of(v, MppiBackend::kCpu), c.cost(v.all_terms));
  ControlInput in;
  in.x = &c.x;
  in.reference = c.refs;
  for (int step = 0; step < 4; ++step) {
    gpu.set_nominal(cpu.nominal());  // compare the same problem each step
    const Eigen::VectorXd ug = gpu.step(in).u;
    const Eigen::VectorXd uc = cpu.step(in).u;
    const MppiDiagnostics& dg = gpu.last_diagnostics();
    const MppiDiagnostics& dc = cpu.last_diagnostics();
    ASSERT_EQ(dg.status, dc.status) << v.name;
    EXPECT_EQ(dg.iterations, dc.iterations);
    if (v.iterations == 1) {
      // The indicator terms (band_count, limits) jump by their weight when rounding moves a
      // tension across an edge: with them, at most 0.1 % of the samples may differ by more.
      const auto Sg = gpu.last_costs();
      const auto Sc = cpu.last_costs();
      std::size_t off = 0;
      for (std::size_t k = 0; k < Sg.size(); ++k) off += std::abs(Sg[k] - Sc[k]) > 1e-4 * std::abs(Sc[k]) + 1e-4 ? 1 : 0;
      EXPECT_LE(off, v.all_terms ? Sg.size() / 1000 : 0) << v.name << " step " << step;
    }
    for (int r = 0; r < 6; ++r) {
      EXPECT_NEAR(ug[r], uc[r], 2e-3 * (1.0 + std::abs(uc[r]))) << v.name << " step " << step << " r " << r;
      if (v.limits) {
        EXPECT_LE(std::abs(ug[r]), 3.0);
      }
    }
    EXPECT_NEAR(dg.ess, dc.ess, 1e-3 * dc.ess + 1e-3) << v.name;
    EXPECT_NEAR(dg.min_cost, dc.min_cost, 1e-4 * std::abs(dc.min_cost)) << v.name;
    EXPECT_NEAR(dg.temperature, dc.temperature, 1e-3 * dc.temperature) << v.name;
    if (v.target_ess > 0.0) {
      EXPECT_NEAR(dg.ess, v.target_ess, 0.02 * v.target_ess);
    }
    EXPECT_LT((gpu.nominal() - cpu.nominal()).cwiseAbs().maxCoeff(), 5e-3) << v.name;
    for (std::size_t q = 0; q < dc.term_share.size(); ++q) EXPECT_NEAR(dg.term_share[q], dc.term_share[q], 1e-3) << q;
  }
}

INSTANTIATE_TEST_SUITE_P(Variants, GpuVsCpu,
                         ::testing::Values(Variant{"quadratic"}, Variant{"every_term", true},
                                           Variant{"limits", false, true}, Variant{"drive", true, true, true},
                                           Variant{"icdf16", true, false, false, true},
                                           Variant{"iterations3", false, true, false, false, 3},
                                           Variant{"target_ess", false, false, false, false, 1, 300.0},
                                           Variant{"target_ess_drive_iter2", true, true, true, false, 2, 300.0}),
                         [](const auto& i) { return std::string(i.param.name); });

// Fixed-order reductions and no atomics: two controllers, two runs, bitwise the same; and the
// graph-captured step equals plain stream launches.
TEST(GpuBackend, DeterministicRunToRunAndGraphVsLaunches) {
  R2R_NEED_GPU();
  Case c(9);
  Variant v{"det", true, true, false, false, 2, 300.0};
  const MppiSettings s = settings_of(v, MppiBackend::kCuda);
  MppiController a(c.model, c.dt, s, c.cost(true));
  MppiController b(c.model, c.dt, s, c.cost(true));
  setenv("R2R_CUDA_GRAPH", "0", 1);
  MppiController plain(c.model, c.dt, s, c.cost(true));
  unsetenv("R2R_CUDA_GRAPH");
  ControlInput in;
  in.x = &c.x;
  in.reference = c.refs;
  for (int step = 0; step < 5; ++step) {
    const Eigen::VectorXd ua = a.step(in).u, ub = b.step(in).u, up = plain.step(in).u;
    for (int r = 0; r < 6; ++r) {
      EXPECT_EQ(ua[r], ub[r]) << step;
      EXPECT_EQ(ua[r], up[r]) << step;
    }
    EXPECT_EQ(a.last_diagnostics().ess, b.last_diagnostics().ess);
    EXPECT_EQ(a.last_diagnostics().temperature, plain.last_diagnostics().temperature);
    const auto sa = a.last_costs(), sb = b.last_costs();
    for (std::size_t k = 0; k < sa.size(); ++k) ASSERT_EQ(sa[k], sb[k]) << k;
  }
}

// A non-finite state is rejected before the device (finite, limited safe torque); a closed loop
// on the model stays finite and within the limits and reduces the tracking error.
TEST(GpuBackend, NanSafetyAndClosedLoop) {
  R2R_NEED_GPU();
  Case c(9);
  Variant v{"loop", true, true};
  MppiController ctl(c.model, c.dt, settings_of(v, MppiBackend::kCuda), c.cost(true));
  ControlInput in;
  Eigen::VectorXd bad = c.x;
  bad[4] = std::nan("");
  in.x = &bad;
  in.reference = c.refs;
  const ControlOutput& o = ctl.step(in);
  EXPECT_EQ(o.status, ControlStatus::kInvalidState);
  EXPECT_TRUE(o.u.allFinite());
  ctl.reset();
  Eigen::VectorXd x = c.x;
  in.x = &x;
  const std::vector<ReferencePoint> flat(9, c.refs[0]);
  in.reference = flat;
  const double e0 = std::abs(x[2] - c.refs[0].T[2]);
  for (int i = 0; i < 100; ++i) {
    const ControlOutput& u = ctl.step(in);
    ASSERT_TRUE(u.u.allFinite());
    ASSERT_LE(u.u.cwiseAbs().maxCoeff(), 3.0);
    x = c.model.step(x, u.u, c.refs[0].v0, c.dt);
    ASSERT_TRUE(x.allFinite());
  }
  EXPECT_LT(std::abs(x[2] - c.refs[0].T[2]), e0);
}

}  // namespace
}  // namespace r2r
