// Shared pieces of the thin terraseg-* mains: error mapping, --quiet,
// --config/--set handling and --help-config listings.
#pragma once
#include <CLI/CLI.hpp>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include "data/core/config.hpp"
#include "data/core/error.hpp"
#include "data/core/log.hpp"

namespace terraseg::cli {

// Runs body; terraseg::Error and other exceptions become one line on stderr
// ("<prog>: <file>: <problem>") and exit code 1 (2 for usage errors).
int run(const char* prog, const std::function<int()>& body);

// Standard options every binary has.
struct CommonOptions {
  std::string config_path;
  std::vector<std::string> sets;  // key=value overrides
  bool quiet = false;
  bool help_config = false;
};
void add_common(CLI::App& app, CommonOptions& o);

// Defaults <- YAML file <- --set overrides, then validation; --help-config
// prints every option as YAML and exits 0 (returns false then).
template <class Cfg>
bool load_config(const CommonOptions& o, Cfg& cfg) {
  log::set_quiet(o.quiet);
  if (o.help_config) {
    std::cout << config::to_yaml(cfg);
    return false;
  }
  if (!o.config_path.empty()) cfg = config::load<Cfg>(o.config_path, cfg);
  for (const auto& s : o.sets) config::apply(cfg, config::override_node(s), "--set " + s);
  config::validate(cfg, o.config_path.empty() ? std::string("config") : o.config_path);
  return true;
}

// Parses argv with CLI11, mapping its errors to exit codes; returns -1 to go on.
int parse(CLI::App& app, int argc, char** argv);

}  // namespace terraseg::cli
