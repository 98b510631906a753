#pragma once
// Private to r2r_core: the one workspace every phase of the fast MPPI works on.
//
// Work decomposition (fixed by K, N and H only, never by the thread count, so results are
// bitwise identical for any number of threads):
//  * samples are split into blocks of B lanes (B a power of two >= 16); a task is one block;
//  * each block writes its own record (its minimum cost, weighted sums relative to it, per-part
//    cost sums); the records are combined serially in block order (log-sum-exp rescaling to
//    the global minimum, in double).
// Everything is allocated here, once, at construction; the phases only read and write it.
#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "r2r/cost.hpp"
#include "r2r/line.hpp"
#include "r2r/mppi.hpp"
#include "common.hpp"

namespace r2r::mppi_detail {

inline constexpr int kLanes = 16;  ///< lane accumulators for deterministic float reductions
inline constexpr float kInf = std::numeric_limits<float>::infinity();
inline constexpr int kMaxFused = 4;  ///< built-in cost terms inlined in the fused rollout, per list

inline double seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

/// 64-byte aligned float buffer, zero-filled, allocated once.
struct FloatBuffer {
  float* p = nullptr;
  std::size_t n = 0;
  void alloc(std::size_t count);
  ~FloatBuffer();
  FloatBuffer() = default;
  FloatBuffer(const FloatBuffer&) = delete;
  FloatBuffer& operator=(const FloatBuffer&) = delete;
  FloatBuffer(FloatBuffer&& o) noexcept : p(o.p), n(o.n) { o.p = nullptr; }
  float* operator+(std::size_t i) const { return p + i; }
  float& operator[](std::size_t i) const { return p[i]; }
};

/// One worker's scratch for the block it is working on.
struct alignas(64) BlockScratch {
  FloatBuffer x0, x1;         ///< 2N x B states (current, next)
  FloatBuffer perturbation;   ///< rows() x B clamped du, flat row (i-1)N + r, whole Philox groups
  FloatBuffer cost;           ///< B: S of each lane
  FloatBuffer term_out;       ///< B: one term's values (also index scratch of the regeneration)
  FloatBuffer weight;         ///< B: w of each lane
  FloatBuffer part_lanes;     ///< nparts x 16 lane partial sums of the cost parts
  FloatBuffer sum_lanes;      ///< (nflat + 2) x 16 lane partials of the block's weighted sums
  FloatBuffer control_cost;   ///< B: the control part of S (r_follows_temperature only)
  std::vector<std::uint32_t> counter, word0, word1, word2, word3;  ///< B (portable noise)
  std::vector<std::uint8_t> group_needed;  ///< B/16: 16-lane group has a nonzero weight
  FloatBuffer fxa, fxb;        ///< nfx x B effect states (line effects only, effects_rollout.cpp)
  FloatBuffer x_phys;          ///< 2N x B physical state for the costs (slack only: T = max(0, T^v))
  FloatBuffer unc_costs;       ///< M x B path costs under each parameter set (uncertainty sampling only)
  std::vector<double> unc_parts;  ///< nparts: one parameter set's part sums (uncertainty sampling only)
  double t_sampling = 0.0, t_rollout = 0.0, t_update = 0.0;
};

/// Plain statistics of all costs (ESS path): per block its finite count and sum into the records.
struct CostSummary {
  double min = 0.0;     ///< global minimum of the finite costs (+inf when none)
  double mean = 0.0;    ///< their mean
  long finite = 0;      ///< how many are finite
};

/// The records combined in block order (eq. 11): ws.update = sum w du, term_share = the raw
/// part sums (not normalised).
struct Combined {
  double min = 0.0, sum_w = 0.0, sum_w2 = 0.0, mean = 0.0;
  bool ok = false;  ///< finite minimum, sum w > 0 and a finite update
  double ess() const { return ok ? sum_w * sum_w / sum_w2 : 0.0; }
};

struct CpuBackend;  // backend.hpp: one CPU backend's kernels

/// Per-block results, combined in block order.
struct BlockRecord {
  double reference_min = std::numeric_limits<double>::infinity();  ///< the weights' reference minimum
  double sum_w = 0.0, sum_w2 = 0.0;  ///< sums of exp(-(S - reference_min)/T) and squared
  double sum_cost = 0.0;             ///< plain sum of finite S
  long finite = 0;                   ///< number of finite S
};

/// How the fast rollout evaluates a cost entry, from the term's declared kind: built-in terms
/// inline in the fused dynamics pass (AVX-512 backend), everything else through the batched
/// CostTerm interface.
struct RolloutEntry {
  const CostTerm* term = nullptr;
  float weight = 0.0f;
  CostTermKind kind = CostTermKind::kCustom;  ///< kCustom: evaluated through the interface
  std::vector<float> q;                       ///< kQuadratic: 2N diagonal weights (zero-padded)
};

/// Per roller, the rollout model of eq. (10) in float: T' = EA/L (v - v_prev) + (T_prev v_prev -
/// T v) / L, v' = R^2/J (T_next - T) - f/J v + R/J u.
struct RollerModel {
  float ea_over_l, inv_l, r2_over_j, f_over_j, r_over_j;
};
/// The same, multiplied by the sub-step h_sub (= dt with one sub-step), for the fused
/// explicit-Euler step (keep = 1 - f/J h_sub).
struct RollerStep {
  float ea_over_l_dt, dt_over_l, r2_over_j_dt, keep, r_over_j_dt;
};

/// Samples per block: the block's perturbations and two state buffers within ~768 KiB (chosen by
/// measurement, docs/mppi.md; 256 lanes up to N ~ 40 at H = 9, so the paper's line is unaffected).
int choose_block_size(int n, int h, int k);

struct Workspace {
  Workspace(const LineModel& model, double dt, MppiSettings settings, CostSpec cost);

