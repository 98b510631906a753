#pragma once
// The flags that several subcommands share, each registered here once (its name, whether it is
// required, its check) with the subcommand's own help text: the scenario file, the output, the
// seed, and the plant's noise overrides of simulate, run and line-server.
#include <CLI/CLI.hpp>

#include <cstdint>
#include <optional>
#include <string>

#include "cli_checks.hpp"
#include "r2r/simulation.hpp"

namespace r2r::app::cli {

/// -s,--scenario FILE (required); T: a path, or a list of paths.
template <class T>
CLI::Option* add_scenario_flag(CLI::App* sub, T& path, const std::string& help = "Scenario file (TOML)") {
  return sub->add_option("-s,--scenario", path, help)->required();
}

/// -o,--out PATH (required).
inline CLI::Option* add_out_flag(CLI::App* sub, std::string& path, const std::string& help) {
  return sub->add_option("-o,--out", path, help)->required();
}

/// --seed S, any unsigned 64-bit seed (seed_value); T: the seed, or an optional override.
template <class T>
CLI::Option* add_seed_flag(CLI::App* sub, T& seed, const std::string& help) {
  return sub->add_option("--seed", seed, help)->check(seed_value());
}

/// --noise on|off.
inline CLI::Option* add_noise_flag(CLI::App* sub, std::string& noise, const std::string& help = "Plant noise on|off") {
  return sub->add_option("--noise", noise, help)->check(CLI::IsMember({"on", "off"}));
}

/// --noise off turns the plant noise off (on: the scenario's plant.noise).
inline void apply_noise_flag(Scenario& sc, const std::string& noise) {
  if (noise == "off") sc.plant.noise = false;
}

/// The plant's overrides of simulate and line-server: --seed S, the plant noise's seed (simulation.seed),
/// and --noise on|off.
struct PlantFlags {
  std::optional<std::uint64_t> seed;
  std::string noise = "on";
  void add(CLI::App* sub, const std::string& seed_help, const std::string& noise_help = "Plant noise on|off") {
    add_seed_flag(sub, seed, seed_help);
    add_noise_flag(sub, noise, noise_help);
  }
  void apply(Scenario& sc) const {
    if (seed) sc.plant.seed = *seed;
    apply_noise_flag(sc, noise);
  }
};

}  // namespace r2r::app::cli
