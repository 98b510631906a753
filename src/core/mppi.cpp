// Fast CPU MPPI (Algorithm 1, eqs. 8-13): float32 struct-of-arrays rollouts, SIMD over samples,
// a persistent thread pool and counter-based noise.
//
// Work decomposition (fixed by K, N and H only, never by the thread count, so results are
// bitwise identical for any number of threads):
//  * samples are split into blocks of B lanes (B a power of two >= 16);
//  * blocks are grouped into at most kMaxChunks contiguous chunks; a task is one chunk; its
//    blocks are processed in order and their weighted sums merged with a running minimum
//    (log-sum-exp rescaling), in double;
//  * chunks are combined serially in index order.
// Per block: sampling (Philox -> Box-Muller -> scale -> clamp into the block's perturbation
// buffer), rollouts with the stage/terminal costs, then the block's weighted sums (update).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>

#include "mppi_common.hpp"
#include "mppi_kernels.hpp"
#include "r2r/error.hpp"
#include "r2r/mppi.hpp"
#include "r2r/thread_pool.hpp"

namespace r2r {

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kMaxChunks = 64;
constexpr int kLanes = 16;  // lane accumulators for deterministic float reductions
constexpr float kInf = std::numeric_limits<float>::infinity();

inline double seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

/// Sum of x[0..count) in a fixed order: 16 lane partials, then the lanes in order.
inline double lane_sum(const float* __restrict x, int count) {
  float acc[kLanes] = {};
  int s = 0;
  for (; s + kLanes <= count; s += kLanes)
    for (int l = 0; l < kLanes; ++l) acc[l] += x[s + l];
  double total = 0.0;
  for (int l = 0; l < kLanes; ++l) total += acc[l];
  for (; s < count; ++s) total += x[s];
  return total;
}

/// Dot product of w and x over count lanes, same fixed order.
inline double lane_dot(const float* __restrict w, const float* __restrict x, int count) {
  float acc[kLanes] = {};
  int s = 0;
  for (; s + kLanes <= count; s += kLanes)
    for (int l = 0; l < kLanes; ++l) acc[l] += w[s + l] * x[s + l];
  double total = 0.0;
  for (int l = 0; l < kLanes; ++l) total += acc[l];
  for (; s < count; ++s) total += static_cast<double>(w[s]) * x[s];
  return total;
}

inline float lane_min(const float* __restrict x, int count) {
  float acc[kLanes];
  for (int l = 0; l < kLanes; ++l) acc[l] = kInf;
  int s = 0;
  for (; s + kLanes <= count; s += kLanes)
    for (int l = 0; l < kLanes; ++l) acc[l] = x[s + l] < acc[l] ? x[s + l] : acc[l];
  float m = kInf;
  for (int l = 0; l < kLanes; ++l) m = acc[l] < m ? acc[l] : m;
  for (; s < count; ++s) m = x[s] < m ? x[s] : m;
  return m;
}

int choose_block(int n, int h, int k) {
  // Keep the block's perturbations and two state buffers within ~384 KiB (L2-resident).
  const long per_lane = (static_cast<long>(h - 1) * n + 4L * n + 8) * 4;
  int b = 256;
  while (b > 16 && per_lane * b > 384 * 1024) b /= 2;
  const int k16 = (k + 15) / 16 * 16;
  while (b > 16 && b / 2 >= k16) b /= 2;
  return b;
}

/// Aligned float buffer (allocated once).
struct FBuf {
  float* p = nullptr;
  std::size_t n = 0;
  void alloc(std::size_t count) {
    n = count;
    p = static_cast<float*>(::operator new[](std::max<std::size_t>(count, 1) * sizeof(float), std::align_val_t{64}));
    std::memset(p, 0, std::max<std::size_t>(count, 1) * sizeof(float));
  }
  ~FBuf() {
    if (p) ::operator delete[](p, std::align_val_t{64});
  }
  FBuf() = default;
  FBuf(const FBuf&) = delete;
  FBuf& operator=(const FBuf&) = delete;
  FBuf(FBuf&& o) noexcept : p(o.p), n(o.n) { o.p = nullptr; }
  float* operator+(std::size_t i) const { return p + i; }
  float& operator[](std::size_t i) const { return p[i]; }
};

struct Worker {
  FBuf x0, x1;          // 2N x B states
  FBuf pert;            // G*4 x B perturbations (flat (i-1)N + r), padded to whole Philox groups
  FBuf z;               // 4 x B normals
  FBuf s_block, out, w; // B
  std::vector<std::uint32_t> c0, w0, w1, w2, w3;  // B
  std::vector<double> blk;                         // (H-1)N weighted sums of one block
  double t_sampling = 0.0, t_rollout = 0.0, t_update = 0.0;
};

struct Chunk {
  double m = std::numeric_limits<double>::infinity();  // running min of S in this chunk
  double sw = 0.0, sw2 = 0.0;                           // sums of exp(-(S - m)/T) and squared
  double sum_s = 0.0;                                   // plain sum of finite S
  long finite = 0;                                      // number of finite S
  std::vector<double> swe;                              // (H-1)N weighted perturbation sums
  std::vector<double> terms;                            // per cost part plain sums
};

struct Entry {
  const CostTerm* term;
  float weight;
};

}  // namespace

