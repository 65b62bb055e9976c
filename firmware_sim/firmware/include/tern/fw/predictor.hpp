// tern firmware: compensation of a known actuation delay.
//
// With a delay D between a command and the torque it produces, a controller that
// looks the action up at the measured state acts on a state that is D old by the time
// the torque arrives: at the policy's own rate one hold of delay costs the acrobot two
// thirds of its swing-ups. The fix is to look the action up at the state the plant
// will be in when the command lands: the measured state carried forward over D with
// the plant model, under the torques already committed (the one acting now, then each
// command in flight from the moment it lands).
//
// This class keeps that timeline (a few words, no heap) and cuts the horizon into
// steps of constant torque; the integration itself is the caller's `step(x, u, h)`
// (the firmware's plant model, e.g. tern::plants::rk4 over the model's deriv(); the
// host simulator's RK4 over its plant), so the predictor links no model of its own.
//
//   static tern::fw::DelayPredictor<> predictor(/*delay_ns=*/20000000, /*max_step_ns=*/5000000);
//   ...
//   float x[4]; read_encoders(x);
//   predictor.predict(now_ns, x, [](float* s, float u, float h) { my_model_rk4(s, u, h); });
//   scheduler.poll(now_ns, x, &u);
//   predictor.issued(now_ns, u);
//
// Freestanding C++17 like the rest of tern/fw: <stdint.h> only.
#pragma once

#include <stdint.h>

namespace tern::fw {

// Capacity: commands in flight at once; the delay must be shorter than Capacity
// control periods (older commands have landed and are dropped).
template <uint32_t Capacity = 16>
class DelayPredictor {
  static_assert(Capacity >= 1, "DelayPredictor needs room for one command in flight");

 public:
  // delay_ns: the actuation delay predicted over; max_step_ns: the longest integration
  // step (0 is taken as 1 ns).
  constexpr DelayPredictor(uint64_t delay_ns, uint64_t max_step_ns) noexcept
      : delay_(delay_ns), max_step_(max_step_ns == 0 ? 1 : max_step_ns) {}

  uint64_t delay_ns() const noexcept { return delay_; }

  // The controller issued `command` at now_ns: it reaches the actuator at now_ns + delay.
  void issued(uint64_t now_ns, float command) noexcept {
    land(now_ns);
    if (count_ == Capacity) {  // a delay of Capacity periods or more: the oldest is taken as landed
      acting_ = at(0).command;
      drop_front();
    }
    Entry& e = slots_[(first_ + count_) % Capacity];
    e.apply_ns = now_ns + delay_;
    e.command = command;
    ++count_;
  }

  // Carries x, measured at now_ns, to now_ns + delay: the torque acting now until each
  // command in flight lands, integrated by step(x, torque, h_seconds) in steps of at
  // most max_step. T is the caller's scalar (float on a Cortex-M4F, double on a host).
  template <class T, class Step>
  void predict(uint64_t now_ns, T* x, Step&& step) const noexcept {
    advance(now_ns, now_ns + delay_, max_step_, x, step);
  }

  // Carries x, measured at from_ns, to to_ns under the torques the controller knows
  // acted or will act then (from_ns no earlier than the last issued(): the torque acting
  // then until each command in flight lands), in steps of at most max_step_ns (0: 1 ns).
  // With from_ns the last tick and to_ns this one, it replays the tick just past: what
  // each model of a bank (ModelSelector) predicts this tick's reading with, under any delay.
  template <class T, class Step>
  void advance(uint64_t from_ns, uint64_t to_ns, uint64_t max_step_ns, T* x, Step&& step) const noexcept {
    const uint64_t max_step = max_step_ns == 0 ? 1 : max_step_ns;
    float torque = acting_;
    uint32_t next = 0;
    for (uint64_t t = from_ns; t < to_ns;) {
      while (next < count_ && at(next).apply_ns <= t) torque = at(next++).command;
      const uint64_t until = next < count_ && at(next).apply_ns < to_ns ? at(next).apply_ns : to_ns;
      const uint64_t span = until - t;
      const uint64_t n = (span + max_step - 1) / max_step;
      const T h = static_cast<T>(static_cast<T>(span) * static_cast<T>(1e-9) / static_cast<T>(n));
      for (uint64_t i = 0; i < n; ++i) step(x, static_cast<T>(torque), h);
      t = until;
    }
  }

 private:
  struct Entry {
    uint64_t apply_ns = 0;
    float command = 0.0f;
  };
  const Entry& at(uint32_t i) const noexcept { return slots_[(first_ + i) % Capacity]; }
  void drop_front() noexcept {
    first_ = (first_ + 1) % Capacity;
    --count_;
  }
  // Commands whose time has come are acting (the latest of them) and leave the queue.
  void land(uint64_t now_ns) noexcept {
    while (count_ > 0 && at(0).apply_ns <= now_ns) {
      acting_ = at(0).command;
      drop_front();
    }
  }

  uint64_t delay_, max_step_;
  Entry slots_[Capacity] = {};
  uint32_t first_ = 0, count_ = 0;
  float acting_ = 0.0f;  // the torque acting now, as far as the controller knows
};

}  // namespace tern::fw
