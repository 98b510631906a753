#pragma once
// Controllers seen from Python: the trampoline for Python subclasses of r2r.Controller, the holder
// that lets a Python object run where C++ owns a controller (the experiment runner), and the
// factory shared by make_controller and the runner (io::make_controller plus the CLI's nmpc).
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common.hpp"
#include "r2r/controller.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/section_values.hpp"

namespace r2r::python {

/// Python subclasses of r2r.Controller: name/horizon attributes or methods, reset(), step(t, x, reference).
class PyController : public Controller {
 public:
  std::string name() const override;
  /// The `n` attribute or method (0 when the subclass has none: N then comes from the state).
  int n() const override;
  int horizon() const override;
  void reset() override;
  const ControlOutput& step(const ControlInput& in) override;

 private:
  ControlOutput out_;
};

/// A controller owned by a Python object, handed to C++ as a unique_ptr (the GIL is taken to
/// release the object).
class HeldController final : public Controller {
 public:
  explicit HeldController(py::object obj);
  ~HeldController() override;
  std::string name() const override { return c_->name(); }
  int n() const override { return c_->n(); }
  int horizon() const override { return c_->horizon(); }
  void step_diagnostics(StepDiagnostics& out) const override { c_->step_diagnostics(out); }
  void reset() override { c_->reset(); }
  const ControlOutput& step(const ControlInput& in) override { return c_->step(in); }
  bool thread_safe() const override { return c_->thread_safe(); }
  const Controller* instance() const override { return c_->instance(); }

 private:
  py::object obj_;
  Controller* c_;
};

/// The keywords that are flags (samples=, iterations=, target_ess=, cost=, ...: io::run_flags, with
/// the CLI's rules) as section values of kind's sections; seed= into `seed`. Raises ConfigError for
/// unknown names or values breaking a rule.
std::vector<io::SectionValue> flag_values_from(const py::dict& kw, const std::string& kind, std::optional<std::uint64_t>& seed);
/// The keywords of make_controller: the flags, seed (the file's run seed), and every other key of a
/// controller section, bare (kp=0.3: the section that has it, io::section_of_key) or as
/// sections={"pi": {"kp": 0.3}}, set in a copy of the scenario's sections and validated with them.
struct Settings {
  io::ScenarioFile file;
};
Settings settings_from(const io::ScenarioFile& file, const io::ControllerKind& kind, const py::dict& kw);
std::vector<std::string> kinds();

}  // namespace r2r::python