struct MppiController::Impl {
  LineModel model;
  double dt;
  MppiSettings s;
  CostSpec cost;
  mppi_detail::MppiConstants c;
  int n, h, k, b, nblocks, nchunks, groups, nflat;
  std::vector<Entry> stage, terminal;  // terminal: weights already multiplied by terminal_weight
  bool terminal_uses_stage = true;
  int nparts = 0;  // stage + terminal + control
  ThreadPool pool;

  // Model constants (float) per span/roller.
  std::vector<float> ea_l, inv_l, r2j, fj, rj, lo_f, hi_f, sigma_f, half_coef_f, r_f;

  // Stored nominal, (H-1) x N row-major [i][r] (deviation or absolute).
  std::vector<double> nom;
  // Per-step float data.
  std::vector<float> xref_f, ueq_f, v0_f;          // H x 2N, H x N, H
  std::vector<float> unom_f, ubar_f;               // (H-1) x N absolute nominal, control-cost reference
  std::vector<float> ca_f, ck_f;                   // (H-1) x N: R ubar, 1/2 R ubar^2
  std::vector<float> x_meas;                       // 2N
  std::vector<double> ueq_d;                       // H x N
  FBuf s_all;                                      // K padded
  std::vector<Worker> workers;
  std::vector<Chunk> chunks;
  std::vector<double> update;  // (H-1)N
  std::uint32_t step_count = 0;
  bool have_good = false;
  ControlOutput out;
  MppiDiagnostics diag;

