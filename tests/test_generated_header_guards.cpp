// Guards around the runtime and generated headers:
//   - a header generated for another policy format fails to compile, and the first
//     error is the header's static_assert with its plain-English message;
//   - the strict-flag object (tests/strict/strict.cpp: runtime + the golden headers,
//     built by tests/CMakeLists.txt with -fno-exceptions -fno-rtti
//     -fno-threadsafe-statics -Werror ...) holds no malloc/free/operator new/delete,
//     __cxa_throw, __cxa_guard, unwinder, RTTI or libm symbols (nm -C);
//   - tables sit in read-only sections, including the incbin form's;
//   - the runtime headers include only <stdint.h>/<stddef.h> and use no heap,
//     exceptions or RTTI.
// The compiler, nm and objdump are CMake's (passed in as TERN_CXX, TERN_NM, TERN_OBJDUMP).
#include <doctest/doctest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

// Set by tests/CMakeLists.txt; the fallbacks make a misconfigured build fail the tests, not the compile.
#ifndef TERN_STRICT_OBJECT
#define TERN_STRICT_OBJECT "(tern_runtime_strict not configured)"
#endif
#ifndef TERN_CXX
#define TERN_CXX "c++"
#endif
#ifndef TERN_NM
#define TERN_NM "nm"
#endif
#ifndef TERN_OBJDUMP
#define TERN_OBJDUMP "objdump"
#endif

