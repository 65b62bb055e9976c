#include <cstdio>
#include <exception>

#include "commands.hpp"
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

}  // namespace tern::cli

int main(int argc, char** argv) {
  using namespace tern::cli;
  CLI::App app{"tern " TERN_VERSION
               ": minimum-time policies by dynamic programming, compiled for firmware.\n"
               "Exit codes: 0 ok, 1 failure, 2 usage, 3 bad spec/artifact, 4 I/O error, 130 interrupted."};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("tern ") + TERN_VERSION);
  for (const Verb& v : kVerbs) v.add(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kOk : kUsage;
  } catch (const CommandError& e) {
    std::fprintf(stderr, "tern: %s\n", e.message.c_str());
    return e.code;
  } catch (const tern::gen::SpecError& e) {
    std::fprintf(stderr, "tern: %s\n", e.what());
    return kBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tern: error: %s\n", e.what());
    return kFailure;
  }
  return kOk;
}
