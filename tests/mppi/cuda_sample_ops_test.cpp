// The CUDA backend's per-sample functions (src/core/mppi/backend/cuda/sample_ops.hpp), compiled for the
// host and checked against the CPU path on the same counters: the Philox words bit for bit
// (Random123 vs the CPU's own Philox), the float transforms against the CPU kernels and the
// double-precision stream, the clamped / rate-limited perturbations against the CPU's sampling
// phase, one rollout's cost S_k of every sample against the oracle and the fast controller, the
// weights, the drive clamp of the nominal and the ESS temperature search. These run in every
// build (the kernels in engine.cu call the same functions; they run only on a GPU, tests/gpu/).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "mppi/common.hpp"
#include "mppi/backend/cuda/engine.hpp"
#include "mppi/backend/cuda/sample_ops.hpp"
#include "mppi/kernels.hpp"
#include "mppi/sampling.hpp"
#include "mppi/workspace.hpp"
#include "cuda_case.hpp"
#include "mppi_test_util.hpp"
#include "r2r/cost.hpp"
#include "r2r/error.hpp"
#include "r2r/mppi.hpp"

namespace r2r {
namespace {

namespace mc = mppi_cuda;
namespace md = mppi_detail;

// ---- noise ----

TEST(CudaSampleOps, PhiloxWordsAreTheCpuStreamBitForBit) {
  std::mt19937 rng(7);
  for (int t = 0; t < 2000; ++t) {
    auto u32 = [&] { return static_cast<std::uint32_t>(rng()); };
    const std::uint32_t c[4] = {u32(), u32() % 5000, u32() % 8, u32()};
    const std::uint32_t k0 = u32(), k1 = t % 3 == 0 ? 0u : u32();
    std::uint32_t cpu[4], dev[4];
    md::philox_scalar(c, k0, k1, cpu);
    mc::philox_words(c[0], c[1], c[2], c[3], k0, k1, dev);
    for (int w = 0; w < 4; ++w) ASSERT_EQ(dev[w], cpu[w]) << "call " << t << " word " << w;
  }
  // Random123's known-answer vector for philox4x32-10 (zero counter, zero key).
  std::uint32_t z[4];
  mc::philox_words(0, 0, 0, 0, 0, 0, z);
  EXPECT_EQ(z[0], 0x6627e8d5u);
  EXPECT_EQ(z[1], 0xe169c58du);
  EXPECT_EQ(z[2], 0xbc57ac4cu);
  EXPECT_EQ(z[3], 0x9b00dbd8u);
}

// The float Box-Muller: the CPU's portable kernel (same operations) to 1 ulp, and the
// double-precision stream (mppi_normal, the oracle's) to 4e-6 absolute (|z| <= 5.8).
TEST(CudaSampleOps, BoxMullerMatchesTheCpuTransforms) {
  std::mt19937 rng(11);
  std::vector<std::uint32_t> a(4096), b(4096);
  for (std::size_t i = 0; i < a.size(); ++i) {
    a[i] = static_cast<std::uint32_t>(rng());
    b[i] = static_cast<std::uint32_t>(rng());
  }
  // Edge words: u1 = 2^-24 (largest radius) and 1, angles at the fold points.
  a[0] = 0u;
  a[1] = 0xFFFFFFFFu;
  b[2] = 0u;
  b[3] = 0x40000000u;
  b[4] = 0x80000000u;
  b[5] = 0xC0000000u;
  std::vector<float> zc(a.size()), zs(a.size());
  md::box_muller_lanes(a.data(), b.data(), static_cast<int>(a.size()), zc.data(), zs.data());
  double worst = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    float c, s;
    mc::box_muller(a[i], b[i], c, s);
    EXPECT_NEAR(c, zc[i], 1.2e-7f * std::max(1.0f, std::abs(zc[i]))) << i;
    EXPECT_NEAR(s, zs[i], 1.2e-7f * std::max(1.0f, std::abs(zs[i]))) << i;
    const double u1 = static_cast<double>((a[i] >> 8) + 1u) * 0x1.0p-24, u2 = static_cast<double>(b[i] >> 8) * 0x1.0p-24;
    const double rad = std::sqrt(-2.0 * std::log(u1));
    worst = std::max({worst, std::abs(c - rad * std::cos(2 * M_PI * u2)), std::abs(s - rad * std::sin(2 * M_PI * u2))});
  }
  EXPECT_LT(worst, 4e-6);
  EXPECT_GT(zc[0] * zc[0] + zs[0] * zs[0], 33.0f);  // the edge word reached the largest radius, sqrt(48 ln 2)
}

// The stream as the device samples it (group_normals) against mppi_normal (double) for every
// flat index, both transforms; and the icdf16 polynomial bit for bit against the CPU's.
TEST(CudaSampleOps, GroupNormalsAreTheDocumentedStream) {
  for (const NormalTransform nt : {NormalTransform::kBoxMuller, NormalTransform::kIcdf16}) {
    mc::Problem p;
    p.icdf16 = nt == NormalTransform::kIcdf16 ? 1 : 0;
    p.group_rows = p.icdf16 ? 8 : 4;
    p.key0 = 0x1234u;
    p.key1 = 5u;
    p.icdf16_coef = &md::kIcdf16Coef[0][0];
    const std::uint64_t seed = (std::uint64_t{5} << 32) | 0x1234u;
    double worst = 0.0;
    for (std::uint32_t k = 0; k < 64; ++k)
      for (std::uint32_t g = 0; g < 6; ++g) {
        float z[8];
        mc::group_normals(p, k, g, 2, 9, z);
        for (int q = 0; q < p.group_rows; ++q) {
          const double ref = mppi_normal(seed, 9, 2, k, g * static_cast<std::uint32_t>(p.group_rows) + static_cast<std::uint32_t>(q), nt);
          worst = std::max(worst, std::abs(z[q] - ref));
        }
      }
    EXPECT_LT(worst, nt == NormalTransform::kIcdf16 ? 2e-6 : 4e-6) << to_string(nt);
  }
  for (std::uint32_t h = 0; h < 65536; ++h) {
    const float dev = mc::icdf16_normal(h | 0xABCD0000u, &md::kIcdf16Coef[0][0]);
    ASSERT_EQ(dev, md::icdf16(h)) << h;
    ASSERT_NEAR(dev, md::icdf16_exact(h), 1.5e-6) << h;
  }
}

// ---- a small line and its workspace: the rollouts ----

/// The host tests' case: CudaCase, every term's cost with terminal weight 2.
struct OpsCase : test::CudaCase {
  using CudaCase::CudaCase;
  CostSpec cost(bool all_terms) const { return CudaCase::cost(all_terms, 2.0); }
};

/// The per-step rows the device kernels read (the controller's prepare_step / prepare_nominal,
/// rebuilt here from the input and the nominal).
struct HostStep {
  std::vector<float> xm, xr, v0, u_nominal, lin, cst, u_start;
  mc::StepView view(std::uint32_t step, std::uint32_t iteration) const {
    mc::StepView s;
    s.x_measured = xm.data();
    s.x_ref = xr.data();
    s.v0 = v0.data();
    s.u_start = u_start.data();
    s.u_nominal = u_nominal.data();
    s.ctrl_linear = lin.data();
    s.ctrl_const = cst.data();
    s.step = step;
    s.iteration = iteration;
    return s;
  }
};

HostStep host_step(const md::Workspace& ws, const OpsCase& c, std::vector<double> nominal, const std::vector<double>& u_start) {
  const int n = ws.n, h = ws.h;
  HostStep hs;
  for (int ch = 0; ch < 2 * n; ++ch) hs.xm.push_back(static_cast<float>(c.x[ch]));
  std::vector<double> u_eq;
  for (int i = 0; i < h; ++i) {
    const ReferencePoint& rp = c.refs[static_cast<std::size_t>(i)];
    for (int r = 0; r < n; ++r) hs.xr.push_back(static_cast<float>(rp.T[r]));
    for (int r = 0; r < n; ++r) hs.xr.push_back(static_cast<float>(rp.v[r]));
    for (int r = 0; r < n; ++r) u_eq.push_back(rp.u_eq[r]);
    hs.v0.push_back(static_cast<float>(rp.v0));
  }
  const bool drive = !ws.settings.rate_limit.empty() || ws.settings.input_delay;
  for (int r = 0; r < n && drive; ++r) {
    const double d = ws.settings.rate_limit.empty() ? std::numeric_limits<double>::infinity()
                                                    : ws.settings.rate_limit[0] * ws.dt;
    mc::clamp_nominal_roller(n, h, r, nominal.data(), u_eq.data(), ws.deviation(), u_start[static_cast<std::size_t>(r)],
                             d, ws.constants.lo[static_cast<std::size_t>(r)], ws.constants.hi[static_cast<std::size_t>(r)],
                             ws.settings.input_delay);
  }
  hs.u_nominal.assign(static_cast<std::size_t>(ws.rows()), 0.0f);
  hs.lin.assign(static_cast<std::size_t>(ws.nflat), 0.0f);
  hs.cst.assign(static_cast<std::size_t>(ws.nflat), 0.0f);
  for (int j = 0; j < ws.nflat; ++j) {
    const auto u = static_cast<std::size_t>(j);
    mc::nominal_row(nominal[u], u_eq[u], ws.constants.r[j % n], ws.deviation(), hs.u_nominal[u], hs.lin[u], hs.cst[u]);
  }
  for (double v : u_start) hs.u_start.push_back(static_cast<float>(v));
  return hs;
}

struct RolloutVariant {
  const char* name;
  bool all_terms = false, limits = false, drive = false, icdf16 = false, literal = false, absolute = false;
};

/// A variant's settings (test::cuda_settings): torque limits +-2 N m, the drive's rate limit
/// 150 N m/s (1.5 N m per step) with the input delay, the literal cost integration (lambda 200),
/// the absolute control cost.
MppiSettings variant_settings(const RolloutVariant& v, int h, int samples, std::uint64_t seed) {
  MppiSettings s = test::cuda_settings(samples, h, seed, v.icdf16, v.limits ? 2.0 : 0.0, v.drive ? 150.0 : 0.0);
  if (v.literal) {
    s.cost_integration = CostIntegration::kLiteral;
    s.lambda = 200.0;
  }
  if (v.absolute) s.control_cost = ControlCostReference::kAbsolute;
  return s;
}

/// The parameterised tests over the variants, on the case of h = 6 points.
class CudaVariantTest : public ::testing::TestWithParam<RolloutVariant> {
 protected:
  static constexpr int h = 6;
  const RolloutVariant v = GetParam();
  OpsCase c{h};
};

class CudaRollout : public CudaVariantTest {};

// S_k of every sample from rollout_sample (the device's per-thread work) against the oracle's
// double-precision costs and the fast controller's, on the same noise and nominal; the parts sum
// to S; applied_du (the update's regenerated perturbation) is the CPU sampling phase's.
TEST_P(CudaRollout, CostsMatchTheCpuControllersOnTheSameNoise) {
  const MppiSettings s = variant_settings(v, h, 256, 42);
  const CostSpec cost = c.cost(v.all_terms);
  md::Workspace ws(c.model, c.dt, s, cost);
  const mc::EngineConfig cfg = mc::make_engine_config(ws);
  const mc::Problem p = mc::host_problem(cfg);

  // A nonzero nominal (both controllers start from it); the start torque is the first point's
  // equilibrium torque within the limits (the controllers' first step after reset()).
  Eigen::MatrixXd nom(h - 1, 6);
  for (int i = 0; i < h - 1; ++i)
    for (int r = 0; r < 6; ++r) nom(i, r) = 0.3 * std::sin(1.0 + i + 2.0 * r) + (v.absolute ? c.refs[0].u_eq[r] : 0.0);
  std::vector<double> nominal, u_start;
  for (int i = 0; i < h - 1; ++i)
    for (int r = 0; r < 6; ++r) nominal.push_back(nom(i, r));
  for (int r = 0; r < 6; ++r)
    u_start.push_back(std::clamp(c.refs[0].u_eq[r], ws.constants.lo[static_cast<std::size_t>(r)], ws.constants.hi[static_cast<std::size_t>(r)]));
  const HostStep hs = host_step(ws, c, nominal, u_start);
  const mc::StepView sv = hs.view(0, 0);

  MppiController fast(c.model, c.dt, s, cost);
  MppiSettings so = s;
  so.rate_limit.clear();
  so.input_delay = false;
  MppiReferenceController oracle(c.model, c.dt, so, cost);
  fast.set_nominal(nom);
  oracle.set_nominal(nom);
  ControlInput in;
  in.x = &c.x;
  in.reference = c.refs;
  fast.step(in);
  oracle.step(in);
  const auto Sf = fast.last_costs();
  const std::vector<double> So = oracle.last_costs();

  float T[mc::kMaxRollers], vv[mc::kMaxRollers], pd[mc::kMaxRollers], parts[mc::kMaxParts];
  int finite = 0;
  for (int k = 0; k < s.samples; ++k) {
    const float S = mc::rollout_sample(p, sv, static_cast<std::uint32_t>(k), T, vv, pd, parts);
    const auto uk = static_cast<std::size_t>(k);
    if (!v.drive) {  // the oracle has no drive limits
      ASSERT_NEAR(S, So[uk], 1e-4 * std::abs(So[uk]) + 1e-4) << v.name << " k " << k;
    }
    // Each float path is within 1e-4 of the oracle, so within 2e-4 of each other.
    ASSERT_NEAR(S, Sf[uk], 2e-4 * std::abs(Sf[uk]) + 1e-4) << v.name << " k " << k;
    double sum = 0.0, mag = 0.0;  // the parts sum to S (to rounding of their magnitudes: they cancel)
    for (int q = 0; q < p.nparts; ++q) {
      sum += parts[q];
      mag += std::abs(parts[q]);
    }
    EXPECT_NEAR(sum, S, 1e-5 * mag + 1e-5) << k;
    finite += std::isfinite(S) ? 1 : 0;
  }
  EXPECT_EQ(finite, s.samples);

  // The perturbations as the CPU's sampling phase draws them (block 0 holds samples 0..B-1).
  ws.u_nominal = hs.u_nominal;
  ws.drive_clamp = v.drive;
  ws.u_start = hs.u_start;
  ws.rate_step = cfg.rate_step;
  ws.step_count = 0;
  md::BlockScratch& w = ws.scratch[0];
  md::sample_block(ws, w, 0, 0);
  int clamped = 0;
  for (int k = 0; k < std::min(ws.block, s.samples); ++k)
    for (int i = 0; i < h - 1; ++i)
      for (int r = 0; r < 6; ++r) {
        const int j = i * 6 + r;
        const float cpu = w.perturbation[static_cast<std::size_t>(j) * static_cast<std::size_t>(ws.block) + static_cast<std::size_t>(k)];
        const float dev = mc::applied_du(p, sv, static_cast<std::uint32_t>(k), i, r);
        ASSERT_NEAR(dev, cpu, 2e-5f * (1.0f + std::abs(cpu))) << v.name << " k " << k << " i " << i << " r " << r;
        const float u = hs.u_nominal[static_cast<std::size_t>(j)] + dev;
        if (v.limits) {
          ASSERT_LE(std::abs(u), 2.0f + 1e-5f);
        }
        clamped += (v.limits && std::abs(std::abs(u) - 2.0f) < 1e-5f) ? 1 : 0;
        if (v.drive && i == 0) {
          ASSERT_NEAR(u, hs.u_start[static_cast<std::size_t>(r)], 1e-5f);  // the delay pins u_0
        }
      }
  if (v.limits) {
    EXPECT_GT(clamped, 100) << "the limits never engaged";
  }
}

INSTANTIATE_TEST_SUITE_P(Variants, CudaRollout,
                         ::testing::Values(RolloutVariant{"quadratic"},
                                           RolloutVariant{"every_term", true},
                                           RolloutVariant{"limits", false, true},
                                           RolloutVariant{"drive", true, true, true},
                                           RolloutVariant{"icdf16", true, false, false, true},
                                           RolloutVariant{"literal", false, false, false, false, true, false},
                                           RolloutVariant{"absolute_limits", false, true, false, false, false, true}),
                         [](const auto& i) { return std::string(i.param.name); });

// A diverged rollout (a non-finite measured state reaches the dynamics) costs +inf, i.e. no weight.
TEST(CudaSampleOps, NonFiniteRolloutCostsInfinity) {
  OpsCase c(4);
  MppiSettings s;
  s.samples = 16;
  s.horizon = 3;  // H = 4
  md::Workspace ws(c.model, c.dt, s, c.cost(false));
  const mc::EngineConfig cfg = mc::make_engine_config(ws);
  const mc::Problem p = mc::host_problem(cfg);
  HostStep hs = host_step(ws, c, std::vector<double>(static_cast<std::size_t>(ws.nflat), 0.0), std::vector<double>(6, 0.0));
  hs.xm[3] = std::numeric_limits<float>::quiet_NaN();
  float T[8], v[8], pd[8];
  const float S = mc::rollout_sample(p, hs.view(0, 0), 3, T, v, pd, nullptr);
  EXPECT_EQ(S, std::numeric_limits<float>::infinity());
  EXPECT_EQ(mc::sample_weight(S, 1.0f, 1.0f), 0.0f);
}

// ---- the device step's algorithm, serially on the host ----

/// engine.cu's kernel sequence written as plain loops over the same per-sample functions (the
/// launch shapes and block reductions aside): begin (drive clamp), per iteration prepare,
/// rollout, summary, temperature, weights (+ the search's cut), regenerated weighted sums,
/// update with the clamps, then the plan. Checks that those functions compose into the CPU
/// controller's step.
struct SerialDeviceStep {
  const md::Workspace& ws;
  mc::EngineConfig cfg;
  mc::Problem p;
  explicit SerialDeviceStep(const md::Workspace& w) : ws(w), cfg(mc::make_engine_config(w)), p(mc::host_problem(cfg)) {}

