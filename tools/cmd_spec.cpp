// `tern spec list | show PRESET | check FILE`: the built-in problems, their canonical
// TOML (a starting point for editing), and checking a spec file before a long solve.

#include <cstdio>
#include <memory>
#include <string>

#include "commands.hpp"
#include "tern/gen/spec.hpp"
#include "tern/gen/text.hpp"

namespace tern::cli {
namespace {

void run_list() {
  std::printf("%-14s %-10s %-22s %s\n", "preset", "plant", "grid", "nodes");
  for (const std::string& name : gen::preset_names()) {
    const gen::ProblemSpec s = gen::preset(name);
    std::string grid;
    for (const gen::AxisSpec& a : s.axes) grid += (grid.empty() ? "" : " x ") + std::to_string(a.count());
    std::printf("%-14s %-10s %-22s %llu\n", name.c_str(), s.plant.c_str(), grid.c_str(),
                static_cast<unsigned long long>(gen::node_count(s)));
  }
}

void run_show(const std::string& name) {
  const std::string text = gen::to_toml(gen::preset(name));  // unknown name: SpecError, exit 3
  std::fputs(text.c_str(), stdout);
}

void run_check(const std::string& path) {
  gen::ProblemSpec s;
  try {
    s = gen::load_spec_file(path);
  } catch (const gen::SpecError&) {
    throw;  // bad spec: tern.cpp prints it and exits with kBadInput
  } catch (const std::runtime_error& e) {
    throw CommandError{kIoError, e.what()};  // "cannot read <path>: <reason>"
  }
  std::printf("%s: ok, %s, %llu nodes, hash %s\n", path.c_str(), s.plant.c_str(),
              static_cast<unsigned long long>(gen::node_count(s)), gen::hex64(gen::spec_hash(s)).c_str());
}

// The spec hash alone, for build systems that cache artifacts by it (tern_add_policy).
void run_hash(const std::string& path, const std::string& preset_name) {
  if (path.empty() == preset_name.empty()) throw CommandError{kUsage, "give a spec FILE or --preset NAME"};
  gen::ProblemSpec s;
  if (!preset_name.empty()) {
    s = gen::preset(preset_name);
  } else {
    try {
      s = gen::load_spec_file(path);
    } catch (const gen::SpecError&) {
      throw;
    } catch (const std::runtime_error& e) {
      throw CommandError{kIoError, e.what()};
    }
  }
  std::printf("%s\n", gen::hex64(gen::spec_hash(s)).c_str());
}

}  // namespace

void add_spec(CLI::App& app) {
  CLI::App* spec = app.add_subcommand("spec", "Problem specs: list the presets, print one as TOML, check a file");
  spec->require_subcommand(1);

  CLI::App* list = spec->add_subcommand("list", "List the built-in presets with their plant and grid size");
  list->callback(run_list);

  auto preset = std::make_shared<std::string>();
  CLI::App* show = spec->add_subcommand(
      "show", "Print a preset as canonical TOML; save it, edit it, and pass it to `tern solve --spec`");
  show->add_option("PRESET", *preset, "Preset name (see `tern spec list`)")->required();
  show->callback([preset] { run_show(*preset); });

  auto file = std::make_shared<std::string>();
  CLI::App* check = spec->add_subcommand("check", "Parse and validate a spec file without solving it");
  check->add_option("FILE", *file, "Spec file (TOML)")->required();
  check->callback([file] { run_check(*file); });

  auto hash_file = std::make_shared<std::string>();
  auto hash_preset = std::make_shared<std::string>();
  CLI::App* hash = spec->add_subcommand("hash", "Print the spec hash (hex) of a spec file or a preset");
  hash->add_option("FILE", *hash_file, "Spec file (TOML)");
  hash->add_option("--preset", *hash_preset, "Preset name");
  hash->callback([hash_file, hash_preset] { run_hash(*hash_file, *hash_preset); });
}

}  // namespace tern::cli
