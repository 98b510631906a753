// Fast CPU MPPI (Algorithm 1, eqs. 8-13): float32 struct-of-arrays rollouts, SIMD over samples,
// a persistent thread pool and counter-based noise.
//
// Work decomposition (fixed by K, N and H only, never by the thread count, so results are
// bitwise identical for any number of threads):
//  * samples are split into blocks of B lanes (B a power of two >= 16); a task is one block;
//  * each block writes its own record (its minimum cost, weighted sums relative to it, per-part
//    cost sums); the records are combined serially in block order (log-sum-exp rescaling to
//    the global minimum, in double).
// Per block: sampling (Philox -> Box-Muller -> scale -> clamp, 16 lanes in registers, straight
// into the block's L1/L2-resident perturbation buffer), rollouts with the stage/terminal costs,
// then the block's weighted sums (update) while the perturbations are still in cache.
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

#if defined(R2R_MPPI_AVX512) && defined(__GNUC__) && !defined(__clang__)
// GCC 12 false positive inside avx512fintrin.h (_mm512_min_ps/_max_ps use _mm512_undefined_ps).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

namespace r2r {

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kLanes = 16;  // lane accumulators for deterministic float reductions
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr int kMaxFused = 4;  // built-in cost terms inlined in the fused rollout pass, per list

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

/// The 16 lane partials of lane_sum / lane_dot (count a multiple of kLanes), into acc.
inline void lane_sum_partials(const float* __restrict x, int count, float* __restrict acc) {
  for (int l = 0; l < kLanes; ++l) acc[l] = 0.f;
  for (int s = 0; s < count; s += kLanes)
    for (int l = 0; l < kLanes; ++l) acc[l] += x[s + l];
}
inline void lane_dot_partials(const float* __restrict w, const float* __restrict x, int count, float* __restrict acc) {
  for (int l = 0; l < kLanes; ++l) acc[l] = 0.f;
  for (int s = 0; s < count; s += kLanes)
    for (int l = 0; l < kLanes; ++l) acc[l] += w[s + l] * x[s + l];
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

struct alignas(64) Worker {
  FBuf x0, x1;          // 2N x B states
  FBuf pert;            // G*4 x B perturbations (flat (i-1)N + r), padded to whole Philox groups
  FBuf z;               // 4 x B normals
  FBuf s_block, out, w; // B
  FBuf pacc;            // nparts x 16 lane partial sums of the cost parts (one block)
  FBuf racc;            // (nflat + 2) x 16 lane partials of the block's weighted sums
  std::vector<std::uint32_t> c0, w0, w1, w2, w3;  // B
  std::vector<std::uint8_t> need;                  // B/16: 16-lane group has a nonzero weight
  double t_sampling = 0.0, t_rollout = 0.0, t_update = 0.0;
};

/// Per-block results, combined in block order (one record per block, cache-line aligned).
struct BlockRecord {
  double m = std::numeric_limits<double>::infinity();  // reference minimum of the weights
  double sw = 0.0, sw2 = 0.0;                           // sums of exp(-(S - m)/T) and squared
  double sum_s = 0.0;                                   // plain sum of finite S
  long finite = 0;                                      // number of finite S
};

/// How the fast rollout evaluates a cost entry: built-in terms inline in the fused dynamics
/// pass (AVX-512 build), everything else through the batched CostTerm interface.
enum class TermKind { kGeneric, kQuadratic, kL1 };

struct Entry {
  const CostTerm* term;
  float weight;
  TermKind kind = TermKind::kGeneric;
  std::vector<float> q;  // kQuadratic: 2N diagonal weights (zero-padded)
};

Entry make_entry(const CostTerm* t, double weight, int n) {
  Entry e{t, static_cast<float>(weight), TermKind::kGeneric, {}};
  if (const auto* qt = dynamic_cast<const QuadraticTracking*>(t)) {
    e.kind = TermKind::kQuadratic;
    e.q.assign(static_cast<std::size_t>(2 * n), 0.f);
    for (int c = 0; c < std::min<int>(2 * n, static_cast<int>(qt->q().size())); ++c)
      e.q[static_cast<std::size_t>(c)] = static_cast<float>(qt->q()[c]);
  } else if (dynamic_cast<const L1Tension*>(t) != nullptr) {
    e.kind = TermKind::kL1;
  }
  return e;
}

}  // namespace

struct MppiController::Impl {
  LineModel model;
  double dt;
  MppiSettings s;
  CostSpec cost;
  mppi_detail::MppiConstants c;
  int n, h, k, b, nblocks, groups, nflat, rec_stride;
  std::vector<Entry> stage, terminal;  // terminal: weights already multiplied by terminal_weight
  bool terminal_uses_stage = true;
  int nparts = 0;  // stage + terminal + control
  ThreadPool pool;