  struct Out {
    std::vector<double> controls;
    double ess = 0.0, temperature = 0.0, min = 0.0;
  };
  Out step(const OpsCase& c, std::vector<double> nominal, const std::vector<double>& u_start, std::uint32_t step_index,
           bool search, double target) const {
    const int n = ws.n, h = ws.h, K = ws.k;
    std::vector<double> u_eq;
    for (int i = 0; i < h; ++i)
      for (int r = 0; r < n; ++r) u_eq.push_back(c.refs[static_cast<std::size_t>(i)].u_eq[r]);
    HostStep hs = host_step(ws, c, nominal, u_start);  // clamps the nominal to the drive as k_begin
    if (p.drive_clamp)
      for (int r = 0; r < n; ++r)
        mc::clamp_nominal_roller(n, h, r, nominal.data(), u_eq.data(), cfg.deviation, u_start[static_cast<std::size_t>(r)],
                                 cfg.rate_step_d[static_cast<std::size_t>(r)], cfg.lo[static_cast<std::size_t>(r)],
                                 cfg.hi[static_cast<std::size_t>(r)], p.input_delay != 0);
    Out o;
    std::vector<float> costs(static_cast<std::size_t>(K)), w(static_cast<std::size_t>(K));
    float T[mc::kMaxRollers], v[mc::kMaxRollers], pd[mc::kMaxRollers];
    for (int it = 0; it < cfg.iterations; ++it) {
      for (int j = 0; j < ws.nflat; ++j) {
        const auto u = static_cast<std::size_t>(j);
        mc::nominal_row(nominal[u], u_eq[u], cfg.r_diag[static_cast<std::size_t>(j % n)], cfg.deviation, hs.u_nominal[u],
                        hs.lin[u], hs.cst[u]);
      }
      const mc::StepView sv = hs.view(step_index, static_cast<std::uint32_t>(it));
      double mn = std::numeric_limits<double>::infinity(), sum = 0.0, cnt = 0.0;
      for (int k = 0; k < K; ++k) {
        const float S = mc::rollout_sample(p, sv, static_cast<std::uint32_t>(k), T, v, pd, nullptr);
        costs[static_cast<std::size_t>(k)] = S;
        if (S < mc::kInfF) {
          mn = std::min<double>(mn, S);
          sum += S;
          cnt += 1.0;
        }
      }
      const float mf = static_cast<float>(mn);
      auto ess_of = [&](double t) {
        const float inv_t = static_cast<float>(1.0 / t);
        double sw = 0.0, sw2 = 0.0;
        for (float S : costs) {
          const double wk = mc::sample_weight(S, mf, inv_t);
          sw += wk;
          sw2 += wk * wk;
        }
        return sw2 > 0.0 ? sw * sw / sw2 : 0.0;
      };
      const double t = search ? mc::temperature_search(target, sum / cnt - mn, ess_of) : cfg.lambda;
      double sw = 0.0, sw2 = 0.0;
      for (int k = 0; k < K; ++k) {
        const auto u = static_cast<std::size_t>(k);
        float wk = mc::sample_weight(costs[u], mf, static_cast<float>(1.0 / t));
        if (search) wk = mc::cut_weight(wk, costs[u], mf, static_cast<float>(t));
        w[u] = wk;
        sw += wk;
        sw2 += static_cast<double>(wk) * wk;
      }
      for (int i = 0; i < h - 1; ++i)
        for (int r = 0; r < n; ++r) {
          const auto j = static_cast<std::size_t>(i * n + r);
          double upd = 0.0;
          for (int k = 0; k < K; ++k)
            if (w[static_cast<std::size_t>(k)] != 0.0f)
              upd += static_cast<double>(w[static_cast<std::size_t>(k)]) * mc::applied_du(p, sv, static_cast<std::uint32_t>(k), i, r);
          const double base = cfg.deviation ? u_eq[j] : 0.0;
          nominal[j] = mc::clampd_hd(base + nominal[j] + upd / sw, cfg.lo[static_cast<std::size_t>(r)], cfg.hi[static_cast<std::size_t>(r)]) - base;
        }
      if (p.drive_clamp)
        for (int r = 0; r < n; ++r)
          mc::clamp_nominal_roller(n, h, r, nominal.data(), u_eq.data(), cfg.deviation, u_start[static_cast<std::size_t>(r)],
                                   cfg.rate_step_d[static_cast<std::size_t>(r)], cfg.lo[static_cast<std::size_t>(r)],
                                   cfg.hi[static_cast<std::size_t>(r)], p.input_delay != 0);
      o.ess = sw * sw / sw2;
      o.temperature = t;
      o.min = mn;
    }
    for (int j = 0; j < ws.nflat; ++j) {
      const auto u = static_cast<std::size_t>(j);
      o.controls.push_back(mc::clampd_hd((cfg.deviation ? u_eq[u] : 0.0) + nominal[u], cfg.lo[static_cast<std::size_t>(j % n)],
                                         cfg.hi[static_cast<std::size_t>(j % n)]));
    }
    return o;
  }
};

class CudaSerialStep : public CudaVariantTest {};

// The serial form of the device step against MppiController (CPU) over three steps, each from the
// CPU's nominal and last torque: the plan within 2e-3 (1 + |u|) N m, ESS 1e-3, the minimum 1e-4
// (the fast controller against the oracle: tests/mppi/mppi_test.cpp). every_term also searches the
// ESS temperature (target 60) with 2 iterations.
TEST_P(CudaSerialStep, ComposesIntoTheCpuStep) {
  MppiSettings s = variant_settings(v, h, 1500, 3);
  const bool search = v.all_terms && !v.drive;
  if (search) {
    s.target_ess = 60.0;
    s.iterations = 2;
  }
  if (v.drive) s.iterations = 2;
  const CostSpec cost = c.cost(v.all_terms);
  md::Workspace ws(c.model, c.dt, s, cost);
  const SerialDeviceStep dev(ws);
  MppiController cpu(c.model, c.dt, s, cost);
  ControlInput in;
  in.x = &c.x;
  in.reference = c.refs;
  std::vector<double> u_start;
  for (int r = 0; r < 6; ++r)
    u_start.push_back(std::clamp(c.refs[0].u_eq[r], ws.constants.lo[static_cast<std::size_t>(r)], ws.constants.hi[static_cast<std::size_t>(r)]));
  for (std::uint32_t step = 0; step < 3; ++step) {
    const Eigen::MatrixXd nom = cpu.nominal();
    std::vector<double> nominal;
    for (int i = 0; i < h - 1; ++i)
      for (int r = 0; r < 6; ++r) nominal.push_back(nom(i, r));
    const SerialDeviceStep::Out o = dev.step(c, nominal, u_start, step, search, s.target_ess);
    const Eigen::VectorXd u = cpu.step(in).u;
    const MppiDiagnostics& d = cpu.last_diagnostics();
    ASSERT_EQ(d.status, ControlStatus::kOk);
    for (int i = 0; i < h - 1; ++i)
      for (int r = 0; r < 6; ++r)
        ASSERT_NEAR(o.controls[static_cast<std::size_t>(i * 6 + r)], d.controls(i, r), 2e-3 * (1.0 + std::abs(d.controls(i, r))))
            << v.name << " step " << step << " i " << i << " r " << r;
    EXPECT_NEAR(o.ess, d.ess, 1e-3 * d.ess + 1e-3) << v.name;
    EXPECT_NEAR(o.min, d.min_cost, 1e-4 * std::abs(d.min_cost)) << v.name;
    EXPECT_NEAR(o.temperature, d.temperature, 1e-3 * d.temperature) << v.name;
    if (search) {
      EXPECT_NEAR(o.ess, 60.0, 1.2);
    }
    for (int r = 0; r < 6; ++r) u_start[static_cast<std::size_t>(r)] = u[r];  // the rollouts' next start torque
  }
}

INSTANTIATE_TEST_SUITE_P(Variants, CudaSerialStep,
                         ::testing::Values(RolloutVariant{"quadratic"}, RolloutVariant{"every_term_ess", true},
                                           RolloutVariant{"limits", false, true},
                                           RolloutVariant{"drive_iter2", true, true, true},
                                           RolloutVariant{"icdf16", false, false, false, true}),
                         [](const auto& i) { return std::string(i.param.name); });

// ---- weights, the nominal's drive clamp, the temperature search ----

TEST(CudaSampleOps, WeightsAreTheCpuExpBitForBit) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> d(0.0f, 120.0f);
  for (int t = 0; t < 20000; ++t) {
    const float x = -d(rng);
    ASSERT_EQ(mc::exp_neg(x), md::fast_exp_neg(x)) << x;
  }
  EXPECT_EQ(mc::exp_neg(0.0f), 1.0f);
  EXPECT_EQ(mc::exp_neg(-std::numeric_limits<float>::infinity()), 0.0f);
  EXPECT_EQ(mc::exp_neg(std::numeric_limits<float>::quiet_NaN()), 0.0f);
  EXPECT_NEAR(mc::sample_weight(3.0f, 1.0f, 0.5f), std::exp(-1.0), 2e-7);
  // The search's cut: below 1e-12 of the best weight is exactly 0, above it is kept.
  EXPECT_EQ(mc::cut_weight(0.5f, 1.0f + 27.7f * 2.0f, 1.0f, 2.0f), 0.0f);
  EXPECT_EQ(mc::cut_weight(0.5f, 1.0f + 27.5f * 2.0f, 1.0f, 2.0f), 0.5f);
}

