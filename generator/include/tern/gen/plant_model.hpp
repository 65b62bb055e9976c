// From a model (tern/plants/declare.hpp) to a tern plant: the vectorised hold
// integrator shared by every plant, and describe<P>(), which reads a model's
// declaration into the registry's PlantInfo. Header-only, so that a plant library
// compiles the same lanes for its own models as tern does for the built-ins.
//
// PlantModel<M> holds a configured model M (already instantiated with GenMath):
// continuous models get RK4 sub-steps over a batch of states, the sub-step count
// chosen from the fastest bounded coordinate, or ([dynamics] integrator = "rk8")
// Cooper-Verner 8th-order sub-steps sized before each one from the fastest bounded
// coordinate and its derivative; discrete models get their own step().
// After every sub-step (or the step) the goal and the exit axes are tested, the
// saturating axes clipped, and a non-finite state ends the lane as bad.
#pragma once

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <type_traits>
#include <vector>

#include "tern/gen/fastmath.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/rk_tableaux.hpp"

namespace tern::gen {

// The generator's elementary functions for plant models: the fast float sincos for
// the solver's float lanes (tern/gen/fastmath.hpp), libm for double.
struct GenMath {
  template <class T>
  static T sin(T x) { return sin_t(x); }
  template <class T>
  static T cos(T x) { return cos_t(x); }
  template <class T>
  static void sincos(T x, T& s, T& c) { sincos_t(x, s, c); }
  template <class T>
  static T fabs(T x) { return std::fabs(x); }
  template <class T>
  static T floor(T x) { return std::floor(x); }
  template <class T>
  static T fnma(T a, T b, T c) { return c - a * b; }
};

template <class M>
class PlantModel final : public Plant {
 public:
  static constexpr int D = M::kDims;
  static constexpr bool kDiscrete = plants::is_discrete<M>;

  PlantModel(const M& model, const ProblemSpec& spec) : m_(model) {
    dt_ = static_cast<float>(spec.dt);
    alpha_ = static_cast<float>(spec.max_substep_angle);
    ns_min_ = spec.substeps_min;
    ns_max_ = spec.substeps_max;
    method_ = spec.integrator;
    for (int d = 0; d < D; ++d) {
      const AxisSpec& a = spec.axes[static_cast<size_t>(d)];
      bounded_[d] = a.kind == AxisKind::bounded;
      saturate_[d] = bounded_[d] && a.saturate;
      exit_[d] = bounded_[d] && !a.saturate;
      // Velocities on the grid's last node are still inside: compare against the
      // node range widened by a hair so that float rounding cannot push a node out.
      const double slack = 1e-6 * a.step_rad();
      lo_[d] = static_cast<float>(a.min_rad() - slack);
      hi_[d] = static_cast<float>(a.max_rad() + slack);
      clip_lo_[d] = static_cast<float>(a.min_rad());
      clip_hi_[d] = static_cast<float>(a.max_rad());
    }
  }

  uint32_t dims() const override { return D; }

