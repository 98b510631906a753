// The CUDA MPPI engine (engine.hpp): every phase of a step on the device, the per-sample work in
// the __host__ __device__ functions of sample_ops.hpp (tested on the host against the CPU path).
//
// A step: one host-to-device copy of the input (state, reference, start torque, flags), then
//   begin                     drive clamp of the nominal (rate limit / delay), status reset
//   per iteration:
//     prepare  (nflat)        nominal rows: absolute torque, R ubar, 1/2 R ubar^2
//     rollout  (K)            noise + clamps + rollout + every cost term: S_k and its parts
//     stats    (K / 256)      per block: min, sum, count of the finite S, part sums
//     summary  (1 block)      the blocks in order: min, mean, parts
//     temperature (1 block)   lambda, or the ESS search (Illinois regula falsi on ln T, each ESS
//                             a fixed-order block reduction over the K costs)
//     weights  (K / 256)      w_k = exp(-(S_k - min) / T), the search's 1e-12 cut; per block sums
//     wsums    (K / 256 x rows) per block and flat row: sum_k w_k du_k (du regenerated from the
//                             counters: no K x (H-1)N buffer)
//     colsum   (rows / 256)   per flat row, the blocks in order: sum w du
//     combine  (1 block)      the blocks in order: sum w, sum w^2; update, limits,
//                             drive clamp; a failed update stops the later iterations
//   finish   (1 block)        the plan (clamped), shift and fill
// and one device-to-host copy of the plan and the diagnostics. All reductions have a fixed shape
// (warp shuffles in a fixed pattern, then the warps, then the blocks in index order; no atomics),
// so a run is bitwise deterministic on a given device. The launches are captured once as a CUDA
// graph (R2R_CUDA_GRAPH=0: plain stream launches) to cut the launch overhead.
#include <cuda_runtime.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "../../icdf16_table.hpp"
#include "engine.hpp"
#include "r2r/error.hpp"