  // Model constants (float) per span/roller.
  std::vector<float> ea_l, inv_l, r2j, fj, rj, lo_f, hi_f, sigma_f, half_coef_f, r_f;
  // Fused rollout: per roller dt-scaled model constants [eal dt, dt/L, R^2/J dt, 1 - f/J dt, R/J dt],
  // per step and roller the nominal's drive term R/J dt u_nom, per step sum_r 1/2 R ubar^2.
  std::vector<float> modc, drive_f, ksum_f;
  // Per flat row (i-1)N + r, padded to whole Philox groups: sigma, lower/upper limits.
  std::vector<float> sg_row, lo_row, hi_row;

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
  std::vector<BlockRecord> recs;  // nblocks
  std::vector<double> rec_swe;    // nblocks x rec_stride: (H-1)N weighted sums, then the part sums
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
    rec_stride = (nflat + nparts_estimate() + 7) / 8 * 8;
    for (const auto& e : cost.stage) stage.push_back(make_entry(e.term.get(), e.weight, m.n()));
    terminal_uses_stage = cost.terminal.empty();
    if (terminal_uses_stage) {
      for (const auto& e : cost.stage)
        terminal.push_back(make_entry(e.term.get(), e.weight * cost.terminal_weight, m.n()));
    } else {
      for (const auto& e : cost.terminal)
        terminal.push_back(make_entry(e.term.get(), e.weight * cost.terminal_weight, m.n()));
    }
    nparts = static_cast<int>(stage.size() + (terminal_uses_stage ? 0 : terminal.size())) + 1;
    // The fused pass inlines at most kMaxFused built-in terms per list; any further ones go
    // through the batched interface like user terms.
    for (auto* list : {&stage, &terminal}) {
      int fused = 0;
      for (auto& e : *list)
        if (e.kind != TermKind::kGeneric && ++fused > kMaxFused) e.kind = TermKind::kGeneric;
    }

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
    for (int i = 0; i < n; ++i) {
      const auto u = static_cast<std::size_t>(i);
      const float fdt = static_cast<float>(dt);
      modc.insert(modc.end(), {ea_l[u] * fdt, inv_l[u] * fdt, r2j[u] * fdt, 1.0f - fj[u] * fdt, rj[u] * fdt});
    }
    drive_f.assign(static_cast<std::size_t>(nflat), 0.f);
    ksum_f.assign(static_cast<std::size_t>(h), 0.f);
    nom.assign(static_cast<std::size_t>(nflat), 0.0);
    xref_f.assign(static_cast<std::size_t>(h * 2 * n), 0.f);
    ueq_f.assign(static_cast<std::size_t>(h * n), 0.f);
    ueq_d.assign(static_cast<std::size_t>(h * n), 0.0);
    v0_f.assign(static_cast<std::size_t>(h), 0.f);
    unom_f.assign(static_cast<std::size_t>(groups) * 4, 0.f);
    sg_row.assign(static_cast<std::size_t>(groups) * 4, 0.f);
    lo_row.assign(static_cast<std::size_t>(groups) * 4, -kInf);
    hi_row.assign(static_cast<std::size_t>(groups) * 4, kInf);
    for (int j = 0; j < nflat; ++j) {
      const auto r = static_cast<std::size_t>(j % n);
      sg_row[static_cast<std::size_t>(j)] = sigma_f[r];
      lo_row[static_cast<std::size_t>(j)] = lo_f[r];
      hi_row[static_cast<std::size_t>(j)] = hi_f[r];
    }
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
      w.pacc.alloc(static_cast<std::size_t>(nparts) * 16);
      w.w.alloc(ub);
      w.racc.alloc(static_cast<std::size_t>(nflat + 2) * kLanes);
      w.c0.assign(ub, 0u);
      w.w0.assign(ub, 0u);
      w.w1.assign(ub, 0u);
      w.w2.assign(ub, 0u);
      w.w3.assign(ub, 0u);
      w.need.assign(ub / 16, 1u);
    }
    recs.resize(static_cast<std::size_t>(nblocks));
    rec_swe.assign(static_cast<std::size_t>(nblocks) * static_cast<std::size_t>(rec_stride), 0.0);
    update.assign(static_cast<std::size_t>(nflat), 0.0);
    out.u = Eigen::VectorXd::Zero(n);
    diag.controls = Eigen::MatrixXd::Zero(h - 1, n);
    for (const auto& e : cost.stage) diag.term_names.push_back(e.term->name());
    if (!terminal_uses_stage)
      for (const auto& e : cost.terminal) diag.term_names.push_back("phi:" + e.term->name());
    diag.term_names.push_back("control");
    diag.term_share.assign(diag.term_names.size(), 0.0);
  }

  int nparts_estimate() const {
    return static_cast<int>(cost.stage.size() + (cost.terminal.empty() ? 0 : cost.terminal.size())) + 1;
  }
  double* rec_sums(int blk) { return &rec_swe[static_cast<std::size_t>(blk) * static_cast<std::size_t>(rec_stride)]; }

  // ---- sampling: the block's clamped perturbations du[(i-1)N + r][s] ----
  // need (nullable): per 16-lane group, whether it is used (target_ess's second pass skips
  // groups whose weights are all exactly zero; their stale, finite values get weight 0).
  template <bool kLimits>
  void sample_block_impl(Worker& w, int blk, std::uint32_t iteration, const std::uint8_t* need) const {
    const auto ub = static_cast<std::size_t>(b);
    const std::uint32_t k0 = static_cast<std::uint32_t>(s.seed), k1 = static_cast<std::uint32_t>(s.seed >> 32);
    const std::uint32_t base = static_cast<std::uint32_t>(blk) * static_cast<std::uint32_t>(b);
#if defined(R2R_MPPI_AVX512)
    const __m512i iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    const __m512i vi = _mm512_set1_epi32(static_cast<int>(iteration)), vs = _mm512_set1_epi32(static_cast<int>(step_count));
    for (int g = 0; g < groups; ++g) {
      float* dst = w.pert + static_cast<std::size_t>(g) * 4 * ub;
      const std::size_t j0 = static_cast<std::size_t>(g) * 4;
      __m512 sg[4], un[4], lo[4], hi[4];
      for (int j = 0; j < 4; ++j) {
        sg[j] = _mm512_set1_ps(sg_row[j0 + static_cast<std::size_t>(j)]);
        un[j] = _mm512_set1_ps(unom_f[j0 + static_cast<std::size_t>(j)]);
        lo[j] = _mm512_set1_ps(lo_row[j0 + static_cast<std::size_t>(j)]);
        hi[j] = _mm512_set1_ps(hi_row[j0 + static_cast<std::size_t>(j)]);
      }
      const __m512i vg = _mm512_set1_epi32(g);
      // Lanes [l0, l0 + 16 Q): Q interleaved Philox calls and 2Q Box-Muller transforms.
      auto do_lanes = [&]<int Q>(int l0) {
        __m512i c0[Q];
        for (int q = 0; q < Q; ++q)
          c0[q] = _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(base + static_cast<std::uint32_t>(l0 + 16 * q))), iota);
        __m512 z[4][Q];
        mppi_detail::philox_normals16xq<Q>(c0, vg, vi, vs, k0, k1, z);
        for (int j = 0; j < 4; ++j)
          for (int q = 0; q < Q; ++q) {
            __m512 v;
            if constexpr (kLimits) {
              v = _mm512_add_ps(un[j], _mm512_mul_ps(sg[j], z[j][q]));
              v = _mm512_min_ps(_mm512_max_ps(v, lo[j]), hi[j]);
              v = _mm512_sub_ps(v, un[j]);
            } else {
              v = _mm512_mul_ps(sg[j], z[j][q]);
            }
            _mm512_store_ps(dst + static_cast<std::size_t>(j) * ub + static_cast<std::size_t>(l0 + 16 * q), v);
          }
      };
      int l0 = 0;
      for (; l0 + 64 <= b; l0 += 64) {
        if (need != nullptr && (need[l0 / 16] | need[l0 / 16 + 1] | need[l0 / 16 + 2] | need[l0 / 16 + 3]) == 0) continue;
        do_lanes.template operator()<4>(l0);
      }
      for (; l0 < b; l0 += 16) {
        if (need != nullptr && need[l0 / 16] == 0) continue;
        do_lanes.template operator()<1>(l0);
      }
    }
