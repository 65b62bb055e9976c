// The vectorised hold integrator shared by every plant (see plant.hpp).
//
// A model type M provides:
//   static constexpr int kDims;                  // state dimension
//   template <class T> void deriv(const T* x, T u, T* dx, T e1 = 0) const;  // e1: torque on joint 1
//   template <class T> bool in_goal(const T* x) const;
//   double energy(const double* x) const, tip_height(const double* x) const;
// PlantModel<M> turns that into a Plant: RK4 sub-steps over a batch of states,
// the sub-step count chosen from the fastest joint speed, the goal and the
// velocity range tested after every sub-step.
#pragma once

#include <algorithm>
#include <cmath>

#include "tern/gen/plant.hpp"

namespace tern::gen {

template <class M>
class PlantModel final : public Plant {
 public:
  static constexpr int D = M::kDims;

  PlantModel(const M& model, const ProblemSpec& spec) : m_(model) {
    dt_ = static_cast<float>(spec.dt);
    alpha_ = static_cast<float>(spec.max_substep_angle);
    ns_min_ = spec.substeps_min;
    ns_max_ = spec.substeps_max;
    for (int d = 0; d < D; ++d) {
      const AxisSpec& a = spec.axes[static_cast<size_t>(d)];
      bounded_[d] = a.kind == AxisKind::bounded;
      // Velocities on the grid's last node are still inside: compare against the
      // node range widened by a hair so that float rounding cannot push a node out.
      const double slack = 1e-6 * a.step_rad();
      lo_[d] = static_cast<float>(a.min_rad() - slack);
      hi_[d] = static_cast<float>(a.max_rad() + slack);
    }
  }

  uint32_t dims() const override { return D; }

  uint32_t hold(Batch& b, int n, float u, HoldEnd* end) const override {
    float speed0 = 0.0f;
    for (int d = 0; d < D; ++d)
      if (bounded_[d])
        for (int l = 0; l < n; ++l) speed0 = std::max(speed0, std::fabs(b.x[d][l]));
    Batch start = b;
    uint32_t ns = substeps_for(speed0);
    for (;;) {
      const float seen = integrate(b, n, u, end, ns);
      // The speed grew during the hold beyond what the sub-step was sized for:
      // integrate again with the sub-step the observed speed needs.
      const uint32_t need = substeps_for(seen);
      if (need <= ns + ns / 2 || ns >= ns_max_) return ns;
      ns = std::min(ns_max_, need);
      b = start;
    }
  }

  void deriv(const double* x, double u, double* dx) const override { m_.deriv(x, u, dx); }
  void deriv_disturbed(const double* x, double u, double e1, double* dx) const override { m_.deriv(x, u, dx, e1); }
  bool in_goal(const double* x) const override { return m_.in_goal(x); }
  double energy(const double* x) const override { return m_.energy(x); }
  double tip_height(const double* x) const override { return m_.tip_height(x); }

  const M& model() const { return m_; }

 private:
  uint32_t substeps_for(float speed) const {
    const float want = std::ceil(dt_ * speed / alpha_);
    const float clamped = std::min(static_cast<float>(ns_max_), std::max(static_cast<float>(ns_min_), want));
    return static_cast<uint32_t>(clamped);
  }

  // RK4 over ns sub-steps for all lanes; finished lanes are frozen. Returns the
  // fastest speed seen on a lane that was still running. Every per-lane test is
  // written branch-free so that the whole sub-step vectorises.
  float integrate(Batch& b, int n, float u, HoldEnd* end, uint32_t ns) const {
    const float h = dt_ / static_cast<float>(ns);
    alignas(64) float x[D][kLanes], k[D][kLanes], acc[D][kLanes], tmp[D][kLanes];
    alignas(64) int32_t state[kLanes];  // 0 running, 1 goal, 2 out (HoldEnd values)
    for (int l = 0; l < kLanes; ++l) {
      state[l] = l < n ? 0 : 2;
      for (int d = 0; d < D; ++d) x[d][l] = l < n ? b.x[d][l] : 0.0f;
    }
    float seen = 0.0f;
    for (uint32_t s = 0; s < ns; ++s) {
      stage(x, x, 0.0f, u, k);  // k1
      axpy_init(acc, k, h / 6.0f);
      stage(x, k, 0.5f * h, u, tmp);  // k2
      axpy(acc, tmp, h / 3.0f);
      stage(x, tmp, 0.5f * h, u, k);  // k3
      axpy(acc, k, h / 3.0f);
      stage(x, k, h, u, tmp);  // k4
      axpy(acc, tmp, h / 6.0f);
      int running = 0;
#pragma omp simd reduction(max : seen) reduction(+ : running)
      for (int l = 0; l < kLanes; ++l) {
        const bool live = state[l] == 0;
        float y[D];
        bool out = false;
        float speed = 0.0f;
        for (int d = 0; d < D; ++d) {
          y[d] = x[d][l] + acc[d][l];
          if (bounded_[d]) {
            out = out | !(y[d] >= lo_[d] && y[d] <= hi_[d]);
            speed = std::max(speed, std::fabs(y[d]));
          }
        }
        const bool goal = m_.in_goal(y);
        for (int d = 0; d < D; ++d) x[d][l] = live ? y[d] : x[d][l];
        seen = std::max(seen, live ? speed : 0.0f);
        state[l] = live ? (goal ? 1 : (out ? 2 : 0)) : state[l];
        running += (live && !goal && !out) ? 1 : 0;
      }
      if (running == 0) break;
    }
    for (int l = 0; l < n; ++l) {
      end[l] = static_cast<HoldEnd>(state[l]);
      for (int d = 0; d < D; ++d) b.x[d][l] = x[d][l];
    }
    return seen;
  }

  // out = f(x + a * k, u) for every lane.
  void stage(const float (&x)[D][kLanes], const float (&kin)[D][kLanes], float a, float u,
             float (&out)[D][kLanes]) const {
    for (int l = 0; l < lanes_; ++l) {
      float y[D], dy[D];
      for (int d = 0; d < D; ++d) y[d] = x[d][l] + a * kin[d][l];
      m_.deriv(y, u, dy);
      for (int d = 0; d < D; ++d) out[d][l] = dy[d];
    }
  }
  static void axpy_init(float (&acc)[D][kLanes], const float (&k)[D][kLanes], float w) {
    for (int d = 0; d < D; ++d)
      for (int l = 0; l < kLanes; ++l) acc[d][l] = w * k[d][l];
  }
  static void axpy(float (&acc)[D][kLanes], const float (&k)[D][kLanes], float w) {
    for (int d = 0; d < D; ++d)
      for (int l = 0; l < kLanes; ++l) acc[d][l] += w * k[d][l];
  }

  M m_;
  // kLanes, but opaque to the optimiser: a constant trip count gets the loop fully
  // unrolled before the vectoriser sees it, which leaves scalar code.
  int lanes_ = kLanes;
  float dt_ = 0.2f, alpha_ = 0.05f;
  uint32_t ns_min_ = 4, ns_max_ = 64;
  bool bounded_[D] = {};
  float lo_[D] = {}, hi_[D] = {};
};

}  // namespace tern::gen
