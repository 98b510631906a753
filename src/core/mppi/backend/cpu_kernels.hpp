// The kernels that every CPU backend folder (portable/, avx512/) defines, declared once and
// included by each backend's header inside its namespace r2r::mppi_detail::<isa> (after
// ../backend.hpp): the entries of its table (CpuBackend, which documents each) that are the same in
// every backend, and the table made of them with the entries that differ. Deliberately without an
// include guard: one inclusion per backend namespace.

// sampling.cpp
void sample_noise(const Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, const std::uint8_t* need);
void mppi_normals_fast(std::uint64_t seed, std::uint32_t step, std::uint32_t iteration, std::uint32_t sample0,
                       int count, std::uint32_t g, float* out);
void icdf16_words16(const std::uint32_t* w, bool high, float* z);
void box_muller_words16(const std::uint32_t* a, const std::uint32_t* b, float* zc, float* zs);
void philox_lanes(const std::uint32_t* c0, int count, std::uint32_t c1, std::uint32_t c2, std::uint32_t c3,
                  std::uint32_t k0, std::uint32_t k1, std::uint32_t* o0, std::uint32_t* o1, std::uint32_t* o2,
                  std::uint32_t* o3);
// weights.cpp
void block_weights(const Workspace& ws, BlockScratch& w, int blk, float ref_min, float inv_t);
double ess_at(const Workspace& ws, const float* costs, float m, double t, float* scratch);

/// This backend's table: its kernels above, and the entries in which the backends differ.
inline CpuBackend cpu_backend_table(const char* name, decltype(CpuBackend::rollout_nominal) rollout_nominal,
                                    decltype(CpuBackend::weighted_row_sums) weighted_row_sums,
                                    decltype(CpuBackend::regenerate_weighted_sums) regenerate_weighted_sums) {
  return {
      .name = name,
      .sample_noise = &sample_noise,
      .rollout_nominal = rollout_nominal,
      .block_weights = &block_weights,
      .weighted_row_sums = weighted_row_sums,
      .ess_at = &ess_at,
      .regenerate_weighted_sums = regenerate_weighted_sums,
      .mppi_normals_fast = &mppi_normals_fast,
      .icdf16_words16 = &icdf16_words16,
      .box_muller_words16 = &box_muller_words16,
      .philox_lanes = &philox_lanes,
  };
}