namespace r2r::mppi_cuda {

namespace {

constexpr int kThreads = 256;        // threads per block of the per-sample kernels
constexpr int kSearchThreads = 1024;  // the temperature kernel's one block
constexpr int kMaxGridY = 65535;

struct InHeader {
  std::uint32_t step;
  int search;
  int ess_at_lambda;
  int pad;
  double search_target;
};
struct DevState {
  double min, mean, finite, temperature, ess_lambda, sum_w, sum_w2;
  int failed, iterations, ok, pad;
};
struct OutHeader {
  double min, mean, sum_w, sum_w2, temperature, ess_lambda;
  int iterations, ok;
};

/// Device pointers and constants every kernel gets by value.
struct Dev {
  Problem p;
  const double *r, *lo, *hi, *rate_d;
  const InHeader* in;
  const float *x_measured, *x_ref, *v0;
  const double *u_eq, *u_start;
  float* u_start_f;
  double* nominal;
  double* update;
  float *u_nominal, *ctrl_linear, *ctrl_const;
  float *costs, *parts, *weights;
  double *bmin, *bsum, *bcnt, *bparts, *bw, *bw2, *rowpart, *colbad;
  DevState* st;
  OutHeader* out;
  double *out_controls, *out_parts;
  int nb, ncol;  // blocks of 256 samples; blocks of 256 flat rows
  double lambda;
  int deviation, fill;
};

__device__ StepView view_of(const Dev& d, std::uint32_t iteration) {
  StepView s;
  s.x_measured = d.x_measured;
  s.x_ref = d.x_ref;
  s.v0 = d.v0;
  s.u_start = d.u_start_f;
  s.u_nominal = d.u_nominal;
  s.ctrl_linear = d.ctrl_linear;
  s.ctrl_const = d.ctrl_const;
  s.step = d.in->step;
  s.iteration = iteration;
  return s;
}

// ---- fixed-shape block reductions (every thread of the block calls them; all get the result) ----
__device__ double warp_sum(double v) {
  for (int o = 16; o > 0; o >>= 1) v += __shfl_down_sync(0xffffffffu, v, o);
  return v;
}
__device__ double warp_min(double v) {
  for (int o = 16; o > 0; o >>= 1) v = fmin(v, __shfl_down_sync(0xffffffffu, v, o));
  return v;
}
__device__ double warp_max(double v) {
  for (int o = 16; o > 0; o >>= 1) v = fmax(v, __shfl_down_sync(0xffffffffu, v, o));
  return v;
}
template <int kOp>  // 0 sum, 1 min, 2 max
__device__ double block_reduce(double v) {
  __shared__ double sh[32];
  __shared__ double result;
  const int lane = threadIdx.x & 31, warp = threadIdx.x >> 5, nw = (blockDim.x + 31) >> 5;
  v = kOp == 0 ? warp_sum(v) : (kOp == 1 ? warp_min(v) : warp_max(v));
  if (lane == 0) sh[warp] = v;
  __syncthreads();
  if (warp == 0) {
    const double neutral = kOp == 0 ? 0.0 : (kOp == 1 ? __longlong_as_double(0x7ff0000000000000LL)
                                                      : -__longlong_as_double(0x7ff0000000000000LL));
    double x = lane < nw ? sh[lane] : neutral;
    x = kOp == 0 ? warp_sum(x) : (kOp == 1 ? warp_min(x) : warp_max(x));
    if (lane == 0) result = x;
  }
  __syncthreads();
  const double r = result;
  __syncthreads();
  return r;
}
__device__ double block_sum(double v) { return block_reduce<0>(v); }
__device__ double block_min(double v) { return block_reduce<1>(v); }
__device__ double block_max(double v) { return block_reduce<2>(v); }

__device__ bool finite_d(double x) { return x == x && x - x == 0.0; }

__device__ void clamp_nominal_roller(const Dev& d, int r) {
  mppi_cuda::clamp_nominal_roller(d.p.n, d.p.h, r, d.nominal, d.u_eq, d.deviation != 0, d.u_start[r], d.rate_d[r],
                                  d.lo[r], d.hi[r], d.p.input_delay != 0);
}

__global__ void k_begin(Dev d) {
  if (threadIdx.x == 0) {
    d.st->failed = 0;
    d.st->iterations = 0;
    d.st->ok = 0;
    d.st->ess_lambda = 0.0;
  }
  for (int r = threadIdx.x; r < d.p.n; r += blockDim.x) {
    d.u_start_f[r] = static_cast<float>(d.u_start[r]);
    if (d.p.drive_clamp) clamp_nominal_roller(d, r);
  }
}

__global__ void k_prepare(Dev d) {
  if (d.st->failed) return;
  const int j = blockIdx.x * blockDim.x + threadIdx.x;
  if (j >= d.p.nflat) return;
  nominal_row(d.nominal[j], d.u_eq[j], d.r[j % d.p.n], d.deviation != 0, d.u_nominal[j], d.ctrl_linear[j],
              d.ctrl_const[j]);
}

template <int kMaxN>
__global__ void k_rollout(Dev d, std::uint32_t iteration) {
  if (d.st->failed) return;
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= d.p.k) return;
  float T[kMaxN], v[kMaxN], prev_du[kMaxN], parts[kMaxParts];
  const StepView s = view_of(d, iteration);
  d.costs[k] = rollout_sample(d.p, s, static_cast<std::uint32_t>(k), T, v, prev_du, parts);
  for (int q = 0; q < d.p.nparts; ++q) d.parts[static_cast<long>(q) * d.p.k + k] = parts[q];
}

__global__ void k_stats(Dev d) {
  if (d.st->failed) return;
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  const bool valid = k < d.p.k;
  const float c = valid ? d.costs[k] : kInfF;
  const bool fin = c < kInfF;
  const double m = block_min(fin ? static_cast<double>(c) : __longlong_as_double(0x7ff0000000000000LL));
  const double s = block_sum(fin ? static_cast<double>(c) : 0.0);
  const double n = block_sum(fin ? 1.0 : 0.0);
  for (int q = 0; q < d.p.nparts; ++q) {
    const double ps = block_sum(valid ? static_cast<double>(d.parts[static_cast<long>(q) * d.p.k + k]) : 0.0);
    if (threadIdx.x == 0) d.bparts[static_cast<long>(blockIdx.x) * d.p.nparts + q] = ps;
  }
  if (threadIdx.x == 0) {
    d.bmin[blockIdx.x] = m;
    d.bsum[blockIdx.x] = s;
    d.bcnt[blockIdx.x] = n;
  }
}

__global__ void k_summary(Dev d) {
  if (d.st->failed) return;
  const double inf = __longlong_as_double(0x7ff0000000000000LL);
  double m = inf, s = 0.0, n = 0.0;
  for (int b = threadIdx.x; b < d.nb; b += blockDim.x) {
    m = fmin(m, d.bmin[b]);
    s += d.bsum[b];
    n += d.bcnt[b];
  }
  m = block_min(m);
  s = block_sum(s);
  n = block_sum(n);
  for (int q = 0; q < d.p.nparts; ++q) {
    double ps = 0.0;
    for (int b = threadIdx.x; b < d.nb; b += blockDim.x) ps += d.bparts[static_cast<long>(b) * d.p.nparts + q];
    ps = block_sum(ps);
    if (threadIdx.x == 0) d.out_parts[q] = ps;
  }
  if (threadIdx.x == 0) {
    d.st->min = m;
    d.st->finite = n;
    d.st->mean = n > 0.0 ? s / n : inf;
  }
}

/// ESS (sum w)^2 / sum w^2 of all K costs at temperature t (fixed-order block reduction).
__device__ double ess_of_costs(const Dev& d, float m, double t) {
  const float inv_t = static_cast<float>(1.0 / t);
  double sw = 0.0, sw2 = 0.0;
  for (int k = threadIdx.x; k < d.p.k; k += blockDim.x) {
    const double w = sample_weight(d.costs[k], m, inv_t);
    sw += w;
    sw2 += w * w;
  }
  sw = block_sum(sw);
  sw2 = block_sum(sw2);
  return sw2 > 0.0 ? sw * sw / sw2 : 0.0;
}

__global__ void k_temperature(Dev d) {
  if (d.st->failed) return;
  const double mn = d.st->min, mean = d.st->mean;
  const bool any = d.st->finite > 0.0;
  double t = d.lambda;
  const float mf = static_cast<float>(mn);
  if (d.in->search && any) {
    auto ess = [&](double temp) { return ess_of_costs(d, mf, temp); };
    t = temperature_search(d.in->search_target, mean - mn, ess);
  }
  double el = 0.0;
  if (d.in->ess_at_lambda && any) el = ess_of_costs(d, mf, d.lambda);
  if (threadIdx.x == 0) {
    d.st->temperature = t;
    d.st->ess_lambda = el;
  }
}

__global__ void k_weights(Dev d) {
  if (d.st->failed) return;
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  const double t = d.st->temperature;
  const float mf = static_cast<float>(d.st->min), inv_t = static_cast<float>(1.0 / t);
  float w = 0.0f;
  if (k < d.p.k) {
    const float c = d.costs[k];
    w = sample_weight(c, mf, inv_t);
    if (d.in->search) w = cut_weight(w, c, mf, static_cast<float>(t));
    d.weights[k] = w;
  }
  const double sw = block_sum(w), sw2 = block_sum(static_cast<double>(w) * w);
  if (threadIdx.x == 0) {
    d.bw[blockIdx.x] = sw;
    d.bw2[blockIdx.x] = sw2;
  }
}

__global__ void k_wsums(Dev d, std::uint32_t iteration, int ny) {
  if (d.st->failed) return;
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  const float w = k < d.p.k ? d.weights[k] : 0.0f;
  const StepView s = view_of(d, iteration);
  const Problem& p = d.p;
  double* out = d.rowpart + static_cast<long>(blockIdx.x) * p.nflat;
  for (int y = blockIdx.y; y < ny; y += gridDim.y) {
    if (!p.drive_clamp) {  // y = Philox group: its group_rows flat rows from one call
      float z[8];
      if (w != 0.0f) group_normals(p, static_cast<std::uint32_t>(k), static_cast<std::uint32_t>(y), iteration, s.step, z);
      for (int q = 0; q < p.group_rows; ++q) {
        const int j = y * p.group_rows + q;
        if (j >= p.nflat) break;  // uniform over the block
        const double c = w != 0.0f ? static_cast<double>(w) * limited_du(p, j, z[q], s.u_nominal[j]) : 0.0;
        const double tot = block_sum(c);
        if (threadIdx.x == 0) out[j] = tot;
      }
    } else {  // y = roller: its sequence in time order (the rate limit couples the rows)
      const int r = y;
      float prev_du = 0.0f, z[8];
      for (int i = 0; i < p.h - 1; ++i) {
        const int j = i * p.n + r;
        double c = 0.0;
        if (w != 0.0f) {
          const int g = j / p.group_rows;
          group_normals(p, static_cast<std::uint32_t>(k), static_cast<std::uint32_t>(g), iteration, s.step, z);
          const float un = s.u_nominal[j];
          float du = limited_du(p, j, z[j - g * p.group_rows], un);
          du = drive_du(p, s, i, r, du, un, prev_du, i > 0 ? s.u_nominal[j - p.n] : 0.0f);
          prev_du = du;
          c = static_cast<double>(w) * du;
        }
        const double tot = block_sum(c);
        if (threadIdx.x == 0) out[j] = tot;
      }
    }
  }
}

/// sum_k w_k du_k of every flat row: the blocks' partial sums in block order, one thread per row
/// (reads of consecutive rows coalesce); colbad[block] flags a non-finite row.
__global__ void k_colsum(Dev d) {
  if (d.st->failed) return;
  const int nflat = d.p.nflat;
  const int j = blockIdx.x * blockDim.x + threadIdx.x;
  double bad = 0.0;
  if (j < nflat) {
    double u = 0.0;
    for (int b = 0; b < d.nb; ++b) u += d.rowpart[static_cast<long>(b) * nflat + j];
    d.update[j] = u;
    bad = finite_d(u) ? 0.0 : 1.0;
  }
  bad = block_max(bad);
  if (threadIdx.x == 0) d.colbad[blockIdx.x] = bad;
}

__global__ void k_combine(Dev d, int iteration) {
  if (d.st->failed) return;
  double sw = 0.0, sw2 = 0.0;
  for (int b = threadIdx.x; b < d.nb; b += blockDim.x) {
    sw += d.bw[b];
    sw2 += d.bw2[b];
  }
  sw = block_sum(sw);
  sw2 = block_sum(sw2);
  const int n = d.p.n, nflat = d.p.nflat;
  double bad = 0.0;
  for (int b = threadIdx.x; b < d.ncol; b += blockDim.x) bad = fmax(bad, d.colbad[b]);
  bad = block_max(bad);
  const bool ok = finite_d(d.st->min) && sw > 0.0 && finite_d(sw) && bad == 0.0;
  if (ok) {
    for (int j = threadIdx.x; j < nflat; j += blockDim.x) {
      const int r = j % n;
      const double base = d.deviation ? d.u_eq[j] : 0.0;
      const double u = fmin(fmax(base + d.nominal[j] + d.update[j] / sw, d.lo[r]), d.hi[r]);
      d.nominal[j] = u - base;
    }
    __syncthreads();
    if (d.p.drive_clamp)
      for (int r = threadIdx.x; r < n; r += blockDim.x) clamp_nominal_roller(d, r);
  }
  if (threadIdx.x == 0) {
    d.st->sum_w = sw;
    d.st->sum_w2 = sw2;
    d.st->ok = ok ? 1 : 0;
    d.st->iterations = iteration + 1;
    if (!ok) d.st->failed = 1;
  }
}

__global__ void k_finish(Dev d) {
  const int n = d.p.n, h = d.p.h, nflat = d.p.nflat;
  for (int j = threadIdx.x; j < nflat; j += blockDim.x) {
    const int r = j % n;
    d.out_controls[j] = fmin(fmax((d.deviation ? d.u_eq[j] : 0.0) + d.nominal[j], d.lo[r]), d.hi[r]);
  }
  __syncthreads();
  for (int r = threadIdx.x; r < n; r += blockDim.x) {
    for (int i = 0; i + 1 < h - 1; ++i) d.nominal[i * n + r] = d.nominal[(i + 1) * n + r];
    const int last = (h - 2) * n + r;
    const double ueq_end = d.u_eq[(h - 1) * n + r];
    if (d.fill == 1) d.nominal[last] = d.deviation ? 0.0 : ueq_end;
    if (d.fill == 2) d.nominal[last] = d.deviation ? -ueq_end : 0.0;
  }
  if (threadIdx.x == 0) {
    OutHeader o;
    o.min = d.st->min;
    o.mean = d.st->mean;
    o.sum_w = d.st->sum_w;
    o.sum_w2 = d.st->sum_w2;
    o.temperature = d.st->temperature;
    o.ess_lambda = d.st->ess_lambda;
    o.iterations = d.st->iterations;
    o.ok = d.st->ok;
    *d.out = o;
  }
}

// ---- host side ----
void check(cudaError_t e, const char* what) {
  if (e != cudaSuccess)
    throw ConfigError(std::string("mppi.backend: cuda: ") + what + ": " + cudaGetErrorString(e));
}

// Move-less owners (members of the engine only).
struct NoCopy {
  NoCopy() = default;
  NoCopy(const NoCopy&) = delete;
  NoCopy& operator=(const NoCopy&) = delete;
};

template <class T>
struct DeviceArray : NoCopy {
  T* p = nullptr;
  void alloc(std::size_t count) {
    check(cudaMalloc(reinterpret_cast<void**>(&p), std::max<std::size_t>(count, 1) * sizeof(T)), "cudaMalloc");
    check(cudaMemset(p, 0, std::max<std::size_t>(count, 1) * sizeof(T)), "cudaMemset");
  }
  void upload(const T* src, std::size_t count) {
    alloc(count);
    if (count > 0) check(cudaMemcpy(p, src, count * sizeof(T), cudaMemcpyHostToDevice), "cudaMemcpy");
  }
  ~DeviceArray() {
    if (p) cudaFree(p);
  }
};

std::size_t align8(std::size_t x) { return (x + 7) / 8 * 8; }

// Owners of the engine's CUDA handles (released in reverse order of declaration, also when the
// constructor throws half-way).
struct Pinned : NoCopy {
  void* p = nullptr;
  ~Pinned() {
    if (p) cudaFreeHost(p);
  }
};
struct Stream : NoCopy {
  cudaStream_t s = nullptr;
  ~Stream() {
    if (s) {
      cudaStreamSynchronize(s);
      cudaStreamDestroy(s);
    }
  }
};
struct Graph : NoCopy {
  cudaGraph_t g = nullptr;
  cudaGraphExec_t exec = nullptr;
  ~Graph() {
    if (exec) cudaGraphExecDestroy(exec);
    if (g) cudaGraphDestroy(g);
  }
};

class CudaEngine final : public Engine {
 public:
  explicit CudaEngine(const EngineConfig& c) : cfg_(c) {
    std::string why;
    if (cuda_device_count(&why) == 0) throw ConfigError("mppi.backend: \"cuda\": no usable CUDA device (" + why + ")");
    check(cudaSetDevice(0), "cudaSetDevice");
    check(cudaStreamCreateWithFlags(&stream_.s, cudaStreamNonBlocking), "cudaStreamCreate");
    const Problem& p = c.problem;
    n_ = p.n;
    h_ = p.h;
    k_ = p.k;
    nflat_ = p.nflat;
    nb_ = (p.k + kThreads - 1) / kThreads;
    roller_.upload(c.roller.data(), c.roller.size());
    quad_half_.upload(c.quad_half.data(), c.quad_half.size());
    row_sigma_.upload(c.row_sigma.data(), c.row_sigma.size());
    row_lo_.upload(c.row_lo.data(), c.row_lo.size());
    row_hi_.upload(c.row_hi.data(), c.row_hi.size());
    rate_step_.upload(c.rate_step.data(), c.rate_step.size());
    q_.upload(c.q.data(), c.q.size());
    coef_.upload(&mppi_detail::kIcdf16Coef[0][0], (mppi_detail::kIcdf16Degree + 1) * 16);
    r_.upload(c.r_diag.data(), c.r_diag.size());
    lo_.upload(c.lo.data(), c.lo.size());
    hi_.upload(c.hi.data(), c.hi.size());
    rate_d_.upload(c.rate_step_d.data(), c.rate_step_d.size());
    // The input blob: header, x_measured, x_ref, v0 (float), u_eq, u_start (double).
    off_xm_ = align8(sizeof(InHeader));
    off_xr_ = align8(off_xm_ + sizeof(float) * 2 * n_);
    off_v0_ = align8(off_xr_ + sizeof(float) * static_cast<std::size_t>(h_) * 2 * n_);
    off_ueq_ = align8(off_v0_ + sizeof(float) * h_);
    off_us_ = align8(off_ueq_ + sizeof(double) * static_cast<std::size_t>(h_) * n_);
    in_bytes_ = align8(off_us_ + sizeof(double) * n_);
    check(cudaMallocHost(&h_in_.p, in_bytes_), "cudaMallocHost");
    std::memset(h_in_.p, 0, in_bytes_);
    d_in_.alloc(in_bytes_);
    // The output blob: header, controls, parts.
    off_ctrl_ = align8(sizeof(OutHeader));
    off_parts_ = align8(off_ctrl_ + sizeof(double) * nflat_);
    out_bytes_ = align8(off_parts_ + sizeof(double) * p.nparts);
    check(cudaMallocHost(&h_out_.p, out_bytes_), "cudaMallocHost");
    std::memset(h_out_.p, 0, out_bytes_);
    d_out_.alloc(out_bytes_);

    u_start_f_.alloc(n_);
    nominal_.alloc(nflat_);
    update_.alloc(nflat_);
    u_nominal_.alloc(p.rows);
    ctrl_linear_.alloc(nflat_);
    ctrl_const_.alloc(nflat_);
    costs_.alloc(k_);
    parts_.alloc(static_cast<std::size_t>(p.nparts) * k_);
    weights_.alloc(k_);
    bmin_.alloc(nb_);
    bsum_.alloc(nb_);
    bcnt_.alloc(nb_);
    bparts_.alloc(static_cast<std::size_t>(nb_) * p.nparts);
    bw_.alloc(nb_);
    bw2_.alloc(nb_);
    rowpart_.alloc(static_cast<std::size_t>(nb_) * nflat_);
    ncol_ = (nflat_ + kThreads - 1) / kThreads;
    colbad_.alloc(ncol_);
    st_.alloc(1);

    Dev& d = dev_;
    d.p = p;
    d.p.roller = roller_.p;
    d.p.quad_half = quad_half_.p;
    d.p.row_sigma = row_sigma_.p;
    d.p.row_lo = row_lo_.p;
    d.p.row_hi = row_hi_.p;
    d.p.rate_step = rate_step_.p;
    d.p.q = q_.p;
    d.p.icdf16_coef = coef_.p;
    d.r = r_.p;
    d.lo = lo_.p;
    d.hi = hi_.p;
    d.rate_d = rate_d_.p;
    auto* base = reinterpret_cast<unsigned char*>(d_in_.p);
    d.in = reinterpret_cast<const InHeader*>(base);
    d.x_measured = reinterpret_cast<const float*>(base + off_xm_);
    d.x_ref = reinterpret_cast<const float*>(base + off_xr_);
    d.v0 = reinterpret_cast<const float*>(base + off_v0_);
    d.u_eq = reinterpret_cast<const double*>(base + off_ueq_);
    d.u_start = reinterpret_cast<const double*>(base + off_us_);
    d.u_start_f = u_start_f_.p;
    d.nominal = nominal_.p;
    d.update = update_.p;
    d.u_nominal = u_nominal_.p;
    d.ctrl_linear = ctrl_linear_.p;
    d.ctrl_const = ctrl_const_.p;
    d.costs = costs_.p;
    d.parts = parts_.p;
    d.weights = weights_.p;
    d.bmin = bmin_.p;
    d.bsum = bsum_.p;
    d.bcnt = bcnt_.p;
    d.bparts = bparts_.p;
    d.bw = bw_.p;
    d.bw2 = bw2_.p;
    d.rowpart = rowpart_.p;
    d.colbad = colbad_.p;
    d.ncol = ncol_;
    d.st = st_.p;
    auto* ob = reinterpret_cast<unsigned char*>(d_out_.p);
    d.out = reinterpret_cast<OutHeader*>(ob);
    d.out_controls = reinterpret_cast<double*>(ob + off_ctrl_);
    d.out_parts = reinterpret_cast<double*>(ob + off_parts_);
    d.nb = nb_;
    d.lambda = c.lambda;
    d.deviation = c.deviation ? 1 : 0;
    d.fill = c.fill;
    result_.controls = reinterpret_cast<const double*>(static_cast<unsigned char*>(h_out_.p) + off_ctrl_);
    result_.parts = reinterpret_cast<const double*>(static_cast<unsigned char*>(h_out_.p) + off_parts_);
    cudaDeviceProp prop{};
    check(cudaGetDeviceProperties(&prop, 0), "cudaGetDeviceProperties");
    name_ = std::string(prop.name) + ", sm_" + std::to_string(prop.major) + std::to_string(prop.minor) + ", " +
            std::to_string(prop.multiProcessorCount) + " SMs";
    check(cudaDeviceSynchronize(), "cudaDeviceSynchronize");
    const char* tm = std::getenv("R2R_CUDA_TIMING");
    timing_ = tm != nullptr && std::strcmp(tm, "1") == 0;
    // The step's launches captured once, here, so that step() allocates nothing.
    if (cfg_.use_graph && !timing_) {
      check(cudaStreamBeginCapture(stream_.s, cudaStreamCaptureModeThreadLocal), "cudaStreamBeginCapture");
      enqueue();
      check(cudaStreamEndCapture(stream_.s, &graph_.g), "cudaStreamEndCapture");
      check(cudaGraphInstantiate(&graph_.exec, graph_.g, 0), "cudaGraphInstantiate");
    }
  }