#else
    (void)need;
    for (int l = 0; l < b; ++l) w.c0[static_cast<std::size_t>(l)] = base + static_cast<std::uint32_t>(l);
    for (int g = 0; g < groups; ++g) {
      mppi_detail::philox_lanes(w.c0.data(), b, static_cast<std::uint32_t>(g), iteration, step_count, k0, k1,
                                w.w0.data(), w.w1.data(), w.w2.data(), w.w3.data());
      float* dst = w.pert + static_cast<std::size_t>(g) * 4 * ub;
      mppi_detail::box_muller_lanes(w.w0.data(), w.w1.data(), b, dst, dst + ub);
      mppi_detail::box_muller_lanes(w.w2.data(), w.w3.data(), b, dst + 2 * ub, dst + 3 * ub);
    }
    for (int j = 0; j < groups * 4; ++j) {
      float* __restrict e = w.pert + static_cast<std::size_t>(j) * ub;
      const float sg = sg_row[static_cast<std::size_t>(j)];
      if constexpr (kLimits) {
        const float un = unom_f[static_cast<std::size_t>(j)];
        const float lo = lo_row[static_cast<std::size_t>(j)], hi = hi_row[static_cast<std::size_t>(j)];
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
#endif
  }
  void sample_block(Worker& w, int blk, std::uint32_t iteration, const std::uint8_t* need = nullptr) const {
    if (c.has_limits) sample_block_impl<true>(w, blk, iteration, need);
    else sample_block_impl<false>(w, blk, iteration, need);
  }

#if defined(R2R_MPPI_AVX512)
  // target_ess's second pass: the weighted perturbation sums of the block from only the samples
  // with a nonzero weight (weights in w.w). Their lane indices are compacted (vpcompressd), the
  // counter-based noise is regenerated for exactly those samples (Philox counters need not be
  // consecutive), clamped as in sample_block, and summed as w du per flat row in compacted
  // order (deterministic); no perturbation buffer is written.
  void weighted_sums_compacted(Worker& w, int blk, std::uint32_t iteration, double ref_m, BlockRecord& rec) {
    const std::uint32_t k0 = static_cast<std::uint32_t>(s.seed), k1 = static_cast<std::uint32_t>(s.seed >> 32);
    const std::uint32_t base = static_cast<std::uint32_t>(blk) * static_cast<std::uint32_t>(b);
    const float* __restrict wt = w.w.p;
    auto* idx = reinterpret_cast<std::uint32_t*>(w.out.p);  // B lanes of scratch (reused)
    float* wc = w.s_block.p;                                  // compacted weights
    const __m512i iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    int cnt = 0;
    for (int l0 = 0; l0 < b; l0 += 16) {
      const __m512 wv = _mm512_load_ps(wt + l0);
      const __mmask16 nz = _mm512_cmp_ps_mask(wv, _mm512_setzero_ps(), _CMP_GT_OQ);
      const __m512i lanes = _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(base) + l0), iota);
      _mm512_mask_compressstoreu_epi32(idx + cnt, nz, lanes);
      _mm512_mask_compressstoreu_ps(wc + cnt, nz, wv);
      cnt += __builtin_popcount(static_cast<unsigned>(nz));
    }
    const int padded = (cnt + 15) / 16 * 16;
    for (int q = cnt; q < padded; ++q) {
      idx[q] = base;  // any valid counter; weight 0
      wc[q] = 0.0f;
    }
    rec.m = ref_m;
    rec.sw = lane_sum(wt, b);
    rec.sw2 = lane_dot(wt, wt, b);
    double* swe = rec_sums(blk);
    const __m512i vi = _mm512_set1_epi32(static_cast<int>(iteration)), vs = _mm512_set1_epi32(static_cast<int>(step_count));
    for (int g = 0; g < groups; ++g) {
      const std::size_t j0 = static_cast<std::size_t>(g) * 4;
      __m512 sg[4], un[4], lo[4], hi[4], acc[4];
      for (int j = 0; j < 4; ++j) {
        sg[j] = _mm512_set1_ps(sg_row[j0 + static_cast<std::size_t>(j)]);
        un[j] = _mm512_set1_ps(unom_f[j0 + static_cast<std::size_t>(j)]);
        lo[j] = _mm512_set1_ps(lo_row[j0 + static_cast<std::size_t>(j)]);
        hi[j] = _mm512_set1_ps(hi_row[j0 + static_cast<std::size_t>(j)]);
        acc[j] = _mm512_setzero_ps();
      }
      const __m512i vg = _mm512_set1_epi32(g);
      auto do_lanes = [&]<int Q>(int q0) {
        __m512i c0[Q];
        for (int q = 0; q < Q; ++q) c0[q] = _mm512_loadu_si512(idx + q0 + 16 * q);
        __m512 z[4][Q];
        mppi_detail::philox_normals16xq<Q>(c0, vg, vi, vs, k0, k1, z);
        for (int q = 0; q < Q; ++q) {
          const __m512 wq = _mm512_loadu_ps(wc + q0 + 16 * q);
          for (int j = 0; j < 4; ++j) {
            __m512 v;
            if (c.has_limits) {
              v = _mm512_add_ps(un[j], _mm512_mul_ps(sg[j], z[j][q]));
              v = _mm512_min_ps(_mm512_max_ps(v, lo[j]), hi[j]);
              v = _mm512_sub_ps(v, un[j]);
            } else {
              v = _mm512_mul_ps(sg[j], z[j][q]);
            }
            acc[j] = _mm512_fmadd_ps(wq, v, acc[j]);
          }
        }
      };
      int q0 = 0;
      for (; q0 + 64 <= padded; q0 += 64) do_lanes.template operator()<4>(q0);
      for (; q0 < padded; q0 += 16) do_lanes.template operator()<1>(q0);
      for (int j = 0; j < 4; ++j) {
        const int flat = g * 4 + j;
        if (flat < nflat) {
          alignas(64) float lanes[16];
          _mm512_store_ps(lanes, acc[j]);
          double t = 0.0;
          for (int l = 0; l < 16; ++l) t += lanes[l];
          swe[flat] = t;
        }
      }
    }
  }