  Impl(const LineModel& m, double dt_, MppiSettings st, CostSpec cs)
      : model(m), dt(dt_), s(std::move(st)), cost(std::move(cs)), c(mppi_detail::make_constants(model, dt, s)),
        pool(s.threads) {
    cost.validate(model.n());
    n = model.n();
    h = s.horizon;
    k = s.samples;
    nflat = (h - 1) * n;
    groups = (nflat + 3) / 4;
    b = choose_block(n, h, k);
    nblocks = (k + b - 1) / b;
    nchunks = std::min(nblocks, kMaxChunks);
    for (const auto& e : cost.stage) stage.push_back({e.term.get(), static_cast<float>(e.weight)});
    terminal_uses_stage = cost.terminal.empty();
    if (terminal_uses_stage) {
      for (const auto& e : cost.stage)
        terminal.push_back({e.term.get(), static_cast<float>(e.weight * cost.terminal_weight)});
    } else {
      for (const auto& e : cost.terminal)
        terminal.push_back({e.term.get(), static_cast<float>(e.weight * cost.terminal_weight)});
    }
    nparts = static_cast<int>(stage.size() + (terminal_uses_stage ? 0 : terminal.size())) + 1;

    const LineParams& p = model.params();
    for (int i = 0; i < n; ++i) {
      const auto u = static_cast<std::size_t>(i);
      ea_l.push_back(static_cast<float>(p.E[u] * p.A[u] / p.L[u]));
      inv_l.push_back(static_cast<float>(1.0 / p.L[u]));
      r2j.push_back(static_cast<float>(p.R[u] * p.R[u] / p.J[u]));
      fj.push_back(static_cast<float>(p.f[u] / p.J[u]));
      rj.push_back(static_cast<float>(p.R[u] / p.J[u]));
      lo_f.push_back(static_cast<float>(c.lo[u]));
      hi_f.push_back(static_cast<float>(c.hi[u]));
      sigma_f.push_back(static_cast<float>(c.sigma[i]));
      half_coef_f.push_back(static_cast<float>(0.5 * c.coef_is[i]));
      r_f.push_back(static_cast<float>(c.r[i]));
    }
    nom.assign(static_cast<std::size_t>(nflat), 0.0);
    xref_f.assign(static_cast<std::size_t>(h * 2 * n), 0.f);
    ueq_f.assign(static_cast<std::size_t>(h * n), 0.f);
    ueq_d.assign(static_cast<std::size_t>(h * n), 0.0);
    v0_f.assign(static_cast<std::size_t>(h), 0.f);
    unom_f.assign(static_cast<std::size_t>(nflat), 0.f);
    ubar_f.assign(static_cast<std::size_t>(nflat), 0.f);
    ca_f.assign(static_cast<std::size_t>(nflat), 0.f);
    ck_f.assign(static_cast<std::size_t>(nflat), 0.f);
    x_meas.assign(static_cast<std::size_t>(2 * n), 0.f);
    s_all.alloc(static_cast<std::size_t>(nblocks) * b);
    workers.resize(static_cast<std::size_t>(s.threads));
    for (auto& w : workers) {
      const auto ub = static_cast<std::size_t>(b);
      w.x0.alloc(2 * n * ub);
      w.x1.alloc(2 * n * ub);
      w.pert.alloc(static_cast<std::size_t>(groups) * 4 * ub);
      w.z.alloc(4 * ub);
      w.s_block.alloc(ub);
      w.out.alloc(ub);
      w.w.alloc(ub);
      w.c0.assign(ub, 0u);
      w.w0.assign(ub, 0u);
      w.w1.assign(ub, 0u);
      w.w2.assign(ub, 0u);
      w.w3.assign(ub, 0u);
      w.blk.assign(static_cast<std::size_t>(nflat), 0.0);
    }
    chunks.resize(static_cast<std::size_t>(nchunks));
    for (auto& ch : chunks) {
      ch.swe.assign(static_cast<std::size_t>(nflat), 0.0);
      ch.terms.assign(static_cast<std::size_t>(nparts), 0.0);
    }
    update.assign(static_cast<std::size_t>(nflat), 0.0);
    out.u = Eigen::VectorXd::Zero(n);
    diag.controls = Eigen::MatrixXd::Zero(h - 1, n);
    for (const auto& e : cost.stage) diag.term_names.push_back(e.term->name());
    if (!terminal_uses_stage)
      for (const auto& e : cost.terminal) diag.term_names.push_back("phi:" + e.term->name());
    diag.term_names.push_back("control");
    diag.term_share.assign(diag.term_names.size(), 0.0);
  }

  int chunk_begin(int ci) const { return static_cast<int>(static_cast<long>(ci) * nblocks / nchunks); }

  // ---- sampling: the block's clamped perturbations du[(i-1)N + r][s] ----
  void sample_block(Worker& w, int blk, std::uint32_t iteration) const {
    const auto ub = static_cast<std::size_t>(b);
    const std::uint32_t k0 = static_cast<std::uint32_t>(s.seed), k1 = static_cast<std::uint32_t>(s.seed >> 32);
    const std::uint32_t base = static_cast<std::uint32_t>(blk) * static_cast<std::uint32_t>(b);
    for (int l = 0; l < b; ++l) w.c0[static_cast<std::size_t>(l)] = base + static_cast<std::uint32_t>(l);
    for (int g = 0; g < groups; ++g) {
      mppi_detail::philox_lanes(w.c0.data(), b, static_cast<std::uint32_t>(g), iteration, step_count, k0, k1,
                                w.w0.data(), w.w1.data(), w.w2.data(), w.w3.data());
      float* dst = w.pert + static_cast<std::size_t>(g) * 4 * ub;
      mppi_detail::box_muller_lanes(w.w0.data(), w.w1.data(), b, dst, dst + ub);
      mppi_detail::box_muller_lanes(w.w2.data(), w.w3.data(), b, dst + 2 * ub, dst + 3 * ub);
    }
    for (int j = 0; j < nflat; ++j) {
      const int r = j % n;
      float* __restrict e = w.pert + static_cast<std::size_t>(j) * ub;
      const float sg = sigma_f[static_cast<std::size_t>(r)];
      if (c.has_limits) {
        const float un = unom_f[static_cast<std::size_t>(j)];
        const float lo = lo_f[static_cast<std::size_t>(r)], hi = hi_f[static_cast<std::size_t>(r)];
        for (int l = 0; l < b; ++l) {
          float v = un + sg * e[l];
          v = v < lo ? lo : v;
          v = v > hi ? hi : v;
          e[l] = v - un;
        }
      } else {
        for (int l = 0; l < b; ++l) e[l] = sg * e[l];
      }
    }
  }

