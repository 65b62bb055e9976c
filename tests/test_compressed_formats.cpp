// The compressed table formats (base3, blocks, blocks-flat, runs; tern/formats.hpp and
// generator/src/encode_*.cpp):
//   - exhaustive: for solved policies (the pendulum preset, a coarse 4-D grid) and for
//     synthetic admissible sets on grids of 1 to 4 axes, every node of both halves,
//     looked up through the runtime (nearest and vote at node states), gives an action
//     of the node's admissible set, and the mirrored node the negated action;
//   - lossless: packed2 and base3 always, and every format with --lossless masks,
//     decode to exactly the packed2 table;
//   - bounded lookup: a blocks lookup reads at most `levels` (<= 16) entries, whatever
//     the table holds;
//   - runs: the fewest runs per row that the admissible sets allow (a greedy count,
//     which is optimal, checks it), and among those the most nodes on the policy;
//   - corrupt or short tables: check_view refuses them (bad_table), and lookup over
//     them stays in bounds and answers (Status::reserved_code or a plain action);
//   - generated headers in each format compile under firmware flags, their
//     static_asserts hold, and they look up the same actions at compile time.
#include <doctest/doctest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "tern/checksum.hpp"
#include "tern/formats.hpp"
#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/artifact.hpp"
#include "tern/gen/compile.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"
#include "tern/policy.hpp"

using namespace tern;
using namespace tern::gen;

namespace {

struct Case {
  std::string name;
  ProblemSpec spec;
  GridSpec grid{};
  std::vector<int8_t> policy;
  std::vector<uint8_t> admissible;
};

Case solved(const ProblemSpec& s) {
  Case c;
  c.name = s.name;
  c.spec = s;
  c.grid = grid_of(s);
  const SolveResult r = solve(s);
  REQUIRE(r.converged);
  c.policy = r.policy;
  c.admissible = r.admissible;
  REQUIRE(c.admissible.size() == c.policy.size());
  return c;
}

const Case& pendulum() {
  static const Case c = solved(preset("pendulum"));
  return c;
}

const Case& coarse_4d() {
  static const Case c = [] {
    ProblemSpec s = preset("pendulum-4d");
    s.name = "pendulum-4d-coarse";
    s.axes[0].min = 15, s.axes[0].max = 165, s.axes[0].step = 30;  // mirror: 6 nodes
    s.axes[1].min = 15, s.axes[1].max = 345, s.axes[1].step = 30;  // periodic: 12 nodes
    for (int d = 2; d < 4; ++d) s.axes[d].min = -330, s.axes[d].max = 330, s.axes[d].step = 60;  // 12 nodes
    validate(s);
    return solved(s);
  }();
  return c;
}

uint8_t bit_of(int a) { return a > 0 ? kAdmitPos : (a < 0 ? kAdmitNeg : kAdmitZero); }

// Node i's state, and its mirror image M x = -x (angles wrap in lookup).
void node_states(const GridSpec& g, uint32_t i, float* x, float* mx) {
  node_state(g, i, x);
  for (uint32_t d = 0; d < kMaxAxes; ++d) mx[d] = d < g.dims ? -x[d] : 0.0f;
}

// Every node of both halves through lookup(): admissible, mirrored negated, status ok.
void check_every_node(const GridSpec& g, const PolicyView& v, const std::vector<uint8_t>& masks,
                      const std::vector<int8_t>* exact, const std::string& what) {
  REQUIRE(check_view(v) == Status::ok);
  size_t not_admissible = 0, not_mirrored = 0, not_exact = 0, bad_status = 0;
  const bool has_mirror = mirror_axis(g) >= 0;
  for (uint32_t i = 0; i < grid_size(g); ++i) {
    float x[kMaxAxes], mx[kMaxAxes];
    node_states(g, i, x, mx);
    for (LookupMode mode : {LookupMode::nearest, LookupMode::vote}) {
      const Action a = lookup(v, x, mode);
      if (a.status != Status::ok) ++bad_status;
      if ((bit_of(a.sign) & masks[i]) == 0) ++not_admissible;
      if (exact && a.sign != (*exact)[i]) ++not_exact;
      if (has_mirror) {
        const Action b = lookup(v, mx, mode);
        if (b.sign != -a.sign || b.status != Status::ok) ++not_mirrored;
      }
    }
  }
  INFO(what);
  CHECK(bad_status == 0);
  CHECK(not_admissible == 0);
  CHECK(not_mirrored == 0);
  CHECK(not_exact == 0);
}

// Random admissible sets with structure (uniform regions, don't-care regions, noise)
// over a grid of the given counts (bounded axes: no mirror), and a policy inside them.
Case synthetic(const std::vector<uint32_t>& counts, uint64_t seed) {
  Case c;
  c.name = "synthetic";
  c.grid.dims = static_cast<uint32_t>(counts.size());
  for (uint32_t d = 0; d < c.grid.dims; ++d)
    c.grid.axis[d] = Axis{-1.0f, 2.0f / static_cast<float>(counts[d] > 1 ? counts[d] - 1 : 1), counts[d],
                          AxisKind::bounded};
  const uint32_t n = grid_size(c.grid);
  std::mt19937_64 rng(seed);
  c.admissible.resize(n);
  c.policy.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    uint32_t idx[kMaxAxes] = {0, 0, 0, 0};
    detail::unflatten(c.grid, i, idx);
    uint32_t sum = 0;
    for (uint32_t d = 0; d < c.grid.dims; ++d) sum += idx[d] * (d + 1);
    const uint32_t r = static_cast<uint32_t>(rng() % 100);
    uint8_t m = static_cast<uint8_t>(1u << ((sum / 3) % 3));  // diagonal bands
    if (r < 30) m = 7;                                          // don't care
    else if (r < 40) m = static_cast<uint8_t>(1 + rng() % 7);   // noise
    c.admissible[i] = m;
    int8_t p = 0;
    for (int a : {0, 1, -1})
      if (m & bit_of(a)) {
        p = static_cast<int8_t>(a);
        break;
      }
    c.policy[i] = p;
  }
  return c;
}