  ~CudaEngine() override {
    print_timing();
    for (cudaEvent_t e : events_) cudaEventDestroy(e);
  }

  const StepResult& step(const StepInput& in) override {
    result_.device_error = false;
    result_.error.clear();
    auto* b = static_cast<unsigned char*>(h_in_.p);
    InHeader hd{};
    hd.step = in.step;
    hd.search = in.search ? 1 : 0;
    hd.ess_at_lambda = in.ess_at_lambda ? 1 : 0;
    hd.search_target = in.search_target;
    std::memcpy(b, &hd, sizeof hd);
    std::memcpy(b + off_xm_, in.x_measured, sizeof(float) * 2 * n_);
    std::memcpy(b + off_xr_, in.x_ref, sizeof(float) * static_cast<std::size_t>(h_) * 2 * n_);
    std::memcpy(b + off_v0_, in.v0, sizeof(float) * h_);
    std::memcpy(b + off_ueq_, in.u_eq, sizeof(double) * static_cast<std::size_t>(h_) * n_);
    if (in.u_start != nullptr) std::memcpy(b + off_us_, in.u_start, sizeof(double) * n_);
    cudaError_t e = cudaSuccess;
    if (graph_.exec) {
      e = cudaGraphLaunch(graph_.exec, stream_.s);
    } else {
      enqueue();
      e = cudaGetLastError();
    }
    if (e == cudaSuccess) e = cudaStreamSynchronize(stream_.s);
    if (e == cudaSuccess && timing_) collect_timing();
    if (e == cudaSuccess) e = cudaGetLastError();
    if (e != cudaSuccess) {
      result_.device_error = true;
      result_.ok = false;
      result_.error = cudaGetErrorString(e);
      return result_;
    }
    OutHeader o;
    std::memcpy(&o, h_out_.p, sizeof o);
    result_.min_cost = o.min;
    result_.mean_cost = o.mean;
    result_.sum_w = o.sum_w;
    result_.sum_w2 = o.sum_w2;
    result_.temperature = o.temperature;
    result_.ess_at_lambda = o.ess_lambda;
    result_.iterations = o.iterations;
    result_.ok = o.ok != 0;
    return result_;
  }