  // Adds weight * term over the entries into S and the per-part sums.
  void add_terms(Worker& w, const std::vector<Entry>& entries, CostBatch& batch, float scale, int valid,
                 double* part_sums, int part0) const {
    float* __restrict sb = w.s_block.p;
    float* __restrict o = w.out.p;
    for (std::size_t j = 0; j < entries.size(); ++j) {
      entries[j].term->evaluate(batch, o);
      const float f = entries[j].weight * scale;
      for (int l = 0; l < b; ++l) {
        o[l] *= f;
        sb[l] += o[l];
      }
      part_sums[part0 + static_cast<int>(j)] += lane_sum(o, valid);
    }
  }

  // ---- rollouts: S of each lane of the block (eqs. 10, 12, 13) ----
  void rollout_block(Worker& w, int blk, double* part_sums) const {
    const auto ub = static_cast<std::size_t>(b);
    const int valid = std::min(b, k - blk * b);
    float* xa = w.x0.p;
    float* xb = w.x1.p;
    for (int ch = 0; ch < 2 * n; ++ch) {
      const float v = x_meas[static_cast<std::size_t>(ch)];
      float* __restrict d = xa + static_cast<std::size_t>(ch) * ub;
      for (int l = 0; l < b; ++l) d[l] = v;
    }
    float* __restrict sb = w.s_block.p;
    for (int l = 0; l < b; ++l) sb[l] = 0.f;
    const float scale = s.cost_integration == CostIntegration::kDt ? static_cast<float>(dt) : 1.0f;
    const float fdt = static_cast<float>(dt);
    CostBatch batch;
    batch.n = n;
    batch.count = b;
    batch.stride = b;
    batch.dt = dt;
    const int ctrl_part = nparts - 1;
    for (int i = 1; i <= h - 1; ++i) {
      const std::size_t ri = static_cast<std::size_t>(i - 1);  // reference index
      const float* du = w.pert + static_cast<std::size_t>((i - 1) * n) * ub;
      batch.time_index = i;
      batch.terminal = false;
      batch.x = xa;
      batch.x_ref = &xref_f[ri * 2 * n];
      batch.du = du;
      batch.u_nom = &unom_f[ri * n];
      batch.u_eq = &ueq_f[ri * n];
      add_terms(w, stage, batch, scale, valid, part_sums, 0);
      // Control part of q~ (eq. 13): 1/2 coef du^2 + (R ubar) du + 1/2 R ubar^2.
      {
        float* __restrict o = w.out.p;
        for (int l = 0; l < b; ++l) o[l] = 0.f;
        for (int r = 0; r < n; ++r) {
          const std::size_t j = ri * n + static_cast<std::size_t>(r);
          const float hc = half_coef_f[static_cast<std::size_t>(r)], a = ca_f[j], kk = ck_f[j];
          const float* __restrict e = du + static_cast<std::size_t>(r) * ub;
          for (int l = 0; l < b; ++l) o[l] += e[l] * (hc * e[l] + a) + kk;
        }
        for (int l = 0; l < b; ++l) {
          o[l] *= scale;
          sb[l] += o[l];
        }
        part_sums[ctrl_part] += lane_sum(o, valid);
      }
      // Dynamics, eq. (10): x_{i+1} = x_i + (f(x_i) + G (u_nom + du)) dt.
      const float v0 = v0_f[ri];
      for (int sp = 0; sp < n; ++sp) {
        const auto u = static_cast<std::size_t>(sp);
        const float* __restrict T = xa + u * ub;
        const float* __restrict v = xa + (n + u) * ub;
        float* __restrict Tn = xb + u * ub;
        const float eal = ea_l[u], il = inv_l[u];
        if (sp == 0) {
          for (int l = 0; l < b; ++l) Tn[l] = T[l] + fdt * (eal * (v[l] - v0) - il * T[l] * v[l]);
        } else {
          const float* __restrict Tp = xa + (u - 1) * ub;
          const float* __restrict vp = xa + (n + u - 1) * ub;
          for (int l = 0; l < b; ++l)
            Tn[l] = T[l] + fdt * (eal * (v[l] - vp[l]) + il * (Tp[l] * vp[l] - T[l] * v[l]));
        }
      }
      for (int ro = 0; ro < n; ++ro) {
        const auto u = static_cast<std::size_t>(ro);
        const float* __restrict T = xa + u * ub;
        const float* __restrict v = xa + (n + u) * ub;
        const float* __restrict e = du + u * ub;
        float* __restrict vn = xb + (n + u) * ub;
        const float a = r2j[u], fr = fj[u], g = rj[u], un = unom_f[ri * n + u];
        if (ro == n - 1) {
          for (int l = 0; l < b; ++l) vn[l] = v[l] + fdt * (-a * T[l] - fr * v[l] + g * (un + e[l]));
        } else {
          const float* __restrict Tq = xa + (u + 1) * ub;
          for (int l = 0; l < b; ++l) vn[l] = v[l] + fdt * (a * (Tq[l] - T[l]) - fr * v[l] + g * (un + e[l]));
        }
      }
      std::swap(xa, xb);
    }
    // Terminal cost phi at x_H (reference[H-1]).
    batch.time_index = h;
    batch.terminal = true;
    batch.x = xa;
    batch.x_ref = &xref_f[static_cast<std::size_t>(h - 1) * 2 * n];
    batch.du = nullptr;
    batch.u_nom = nullptr;
    batch.u_eq = &ueq_f[static_cast<std::size_t>(h - 1) * n];
    add_terms(w, terminal, batch, scale, valid, part_sums,
              terminal_uses_stage ? 0 : static_cast<int>(stage.size()));
    // Non-finite costs (a diverged rollout) get no weight; padded lanes neither.
    for (int l = 0; l < b; ++l) sb[l] = (sb[l] == sb[l]) ? sb[l] : kInf;
    for (int l = valid; l < b; ++l) sb[l] = kInf;
    std::memcpy(s_all + static_cast<std::size_t>(blk) * ub, sb, ub * sizeof(float));
  }

