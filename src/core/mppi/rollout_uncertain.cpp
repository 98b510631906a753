// The rollout under the line's parameter uncertainty (MppiSettings::uncertainty_*; docs/mppi.md
// "Sampling the parameter uncertainty"): every lane of the block (one control perturbation) is
// rolled out under each of this step's M parameter sets (ws.unc_roller, drawn by
// prepare_uncertainty), the generic way (one loop per term and per equation); its path cost S is
// the mean or the CVaR_alpha of the M path costs. The per-part sums are the mean over the sets.
// Used by both CPU backends when on (the fused kernel holds one model and falls back here).
#include <algorithm>
#include <cstring>
#include <utility>

#include "rollout.hpp"
#include "uncertainty.hpp"

namespace r2r::mppi_detail {

void rollout_block_uncertain(const Workspace& ws, BlockScratch& w, int blk, double* part_sums) {
  const int b = ws.block, m_count = ws.unc_m;
  const auto ub = static_cast<std::size_t>(b);
  const int valid = ws.valid_lanes(blk);
  double* parts = w.unc_parts.data();
  const double inv_m = 1.0 / static_cast<double>(m_count);
  for (int m = 0; m < m_count; ++m) {
    const RollerModel* rm = &ws.unc_roller[static_cast<std::size_t>(m * ws.n)];
    float* xa = w.x0.p;
    float* xb = w.x1.p;
    std::fill(parts, parts + ws.nparts, 0.0);
    begin_block(ws, w);  // S (and the control part: the same under every set, kept once) at 0
    CostBatch batch = block_batch(ws);
    for (int i = 1; i <= ws.h - 1; ++i) {
      const std::size_t ri = static_cast<std::size_t>(i - 1);
      const float* du = w.perturbation + static_cast<std::size_t>((i - 1) * ws.n) * ub;
      set_stage(ws, batch, i, xa, du);
      add_terms(ws, w, ws.stage, batch, valid, parts, 0);
      add_control_part(ws, w, ri, du, valid, parts);
      for (int s = 0; s < ws.substeps; ++s) {
        model_substep(ws, xa, xb, du, ri, rm);
        std::swap(xa, xb);
      }
    }
    set_terminal(ws, batch, xa);
    add_terms(ws, w, ws.terminal, batch, valid, parts, ws.terminal_part0);
    std::memcpy(w.unc_costs.p + static_cast<std::size_t>(m) * ub, w.cost.p, ub * sizeof(float));
    for (int q = 0; q < ws.nparts; ++q) part_sums[q] += parts[q] * inv_m;
  }
  // The risk measure per lane (non-finite costs count as +inf), in double like the oracle.
  const bool cvar = ws.settings.risk == UncertaintyRisk::kCvar;
  float* __restrict sb = w.cost.p;
  for (int l = 0; l < b; ++l) {
    double c[kMaxParameterSamples];
    for (int m = 0; m < m_count; ++m) {
      const float v = w.unc_costs.p[static_cast<std::size_t>(m) * ub + static_cast<std::size_t>(l)];
      c[m] = v < kInf ? static_cast<double>(v) : static_cast<double>(kInf);  // NaN -> +inf
    }
    double sum = 0.0;
    if (cvar) {
      std::partial_sort(c, c + ws.unc_tail, c + m_count, [](double x, double y) { return x > y; });
      for (int j = 0; j < ws.unc_tail; ++j) sum += c[j];
      sb[l] = static_cast<float>(sum / static_cast<double>(ws.unc_tail));
    } else {
      for (int m = 0; m < m_count; ++m) sum += c[m];
      sb[l] = static_cast<float>(sum * inv_m);
    }
  }
  end_block(ws, w, blk, valid);
}

}  // namespace r2r::mppi_detail