std::vector<TableFormat> all_formats() {
  std::vector<TableFormat> f = concrete_table_formats();
  f.push_back(TableFormat::automatic);
  return f;
}

void check_case(const Case& c) {
  const std::vector<uint8_t> free = action_masks(c.policy, c.admissible, false);
  const std::vector<uint8_t> exact_masks = action_masks(c.policy, c.admissible, true);
  for (TableFormat f : all_formats()) {
    const std::string what = c.name + " / " + table_format_name(f);
    // Admissible freedom.
    const EncodedTable t = encode_table(c.grid, c.policy, free, f);
    const PolicyView v{&c.grid, 1.0f, t.encoding, t.bytes.data(), static_cast<uint32_t>(t.bytes.size())};
    const bool lossless_format = t.format == TableFormat::packed2 || t.format == TableFormat::base3;
    check_every_node(c.grid, v, lossless_format ? exact_masks : free, lossless_format ? &c.policy : nullptr,
                     what + " (admissible)");
    if (lossless_format) CHECK(t.exact);
    // Lossless: exactly the packed2 table.
    const EncodedTable e = encode_table(c.grid, c.policy, exact_masks, f);
    const PolicyView ve{&c.grid, 1.0f, e.encoding, e.bytes.data(), static_cast<uint32_t>(e.bytes.size())};
    check_every_node(c.grid, ve, exact_masks, &c.policy, what + " (lossless)");
    CHECK(e.exact);
    CHECK(decode_table(c.grid, e.encoding, e.bytes) == decode_packed2(encode_packed2(c.policy), c.policy.size()));
    // The smallest is no bigger than any.
    if (f == TableFormat::automatic)
      for (TableFormat g : concrete_table_formats())
        CHECK(t.bytes.size() <= encode_table(c.grid, c.policy, free, g).bytes.size());
  }
}

}  // namespace

TEST_CASE("pendulum: every format decodes every node of both halves to an admissible action") {
  check_case(pendulum());
}

TEST_CASE("4-D coarse grid: every format decodes every node of both halves to an admissible action") {
  check_case(coarse_4d());
}

TEST_CASE("synthetic admissible sets on 1- to 4-axis grids, counts not powers of two") {
  const std::vector<std::vector<uint32_t>> grids = {{1}, {7}, {300}, {5, 3}, {17, 33}, {3, 9, 5}, {6, 12, 11, 13}, {2, 1, 5, 40}};
  uint64_t seed = 11;
  for (const auto& counts : grids) check_case(synthetic(counts, seed++));
}

