// A plant whose declare() forgets d.plant(name, doc): the library must be refused.
#pragma once
#include "tern/plants/declare.hpp"

template <class Math>
struct NoName {
  static constexpr int kDims = 1;
  double tol;
  template <class D>
  static void declare(D& d) {
    d.goal("tolerance", &NoName::tol, 0.1, "", tern::plants::positive(), "goal: |x| <= this");
    d.axis("x", "m", tern::plants::AxisType::bounded, -1, 1, 0.1);
  }
  template <class T> void deriv(const T* x, T u, T* dx) const { (void)x, dx[0] = u; }
  template <class T> bool in_goal(const T* x) const { return Math::fabs(x[0]) <= static_cast<T>(tol); }
};
