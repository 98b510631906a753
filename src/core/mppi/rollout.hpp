#pragma once
// Private to r2r_core: the rollout phase. S of each lane of a block (eqs. 10, 12, 13): every
// sample starts at the measured state x_{1|t}, is driven by u_nom + du through the rollout
// model, and sums its stage costs, the control part of q~ and phi at x_H.
//  * fused (AVX-512 backend, backend/avx512/rollout_fused.cpp): the built-in terms (declared
//    kinds kQuadratic / kL1Tension), the control part and the dynamics in one pass over the
//    lanes with the states in registers; custom terms through the batched CostTerm interface;
//  * generic (portable backend, rollout_generic.cpp): one loop per term and per equation, every
//    term through the batched interface.
// rollout_block picks the line effects' or the uncertainty's rollout where on, else the backend's
// rollout_nominal (backend.hpp).
#include "workspace.hpp"

namespace r2r::mppi_detail {

/// Rolls out block blk (perturbations in w.perturbation) into ws.costs; adds the block's
/// per-part cost sums (lanes < valid) into part_sums.
void rollout_block(const Workspace& ws, BlockScratch& w, int blk, double* part_sums);

/// The generic rollout: the portable backend's rollout_nominal (backend.hpp).
void rollout_block_generic(const Workspace& ws, BlockScratch& w, int blk, double* part_sums);
/// One explicit-Euler sub-step (ws.h_sub) of the rollout model at reference index ri, from the
/// block's states xa into xb (both paths; the fused one after its first sub-step; the uncertainty
/// rollout with each parameter set as rm).
void model_substep(const Workspace& ws, const float* xa, float* xb, const float* du, std::size_t ri,
                   const RollerModel* rm = nullptr);

/// The rollout with the line effects (settings.effects; effects_rollout.cpp): replaces both
/// paths when any effect is on (the fused kernel has no effects: it falls back to this one).
void rollout_block_effects(const Workspace& ws, BlockScratch& w, int blk, double* part_sums);

/// The rollout under the line's parameter uncertainty (settings.uncertainty_*; rollout_uncertain.cpp):
/// every lane under each of the step's M parameter sets, S = their mean or CVaR. Replaces both
/// paths when on (the fused kernel holds one model: it falls back to this generic one).
void rollout_block_uncertain(const Workspace& ws, BlockScratch& w, int blk, double* part_sums);

// ---- pieces shared by the paths ----
/// Adds weight * term over the entries into S and the per-part sums (rollout_generic.cpp).
void add_terms(const Workspace& ws, BlockScratch& w, const std::vector<RolloutEntry>& entries, CostBatch& batch,
               int valid, double* part_sums, int part0);
/// Control part of q~ (eq. 13) at reference index ri (rollout_generic.cpp).
void add_control_part(const Workspace& ws, BlockScratch& w, std::size_t ri, const float* du, int valid,
                      double* part_sums);
/// Every sample of the block starts at the measured state; its cost S (and control part) at 0.
void begin_block(const Workspace& ws, BlockScratch& w);
/// Non-finite costs (a diverged rollout) get no weight; padded lanes neither. Stores the
/// block's costs (and control parts) into ws.costs (ws.control_costs).
void end_block(const Workspace& ws, BlockScratch& w, int blk, int valid);
CostBatch block_batch(const Workspace& ws);
/// The stage-cost view of rollout time i (states x, perturbations du; reference[i-1]).
void set_stage(const Workspace& ws, CostBatch& batch, int i, const float* x, const float* du);
/// The terminal-cost view at x_H (reference[H-1]).
void set_terminal(const Workspace& ws, CostBatch& batch, const float* x);

}  // namespace r2r::mppi_detail