  // ---- update: merge the block's weighted sums into its chunk (running minimum) ----
  void accumulate_block(Worker& w, Chunk& ch, int blk, double temperature) const {
    const auto ub = static_cast<std::size_t>(b);
    const float* __restrict sb = s_all + static_cast<std::size_t>(blk) * ub;
    const int valid = std::min(b, k - blk * b);
    const float mb = lane_min(sb, b);
    if (!(mb < kInf)) return;  // no finite cost in this block
    // Plain statistics.
    {
      float acc[kLanes] = {};
      float cnt[kLanes] = {};
      for (int s0 = 0; s0 < b; s0 += kLanes)
        for (int l = 0; l < kLanes; ++l) {
          const float x = sb[s0 + l];
          const bool fin = x < kInf;
          acc[l] += fin ? x : 0.f;
          cnt[l] += fin ? 1.f : 0.f;
        }
      for (int l = 0; l < kLanes; ++l) {
        ch.sum_s += acc[l];
        ch.finite += static_cast<long>(cnt[l]);
      }
    }
    (void)valid;
    float* __restrict wt = w.w.p;
    const float inv_t = static_cast<float>(1.0 / temperature);
    for (int l = 0; l < b; ++l) wt[l] = mppi_detail::fast_exp_neg(-(sb[l] - mb) * inv_t);
    const double sw = lane_sum(wt, b);
    const double sw2 = lane_dot(wt, wt, b);
    for (int j = 0; j < nflat; ++j)
      w.blk[static_cast<std::size_t>(j)] = lane_dot(wt, w.pert + static_cast<std::size_t>(j) * ub, b);
    double fc = 1.0, fb = 1.0;  // rescale factors for the chunk and the block
    if (mb < ch.m) {
      fc = std::isfinite(ch.m) ? std::exp(-(ch.m - mb) / temperature) : 0.0;
      ch.m = mb;
    } else {
      fb = std::exp(-(mb - ch.m) / temperature);
    }
    ch.sw = ch.sw * fc + sw * fb;
    ch.sw2 = ch.sw2 * fc * fc + sw2 * fb * fb;
    for (int j = 0; j < nflat; ++j)
      ch.swe[static_cast<std::size_t>(j)] = ch.swe[static_cast<std::size_t>(j)] * fc + w.blk[static_cast<std::size_t>(j)] * fb;
  }

  void reset_chunk(Chunk& ch) const {
    ch.m = std::numeric_limits<double>::infinity();
    ch.sw = ch.sw2 = ch.sum_s = 0.0;
    ch.finite = 0;
    std::fill(ch.swe.begin(), ch.swe.end(), 0.0);
    std::fill(ch.terms.begin(), ch.terms.end(), 0.0);
  }