TEST_CASE("blocks with tagged levels (bigger grids): every node admissible") {
  const Case c = synthetic({9, 18, 36, 40}, 3);
  const std::vector<uint8_t> free = action_masks(c.policy, c.admissible, false);
  const EncodedTable t = encode_table(c.grid, c.policy, free, TableFormat::blocks);
  bool tagged = false;
  size_t desc = fmt::kBlocksHeader;
  for (uint32_t l = 0; l < t.bytes[3]; ++l) {
    const fmt::detail::Level v = fmt::detail::read_level(t.bytes.data(), t.bytes.size(), desc);
    REQUIRE(v.ok);
    tagged = tagged || v.kind == fmt::kBlocksTagged;
    desc += v.desc_bytes;
  }
  MESSAGE("synthetic 9x18x36x40: blocks " << t.bytes.size() << " B (" << t.layout << ")");
  CHECK(tagged);
  const PolicyView v{&c.grid, 1.0f, t.encoding, t.bytes.data(), static_cast<uint32_t>(t.bytes.size())};
  check_every_node(c.grid, v, free, nullptr, "synthetic tagged");
}

TEST_CASE("admissible freedom pays: blocks is much smaller than packed2 on the 4-D grid") {
  const Case& c = coarse_4d();
  const std::vector<uint8_t> free = action_masks(c.policy, c.admissible, false);
  const EncodedTable b = encode_table(c.grid, c.policy, free, TableFormat::blocks);
  const EncodedTable l = encode_table(c.grid, c.policy, action_masks(c.policy, c.admissible, true), TableFormat::blocks);
  MESSAGE("4-D coarse: packed2 " << encode_packed2(c.policy).size() << " B, blocks lossless " << l.bytes.size()
                                 << " B, blocks admissible " << b.bytes.size() << " B (" << b.layout << ")");
  CHECK(b.bytes.size() <= l.bytes.size());
  CHECK(b.bytes.size() < encode_packed2(c.policy).size());
}

TEST_CASE("base3: 5 nodes per byte, digit order, reserved bytes") {
  const std::vector<int8_t> p = {0, 1, -1, 1, 0, -1, -1};
  const std::vector<uint8_t> t = encode_base3(p);
  REQUIRE(t.size() == 2);
  CHECK(t[0] == 0 + 1 * 3 + 2 * 9 + 1 * 27 + 0 * 81);
  CHECK(t[1] == 2 + 2 * 3);
  GridSpec g{1, {{-1.0f, 1.0f, 7u, AxisKind::bounded}, {}, {}, {}}};
  CHECK(decode_table(g, Encoding::base3, t) == p);
  std::vector<uint8_t> bad = t;
  bad[0] = 243;  // not a base-3 number of 5 digits
  const PolicyView v{&g, 1.0f, Encoding::base3, bad.data(), 2u};
  REQUIRE(check_view(v) == Status::ok);
  const float x[1] = {-1.0f};
  CHECK(lookup(v, x).status == Status::reserved_code);
  CHECK(lookup(v, x).sign == 0);
  const PolicyView short_view{&g, 1.0f, Encoding::base3, bad.data(), 1u};
  CHECK(check_view(short_view) == Status::bad_table);
  CHECK(lookup(short_view, x).status == Status::invalid);
}

TEST_CASE("blocks lookups are bounded: at most `levels` entries read, levels <= 16") {
  const Case& c = coarse_4d();
  BlocksShape shape;
  const std::vector<uint8_t> t =
      encode_blocks_best(c.grid, action_masks(c.policy, c.admissible, false), false, &shape);
  CHECK(t[3] == shape.levels);
  CHECK(shape.levels <= fmt::kBlocksMaxLevels);
  const std::vector<uint8_t> depth = blocks_path_lengths(c.grid, t);
  for (uint8_t d : depth) CHECK(d <= shape.levels);
  // A table whose every inner entry points to record 0 of the next level, for 16
  // levels of one bit each: every lookup walks all 16 and ends on a leaf.
  GridSpec g{1, {{0.0f, 1.0f, 1u << 15, AxisKind::bounded}, {}, {}, {}}};
  std::vector<uint8_t> deep(fmt::kBlocksHeader + fmt::kBlocksLevelBytes * 16, 0);
  deep[0] = fmt::kBlocksMagic0, deep[1] = fmt::kBlocksMagic1, deep[2] = fmt::kBlocksVersion, deep[3] = 16, deep[4] = 1;
  deep[6] = 15;                          // 15 bits on axis 0
  deep[8] = fmt::kBlocksLevelBytes * 16;  // descriptor bytes
  for (uint32_t l = 0; l < 16; ++l) {
    uint8_t* d = &deep[fmt::kBlocksHeader + fmt::kBlocksLevelBytes * l];
    d[0] = l == 0 ? 0 : 1;  // level 0: 1 entry (no bit), then one bit per level
    d[2] = 2;               // 2-bit plain entries everywhere
    d[3] = fmt::kBlocksPlain;
    d[4] = 1;               // one record per level
  }
  // Level arrays: level 0 one 2-bit entry = 3 (record 0), levels 1..14 two entries = 3, leaf two codes 1, 2.
  deep.push_back(0x03);
  for (uint32_t l = 1; l < 15; ++l) deep.push_back(0x0F);
  deep.push_back(0x09);  // codes 1 (+1) and 2 (-1)
  const PolicyView v{&g, 1.0f, Encoding::blocks, deep.data(), static_cast<uint32_t>(deep.size())};
  REQUIRE(check_view(v) == Status::ok);
  CHECK(encoded_table_bytes(v) == deep.size());
  const std::vector<uint8_t> dp = blocks_path_lengths(g, deep);
  for (uint8_t d : dp) CHECK(d == 16);
  const std::vector<int8_t> back = decode_table(g, Encoding::blocks, deep);
  CHECK(back[0] == 1);
  CHECK(back[1] == -1);
  CHECK(back[32767] == -1);
}