namespace {

const std::string kSource = TERN_SOURCE_DIR;

struct Run {
  int status;
  std::string output;
};

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

Run run(const std::string& cmd) {
  Run r{-1, ""};
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  REQUIRE(p != nullptr);
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  REQUIRE_MESSAGE(static_cast<bool>(in), "cannot read " << p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
  REQUIRE(static_cast<bool>(out));
}

fs::path scratch_dir(const char* tag) {
  const fs::path d = fs::temp_directory_path() / ("tern-test-guards-" + std::string(tag) + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

size_t replace_all(std::string& s, const std::string& from, const std::string& to) {
  size_t n = 0;
  for (size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size()), ++n) s.replace(p, from.size(), to);
  return n;
}

std::string cxx_syntax_check(const fs::path& dir) {
  return std::string(TERN_CXX) + " -std=c++17 -fsyntax-only -I" + quote(kSource + "/runtime/include") + " -I" +
         quote(dir.string()) + " " + quote((dir / "use.cpp").string());
}

const char* kUse =
    "#include \"tern/tern.hpp\"\n"
    "#include \"tiny.hpp\"\n"
    "int use(const float* x) { return tern::lookup(tern_policy_tiny::kView, x).sign; }\n";

struct Symbol {
  char type;
  std::string name;
};

std::vector<Symbol> symbols(const std::string& object) {
  const Run r = run(std::string(TERN_NM) + " -C " + quote(object));
  REQUIRE_MESSAGE(r.status == 0, "nm failed: " << r.output);
  std::vector<Symbol> out;
  const std::regex line(R"(^\s*[0-9a-fA-F]*\s+([A-Za-z?-])\s+(.+)$)");
  std::istringstream in(r.output);
  std::string l;
  while (std::getline(in, l)) {
    std::smatch m;
    if (std::regex_match(l, m, line)) out.push_back(Symbol{m[1].str()[0], m[2].str()});
  }
  return out;
}

// Why a symbol is banned from firmware code, or "" when it is fine.
std::string banned(const std::string& name) {
  static const std::vector<std::pair<std::regex, const char*>> rules = {
      {std::regex(R"(^(malloc|calloc|realloc|free|aligned_alloc|posix_memalign|memalign)$)"), "heap"},
      {std::regex(R"(^operator (new|delete))"), "heap (operator new/delete)"},
      {std::regex(R"(__cxa_throw|__cxa_allocate_exception|__cxa_begin_catch|__cxa_rethrow)"), "exceptions"},
      {std::regex(R"(__cxa_guard)"), "thread-safe statics (__cxa_guard)"},
      {std::regex(R"(__cxa_atexit|^atexit$)"), "static destructors"},
      {std::regex(R"(_Unwind_|__gxx_personality)"), "unwinder"},
      {std::regex(R"(^(typeinfo|vtable for __cxxabiv1))"), "RTTI"},
      {std::regex(R"(^std::)"), "the C++ standard library"},
      {std::regex(R"(^(printf|puts|fputs|fwrite|putchar|abort)$)"), "stdio/abort"},
      {std::regex(R"(^(floor|ceil|fmod|sqrt|sin|cos|tan|atan2?|exp|log|pow|round|lround|trunc|rint|nearbyint|remainder|fabs)[fl]?$)"),
       "libm"},
  };
  for (const auto& [re, why] : rules)
    if (std::regex_search(name, re)) return why;
  return "";
}

}  // namespace

TEST_CASE("a header generated for another format version is rejected with the intended message") {
  const fs::path dir = scratch_dir("format");
  const std::string golden = read_file(kSource + "/tests/golden/tiny.hpp");
  write_file(dir / "use.cpp", kUse);

  // Control: the header as generated compiles with the same command.
  write_file(dir / "tiny.hpp", golden);
  const Run ok = run(cxx_syntax_check(dir));
  CHECK_MESSAGE(ok.status == 0, "the golden header does not compile:\n" << ok.output);

  // The same header as a generator of policy format 2 would have written it.
  std::string other = golden;
  REQUIRE(replace_all(other, "TERN_FORMAT_VERSION == 1", "TERN_FORMAT_VERSION == 2") >= 2);  // static_assert, #if
  REQUIRE(replace_all(other, "policy format 1", "policy format 2") >= 2);
  write_file(dir / "tiny.hpp", other);
  const Run bad = run(cxx_syntax_check(dir));
  CHECK(bad.status != 0);
  const std::string want = "tern_policy_tiny was generated for tern policy format 2, but the tern runtime it is compiled "
                           "against reads a different format. Regenerate this header with the tern tool that matches "
                           "the runtime";
  CHECK_MESSAGE(bad.output.find(want) != std::string::npos, "compiler output:\n" << bad.output);
  // The static_assert is the first error reported.
  const size_t first_error = bad.output.find("error:");
  REQUIRE(first_error != std::string::npos);
  const size_t eol = bad.output.find('\n', first_error);
  const std::string first_line = bad.output.substr(first_error, eol - first_error);
  CHECK_MESSAGE(first_line.find("static assertion failed") != std::string::npos, "first error: " << first_line);
  fs::remove_all(dir);
}

TEST_CASE("the strict-flag object has no heap, exception, guard, RTTI or libm symbols") {
  const std::string object = TERN_STRICT_OBJECT;
  REQUIRE_MESSAGE(fs::exists(object), object << " is missing: build the tern_runtime_strict target");
  const std::vector<Symbol> syms = symbols(object);
  bool has_entry = false;
  std::set<std::string> undefined;
  for (const Symbol& s : syms) {
    if (s.name == "tern_strict_lookup" && s.type == 'T') has_entry = true;
    if (s.type == 'U') undefined.insert(s.name);
    const std::string why = banned(s.name);
    CHECK_MESSAGE(why.empty(), "symbol '" << s.name << "' (" << s.type << ") in " << object << ": " << why);
  }
  CHECK_MESSAGE(has_entry, "tern_strict_lookup not found: is this the strict object? " << object);
  std::string list;
  for (const std::string& u : undefined) list += " " + u;
  MESSAGE("undefined symbols of the strict object:" << (list.empty() ? " (none)" : list));
  // The incbin header refers to its table symbol; nothing else may be needed from outside
  // except what GCC may emit for copies (memcpy/memset).
  for (const std::string& u : undefined) {
#ifdef TERN_SANITIZED
    if (u.rfind("__asan_", 0) == 0 || u.rfind("__ubsan_", 0) == 0) continue;  // the instrumentation's hooks
#endif
    CHECK_MESSAGE((u == "tern_policy_tiny_incbin_table" || u == "memcpy" || u == "memset" || u == "memmove" ||
                   u == "_GLOBAL_OFFSET_TABLE_"),
                  "unexpected external dependency: " << u);
  }
  // Sanity of the checker itself.
  CHECK_FALSE(banned("operator new(unsigned long)").empty());
  CHECK_FALSE(banned("__cxa_guard_acquire").empty());
  CHECK_FALSE(banned("floorf").empty());
  CHECK(banned("tern::detail::floor_small(float)").empty());
}

TEST_CASE("tables are in read-only sections, the incbin form's too") {
  const std::string object = TERN_STRICT_OBJECT;
  REQUIRE(fs::exists(object));
  const auto section_of = [](const std::string& obj, const std::string& sym) {
    const Run r = run(std::string(TERN_OBJDUMP) + " -t " + quote(obj));
    REQUIRE_MESSAGE(r.status == 0, r.output);
    std::istringstream in(r.output);
    std::string l;
    while (std::getline(in, l)) {
      std::istringstream words(l);
      std::vector<std::string> w{std::istream_iterator<std::string>(words), std::istream_iterator<std::string>()};
      if (w.size() >= 3 && w.back() == sym) return w[w.size() - 3];
    }
    return std::string();
  };
  for (const char* sym : {"_ZN16tern_policy_tiny6kTableE", "_ZN23tern_policy_tiny_string6kTableE"}) {
    const std::string sec = section_of(object, sym);
    CAPTURE(sym);
    CHECK_MESSAGE(sec.rfind(".rodata", 0) == 0, sym << " is in section '" << sec << "'");
  }
  // The golden incbin assembly, assembled as firmware would (-I for the .bin).
  const fs::path dir = scratch_dir("incbin");
  const std::string golden = kSource + "/tests/golden";
  const Run as = run(std::string(TERN_CXX) + " -c -I" + quote(golden) + " " + quote(golden + "/tiny_incbin.S") + " -o " +
                     quote((dir / "t.o").string()));
  REQUIRE_MESSAGE(as.status == 0, as.output);
  CHECK(section_of((dir / "t.o").string(), "tern_policy_tiny_incbin_table") == ".rodata.tern_policy_tiny_incbin");
  // A .bin of the wrong size (stale, or another policy's) is refused by the assembler.
  write_file(dir / "tiny_incbin.bin", std::string(17, '\0'));
  const Run stale = run(std::string(TERN_CXX) + " -c -I" + quote(dir.string()) + " " + quote(golden + "/tiny_incbin.S") +
                        " -o " + quote((dir / "s.o").string()));
  CHECK(stale.status != 0);
  CHECK_MESSAGE(stale.output.find("is not the 18-byte table of tern_policy_tiny_incbin") != std::string::npos,
                stale.output);
  fs::remove_all(dir);
}

TEST_CASE("runtime headers are freestanding: only <stdint.h>/<stddef.h>, no heap, exceptions or RTTI") {
  const std::set<std::string> banned_words = {"new",      "delete", "throw",  "try",    "catch",  "typeid",
                                              "dynamic_cast", "malloc", "free", "printf", "std",   "iostream",
                                              "thread_local", "virtual"};
  int files = 0;
  for (const auto& e : fs::directory_iterator(kSource + "/runtime/include/tern")) {
    if (e.path().extension() != ".hpp") continue;
    ++files;
    CAPTURE(e.path().filename().string());
    const std::string text = read_file(e.path());
    // Strip comments and string literals, keep line structure.
    std::string code;
    for (size_t i = 0; i < text.size(); ++i) {
      if (text.compare(i, 2, "//") == 0) {
        while (i < text.size() && text[i] != '\n') ++i;
        code += '\n';
      } else if (text.compare(i, 2, "/*") == 0) {
        const size_t end = text.find("*/", i + 2);
        i = end == std::string::npos ? text.size() : end + 1;
      } else if (text[i] == '"') {
        ++i;
        while (i < text.size() && text[i] != '"') i += text[i] == '\\' ? 2 : 1;
        code += "\"\"";
      } else {
        code += text[i];
      }
    }
    std::istringstream lines(text);
    std::string l;
    while (std::getline(lines, l)) {
      const std::regex inc(R"(^\s*#\s*include\s*([<"][^>"]+[>"]))");
      std::smatch m;
      if (!std::regex_search(l, m, inc)) continue;
      const std::string what = m[1].str();
      CHECK_MESSAGE((what == "<stdint.h>" || what == "<stddef.h>" || what.rfind("\"tern/", 0) == 0),
                    "includes " << what);
    }
    const std::regex word(R"([A-Za-z_][A-Za-z0-9_]*)");
    for (auto it = std::sregex_iterator(code.begin(), code.end(), word); it != std::sregex_iterator(); ++it)
      CHECK_MESSAGE(banned_words.count(it->str()) == 0, "uses '" << it->str() << "'");
  }
  CHECK(files >= 3);
}
