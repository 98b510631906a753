#include "r2r/io/controllers.hpp"

#include "factory/drive_limits.hpp"
#include "r2r/startup.hpp"

#include <algorithm>
#include <cmath>

#include "r2r/cost.hpp"
#include "r2r/effects_model.hpp"
#include "r2r/error.hpp"
#include "r2r/io/baseline_config.hpp"
#include "r2r/io/estimator_config.hpp"
#include "r2r/io/limits.hpp"
#include "r2r/io/mppi_config.hpp"
#include "r2r/io/prediction_config.hpp"
#include "r2r/io/quality_config.hpp"
#include "r2r/io/suggest.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/pi.hpp"
#include "settings/cost_config.hpp"
#include "settings/schema.hpp"
#include "toml/toml_reader.hpp"
#ifdef R2R_HAVE_NMPC
#include "r2r/nmpc.hpp"
#endif

namespace r2r::io {

namespace {

/// Equilibrium-torque feed-forward (no feedback): the open-loop baseline.
class FeedForward final : public Controller {
 public:
  explicit FeedForward(int n) { out_.u.setZero(n); }
  std::string name() const override { return "ff"; }
  int n() const override { return static_cast<int>(out_.u.size()); }
  int horizon() const override { return 1; }
  void reset() override {}
  const ControlOutput& step(const ControlInput& in) override {
    out_.u = in.reference[0].u_eq;
    out_.status = ControlStatus::kOk;
    return out_;
  }

