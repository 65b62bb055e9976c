#include <algorithm>
#include <cstdio>
#include <exception>

#include "commands.hpp"
#include "tern/gen/spec.hpp"

namespace tern::cli {

std::vector<std::pair<int, Setup>>& registry() {
  static std::vector<std::pair<int, Setup>> r;
  return r;
}

Registrar::Registrar(int order, Setup setup) { registry().emplace_back(order, std::move(setup)); }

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

}  // namespace tern::cli

int main(int argc, char** argv) {
  using namespace tern::cli;
  CLI::App app{"tern " TERN_VERSION
               ": minimum-time policies by dynamic programming, compiled for firmware.\n"
               "Exit codes: 0 ok, 1 failure, 2 usage, 3 bad spec/artifact, 4 I/O error, 130 interrupted."};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("tern ") + TERN_VERSION);
  auto verbs = registry();
  std::sort(verbs.begin(), verbs.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& v : verbs) v.second(app);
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