  // ---- configuration ----
  LineModel model;
  double dt;
  int substeps;   ///< model sub-steps per period (settings.model_substeps)
  double h_sub;   ///< [s] dt / substeps: the rollout model's Euler step
  MppiSettings settings;
  CostSpec cost;
  MppiConstants constants;
  const CpuBackend* backend;  ///< the kernels of settings.isa's backend (backend.hpp)
  int n, h, k;       ///< rollers, horizon, samples
  int block;         ///< B, samples per block
  int nblocks;       ///< ceil(K / B)
  int nflat;         ///< (H-1) N controls
  int group_rows;    ///< flat rows per Philox call: 4 (Box-Muller) or 8 (icdf16)
  int groups;        ///< Philox groups of group_rows flat rows
  int rows() const { return groups * group_rows; }  ///< flat rows padded to whole groups
  int nparts;        ///< cost parts: stage entries, own terminal entries, control
  int sums_stride;   ///< doubles per block in block_sums
  float cost_scale;  ///< dt (CostIntegration::kDt) or 1
  std::vector<RolloutEntry> stage, terminal;  ///< terminal weights include terminal_weight
  bool terminal_uses_stage = true;
  int terminal_part0 = 0;  ///< first part index of the terminal entries
  bool any_custom_stage = false, any_custom_terminal = false;

  // ---- model and exploration constants ----
  std::vector<RollerModel> roller;
  std::vector<RollerStep> roller_step;
  std::vector<float> ctrl_quad_half;      ///< per roller 1/2 (importance-sampling coefficient)
  std::vector<float> row_sigma, row_lo, row_hi;  ///< per flat row: sigma and torque limits

  // ---- per step: the reference and the measured state ----
  std::vector<float> x_ref;      ///< H x 2N
  std::vector<float> u_eq;       ///< H x N
  std::vector<double> u_eq_d;    ///< H x N
  std::vector<float> v0;         ///< H unwind speeds
  std::vector<float> x_measured; ///< 2N
  std::uint32_t step_count = 0;
  /// Drive limits (MppiSettings::rate_limit / input_delay; set by the controller, sampling.cpp):
  bool drive_clamp = false;        ///< clamp the samples to the rate limit / the delayed first move
  std::vector<float> rate_step;    ///< N: rate_limit dt (+inf where none)
  std::vector<float> u_start;      ///< N: the torque the rollouts start from (last emitted)

