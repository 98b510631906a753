#include "r2r/plant.hpp"

#include <Random123/philox.h>

#include <cmath>
#include <numbers>

#include "model/plant_effects.hpp"
#include "r2r/error.hpp"

namespace r2r {

void PlantOptions::validate() const {
  check::at_least("plant.substeps", static_cast<long>(substeps), 1L);
  if (params) params->validate();
}

// Philox4x32-10 keyed by (seed lo, seed hi ^ stream); counter (a, b, c, 0). Two uniforms in (0, 1]
// -> one normal by Box-Muller (cosine branch). Pure function of its arguments.
double philox_normal(std::uint64_t seed, std::uint32_t stream, std::uint32_t a, std::uint32_t b,
                     std::uint32_t c) {
  using G = r123::Philox4x32;
  G gen;
  G::key_type key = {{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32) ^ (stream * 0x9E3779B9u)}};
  G::ctr_type ctr = {{a, b, c, stream}};
  const G::ctr_type r = gen(ctr, key);
  const std::uint64_t w1 = (static_cast<std::uint64_t>(r[0]) << 32) | r[1];
  const std::uint64_t w2 = (static_cast<std::uint64_t>(r[2]) << 32) | r[3];
  const double u1 = (static_cast<double>(w1 >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]
  const double u2 = static_cast<double>(w2 >> 11) * 0x1.0p-53;          // [0, 1)
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

namespace {
LineParams plant_params(const LineParams& model_params, const PlantOptions& o) {
  return o.params ? *o.params : model_params;
}
}  // namespace

Plant::Plant(const LineParams& model_params, PlantOptions options)
    : model_(plant_params(model_params, options)), opt_(std::move(options)) {
  opt_.validate();
  const int nx = model_.nx();
  x_.setZero(nx);
  k1_.setZero(nx);
  k2_.setZero(nx);
  k3_.setZero(nx);
  k4_.setZero(nx);
  tmp_.setZero(nx);
  if (opt_.effects.any() || opt_.layout.any())
    fx_ = std::make_unique<detail::EffectsPlant>(model_, opt_.effects, opt_.integrator == Integrator::kRk4,
                                                 opt_.substeps, opt_.noise, opt_.seed, opt_.layout);
}

Plant::~Plant() = default;
Plant::Plant(Plant&&) noexcept = default;
Plant& Plant::operator=(Plant&&) noexcept = default;

const Eigen::VectorXd& Plant::state() const { return fx_ ? fx_->state() : x_; }
const Eigen::VectorXd& Plant::measured() const { return fx_ ? fx_->measured() : x_; }
double Plant::rewind_radius() const { return fx_ ? fx_->rewind_radius() : 0.0; }
const Eigen::VectorXd& Plant::measured_motor_speed() const {
  static const Eigen::VectorXd kNone;
  return fx_ ? fx_->measured_motor_speed() : kNone;
}
bool Plant::true_effects(EffectsState& out) const {
  if (!fx_) return false;
  fx_->true_effects(out);
  return true;
}

void Plant::set_layout_reference(const Eigen::VectorXd& T_ref, const Eigen::VectorXd& v_ref) {
  if (fx_ && opt_.layout.any()) fx_->set_layout_reference(T_ref, v_ref);
}
std::vector<std::string> Plant::layout_output_names() const {
  return fx_ ? fx_->layout_output_names() : std::vector<std::string>{};
}
Eigen::VectorXd Plant::layout_outputs() const { return fx_ ? fx_->layout_outputs() : Eigen::VectorXd(); }

void Plant::reset(const Eigen::VectorXd& x0) {
  if (x0.size() != model_.nx())
    throw ConfigError("initial state: has " + std::to_string(x0.size()) + " entries, must have 2N = " +
                      std::to_string(model_.nx()));
  x_ = x0;
  k_ = 0;
  if (fx_) fx_->reset(x0);
}

// Euler-Maruyama (or RK4 drift) with m sub-steps of h = dt/m; the noise increment per sub-step is
// b_i sqrt(h) eps, so m = 1 with Euler is exactly eqs. (3)-(4) and the noise variance per period is
// b_i^2 dt for every m.
void Plant::advance(const Eigen::VectorXd& u, double v0, double dt) {
  if (fx_) {
    fx_->advance(u, v0, dt, k_);
    ++k_;
    return;
  }
  const int n = model_.n();
  const int m = opt_.substeps;
  const double h = dt / m;
  const double sh = std::sqrt(h);
  for (int j = 0; j < m; ++j) {
    if (opt_.integrator == Integrator::kEuler) {
      model_.drift(x_, u, v0, k1_);
      x_ += h * k1_;
    } else {
      model_.drift(x_, u, v0, k1_);
      tmp_ = x_ + 0.5 * h * k1_;
      model_.drift(tmp_, u, v0, k2_);
      tmp_ = x_ + 0.5 * h * k2_;
      model_.drift(tmp_, u, v0, k3_);
      tmp_ = x_ + h * k3_;
      model_.drift(tmp_, u, v0, k4_);
      x_ += (h / 6.0) * (k1_ + 2.0 * k2_ + 2.0 * k3_ + k4_);
    }
    if (opt_.noise) {
      for (int i = 0; i < n; ++i) {
        const double eps = philox_normal(opt_.seed, 0u, static_cast<std::uint32_t>(k_),
                                         static_cast<std::uint32_t>(j), static_cast<std::uint32_t>(i));
        x_[n + i] += model_.b_c()[i] * sh * eps;
      }
    }
  }
  ++k_;
}

}  // namespace r2r