  uint32_t hold(Batch& b, int n, float u, HoldEnd* end) const override {
    if constexpr (kDiscrete) {
      step_lanes(b, n, u, end);
      return 1;
    } else {
      float speed0 = 0.0f;
      for (int d = 0; d < D; ++d)
        if (bounded_[d])
          for (int l = 0; l < n; ++l) speed0 = std::max(speed0, std::fabs(b.x[d][l]));
      if (method_ == Integrator::rk8) return integrate_rk<rk::CooperVerner8>(b, n, u, end, speed0);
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
  }

  bool discrete() const override { return kDiscrete; }
  void deriv(const double* x, double u, double* dx) const override {
    if constexpr (!kDiscrete) m_.deriv(x, u, dx);
    else (void)x, (void)u, (void)dx;
  }
  void deriv_disturbed(const double* x, double u, double e1, double* dx) const override {
    if constexpr (plants::has_joint1_input<M>) m_.deriv(x, u, dx, e1);
    else (void)e1, deriv(x, u, dx);
  }
  bool has_joint1_input() const override { return plants::has_joint1_input<M>; }
  void step(double* x, double u, double h) const override {
    if constexpr (kDiscrete) m_.step(x, u, h);
    else (void)x, (void)u, (void)h;
  }
  bool in_goal(const double* x) const override {
    if constexpr (plants::has_maybe_in_goal<M>)
      if (!m_.maybe_in_goal(x)) return false;
    return m_.in_goal(x);
  }
  double energy(const double* x) const override {
    if constexpr (plants::has_energy<M>) return m_.energy(x);
    else return (void)x, std::nan("");
  }
  double tip_height(const double* x) const override {
    if constexpr (plants::has_tip_height<M>) return m_.tip_height(x);
    else return (void)x, std::nan("");
  }

  const M& model() const { return m_; }

 private:
  uint32_t substeps_for(float speed) const {
    const float want = std::ceil(dt_ * speed / alpha_);
    const float clamped = std::min(static_cast<float>(ns_max_), std::max(static_cast<float>(ns_min_), want));
    return static_cast<uint32_t>(clamped);
  }

  // After a sub-step, y holding every lane's new state: clip the saturating axes, then
  // each lane's end into now (0 running, 1 goal, 2 out, 3 bad) and its fastest bounded
  // coordinate into speed. The axis flags are tested outside the loops over the lanes and
  // the comparisons joined with &, not &&: a branch inside a lane loop, or a float
  // comparison made conditional (it may trap, so GCC will not run it speculatively),
  // keeps the loop from vectorising (scalar, it cost the acrobot 15.9 s of transitions
  // against 10.0 s: docs/SOLVER.md).
  // The lanes that state marks running (0) are the ones whose results the callers keep.
  void settle(float (&y)[D][kLanes], const int32_t (&state)[kLanes], int32_t (&now)[kLanes],
              float (&speed)[kLanes]) const {
    alignas(64) int32_t out[kLanes], bad[kLanes];
    for (int l = 0; l < lanes_; ++l) out[l] = 0, bad[l] = 0, speed[l] = 0.0f;
    for (int d = 0; d < D; ++d) {
      for (int l = 0; l < lanes_; ++l) bad[l] |= std::fabs(y[d][l]) <= FLT_MAX ? 0 : 1;
      if (saturate_[d]) {
        const float lo = clip_lo_[d], hi = clip_hi_[d];
        for (int l = 0; l < lanes_; ++l) {  // std::min(hi, std::max(lo, v)), by value
          const float v = y[d][l], m = lo < v ? v : lo;
          y[d][l] = m < hi ? m : hi;
        }
      }
      if (exit_[d])
        for (int l = 0; l < lanes_; ++l) out[l] |= ((y[d][l] >= lo_[d]) & (y[d][l] <= hi_[d])) ? 0 : 1;
      if (bounded_[d])
        for (int l = 0; l < lanes_; ++l) speed[l] = std::max(speed[l], std::fabs(y[d][l]));
    }
    if (goal_possible(y, state)) {
      for (int l = 0; l < lanes_; ++l) {
        float yl[D];
        for (int d = 0; d < D; ++d) yl[d] = y[d][l];
        const bool goal = m_.in_goal(yl);
        now[l] = bad[l] ? 3 : (goal ? 1 : (out[l] ? 2 : 0));
      }
    } else {
      for (int l = 0; l < lanes_; ++l) now[l] = bad[l] ? 3 : (out[l] ? 2 : 0);
    }
  }

  // Whether in_goal can hold on a running lane (state 0) of y: not when the model's
  // optional maybe_in_goal, which in_goal implies, fails on all of them. The acrobot's
  // goal takes two cosines, its velocity half none, and nearly every batch fails that.
  bool goal_possible(const float (&y)[D][kLanes], const int32_t (&state)[kLanes]) const {
    if constexpr (!plants::has_maybe_in_goal<M>) {
      (void)y, (void)state;
      return true;
    } else {
      int maybe = 0;
      for (int l = 0; l < lanes_; ++l) {
        float yl[D];
        for (int d = 0; d < D; ++d) yl[d] = y[d][l];
        maybe |= ((state[l] == 0) & m_.maybe_in_goal(yl)) ? 1 : 0;
      }
      return maybe != 0;
    }
  }

  void step_lanes(Batch& b, int n, float u, HoldEnd* end) const {
    alignas(64) float y[D][kLanes];
    alignas(64) int32_t state[kLanes], now[kLanes];
    alignas(64) float speed[kLanes];
    for (int l = 0; l < kLanes; ++l) {
      state[l] = l < n ? 0 : 2;
      float yl[D];
      for (int d = 0; d < D; ++d) yl[d] = l < n ? b.x[d][l] : 0.0f;
      if constexpr (kDiscrete)
        if (l < n) m_.step(yl, u, dt_);
      for (int d = 0; d < D; ++d) y[d][l] = yl[d];
    }
    settle(y, state, now, speed);
    for (int l = 0; l < n; ++l) {
      end[l] = static_cast<HoldEnd>(now[l]);
      for (int d = 0; d < D; ++d) b.x[d][l] = y[d][l];
    }
  }

  // RK4 over ns sub-steps for all lanes; finished lanes are frozen. Returns the
  // fastest speed seen on a lane that was still running. Every per-lane test is
  // written branch-free so that the whole sub-step vectorises.
  float integrate(Batch& b, int n, float u, HoldEnd* end, uint32_t ns) const {
    const float h = dt_ / static_cast<float>(ns);
    alignas(64) float x[D][kLanes], k[D][kLanes], acc[D][kLanes], tmp[D][kLanes], y[D][kLanes], speed[kLanes];
    alignas(64) int32_t state[kLanes], now[kLanes];  // HoldEnd values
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
      for (int d = 0; d < D; ++d)
        for (int l = 0; l < lanes_; ++l) y[d][l] = x[d][l] + acc[d][l];
      settle(y, state, now, speed);
      int running = 0;
#pragma omp simd reduction(max : seen) reduction(+ : running)
      for (int l = 0; l < lanes_; ++l) {
        const bool live = state[l] == 0;
        for (int d = 0; d < D; ++d) x[d][l] = live ? y[d][l] : x[d][l];
        seen = std::max(seen, live ? speed[l] : 0.0f);
        state[l] = live ? now[l] : state[l];
        running += (live & (now[l] == 0)) ? 1 : 0;
      }
      if (running == 0) break;
    }
    for (int l = 0; l < n; ++l) {
      end[l] = static_cast<HoldEnd>(state[l]);
      for (int d = 0; d < D; ++d) b.x[d][l] = x[d][l];
    }
    return seen;
  }

