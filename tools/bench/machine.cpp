#include "bench/machine.hpp"

#include <unistd.h>

#include <ctime>
#include <fstream>
#include <stdexcept>

#include "bench/lines.hpp"
#include "bench/process.hpp"

namespace tern::bench {

MachineInfo machine_info() {
  MachineInfo m;
  std::ifstream cpu("/proc/cpuinfo");
  for (std::string l; std::getline(cpu, l);)
    if (starts_with(l, "model name")) {
      const size_t c = l.find(':');
      if (c != std::string::npos) m.cpu = l.substr(l.find_first_not_of(' ', c + 1));
      break;
    }
  if (m.cpu.empty()) m.cpu = "unknown CPU";
  const long n = sysconf(_SC_NPROCESSORS_ONLN), pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  m.cores = n > 0 ? static_cast<unsigned>(n) : 0;
  m.memory_bytes = pages > 0 && page > 0 ? static_cast<uint64_t>(pages) * static_cast<uint64_t>(page) : 0;
  std::ifstream load("/proc/loadavg");
  std::string a, b, c;
  if (load >> a >> b >> c) m.load = a + " " + b + " " + c;
  return m;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%d %H:%M UTC", &tm);
  return b;
}

std::string compiler_text() {
#if defined(__clang__)
  return std::string("clang++ ") + __clang_version__;
#elif defined(__GNUC__)
  return std::string("g++ ") + __VERSION__;
#else
  return "unknown compiler";
#endif
}

std::string git_commit(const std::string& dir, const std::string& work) {
  const std::string git = find_program("git");
  if (git.empty() || dir.empty()) return "";
  try {
    const Process h = run_process({git, "-C", dir, "rev-parse", "--short=12", "HEAD"}, work);
    if (!h.ok()) return "";
    std::string c = h.out.substr(0, h.out.find('\n'));
    const Process s = run_process({git, "-C", dir, "status", "--porcelain", "--untracked-files=no"}, work);
    if (s.ok() && !s.out.empty()) c += "+changes";
    return c;
  } catch (const std::exception&) {
    return "";
  }
}

}  // namespace tern::bench
