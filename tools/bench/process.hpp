// Running the programs `tern bench` measures with, and the files between them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace tern::bench {

struct Process {
  int exit_code = -1;  // -1: did not exit normally (signal) or could not start
  double wall_seconds = 0;
  uint64_t max_rss_bytes = 0;
  std::string out, err;
  bool ok() const { return exit_code == 0; }
};

// Runs argv (argv[0] a path or a name on PATH) with stdin from /dev/null, its output
// captured through files in `dir`, and waits for it; its own rusage (wait4) gives
// its peak memory. Throws std::runtime_error when it cannot be started at all.
Process run_process(const std::vector<std::string>& argv, const std::string& dir);

bool executable(const std::string& path);
// A path, or a name looked up on PATH; "" when not found.
std::string find_program(const std::string& name);

std::string read_file(const std::string& path);  // throws std::runtime_error
void write_file(const std::string& path, const std::string& data);

// The last n bytes of a tool's output (for a note), "..." before when cut.
std::string tail(const std::string& s, size_t n = 600);
std::string joined(const std::vector<std::string>& argv);  // words separated by spaces

}  // namespace tern::bench