#endif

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
#if defined(R2R_MPPI_AVX512)
    rollout_block_fused(w, blk, part_sums);
#else
    rollout_block_generic(w, blk, part_sums);
#endif
  }

  // ---- per-block helpers shared by the fused (AVX-512) and generic rollouts ----
  /// Every sample of the block starts at the measured state x_{1|t}; its cost S at 0.
  void begin_block(Worker& w) const {
    const auto ub = static_cast<std::size_t>(b);
    for (int ch = 0; ch < 2 * n; ++ch) {
      const float v = x_meas[static_cast<std::size_t>(ch)];
      float* __restrict d = w.x0.p + static_cast<std::size_t>(ch) * ub;
      for (int l = 0; l < b; ++l) d[l] = v;
    }
    float* __restrict sb = w.s_block.p;
    for (int l = 0; l < b; ++l) sb[l] = 0.f;
  }
  /// Non-finite costs (a diverged rollout) get no weight; padded lanes neither. Stores the
  /// block's costs into s_all.
  void end_block(Worker& w, int blk, int valid) const {
    const auto ub = static_cast<std::size_t>(b);
    float* __restrict sb = w.s_block.p;
    for (int l = 0; l < b; ++l) sb[l] = (sb[l] == sb[l]) ? sb[l] : kInf;
    for (int l = valid; l < b; ++l) sb[l] = kInf;
    std::memcpy(s_all + static_cast<std::size_t>(blk) * ub, sb, ub * sizeof(float));
  }
  CostBatch block_batch() const {
    CostBatch batch;
    batch.n = n;
    batch.count = b;
    batch.stride = b;
    batch.dt = dt;
    return batch;
  }
  /// The stage-cost view of rollout time i (states x, perturbations du; reference[i-1]).
  void set_stage(CostBatch& batch, int i, const float* x, const float* du) const {
    const std::size_t ri = static_cast<std::size_t>(i - 1);
    batch.time_index = i;
    batch.terminal = false;
    batch.x = x;
    batch.x_ref = &xref_f[ri * 2 * n];
    batch.du = du;
    batch.u_nom = &unom_f[ri * n];
    batch.u_eq = &ueq_f[ri * n];
  }
  /// The terminal-cost view at x_H (reference[H-1]).
  void set_terminal(CostBatch& batch, const float* x) const {
    batch.time_index = h;
    batch.terminal = true;
    batch.x = x;
    batch.x_ref = &xref_f[static_cast<std::size_t>(h - 1) * 2 * n];
    batch.du = nullptr;
    batch.u_nom = nullptr;
    batch.u_eq = &ueq_f[static_cast<std::size_t>(h - 1) * n];
  }