namespace {
// A header byte set to a value that check_view must refuse.
struct Edit {
  size_t at;
  uint8_t value;
  const char* what;
};

// A valid table of encoding e for c's grid, damaged: every truncation and every edit is
// refused by check_view, and every lookup over them, and over 200 tables with random bit
// flips (which check_view may accept: entry bits are not checked), stays in bounds (ASan
// builds check it) and answers -1, 0 or +1 with a defined status.
void damaged_tables_stay_defined(const Case& c, Encoding e, const std::vector<uint8_t>& good,
                                 const std::vector<Edit>& edits, uint64_t seed) {
  auto view = [&](const std::vector<uint8_t>& b, size_t n) {
    return PolicyView{&c.grid, 1.0f, e, b.data(), static_cast<uint32_t>(n)};
  };
  REQUIRE(check_view(view(good, good.size())) == Status::ok);
  CHECK(encoded_table_bytes(view(good, good.size())) == good.size());
  auto every_lookup_defined = [&](const PolicyView& v, uint32_t from, uint32_t stride) {
    for (uint32_t i = from; i < grid_size(c.grid); i += stride) {
      float x[kMaxAxes], mx[kMaxAxes];
      node_states(c.grid, i, x, mx);
      for (LookupMode mode : {LookupMode::nearest, LookupMode::vote}) {
        const Action a = lookup(v, x, mode);
        CHECK((a.sign >= -1 && a.sign <= 1));
        CHECK((a.status == Status::invalid || a.status == Status::reserved_code || a.status == Status::ok));
      }
    }
  };
  for (size_t n = 0; n < good.size(); ++n) {
    std::vector<uint8_t> cut(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(n));
    if (cut.empty()) cut.push_back(0);  // a non-null pointer
    const PolicyView v = view(cut, n);
    CHECK(check_view(v) == Status::bad_table);
    every_lookup_defined(v, static_cast<uint32_t>(n % 37), 37);
  }
  for (const Edit& ed : edits) {
    std::vector<uint8_t> b = good;
    b[ed.at] = ed.value;
    INFO(ed.what);
    CHECK(check_view(view(b, b.size())) == Status::bad_table);
  }
  std::mt19937_64 rng(seed);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<uint8_t> b = good;
    for (int k = 0; k < 4; ++k) b[rng() % b.size()] ^= static_cast<uint8_t>(1u << (rng() % 8));
    every_lookup_defined(view(b, b.size()), static_cast<uint32_t>(trial), 97);
  }
}
}  // namespace

TEST_CASE("corrupt and short blocks tables: check_view refuses them, lookup stays in bounds") {
  const Case& c = coarse_4d();
  const EncodedTable t =
      encode_table(c.grid, c.policy, action_masks(c.policy, c.admissible, false), TableFormat::blocks);
  REQUIRE(t.encoding == Encoding::blocks);
  damaged_tables_stay_defined(c, Encoding::blocks, t.bytes,
                              {{0, 0x00, "magic"},       {1, 0x41, "magic"},        {2, 1, "version"},
                               {3, 0, "no levels"},      {3, 17, "17 levels"},     {4, 3, "dims"},
                               {5, 1, "flags"},          {6, 0, "axis bits"},      {8, 0xFF, "descriptor bytes"},
                               {10 + 2, 1, "root width 1"}, {10 + 2, 33, "root width 33"}, {10 + 3, 2, "level kind 2"},
                               {10 + 4, 2, "two roots"}, {10 + 4, 0, "no root"}},
                              5);
}

