#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "commands.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/spec.hpp"

namespace tern::cli {
namespace {

struct Verb {
  const char* name;
  void (*add)(CLI::App& app);
};

// Every verb, in the order `tern --help` lists them.
constexpr Verb kVerbs[] = {
    {"spec", add_spec},
    {"solve", add_solve},
    {"compile", add_compile},
    {"sim", add_sim},
    {"inspect", add_inspect},
    {"export", add_export},
    {"bench", add_bench},
    {"embedded", add_embedded},
};

}  // namespace

gen::Artifact load_artifact(const std::string& path) {
  try {
    return gen::read_artifact(path);
  } catch (const gen::ArtifactError& e) {
    throw CommandError{kBadInput, e.what()};
  } catch (const gen::SpecError& e) {
    throw CommandError{kBadInput, e.what()};
  } catch (const std::exception& e) {  // the file could not be opened or read
    throw CommandError{kIoError, e.what()};
  }
}

sim::PolicyImage load_policy_image(const gen::Artifact& a, const std::string& path) {
  try {
    return sim::make_policy_image(a.spec, a.policy);
  } catch (const std::exception& e) {
    throw CommandError{kBadInput, path + ": " + e.what()};
  }
}

namespace {

// Plant libraries: every `--plants FILE` (anywhere on the command line, so that it
// works with every verb) and every file of TERN_PLANTS (colon-separated), loaded
// before the verb runs. Returns argv without the --plants options.
std::vector<char*> load_plant_libraries(int argc, char** argv) {
  std::vector<std::string> files;
  if (const char* env = std::getenv("TERN_PLANTS"))
    for (std::string rest = env; !rest.empty();) {
      const size_t cut = rest.find(':');
      const std::string f = rest.substr(0, cut);
      if (!f.empty()) files.push_back(f);
      rest = cut == std::string::npos ? "" : rest.substr(cut + 1);
    }
  std::vector<char*> kept{argv[0]};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--") {  // the rest are arguments
      for (; i < argc; ++i) kept.push_back(argv[i]);
      break;
    }
    if (a == "--plants") {
      if (i + 1 >= argc) throw CommandError{kUsage, "--plants needs a plant library file (built by tern_add_plant())"};
      files.push_back(argv[++i]);
    } else if (a.rfind("--plants=", 0) == 0) {
      files.push_back(a.substr(9));
    } else {
      kept.push_back(argv[i]);
    }
  }
  for (const std::string& f : files) {
    try {
      tern::gen::load_plant_library(f);
    } catch (const tern::gen::PlantError& e) {
      throw CommandError{kBadInput, e.what()};
    }
  }
  return kept;
}

}  // namespace

}  // namespace tern::cli

int main(int argc, char** argv) {
  using namespace tern::cli;
  CLI::App app{"tern " TERN_VERSION
               ": minimum-time policies by dynamic programming, compiled for firmware.\n"
               "Exit codes: 0 ok, 1 failure, 2 usage, 3 bad spec/artifact, 4 I/O error, 130 interrupted."};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("tern ") + TERN_VERSION);
  for (const Verb& v : kVerbs) v.add(app);
  std::vector<std::string> plants_help;  // documented here, taken by load_plant_libraries()
  app.add_option("--plants", plants_help,
                 "Load a plant library (tern_add_plant(); docs/PLANTS.md) before the verb; anywhere on the command "
                 "line, repeatable; also TERN_PLANTS=lib1.so:lib2.so");
  try {
    std::vector<char*> args = load_plant_libraries(argc, argv);
    app.parse(static_cast<int>(args.size()), args.data());
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kOk : kUsage;
  } catch (const CommandError& e) {
    std::fprintf(stderr, "tern: %s\n", e.message.c_str());
    return e.code;
  } catch (const tern::gen::SpecError& e) {
    std::fprintf(stderr, "tern: %s\n", e.what());
    return kBadInput;
  } catch (const tern::gen::PlantError& e) {
    std::fprintf(stderr, "tern: %s\n", e.what());
    return kBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tern: error: %s\n", e.what());
    return kFailure;
  }
  return kOk;
}