#if defined(R2R_MPPI_AVX512)
  // Generic (user) entries of `entries` through the batched interface: S += f out, parts += f out.
  void add_generic_terms(Worker& w, const std::vector<Entry>& entries, CostBatch& batch, float scale, int valid,
                         int part0) const {
    float* __restrict sb = w.s_block.p;
    float* __restrict o = w.out.p;
    for (std::size_t j = 0; j < entries.size(); ++j) {
      if (entries[j].kind != TermKind::kGeneric) continue;
      entries[j].term->evaluate(batch, o);
      const __m512 f = _mm512_set1_ps(entries[j].weight * scale);
      float* pa = w.pacc + static_cast<std::size_t>(part0 + static_cast<int>(j)) * 16;
      __m512 acc = _mm512_load_ps(pa);
      for (int l0 = 0; l0 < b; l0 += 16) {
        const __m512 v = _mm512_mul_ps(_mm512_load_ps(o + l0), f);
        _mm512_store_ps(sb + l0, _mm512_add_ps(_mm512_load_ps(sb + l0), v));
        acc = _mm512_mask_add_ps(acc, lane_mask(valid, l0), acc, v);
      }
      _mm512_store_ps(pa, acc);
    }
  }
  static __mmask16 lane_mask(int valid, int l0) {
    const int m = valid - l0;
    return m >= 16 ? static_cast<__mmask16>(0xFFFF) : (m <= 0 ? static_cast<__mmask16>(0) : static_cast<__mmask16>((1u << m) - 1u));
  }

  // One fused pass over the lanes at time index ti (reference index ri = ti - 1): the built-in
  // stage terms (quadratic 14.A, L1 14.B) and, unless terminal, the control part of q~ (eq. 13)
  // and the dynamics x_{i+1} = x_i + (f(x_i) + G (u_nom + du)) dt (eq. 10) into xb; the states
  // stay in registers from one roller to the next.
  // Dispatch on the number of built-in terms, so that their accumulators live in registers
  // (a runtime-indexed array of them is kept on the stack). Same operations in the same order.
  template <bool kTerminal>
  void fused_pass(Worker& w, const std::vector<Entry>& entries, int part0, const float* xa, float* xb,
                  const float* du, int ri, float scale, int valid) const {
    int fe[kMaxFused];
    int nfe = 0;
    for (int j = 0; j < static_cast<int>(entries.size()) && nfe < kMaxFused; ++j)
      if (entries[static_cast<std::size_t>(j)].kind != TermKind::kGeneric) fe[nfe++] = j;
    switch (nfe) {
      case 0: fused_pass_n<kTerminal, 0>(w, entries, fe, part0, xa, xb, du, ri, scale, valid); break;
      case 1: fused_pass_n<kTerminal, 1>(w, entries, fe, part0, xa, xb, du, ri, scale, valid); break;
      case 2: fused_pass_n<kTerminal, 2>(w, entries, fe, part0, xa, xb, du, ri, scale, valid); break;
      case 3: fused_pass_n<kTerminal, 3>(w, entries, fe, part0, xa, xb, du, ri, scale, valid); break;
      default: fused_pass_n<kTerminal, 4>(w, entries, fe, part0, xa, xb, du, ri, scale, valid); break;
    }
  }
  template <bool kTerminal, int kNfe>
  void fused_pass_n(Worker& w, const std::vector<Entry>& entries, const int* fe, int part0, const float* xa,
                    float* xb, const float* du, int ri, float scale, int valid) const {
    static_assert(kNfe <= kMaxFused);
    const auto ub = static_cast<std::size_t>(b);
    constexpr int nfe = kNfe;
    // Members into locals: the intrinsic stores may alias anything, so members read in the
    // loops would otherwise be reloaded from `this` after every store.
    const int nn = n, bb = b;
    const auto sn = static_cast<std::size_t>(n);
    const float* __restrict modp = modc.data();
    const float* __restrict hcp = half_coef_f.data();
    const float* __restrict cap = ca_f.data();
    const float* __restrict drvp = drive_f.data();
    const float v0r = v0_f[static_cast<std::size_t>(ri)];
    const float ksr = kTerminal ? 0.0f : ksum_f[static_cast<std::size_t>(ri)];
    float* const pctl = w.pacc + static_cast<std::size_t>(nparts - 1) * 16;
    float* const sbp = w.s_block.p;
    bool isq[kMaxFused + 1] = {};
    const float* qv[kMaxFused + 1] = {};
    float wsc[kMaxFused + 1] = {};
    float* pae[kMaxFused + 1] = {};
    for (int e = 0; e < nfe; ++e) {
      const Entry& en = entries[static_cast<std::size_t>(fe[e])];
      isq[e] = en.kind == TermKind::kQuadratic;
      qv[e] = en.q.data();
      wsc[e] = en.weight * scale;
      pae[e] = w.pacc + static_cast<std::size_t>(part0 + fe[e]) * 16;
    }
    const float* xr = &xref_f[static_cast<std::size_t>(ri) * 2 * sn];
    float* __restrict sb = sbp;
    const __m512 vscale = _mm512_set1_ps(scale);
    const __m512 absmask = _mm512_castsi512_ps(_mm512_set1_epi32(0x7fffffff));
    for (int l0 = 0; l0 < bb; l0 += 16) {
      const __mmask16 vm = lane_mask(valid, l0);
      __m512 acc[kMaxFused + 1];
#pragma GCC unroll 5
      for (int e = 0; e <= kMaxFused; ++e) acc[e] = _mm512_setzero_ps();
      __m512 ctrl = _mm512_setzero_ps();
      __m512 T = _mm512_load_ps(xa + l0), v = _mm512_load_ps(xa + sn * ub + l0);
      __m512 vp, tvp;
      if constexpr (!kTerminal) {
        vp = _mm512_set1_ps(v0r);
        tvp = _mm512_setzero_ps();
      }
      for (int r = 0; r < nn; ++r) {
        const auto u = static_cast<std::size_t>(r);
        // Built-in stage terms at x_i.
        const __m512 eT = _mm512_sub_ps(T, _mm512_set1_ps(xr[u]));
        const __m512 ev = _mm512_sub_ps(v, _mm512_set1_ps(xr[sn + u]));
#pragma GCC unroll 4
        for (int e = 0; e < nfe; ++e) {
          if (isq[e]) {
            acc[e] = _mm512_fmadd_ps(_mm512_mul_ps(eT, eT), _mm512_set1_ps(qv[e][u]), acc[e]);
            acc[e] = _mm512_fmadd_ps(_mm512_mul_ps(ev, ev), _mm512_set1_ps(qv[e][sn + u]), acc[e]);
          } else {
            acc[e] = _mm512_add_ps(acc[e], _mm512_and_ps(eT, absmask));
          }
        }
        __m512 Tq, vq;
        if (r + 1 < nn) {
          Tq = _mm512_load_ps(xa + (u + 1) * ub + l0);
          vq = _mm512_load_ps(xa + (sn + u + 1) * ub + l0);
        } else {
          Tq = _mm512_setzero_ps();
          vq = _mm512_setzero_ps();
        }
        if constexpr (!kTerminal) {
          const std::size_t j = static_cast<std::size_t>(ri) * sn + u;
          const __m512 d = _mm512_load_ps(du + u * ub + l0);
          // Control part: du (1/2 coef du + R ubar); sum_r 1/2 R ubar^2 is added once below.
          ctrl = _mm512_fmadd_ps(_mm512_fmadd_ps(_mm512_set1_ps(hcp[u]), d, _mm512_set1_ps(cap[j])), d, ctrl);
          const float* mc = modp + u * 5;
          const __m512 tv = _mm512_mul_ps(T, v);
          // T_n = T + dt (EA/L (v - v_prev) + (T_prev v_prev - T v) / L)
          __m512 Tn = _mm512_fmadd_ps(_mm512_set1_ps(mc[0]), _mm512_sub_ps(v, vp), T);
          Tn = _mm512_fmadd_ps(_mm512_set1_ps(mc[1]), _mm512_sub_ps(tvp, tv), Tn);
          // v_n = v (1 - f/J dt) + R^2/J dt (T_next - T) + R/J dt (u_nom + du)
          __m512 vn = _mm512_fmadd_ps(v, _mm512_set1_ps(mc[3]), _mm512_set1_ps(drvp[j]));
          vn = _mm512_fmadd_ps(_mm512_set1_ps(mc[2]), _mm512_sub_ps(Tq, T), vn);
          vn = _mm512_fmadd_ps(_mm512_set1_ps(mc[4]), d, vn);
          _mm512_store_ps(xb + u * ub + l0, Tn);
          _mm512_store_ps(xb + (sn + u) * ub + l0, vn);
          vp = v;
          tvp = tv;
        }
        T = Tq;
        v = vq;
      }
      __m512 S = _mm512_load_ps(sb + l0);
#pragma GCC unroll 4
      for (int e = 0; e < nfe; ++e) {
        const __m512 val = _mm512_mul_ps(acc[e], _mm512_set1_ps(wsc[e]));
        S = _mm512_add_ps(S, val);
        float* pa = pae[e];
        _mm512_store_ps(pa, _mm512_mask_add_ps(_mm512_load_ps(pa), vm, _mm512_load_ps(pa), val));
      }
      if constexpr (!kTerminal) {
        const __m512 val = _mm512_mul_ps(_mm512_add_ps(ctrl, _mm512_set1_ps(ksr)), vscale);
        S = _mm512_add_ps(S, val);
        float* pa = pctl;
        _mm512_store_ps(pa, _mm512_mask_add_ps(_mm512_load_ps(pa), vm, _mm512_load_ps(pa), val));
      }
      _mm512_store_ps(sb + l0, S);
    }
  }

  void rollout_block_fused(Worker& w, int blk, double* part_sums) const {
    const auto ub = static_cast<std::size_t>(b);
    const int valid = std::min(b, k - blk * b);
    float* xa = w.x0.p;
    float* xb = w.x1.p;
    begin_block(w);
    for (int q = 0; q < nparts * 16; ++q) w.pacc[static_cast<std::size_t>(q)] = 0.f;
    const float scale = s.cost_integration == CostIntegration::kDt ? static_cast<float>(dt) : 1.0f;
    const bool any_generic_stage = std::any_of(stage.begin(), stage.end(), [](const Entry& e) { return e.kind == TermKind::kGeneric; });
    const bool any_generic_term = std::any_of(terminal.begin(), terminal.end(), [](const Entry& e) { return e.kind == TermKind::kGeneric; });
    CostBatch batch = block_batch();
    for (int i = 1; i <= h - 1; ++i) {
      const std::size_t ri = static_cast<std::size_t>(i - 1);
      const float* du = w.pert + static_cast<std::size_t>((i - 1) * n) * ub;
      if (any_generic_stage) {
        set_stage(batch, i, xa, du);
        add_generic_terms(w, stage, batch, scale, valid, 0);
      }
      fused_pass<false>(w, stage, 0, xa, xb, du, static_cast<int>(ri), scale, valid);
      std::swap(xa, xb);
    }
    const int tpart0 = terminal_uses_stage ? 0 : static_cast<int>(stage.size());
    if (any_generic_term) {
      set_terminal(batch, xa);
      add_generic_terms(w, terminal, batch, scale, valid, tpart0);
    }
    fused_pass<true>(w, terminal, tpart0, xa, nullptr, nullptr, h - 1, scale, valid);
    end_block(w, blk, valid);
    for (int q = 0; q < nparts; ++q) {
      double acc = 0.0;
      for (int l = 0; l < 16; ++l) acc += w.pacc[static_cast<std::size_t>(q * 16 + l)];
      part_sums[q] += acc;
    }
  }
