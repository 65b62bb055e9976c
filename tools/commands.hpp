// The tern command-line tool: each verb lives in its own cmd_<verb>.cpp, whose
// add_<verb>() adds the subcommand; tools/tern.cpp lists them in `tern --help` order.
#pragma once

#include <CLI/CLI.hpp>

#include <string>

#include "tern/gen/artifact.hpp"
#include "tern/sim/sim.hpp"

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
// The artifact's own policy as a packed2 table the runtime can read; an artifact whose
// policy does not fit its grid ends the command with kBadInput.
sim::PolicyImage load_policy_image(const gen::Artifact& a, const std::string& path);

// The verbs, one per cmd_<verb>.cpp.
void add_spec(CLI::App& app);
void add_solve(CLI::App& app);
void add_compile(CLI::App& app);
void add_sim(CLI::App& app);
void add_inspect(CLI::App& app);
void add_export(CLI::App& app);
void add_bench(CLI::App& app);
void add_embedded(CLI::App& app);

}  // namespace tern::cli
