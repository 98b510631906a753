#pragma once
// Private to r2r_core: the weights phase. Eq. (11) weights w = exp(-(S - m) / T) per block, the
// block's weighted sums sum w du (relative to the block's reference minimum m), the ESS
// temperature search, and the serial combination of the block records in block order.
#include <cstdint>
#include <span>

#include "workspace.hpp"

namespace r2r::mppi_detail {

/// swe[j] = sum over lanes l in order, in double, of the float lane partials
/// sum_s w[s + l] x_j[s + l] (s in steps of 16), x_j = rows + j stride, j < nrows; stride a
/// multiple of 16 and 64-byte aligned rows. lanes: nrows x 16 floats of scratch (portable path).
/// On AVX-512 16 rows at a time, bitwise the same as weighted_row_sums_reference (tested).
/// weighted_row_sums: the default backend's kernel (the test hook; the phase calls its own
/// workspace's backend); weighted_row_sums_reference: the portable backend's.
void weighted_row_sums(const float* wt, const float* rows, std::size_t stride, int nrows, double* swe, float* lanes);
void weighted_row_sums_reference(const float* wt, const float* rows, std::size_t stride, int nrows, double* swe,
                                 float* lanes);

/// Fused path (fixed temperature): the block's own minimum is the reference; weights and sums
/// while the block's perturbations are still in cache.
void accumulate_block(Workspace& ws, BlockScratch& w, int blk, double temperature);

/// Plain statistics of all costs (ESS path; CostSummary, workspace.hpp).
CostSummary summarize_costs(Workspace& ws);

/// ESS (sum w)^2 / sum w^2 of all costs at temperature t, w = exp(-(S - m) / t) (one pass;
/// float lanes, double per 1024 samples (AVX-512) or per block (portable); fixed order): the
/// workspace's backend's kernel.
double ess_at(const Workspace& ws, const float* costs, float m, double t, float* __restrict scratch);

/// Temperature whose ESS is close to target (temperature_for_ess on the summary's spread).
double temperature_for_target(const Workspace& ws, const CostSummary& summary, double target, float* scratch);

/// r_follows_temperature: with R = T G^T (B B^T)^-1 G the costs are S + (T / lambda - 1) C (C the
/// control part at lambda, ws.control_costs); the temperature whose ESS of those costs is close
/// to target. ws.costs and summary are rewritten to the costs at that temperature.
double temperature_with_following_r(Workspace& ws, CostSummary& summary, double target, float* scratch);

/// ESS path, second pass over block blk at the global minimum: weights, weights below 1e-12 of
/// the best set to zero, and the weighted sums from the regenerated (counter-based) noise of only
/// the samples with a nonzero weight.
void reweight_block(Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, const CostSummary& summary,
                    double temperature);

/// The records combined in block order (eq. 11; Combined, workspace.hpp).
Combined combine_blocks(Workspace& ws, double temperature, std::span<double> part_sums);

}  // namespace r2r::mppi_detail