TEST(CudaSampleOps, NominalDriveClampHoldsTheRateAndTheDelay) {
  const int n = 2, h = 5;
  std::vector<double> u_eq(static_cast<std::size_t>(h * n), 1.0);
  std::vector<double> nom = {5.0, -5.0, 5.0, -5.0, 0.0, 0.0, 0.0, 0.0};  // deviations from u_eq = 1
  for (int r = 0; r < n; ++r) mc::clamp_nominal_roller(n, h, r, nom.data(), u_eq.data(), true, 1.0, 0.5, -2.0, 2.5, false);
  // Roller 0 from u = 1: +0.5 per step up to the upper limit 2.5, then back down by 0.5 steps to u_eq.
  const double want0[] = {1.5, 2.0, 1.5, 1.0}, want1[] = {0.5, 0.0, 0.5, 1.0};
  for (int i = 0; i < h - 1; ++i) {
    EXPECT_DOUBLE_EQ(nom[static_cast<std::size_t>(i * n)] + 1.0, want0[i]) << i;
    EXPECT_DOUBLE_EQ(nom[static_cast<std::size_t>(i * n + 1)] + 1.0, want1[i]) << i;
  }
  std::vector<double> nd = {5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0};
  mc::clamp_nominal_roller(n, h, 0, nd.data(), u_eq.data(), false, 0.25, 1e9, -10.0, 10.0, true);
  EXPECT_DOUBLE_EQ(nd[0], 0.25);  // the delay pins the first control to the start torque
  EXPECT_DOUBLE_EQ(nd[2], 5.0);
}

