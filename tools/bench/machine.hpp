// What a bench ran on and when: the machine, the compiler of the tools, the commit.
#pragma once

#include <string>

#include "bench/report.hpp"

namespace tern::bench {

MachineInfo machine_info();  // /proc/cpuinfo, cores online, memory, /proc/loadavg
std::string utc_now();       // "2026-01-02 03:04 UTC"
std::string compiler_text(); // what compiled this binary, e.g. "g++ 12.2.0"
// `git rev-parse --short=12 HEAD` of dir, "+changes" when tracked files differ; ""
// when there is no git or no repository. `work`: where git's output is captured.
std::string git_commit(const std::string& dir, const std::string& work);

}  // namespace tern::bench
