// tern firmware: a bank of policies, one per model of the plant, and the choice among them.
//
// A policy planned for one model loses trials on a plant whose masses and lengths are
// 20% off (the acrobot's second link 25% short: a third of its trials at 50 Hz), while
// a policy solved for that plant succeeds. So a controller that does not know its
// plant well carries several policies, each solved for another model, and at every
// control tick uses the one whose model best predicted the motion of the last tick:
// multiple-model selection. Each model predicts the state measured now from the one
// measured a tick ago under the torque applied in between (the caller integrates:
// the firmware's plant model with that model's parameters, as for DelayPredictor; under
// an actuation delay, DelayPredictor::advance(last tick, now, ...) replays the commands
// that landed in between);
// the selector keeps each model's squared prediction error, faded by `decay` per tick,
// and picks the smallest (model 0, the nominal one, on ties and before any error).
//
//   static tern::fw::ModelSelector<27> bank(27, /*decay=*/0.9934f, /*hysteresis=*/0.2f);  // 50 Hz, 3 s
//   float errors[27];  // model i's squared error of the last tick, in grid cells
//   ...
//   const uint32_t i = bank.update(errors);
//   controller.use_policy(kPolicies[i]);
//
// Freestanding C++17 like the rest of tern/fw: <stdint.h> only, no heap.
#pragma once

#include <stdint.h>

namespace tern::fw {

template <uint32_t Capacity = 32>
class ModelSelector {
  static_assert(Capacity >= 1, "ModelSelector needs room for one model");

 public:
  // models: how many of the Capacity slots are used (clamped to 1..Capacity); decay:
  // the weight the past keeps per tick, in [0, 1] (exp(-period / memory); outside or
  // NaN it is taken as 0: only the last tick counts).
  // hysteresis: the policy in use changes only to a model whose score is below this
  // share of the current model's, in (0, 1] (1: always the smallest; outside or NaN: 1),
  // so that two models that predict about as well do not take turns every tick.
  constexpr ModelSelector(uint32_t models, float decay, float hysteresis = 1.0f) noexcept
      : models_(models < 1 ? 1u : models > Capacity ? Capacity : models),
        decay_(decay >= 0.0f && decay <= 1.0f ? decay : 0.0f),
        hysteresis_(hysteresis > 0.0f && hysteresis <= 1.0f ? hysteresis : 1.0f) {}

  // errors[0..models): each model's squared prediction error of the last tick. A NaN
  // or negative error counts as the largest float (that model predicted nothing usable).
  // Returns the model to use now.
  uint32_t update(const float* errors) noexcept {
    uint32_t best = 0;
    for (uint32_t i = 0; i < models_; ++i) {
      const float e = errors[i] >= 0.0f && errors[i] <= kHuge ? errors[i] : kHuge;
      const float s = decay_ * score_[i] + e;
      score_[i] = s <= kHuge ? s : kHuge;
      if (score_[i] < score_[best]) best = i;
    }
    if (best != best_ && !(score_[best] < hysteresis_ * score_[best_])) best = best_;
    best_ = best;
    ++updates_;
    return best_;
  }

  constexpr uint32_t best() const noexcept { return best_; }
  constexpr uint32_t models() const noexcept { return models_; }
  constexpr uint32_t updates() const noexcept { return updates_; }
  constexpr float score(uint32_t i) const noexcept { return i < models_ ? score_[i] : kHuge; }

  constexpr void reset() noexcept {
    for (uint32_t i = 0; i < Capacity; ++i) score_[i] = 0.0f;
    best_ = updates_ = 0;
  }

 private:
  static constexpr float kHuge = 3.0e38f;
  uint32_t models_;
  float decay_;
  float hysteresis_;
  float score_[Capacity] = {};
  uint32_t best_ = 0, updates_ = 0;
};

}  // namespace tern::fw