  // Fills the per-step float arrays from the reference and the stored nominal.
  void prepare_nominal() {
    for (int i = 0; i < h - 1; ++i)
      for (int r = 0; r < n; ++r) {
        const std::size_t j = static_cast<std::size_t>(i * n + r);
        const double ueq = ueq_d[j];  // reference index i = time index i+1 - 1
        double ua, ub;
        if (s.control_cost == ControlCostReference::kDeviation) {
          ua = ueq + nom[j];
          ub = nom[j];
        } else {
          ua = nom[j];
          ub = nom[j];
        }
        unom_f[j] = static_cast<float>(ua);
        ubar_f[j] = static_cast<float>(ub);
        ca_f[j] = static_cast<float>(c.r[r] * ub);
        ck_f[j] = static_cast<float>(0.5 * c.r[r] * ub * ub);
      }
  }

  bool input_valid(const ControlInput& in) const {
    if (in.x == nullptr || in.x->size() != 2 * n || in.reference.empty()) return false;
    if (!state_is_valid(model, *in.x)) return false;
    const std::size_t m = std::min<std::size_t>(in.reference.size(), static_cast<std::size_t>(h));
    for (std::size_t i = 0; i < m; ++i) {
      const ReferencePoint& rp = in.reference[i];
      if (rp.T.size() != n || rp.v.size() != n || rp.u_eq.size() != n || !std::isfinite(rp.v0)) return false;
      if (!rp.T.allFinite() || !rp.v.allFinite() || !rp.u_eq.allFinite()) return false;
    }
    return true;
  }

  void safe_output(const ControlInput& in, ControlStatus st) {
    out.status = st;
    diag.status = st;
    if (!have_good) {
      if (!in.reference.empty() && in.reference[0].u_eq.size() == n && in.reference[0].u_eq.allFinite())
        out.u = in.reference[0].u_eq;
      else
        out.u.setZero();
    }
    for (int r = 0; r < n; ++r)
      out.u[r] = std::clamp(out.u[r], c.lo[static_cast<std::size_t>(r)], c.hi[static_cast<std::size_t>(r)]);
  }

