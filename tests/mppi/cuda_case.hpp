#pragma once
// The line and the settings of the CUDA backend's tests: tests/mppi/cuda_sample_ops_test.cpp (the per-sample
// functions on the host) and tests/gpu/cuda_backend_test.cpp (the kernels on a device).
#include <Eigen/Dense>
#include <cstdint>
#include <memory>
#include <vector>

#include "mppi_test_util.hpp"
#include "r2r/cost.hpp"
#include "r2r/line.hpp"
#include "r2r/mppi.hpp"
#include "r2r/reference.hpp"

namespace r2r::test {

/// Six rollers of the paper line, h reference points (span 3's set-point moves to 26 N from the
/// third point on, inside the horizon) and a state off the first point (span 3 +3 N, roller 2
/// -2e-4 m/s).
struct CudaCase {
  LineModel model{LineParams::paper(6)};
  double dt = 0.01;
  std::vector<ReferencePoint> refs;
  Eigen::VectorXd x;
  explicit CudaCase(int h) {
    for (int i = 0; i < h; ++i) {
      Eigen::VectorXd t = paper_tensions();
      if (i >= 2) t[2] = 26.0;
      refs.push_back(eq_point(model, t, 0.01 + 0.001 * i, 0.01 * i));
    }
    x = Eigen::VectorXd(12);
    x.head(6) = refs[0].T;
    x.tail(6) = refs[0].v;
    x[2] += 3.0;
    x[7] -= 2e-4;
  }
  /// The Bryson quadratic cost; all_terms: with the L1 term, both band terms and the tension
  /// limits, and the terminal weight given.
  CostSpec cost(bool all_terms, double terminal_weight = 1.0) const {
    const Eigen::VectorXd q = bryson_q(6, 30.0, 3e5, 0.01, 1.0);
    if (!all_terms) return CostSpec::quadratic(q);
    CostSpec c = CostSpec::quadratic_l1(q, q[0]);
    c.add(std::make_shared<TensionBand>(0.5), 3.0);
    c.add(std::make_shared<TensionBand>(0.5, true), 2.0);
    c.add(std::make_shared<TensionLimits>(21.0, 39.0), 50.0);
    c.terminal_weight = terminal_weight;
    return c;
  }
};

/// The settings of a CUDA test: K = samples, Algorithm 1's H = h, the seed, icdf16 or Box-Muller
/// normals, torque limits +-limit N m (0: none), the drive's rate limit [N m/s] with the input
/// delay (0: neither).
inline MppiSettings cuda_settings(int samples, int h, std::uint64_t seed, bool icdf16, double limit, double rate) {
  MppiSettings s;
  s.samples = samples;
  s.horizon = h - 1;  // h = Algorithm 1's H
  s.seed = seed;
  s.normals = icdf16 ? NormalTransform::kIcdf16 : NormalTransform::kBoxMuller;
  if (limit > 0.0) {
    s.u_min = {-limit};
    s.u_max = {limit};
  }
  if (rate > 0.0) {
    s.rate_limit = {rate};
    s.input_delay = true;
  }
  return s;
}

}  // namespace r2r::test