  // On the engine's stream (non-blocking: it does not order with the legacy default stream), then
  // waited for, so that the next step sees them.
  void set_nominal(const double* nominal) override {
    check(cudaMemcpyAsync(nominal_.p, nominal, sizeof(double) * nflat_, cudaMemcpyHostToDevice, stream_.s), "cudaMemcpyAsync");
    check(cudaStreamSynchronize(stream_.s), "cudaStreamSynchronize");
  }
  void get_nominal(double* nominal) override {
    check(cudaMemcpyAsync(nominal, nominal_.p, sizeof(double) * nflat_, cudaMemcpyDeviceToHost, stream_.s), "cudaMemcpyAsync");
    check(cudaStreamSynchronize(stream_.s), "cudaStreamSynchronize");
  }
  void reset() override {
    check(cudaMemsetAsync(nominal_.p, 0, sizeof(double) * nflat_, stream_.s), "cudaMemsetAsync");
    check(cudaStreamSynchronize(stream_.s), "cudaStreamSynchronize");
  }
  void get_costs(float* costs) override {
    check(cudaMemcpyAsync(costs, costs_.p, sizeof(float) * k_, cudaMemcpyDeviceToHost, stream_.s), "cudaMemcpyAsync");
    check(cudaStreamSynchronize(stream_.s), "cudaStreamSynchronize");
  }
  std::string device_name() const override { return name_; }

