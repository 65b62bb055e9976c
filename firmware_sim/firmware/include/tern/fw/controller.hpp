// tern firmware: the controller a microcontroller runs, and the fixed-rate
// scheduler that calls it.
//
// This is the "firmware" half of the software-in-the-loop simulation. It uses only
// the runtime (tern/policy.hpp) and whatever generated policy header supplies the
// PolicyView; it is freestanding C++17: <stdint.h>/<stddef.h> only, no heap, no
// exceptions, no RTTI, no iostream, no libm. Every object is a few words that live
// in static storage (or on the stack):
//
//   #include "pendulum_policy.hpp"          // written by `tern compile`
//   #include "tern/fw/controller.hpp"
//
//   static tern::fw::Controller controller =  // the compiled lookup, tern::lookup<kView>
//       tern::fw::Controller::compiled<tern_policy_pendulum::kView>();
//   static tern::fw::FixedRateScheduler<CycleClock> scheduler(controller,
//       tern::fw::period_ns_from_hz(50), /*budget=*/CYCLES_PER_US * 200, CycleClock{});
//
//   void SysTick_Handler() {                // e.g. a 1 kHz time base
//     now_ns += 1000000;
//     if (scheduler.due(now_ns)) {
//       float y[4]; read_encoders(y);       // radians, rad/s, in the grid's axis order
//       float u;
//       scheduler.poll(now_ns, y, &u);
//       set_motor_torque(u);
//     }
//   }
//
// The host simulator (tern/sim/sim.hpp, `tern sim`) runs exactly these classes.
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "tern/policy.hpp"

namespace tern::fw {

// The control step: measured state -> torque command, by a lookup in the policy.
class Controller {
 public:
  // The lookup a controller calls: the generic tern::lookup, or a compiled one that
  // ignores the view argument. Always through this pointer, never a fallback, so a
  // firmware links only the lookup it chose.
  using LookupFn = Action (*)(const PolicyView&, const float*, LookupMode) noexcept;

  // The generic lookup, tern::lookup(policy, state, mode): for a view known only at
  // run time (the host simulator loads its policy from an artifact).
  constexpr explicit Controller(const PolicyView& policy, LookupMode mode = LookupMode::nearest) noexcept
      : policy_(policy), mode_(mode), lookup_(&generic_lookup) {}

  // The compiled lookup of a generated header's view, in a mode fixed at compile time:
  // the same actions, bit for bit, in a fraction of the instructions (the view is
  // checked by the compiler, once), and only that mode's code is linked.
  template <const PolicyView& V, LookupMode Mode = LookupMode::nearest>
  static constexpr Controller compiled() noexcept {
    return Controller(V, Mode, &compiled_lookup<V, Mode>);
  }

  // One control step. `measured` points to policy.grid->dims floats (radians and
  // rad/s, in the grid's axis order; angles of any number of turns are fine).
  // Returns the torque to apply until the next step: -torque, 0 or +torque.
  // Never fails: invalid input (NaN, Inf) gives 0 and is counted.
  float step(const float* measured) noexcept {
    last_ = lookup_(policy_, measured, mode_);
    ++steps_;
    if (last_.status == Status::invalid || last_.status == Status::bad_table) ++invalid_;
    if (last_.status == Status::clamped) ++clamped_;
    if (last_.status == Status::reserved_code) ++reserved_;
    return last_.torque;
  }

  // Looks up another policy from the next step on (a bank of policies, one per plant
  // model: tern/fw/model_bank.hpp). A compiled controller keeps its own.
  constexpr void use_policy(const PolicyView& policy) noexcept {
    if (lookup_ == &generic_lookup) policy_ = policy;
  }

  // Zeroes the counters and the last action (the policy and mode stay).
  constexpr void reset() noexcept {
    last_ = Action{0, 0.0f, Status::ok};
    steps_ = invalid_ = clamped_ = reserved_ = 0u;
  }

  constexpr const PolicyView& policy() const noexcept { return policy_; }
  constexpr LookupMode mode() const noexcept { return mode_; }
  constexpr bool is_compiled() const noexcept { return lookup_ != &generic_lookup; }
  constexpr uint32_t dims() const noexcept { return policy_.grid != nullptr ? policy_.grid->dims : 0u; }
  constexpr Action last_action() const noexcept { return last_; }
  constexpr uint32_t steps() const noexcept { return steps_; }
  constexpr uint32_t invalid_inputs() const noexcept { return invalid_; }     // NaN/Inf, or an unusable view
  constexpr uint32_t clamped_inputs() const noexcept { return clamped_; }     // a velocity beyond the grid
  constexpr uint32_t reserved_codes() const noexcept { return reserved_; }    // table code 11 met