// The device's search is common.hpp's temperature_for_ess, operation for operation: the same
// temperature bit for bit, for reachable, tiny and unreachable targets and a degenerate spread.
TEST(CudaSampleOps, TemperatureSearchIsTheCpuSearch) {
  std::mt19937 rng(19);
  std::gamma_distribution<double> g(2.0, 40.0);
  std::vector<double> costs(5000);
  for (double& c : costs) c = g(rng);
  costs[17] = std::numeric_limits<double>::infinity();
  std::vector<double> w(costs.size());
  double mean = 0.0, mn = 1e300;
  int finite = 0;
  for (double c : costs)
    if (std::isfinite(c)) {
      mean += c;
      mn = std::min(mn, c);
      ++finite;
    }
  mean /= finite;
  int evals_cpu = 0, evals_dev = 0;
  for (const double target : {1.0, 1.5, 30.0, 300.0, 2500.0, 4999.0, 5000.0}) {
    auto ess_cpu = [&](double t) {
      ++evals_cpu;
      return mppi_weights(costs, t, w);
    };
    auto ess_dev = [&](double t) {
      ++evals_dev;
      return mppi_weights(costs, t, w);
    };
    const double t_cpu = md::temperature_for_ess(target, mean - mn, ess_cpu);
    const double t_dev = mc::temperature_search(target, mean - mn, ess_dev);
    EXPECT_EQ(t_dev, t_cpu) << "target " << target;
    EXPECT_EQ(evals_dev, evals_cpu) << "target " << target;
    if (target >= 30.0 && target <= 2500.0) {
      EXPECT_NEAR(mppi_weights(costs, t_dev, w), target, 1e-3 * target);
    }
  }
  auto ess = [&](double t) { return mppi_weights(costs, t, w); };
  EXPECT_EQ(mc::temperature_search(10.0, 0.0, ess), 1.0);
  EXPECT_EQ(mc::temperature_search(10.0, std::numeric_limits<double>::infinity(), ess), 1.0);
}