 private:
  /// The launches of one step on stream_ (captured into the graph, or run directly).
  void enqueue() {
    const Dev& d = dev_;
    cudaStream_t st = stream_.s;
    mark_ = 0;
    mark("h2d", st);
    cudaMemcpyAsync(d_in_.p, h_in_.p, in_bytes_, cudaMemcpyHostToDevice, st);
    mark("begin", st);
    k_begin<<<1, kThreads, 0, st>>>(d);
    const int gp = (nflat_ + kThreads - 1) / kThreads;
    const int ny = d.p.drive_clamp ? n_ : d.p.rows / d.p.group_rows;
    const dim3 gw(static_cast<unsigned>(nb_), static_cast<unsigned>(std::min(ny, kMaxGridY)));
    for (int it = 0; it < cfg_.iterations; ++it) {
      const auto iter = static_cast<std::uint32_t>(it);
      mark("prepare", st);
      k_prepare<<<gp, kThreads, 0, st>>>(d);
      mark("rollout", st);
      if (n_ <= 8) k_rollout<8><<<nb_, kThreads, 0, st>>>(d, iter);
      else if (n_ <= 32) k_rollout<32><<<nb_, kThreads, 0, st>>>(d, iter);
      else k_rollout<kMaxRollers><<<nb_, kThreads, 0, st>>>(d, iter);
      mark("stats+summary", st);
      k_stats<<<nb_, kThreads, 0, st>>>(d);
      k_summary<<<1, kThreads, 0, st>>>(d);
      mark("temperature", st);
      k_temperature<<<1, kSearchThreads, 0, st>>>(d);
      mark("weights", st);
      k_weights<<<nb_, kThreads, 0, st>>>(d);
      mark("wsums+colsum", st);
      k_wsums<<<gw, kThreads, 0, st>>>(d, iter, ny);
      k_colsum<<<ncol_, kThreads, 0, st>>>(d);
      mark("combine", st);
      k_combine<<<1, kThreads, 0, st>>>(d, it);
    }
    mark("finish", st);
    k_finish<<<1, kThreads, 0, st>>>(d);
    mark("d2h", st);
    cudaMemcpyAsync(h_out_.p, d_out_.p, out_bytes_, cudaMemcpyDeviceToHost, st);
    mark(nullptr, st);
  }