  // Sub-steps of the explicit Runge-Kutta method of tableau T (tern/gen/rk_tableaux.hpp)
  // over the whole hold; returns the sub-steps taken. Their sizes: before each one, with
  // v the fastest bounded coordinate of the running lanes and a the largest derivative
  // of a bounded coordinate there (the stage k_0 = f(x), which does not depend on the
  // sub-step), the rest of the hold is split into the fewest equal parts h with
  // h * (v + 2 h a) <= max_substep_angle, and one part is taken: the speed the joint may
  // reach within the sub-step, not only the one it has, bounds the angle it travels.
  // The hold takes at least substeps_min and at most substeps_max sub-steps whatever
  // the speeds. No hold is integrated twice. The goal is tested inside every sub-step
  // as well as after it (goal_between), which costs one more evaluation per hold.
  template <class T>
  uint32_t integrate_rk(Batch& b, int n, float u, HoldEnd* end, float speed) const {
    constexpr int S = T::kStages;
    alignas(64) float x[D][kLanes], k[S][D][kLanes], acc[D][kLanes], x0[D][kLanes], f0[D][kLanes], y[D][kLanes];
    alignas(64) float sp[kLanes];
    alignas(64) int32_t state[kLanes], state0[kLanes], now[kLanes];  // HoldEnd values, now and before the sub-step
    for (int l = 0; l < kLanes; ++l) {
      state[l] = l < n ? 0 : 2;
      for (int d = 0; d < D; ++d) x[d][l] = l < n ? b.x[d][l] : 0.0f;
    }
    const float h_max = dt_ / static_cast<float>(ns_min_), h_min = dt_ / static_cast<float>(ns_max_);
    float rest = dt_;
    uint32_t taken = 0;
    float h_prev = 0.0f;
    for (;;) {
      f_lanes(x, x, 0.0f, u, k[0]);
      if (taken > 0) goal_between(x0, f0, x, k[0], h_prev, state0, state);
      float accel = 0.0f;
      for (int d = 0; d < D; ++d)
        if (bounded_[d]) {
          // As a reduction: a plain max of floats stays scalar (GCC keeps its order, which
          // matters only for a NaN, and a NaN derivative ends its hold as bad either way).
#pragma omp simd reduction(max : accel)
          for (int l = 0; l < kLanes; ++l) accel = std::max(accel, state[l] == 0 ? std::fabs(k[0][d][l]) : 0.0f);
        }
      // The largest h with h * (v + 2 h a) <= alpha, written without a division by a.
      const float fit = 2.0f * alpha_ / (speed + std::sqrt(speed * speed + 8.0f * accel * alpha_));
      // The rest in parts of at most fit (and of at most h_max, at least h_min); the
      // 0.99999 keeps a rest of exactly k * h_max from rounding up to k + 1 parts.
      const float lo = std::ceil(rest / h_max * 0.99999f), hi = std::ceil(rest / h_min * 0.99999f);
      const float parts = std::max(1.0f, std::min(hi, std::max(lo, std::ceil(rest / fit))));
      const bool last = parts <= 1.0f;
      const float h = last ? rest : rest / parts;
      rest -= h;
      ++taken;
      h_prev = h;
      for (int d = 0; d < D; ++d)
        for (int l = 0; l < kLanes; ++l) x0[d][l] = x[d][l], f0[d][l] = k[0][d][l];
      for (int l = 0; l < kLanes; ++l) state0[l] = state[l];
      // Stage i: k_i = f(x + sum_j h a_ij k_j); the sum built apart from x, as RK4's
      // increment is, and one pass over the lanes per nonzero a_ij.
      later_stages<T>(x, k, acc, h, u, std::make_integer_sequence<int, S - 1>{});
      combine<T, S>(acc, k, h, std::make_integer_sequence<int, S>{});
      for (int d = 0; d < D; ++d)
        for (int l = 0; l < lanes_; ++l) y[d][l] = x[d][l] + acc[d][l];
      settle(y, state, now, sp);
      int running = 0;
      float seen = 0.0f;
#pragma omp simd reduction(max : seen) reduction(+ : running)
      for (int l = 0; l < lanes_; ++l) {
        const bool live = state[l] == 0;
        const bool runs = live & (now[l] == 0);
        for (int d = 0; d < D; ++d) x[d][l] = live ? y[d][l] : x[d][l];
        seen = std::max(seen, runs ? sp[l] : 0.0f);
        state[l] = live ? now[l] : state[l];
        running += runs ? 1 : 0;
      }
      if (running == 0 || last) break;
      speed = seen;
    }
    f_lanes(x, x, 0.0f, u, k[0]);  // f at the hold's end, for the last sub-step's goal tests
    goal_between(x0, f0, x, k[0], h_prev, state0, state);
    for (int l = 0; l < n; ++l) {
      end[l] = static_cast<HoldEnd>(state[l]);
      for (int d = 0; d < D; ++d) b.x[d][l] = x[d][l];
    }
    return taken;
  }