namespace {
// The fewest runs of one admissible action per row along the last axis: a run grows
// while the intersection of its nodes' sets is not empty (greedy, which is optimal).
uint64_t fewest_runs(const GridSpec& g, const std::vector<uint8_t>& masks) {
  const uint32_t last = g.axis[g.dims - 1].count;
  uint64_t runs = 0;
  for (size_t r = 0; r < masks.size() / last; ++r) {
    uint8_t common = 0;
    for (uint32_t j = 0; j < last; ++j) {
      const uint8_t m = masks[r * last + j];
      common = j > 0 && (common & m) != 0 ? static_cast<uint8_t>(common & m) : (++runs, m);
    }
  }
  return runs;
}

uint64_t runs_of(const GridSpec& g, const std::vector<int8_t>& actions) {
  const uint32_t last = g.axis[g.dims - 1].count;
  uint64_t runs = 0;
  for (size_t i = 0; i < actions.size(); ++i) runs += i % last == 0 || actions[i] != actions[i - 1];
  return runs;
}
}  // namespace

TEST_CASE("runs: the fewest runs the admissible sets allow, the most nodes on the policy, the size it says") {
  std::vector<Case> cases = {pendulum(), coarse_4d()};
  for (uint64_t seed = 1; seed <= 4; ++seed) cases.push_back(synthetic({9, 7, 30}, seed));
  for (const Case& c : cases) {
    const std::vector<uint8_t> free = action_masks(c.policy, c.admissible, false);
    const EncodedTable t = encode_table(c.grid, c.policy, free, TableFormat::runs);
    const std::vector<int8_t> back = decode_table(c.grid, Encoding::runs, t.bytes);
    const uint64_t runs = runs_of(c.grid, back), rows = grid_size(c.grid) / c.grid.axis[c.grid.dims - 1].count;
    INFO(c.name);
    CHECK(runs == fewest_runs(c.grid, free));
    // Header, rows + 1 index records, then L + 1 bits a run after a row's first: nothing else.
    const uint32_t L = fmt::runs_position_bits(c.grid.axis[c.grid.dims - 1].count), B = t.bytes[3];
    CHECK(t.bytes.size() == fmt::runs_entries_at(rows, B) + ((runs - rows) * (L + 1u) + 7u) / 8u);
    CHECK(((runs - rows) >> B) == 0u);
    CHECK(B == fmt::runs_entry_bits(t.bytes.size(), L + 1u));  // what a compiled lookup derives from the size
    // The most nodes on the policy among tables of that many runs, checked where it
    // shows node by node: no node off its own (admissible) action could take it without
    // adding a run.
    size_t own = 0;
    for (size_t i = 0; i < back.size(); ++i) own += back[i] == c.policy[i];
    for (size_t i = 0; i < back.size(); ++i) {
      if (back[i] == c.policy[i] || (free[i] & bit_of(c.policy[i])) == 0) continue;
      std::vector<int8_t> moved = back;
      moved[i] = c.policy[i];
      CHECK(runs_of(c.grid, moved) > runs);
    }
    MESSAGE(c.name << ": runs " << t.bytes.size() << " B, " << runs << " runs over " << rows << " rows, "
                   << own << " of " << back.size() << " nodes on the policy's action");
  }
  // The pendulum's lossless table: its own runs, and smaller than packed2.
  const Case& p = pendulum();
  const EncodedTable e = encode_table(p.grid, p.policy, action_masks(p.policy, p.admissible, true), TableFormat::runs);
  CHECK(e.exact);
  CHECK(e.bytes.size() < encode_packed2(p.policy).size());
}

TEST_CASE("corrupt and short runs tables: check_view refuses them, lookup stays in bounds") {
  const Case& c = coarse_4d();
  const EncodedTable t = encode_table(c.grid, c.policy, action_masks(c.policy, c.admissible, false), TableFormat::runs);
  REQUIRE(t.encoding == Encoding::runs);
  // Random damage includes index records that decrease or point past the end.
  damaged_tables_stay_defined(c, Encoding::runs, t.bytes,
                              {{0, 'B', "magic"}, {1, 2, "version"}, {2, 0, "position bits 0"}, {2, 5, "position bits"},
                               {3, 0, "entry bits 0"}, {3, 31, "entry bits 31"}, {4, 0xFF, "first entry not 0"}},
                              9);
}

#ifdef TERN_CXX
namespace {
std::string quote(const std::string& s) { return "'" + s + "'"; }

// A solved case as the artifact `tern solve` would write (values not needed here).
Artifact artifact_of(const Case& c) {
  Artifact a;
  a.generator_version = TERN_VERSION;
  a.spec = c.spec;
  a.spec_toml = to_toml(a.spec);
  a.spec_hash = spec_hash(a.spec);
  a.policy = c.policy;
  a.admissible = c.admissible;
  a.values.assign(c.policy.size(), 0.0f);
  return a;
}
}  // namespace

