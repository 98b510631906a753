#include "r2r/io/controllers.hpp"

#include "r2r/error.hpp"
#include "toml_reader.hpp"

namespace r2r::io {

namespace {

/// Equilibrium-torque feed-forward (no feedback): the open-loop baseline.
class FeedForward final : public Controller {
 public:
  explicit FeedForward(int n) { out_.u.setZero(n); }
  std::string name() const override { return "ff"; }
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

}  // namespace

std::vector<std::string> controller_kinds() { return {"ff"}; }

std::unique_ptr<Controller> make_controller(const std::string& kind, const ScenarioFile& file,
                                            const ControllerOverrides& o) {
  (void)o;
  if (kind == "ff") return std::make_unique<FeedForward>(file.scenario.line.n());
  std::string list;
  for (const auto& k : controller_kinds()) list += (list.empty() ? "" : ", ") + k;
  throw ConfigError("--controller = " + kind + ": unknown controller (one of " + list + ")");
}

}  // namespace r2r::io