  // The goal tested inside a sub-step of h from (xa, fa) to (xb, fb) too, at
  // kGoalTests - 1 points of the cubic Hermite interpolant between them: a lane that was
  // running before the sub-step and meets the goal there ends in the goal, whatever it
  // did at the sub-step's end. RK4 tests the goal after each of its short sub-steps
  // only; a long rk8 sub-step would step over goal boxes that RK4 lands in.
  static constexpr int kGoalTests = 8;
  void goal_between(const float (&xa)[D][kLanes], const float (&fa)[D][kLanes], const float (&xb)[D][kLanes],
                    const float (&fb)[D][kLanes], float h, const int32_t (&before)[kLanes],
                    int32_t (&state)[kLanes]) const {
    alignas(64) float y[kGoalTests - 1][D][kLanes];
    for (int m = 1; m < kGoalTests; ++m) {
      const float t = static_cast<float>(m) / kGoalTests, t2 = t * t, t3 = t2 * t;
      const float ca = 2 * t3 - 3 * t2 + 1, da = h * (t3 - 2 * t2 + t), cb = 3 * t2 - 2 * t3, db = h * (t3 - t2);
      for (int d = 0; d < D; ++d)
        for (int l = 0; l < lanes_; ++l)
          y[m - 1][d][l] = ca * xa[d][l] + da * fa[d][l] + cb * xb[d][l] + db * fb[d][l];
    }
    bool possible = false;
    for (int m = 0; m < kGoalTests - 1; ++m) possible |= goal_possible(y[m], before);
    if (!possible) return;
    alignas(64) int32_t hit[kLanes] = {};
    for (int m = 0; m < kGoalTests - 1; ++m)
      for (int l = 0; l < lanes_; ++l) {
        float yl[D];
        for (int d = 0; d < D; ++d) yl[d] = y[m][d][l];
        hit[l] |= m_.in_goal(yl) ? 1 : 0;
      }
    for (int l = 0; l < kLanes; ++l) state[l] = (before[l] == 0 && hit[l]) ? 1 : state[l];
  }

