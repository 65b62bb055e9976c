// The size objects: small translation units around a generated header or the
// runtime, compiled -Os as a firmware build would, and measured with size and nm.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "bench/tool_output.hpp"
#include "tern/policy.hpp"

namespace tern::bench {

struct Tools {  // full paths; nm may be "" (no symbols then)
  std::string cxx, size, nm;
  std::string runtime_include;  // runtime/include
};

// Compiles `source` (written to dir/stem.cpp) into dir/stem.o and reads its sections
// (and its symbols into *symbols when asked). std::nullopt, and a note, on failure.
std::optional<std::vector<Section>> compile_object(const Tools& t, const std::string& dir, const std::string& stem,
                                                   const std::string& source, std::vector<Symbol>* symbols,
                                                   std::vector<std::string>& notes);

// One lookup through the generated header `header` (namespace ns), mode "nearest" or "vote".
std::string lookup_tu(const std::string& header, const std::string& ns, const char* mode);
// The runtime alone, grid and table at run time, encoding e: nearest and vote.
std::string runtime_tu(Encoding e);

}  // namespace tern::bench