  // ---- R2R_CUDA_TIMING=1 (a diagnostic mode; plain launches): an event before every phase, the
  // mean time per step of each phase printed to stderr when the engine goes. Events are created on
  // the first step. ----
  void mark(const char* name, cudaStream_t st) {
    if (!timing_) return;
    if (mark_ >= events_.size()) {
      cudaEvent_t e;
      cudaEventCreate(&e);
      events_.push_back(e);
      names_.push_back(name);
    }
    names_[mark_] = name;
    cudaEventRecord(events_[mark_], st);
    ++mark_;
  }
  void collect_timing() {
    for (std::size_t i = 0; i + 1 < mark_; ++i) {
      float ms = 0.0f;
      if (cudaEventElapsedTime(&ms, events_[i], events_[i + 1]) != cudaSuccess) return;
      std::size_t q = 0;
      while (q < phase_names_.size() && phase_names_[q] != names_[i]) ++q;
      if (q == phase_names_.size()) {
        phase_names_.push_back(names_[i]);
        phase_ms_.push_back(0.0);
      }
      phase_ms_[q] += ms;
    }
    ++timed_steps_;
  }
  void print_timing() const {
    if (!timing_ || timed_steps_ == 0) return;
    std::fprintf(stderr, "cuda phases, mean per step over %ld steps (K=%d N=%d H=%d, %d iterations):", timed_steps_, k_, n_,
                 h_, cfg_.iterations);
    double total = 0.0;
    for (std::size_t q = 0; q < phase_names_.size(); ++q) {
      std::fprintf(stderr, " %s %.1f us;", phase_names_[q].c_str(), 1e3 * phase_ms_[q] / timed_steps_);
      total += phase_ms_[q];
    }
    std::fprintf(stderr, " total %.1f us\n", 1e3 * total / timed_steps_);
  }

