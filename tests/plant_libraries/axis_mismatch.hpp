// A 2-D plant that declares one axis: the library must be refused.
#pragma once
#include "tern/plants/declare.hpp"

template <class Math>
struct AxisMismatch {
  static constexpr int kDims = 2;
  double tol;
  template <class D>
  static void declare(D& d) {
    d.plant("axis-mismatch", "kDims = 2, one axis declared");
    d.goal("tolerance", &AxisMismatch::tol, 0.1, "", tern::plants::positive(), "goal: |x| <= this");
    d.axis("x", "m", tern::plants::AxisType::bounded, -1, 1, 0.1);
  }
  template <class T> void deriv(const T* x, T u, T* dx) const { dx[0] = x[1], dx[1] = u; }
  template <class T> bool in_goal(const T* x) const { return Math::fabs(x[0]) <= static_cast<T>(tol); }
};
