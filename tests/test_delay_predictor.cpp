// fw::DelayPredictor: the measured state carried over a known actuation delay under
// the torque acting now and each command in flight from the moment it lands, checked
// on a double integrator (x'' = u) whose answer is exact.
#include <doctest/doctest.h>

#include <cstdint>

#include "tern/fw/predictor.hpp"

using tern::fw::DelayPredictor;

namespace {

constexpr uint64_t kMs = 1000000;

// The exact step of x'' = u over h: any error is the predictor's timeline.
void exact_step(double* s, double u, double h) {
  s[0] += s[1] * h + 0.5 * u * h * h;
  s[1] += u * h;
}

}  // namespace

TEST_CASE("no delay leaves the measured state as it is") {
  DelayPredictor<> p(0, 5 * kMs);
  p.issued(0, 3.0f);
  double s[2] = {1.5, -2.0};
  int calls = 0;
  p.predict(10 * kMs, s, [&](double* x, double u, double h) { ++calls, exact_step(x, u, h); });
  CHECK(calls == 0);
  CHECK(s[0] == 1.5);
  CHECK(s[1] == -2.0);
}

TEST_CASE("the commands in flight act from the moment they land") {
  // A 50 ms delay, commands every 20 ms. At t = 60 ms the command of 0 ms (landed at
  // 50 ms) acts; those of 20 and 40 ms land at 70 and 90 ms, inside the horizon; the
  // one of 60 ms lands at 110 ms, its end.
  DelayPredictor<> p(50 * kMs, 1 * kMs);
  p.issued(0, 1.0f);
  p.issued(20 * kMs, 2.0f);
  p.issued(40 * kMs, -3.0f);
  p.issued(60 * kMs, 4.0f);
  double s[2] = {0.0, 1.0};
  p.predict(60 * kMs, s, exact_step);
  double want[2] = {0.0, 1.0};
  exact_step(want, 1.0, 0.010);
  exact_step(want, 2.0, 0.020);
  exact_step(want, -3.0, 0.020);
  CHECK(s[0] == doctest::Approx(want[0]).epsilon(1e-12));
  CHECK(s[1] == doctest::Approx(want[1]).epsilon(1e-12));
  // A wrong timeline (every command acting at once, or none) gives another answer.
  CHECK(want[1] != doctest::Approx(1.0 + 4.0 * 0.05));
  CHECK(want[1] != doctest::Approx(1.0 + 1.0 * 0.05));
}

TEST_CASE("the horizon is cut into steps of at most max_step, exactly covering the delay") {
  DelayPredictor<> p(7 * kMs, 2 * kMs);
  double total = 0;
  int calls = 0;
  double s[2] = {0, 0};
  p.predict(0, s, [&](double*, double, double h) {
    ++calls;
    total += h;
    CHECK(h <= 0.002 + 1e-15);
  });
  CHECK(calls == 4);
  CHECK(total == doctest::Approx(0.007).epsilon(1e-12));
}

TEST_CASE("more commands in flight than the capacity: the oldest are taken as landed, nothing overflows") {
  DelayPredictor<2> p(100 * kMs, 10 * kMs);  // a delay of 5 periods with room for 2
  for (uint64_t k = 0; k < 6; ++k) p.issued(k * 20 * kMs, static_cast<float>(k));
  double s[2] = {0, 0};
  double first_torque = -1, last_torque = -1;
  p.predict(100 * kMs, s, [&](double* x, double u, double h) {
    if (first_torque < 0) first_torque = u;
    last_torque = u;
    exact_step(x, u, h);
  });
  // Kept: the commands of 80 and 100 ms (landing at 180 and 200 ms); the one of 60 ms
  // was taken as landed and acts first.
  CHECK(first_torque == 3.0);
  CHECK(last_torque == 4.0);
  CHECK(s[1] == doctest::Approx(3.0 * 0.08 + 4.0 * 0.02).epsilon(1e-12));
}

TEST_CASE("float state and time on a target: the same timeline in single precision") {
  DelayPredictor<> p(200 * kMs, 5 * kMs);
  p.issued(0, 1.0f);
  float s[2] = {0.0f, 0.0f};
  p.predict(100 * kMs, s, [](float* x, float u, float h) {
    x[0] += x[1] * h + 0.5f * u * h * h;
    x[1] += u * h;
  });
  // Torque 0 until the command lands at 200 ms, then 1 for the last 100 ms.
  CHECK(s[1] == doctest::Approx(0.1f).epsilon(1e-5));
  CHECK(s[0] == doctest::Approx(0.005f).epsilon(1e-4));
}
