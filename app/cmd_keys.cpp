// r2r keys: the key tables of the settings sections (the settings schema), as markdown.
#include <iostream>
#include <memory>
#include <string>

#include "commands.hpp"
#include "r2r/io/settings_keys.hpp"

namespace r2r::app {

void register_keys(CLI::App& app) {
  auto section = std::make_shared<std::string>();
  std::string list;  // from the schema itself, so the help cannot miss a section
  for (const std::string& s : io::settings_sections()) list += (list.empty() ? "[" : ", [") + s + "]";
  CLI::App* sub = app.add_subcommand(
      "keys",
      "Print the keys of a scenario settings section (" + list +
          ")\nas a markdown table: key, type and rule, default, unit, `r2r run` flag, meaning. Without a section,\n"
          "all of them. These tables are the ones in docs/ (a test checks that they agree).");
  sub->add_option("section", *section, "Section name (without brackets)");
  sub->callback([section] {
    if (!section->empty()) {
      std::cout << io::settings_keys_markdown(*section);
      return;
    }
    for (const std::string& s : io::settings_sections()) std::cout << "### [" << s << "]\n\n" << io::settings_keys_markdown(s) << "\n";
  });
}

}  // namespace r2r::app
