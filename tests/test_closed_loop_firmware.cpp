// The firmware half of the software-in-the-loop simulation, alone: the Controller
// does what lookup() says and allocates nothing; the FixedRateScheduler runs at the
// rate asked, counts late releases and over-budget steps; the host loop holds the
// torque between ticks and delays it as asked.
#include <doctest/doctest.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <new>
#include <type_traits>
#include <vector>

#include "tern/fw/controller.hpp"
#include "tern/sim/sim.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"

// ---- Every allocation of the process is counted while g_counting is set. ----
namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
void* counted_alloc(std::size_t n) {
  if (g_counting.load()) g_allocations.fetch_add(1);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
}  // namespace
void* operator new(std::size_t n) { return counted_alloc(n); }
void* operator new[](std::size_t n) { return counted_alloc(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  if (g_counting.load()) g_allocations.fetch_add(1);
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  if (g_counting.load()) g_allocations.fetch_add(1);
  return std::malloc(n ? n : 1);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

using namespace tern;

namespace {

// A compile-time policy, as a generated header would define it: 1-D bounded axis,
// nodes -1.5, -0.5, 0.5, 1.5 with actions +1, 0, 0, -1 (packed2: 01 00 00 10).
constexpr GridSpec kTinyGrid = {1u, {{-1.5f, 1.0f, 4u, AxisKind::bounded}, {}, {}, {}}};
constexpr uint8_t kTinyTable[1] = {0x01u | (0x02u << 6)};
constexpr PolicyView kTinyView = {&kTinyGrid, 2.0f, Encoding::packed2, kTinyTable, 1u};

// Static storage, built at compile time: what firmware gets.
constexpr fw::Controller kStaticController(kTinyView);

struct CountingClock {  // each call advances a 32-bit counter by `tick` units
  uint32_t* now;
  uint32_t tick;
  uint32_t operator()() const noexcept { return *now += tick; }
};

struct ZeroClock {
  uint32_t operator()() const noexcept { return 0u; }
};

}  // namespace

TEST_CASE("the controller applies lookup()'s action and counts odd inputs") {
  static_assert(std::is_trivially_destructible<fw::Controller>::value, "no destructor work in firmware");
  static_assert(sizeof(fw::Controller) <= 88, "the controller is a few words (64-bit pointers here)");
  static_assert(kStaticController.dims() == 1u, "constexpr-constructible into static storage");
  fw::Controller c(kTinyView);
  const float xs[] = {-1.6f, -1.0f, -0.4f, 0.4f, 1.2f, 9.0f, -9.0f};
  for (float x : xs) {
    const Action want = lookup(kTinyView, &x);
    CHECK(c.step(&x) == want.torque);
    CHECK(c.last_action().sign == want.sign);
  }
  CHECK(c.step(xs) == 2.0f);  // x = -1.6: node 0 (+1), clamped
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  CHECK(c.step(&nan) == 0.0f);
  CHECK(c.step(&inf) == 0.0f);
  CHECK(c.invalid_inputs() == 2u);
  CHECK(c.clamped_inputs() == 4u);  // -1.6, 9, -9, and -1.6 again
  CHECK(c.steps() == 10u);
  c.reset();
  CHECK(c.steps() == 0u);
}

TEST_CASE("the compiled controller steps exactly as the generic one, counters included") {
  constexpr fw::Controller kCompiled = fw::Controller::compiled<kTinyView>();
  static_assert(kCompiled.is_compiled() && !kStaticController.is_compiled(), "");
  fw::Controller compiled = kCompiled, generic(kTinyView);
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const float xs[] = {-1.6f, -1.0f, -0.5f, -0.4f, 0.0f, 0.4f, 1.0f, 1.2f, 9.0f, -9.0f, nan, inf, -inf, 1e38f};
  for (float x : xs) {
    CHECK(compiled.step(&x) == generic.step(&x));
    CHECK(compiled.last_action().sign == generic.last_action().sign);
    CHECK(compiled.last_action().status == generic.last_action().status);
  }
  CHECK(compiled.invalid_inputs() == 3u);
  CHECK(compiled.invalid_inputs() == generic.invalid_inputs());
  CHECK(compiled.clamped_inputs() == generic.clamped_inputs());
  CHECK(compiled.steps() == generic.steps());
}

TEST_CASE("the controller and scheduler allocate nothing") {
  // A real policy (the pendulum preset) in memory; everything allocating happens
  // before the counting window.
  const gen::ProblemSpec spec = gen::preset("pendulum");
  gen::SolveOptions opt;
  opt.threads = 1;
  const gen::SolveResult solved = gen::solve(spec, opt);
  const sim::PolicyImage image = sim::make_policy_image(spec, solved.policy);
  const PolicyView view = image.view();
  uint64_t s = 42;
  std::vector<float> states(2 * 10000);
  for (float& v : states) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    v = static_cast<float>(static_cast<double>(s >> 11) * 0x1.0p-53 * 40.0 - 20.0);
  }
  states[6] = std::numeric_limits<float>::quiet_NaN();

  g_allocations = 0;
  g_counting = true;
  float sum = 0;
  {
    fw::Controller nearest(view), vote(view, LookupMode::vote);
    uint32_t counter = 0;
    fw::FixedRateScheduler<CountingClock> sched(nearest, fw::period_ns_from_hz(50), 1000, CountingClock{&counter, 7});
    for (int i = 0; i < 10000; ++i) {
      float u = 0;
      sched.poll(static_cast<uint64_t>(i) * 20000000u, &states[2 * static_cast<size_t>(i)], &u);
      sum += u + vote.step(&states[2 * static_cast<size_t>(i)]);
    }
    CHECK(sched.stats().runs == 10000u);
  }
  g_counting = false;
  CHECK(g_allocations.load() == 0);
  CHECK(std::isfinite(sum));
  // The counter does see allocations (so the zero above means something).
  g_counting = true;
  std::vector<int>* v = new std::vector<int>(10);
  g_counting = false;
  delete v;
  CHECK(g_allocations.load() >= 1);
}

TEST_CASE("a rate's period: rounded to the nanosecond, 0 for no rate, saturated past 2^64 ns") {
  CHECK(fw::period_ns_from_hz(50.0) == 20000000u);
  CHECK(fw::period_ns_from_hz(300.0) == 3333333u);
  CHECK(fw::period_ns_from_hz(0.0) == 0u);
  CHECK(fw::period_ns_from_hz(-5.0) == 0u);
  CHECK(fw::period_ns_from_hz(std::nan("")) == 0u);
  CHECK(fw::period_ns_from_hz(std::numeric_limits<double>::infinity()) == 0u);
  // 1e9 / 5e-11 = 2e19 ns is past 2^64: converting it was undefined (UBSan's float-cast-overflow).
  CHECK(fw::period_ns_from_hz(5.0e-11) == ~uint64_t{0});
  CHECK(fw::period_ns_from_hz(6.0e-11) == 16666666666666665984u);  // 1e9 / 6e-11, under 2^64
  CHECK(fw::period_ns_from_hz(1.0e-300) == ~uint64_t{0});
  CHECK(fw::period_ns_from_hz(1.0e-9) == 1000000000000000000u);
}

TEST_CASE("the scheduler runs at the rate asked") {
  for (double hz : {5.0, 50.0, 100.0, 1000.0}) {
    CAPTURE(hz);
    fw::Controller c(kTinyView);
    const uint64_t period = fw::period_ns_from_hz(hz);
    fw::FixedRateScheduler<ZeroClock> sched(c, period, 1, ZeroClock{});
    std::vector<uint64_t> runs;
    const float x = 0.0f;
    for (uint64_t t = 0; t < 10000000000ull; t += 1000000ull) {  // 10 s of a 1 kHz time base
      float u = 0;
      if (sched.poll(t, &x, &u)) runs.push_back(t);
    }
    REQUIRE(runs.size() == static_cast<size_t>(std::llround(10.0 * hz)));
    for (size_t k = 0; k < runs.size(); ++k) CHECK(runs[k] == k * period);
    CHECK(sched.stats().runs == runs.size());
    CHECK(sched.stats().missed_deadlines() == 0u);
    CHECK(c.steps() == runs.size());
  }
  SUBCASE("a time base that does not divide the period: the first poll at or after each release") {
    fw::Controller c(kTinyView);
    fw::FixedRateScheduler<ZeroClock> sched(c, fw::period_ns_from_hz(300), 1, ZeroClock{});  // 3333333 ns
    const float x = 0.0f;
    std::vector<uint64_t> runs;
    for (uint64_t t = 0; t < 1000000000ull; t += 1000000ull) {
      float u = 0;
      if (sched.poll(t, &x, &u)) runs.push_back(t);
    }
    CHECK(runs.size() == 300u);
    for (size_t k = 0; k < runs.size(); ++k) {
      CHECK(runs[k] >= k * 3333333ull);
      CHECK(runs[k] < k * 3333333ull + 1000000ull);
    }
    CHECK(sched.stats().missed_releases == 0u);
  }
}

TEST_CASE("the scheduler counts late releases and over-budget steps") {
  fw::Controller c(kTinyView);
  const float x = 0.0f;
  float u = -1;
  SUBCASE("releases skipped by a late time base") {
    fw::FixedRateScheduler<ZeroClock> sched(c, 1000, 1, ZeroClock{});
    CHECK(sched.poll(0, &x, &u));               // t = 0: the first release
    CHECK_FALSE(sched.poll(999, &x, &u));         // not due
    CHECK(sched.poll(3500, &x, &u));              // releases at 1000, 2000 missed; 3000 served late
    CHECK(sched.stats().missed_releases == 2u);
    CHECK(sched.next_release_ns() == 4000u);
    CHECK(sched.poll(4000, &x, &u));
    CHECK(sched.stats().runs == 3u);
    CHECK(sched.stats().missed_deadlines() == 2u);
  }
  SUBCASE("execution time against the budget, with a wrapping 32-bit counter") {
    uint32_t counter = 0xFFFFFF00u;
    fw::FixedRateScheduler<CountingClock> tight(c, 1000, 999, CountingClock{&counter, 1000});
    fw::FixedRateScheduler<CountingClock> enough(c, 1000, 1000, CountingClock{&counter, 1000});
    for (uint64_t t = 0; t < 10000; t += 1000) {
      CHECK(tight.poll(t, &x, &u));
      CHECK(enough.poll(t, &x, &u));
    }
    CHECK(tight.stats().overruns == 10u);
    CHECK(enough.stats().overruns == 0u);
    CHECK(tight.stats().max_step == 1000u);
    CHECK(tight.stats().total_step == 10000u);
  }
}

TEST_CASE("the host loop holds the torque between ticks and delays it as asked") {
  const gen::ProblemSpec spec = gen::preset("pendulum");
  const gen::SolveResult solved = gen::solve(spec);
  const sim::PolicyImage image = sim::make_policy_image(spec, solved.policy);
  const sim::Simulator sim(spec);
  sim::SimSettings s = sim::default_settings(spec);
  CHECK(s.rate_hz == doctest::Approx(5.0));
  CHECK(s.duration == 10.0);
  CHECK(sim.plant_step_for(s) == doctest::Approx(1e-3));
  s.rate_hz = 300;
  CHECK(sim.plant_step_for(s) == doctest::Approx(3333333e-9 / 4));  // divides the period, <= 1 ms
  for (double hz : {5.0, 50.0}) {
    for (uint32_t delay : {0u, 1u, 3u}) {
      CAPTURE(hz);
      CAPTURE(delay);
      s.rate_hz = hz;
      s.delay_ticks = delay;
      s.duration = 4.0;
      std::vector<sim::TrajectorySample> traj;
      const sim::TrialResult r = sim.trial(image.view(), s, 5, &traj);
      const size_t per_tick = static_cast<size_t>(std::llround(1.0 / hz / 1e-3));
      REQUIRE(traj.size() == static_cast<size_t>(std::llround(4.0 / 1e-3)) + 1);
      CHECK(r.ticks == static_cast<uint32_t>(std::llround(4.0 * hz)));
      for (size_t i = 0; i + 1 < traj.size(); ++i)
        if (i % per_tick != 0) CHECK(traj[i].torque == traj[i - 1].torque);  // held between ticks
      for (size_t i = 0; i < delay * per_tick; ++i) CHECK(traj[i].torque == 0.0f);  // nothing arrived yet
      // The command applied at tick k is the controller's action on tick k - delay's reading.
      std::vector<float> commands;
      for (size_t k = 0; k * per_tick < traj.size() - 1; ++k) {
        fw::Controller c(image.view());
        commands.push_back(c.step(traj[k * per_tick].measured));
      }
      for (size_t k = delay; k < commands.size(); ++k) CHECK(traj[k * per_tick].torque == commands[k - delay]);
    }
  }
}