  // ---- line effects in the rollouts (settings.effects, effects_rollout.cpp) ----
  bool fx = false;                ///< any rollout effect: the effects rollout replaces both paths
  bool fx_slack = false;
  int nfx = 0;                    ///< effect-state rows: N applied torques, radius (rewind), (w_m, d) per backlash roller
  int fx_ir = -1, fx_ibl = -1;    ///< rows of the radius and of the first backlash roller (-1: none)
  std::vector<float> lag_alpha;   ///< N: 1 - exp(-h_sub / tau) per sub-step (0: no lag, the command acts)
  std::vector<int> bl_slot;       ///< N: backlash slot or -1
  std::vector<float> bl_jm, bl_jl;  ///< N: motor and roller inertias (backlash rollers)
  std::vector<float> fx_r, fx_f;    ///< N: R and f of the controller's line
  float bl_gap = 0, bl_k = 0, bl_c = 0;
  float rw_th = 0, rw_jc = 0, rw_c4 = 0, rw_rc4 = 0, rw_jd = 0;  ///< h, J_core, 1/2 pi rho w, R_core^4, 2 pi rho w
  std::vector<float> fx_x0;       ///< 2N: the start state, tensions virtual (slack)
  std::vector<float> fx_s0;       ///< nfx: the effects' start state

  // ---- the line's parameter uncertainty in the rollouts (settings.uncertainty_*, rollout_uncertain.cpp) ----
  bool unc = false;                  ///< uncertainty sampling on: its rollout replaces both paths
  int unc_m = 0;                     ///< M parameter sets per step
  int unc_tail = 0;                  ///< risk = cvar: the worst costs averaged (ceil((1 - alpha) M))
  std::vector<RollerModel> unc_roller;  ///< M x N: this step's sets (prepare_uncertainty)

  // ---- per iteration: the nominal sequence and its control-cost coefficients ----
  std::vector<double> nominal;       ///< (H-1) x N, stored as deviation or absolute
  std::vector<float> u_nominal;      ///< rows(): absolute nominal torque per flat row
  std::vector<float> ctrl_linear;    ///< (H-1) x N: R ubar
  std::vector<float> ctrl_const;     ///< (H-1) x N: 1/2 R ubar^2
  std::vector<float> ctrl_const_sum; ///< H: sum_r 1/2 R ubar^2 per time step
  std::vector<float> nominal_drive;  ///< (H-1) x N: R/J dt u_nom

  // ---- results ----
  FloatBuffer costs;           ///< K padded to whole blocks: S_k
  FloatBuffer control_costs;   ///< K padded: the control part of S_k (r_follows_temperature only)
  FloatBuffer tempered_costs;  ///< K padded: S_k at a trial temperature (r_follows_temperature only)
  std::vector<BlockScratch> scratch;  ///< one per worker
  std::vector<BlockRecord> records;   ///< one per block
  std::vector<double> block_sums;     ///< nblocks x sums_stride: (H-1)N weighted du sums, part sums
  std::vector<double> update;         ///< (H-1)N: combined sum w du

  double* sums(int blk) { return &block_sums[static_cast<std::size_t>(blk) * static_cast<std::size_t>(sums_stride)]; }
  double* part_sums(int blk) { return sums(blk) + nflat; }
  const float* block_costs(int blk) const { return costs + static_cast<std::size_t>(blk) * static_cast<std::size_t>(block); }
  int valid_lanes(int blk) const { return std::min(block, k - blk * block); }
  void setup_effects();  ///< the effects' constants (effects_rollout.cpp)
  bool deviation() const { return settings.control_cost == ControlCostReference::kDeviation; }
};

}  // namespace r2r::mppi_detail