#endif

  void rollout_block_generic(Worker& w, int blk, double* part_sums) const {
    const auto ub = static_cast<std::size_t>(b);
    const int valid = std::min(b, k - blk * b);
    float* xa = w.x0.p;
    float* xb = w.x1.p;
    float* __restrict sb = w.s_block.p;
    begin_block(w);
    const float scale = s.cost_integration == CostIntegration::kDt ? static_cast<float>(dt) : 1.0f;
    const float fdt = static_cast<float>(dt);
    CostBatch batch = block_batch();
    const int ctrl_part = nparts - 1;
    for (int i = 1; i <= h - 1; ++i) {
      const std::size_t ri = static_cast<std::size_t>(i - 1);  // reference index
      const float* du = w.pert + static_cast<std::size_t>((i - 1) * n) * ub;
      set_stage(batch, i, xa, du);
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
    set_terminal(batch, xa);
    add_terms(w, terminal, batch, scale, valid, part_sums,
              terminal_uses_stage ? 0 : static_cast<int>(stage.size()));
    end_block(w, blk, valid);
  }

  // ---- update: the block's record (eq. 11 sums relative to the reference minimum ref_m;
  // ref_m = the block's own minimum when < 0 is passed as `global`) ----
  /// ESS (sum w)^2 / sum w^2 of all costs at temperature tmp, w = exp(-(S - m) / tmp) (one
  /// pass; float lanes, double per 1024 samples; fixed order). wt: B floats of scratch.
  double ess_at(float m, double tmp, float* __restrict wt) const {
    const long total = static_cast<long>(nblocks) * b;
    double sw = 0.0, sw2 = 0.0;
#if defined(R2R_MPPI_AVX512)
    (void)wt;
    // exp(-(S - m)/T) = 2^x, x = -(S - m) log2(e) / T: 2^(x - n) by its degree-6 Taylor polynomial
    // (rel. error < 2e-7 on [-1/2, 1/2]), scaled by 2^n with vscalef; x is clamped at -200 (weight 0).
    const __m512 mv = _mm512_set1_ps(m), sc = _mm512_set1_ps(static_cast<float>(-1.4426950408889634 / tmp));
    const __m512 lo = _mm512_set1_ps(-200.0f);
    for (long q0 = 0; q0 < total; q0 += 1024) {
      __m512 a1 = _mm512_setzero_ps(), a2 = _mm512_setzero_ps();
      const long q1 = std::min(total, q0 + 1024);
      for (long q = q0; q < q1; q += 16) {
        __m512 x = _mm512_mul_ps(_mm512_sub_ps(_mm512_load_ps(s_all + static_cast<std::size_t>(q)), mv), sc);
        x = _mm512_max_ps(x, lo);  // also +inf costs: -inf -> -200; NaN never stored
        const __m512 nn = _mm512_roundscale_ps(x, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
        const __m512 f = _mm512_sub_ps(x, nn);  // [-0.5, 0.5]
        __m512 p = _mm512_set1_ps(1.5403530393e-04f);
        p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(1.3333558146e-03f));
        p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(9.6181291076e-03f));
        p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(5.5504108665e-02f));
        p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(2.4022650696e-01f));
        p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(6.9314718056e-01f));
        p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(1.0f));
        const __m512 w = _mm512_scalef_ps(p, nn);
        a1 = _mm512_add_ps(a1, w);
        a2 = _mm512_fmadd_ps(w, w, a2);
      }
      sw += static_cast<double>(_mm512_reduce_add_ps(a1));
      sw2 += static_cast<double>(_mm512_reduce_add_ps(a2));
    }