  // Stages 1..S-1 of tableau T, unrolled: k_i = f(x + acc_i), acc_i = sum_j h a_ij k_j.
  // Unrolled, each sum stays in registers and skips its zero a_ij at compile time
  // (a loop over j kept acc in memory, so every term waited on the last one's store);
  // each f through f_lanes, where the model is inlined and vectorised.
  template <class T, int... I>
  void later_stages(const float (&x)[D][kLanes], float (&k)[T::kStages][D][kLanes], float (&acc)[D][kLanes],
                    float h, float u, std::integer_sequence<int, I...>) const {
    ((combine<T, I + 1>(acc, k, h, std::make_integer_sequence<int, I + 1>{}), f_lanes(x, acc, 1.0f, u, k[I + 1])), ...);
  }

  // Row I of tableau T: a[I] for a stage, b for I == kStages.
  template <class T, int I, int J>
  static constexpr double coefficient() {
    if constexpr (I == T::kStages) return T::b[J];
    else return T::a[I][J];
  }

  // acc = sum_{j < I} h c_j k_j over row I's nonzero c_j, in j order (0 if none).
  template <class T, int I, int... J>
  static void combine(float (&acc)[D][kLanes], const float (&k)[T::kStages][D][kLanes], float h,
                      std::integer_sequence<int, J...>) {
    bool first = true;
    (add_term<T, I, J>(acc, k[J], h, first), ...);
    if (first)
      for (int d = 0; d < D; ++d)
        for (int l = 0; l < kLanes; ++l) acc[d][l] = 0.0f;
  }
  template <class T, int I, int J>
  static void add_term(float (&acc)[D][kLanes], const float (&kj)[D][kLanes], float h, bool& first) {
    constexpr double c = coefficient<T, I, J>();
    if constexpr (c != 0.0) {
      const float w = h * static_cast<float>(c);
      if (first) axpy_init(acc, kj, w);
      else axpy(acc, kj, w);
      first = false;
    }
  }

  // out = f(x + a * k, u) for every lane.
  void stage(const float (&x)[D][kLanes], const float (&kin)[D][kLanes], float a, float u,
             float (&out)[D][kLanes]) const {
    for (int l = 0; l < lanes_; ++l) {
      float y[D], dy[D];
      for (int d = 0; d < D; ++d) y[d] = x[d][l] + a * kin[d][l];
      if constexpr (!kDiscrete) m_.deriv(y, u, dy);
      for (int d = 0; d < D; ++d) out[d][l] = dy[d];
    }
  }
  // stage(), out of line with the model inlined into it, for rk8: in integrate_rk's large
  // body GCC stopped inlining the model into its stages, which then ran one lane at a
  // time. rk4's integrate calls stage() itself, and so compiles (and rounds) as before.
  [[gnu::flatten]] void f_lanes(const float (&x)[D][kLanes], const float (&kin)[D][kLanes], float a, float u,
                                float (&out)[D][kLanes]) const {
    stage(x, kin, a, u, out);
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
  Integrator method_ = Integrator::rk4;
  bool bounded_[D] = {}, saturate_[D] = {}, exit_[D] = {};
  float lo_[D] = {}, hi_[D] = {}, clip_lo_[D] = {}, clip_hi_[D] = {};
};

namespace detail {

// Reads a model's declare() into a PlantInfo with one variant.
template <class P>
struct Declaration {
  PlantInfo info;
  PlantVariant variant;
  std::vector<std::string> problems;