// ---- what the backend refuses, with messages naming the field ----

class CustomTerm final : public CostTerm {
 public:
  std::string name() const override { return "my_term"; }
  void evaluate(const CostBatch& b, float* out) const override {
    for (int s = 0; s < b.count; ++s) out[s] = 0.0f;
  }
};

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(CudaSampleOps, EngineConfigRefusesWhatTheDeviceCannotEvaluate) {
  OpsCase c(4);
  MppiSettings s;
  s.samples = 32;
  s.horizon = 3;  // H = 4
  CostSpec cost = c.cost(false);
  cost.add(std::make_shared<CustomTerm>(), 1.0);
  md::Workspace ws(c.model, c.dt, s, cost);
  const std::string m = message_of([&] { (void)mc::make_engine_config(ws); });
  EXPECT_NE(m.find("mppi.backend"), std::string::npos) << m;
  EXPECT_NE(m.find("my_term"), std::string::npos) << m;
  // Every built-in term is accepted, with its parameters.
  md::Workspace ok(c.model, c.dt, s, c.cost(true));
  const mc::EngineConfig cfg = mc::make_engine_config(ok);
  ASSERT_EQ(cfg.problem.nstage, 5);
  EXPECT_EQ(cfg.problem.stage[2].kind, mc::kTermBand);
  EXPECT_EQ(cfg.problem.stage[3].kind, mc::kTermBandCount);
  EXPECT_EQ(cfg.problem.stage[4].kind, mc::kTermLimits);
  EXPECT_FLOAT_EQ(cfg.problem.stage[4].a, 21.0f);
  EXPECT_FLOAT_EQ(cfg.problem.stage[4].b, 39.0f);
  EXPECT_FLOAT_EQ(cfg.problem.terminal[0].weight, 2.0f);  // terminal_weight applied
}