 private:
  ControlOutput out_;
};

std::string mb(double bytes) { return check::fmt(std::ceil(bytes / 1e6)) + " MB"; }

}  // namespace

// Upper bound of the MPPI workspace [bytes]: per-block records of the (H-1) N plan at the
// smallest block (16 rollouts) plus each worker's block of at most 256 rollouts (8 float buffers).
double mppi_workspace_bytes(const MppiSettings& s, int n) {
  const double flat = static_cast<double>(s.horizon) * n;  // (H-1) N = moves x N
  return 8.0 * std::ceil(s.samples / 16.0) * (flat + 8.0) + s.threads * 256.0 * (flat + 4.0 * n + 8.0) * 4.0 * 8.0;
}

namespace {

/// The dense LMPC QP and condensing matrices [bytes]: five nz x nz matrices (Hessian, factors),
/// the constraint matrix and its transpose (m x nz), the prediction blocks (2 x 2N x N H).
double lmpc_bytes(const LmpcSettings& s, int n) {
  const double nz = (s.variant == LmpcVariant::kL1 ? 2.0 : 1.0) * n * s.horizon;
  const double m = s.variant == LmpcVariant::kL1 ? 2.0 * n * s.horizon : 0.0;
  return 8.0 * (5.0 * nz * nz + 2.0 * m * nz + 4.0 * n * n * s.horizon);
}

// At load only the sections the file has are checked for memory (the defaults of a controller
// that is never built must not refuse a large line); make_controller checks the one it builds.
void check_memory(const ScenarioFile& f, const char* section, const char* key, const std::string& what, double bytes) {
  if (bytes <= limits::kMaxMemoryBytes) return;
  if (!controller_settings(f).has(section)) return;
  std::string where = f.path;
  const toml::table doc = controller_document(f);  // for the key's line
  if (const auto* t = doc[section].as_table()) {
    const toml::node* n = t->get(key);
    const auto line = (n ? n->source() : t->source()).begin.line;
    if (line > 0) where += ":" + std::to_string(line);
  }
  throw ConfigError(where + ": " + section + "." + key + ": " + what + " needs about " + mb(bytes) +
                    ", must be <= " + mb(limits::kMaxMemoryBytes) + " (io::limits::kMaxMemoryBytes)");
}

void validate_sections(const ScenarioFile& file);

}  // namespace

void validate_controller_sections(const ScenarioFile& file) {
  try {
    validate_sections(file);
  } catch (const ConfigError& e) {
    throw_located(file, e.what());
  }
}

namespace {
void validate_sections(const ScenarioFile& file) {
  const int n = file.scenario.line.n();
  const ControllerSettings& c = controller_settings(file);
  const MppiSettings& ms = c.mppi;
  check_memory(file, "mppi", "samples", "MPPI with K = " + std::to_string(ms.samples) + ", H = " +
                                            std::to_string(mppi_steps(ms)) + ", N = " + std::to_string(n),
               mppi_workspace_bytes(ms, n));
  for (const LmpcVariant v : {LmpcVariant::kQuadratic, LmpcVariant::kL1}) {
    const LmpcSettings& ls = v == LmpcVariant::kL1 ? c.lmpc_l1 : c.lmpc;
    // LMPC-L1's memory at load only where the file has [lmpc_l1]: [lmpc]'s horizon alone (or
    // `-c lmpc --horizon`, a section value of [lmpc]) must not refuse an LMPC-L1 that is not built;
    // make_controller checks the one it builds (check_controller_memory).
    if (v == LmpcVariant::kL1 && !c.has("lmpc_l1")) continue;
    check_memory(file, v == LmpcVariant::kL1 && c.has("lmpc_l1.horizon") ? "lmpc_l1" : "lmpc",
                 "horizon",
                 std::string(v == LmpcVariant::kL1 ? "LMPC-L1" : "LMPC") + " with H = " + std::to_string(ls.horizon) +
                     ", N = " + std::to_string(n),
                 lmpc_bytes(ls, n));
  }
}
}  // namespace

void check_controller_memory(const std::string& full_kind, const ScenarioFile& file) {
  const std::string kind = parse_controller_kind(full_kind).base;  // the suffixes add no workspace to speak of
  const int n = file.scenario.line.n();
  if (kind == "mppi") {
    MppiSettings ms;
    CostSpec cost;
    read_mppi_config(file, ms, cost);
    const double bytes = mppi_workspace_bytes(ms, n);
    if (bytes > limits::kMaxMemoryBytes)
      throw ConfigError(file.path + ": mppi.samples: MPPI with K = " + std::to_string(ms.samples) + ", H = " +
                        std::to_string(mppi_steps(ms)) + ", N = " + std::to_string(n) + " needs about " + mb(bytes) +
                        ", must be <= " + mb(limits::kMaxMemoryBytes));
  }
  if (kind == "lmpc" || kind == "lmpc-l1" || kind == "nmpc") {
    LmpcSettings ls = read_lmpc_settings(file, kind == "lmpc-l1" ? LmpcVariant::kL1 : LmpcVariant::kQuadratic);
    const double bytes = lmpc_bytes(ls, n);
    if (bytes > limits::kMaxMemoryBytes)
      throw ConfigError(file.path + ": " + (kind == "lmpc-l1" ? "lmpc_l1" : "lmpc") + ".horizon: " + kind + " with H = " + std::to_string(ls.horizon) + ", N = " +
                        std::to_string(n) + " needs about " + mb(bytes) + ", must be <= " + mb(limits::kMaxMemoryBytes));
  }
}

MppiSettings make_mppi_settings(const ScenarioFile& file) {
  MppiSettings s;
  CostSpec cost;
  read_mppi_config(file, s, cost);
  return s;
}

namespace {
std::unique_ptr<Controller> build(const std::string& kind, const ScenarioFile& file, bool knows_drive, int substeps,
                                  bool knows_effects = false, bool oracle = false);
std::unique_ptr<Controller> build_located(const std::string& kind, const ScenarioFile& file, bool knows_drive,
                                          int substeps, bool knows_effects = false, bool oracle = false);
}  // namespace

std::unique_ptr<Controller> make_controller(const std::string& kind, const ScenarioFile& file) {
  return make_controller(parse_controller_kind(kind), file);
}

ControllerFactory seeded_controller_factory(const ControllerKind& kind, std::shared_ptr<const ScenarioFile> file) {
  return [kind, file = std::move(file)](std::uint64_t seed) {
    // As `r2r run --seed`: the run seed keys the controller's sampling. A copy of the ScenarioFile
    // carries its settings as read (nothing is re-read).
    return make_controller(kind, with_run_seed(*file, seed));
  };
}

std::unique_ptr<Controller> make_controller(const ControllerKind& k, const ScenarioFile& file) {
  // Parsed once (controller_kind_rule): "+drive": lmpc, lmpc-l1 or mppi planning with the
  // scenario's [effects.drive] rate limits and delay (drive_limits.hpp, docs/where-mppi-wins.md);
  // "+kf": that controller acting on a Kalman estimate (estimator_config.hpp).
  // The prediction model of every model-based part (controller, Kalman filter): resolved once.
  const bool model_based = k.kf || k.base == "mppi" || k.base == "lmpc" || k.base == "lmpc-l1" || k.base == "nmpc";
  const int substeps = model_based ? prediction_model(file).substeps : 1;
  // "+effects" implies what "+drive" plans with, where the scenario has a rate limit or delay.
  const DriveSettings& dr = file.scenario.plant.effects.drive;
  const bool has_drive = dr.delay || std::any_of(dr.rate_limit.begin(), dr.rate_limit.end(), [](double v) { return v > 0.0; });
  std::unique_ptr<Controller> c =
      build_located(k.base, file, k.drive || (k.effects && has_drive), substeps, k.effects, k.oracle);
  if (k.kf) c = with_estimator(std::move(c), file, substeps);
  // "+startup": the start-up-from-slack sequence around it (startup.hpp, docs/baselines.md).
  if (k.startup) c = std::make_unique<StartupSequence>(std::move(c), LineModel(file.scenario.line));
  return c;
}

namespace {
std::unique_ptr<Controller> build_located(const std::string& kind, const ScenarioFile& file, bool knows_drive,
                                          int substeps, bool knows_effects, bool oracle) {
  try {
    return build(kind, file, knows_drive, substeps, knows_effects, oracle);
  } catch (const ConfigError& e) {
    // Core validation (constructors, settings) names the key; add the file and line.
    if (std::string(e.what()).rfind("--", 0) == 0) throw;  // a command-line flag
    throw_located(file, e.what());
  }
}

// "lmpc+effects" / "lmpc-l1+effects" (issue 19 item 3, docs/baselines.md): the LMPC plans with the
// scenario's lag (extra linear states) and rewind roll (the model from the measured radius); the
// drive's rate limit and delay come in through the "+drive" limits build() sets. Nothing is set
// where the scenario has neither, so the controller is lmpc (or lmpc+drive) bit for bit.
void plan_lmpc_with_effects(const ScenarioFile& file, LmpcSettings& s) {
  LmpcSettings probe;
  probe.effects = file.scenario.plant.effects;
  if (probe.effects_model_any()) s.effects = file.scenario.plant.effects;
}

std::unique_ptr<Controller> build(const std::string& kind, const ScenarioFile& file, bool knows_drive, int substeps,
                                  bool knows_effects, bool oracle) {
  check_controller_memory(kind, file);
  const DriveLimits drive = knows_drive ? drive_limits_for(kind, file) : DriveLimits{};
  const LineModel model(file.scenario.line);
  const double dt = file.scenario.dt;
  if (kind == "ff") return std::make_unique<FeedForward>(model.n());
  if (kind == "mppi") {
    MppiSettings s;
    CostSpec cost;
    read_mppi_config(file, s, cost);
    add_quality_cost(file, cost);  // [quality]: the criterion's term (quality_config.hpp)
    s.rate_limit = drive.rate_limit;
    s.input_delay = drive.delay;
    s.model_substeps = substeps;
    // "+effects": the rollouts model the scenario's [effects.*] (docs/mppi.md "Rollouts with the
    // line effects"); a backlash shaft needs sub-steps h <= c / (2 k) for explicit Euler.
    if (knows_effects) {
      s.effects = file.scenario.plant.effects;
      s.effects_oracle = oracle;  // "+oracle": the plant's true hidden states (an upper bound)
      s.model_substeps = std::max(s.model_substeps, effects_min_substeps(s.effects, dt));
    }
    return std::make_unique<MppiController>(model, dt, s, cost);
  }
  if (kind == "lmpc" || kind == "lmpc-l1" || kind == "nmpc") {
    // Q and q_L1 come from [cost] (the same as MPPI's) unless [lmpc] / [lmpc_l1] set their own.
    const bool l1 = kind == "lmpc-l1";
    LmpcSettings s = read_lmpc_settings(file, l1 ? LmpcVariant::kL1 : LmpcVariant::kQuadratic);
    const QualitySettings qs = read_quality_settings(file);
    // [quality] criterion = "band" with lmpc_dead_zone = true: lmpc-l1 gets the dead-zone L1.
    if (l1 && qs.criterion == Criterion::kBand && qs.lmpc_dead_zone) {
      const ToleranceBand& band = file.scenario.band;  // [quality] band, or --band
      if (!band.uniform_newtons())
        throw ConfigError(file.path + ": quality.lmpc_dead_zone: needs one band width in N for every span (the dead-zone "
                          "L1 has one width; got " + band.text() + ")");
      s.l1_band = band.width[0];
    }
    s.rate_limit = drive.rate_limit;
    s.input_delay = drive.delay;
    s.model_substeps = substeps;
    if (knows_effects && kind != "nmpc") {
      plan_lmpc_with_effects(file, s);
      s.effects_oracle = oracle;  // "+oracle": the lag state and radius from the plant's true state
    }
    // [quality] lmpc_exact: the criterion's exact form, weighted by the scale of [cost]'s q_L1.
    if (qs.lmpc_exact)
      apply_exact_criterion(qs, tracking_weights(controller_settings(file).cost, model.n()).q_l1,
                            s, model.n());
    if (kind != "nmpc") return std::make_unique<LmpcController>(model, dt, s);
#ifdef R2R_HAVE_NMPC
    // The NMPC (offline quality bound) mirrors the LMPC: same Q, R, torque limits and horizon.
    const LmpcController lmpc(model, dt, s);
    return std::make_unique<NmpcController>(model, dt, nmpc_settings_like(lmpc));
#endif
  }
  if (kind == "pi") {
    auto pi = std::make_unique<PiController>(model, dt, read_pi_settings(file));
    // On a line with a rewind roll the PI is the winder's: diameter-adapted (docs/baselines.md).
    if (file.scenario.plant.effects.rewind.enabled) pi->adapt_to_rewind(file.scenario.plant.effects.rewind);
    return pi;
  }
  return nullptr;
}
}  // namespace

}  // namespace r2r::io