  EngineConfig cfg_;
  Stream stream_;  // destroyed last of the handles below it
  int n_ = 0, h_ = 0, k_ = 0, nflat_ = 0, nb_ = 0, ncol_ = 0;
  DeviceArray<Roller> roller_;
  DeviceArray<float> quad_half_, row_sigma_, row_lo_, row_hi_, rate_step_, q_, coef_;
  DeviceArray<double> r_, lo_, hi_, rate_d_;
  DeviceArray<unsigned char> d_in_, d_out_;
  std::size_t off_xm_ = 0, off_xr_ = 0, off_v0_ = 0, off_ueq_ = 0, off_us_ = 0, in_bytes_ = 0;
  std::size_t off_ctrl_ = 0, off_parts_ = 0, out_bytes_ = 0;
  Pinned h_in_, h_out_;
  DeviceArray<float> u_start_f_, u_nominal_, ctrl_linear_, ctrl_const_, costs_, parts_, weights_;
  DeviceArray<double> nominal_, update_, bmin_, bsum_, bcnt_, bparts_, bw_, bw2_, rowpart_, colbad_;
  DeviceArray<DevState> st_;
  Dev dev_{};
  StepResult result_;
  std::string name_;
  bool timing_ = false;
  std::size_t mark_ = 0;
  std::vector<cudaEvent_t> events_;
  std::vector<const char*> names_;
  std::vector<std::string> phase_names_;
  std::vector<double> phase_ms_;
  long timed_steps_ = 0;
  Graph graph_;  // destroyed first
};

}  // namespace

int cuda_device_count(std::string* why) {
  int n = 0;
  const cudaError_t e = cudaGetDeviceCount(&n);
  if (e != cudaSuccess) {
    if (why) *why = std::string("cudaGetDeviceCount: ") + cudaGetErrorString(e);
    cudaGetLastError();  // clear the sticky-free error state
    return 0;
  }
  if (n == 0 && why) *why = "cudaGetDeviceCount: 0 devices";
  return n;
}

std::string cuda_device_name() {
  std::string why;
  if (cuda_device_count(&why) == 0) return "none: " + why;
  cudaDeviceProp prop{};
  if (cudaGetDeviceProperties(&prop, 0) != cudaSuccess) return "none: cudaGetDeviceProperties failed";
  return std::string(prop.name) + ", sm_" + std::to_string(prop.major) + std::to_string(prop.minor) + ", " +
         std::to_string(prop.multiProcessorCount) + " SMs";
}

std::unique_ptr<Engine> make_cuda_engine(const EngineConfig& config) { return std::make_unique<CudaEngine>(config); }

}  // namespace r2r::mppi_cuda
