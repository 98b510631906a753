// The weights phase: eq. (11) weights per block, the block's weighted sums, the ESS temperature
// search and the serial combination of the block records (log-sum-exp rescaling, in double). The
// weights, the ESS and the weighted row sums are the backend's kernels (backend.hpp).
#include "weights.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "backend.hpp"
#include "lanes.hpp"
#include "sampling.hpp"

namespace r2r::mppi_detail {

void weighted_row_sums_reference(const float* wt, const float* rows, std::size_t stride, int nrows, double* swe,
                                 float* lanes) {
  const int b = static_cast<int>(stride);
  for (int j = 0; j < nrows; ++j)
    lane_dot_partials(wt, rows + static_cast<std::size_t>(j) * stride, b, lanes + static_cast<std::size_t>(j) * kLanes);
  for (int j = 0; j < nrows; ++j) swe[j] = 0.0;
  for (int l = 0; l < kLanes; ++l)
    for (int j = 0; j < nrows; ++j) swe[j] += static_cast<double>(lanes[static_cast<std::size_t>(j) * kLanes + static_cast<std::size_t>(l)]);
}

namespace {

// Plain statistics of the block's costs (finite count and sum).
void block_stats(const Workspace& ws, int blk, BlockRecord& rec) {
  const int b = ws.block;
  const float* __restrict sb = ws.block_costs(blk);
  float acc[kLanes] = {};
  float cnt[kLanes] = {};
  for (int s0 = 0; s0 < b; s0 += kLanes)
    for (int l = 0; l < kLanes; ++l) {
      const float x = sb[s0 + l];
      const bool fin = x < kInf;
      acc[l] += fin ? x : 0.f;
      cnt[l] += fin ? 1.f : 0.f;
    }
  rec.sum_cost = 0.0;
  rec.finite = 0;
  for (int l = 0; l < kLanes; ++l) {
    rec.sum_cost += acc[l];
    rec.finite += static_cast<long>(cnt[l]);
  }
}

/// The weighted sums of the block (weights in w.weight, perturbations in w.perturbation).
void weighted_sums(Workspace& ws, BlockScratch& w, int blk, double ref_min, BlockRecord& rec) {
  const int b = ws.block, nflat = ws.nflat;
  const auto ub = static_cast<std::size_t>(b);
  const float* __restrict wt = w.weight.p;
  rec.reference_min = ref_min;
  // Same values as lane_sum / lane_dot per row (b is a multiple of kLanes): every row's 16 float
  // lane partials, then their double sum in lane order (on AVX-512 16 rows at a time).
  float* __restrict ra = w.sum_lanes.p;
  double* swe = ws.sums(blk);
  ws.backend->weighted_row_sums(wt, w.perturbation.p, ub, nflat, swe, ra);
  lane_sum_partials(wt, b, ra + static_cast<std::size_t>(nflat) * kLanes);
  lane_dot_partials(wt, wt, b, ra + static_cast<std::size_t>(nflat + 1) * kLanes);
  double tot_sw = 0.0, tot_sw2 = 0.0;
  for (int l = 0; l < kLanes; ++l) {
    tot_sw += static_cast<double>(ra[static_cast<std::size_t>(nflat) * kLanes + static_cast<std::size_t>(l)]);
    tot_sw2 += static_cast<double>(ra[static_cast<std::size_t>(nflat + 1) * kLanes + static_cast<std::size_t>(l)]);
  }
  rec.sum_w = tot_sw;
  rec.sum_w2 = tot_sw2;
}

void no_weight(BlockRecord& rec) {
  rec.reference_min = std::numeric_limits<double>::infinity();
  rec.sum_w = rec.sum_w2 = 0.0;
}

}  // namespace

void accumulate_block(Workspace& ws, BlockScratch& w, int blk, double temperature) {
  BlockRecord& rec = ws.records[static_cast<std::size_t>(blk)];
  block_stats(ws, blk, rec);
  const float mb = lane_min(ws.block_costs(blk), ws.block);
  if (!(mb < kInf)) return no_weight(rec);  // no finite cost in this block
  ws.backend->block_weights(ws, w, blk, mb, static_cast<float>(1.0 / temperature));
  weighted_sums(ws, w, blk, mb, rec);
}

CostSummary summarize_costs(Workspace& ws) {
  CostSummary s;
  s.min = std::numeric_limits<double>::infinity();
  double sum = 0.0;
  for (int blk = 0; blk < ws.nblocks; ++blk) {
    BlockRecord& rec = ws.records[static_cast<std::size_t>(blk)];
    block_stats(ws, blk, rec);
    sum += rec.sum_cost;
    s.finite += rec.finite;
    if (rec.finite > 0) s.min = std::min<double>(s.min, lane_min(ws.block_costs(blk), ws.block));
  }
  s.mean = s.finite > 0 ? sum / static_cast<double>(s.finite) : std::numeric_limits<double>::infinity();
  return s;
}

double ess_at(const Workspace& ws, const float* costs, float m, double t, float* __restrict scratch) {
  return ws.backend->ess_at(ws, costs, m, t, scratch);
}

double temperature_for_target(const Workspace& ws, const CostSummary& summary, double target, float* scratch) {
  if (summary.finite == 0) return ws.settings.lambda;
  const float mf = static_cast<float>(summary.min);
  auto ess_of = [&](double t) { return ess_at(ws, ws.costs.p, mf, t, scratch); };
  return temperature_for_ess(target, summary.mean - summary.min, ess_of);
}

double temperature_with_following_r(Workspace& ws, CostSummary& summary, double target, float* scratch) {
  const double lambda = ws.settings.lambda;
  if (summary.finite == 0) return lambda;
  const auto total = static_cast<std::size_t>(ws.nblocks) * static_cast<std::size_t>(ws.block);
  const float* __restrict s = ws.costs.p;
  const float* __restrict c = ws.control_costs.p;
  float* __restrict adj = ws.tempered_costs.p;
  auto temper = [&](double t) {  // the costs at R(t) into adj; returns their minimum
    const float f = static_cast<float>(t / lambda - 1.0);
    float m = kInf;
    for (std::size_t q = 0; q < total; ++q) {
      float v = s[q] < kInf ? s[q] + f * c[q] : kInf;
      v = v < kInf ? v : kInf;  // NaN -> +inf (no weight)
      adj[q] = v;
      m = v < m ? v : m;
    }
    return m;
  };
  auto ess_of = [&](double t) {
    const float m = temper(t);
    return m < kInf ? ess_at(ws, adj, m, t, scratch) : 0.0;
  };
  const double t = temperature_for_ess(target, summary.mean - summary.min, ess_of);
  temper(t);
  std::memcpy(ws.costs.p, adj, total * sizeof(float));
  summary = summarize_costs(ws);
  return t;
}

void reweight_block(Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, const CostSummary& summary,
                    double temperature) {
  using Clock = std::chrono::steady_clock;
  BlockRecord& rec = ws.records[static_cast<std::size_t>(blk)];
  const auto a = Clock::now();
  if (rec.finite == 0) return no_weight(rec);
  const double gm = summary.min;
  const float mf = static_cast<float>(gm);
  ws.backend->block_weights(ws, w, blk, mf, static_cast<float>(1.0 / temperature));
  // Weights below e^-27.6 = 1e-12 (of the best sample's 1) are set to exactly 0: all K of them
  // together change sum w by < 3e-8 relative (below float rounding), and their perturbations
  // need not be regenerated.
  const int b = ws.block;
  {
    const float* __restrict sb = ws.block_costs(blk);
    const float cut = mf + 27.631021f * static_cast<float>(temperature);
    float* __restrict wt = w.weight.p;
    for (int l = 0; l < b; ++l) wt[l] = sb[l] > cut ? 0.0f : wt[l];
  }
  bool any = false;
  for (int l0 = 0; l0 < b; l0 += kLanes) {
    bool nz = false;
    for (int l = 0; l < kLanes; ++l) nz |= w.weight[static_cast<std::size_t>(l0 + l)] != 0.0f;
    w.group_needed[static_cast<std::size_t>(l0 / kLanes)] = nz ? 1u : 0u;
    any = any || nz;
  }
  if (!any) {
    rec.reference_min = gm;
    rec.sum_w = rec.sum_w2 = 0.0;
    double* swe = ws.sums(blk);
    for (int j = 0; j < ws.nflat; ++j) swe[j] = 0.0;
    w.t_update += seconds(a, Clock::now());
    return;
  }
  const auto b2 = Clock::now();
  // The backends that regenerate the noise of only the nonzero-weight samples do so here. The
  // regeneration computes du from the noise alone; the drive clamp (a sequential clamp along each
  // sample's horizon) needs the whole sequence, so with drive limits the block is re-sampled
  // through sample_block, which applies it, as on a backend without regeneration.
  if (ws.backend->regenerate_weighted_sums != nullptr && !ws.drive_clamp) {
    ws.backend->regenerate_weighted_sums(ws, w, blk, iteration, gm, rec);
    w.t_sampling += seconds(b2, Clock::now());
    w.t_update += seconds(a, b2);
    return;
  }
  sample_block(ws, w, blk, iteration, w.group_needed.data());
  const auto c2 = Clock::now();
  weighted_sums(ws, w, blk, gm, rec);
  w.t_sampling += seconds(b2, c2);
  w.t_update += seconds(a, b2) + seconds(c2, Clock::now());
}

Combined combine_blocks(Workspace& ws, double temperature, std::span<double> part_sums) {
  Combined c;
  c.min = std::numeric_limits<double>::infinity();
  for (const auto& rec : ws.records) c.min = std::min(c.min, rec.reference_min);
  double sum_cost = 0.0;
  long finite = 0;
  std::fill(ws.update.begin(), ws.update.end(), 0.0);
  std::fill(part_sums.begin(), part_sums.end(), 0.0);
  for (int blk = 0; blk < ws.nblocks; ++blk) {
    const BlockRecord& rec = ws.records[static_cast<std::size_t>(blk)];
    const double* swe = ws.sums(blk);
    sum_cost += rec.sum_cost;
    finite += rec.finite;
    for (int q = 0; q < ws.nparts; ++q) part_sums[static_cast<std::size_t>(q)] += swe[ws.nflat + q];
    if (!std::isfinite(rec.reference_min) || rec.sum_w == 0.0) continue;
    const double f = std::exp(-(rec.reference_min - c.min) / temperature);
    c.sum_w += rec.sum_w * f;
    c.sum_w2 += rec.sum_w2 * f * f;
    for (int j = 0; j < ws.nflat; ++j) ws.update[static_cast<std::size_t>(j)] += swe[j] * f;
  }
  c.ok = std::isfinite(c.min) && c.sum_w > 0.0 && std::isfinite(c.sum_w);
  for (int j = 0; c.ok && j < ws.nflat; ++j) c.ok = std::isfinite(ws.update[static_cast<std::size_t>(j)]);
  c.mean = finite > 0 ? sum_cost / static_cast<double>(finite) : std::numeric_limits<double>::infinity();
  return c;
}

}  // namespace r2r::mppi_detail
