// The rollout phase: the pieces shared by the fused and the generic rollout, and the choice.
#include "rollout.hpp"

#include <cstring>

#include "backend.hpp"
#include "kernels.hpp"

namespace r2r::mppi_detail {

void rollout_block(const Workspace& ws, BlockScratch& w, int blk, double* part_sums) {
  if (ws.unc) {  // the parameter uncertainty (off by default)
    rollout_block_uncertain(ws, w, blk, part_sums);
    return;
  }
  if (ws.fx) {  // the line effects (off by default)
    rollout_block_effects(ws, w, blk, part_sums);
    return;
  }
  ws.backend->rollout_nominal(ws, w, blk, part_sums);  // avx512: the fused kernel; portable: the generic loops
}

void begin_block(const Workspace& ws, BlockScratch& w) {
  const int b = ws.block;
  const auto ub = static_cast<std::size_t>(b);
  for (int ch = 0; ch < 2 * ws.n; ++ch) {
    const float v = ws.x_measured[static_cast<std::size_t>(ch)];
    float* __restrict d = w.x0.p + static_cast<std::size_t>(ch) * ub;
    for (int l = 0; l < b; ++l) d[l] = v;
  }
  float* __restrict sb = w.cost.p;
  for (int l = 0; l < b; ++l) sb[l] = 0.f;
  if (w.control_cost.p != nullptr)
    for (int l = 0; l < b; ++l) w.control_cost.p[l] = 0.f;
}

void end_block(const Workspace& ws, BlockScratch& w, int blk, int valid) {
  const int b = ws.block;
  const auto ub = static_cast<std::size_t>(b);
  float* __restrict sb = w.cost.p;
  for (int l = 0; l < b; ++l) sb[l] = (sb[l] == sb[l]) ? sb[l] : kInf;
  for (int l = valid; l < b; ++l) sb[l] = kInf;
  std::memcpy(ws.costs + static_cast<std::size_t>(blk) * ub, sb, ub * sizeof(float));
  if (w.control_cost.p != nullptr)
    std::memcpy(ws.control_costs + static_cast<std::size_t>(blk) * ub, w.control_cost.p, ub * sizeof(float));
}

CostBatch block_batch(const Workspace& ws) {
  CostBatch batch;
  batch.n = ws.n;
  batch.count = ws.block;
  batch.stride = ws.block;
  batch.dt = ws.dt;
  return batch;
}

void set_stage(const Workspace& ws, CostBatch& batch, int i, const float* x, const float* du) {
  const std::size_t ri = static_cast<std::size_t>(i - 1), n = static_cast<std::size_t>(ws.n);
  batch.time_index = i;
  batch.terminal = false;
  batch.x = x;
  batch.x_ref = &ws.x_ref[ri * 2 * n];
  batch.du = du;
  batch.u_nom = &ws.u_nominal[ri * n];
  batch.u_eq = &ws.u_eq[ri * n];
}

void set_terminal(const Workspace& ws, CostBatch& batch, const float* x) {
  const std::size_t n = static_cast<std::size_t>(ws.n), hl = static_cast<std::size_t>(ws.h - 1);
  batch.time_index = ws.h;
  batch.terminal = true;
  batch.x = x;
  batch.x_ref = &ws.x_ref[hl * 2 * n];
  batch.du = nullptr;
  batch.u_nom = nullptr;
  batch.u_eq = &ws.u_eq[hl * n];
}

}  // namespace r2r::mppi_detail