TEST_CASE("generated headers of every format compile under firmware flags, static_asserts and lookups hold") {
  const Case& c = coarse_4d();
  const Artifact a = artifact_of(c);
  const std::string dir = std::string(TERN_BINARY_DIR) + "/tests/compressed_headers";
  std::system(("mkdir -p " + quote(dir)).c_str());
  for (TableFormat f : {TableFormat::base3, TableFormat::blocks, TableFormat::blocks_flat, TableFormat::runs}) {
    for (TableStorage form : {TableStorage::array, TableStorage::string}) {
      CompileOptions o;
      o.name = std::string("c4_") +
               (f == TableFormat::base3    ? "base3"
                : f == TableFormat::blocks ? "blocks"
                : f == TableFormat::runs   ? "runs"
                                           : "flat") +
               (form == TableStorage::array ? "_a" : "_s");
      o.format = f;
      o.table_storage = form;
      const CompiledPolicy p = compile_policy(a, o);
      CHECK(p.format == f);
      const std::string header = dir + "/" + o.name + ".hpp";
      write_file_atomic(header, p.header.data(), p.header.size());
      // The TU checks, at compile time, every node of both halves against the
      // admissible sets baked in below, and that the mirrored node is negated.
      std::string tu = "#include \"tern/tern.hpp\"\n#include \"" + o.name + ".hpp\"\n";
      tu += "namespace {\nconstexpr unsigned char kMasks[] = {";
      const std::vector<uint8_t> masks = p.exact ? action_masks(c.policy, c.admissible, true)
                                                 : action_masks(c.policy, c.admissible, false);
      for (size_t i = 0; i < masks.size(); ++i) tu += std::to_string(masks[i]) + (i + 1 < masks.size() ? "," : "");
      tu += "};\n";
      tu += "constexpr bool every_node_admissible(const tern::PolicyView& v) {\n"
            "  const tern::GridSpec& g = *v.grid;\n"
            "  for (uint32_t i = 0; i < tern::grid_size(g); ++i) {\n"
            "    float x[4] = {0, 0, 0, 0}, mx[4] = {0, 0, 0, 0};\n"
            "    uint32_t rest = i;\n"
            "    for (uint32_t k = 0; k < g.dims; ++k) {\n"
            "      const uint32_t d = g.dims - 1u - k;\n"
            "      x[d] = g.axis[d].min + g.axis[d].step * static_cast<float>(rest % g.axis[d].count);\n"
            "      mx[d] = -x[d];\n"
            "      rest /= g.axis[d].count;\n"
            "    }\n"
            "    const tern::Action a = tern::lookup(v, x), b = tern::lookup(v, mx);\n"
            "    const unsigned bit = a.sign > 0 ? 4u : (a.sign < 0 ? 1u : 2u);\n"
            "    if (a.status != tern::Status::ok || (kMasks[i] & bit) == 0u || b.sign != -a.sign) return false;\n"
            "  }\n"
            "  return true;\n"
            "}\n"
            "static_assert(every_node_admissible(tern_policy_" + o.name + "::kView), \"a node decodes outside its admissible set\");\n"
            "}  // namespace\n"
            "extern \"C\" int use_" + o.name + "(const float* x) { return tern::lookup(tern_policy_" + o.name + "::kView, x).sign; }\n";
      const std::string src = dir + "/" + o.name + ".cpp";
      write_file_atomic(src, tu.data(), tu.size());
      const std::string cmd = std::string(TERN_CXX) + " -std=c++17 -fsyntax-only -ffreestanding " TERN_FIRMWARE_FLAGS " -fconstexpr-ops-limit=1000000000 " +
                              "-I" + quote(std::string(TERN_SOURCE_DIR) + "/runtime/include") + " -I" + quote(dir) + " " +
                              quote(src) + " > " + quote(src + ".log") + " 2>&1";
      INFO(o.name << ": " << cmd);
      CHECK(std::system(cmd.c_str()) == 0);
    }
  }
}