 private:
  static constexpr Action generic_lookup(const PolicyView& v, const float* s, LookupMode m) noexcept {
    return lookup(v, s, m);
  }
  template <const PolicyView& V, LookupMode Mode>
  static constexpr Action compiled_lookup(const PolicyView&, const float* s, LookupMode) noexcept {
    return lookup<V>(s, Mode);
  }
  constexpr Controller(const PolicyView& policy, LookupMode mode, LookupFn fn) noexcept
      : policy_(policy), mode_(mode), lookup_(fn) {}

  PolicyView policy_;
  LookupMode mode_;
  LookupFn lookup_;
  Action last_{0, 0.0f, Status::ok};
  uint32_t steps_ = 0, invalid_ = 0, clamped_ = 0, reserved_ = 0;
};

// The control period of a rate in Hz, rounded to the nearest nanosecond; 0 for a rate that
// is not positive (or NaN). A rate so low that the period reaches 2^64 ns (about 585 years)
// saturates, where converting the double would be undefined.
inline constexpr uint64_t period_ns_from_hz(double hz) {
  if (!(hz > 0.0)) return 0u;
  const double ns = 1.0e9 / hz + 0.5;
  return ns < 18446744073709551616.0 ? static_cast<uint64_t>(ns) : ~uint64_t{0};
}

// What the scheduler counted.
struct SchedulerStats {
  uint32_t runs = 0;             // control steps executed
  uint32_t missed_releases = 0;  // releases that passed with no step (the time base came late)
  uint32_t overruns = 0;         // steps whose execution time exceeded the budget
  uint64_t max_step = 0;         // longest step, in clock units
  uint64_t total_step = 0;       // sum of step times, in clock units
  constexpr uint32_t missed_deadlines() const { return missed_releases + overruns; }
};

// Calls a Controller at a fixed rate and counts missed deadlines.
//
// Time is given by the caller as a monotonic count of nanoseconds (the simulated
// time on the host; a timer on the target). A release happens every period_ns,
// the first at start_ns. poll() runs the controller when a release is due; a step
// is late (missed release) when a whole period went by without a poll, and an
// overrun when its execution time, measured with `Clock`, exceeds `budget`.
//
// Clock: a copyable callable returning a free-running unsigned counter (a cycle
// counter on the target, nanoseconds of a steady clock on the host); differences
// are taken modulo the counter's width, so a 32-bit counter may wrap.
template <class Clock>
class FixedRateScheduler {
 public:
  FixedRateScheduler(Controller& controller, uint64_t period_ns, uint64_t budget, Clock clock,
                     uint64_t start_ns = 0) noexcept
      : controller_(controller), clock_(clock), period_(period_ns == 0 ? 1 : period_ns), budget_(budget),
        next_(start_ns) {}

  // Whether poll(now_ns, ...) would run the controller.
  bool due(uint64_t now_ns) const noexcept { return now_ns >= next_; }

  // Runs one control step when a release is due: writes *command and returns true.
  // Otherwise leaves *command alone and returns false.
  bool poll(uint64_t now_ns, const float* measured, float* command) noexcept {
    if (now_ns < next_) return false;
    const uint64_t late = now_ns - next_;
    if (late >= period_) {  // whole periods went by unserved: those releases were missed
      const uint64_t skipped = late / period_;
      stats_.missed_releases += static_cast<uint32_t>(skipped);
      next_ += skipped * period_;
    }
    const auto t0 = clock_();
    const float u = controller_.step(measured);
    const auto t1 = clock_();
    const uint64_t took = static_cast<uint64_t>(static_cast<decltype(t0)>(t1 - t0));
    *command = u;
    ++stats_.runs;
    stats_.total_step += took;
    if (took > stats_.max_step) stats_.max_step = took;
    if (took > budget_) ++stats_.overruns;
    next_ += period_;
    return true;
  }

  uint64_t period_ns() const noexcept { return period_; }
  uint64_t budget() const noexcept { return budget_; }
  uint64_t next_release_ns() const noexcept { return next_; }
  const SchedulerStats& stats() const noexcept { return stats_; }
  Controller& controller() noexcept { return controller_; }

 private:
  Controller& controller_;
  Clock clock_;
  uint64_t period_;
  uint64_t budget_;
  uint64_t next_;
  SchedulerStats stats_{};
};

}  // namespace tern::fw
