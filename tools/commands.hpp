// The tern command-line tool: each verb lives in its own cmd_<verb>.cpp and
// registers itself here, so adding a verb touches no other file.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

#include "tern/gen/artifact.hpp"

namespace tern::cli {

// Distinct exit codes, documented in `tern --help`.
enum Exit : int {
  kOk = 0,
  kFailure = 1,    // the work ran and failed (e.g. a simulation target missed)
  kUsage = 2,      // bad command line
  kBadInput = 3,   // bad spec or artifact
  kIoError = 4,    // a file could not be read or written
  kInterrupted = 130,
};

// Thrown by a verb to end with a message and an exit code.
struct CommandError {
  int code;
  std::string message;
};

// Reads an artifact for a verb: a bad artifact ends the command with kBadInput, an
// unreadable file with kIoError, each with the reader's message.
gen::Artifact load_artifact(const std::string& path);

using Setup = std::function<void(CLI::App& app)>;

struct Registrar {
  Registrar(int order, Setup setup);
};

std::vector<std::pair<int, Setup>>& registry();

}  // namespace tern::cli
