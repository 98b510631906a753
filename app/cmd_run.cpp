// r2r run: closed-loop simulation of a scenario with a controller.
#include <algorithm>
#include <iostream>
#include <memory>
#include <string>
#include <map>
#include <optional>
#include <vector>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "common_flags.hpp"
#include "r2r/io/limits.hpp"
#include "r2r/io/output_file.hpp"
#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/io/prediction_config.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/section_values.hpp"
#include "r2r/io/settings_keys.hpp"
#include "r2r/lmpc.hpp"
#include "summary.hpp"
#include "supervisor_flags.hpp"  // issue 22: r2r run --supervise
#include "r2r/pi.hpp"
#include "r2r/io/output_file.hpp"

namespace r2r::app {

namespace {
/// The flags of the settings schema (io::run_flags: keys of [mppi] / [lmpc] / [cost] / [controller]
/// with a flag), each kept as text (CLI11 checks it with the flag's rule) and applied as a section
/// value (io::flag_section_value).
void add_settings_flags(CLI::App* sub, std::map<std::string, std::optional<std::string>>& given) {
  for (const io::RunFlag& f : io::run_flags()) {
    std::optional<std::string>& text = given[f.name];  // std::map: the reference stays valid
    switch (f.type) {
      case io::RunFlag::Type::kInteger: sub->add_option(f.flag, text, f.doc)->check(cli::integer_in(f.min, f.max)); break;
      case io::RunFlag::Type::kNumber: sub->add_option(f.flag, text, f.doc)->check(cli::finite_number(f.positive)); break;
      case io::RunFlag::Type::kBool: sub->add_flag_callback(f.flag, [&text] { text = "true"; }, f.doc); break;
      case io::RunFlag::Type::kChoice: sub->add_option(f.flag, text, f.doc)->check(CLI::IsMember(f.choices)); break;
    }
  }
}

/// Which LMPC this is: the paper tables' `lmpc` row scales R to MPPI's amplitude, `-c lmpc` does not.
std::string lmpc_note(const Controller& c) {
  const auto* l = dynamic_cast<const LmpcController*>(&c);
  if (!l || l->settings().variant != LmpcVariant::kQuadratic) return "";
  return "controller lmpc with r_scale = " + check::fmt(l->settings().r_scale) +
         " (R not matched to MPPI's amplitude: the paper tables call this row lmpc_same_q; their lmpc row is "
         "amplitude-matched, `r2r paper`)";
}
}  // namespace

void register_run(CLI::App& app) {
  struct Opts {
    std::string scenario, controller = "mppi", out;
    std::optional<std::uint64_t> seed;
    std::string noise = "on";
    std::map<std::string, std::optional<std::string>> flags;  // --samples, --horizon, ...: as given
    std::string band;           // --band: replaces the scenario's [quality] band
    std::vector<std::string> set;  // --set [section.]key=value: any controller-section key
    bool supervise = false;     // issue 22: the safety supervisor after the controller
    double deadline_budget = 0.0;
    SupervisorFlags sup;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "run",
      "Closed-loop run of a scenario with a controller. Controller settings come from the scenario's\n"
      "sections ([mppi], [cost], [lmpc], [pi]); the flags below override the common ones. Writes the\n"
      "`simulate` CSV schema plus compute_time_s,status columns.");
  cli::add_scenario_flag(sub, o->scenario);
  sub->add_option("-c,--controller", o->controller, "Controller: mppi, lmpc, lmpc-l1, pi, ff, nmpc (Ipopt; slow, offline bound; where built); suffixes +kf (Kalman estimate), +drive (plans with [effects.drive]), +effects (models the scenario's [effects.*]), +oracle (with +effects: reads the plant's TRUE hidden states of the effects instead of reconstructing them; an upper bound no real line has), +startup (start-up-from-slack sequence); docs/scenarios.md")
      ->capture_default_str();
  sub->add_option("-o,--out", o->out, "Output CSV path (without it the run prints its summary only)");
  cli::add_seed_flag(sub, o->seed, "Run seed: plant noise and controller sampling (overrides simulation.seed)");
  sub->add_option("--band", o->band, kBandFlagHelp);
  sub->add_option("--set", o->set,
                  "Set any key of a controller section ([pi], [mppi], [lmpc], [cost], ...; `r2r keys`) for this run: "
                  "--set pi.kp=0.3, --set 'pi.kp=[1,2,3]', or a bare key where one section has it (--set kp=0.3); "
                  "the value is TOML, read with the file's rules; repeatable")
      ->take_all();
  cli::add_noise_flag(sub, o->noise);
  add_settings_flags(sub, o->flags);
  // --- issue 22 (fieldbus): the safety supervisor (docs/fieldbus.md, "Safety supervisor") ---
  CLI::Option* sup_flag = sub->add_flag("--supervise", o->supervise,
                                        "Put the safety supervisor after the controller (limits, trips, PI fallback); adds a supervisor column");
  sub->add_option("--deadline-budget", o->deadline_budget,
                  "With --supervise: a step slower than this fraction of dt is a deadline miss (0: none)")
      ->check(cli::finite_number(false))->needs(sup_flag);
  add_supervisor_flags(sub, o->sup);
  for (const char* name : {"--u-min", "--u-max", "--du-max", "--t-max", "--t-min", "--slack-time", "--miss-limit",
                           "--invalid-limit", "--on-trip"})
    sub->get_option(name)->needs(sup_flag);
  // --- end issue 22 ---
  sub->callback([o] {
    if (!o->out.empty()) io::check_output_path(o->out, {o->scenario}, "--out");
    io::ScenarioFile f = io::load_scenario(o->scenario);
    // --set, then the flags: section values of the kind's sections, read and validated by the
    // sections' readers (a later value of the same key wins: a flag over --set).
    const io::ControllerKind kind = io::parse_controller_kind(o->controller);  // the grammar, parsed once
    std::vector<io::SectionValue> values;
    std::string where;
    if (!o->set.empty()) {
      values = parse_set_flags(o->set, kind);
      where = "--set";
    }
    for (const io::RunFlag& flag : io::run_flags())
      if (const std::optional<std::string>& text = o->flags[flag.name]) {
        where += (where.empty() ? "" : "/") + flag.flag;
        if (auto v = io::flag_section_value(flag, *text, kind, flag.flag)) values.push_back(std::move(*v));
      }
    if (!values.empty()) f = io::with_section_values(f, values, where);
    if (!o->band.empty()) set_band(f, o->band);
    if (o->seed) f = io::with_run_seed(std::move(f), *o->seed);
    cli::apply_noise_flag(f.scenario, o->noise);
    auto ctrl = io::make_controller(kind, f);
    if (const std::string note = lmpc_note(*ctrl); !note.empty()) std::cerr << "r2r: note: " << note << "\n";
    if (kind.kf || (kind.base != "pi" && kind.base != "ff")) {
      const std::string note = io::prediction_model_note(io::prediction_model(f), f.scenario.dt);
      if (!note.empty()) std::cerr << "r2r: note: " << note << "\n";
    }
    for (const std::string& w : io::reference_torque_warnings(o->controller, f))
      std::cerr << "r2r: warning: " << w << "\n";
    // issue 22: --supervise wraps the controller in the safety supervisor.
    SupervisedController* supervised = nullptr;
    if (o->supervise) {
      const LineModel model(f.scenario.line);
      const SupervisorSettings ss = supervisor_settings(o->sup);
      ss.validate(model.n());
      Supervisor sup(model, f.scenario.dt, ss, std::make_unique<PiController>(model, f.scenario.dt));
      auto w = std::make_unique<SupervisedController>(std::move(ctrl), std::move(sup), o->deadline_budget * f.scenario.dt);
      supervised = w.get();
      ctrl = std::move(w);
    }
    const Trajectory tr = run_closed_loop(f.scenario, *ctrl);
    io::CsvOptions copt;
    copt.closed_loop_columns = true;
    if (!supervised) {
      if (!o->out.empty()) io::write_trajectory_csv(o->out, tr, copt, {o->scenario});
    } else {
      // r2r run's CSV plus a supervisor column (its flags per row, docs/fieldbus.md).
      const std::string base = io::trajectory_csv(tr, copt);
      std::string text;
      std::size_t pos = 0, row = 0;
      while (pos < base.size()) {
        std::size_t end = base.find('\n', pos);
        if (end == std::string::npos) end = base.size();
        text.append(base, pos, end - pos);
        text += row == 0 ? std::string(",supervisor")
                         : "," + supervisor_flags_text(supervised->step_flags()[std::min(row - 1, supervised->step_flags().size() - 1)]);
        text += '\n';
        ++row;
        pos = end + 1;
      }
      if (!o->out.empty()) io::write_output_file(o->out, text, {o->scenario}, "--out");
      for (const SupervisorEvent& e : supervised->supervisor().events())
        if (e.flag != supervisor_flag::kDeadlineMiss && e.flag != supervisor_flag::kInvalidMeasurement)
          std::cout << "supervisor: t = " << e.t << " s: " << e.cause << "\n";
      std::cout << "supervisor: " << supervised->supervisor().count(supervisor_flag::kClamped) << " clamped, "
                << supervised->supervisor().count(supervisor_flag::kRateLimited) << " rate-limited, "
                << supervised->supervisor().count(supervisor_flag::kNonFinite) << " non-finite, "
                << supervised->supervisor().count(supervisor_flag::kDeadlineMiss) << " deadline-miss periods"
                << (supervised->supervisor().tripped() ? "; TRIPPED" : "") << "\n";
    }
    print_summary(std::cout, f.scenario, tr, ctrl->name(), ctrl->torque_limits());
    report_divergence(std::cout, f.scenario, tr);
    if (!o->out.empty()) std::cout << "wrote " << o->out << " (" << tr.steps() << " rows)\n";
  });
}

}  // namespace r2r::app