// backend = "cuda": refused at validation in a build without the backend; in a build with it and
// no usable device, refused at construction (ConfigError with the driver's reason), never a crash.
TEST(CudaSampleOps, CudaBackendIsRefusedClearlyWhereItCannotRun) {
  OpsCase c(4);
  MppiSettings s;
  s.samples = 64;
  s.horizon = 3;  // H = 4
  s.backend = MppiBackend::kCuda;
  EXPECT_STREQ(to_string(s.backend), "cuda");
  if (!mppi_cuda_compiled()) {
    const std::string m = message_of([&] { s.validate(6); });
    EXPECT_NE(m.find("no CUDA backend"), std::string::npos) << m;
    return;
  }
  EXPECT_NO_THROW(s.validate(6));
  MppiSettings rf = s;
  rf.target_ess = 10.0;
  rf.r_follows_temperature = true;
  EXPECT_NE(message_of([&] { rf.validate(6); }).find("r_follows_temperature"), std::string::npos);
  EXPECT_NE(message_of([&] { s.validate(300); }).find("mppi.backend"), std::string::npos);
  std::string why;
  if (mppi_cuda_devices(&why) > 0) GTEST_SKIP() << "a CUDA device is present (tests/gpu/ covers this case)";
  EXPECT_FALSE(why.empty());
  const std::string m = message_of([&] { MppiController ctl(c.model, c.dt, s, c.cost(false)); });
  EXPECT_NE(m.find("no usable CUDA device"), std::string::npos) << m;
}

}  // namespace
}  // namespace r2r