#else
    const float it_f = static_cast<float>(1.0 / tmp);
    for (long q0 = 0; q0 < total; q0 += b) {
      const float* __restrict sb = s_all + static_cast<std::size_t>(q0);
      for (int l = 0; l < b; ++l) wt[l] = mppi_detail::fast_exp_neg(-(sb[l] - m) * it_f);
      sw += lane_sum(wt, b);
      sw2 += lane_dot(wt, wt, b);
    }
#endif
    return sw2 > 0.0 ? sw * sw / sw2 : 0.0;
  }

  // Plain statistics of the block's costs (finite count and sum).
  void block_stats(int blk, BlockRecord& rec) const {
    const float* __restrict sb = s_all + static_cast<std::size_t>(blk) * static_cast<std::size_t>(b);
    float acc[kLanes] = {};
    float cnt[kLanes] = {};
    for (int s0 = 0; s0 < b; s0 += kLanes)
      for (int l = 0; l < kLanes; ++l) {
        const float x = sb[s0 + l];
        const bool fin = x < kInf;
        acc[l] += fin ? x : 0.f;
        cnt[l] += fin ? 1.f : 0.f;
      }
    rec.sum_s = 0.0;
    rec.finite = 0;
    for (int l = 0; l < kLanes; ++l) {
      rec.sum_s += acc[l];
      rec.finite += static_cast<long>(cnt[l]);
    }
  }

  /// Weights w = exp(-(S - ref_m) / T) of the block into w.w (float).
  void block_weights(Worker& w, int blk, float ref_m, float inv_t) const {
    const float* __restrict sb = s_all + static_cast<std::size_t>(blk) * static_cast<std::size_t>(b);
    float* __restrict wt = w.w.p;
#if defined(R2R_MPPI_AVX512)
    // fast_exp_neg(-(S - ref_m) inv_t) on 16 lanes with the same operations (and the same
    // contractions GCC makes in the scalar loop): bitwise the same weights.
    const __m512 vm = _mm512_set1_ps(ref_m), vit = _mm512_set1_ps(inv_t);
    const __m512 sign = _mm512_castsi512_ps(_mm512_set1_epi32(static_cast<int>(0x80000000u)));
    for (int l0 = 0; l0 < b; l0 += 16) {
      __m512 x = _mm512_mul_ps(_mm512_xor_ps(_mm512_sub_ps(_mm512_load_ps(sb + l0), vm), sign), vit);
      const __mmask16 ok = _mm512_cmp_ps_mask(x, _mm512_set1_ps(-87.0f), _CMP_GE_OQ);
      x = _mm512_maskz_mov_ps(ok, x);
      const __m512 nn = _mm512_roundscale_ps(_mm512_fmadd_ps(x, _mm512_set1_ps(1.44269504088896341f), _mm512_set1_ps(0.5f)),
                                             _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
      __m512 r = _mm512_fnmadd_ps(nn, _mm512_set1_ps(0.693359375f), x);
      r = _mm512_fmadd_ps(nn, _mm512_set1_ps(2.12194440e-4f), r);
      const __m512 z = _mm512_mul_ps(r, r);
      __m512 p = _mm512_fmadd_ps(r, _mm512_set1_ps(1.9875691500e-4f), _mm512_set1_ps(1.3981999507e-3f));
      p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(8.3334519073e-3f));
      p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(4.1665795894e-2f));
      p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.6666665459e-1f));
      p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(5.0000001201e-1f));
      p = _mm512_add_ps(_mm512_fmadd_ps(p, z, r), _mm512_set1_ps(1.0f));
      const __m512 scale = _mm512_castsi512_ps(
          _mm512_slli_epi32(_mm512_add_epi32(_mm512_cvttps_epi32(nn), _mm512_set1_epi32(127)), 23));
      _mm512_store_ps(wt + l0, _mm512_maskz_mul_ps(ok, p, scale));
    }
#else
    for (int l = 0; l < b; ++l) wt[l] = mppi_detail::fast_exp_neg(-(sb[l] - ref_m) * inv_t);