  const ControlOutput& step(const ControlInput& in) {
    const auto t0 = Clock::now();
    for (auto& w : workers) w.t_sampling = w.t_rollout = w.t_update = 0.0;
    out.iterations = 0;
    if (!input_valid(in)) {
      safe_output(in, ControlStatus::kInvalidState);
      out.compute_time_s = seconds(t0, Clock::now());
      diag.time_total_s = out.compute_time_s;
      ++step_count;
      return out;
    }
    // Reference per time index (padded with the last point).
    const std::size_t nref = in.reference.size();
    for (int i = 0; i < h; ++i) {
      const ReferencePoint& rp = in.reference[std::min<std::size_t>(static_cast<std::size_t>(i), nref - 1)];
      for (int r = 0; r < n; ++r) {
        xref_f[static_cast<std::size_t>(i * 2 * n + r)] = static_cast<float>(rp.T[r]);
        xref_f[static_cast<std::size_t>(i * 2 * n + n + r)] = static_cast<float>(rp.v[r]);
        ueq_f[static_cast<std::size_t>(i * n + r)] = static_cast<float>(rp.u_eq[r]);
        ueq_d[static_cast<std::size_t>(i * n + r)] = rp.u_eq[r];
      }
      v0_f[static_cast<std::size_t>(i)] = static_cast<float>(rp.v0);
    }
    for (int ch = 0; ch < 2 * n; ++ch) x_meas[static_cast<std::size_t>(ch)] = static_cast<float>((*in.x)[ch]);

    ControlStatus status = ControlStatus::kOk;
    for (int it = 0; it < s.iterations; ++it) {
      prepare_nominal();
      const auto iter = static_cast<std::uint32_t>(it);
      const bool fused = !(s.target_ess > 0.0);
      const double lam = s.lambda;
      pool.parallel_for(nchunks, [&](int ci, int wi) {
        Worker& w = workers[static_cast<std::size_t>(wi)];
        Chunk& ch = chunks[static_cast<std::size_t>(ci)];
        reset_chunk(ch);
        for (int blk = chunk_begin(ci); blk < chunk_begin(ci + 1); ++blk) {
          const auto a = Clock::now();
          sample_block(w, blk, iter);
          const auto bt = Clock::now();
          rollout_block(w, blk, ch.terms.data());
          const auto ct = Clock::now();
          w.t_sampling += seconds(a, bt);
          w.t_rollout += seconds(bt, ct);
          if (fused) {
            accumulate_block(w, ch, blk, lam);
            w.t_update += seconds(ct, Clock::now());
          }
        }
      });
      double temperature = lam;
      if (!fused) {
        const auto a = Clock::now();
        // Temperature for the target ESS from all costs (serial, deterministic).
        double m = std::numeric_limits<double>::infinity(), sum = 0.0;
        long cnt = 0;
        const long total = static_cast<long>(nblocks) * b;
        for (long q = 0; q < total; ++q) {
          const float x = s_all[static_cast<std::size_t>(q)];
          if (x < kInf) {
            m = std::min<double>(m, x);
            sum += x;
            ++cnt;
          }
        }
        if (cnt > 0) {
          const float mf = static_cast<float>(m);
          auto ess_of = [&](double tmp) {
            const float it_f = static_cast<float>(1.0 / tmp);
            double sw = 0.0, sw2 = 0.0;
            for (int blk = 0; blk < nblocks; ++blk) {
              float* __restrict wt = workers[0].w.p;
              const float* __restrict sb = s_all + static_cast<std::size_t>(blk) * b;
              for (int l = 0; l < b; ++l) wt[l] = mppi_detail::fast_exp_neg(-(sb[l] - mf) * it_f);
              sw += lane_sum(wt, b);
              sw2 += lane_dot(wt, wt, b);
            }
            return sw2 > 0.0 ? sw * sw / sw2 : 0.0;
          };
          temperature = mppi_detail::temperature_for_ess(s.target_ess, sum / static_cast<double>(cnt) - m, ess_of);
        }
        workers[0].t_update += seconds(a, Clock::now());
        pool.parallel_for(nchunks, [&](int ci, int wi) {
          Worker& w = workers[static_cast<std::size_t>(wi)];
          Chunk& ch = chunks[static_cast<std::size_t>(ci)];
          for (int blk = chunk_begin(ci); blk < chunk_begin(ci + 1); ++blk) {
            const auto a2 = Clock::now();
            sample_block(w, blk, iter);
            const auto b2 = Clock::now();
            accumulate_block(w, ch, blk, temperature);
            w.t_sampling += seconds(a2, b2);
            w.t_update += seconds(b2, Clock::now());
          }
        });
      }
      // Combine the chunks in index order (eq. 11).
      const auto a = Clock::now();
      double m = std::numeric_limits<double>::infinity();
      for (const auto& ch : chunks) m = std::min(m, ch.m);
      double sw = 0.0, sw2 = 0.0, sum_s = 0.0;
      long finite = 0;
      std::fill(update.begin(), update.end(), 0.0);
      std::fill(diag.term_share.begin(), diag.term_share.end(), 0.0);
      for (const auto& ch : chunks) {
        sum_s += ch.sum_s;
        finite += ch.finite;
        for (int q = 0; q < nparts; ++q) diag.term_share[static_cast<std::size_t>(q)] += ch.terms[static_cast<std::size_t>(q)];
        if (!std::isfinite(ch.m)) continue;
        const double f = std::exp(-(ch.m - m) / temperature);
        sw += ch.sw * f;
        sw2 += ch.sw2 * f * f;
        for (int j = 0; j < nflat; ++j) update[static_cast<std::size_t>(j)] += ch.swe[static_cast<std::size_t>(j)] * f;
      }
      bool ok = std::isfinite(m) && sw > 0.0 && std::isfinite(sw);
      for (int j = 0; ok && j < nflat; ++j) ok = std::isfinite(update[static_cast<std::size_t>(j)]);
      diag.min_cost = m;
      diag.mean_cost = finite > 0 ? sum_s / static_cast<double>(finite) : std::numeric_limits<double>::infinity();
      diag.ess = ok ? sw * sw / sw2 : 0.0;
      diag.temperature = temperature;
      double total_parts = 0.0;
      for (double v : diag.term_share) total_parts += v;
      for (double& v : diag.term_share) v = total_parts != 0.0 ? v / total_parts : 0.0;
      if (ok) {
        for (int j = 0; j < nflat; ++j) {
          const int r = j % n;
          const double base = s.control_cost == ControlCostReference::kDeviation ? ueq_d[static_cast<std::size_t>(j)] : 0.0;
          double u_abs = base + nom[static_cast<std::size_t>(j)] + update[static_cast<std::size_t>(j)] / sw;
          u_abs = std::clamp(u_abs, c.lo[static_cast<std::size_t>(r)], c.hi[static_cast<std::size_t>(r)]);
          nom[static_cast<std::size_t>(j)] = u_abs - base;
        }
      } else {
        status = ControlStatus::kSolverFailed;
      }
      workers[0].t_update += seconds(a, Clock::now());
      out.iterations = it + 1;
      if (!ok) break;
    }

    // Send u_1 (absolute), record the sequence, then shift and fill (Algorithm 1).
    const bool dev = s.control_cost == ControlCostReference::kDeviation;
    for (int i = 0; i < h - 1; ++i)
      for (int r = 0; r < n; ++r) {
        const std::size_t j = static_cast<std::size_t>(i * n + r);
        diag.controls(i, r) = (dev ? ueq_d[j] : 0.0) + nom[j];
      }
    for (int r = 0; r < n; ++r) out.u[r] = diag.controls(0, r);
    if (!out.u.allFinite()) {
      safe_output(in, ControlStatus::kSolverFailed);
      status = ControlStatus::kSolverFailed;
    } else {
      // kOk, or a failed update whose stored (finite) nominal is still used.
      have_good = true;
    }
    out.status = status;
    out.cost = diag.min_cost;
    for (int i = 0; i + 1 < h - 1; ++i)
      for (int r = 0; r < n; ++r) nom[static_cast<std::size_t>(i * n + r)] = nom[static_cast<std::size_t>((i + 1) * n + r)];
    const std::size_t last = static_cast<std::size_t>((h - 2) * n);
    for (int r = 0; r < n; ++r) {
      const double ueq_end = ueq_d[static_cast<std::size_t>((h - 1) * n + r)];
      switch (s.fill) {
        case FillRule::kRepeatLast: break;
        case FillRule::kEquilibrium: nom[last + r] = dev ? 0.0 : ueq_end; break;
        case FillRule::kZero: nom[last + r] = dev ? -ueq_end : 0.0; break;
      }
    }
    ++step_count;
    diag.status = out.status;
    diag.iterations = out.iterations;
    diag.time_sampling_s = diag.time_rollout_s = diag.time_update_s = 0.0;
    for (const auto& w : workers) {
      diag.time_sampling_s += w.t_sampling;
      diag.time_rollout_s += w.t_rollout;
      diag.time_update_s += w.t_update;
    }
    out.compute_time_s = seconds(t0, Clock::now());
    diag.time_total_s = out.compute_time_s;
    return out;
  }
};