// The compiled lookup's blocks walk (fmt::blocks_code_planned over a constant
// BlocksPlan, what a generated header's kBlocksPlan feeds) against the generic walk:
// the same code for every coordinate the table addresses (padding included), on the
// table itself and on copies whose entries are damaged (the descriptors, and so the
// plan, unchanged), in a program built with the firmware warnings at -O2 and run.
TEST_CASE("the planned blocks walk gives the generic walk's code everywhere, also over damaged entries") {
  struct Named {
    std::string name;
    const Case* c;
  };
  const Case tagged = synthetic({9, 18, 36, 40}, 3), mixed = synthetic({6, 12, 11, 13}, 8), line = synthetic({300}, 4);
  const std::vector<Named> cases = {{"pendulum", &pendulum()}, {"coarse4d", &coarse_4d()}, {"tagged", &tagged},
                                    {"mixed", &mixed}, {"line", &line}};
  const std::string dir = std::string(TERN_BINARY_DIR) + "/tests/planned_walk";
  std::system(("mkdir -p " + quote(dir)).c_str());
  bool wide_tags = false;  // a tagged level of 16 entries: 32 tag bits, the 64-bit window
  for (const Named& n : cases) {
    const Case& c = *n.c;
    for (bool flat : {false, true}) {
      const EncodedTable t = encode_table(c.grid, c.policy, action_masks(c.policy, c.admissible, false),
                                          flat ? TableFormat::blocks_flat : TableFormat::blocks);
      const AxisCounts count = axis_counts(c.grid);
      const fmt::BlocksPlan plan = fmt::blocks_plan(t.bytes.data(), t.bytes.size(), c.grid.dims, count.n);
      REQUIRE(plan.levels == t.bytes[3]);
      for (uint32_t l = 0; l < plan.levels; ++l)
        wide_tags = wide_tags || (plan.level[l].kind == fmt::kBlocksTagged &&
                                  fmt::detail::fanout_bits_of(plan.level[l].shifts) == 4u);
      const std::string name = n.name + (flat ? "_flat" : "");
      std::string tu = "#include <stdio.h>\n#include \"tern/formats.hpp\"\nnamespace {\nconstexpr uint8_t kTable[] = {";
      for (size_t i = 0; i < t.bytes.size(); ++i) tu += std::to_string(t.bytes[i]) + (i + 1 < t.bytes.size() ? "," : "");
      tu += "};\nconstexpr uint32_t kDims = " + std::to_string(c.grid.dims) + "u;\nconstexpr uint32_t kCount[4] = {";
      for (uint32_t d = 0; d < kMaxAxes; ++d) tu += std::to_string(count.n[d]) + "u" + (d < 3 ? "," : "");
      tu += R"(};
constexpr tern::fmt::BlocksPlan kPlan = tern::fmt::blocks_plan(kTable, sizeof kTable, kDims, kCount);
static_assert(kPlan.levels > 0u && tern::fmt::detail::plan_walkable(kPlan, sizeof kTable), "the table's plan is not walkable");
uint8_t g_table[sizeof kTable];
}  // namespace
int main() {
  const uint32_t bits = kPlan.axis_bits;
  const uint32_t span[4] = {1u << (bits & 15u), 1u << ((bits >> 4) & 15u), 1u << ((bits >> 8) & 15u),
                            1u << ((bits >> 12) & 15u)};
  const uint32_t data = 10u + (static_cast<uint32_t>(kTable[8]) | (static_cast<uint32_t>(kTable[9]) << 8));
  unsigned long long checked = 0, differ = 0, bad = 0;
  uint64_t x = 12345u;
  for (int pass = 0; pass < 4; ++pass) {
    for (uint32_t i = 0; i < sizeof kTable; ++i) {
      g_table[i] = kTable[i];
      x = x * 6364136223846793005ull + 1442695040888963407ull;
      const uint32_t r = static_cast<uint32_t>(x >> 33);
      // pass 0 the table itself; 1 a few damaged entries; 2 many; 3 every entry byte random
      if (i >= data && ((pass == 1 && r % 61u == 0u) || (pass == 2 && r % 5u == 0u) || pass == 3))
        g_table[i] = static_cast<uint8_t>(r >> 7);
    }
    uint32_t idx[4] = {0u, 0u, 0u, 0u};
    for (idx[0] = 0; idx[0] < span[0]; ++idx[0])
      for (idx[1] = 0; idx[1] < span[1]; ++idx[1])
        for (idx[2] = 0; idx[2] < span[2]; ++idx[2])
          for (idx[3] = 0; idx[3] < span[3]; ++idx[3]) {
            const uint32_t a = tern::fmt::blocks_code_planned<kPlan, sizeof kTable>(g_table, idx);
            const uint32_t b = tern::fmt::blocks_code(g_table, sizeof kTable, idx);
            ++checked;
            if (a != b) ++differ;
            if (b == 3u) ++bad;
          }
  }
  printf("checked %llu, differ %llu, corrupt codes %llu\n", checked, differ, bad);
  return differ == 0u && checked > 0u ? 0 : 1;
}
)";
      const std::string src = dir + "/" + name + ".cpp", exe = dir + "/" + name;
      write_file_atomic(src, tu.data(), tu.size());
      const std::string cmd = std::string(TERN_CXX) + " -std=c++17 -O2 " TERN_FIRMWARE_FLAGS " -I" +
                              quote(std::string(TERN_SOURCE_DIR) + "/runtime/include") + " " + quote(src) + " -o " +
                              quote(exe) + " > " + quote(src + ".log") + " 2>&1 && " + quote(exe) + " >> " +
                              quote(src + ".log") + " 2>&1";
      INFO(name << " (" << t.layout << "): " << cmd);
      CHECK(std::system(cmd.c_str()) == 0);
    }
  }
  CHECK(wide_tags);
}