#endif
  }

  /// The weighted sums of the block (weights already in w.w, perturbations in w.pert).
  void block_sums(Worker& w, int blk, double ref_m, BlockRecord& rec) {
    const auto ub = static_cast<std::size_t>(b);
    const float* __restrict wt = w.w.p;
    rec.m = ref_m;
    // Same values as lane_sum / lane_dot per row (b is a multiple of kLanes): first every row's
    // 16 float partials, then their double sums in lane order, rows interleaved (the serial
    // chains of the rows are independent, so they overlap instead of running one after another).
    float* __restrict ra = w.racc.p;
    for (int j = 0; j < nflat; ++j)
      lane_dot_partials(wt, w.pert + static_cast<std::size_t>(j) * ub, b, ra + static_cast<std::size_t>(j) * kLanes);
    lane_sum_partials(wt, b, ra + static_cast<std::size_t>(nflat) * kLanes);
    lane_dot_partials(wt, wt, b, ra + static_cast<std::size_t>(nflat + 1) * kLanes);
    double* swe = rec_sums(blk);
    double tot_sw = 0.0, tot_sw2 = 0.0;
    for (int j = 0; j < nflat; ++j) swe[j] = 0.0;
    for (int l = 0; l < kLanes; ++l) {
      for (int j = 0; j < nflat; ++j) swe[j] += static_cast<double>(ra[static_cast<std::size_t>(j) * kLanes + static_cast<std::size_t>(l)]);
      tot_sw += static_cast<double>(ra[static_cast<std::size_t>(nflat) * kLanes + static_cast<std::size_t>(l)]);
      tot_sw2 += static_cast<double>(ra[static_cast<std::size_t>(nflat + 1) * kLanes + static_cast<std::size_t>(l)]);
    }
    rec.sw = tot_sw;
    rec.sw2 = tot_sw2;
  }

  // Fused path: the block's own minimum is the reference.
  void accumulate_block(Worker& w, int blk, double temperature) {
    BlockRecord& rec = recs[static_cast<std::size_t>(blk)];
    block_stats(blk, rec);
    const float* __restrict sb = s_all + static_cast<std::size_t>(blk) * static_cast<std::size_t>(b);
    const float mb = lane_min(sb, b);
    if (!(mb < kInf)) {  // no finite cost in this block
      rec.m = std::numeric_limits<double>::infinity();
      rec.sw = rec.sw2 = 0.0;
      return;
    }
    block_weights(w, blk, mb, static_cast<float>(1.0 / temperature));
    block_sums(w, blk, mb, rec);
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
        drive_f[j] = modc[static_cast<std::size_t>(r) * 5 + 4] * unom_f[j];
      }
    for (int i = 0; i < h - 1; ++i) {
      float acc = 0.f;
      for (int r = 0; r < n; ++r) acc += ck_f[static_cast<std::size_t>(i * n + r)];
      ksum_f[static_cast<std::size_t>(i)] = acc;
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
      // Pass 1 (one task per block): sample, roll out, and (fused) the block's weighted sums.
      pool.parallel_for(nblocks, [&](int blk, int wi) {
        Worker& w = workers[static_cast<std::size_t>(wi)];
        double* parts = rec_sums(blk) + nflat;
        for (int q = 0; q < nparts; ++q) parts[q] = 0.0;
        const auto a = Clock::now();
        sample_block(w, blk, iter);
        const auto bt = Clock::now();
        rollout_block(w, blk, parts);
        const auto ct = Clock::now();
        w.t_sampling += seconds(a, bt);
        w.t_rollout += seconds(bt, ct);
        if (fused) {
          accumulate_block(w, blk, lam);
          w.t_update += seconds(ct, Clock::now());
        }
      });
      double temperature = lam;
      if (!fused) {
        const auto a = Clock::now();
        // Temperature for the target ESS from all costs (serial, deterministic).
        double gm = std::numeric_limits<double>::infinity(), sum = 0.0;
        long cnt = 0;
        for (int blk = 0; blk < nblocks; ++blk) {
          BlockRecord& rec = recs[static_cast<std::size_t>(blk)];
          block_stats(blk, rec);
          sum += rec.sum_s;
          cnt += rec.finite;
          if (rec.finite > 0) gm = std::min<double>(gm, lane_min(s_all + static_cast<std::size_t>(blk) * static_cast<std::size_t>(b), b));
        }
        const float mf = static_cast<float>(gm);
        if (cnt > 0) {
          float* __restrict wt = workers[0].w.p;
          auto ess_of = [&](double tmp) { return ess_at(mf, tmp, wt); };
          temperature = mppi_detail::temperature_for_ess(s.target_ess, sum / static_cast<double>(cnt) - gm, ess_of);
        }
        workers[0].t_update += seconds(a, Clock::now());
        // Pass 2: weights relative to the global minimum; regenerate the (counter-based)
        // perturbations only for 16-lane groups with a nonzero weight.
        const float inv_t = static_cast<float>(1.0 / temperature);
        pool.parallel_for(nblocks, [&](int blk, int wi) {
          Worker& w = workers[static_cast<std::size_t>(wi)];
          BlockRecord& rec = recs[static_cast<std::size_t>(blk)];
          const auto a2 = Clock::now();
          if (rec.finite == 0) {
            rec.m = std::numeric_limits<double>::infinity();
            rec.sw = rec.sw2 = 0.0;
            return;
          }
          block_weights(w, blk, mf, inv_t);
          // Weights below e^-27.6 = 1e-12 (of the best sample's 1) are set to exactly 0: all K
          // of them together change sum w by < 3e-8 relative (below float rounding), and their
          // perturbations need not be regenerated.
          {
            const float* __restrict sb = s_all + static_cast<std::size_t>(blk) * static_cast<std::size_t>(b);
            const float cut = mf + 27.631021f * static_cast<float>(temperature);
            float* __restrict wt = w.w.p;
            for (int l = 0; l < b; ++l) wt[l] = sb[l] > cut ? 0.0f : wt[l];
          }
          bool any = false;
          for (int l0 = 0; l0 < b; l0 += 16) {
            bool nz = false;
            for (int l = 0; l < 16; ++l) nz |= w.w[static_cast<std::size_t>(l0 + l)] != 0.0f;
            w.need[static_cast<std::size_t>(l0 / 16)] = nz ? 1u : 0u;
            any = any || nz;
          }
          if (!any) {
            rec.m = gm;
            rec.sw = rec.sw2 = 0.0;
            double* swe = rec_sums(blk);
            for (int j = 0; j < nflat; ++j) swe[j] = 0.0;
            w.t_update += seconds(a2, Clock::now());
            return;
          }
          const auto b2 = Clock::now();
#if defined(R2R_MPPI_AVX512)
          weighted_sums_compacted(w, blk, iter, gm, rec);
          w.t_sampling += seconds(b2, Clock::now());
          w.t_update += seconds(a2, b2);
#else
          sample_block(w, blk, iter, w.need.data());
          const auto c2 = Clock::now();
          block_sums(w, blk, gm, rec);
          w.t_sampling += seconds(b2, c2);
          w.t_update += seconds(a2, b2) + seconds(c2, Clock::now());
#endif
        });
      }
      // Combine the block records in index order (eq. 11).
      const auto a = Clock::now();
      double m = std::numeric_limits<double>::infinity();
      for (const auto& rec : recs) m = std::min(m, rec.m);
      double sw = 0.0, sw2 = 0.0, sum_s = 0.0;
      long finite = 0;
      std::fill(update.begin(), update.end(), 0.0);
      std::fill(diag.term_share.begin(), diag.term_share.end(), 0.0);
      for (int blk = 0; blk < nblocks; ++blk) {
        const BlockRecord& rec = recs[static_cast<std::size_t>(blk)];
        const double* swe = rec_sums(blk);
        sum_s += rec.sum_s;
        finite += rec.finite;
        for (int q = 0; q < nparts; ++q) diag.term_share[static_cast<std::size_t>(q)] += swe[nflat + q];
        if (!std::isfinite(rec.m) || rec.sw == 0.0) continue;
        const double f = std::exp(-(rec.m - m) / temperature);
        sw += rec.sw * f;
        sw2 += rec.sw2 * f * f;
        for (int j = 0; j < nflat; ++j) update[static_cast<std::size_t>(j)] += swe[j] * f;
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