MppiController::MppiController(const LineModel& model, double dt, MppiSettings settings, CostSpec cost)
    : impl_(std::make_unique<Impl>(model, dt, std::move(settings), std::move(cost))) {}
MppiController::~MppiController() = default;
int MppiController::horizon() const { return impl_->h; }
void MppiController::reset() {
  std::fill(impl_->nom.begin(), impl_->nom.end(), 0.0);
  impl_->step_count = 0;
  impl_->have_good = false;
  impl_->out.u.setZero();
  impl_->out.status = ControlStatus::kOk;
}
const ControlOutput& MppiController::step(const ControlInput& in) { return impl_->step(in); }
const MppiDiagnostics& MppiController::last_diagnostics() const { return impl_->diag; }
const MppiSettings& MppiController::settings() const { return impl_->s; }
const Eigen::VectorXd& MppiController::r_diag() const { return impl_->c.r; }
std::span<const float> MppiController::last_costs() const {
  return {impl_->s_all.p, static_cast<std::size_t>(impl_->k)};
}
Eigen::MatrixXd MppiController::nominal() const {
  Eigen::MatrixXd m(impl_->h - 1, impl_->n);
  for (int i = 0; i < impl_->h - 1; ++i)
    for (int r = 0; r < impl_->n; ++r) m(i, r) = impl_->nom[static_cast<std::size_t>(i * impl_->n + r)];
  return m;
}
void MppiController::set_nominal(const Eigen::MatrixXd& nominal) {
  if (nominal.rows() != impl_->h - 1 || nominal.cols() != impl_->n || !nominal.allFinite())
    throw ConfigError("mppi.nominal: must be a finite (H-1) x N matrix");
  for (int i = 0; i < impl_->h - 1; ++i)
    for (int r = 0; r < impl_->n; ++r) impl_->nom[static_cast<std::size_t>(i * impl_->n + r)] = nominal(i, r);
}
int MppiController::block_size() const { return impl_->b; }

}  // namespace r2r
