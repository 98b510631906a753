// r2r identify: fit the line parameters to a logged record (docs/identification.md).
#include <iostream>
#include <memory>
#include <string>

#include "commands.hpp"
#include "common_flags.hpp"
#include "r2r/error.hpp"
#include "r2r/ident/identification.hpp"
#include "r2r/io/output_file.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/scenario_writer.hpp"

namespace r2r::app {

void register_identify(CLI::App& app) {
  struct Opts {
    std::string data, scenario, out, report, loss = "cauchy";
    ident::IdentifySettings s;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "identify",
      "Fit the line model (eqs. 1-6) to a logged record with Ceres: prediction error over short\n"
      "segments, bounds, a robust loss, Ceres' covariance (standard errors, correlations) and a\n"
      "validation on the held-out end of the record. Writes the prior scenario with the fitted [line].\n"
      "Data: the CSV of `r2r simulate` / `r2r run`, or the minimal t,v0,T1..TN,v1..vN,u1..uN.");
  sub->add_option("--data", o->data, "Logged record (CSV)")->required();
  cli::add_scenario_flag(sub, o->scenario, "Prior scenario (TOML): the start and the fixed parameters");
  cli::add_out_flag(sub, o->out, "Fitted scenario (TOML)");
  sub->add_option("--free", o->s.free, "Free parameters: EA (E, A: the product), L, R, J, f, each optionally [i]")
      ->capture_default_str();
  sub->add_option("--report", o->report, "Markdown report (the figure is written beside it as <report>-worst-span.svg)");
  sub->add_option("--horizon", o->s.horizon, "Samples per prediction segment")->check(CLI::Range(1, 100))->capture_default_str();
  sub->add_option("--holdout", o->s.holdout, "Fraction of the record (its end) held out for validation")
      ->check(CLI::Range(0.01, 0.9))
      ->capture_default_str();
  sub->add_option("--loss", o->loss, "Robust loss: cauchy | huber | none")->check(CLI::IsMember({"huber", "cauchy", "none"}))->capture_default_str();
  sub->add_option("--loss-scale", o->s.loss_scale, "Robust loss threshold [residual standard deviations]")
      ->check(CLI::Range(1e-3, 1e3))
      ->capture_default_str();
  sub->add_option("--bound-factor", o->s.bound_factor, "Bounds: prior / b .. prior * b")->check(CLI::Range(1.0001, 1e6))->capture_default_str();
  sub->add_option("--max-iterations", o->s.max_iterations, "Ceres iterations per pass")->check(CLI::Range(1, 100000))->capture_default_str();
  sub->add_option("--max-relative-std", o->s.max_relative_std, "Largest relative standard error of an excited parameter")
      ->check(CLI::Range(1e-6, 1e6))
      ->capture_default_str();
  sub->add_option("--validation-window", o->s.validation_window,
                  "[s] the validation simulation restarts from the measured state this often (0: one free run)")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  sub->callback([o] {
    const std::vector<std::string> inputs{o->data, o->scenario};
    io::check_output_path(o->out, inputs, "--out");
    std::string figure;
    if (!o->report.empty()) {
      io::check_output_path(o->report, inputs, "--report");
      const auto dot = o->report.rfind('.');
      const auto slash = o->report.rfind('/');
      figure = (dot != std::string::npos && (slash == std::string::npos || dot > slash) ? o->report.substr(0, dot) : o->report) +
               "-worst-span.svg";
      io::check_output_path(figure, inputs, "figure");
    }
    o->s.loss = o->loss == "cauchy" ? ident::LossKind::kCauchy : o->loss == "none" ? ident::LossKind::kNone : ident::LossKind::kHuber;
    const io::ScenarioFile f = io::load_scenario(o->scenario);
    const ident::LogData d = ident::read_log_csv(o->data, f.scenario.line.n());
    const ident::IdentifyResult r = ident::identify(f.scenario, d, o->s);
    const Scenario fitted = ident::fitted_scenario(f.scenario, r);
    const std::string text = io::scenario_to_toml(fitted, "Identified by r2r identify from " + o->data + " (prior " + o->scenario + ")",
                                                  ident::controller_sections_toml(f));
    (void)io::parse_scenario(text, o->out);  // the file must load as written
    if (!o->report.empty()) {
      const auto slash = figure.rfind('/');
      const std::string fig_name = slash == std::string::npos ? figure : figure.substr(slash + 1);
      io::write_output_file(figure, ident::figure_svg(r), inputs, "figure");
      io::write_output_file(o->report, ident::report_markdown(r, o->data, o->scenario, fig_name), inputs, "--report");
    }
    io::write_output_file(o->out, text, inputs, "--out");
    std::cout << "fit: " << r.fit_rows << " rows, " << r.segments << " segments; Ceres " << r.termination << "\n";
    for (const ident::ParameterEstimate& p : r.params)
      std::cout << "  " << p.key << " = " << check::fmt(p.value) << " +- " << check::fmt(p.std_error) << " (prior "
                << check::fmt(p.prior) << ")" << (p.at_bound ? " AT BOUND" : "") << "\n";
    double worst = 0.0, worst_prior = 0.0;
    for (const ident::SignalError& e : r.errors) {
      if (std::isfinite(e.validation_nrmse)) worst = std::max(worst, e.validation_nrmse);
      if (std::isfinite(e.prior_validation_nrmse)) worst_prior = std::max(worst_prior, e.prior_validation_nrmse);
    }
    std::cout << "validation (" << r.validation_rows << " rows held out): worst NRMSE " << check::fmt(worst) << " (prior "
              << check::fmt(worst_prior) << ")\n";
    for (const std::string& n : r.notes) std::cout << "note: " << n << "\n";
    if (!o->report.empty()) std::cout << "wrote " << o->report << " and " << figure << "\n";
    std::cout << "wrote " << o->out << "\n";
  });
}

}  // namespace r2r::app
