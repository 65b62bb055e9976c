// `tern compile ARTIFACT -o HEADER`: the artifact's ternary policy as a C++ header
// for firmware (see generator/include/tern/gen/compile.hpp for the format).
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "bench/embedded.hpp"
#include "commands.hpp"
#include "tern/gen/artifact.hpp"
#include "tern/gen/compile.hpp"
#include "tern/gen/spec.hpp"

namespace tern::cli {
namespace {

struct CompileArgs {
  std::string artifact, output, name, table_storage = "auto", format = "packed2", embedded_results;
  bool lossless = false;
};

// The lookup records of tools/embedded.sh's results.txt (or a bench image's output).
std::vector<gen::MeasuredLookup> measured_lookups(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw CommandError{kIoError, "--embedded-results: cannot read " + path};
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const bench::Json tables = bench::parse_result_lines(text);
  std::vector<gen::MeasuredLookup> out;
  auto number = [](const bench::Json& v) -> uint64_t {
    if (v.is_number()) return v.get<uint64_t>();
    if (v.is_string()) return std::strtoull(v.get<std::string>().c_str(), nullptr, 16);  // hex digits, "0x" optional
    return 0u;
  };
  for (const bench::Json& t : tables["tables"]) {
    const std::string kind = t["title"].get<std::string>();
    if (kind.rfind("lookup", 0) != 0) continue;
    for (const bench::Json& r : t["rows"]) {
      if (!r.contains("cpu") || !r.contains("mode") || !r.contains("table_fnv1a") || !r.contains("instr_max")) continue;
      gen::MeasuredLookup m;
      m.record = kind;
      m.cpu = r["cpu"].is_string() ? r["cpu"].get<std::string>() : "";
      m.mode = r["mode"].is_string() ? r["mode"].get<std::string>() : "";
      m.table_bytes = r.contains("table_bytes") ? number(r["table_bytes"]) : 0u;
      m.table_fnv1a = static_cast<uint32_t>(r["table_fnv1a"].is_number() ? r["table_fnv1a"].get<uint64_t>()
                                                                          : number(r["table_fnv1a"]));
      m.states = r.contains("states") ? static_cast<uint32_t>(number(r["states"])) : 0u;
      m.instr_max = static_cast<uint32_t>(number(r["instr_max"]));
      out.push_back(m);
    }
  }
  if (out.empty())
    throw CommandError{kBadInput, "--embedded-results: " + path + " holds no lookup record with a table checksum "
                                  "(tools/embedded.sh writes them to its results.txt)"};
  return out;
}

// HEADER with its extension (if any) replaced: policy_x.hpp -> policy_x.bin.
std::string sibling(const std::string& header, const char* ext) {
  const size_t slash = header.find_last_of('/');
  const size_t dot = header.find_last_of('.');
  const bool has_ext = dot != std::string::npos && (slash == std::string::npos || dot > slash + 1);
  return (has_ext ? header.substr(0, dot) : header) + ext;
}

std::string base_name(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

void write(const std::string& path, const void* data, size_t size) {
  try {
    gen::write_file_atomic(path, data, size);
  } catch (const std::exception& e) {
    throw CommandError{kIoError, e.what()};
  }
}

void run(const CompileArgs& args) {
  const std::optional<gen::TableStorage> form = gen::parse_table_storage(args.table_storage);
  if (!form) throw CommandError{kUsage, "--table-form must be auto, array, string or incbin (got \"" + args.table_storage + "\")"};
  const std::optional<gen::TableFormat> format = gen::parse_table_format(args.format);
  if (!format)
    throw CommandError{kUsage, "--format must be packed2, base3, blocks, blocks-flat, runs or auto (got \"" + args.format + "\")"};
  if (!args.name.empty()) {
    try {
      gen::validate_policy_name(args.name);
    } catch (const gen::CompileError& e) {
      throw CommandError{kUsage, std::string("--name: ") + e.what()};
    }
  }
  const gen::Artifact a = load_artifact(args.artifact);
  gen::CompileOptions opt;
  opt.name = args.name;
  opt.table_storage = *form;
  opt.format = *format;
  opt.lossless = args.lossless;
  if (!args.embedded_results.empty()) opt.measured = measured_lookups(args.embedded_results);
  const std::string bin = sibling(args.output, ".bin"), asm_file = sibling(args.output, ".S");
  opt.incbin_file = base_name(bin);
  gen::CompiledPolicy c;
  try {
    c = gen::compile_policy(a, opt);
  } catch (const gen::CompileError& e) {
    throw CommandError{kBadInput, args.artifact + ": " + e.what()};
  } catch (const gen::SpecError& e) {
    throw CommandError{kBadInput, args.artifact + ": " + e.what()};
  } catch (const std::invalid_argument& e) {
    throw CommandError{kBadInput, args.artifact + ": " + e.what()};
  }
  // The header last: when it exists, the files it refers to do too.
  if (c.storage == gen::TableStorage::incbin) {
    write(bin, c.table.data(), c.table.size());
    write(asm_file, c.assembly.data(), c.assembly.size());
  }
  write(args.output, c.header.data(), c.header.size());
  std::string note = args.output + ": policy tern_policy_" + c.name + ", " + std::to_string(c.nodes) + " nodes, table " +
                     std::to_string(c.table.size()) + " bytes (" + gen::table_format_name(c.format) + ", " +
                     gen::table_storage_name(c.storage) + " form" + (c.exact ? "" : ", determinised") + ")";
  if (c.storage == gen::TableStorage::incbin)
    note += "; add " + asm_file + " to the build, with the folder of " + bin + " on the include path (-I)";
  std::fprintf(stderr, "%s\n", note.c_str());
}

}  // namespace

void add_compile(CLI::App& app) {
  auto args = std::make_shared<CompileArgs>();
  CLI::App* c = app.add_subcommand("compile", "Compile an artifact's policy into a C++ header for firmware");
  c->add_option("ARTIFACT", args->artifact, "The .tern artifact (from `tern solve`)")->required();
  c->add_option("-o,--output", args->output, "Header to write, e.g. policy_acrobot.hpp")->required();
  c->add_option("--name", args->name,
                "C identifier: the header defines namespace tern_policy_NAME (default: from the spec's name)");
  c->add_option("--table-form", args->table_storage,
                "auto (array up to 64 KiB, else string), array, string, or incbin (writes HEADER's .bin and .S "
                "beside it; add the .S to the build)")
      ->capture_default_str();
  c->add_option("--format", args->format,
                "Table encoding: packed2 (2 bits per node), base3 (5 nodes per byte), blocks (multi-level block "
                "dictionary), blocks-flat (one-level block dictionary), runs (rows along the last axis as runs of one "
                "action: small 2-D tables), or auto (the smallest)")
      ->capture_default_str();
  c->add_flag("--lossless", args->lossless,
              "Store the artifact's own actions (default: any admissible action, chosen to compress)");
  c->add_option("--embedded-results", args->embedded_results,
                "tools/embedded.sh's results.txt: the header states the measured Cortex-M4F worst case of its table "
                "(an error when the file holds no measurement of this very table)");
  c->callback([args] { run(*args); });
}

}  // namespace tern::cli