  void plant(const char* name, const char* doc) {
    info.name = name ? name : "";
    info.doc = doc ? doc : "";
  }
  void add(std::vector<ParamInfo>& to, const char* what, const char* name, double P::*member, double value,
           const char* unit, plants::Range range, const char* doc, bool optional = false) {
    const std::string n = name ? name : "";
    if (n.empty() || !member) problems.push_back(std::string(what) + " with no name or member");
    if (!range.contains(value))
      problems.push_back(std::string(what) + " '" + n + "': its default " + std::to_string(value) +
                         " is outside its own valid range");
    to.push_back(ParamInfo{n, value, doc ? doc : "", unit ? unit : "", range, optional});
  }
  void param(const char* name, double P::*member, double value, const char* unit, plants::Range range,
             const char* doc) {
    add(info.params, "parameter", name, member, value, unit, range, doc);
  }
  void optional_param(const char* name, double P::*member, double value, const char* unit, plants::Range range,
                      const char* doc) {
    add(info.params, "parameter", name, member, value, unit, range, doc, true);
  }
  void goal(const char* name, double P::*member, double value, const char* unit, plants::Range range,
            const char* doc) {
    add(info.goal_params, "goal parameter", name, member, value, unit, range, doc);
  }
  void axis(const char* name, const char* unit, plants::AxisType type, double min, double max, double step) {
    variant.axes.push_back(AxisInfo{name ? name : "", unit ? unit : "", type, min, max, step});
  }
  void action(const char* name, const char* unit, double value) {
    info.action_name = name ? name : "";
    info.action_unit = unit ? unit : "";
    info.action_default = value;
  }
  void hold(double dt) { info.hold_default = dt; }
  void start(int axis, double lo, double hi) {
    if (axis < 0 || axis >= P::kDims) {
      problems.push_back("start(" + std::to_string(axis) + ", ...) names no axis of its " +
                         std::to_string(P::kDims) + "-D state");
      return;
    }
    const size_t a = static_cast<size_t>(axis);
    variant.has_start[a] = true, variant.start_lo[a] = lo, variant.start_hi[a] = hi;
  }
  void limit(int axis, double lo, double hi) {
    if (axis < 0 || axis >= P::kDims || !(lo <= hi)) {
      problems.push_back("limit(" + std::to_string(axis) + ", ...) names no axis of its " +
                         std::to_string(P::kDims) + "-D state, or its range is empty");
      return;
    }
    const size_t a = static_cast<size_t>(axis);
    variant.has_limit[a] = true, variant.limit_lo[a] = lo, variant.limit_hi[a] = hi;
  }
  void trial_seconds(double s) { info.trial_seconds = s; }
  void symmetric() { variant.symmetric = true; }
  void hold_upright(int axis) { info.hold_axis = axis; }
};

}  // namespace detail

// The registry entry of a model template P<Math> (tern/plants/declare.hpp).
// type_name: its qualified C++ name for the firmware image, header: the header that
// declares it as firmware includes it.
template <template <class> class P>
PlantInfo describe(const std::string& type_name, const std::string& header) {
  using M = P<GenMath>;
  static_assert(plants::check_model<M>(), "");
  detail::Declaration<M> decl;
  decl.variant.has_start.assign(M::kDims, false);
  decl.variant.start_lo.assign(M::kDims, 0.0);
  decl.variant.start_hi.assign(M::kDims, 0.0);
  decl.variant.has_limit.assign(M::kDims, false);
  decl.variant.limit_lo.assign(M::kDims, 0.0);
  decl.variant.limit_hi.assign(M::kDims, 0.0);
  M::declare(decl);
  PlantInfo info = std::move(decl.info);
  const std::string who = "plant '" + (info.name.empty() ? type_name : info.name) + "' (" + type_name + ")";
  if (info.name.empty()) decl.problems.push_back("no name: call d.plant(\"name\", \"what it is\") in declare()");
  if (decl.variant.axes.size() != static_cast<size_t>(M::kDims))
    decl.problems.push_back("declares " + std::to_string(decl.variant.axes.size()) + " axes but kDims = " +
                            std::to_string(M::kDims) + ": one d.axis() per state dimension, in state order");
  if (!decl.problems.empty()) {
    std::string m = who + ":";
    for (const std::string& p : decl.problems) m += "\n  " + p;
    throw PlantError(m);
  }
  PlantVariant v = std::move(decl.variant);
  v.dims = static_cast<uint32_t>(M::kDims);
  v.discrete = plants::is_discrete<M>;
  v.image_type = type_name;
  std::vector<ParamInfo> declared = info.params;
  const size_t plant_count = declared.size();
  declared.insert(declared.end(), info.goal_params.begin(), info.goal_params.end());
  v.make = [declared, plant_count](const ProblemSpec& spec) -> std::unique_ptr<Plant> {
    M m{};
    const std::vector<double> values = model_values(spec, declared, plant_count);
    plants::configure(m, values.data(), values.size());
    return std::make_unique<PlantModel<M>>(m, spec);
  };
  info.header = header;
  info.variants.push_back(std::move(v));
  return info;
}

}  // namespace tern::gen