TEST_CASE("--embedded-results: the header states the M4F worst case of its own table's records only") {
  const Case& c = coarse_4d();
  const Artifact a = artifact_of(c);
  CompileOptions o;
  o.name = "measured";
  o.format = TableFormat::blocks;
  const CompiledPolicy plain = compile_policy(a, o);
  CHECK(plain.header.find("Worst case on the Cortex-M4F") == std::string::npos);
  const uint32_t fnv = fnv1a32(plain.table.data(), plain.table.size());
  const uint64_t n = plain.table.size();
  o.measured = {{"lookup", "cortex-m4f", "compiled", n, fnv, 256, 300},
                {"lookup_edges", "cortex-m4f", "compiled", n, fnv, 256, 320},
                {"lookup_edges", "cortex-m4f", "fixed", n, fnv, 256, 310},
                {"lookup_edges", "cortex-m4f", "compiled_vote", n, fnv, 256, 5000},  // not the nearest lookup
                {"lookup", "cortex-m4f", "compiled", n, fnv + 1u, 256, 999},         // another table
                {"lookup", "cortex-m4f", "compiled", n + 1u, fnv, 256, 998},         // another size
                {"lookup", "cortex-m0plus", "compiled", n, fnv, 256, 900}};         // another core
  const CompiledPolicy m = compile_policy(a, o);
  CHECK(m.table == plain.table);
  CHECK(m.header.find("inline constexpr uint32_t kWorstInstructionsM4F = 320u;") != std::string::npos);
  CHECK(m.header.find("at most 320 instructions over 512 states (lookup, lookup_edges)") != std::string::npos);
  CHECK(m.header.find("The fixed-point lookup (tern/fixed.hpp): at most 310 instructions.") != std::string::npos);
  o.measured = {{"lookup", "cortex-m4f", "compiled", n, fnv + 1u, 256, 300}};
  CHECK_THROWS_WITH_AS(compile_policy(a, o), doctest::Contains("no Cortex-M4F measurement"), CompileError);
}

TEST_CASE("check_view holds a view's blocks plan to its table") {
  const Case& c = coarse_4d();
  const EncodedTable t =
      encode_table(c.grid, c.policy, action_masks(c.policy, c.admissible, false), TableFormat::blocks);
  const AxisCounts count = axis_counts(c.grid);
  const fmt::BlocksPlan plan = fmt::blocks_plan(t.bytes.data(), t.bytes.size(), c.grid.dims, count.n);
  REQUIRE(plan.levels >= 2u);
  PolicyView v{&c.grid, 1.0f, Encoding::blocks, t.bytes.data(), static_cast<uint32_t>(t.bytes.size()), &plan};
  CHECK(check_view(v) == Status::ok);
  auto refused = [&](fmt::BlocksPlan p) {
    PolicyView w = v;
    w.blocks = &p;
    return check_view(w) == Status::bad_table;
  };
  fmt::BlocksPlan p = plan;
  p.levels -= 1u;
  CHECK(refused(p));
  p = plan;
  p.level[1].base += 1u;
  CHECK(refused(p));
  p = plan;
  p.level[0].width += 1u;
  CHECK(refused(p));
  p = plan;
  p.axis_bits ^= 1u;
  CHECK(refused(p));
  // A plan on a table of another encoding.
  const std::vector<uint8_t> packed = encode_packed2(c.policy);
  const PolicyView q{&c.grid, 1.0f, Encoding::packed2, packed.data(), static_cast<uint32_t>(packed.size()), &plan};
  CHECK(check_view(q) == Status::bad_table);
  // A table that is not valid has no plan.
  std::vector<uint8_t> broken = t.bytes;
  broken[0] = 0;
  CHECK(fmt::blocks_plan(broken.data(), broken.size(), c.grid.dims, count.n).levels == 0u);
}
#endif
